"""Frames as outputs (--frames, --jacobians; components.frame_sensor): position, rotation
matrix, spatial velocity and Jacobian of URDF links against pinocchio's forward kinematics
and frame Jacobians (LOCAL_WORLD_ALIGNED), 20 random states each, 1e-12; and through the
FMU built by the command line."""
import numpy as np
import pytest

from cosim.fmi.__main__ import main
from cosim.modeling.multibody.robot_data import PANDA_LOCKED, missing_reason, urdf_path
from cosim.modeling.multibody.urdf import URDFError, from_urdf

pin = pytest.importorskip("pinocchio")

CASES = [("ur5", None, ["tool0", "wrist_3_link", "forearm_link"]),
         ("panda", PANDA_LOCKED, ["panda_hand_tcp", "panda_link4"])]


def robot(name):
    p = urdf_path(name)
    if p is None:
        pytest.skip(missing_reason())
    return p


def pin_model(path, locked):
    model = pin.buildModelFromUrdf(str(path))
    if locked:
        ids = [model.getJointId(n) for n in model.names[1:] if n.startswith("panda_finger")]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model, model.createData()


def outputs(sys_, x):
    return dict(zip([v.name for v in sys_.outputs], sys_.output(x)))


@pytest.mark.parametrize("name,locked,links", CASES, ids=[c[0] for c in CASES])
def test_frames_and_jacobians_equal_pinocchio(name, locked, links):
    path = robot(name)
    sys_ = from_urdf(path, locked=locked, frames=links, jacobians=True)
    model, data = pin_model(path, locked)
    n = sys_.nu
    assert list(model.names[1:]) == [v.name for v in sys_.states[:n]]
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)
        y = outputs(sys_, np.r_[q, v])
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        for link in links:
            fid = model.getFrameId(link)
            M = data.oMf[fid]
            vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            ours = np.r_[[y[f"{link}_{c}"] for c in "xyz"],
                         [y[f"{link}_R[{i},{k}]"] for i in (1, 2, 3) for k in (1, 2, 3)],
                         [y[f"{link}_v{c}"] for c in "xyz"], [y[f"{link}_w{c}"] for c in "xyz"],
                         [y[f"{link}_J[{r},{k}]"] for r in range(1, 7) for k in range(1, n + 1)]]
            theirs = np.r_[M.translation, M.rotation.ravel(), vel.linear, vel.angular,
                           J.ravel()]
            worst = max(worst, float(np.max(np.abs(ours - theirs))))
    print(f"{name}: worst frame difference {worst:.1e}")
    assert worst < 1e-12, worst        # (metres and radians of unit-size robots)


def test_frames_through_the_command_line_fmu(tmp_path):
    """--frames / --jacobians: the FMU's outputs at a start state equal pinocchio's."""
    from fmpy import simulate_fmu
    path = robot("ur5")
    assert main(["--urdf", str(path), "--name", "ur5_frames", "--frames", "tool0",
                 "--jacobians", "--out", str(tmp_path)]) == 0
    q0 = np.array([0.3, -1.2, 1.1, -0.4, 0.7, 0.2])
    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
             "wrist_2_joint", "wrist_3_joint"]
    start = dict(zip(names, q0))
    r = simulate_fmu(tmp_path / "ur5_frames.fmu", stop_time=0.01, output_interval=0.01,
                     start_values=start, output=["tool0_x", "tool0_y", "tool0_z",
                                                 "tool0_R[1,3]", "tool0_J[3,2]"])
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    fid = model.getFrameId("tool0")
    J = pin.computeFrameJacobian(model, data, q0, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose([r["tool0_x"][0], r["tool0_y"][0], r["tool0_z"][0]],
                               data.oMf[fid].translation, atol=1e-12)
    assert r["tool0_R[1,3]"][0] == pytest.approx(data.oMf[fid].rotation[0, 2], abs=1e-12)
    assert r["tool0_J[3,2]"][0] == pytest.approx(J[2, 1], abs=1e-12)


def test_an_unknown_frame_is_refused_with_a_suggestion(capsys, tmp_path):
    path = robot("ur5")
    with pytest.raises(URDFError, match="frame 'tool' is not a link of the robot"):
        from_urdf(path, frames=["tool"])
    assert main(["--urdf", str(path), "--frames", "tool", "--out", str(tmp_path)]) == 2
    assert main(["--urdf", str(path), "--jacobians", "--out", str(tmp_path)]) == 2
