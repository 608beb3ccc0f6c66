"""A UR5 (example-robot-data URDF) holding a Cartesian tool pose under task-space PD with
gravity compensation (cosim.control.laws), the controller generated from the plant's own
frame outputs: the command at rest on the set-point against pinocchio's gravity torques, and
the closed loop of the two FMUs run by the master, the final tool pose against pinocchio's
forward kinematics of the final joints and the set-point."""
import numpy as np
import pytest

from cosim.control.laws import task_space_pd_gravity_compensation
from cosim.fmi import build_fmu
from cosim.modeling.multibody.robot_data import missing_reason, urdf_path
from cosim.modeling.multibody.urdf import from_urdf

pin = pytest.importorskip("pinocchio")

Q_TARGET = np.array([0.3, -1.2, 1.0, -0.5, 0.4, 0.2])
Q_START = np.array([0.2, -1.1, 0.9, -0.4, 0.5, 0.1])


@pytest.fixture(scope="module")
def ur5():
    path = urdf_path("ur5")
    if path is None:
        pytest.skip(missing_reason())
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fid = model.getFrameId("tool0")
    pin.framesForwardKinematics(model, data, Q_TARGET)
    target = data.oMf[fid].copy()
    plant = from_urdf(path, frames=["tool0"], jacobians=True)
    ctrl = task_space_pd_gravity_compensation(
        "ur5_task_pd", "task-space PD + gravity compensation of the UR5 tool", plant, "tool0",
        Kp=3000.0, Kd=300.0, Ko=300.0, Dw=30.0, R_ref=target.rotation, Dq=0.5)
    return path, model, data, fid, target, plant, ctrl


def test_at_rest_on_the_set_point_the_command_is_the_gravity_torque(ur5):
    path, model, data, fid, target, plant, ctrl = ur5
    x = np.r_[Q_TARGET, np.zeros(6)]
    u = ctrl.output([], np.r_[x, target.translation])      # inputs x[1..12], r[1..3]
    g = pin.computeGeneralizedGravity(model, data, Q_TARGET)
    assert np.max(np.abs(u - g)) <= 1e-9 * np.max(np.abs(g))
    # off the set-point by 1 cm in x: J^T (Kp * 0.01 N) on top of g
    u2 = ctrl.output([], np.r_[x, target.translation + [0.01, 0, 0]])
    J = pin.computeFrameJacobian(model, data, Q_TARGET, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(u2 - g, J.T @ np.r_[30.0, 0, 0, 0, 0, 0], rtol=1e-9,
                               atol=1e-9)


def test_ur5_holds_a_cartesian_pose_in_co_simulation(ur5, tmp_path):
    from cosim.runner import run
    from tests.conftest import TEST_FMU_DIR
    path, model, data, fid, target, plant, ctrl = ur5
    pf, cf = build_fmu(plant, TEST_FMU_DIR), build_fmu(ctrl, TEST_FMU_DIR)
    names = [v.name for v in plant.states[:6]]
    refs = "\n".join(f"  r{i}: {{constant: {float(v)!r}, unit: m}}"
                     for i, v in enumerate(target.translation, 1))
    conns = "\n".join(f"  - r{i} -> ctrl.r[{i}]" for i in range(1, 4))
    starts = ", ".join(f"{n}: {{value: {v}, unit: rad}}" for n, v in zip(names, Q_START))
    scenario = tmp_path / "ur5_task_hold.yaml"
    scenario.write_text(f"""name: ur5_task_hold
description: UR5 from URDF, task-space PD + gravity compensation, holds a tool pose.
stop_time: 4
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {{fmu: {pf}, interface: model-exchange, start: {{{starts}}}}}
  ctrl: {{fmu: {cf}, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}}
signals:
{refs}
connections:
  - plant.x -> ctrl.x
{conns}
  - ctrl.u -> plant.u
record: [plant.x, plant.tool0_x, plant.tool0_y, plant.tool0_z, ctrl.u]
""")
    res = run(scenario, analyse=False)
    assert res.failure is None and res.diverged_at is None
    q_end = np.array([res.signals[f"plant.x[{i}]"][-1] for i in range(1, 7)])
    pin.framesForwardKinematics(model, data, q_end)
    M = data.oMf[fid]
    start_err = np.linalg.norm([res.signals[f"plant.tool0_{c}"][0] for c in "xyz"]
                               - target.translation)
    print(f"tool: start {start_err:.3g} m off; end {np.linalg.norm(M.translation - target.translation):.2e} m, "
          f"{np.linalg.norm(pin.log3(M.rotation.T @ target.rotation)):.2e} rad")
    assert start_err > 0.02                                   # it had somewhere to go
    assert np.linalg.norm(M.translation - target.translation) < 1e-5
    assert np.linalg.norm(pin.log3(M.rotation.T @ target.rotation)) < 1e-4
    ours = [res.signals[f"plant.tool0_{c}"][-1] for c in "xyz"]
    np.testing.assert_allclose(ours, M.translation, atol=1e-12)
