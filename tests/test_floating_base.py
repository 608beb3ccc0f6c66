"""Floating base (--floating-base, Assembly.floating_base): legged robots of
example-robot-data in free fall against pinocchio's aba with a free-flyer root at 20 random
states each, their momentum in free fall over 1 s (pinocchio's centroidal momentum of our
trajectory: the angular part conserved, the linear part growing by m g t), the quaternion
kept at unit length, and the FMU (fmpy, Model Exchange) against the System."""
import numpy as np
import pytest

from cosim.fmi.__main__ import main
from cosim.modeling.multibody.robot_data import cache_dir, missing_reason
from cosim.modeling.multibody.urdf import URDFError, from_urdf

pin = pytest.importorskip("pinocchio")

ROBOTS = ["solo_description/robots/solo.urdf", "solo_description/robots/solo12.urdf",
          "talos_data/robots/talos_reduced.urdf"]


def robot_file(rel):
    p = cache_dir() / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / rel
    if not p.is_file():
        pytest.skip(missing_reason())
    return p


class Pin:
    """pinocchio's free-flyer model and our state x = [q; q'; p; quat(w,x,y,z); v; w] in its
    (q, v) (quaternion x, y, z, w; v = [linear; angular] in the base's axes)."""

    def __init__(self, path, sys_):
        self.model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.n = n = sys_.nu
        names = [v.name for v in sys_.states]
        assert names[2 * n:] == [f"base_{k}" for k in ("x", "y", "z", "qw", "qx", "qy", "qz",
                                                       "vx", "vy", "vz", "wx", "wy", "wz")]
        self.joints = [self.model.joints[self.model.getJointId(j)] for j in names[:n]]
        assert self.model.nv == n + 6

    def qv(self, x):
        n = self.n
        q, v = np.zeros(self.model.nq), np.zeros(self.model.nv)
        q[:3], q[3:7] = x[2 * n:2 * n + 3], np.r_[x[2 * n + 4:2 * n + 7], x[2 * n + 3]]
        v[:6] = x[2 * n + 7:2 * n + 13]
        for k, j in enumerate(self.joints):
            q[j.idx_q], v[j.idx_v] = x[k], x[n + k]
        return q, v

    def tau(self, u):
        t = np.zeros(self.model.nv)
        for k, j in enumerate(self.joints):
            t[j.idx_v] = u[k]
        return t


def random_state(rng, n):
    quat = rng.normal(size=4)
    return np.r_[rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, 3),
                 quat / np.linalg.norm(quat), rng.uniform(-1, 1, 6)]


@pytest.mark.parametrize("rel", ROBOTS, ids=[r.split("/")[-1] for r in ROBOTS])
def test_free_fall_equals_pinocchio_aba_with_a_free_flyer(rel):
    path = robot_file(rel)
    sys_ = from_urdf(path, floating_base=True)
    P = Pin(path, sys_)
    n = P.n
    p0 = sys_.params(**{p.name: 0.0 for p in sys_.parameters
                        if p.name.endswith(("_damping", "_friction"))})
    lim = np.array([np.inf if v.max is None else v.max for v in sys_.inputs])
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(20):
        x = random_state(rng, n)
        u = np.clip(rng.uniform(-1, 1, n), -lim, lim)
        dx = sys_.rhs(x, u, p0)
        q, v = P.qv(x)
        a = pin.aba(P.model, P.data, q, v, P.tau(u))
        theirs = np.r_[[a[j.idx_v] for j in P.joints], a[:6]]
        ours = np.r_[dx[n:2 * n], dx[2 * n + 7:]]
        worst = max(worst, float(np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs))))
        # the pose's rates: p' = R v, quat' = 1/2 quat (x) (0, w)
        pin_dq = pin.integrate(P.model, q, 1e-7 * v)
        np.testing.assert_allclose(dx[2 * n:2 * n + 3], (pin_dq[:3] - q[:3]) / 1e-7,
                                   rtol=1e-5, atol=1e-6)
    assert worst < 1e-12, worst


def test_momentum_in_free_fall_over_one_second():
    path = robot_file("solo_description/robots/solo12.urdf")
    sys_ = from_urdf(path, floating_base=True)
    P = Pin(path, sys_)
    n = P.n
    p0 = sys_.params(**{p.name: 0.0 for p in sys_.parameters
                        if p.name.endswith(("_damping", "_friction"))})
    x0 = random_state(np.random.default_rng(9), n)
    t = np.linspace(0, 1, 21)
    res = sys_.simulate(1.0, x0=x0, u=np.zeros(n), p=p0, t_eval=t, rtol=1e-11, atol=1e-12)
    assert res.success
    mass = sum(i.mass for i in P.model.inertias)
    h0, drift = None, 0.0
    for k, tk in enumerate(t):
        x = res.y[:, k]
        assert abs(np.linalg.norm(x[2 * n + 3:2 * n + 7]) - 1) < 1e-9       # unit quaternion
        q, v = P.qv(x)
        h = pin.computeCentroidalMomentum(P.model, P.data, q, v)
        if h0 is None:
            h0 = h.copy()
        # linear momentum: m g t (g = -9.81 z); angular momentum about the CoM: conserved
        np.testing.assert_allclose(h.linear, h0.linear + mass * np.array([0, 0, -9.81]) * tk,
                                   atol=1e-7 * (1 + np.linalg.norm(h0.linear)))
        drift = max(drift, float(np.max(np.abs(h.angular - h0.angular))))
        np.testing.assert_allclose(h.angular, h0.angular,
                                   atol=1e-7 * (1 + np.linalg.norm(h0.angular)))
    print(f"angular momentum {np.linalg.norm(h0.angular):.3g} N.m.s, drift {drift:.1e}")
    assert np.linalg.norm(h0.angular) > 0.05         # it spins: the check has content
    assert np.linalg.norm(h.linear - h0.linear) > 10  # and falls (25 N.s after 1 s)


def test_the_floating_base_fmu_gives_the_systems_derivatives(tmp_path):
    from tests.fmu_me import MEDerivatives
    path = robot_file("solo_description/robots/solo.urdf")
    assert main(["--urdf", str(path), "--floating-base", "--name", "solo_free",
                 "--out", str(tmp_path)]) == 0
    sys_ = from_urdf(path, floating_base=True, name="solo_free")
    f = MEDerivatives(tmp_path / "solo_free.fmu")
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = random_state(rng, sys_.nu)
        u = rng.uniform(-1, 1, sys_.nu)
        np.testing.assert_allclose(f(x, u), sys_.rhs(x, u), rtol=1e-12, atol=1e-12)
    f.close()


def test_a_floating_base_needs_the_recursive_back_end():
    path = robot_file("solo_description/robots/solo.urdf")
    with pytest.raises(URDFError, match="floating base needs the recursive"):
        from_urdf(path, floating_base=True, backend="energy")
