"""Every fixed-base robot example-robot-data ships, as it comes: our forward dynamics against
pinocchio's aba (crba + rnea where mimic joints couple coordinates, which aba refuses) at 20
random states each, to 1e-12 relative. The files that cannot build say why in one line.

The robot files are installed by `make robots` (outside the venv); without them these tests
skip and say why.
"""
import numpy as np
import pytest

from cosim.modeling.multibody.assembly import ident
from cosim.modeling.multibody.robot_data import cache_dir, missing_reason
from cosim.modeling.multibody.urdf import URDFError, from_urdf

pin = pytest.importorskip("pinocchio")

TOL = 1e-12
FIXED_BASE = [
    "ur_description/urdf/ur3_robot.urdf", "ur_description/urdf/ur3_gripper.urdf",
    "ur_description/urdf/ur3_joint_limited_robot.urdf", "ur_description/urdf/ur5_robot.urdf",
    "ur_description/urdf/ur5_gripper.urdf", "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "ur_description/urdf/ur10_robot.urdf", "ur_description/urdf/ur10_joint_limited_robot.urdf",
    "panda_description/urdf/panda.urdf", "panda_description/urdf/panda_collision.urdf",
    "kinova_description/robots/kinova.urdf", "baxter_description/urdf/baxter.urdf",
    "xarm_description/urdf/xarm7.urdf", "z1_description/urdf/z1.urdf",
    "so_arm_description/urdf/so100.urdf", "so_arm_description/urdf/so101.urdf",
    "finger_edu_description/robots/finger_edu.urdf",
    "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "talos_data/robots/talos_left_arm.urdf",
    "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "asr_twodof_description/urdf/TwoDofs.urdf",
]
# (file, what the one line says)
CANNOT = [("ur_description/urdf/ur3.urdf", "<robot> has no <link>")]   # an empty xacro output


def robot_file(rel):
    p = cache_dir() / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / rel
    if not p.is_file():
        pytest.skip(missing_reason())
    return p


@pytest.mark.parametrize("rel", FIXED_BASE, ids=[r.split("/")[-1] for r in FIXED_BASE])
def test_forward_dynamics_equal_pinocchio(rel):
    path = robot_file(rel)
    sys_ = from_urdf(path)
    mimic = "<mimic" in path.read_text()
    model = pin.buildModelFromUrdf(str(path), mimic=mimic)
    data = model.createData()
    n = sys_.nu
    assert n == model.nv       # (pinocchio's mimic joints have no velocity of their own)
    by_ident = {ident(nm): model.joints[model.getJointId(nm)] for nm in model.names[1:]}
    joints = [by_ident[v.name] for v in sys_.states[:n]]       # every coordinate, by name
    vi = [j.idx_v for j in joints]
    assert sorted(vi) == list(range(n))
    p0 = sys_.params(**{p.name: 0.0 for p in sys_.parameters
                        if p.name.endswith(("_damping", "_friction"))})
    lo = np.array([-np.inf if v.min is None else v.min for v in sys_.inputs])
    hi = np.array([np.inf if v.max is None else v.max for v in sys_.inputs])
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)
        u = np.clip(rng.uniform(-3, 3, n), lo, hi)         # inside the effort limits
        qp = pin.neutral(model)
        for k, j in enumerate(joints):
            if j.nq == 2:
                qp[j.idx_q:j.idx_q + 2] = [np.cos(q[k]), np.sin(q[k])]
            else:
                qp[j.idx_q] = q[k]
        vp, up = np.zeros(model.nv), np.zeros(model.nv)
        vp[vi], up[vi] = v, u
        if mimic:
            M = pin.crba(model, data, qp)
            M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(vi, vi)]
            a = np.linalg.solve(M, u - pin.rnea(model, data, qp, vp, np.zeros(model.nv))[vi])
        else:
            a = pin.aba(model, data, qp, vp, up)[vi]
        ours = sys_.rhs(np.r_[q, v], u, p0)[n:]
        worst = max(worst, float(np.max(np.abs(ours - a)) / np.max(np.abs(a))))
    assert worst < TOL, worst


@pytest.mark.parametrize("rel,why", CANNOT, ids=[c[0].split("/")[-1] for c in CANNOT])
def test_what_cannot_build_says_why_in_one_line(rel, why):
    path = robot_file(rel)
    with pytest.raises(URDFError) as e:
        from_urdf(path)
    assert why in str(e.value) and "\n" not in str(e.value) and str(path) in str(e.value)
