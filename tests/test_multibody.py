"""The multibody components: physics invariants, agreement with hand-written Lagrangians, the
recursive back-end against the energy route, end-stop impulses, motors, clear errors."""
import casadi as ca
import numpy as np
import pytest

from cosim.modeling import GRAVITY, MechanicalModel, ModelError
from cosim.modeling.checks import energy_drift, mass_matrix_extremes
from cosim.modeling.multibody import (Assembly, Param, body, connect, dc_motor, effort,
                                      end_stop, joint_sensor, point_mass, position_sensor,
                                      prismatic, revolute, spring_damper)

RNG = np.random.default_rng(17)


def spatial_chain(backend="energy", damping=0.0):
    """A 3-D tree: skew axes, offsets with rotations, full inertia tensors, a branch."""
    a = Assembly("chain")
    f1 = revolute(a.world, "j1", axis="z", origin=(0.0, 0.0, 0.3))
    body(f1, "b1", mass=1.2, com=(0.05, 0.0, 0.1), inertia=(0.02, 0.001, 0.002, 0.03, 0.0015, 0.01))
    f2 = revolute(f1, "j2", axis=(0.0, 1.0, 0.2), origin=(0.1, 0.0, 0.2), rpy=(0.3, -0.2, 0.5))
    body(f2, "b2", mass=0.8, com=(0.2, 0.01, 0.0), inertia=(0.004, 0.02, 0.021))
    f3 = prismatic(f2, "j3", axis="x", origin=(0.4, 0.0, 0.0))
    body(f3, "b3", mass=0.3, com=(0.0, 0.05, 0.0), inertia=(1e-3, 2e-3, 2e-3))
    f4 = revolute(f1, "j4", axis="x", origin=(-0.1, 0.05, 0.2))      # a branch on link 1
    point_mass(f4, "p4", 0.5, at=(0.0, 0.0, -0.3))
    for j in (f1, f2, f3, f4):
        spring_damper(j.joint, damping=damping)
        effort(j.joint)
    return a.build(backend)


def random_states(sys, n=20, scale=1.5):
    return [RNG.uniform(-scale, scale, sys.nx) for _ in range(n)]


def test_mass_matrix_symmetric_positive_definite():
    sys = spatial_chain()
    qs = [x[:4] for x in random_states(sys)]
    asym, min_eig = mass_matrix_extremes(sys, qs)
    assert asym < 1e-14
    assert min_eig > 1e-4


def test_energy_is_conserved_without_damping():
    sys = spatial_chain()
    drift, _ = energy_drift(sys, [0.3, 1.0, 0.1, -0.5, 1.0, -0.5, 0.2, 2.0], 3.0)
    assert drift < 1e-8


def test_damping_dissipates_exactly_the_rayleigh_power():
    """dE/dt = -2 D for a viscous damper (the power of the Rayleigh function)."""
    sys = spatial_chain(damping=0.2)
    for x in random_states(sys, 5):
        xd = sys.rhs(x)
        E = sys.extras["energy"]
        h = 1e-6
        dE = (float(E(x + h * xd, sys.p0)) - float(E(x - h * xd, sys.p0))) / (2 * h)
        D = float(sys.extras["dissipation"](x, sys.p0))
        assert dE == pytest.approx(-2 * D, rel=1e-6, abs=1e-9)


def test_compound_pendulum_period():
    """A rod of length l hanging from one end: small-oscillation period 2 pi sqrt(2 l / 3 g)."""
    l, m = 0.8, 0.4
    a = Assembly("rod")
    f = revolute(a.world, "pivot", axis="y")
    body(f, "rod", mass=m, com=(0, 0, -l / 2), inertia=(m * l * l / 12, m * l * l / 12, 0.0))
    sys = a.build()
    A = sys.linearize()[0]
    period = 2 * np.pi / np.max(np.abs(np.linalg.eigvals(A).imag))
    assert period == pytest.approx(2 * np.pi * np.sqrt(2 * l / (3 * GRAVITY)), rel=1e-12)


