"""Our dynamics of real third-party URDFs (example-robot-data: a double pendulum, UR5, Panda)
against pinocchio, an independent rigid-body library: mass matrix vs crba, inverse dynamics vs
rnea, System and FMU forward dynamics vs aba, at 20 random states per robot, 1e-9 relative.

The robot files are installed by `make robots` (outside the venv); without them these tests
skip and say why.
"""
import numpy as np
import pytest

from cosim.modeling.multibody.robot_data import PANDA_LOCKED, missing_reason, urdf_path
from cosim.modeling.multibody.urdf import from_urdf

pin = pytest.importorskip("pinocchio")

TOL = 1e-9
CASES = [("double_pendulum", None), ("ur5", None), ("panda", PANDA_LOCKED)]


def robot(name):
    p = urdf_path(name)
    if p is None:
        pytest.skip(missing_reason())
    return p


def pinocchio_model(path, locked=None, mimic=False):
    model = pin.buildModelFromUrdf(str(path), mimic=mimic)
    if locked:
        ids = [model.getJointId(n) for n in model.names[1:] if n.startswith("panda_finger")]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model, model.createData()


class Mapping:
    """Our coordinates (file order) <-> pinocchio's configuration and velocity vectors."""

    def __init__(self, sys_, model):
        n = sys_.nu
        self.n = n
        self.joints = [model.joints[model.getJointId(v.name)] for v in sys_.states[:n]]
        assert all(model.existJointName(v.name) for v in sys_.states[:n])
        self.model = model
        self.vi = [j.idx_v for j in self.joints]

    def q(self, q):
        qp = pin.neutral(self.model)
        for k, j in enumerate(self.joints):
            if j.nq == 2:          # a continuous joint: (cos, sin)
                qp[j.idx_q:j.idx_q + 2] = [np.cos(q[k]), np.sin(q[k])]
            else:
                qp[j.idx_q] = q[k]
        return qp

    def v(self, v):
        out = np.zeros(self.model.nv)
        out[self.vi] = v
        return out


def rel(ours, theirs):
    return float(np.max(np.abs(np.asarray(ours) - theirs)) / max(np.max(np.abs(theirs)), 1e-300))


def states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n),
               rng.uniform(-5, 5, n))


def no_damping(sys_):
    return sys_.params(**{p.name: 0.0 for p in sys_.parameters if p.name.endswith("_damping")})


@pytest.mark.parametrize("backend", ["recursive", "energy"])
@pytest.mark.parametrize("name,locked", CASES, ids=[c[0] for c in CASES])
def test_mass_matrix_inverse_and_forward_dynamics_equal_pinocchio(name, locked, backend):
    path = robot(name)
    sys_ = from_urdf(path, locked=locked, backend=backend)
    model, data = pinocchio_model(path, locked)
    mp = Mapping(sys_, model)
    assert mp.n == model.nv
    p = no_damping(sys_)
    ID = sys_.extras["inverse_dynamics_recursive" if backend == "recursive" else
                    "inverse_dynamics"]
    worst = [0.0, 0.0, 0.0]
    for q, qd, qdd, u in states(mp.n, 17):
        qp, vp = mp.q(q), mp.v(qd)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        worst[0] = max(worst[0], rel(sys_.extras["mass_matrix"](q, p), M[np.ix_(mp.vi, mp.vi)]))
        tau = pin.rnea(model, data, qp, vp, mp.v(qdd))[mp.vi]
        worst[1] = max(worst[1], rel(np.asarray(ID(q, qd, qdd, p)).ravel(), tau))
        a = pin.aba(model, data, qp, vp, mp.v(u))[mp.vi]
        worst[2] = max(worst[2], rel(sys_.rhs(np.r_[q, qd], u, p)[mp.n:], a))
    assert max(worst) < TOL, f"M, ID, FD relative errors {worst}"


@pytest.mark.parametrize("backend", ["recursive", "energy"])
def test_panda_with_mimic_fingers_equals_pinocchio(backend):
    """The finger joints coupled by <mimic> (8 coordinates); pinocchio's aba refuses mimic
    joints, so forward dynamics is checked against crba \\ (tau - rnea)."""
    path = robot("panda")
    sys_ = from_urdf(path, backend=backend)
    assert sys_.nu == 8
    model, data = pinocchio_model(path, mimic=True)
    mp = Mapping(sys_, model)
    p = no_damping(sys_)
    for q, qd, qdd, u in states(8, 3):
        q[7] = 0.02 + 0.01 * np.tanh(q[7])     # fingers inside their travel
        qp, vp = mp.q(q), mp.v(qd)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        M = M[np.ix_(mp.vi, mp.vi)]
        assert rel(sys_.extras["mass_matrix"](q, p), M) < TOL
        tau = pin.rnea(model, data, qp, vp, mp.v(qdd))[mp.vi]
        ID = sys_.extras.get("inverse_dynamics_recursive", sys_.extras["inverse_dynamics"])
        assert rel(np.asarray(ID(q, qd, qdd, p)).ravel(), tau) < TOL
        h = pin.rnea(model, data, qp, vp, np.zeros(model.nv))[mp.vi]
        assert rel(sys_.rhs(np.r_[q, qd], u, p)[8:], np.linalg.solve(M, u - h)) < TOL


def test_panda_fmu_derivatives_equal_pinocchio_aba(tmp_path_factory):
    """The FMU (Model Exchange, through fmpy) of the 7-joint arm against aba."""
    from cosim.fmi import build_fmu
    from tests.conftest import TEST_FMU_DIR
    from tests.fmu_me import MEDerivatives
    path = robot("panda")
    sys_ = from_urdf(path, locked=PANDA_LOCKED, name="panda_arm")
    fmu = build_fmu(sys_, TEST_FMU_DIR)
    f = MEDerivatives(fmu)
    model, data = pinocchio_model(path, PANDA_LOCKED)
    mp = Mapping(sys_, model)
    # URDF damping is in the FMU: pinocchio's aba has none, so it gets tau = u - c q'
    c = np.array([sys_.parameters[sys_.index("parameters", f"{v.name}_damping")].value
                  for v in sys_.states[:7]])
    assert np.all(c > 0)
    worst = 0.0
    for q, qd, _, u in states(7, 29):
        dx = f(np.r_[q, qd], u)
        np.testing.assert_array_equal(dx[:7], qd)
        a = pin.aba(model, data, mp.q(q), mp.v(qd), mp.v(u - c * qd))[mp.vi]
        worst = max(worst, rel(dx[7:], a))
    f.close()
    assert worst < TOL