def hand_double_pendulum(absolute):
    """Textbook planar double pendulum (x-z plane, z up), rods with inertia, by hand."""
    mm = MechanicalModel("hand")
    t1, _ = mm.coordinate("t1")
    t2, _ = mm.coordinate("t2")
    a1, a2 = t1, (t2 if absolute else t1 + t2)
    l1, c1, c2, m1, m2, J1, J2 = 0.5, 0.2, 0.3, 1.1, 0.7, 0.02, 0.03
    mm.body(m1, (c1 * ca.sin(a1), -c1 * ca.cos(a1)), angle=a1, inertia=J1)
    mm.body(m2, (l1 * ca.sin(a1) + c2 * ca.sin(a2), -l1 * ca.cos(a1) - c2 * ca.cos(a2)),
            angle=a2, inertia=J2)
    return mm.build()


def component_double_pendulum(absolute, backend="energy"):
    a = Assembly("dp")
    f1 = revolute(a.world, "t1", axis="y")
    body(f1, "link1", mass=1.1, com=(0, 0, -0.2), inertia=(0.01, 0.02, 0.005))
    f2 = revolute(f1, "t2", axis="y", origin=(0, 0, -0.5), absolute=absolute)
    body(f2, "link2", mass=0.7, com=(0, 0, -0.3), inertia=(0.01, 0.03, 0.005))
    return a.build(backend)


@pytest.mark.parametrize("absolute", [False, True])
def test_double_pendulum_equals_the_hand_written_lagrangian(absolute):
    """Rotation about +y takes +z to +x: a hanging link at angle t has its centre at
    (c sin t, -c cos t) in (x, z), exactly the hand-written positions."""
    hand, comp = hand_double_pendulum(absolute), component_double_pendulum(absolute)
    for x in random_states(comp, 20, 3.0):
        np.testing.assert_allclose(comp.rhs(x), hand.rhs(x), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(comp.extras["mass_matrix"](x[:2], comp.p0),
                                   hand.extras["mass_matrix"](x[:2], hand.p0), rtol=1e-13)
        A1, A2 = comp.linearize(x)[0], hand.linearize(x)[0]
        np.testing.assert_allclose(A1, A2, rtol=1e-10, atol=1e-10)


def test_recursive_back_end_equals_the_energy_route():
    e, r = spatial_chain("energy", damping=0.1), spatial_chain("recursive", damping=0.1)
    for x in random_states(e):
        u = RNG.uniform(-2, 2, e.nu)
        np.testing.assert_allclose(r.rhs(x, u), e.rhs(x, u), rtol=1e-10, atol=1e-11)
        qdd = RNG.uniform(-2, 2, 4)
        np.testing.assert_allclose(
            np.asarray(r.extras["inverse_dynamics_recursive"](x[:4], x[4:], qdd, r.p0)),
            np.asarray(e.extras["inverse_dynamics"](x[:4], x[4:], qdd, e.p0)),
            rtol=1e-10, atol=1e-11)


def test_recursive_back_end_refuses_absolute_angles():
    with pytest.raises(ModelError, match="absolute angle"):
        component_double_pendulum(True, "recursive")


def test_dc_motor_on_a_flywheel_matches_the_motor_equation():
    """J_tot w' = N kt (V - ke N w) / R with J_tot = J + N^2 J_a."""
    J, R, kt, ke, N, Ja = 0.05, 2.0, 0.03, 0.04, 20.0, 1e-5
    a = Assembly("drive")
    f = revolute(a.world, "shaft", axis="z")
    body(f, "wheel", mass=1.0, inertia=(0.01, 0.01, J))
    dc_motor(f.joint, resistance=R, torque_constant=kt, back_emf=ke, gear=N, armature_inertia=Ja)
    for backend in ("energy", "recursive"):
        sys = a.build(backend) if backend == "energy" else _drive(J, R, kt, ke, N, Ja)
        w, V = 3.0, 12.0
        expected = N * kt * (V - ke * N * w) / R / (J + N * N * Ja)
        assert sys.rhs([0.2, w], [V])[1] == pytest.approx(expected, rel=1e-13)


def _drive(J, R, kt, ke, N, Ja):
    a = Assembly("drive")
    f = revolute(a.world, "shaft", axis="z")
    body(f, "wheel", mass=1.0, inertia=(0.01, 0.01, J))
    dc_motor(f.joint, resistance=R, torque_constant=kt, back_emf=ke, gear=N, armature_inertia=Ja)
    return a.build("recursive")


def cart_pendulum(e=0.5):
    a = Assembly("cart")
    cart = prismatic(a.world, "y", axis="x")
    body(cart, "cart", mass=1.5)
    link = revolute(cart, "theta", axis="y")
    body(link, "link", mass=0.3, com=(0, 0, 0.25), inertia=(0.003, 0.003, 0.0))
    end_stop(cart.joint, lower=-0.5, upper=0.5, restitution=e)
    return a.build()


@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_end_stop_impulse_reverses_the_joint_rate_through_the_mass_matrix(e):
    sys = cart_pendulum(e)
    names = [ev.name for ev in sys.events]
    assert names == ["y_stop_upper", "y_stop_lower"]
    reset = sys.reset[0]
    for _ in range(10):
        x = np.concatenate([[0.5], RNG.uniform(-1, 1, 1), [RNG.uniform(0.1, 2)],
                            RNG.uniform(-2, 2, 1)])
        xp = np.asarray(reset(x, [], sys.p0)).ravel()
        assert xp[2] == pytest.approx(-e * x[2], rel=1e-12, abs=1e-14)
        # the impulse acts on the cart coordinate only: M dq' is along e_y
        M = np.asarray(sys.extras["mass_matrix"](x[:2], sys.p0))
        dp = M @ (xp[2:] - x[2:])
        assert abs(dp[1]) < 1e-12 * abs(dp[0])
        T0 = float(sys.extras["kinetic_energy"](x, sys.p0))
        T1 = float(sys.extras["kinetic_energy"](xp, sys.p0))
        if e == 1.0:
            assert T1 == pytest.approx(T0, rel=1e-12)
        else:
            assert T1 < T0
        # moving away from the stop: no reset
        x[2] = -x[2]
        np.testing.assert_array_equal(np.asarray(reset(x, [], sys.p0)).ravel(), x)


def test_sensors_and_namespaced_parameters():
    a = Assembly("arm")
    f = revolute(a.world, "shoulder", axis="y", origin=(0, 0, 0.1))
    point_mass(f, "tip", Param(0.2, tunable=True), at=(0, 0, -0.4))
    position_sensor(f, "tip", at=(0, 0, -0.4))
    joint_sensor(f.joint, "shoulder_angle")
    sys = a.build()
    names = [p.name for p in sys.parameters]
    assert names == ["shoulder_origin_z", "tip_m", "tip_pos_z"]
    assert sys.parameters[1].tunable and sys.parameters[1].unit == "kg"
    y = dict(zip([v.name for v in sys.outputs], sys.output([0.7, 0.3])))
    assert y["tip_x"] == pytest.approx(-0.4 * np.sin(0.7), rel=1e-15)
    assert y["tip_z"] == pytest.approx(0.1 - 0.4 * np.cos(0.7), rel=1e-15)
    assert y["shoulder_angle_dot"] == pytest.approx(0.3)


def test_kinematic_loops_and_bad_declarations_are_refused():
    a = Assembly("a")
    f = revolute(a.world, "j", axis="z")
    with pytest.raises(ModelError, match="kinematic loop"):
        connect(f, a.world)
    with pytest.raises(ModelError, match="needs a Frame"):
        revolute("world", "k", axis="z")
    with pytest.raises(ModelError, match="two joints named 'j'"):
        revolute(f, "j", axis="z")
    with pytest.raises(ModelError, match="not positive semi-definite"):
        body(f, "bad", mass=1.0, inertia=(1.0, -1.0, 1.0))
    with pytest.raises(ModelError, match="lower 1.0 > upper -1.0"):
        end_stop(f.joint, lower=1.0, upper=-1.0)


def test_recursive_back_end_refuses_kinetic_energy_it_cannot_see():
    """A rotor on a moving carrier is not a body: the recursive route says so (the energy
    route includes it)."""
    from cosim.modeling.multibody import rotor_inertia

    def build(backend):
        a = Assembly("wheel_on_arm")
        arm = revolute(a.world, "arm", axis="y")
        body(arm, "arm", mass=1.0, com=(0, 0, -0.3), inertia=(0.01, 0.01, 0.01))
        wheel = revolute(arm, "wheel", axis="y", origin=(0, 0, -0.5))
        body(wheel, "hub", mass=0.1, inertia=(1e-4, 1e-4, 1e-4))
        rotor_inertia(wheel, 0.02)
        return a.build(backend)
    e = build("energy")
    M = np.asarray(e.extras["mass_matrix"]([0.1, 0.2], e.p0))
    assert M[1, 1] == pytest.approx(1e-4 + 0.02) and M[0, 1] == pytest.approx(1e-4 + 0.02)
    with pytest.raises(ModelError, match="not a body or a joint armature"):
        build("recursive")


def test_planar_chain_with_rotated_body_frames_equals_the_3d_route():
    """Bodies on frames turned relative to the chain (fixed rpy offsets), with inertia that is
    principal about the body's own x: the planar shortcut must use the axis in body axes."""
    from cosim.modeling.multibody import fixed

    def build(turned):
        a = Assembly("turned")
        f1 = revolute(a.world, "j1", axis="y")
        b1 = fixed(f1, "b1", rpy=(0.0, 0.0, np.pi / 2)) if turned else f1
        # about the body's x (turned: the world y, the axis of the chain) it is 0.05
        I = (0.05, 0.02, 0.03) if turned else (0.02, 0.05, 0.03)
        body(b1, "l1", mass=1.0, com=(0, 0, -0.4), inertia=I)
        return a.build()
    x = [0.4, 1.3]
    np.testing.assert_allclose(build(True).extras["mass_matrix"](x[:1], build(True).p0),
                               build(False).extras["mass_matrix"](x[:1], build(False).p0),
                               rtol=1e-14)
    assert float(build(True).extras["mass_matrix"]([0.0], build(True).p0)) == \
        pytest.approx(0.05 + 0.16)


def test_velocity_and_orientation_sensors_are_the_rates_of_the_pose():
    """v = d/dt p and skew(w) = R' R^T, by central differences along q', on a 3-D chain."""
    from cosim.modeling.multibody import orientation_sensor, velocity_sensor
    a = Assembly("sensed")
    f1 = revolute(a.world, "j1", axis="z", origin=(0.0, 0.0, 0.3))
    f2 = revolute(f1, "j2", axis=(0.0, 1.0, 0.3), origin=(0.2, 0.0, 0.1), rpy=(0.2, 0.1, 0.4))
    f3 = prismatic(f2, "j3", axis="x", origin=(0.3, 0.0, 0.0))
    body(f3, "b3", mass=0.5, inertia=(1e-3, 1e-3, 1e-3))
    body(f1, "b1", mass=0.5, inertia=(1e-3, 1e-3, 1e-3))
    tip = (0.1, 0.05, -0.02)
    position_sensor(f3, "tip", at=tip)
    velocity_sensor(f3, "tip", at=tip)
    orientation_sensor(f3, "tip")
    sys_ = a.build()
    names = [v.name for v in sys_.outputs]

    def out(x, key):
        y = sys_.output(x)
        return np.array([y[names.index(k)] for k in key])
    pos = ["tip_x", "tip_y", "tip_z"]
    vel = ["tip_vx", "tip_vy", "tip_vz"]
    ang = ["tip_wx", "tip_wy", "tip_wz"]
    Rk = [f"tip_R[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
    h = 1e-6
    for x in random_states(sys_, 5):
        q, qd = x[:3], x[3:]
        xp, xm = np.r_[q + h * qd, qd], np.r_[q - h * qd, qd]
        np.testing.assert_allclose(out(x, vel), (out(xp, pos) - out(xm, pos)) / (2 * h),
                                   rtol=1e-7, atol=1e-8)
        R = out(x, Rk).reshape(3, 3)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        Rd = (out(xp, Rk) - out(xm, Rk)).reshape(3, 3) / (2 * h)
        W = Rd @ R.T
        w = out(x, ang)
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, rtol=1e-7, atol=1e-8)
