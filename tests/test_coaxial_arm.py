"""Seed 002: the coaxial two-wheel robot with a two-link arm, against physics and Table 3."""
import casadi as ca
import numpy as np
import pytest

from cosim.control import augment, lqi, lqr
from cosim.modeling import GRAVITY
from cosim.modeling.checks import energy_drift, mass_matrix_extremes, zero_friction
from models import load

FRICTION = ["Cp1", "Cp2", "Cp3", "Cc"]
LQ_Q, LQ_R = [1, 90, 150, 1, 1, 1, 130, 1], [70, 15, 70]
LQI_Q, LQI_R = [25, 10, 110, 1, 1, 1, 160, 1, 130, 1], [20, 55, 80]
# Table 3 of the paper: rows x_e = [x (eq. 6); e_theta123; e_phidot], columns u_p2, u_p3, u_c.
TABLE3 = np.array([
    [-0.2360, -0.0286, -0.4327],
    [0.8946, -0.0286, 0.0112],      # the middle entry repeats the one above: a misprint
    [-0.8573, 2.6679, 0.0214],
    [0.0327, 0.0042, 0.0773],
    [0.0978, 0.0113, -0.0069],
    [0.2135, 0.0322, -0.0034],
    [-0.5762, 1.6674, 0.0049],
    [0.0924, 0.0122, 0.0931],
    [0.5266, -1.5043, 0.0002],
    [-0.0327, -0.0042, -0.0773],
])
MISPRINT = (1, 1)


def integrated_outputs():
    C = np.zeros((2, 8))
    C[0, 2] = 1.0      # body-3 absolute angle theta1 + theta2 + theta3
    C[1, 7] = 1.0      # wheel speed phi'
    return C


@pytest.fixture(scope="module")
def coax():
    return load("coaxial_arm")


@pytest.fixture(scope="module")
def linear(coax):
    A, B, _, _ = coax.linearize()
    return A, B


def test_state_is_the_papers_eq6(coax):
    assert [v.name for v in coax.states] == [
        "theta1", "theta12", "theta123", "wheel_angle",
        "theta1_dot", "theta12_dot", "theta123_dot", "wheel_angle_dot"]
    x = np.array([0.1, 0.3, 0.2, 2.0, -0.1, 0.4, 0.5, 3.0])
    y = dict(zip([v.name for v in coax.outputs], coax.output(x)))
    assert y["theta_tip"] == x[2] and y["phi_dot"] == x[7]
    assert y["theta2"] == pytest.approx(0.2) and y["theta3"] == pytest.approx(-0.1)
    assert y["speed"] == pytest.approx(0.15 * (x[7] + x[4]))


def test_mass_matrix_is_symmetric_positive_definite(coax):
    rng = np.random.default_rng(2)
    q = np.column_stack([rng.uniform(-np.pi, np.pi, (1000, 3)), rng.uniform(-10, 10, 1000)])
    for m_tray in (0.0, 0.8):
        asym, min_eig = mass_matrix_extremes(coax, q, coax.params(m_tray=m_tray))
        assert asym < 1e-14
        assert min_eig > 1e-5


def test_energy_is_conserved_without_friction(coax):
    p = zero_friction(coax, FRICTION)
    drift, xs = energy_drift(coax, [0.3, 0.2, 0.1, 0.0, 0, 0, 0, 0], 10.0, p)
    assert np.max(np.abs(xs[:, 2])) > 1.0           # the arm fell over and swung
    assert drift < 1e-8
    drift, _ = energy_drift(coax, [0.3, 0.2, 0.1, 0.0, 0, 0, 0, 0], 10.0,
                            coax.params(m_tray=0.5, **{n: 0.0 for n in FRICTION}))
    assert drift < 1e-8


def test_standing_is_an_equilibrium_anywhere_on_the_floor(coax):
    for wheel in (0.0, 7.3):
        x = np.zeros(8)
        x[3] = wheel
        np.testing.assert_allclose(coax.rhs(x), 0, atol=1e-15)
        np.testing.assert_allclose(coax.rhs(x, p=coax.params(m_tray=0.8)), 0, atol=1e-15)


def locked_pendulum(coax, p):
    """Arm joints and wheel locked to body 1: q = G s with s = theta1 (absolute angles all
    equal theta1, phi = 0). Returns the 1-DOF inertia, damping and stiffness at rest."""
    G = np.array([[1.0], [1.0], [1.0], [0.0]])
    q, qd = ca.SX.sym("q", 4), ca.SX.sym("qd", 4)
    x = ca.vertcat(q, qd)
    V = coax.extras["potential_energy"](x, p)
    D = coax.extras["dissipation"](x, p)
    at_rest = {"q": np.zeros(4), "qd": np.zeros(4)}
    hessV = ca.Function("hV", [q, qd], [ca.hessian(V, q)[0]])
    hessD = ca.Function("hD", [q, qd], [ca.hessian(D, qd)[0]])
    M = np.asarray(coax.extras["mass_matrix"](np.zeros(4), p))
    K = np.asarray(hessV(at_rest["q"], at_rest["qd"]))
    C = np.asarray(hessD(at_rest["q"], at_rest["qd"]))
    return (G.T @ M @ G).item(), (G.T @ C @ G).item(), (G.T @ K @ G).item()


def test_locked_robot_hangs_like_a_stable_pendulum(coax):
    """Static stability as the paper intends (its eq. 14): the whole robot rolls as one body."""
    pv = dict(zip([q.name for q in coax.parameters], coax.p0))
    m, c, k = locked_pendulum(coax, coax.p0)
    # docs/reproduction.md: Mp1 l1 - Mp2 (d + l2) - Mp3 (d + L2 + l3) = +0.066 kg.m
    assert k / GRAVITY == pytest.approx(0.066, abs=5e-4)
    # Inertia about the floor contact, by hand: each centre of gravity is on the vertical
    # through the contact point, at its height.
    r, d = pv["r"], pv["d"]
    hand = (pv["Mc"] * r ** 2 + pv["Jc"] + pv["Mp1"] * (r - pv["l1"]) ** 2 + pv["Jp1"]
            + pv["Mp2"] * (r + d + pv["l2"]) ** 2 + pv["Jp2"]
            + pv["Mp3"] * (r + d + pv["L2"] + pv["l3"]) ** 2 + pv["Jp3"])
    assert m == pytest.approx(hand, rel=1e-12)
    roots = np.roots([m, c, k])
    assert np.all(roots.real < 0)
    assert np.all(np.abs(roots.imag) > 0)           # it swings
    # Without friction: a pure oscillation, no eigenvalue with positive real part.
    roots0 = np.roots([m, 0.0, k])
    assert np.max(roots0.real) <= 1e-12


def test_lq_closed_loop_is_stable(linear):
    A, B = linear
    K, _, E = lqr(A, B, LQ_Q, LQ_R)
    ev = np.linalg.eigvals(A - B @ K)
    assert np.all(ev.real < 0)
    # docs/reproduction.md: a stiff pole near -23 000 rad/s (body 3's small inertia)
    assert np.min(ev.real) == pytest.approx(-23000, rel=0.02)


def test_lqi_closed_loop_is_stable_except_the_stuck_mode(linear):
    A, B = linear
    C = integrated_outputs()
    K, _, E = lqi(A, B, C, LQI_Q, LQI_R)
    Ae, Be = augment(A, B, C)
    ev = np.linalg.eigvals(Ae - Be @ K)
    stuck = np.abs(ev) < 1e-8
    assert np.count_nonzero(stuck) == 1             # e + phi is constant whatever u does
    assert np.all(ev[~stuck].real < 0)
    np.testing.assert_allclose(np.sort_complex(ev[~stuck]), np.sort_complex(E), rtol=1e-7)
    assert np.min(ev.real) == pytest.approx(-13800, rel=0.02)


def test_lqi_gain_reproduces_table3(linear):
    A, B = linear
    K, _, _ = lqi(A, B, integrated_outputs(), LQI_Q, LQI_R)
    dev = np.abs(K.T - TABLE3)
    others = np.ones_like(dev, dtype=bool)
    others[MISPRINT] = False
    assert np.max(dev[others]) < 1e-3, np.max(dev[others])
    # The misprinted entry: the model gives +0.098 where the table repeats -0.0286.
    assert K.T[MISPRINT] == pytest.approx(0.098, abs=1e-3)
    # The wheel-speed integrator's gain is minus the phi gain (the equal split).
    np.testing.assert_allclose(K[:, 9], -K[:, 3], rtol=1e-12)


def test_table3_needs_cp2_0028_not_the_printed_0004(coax):
    """The identified Cp2 = 0.028 matters: with the text's 0.004 the fit breaks."""
    A, B, _, _ = coax.linearize(p=coax.params(Cp2=0.004))
    K, _, _ = lqi(A, B, integrated_outputs(), LQI_Q, LQI_R)
    dev = np.abs(K.T - TABLE3)
    dev[MISPRINT] = 0
    assert np.max(dev) > 1e-2


def relative_coordinate_model(coax):
    """The parameter fit's own formulation (docs/reproduction.md, seed 002), declared
    independently: Lagrange in the relative coordinates (theta1, theta2, theta3, phi),
    friction and motors on the relative rates."""
    from cosim.modeling import MechanicalModel

    mm = MechanicalModel("coaxial_relative")
    P = {q.name: mm.parameter(q.name, q.value, q.unit) for q in coax.parameters}
    t1, t1d = mm.coordinate("t1")
    t2, t2d = mm.coordinate("t2")
    t3, t3d = mm.coordinate("t3")
    ph, phd = mm.coordinate("ph")
    r, d, L2 = P["r"], P["d"], P["L2"]
    xw = r * (ph + t1)
    s1, c1 = ca.sin(t1), ca.cos(t1)
    s12, c12 = ca.sin(t1 + t2), ca.cos(t1 + t2)
    s123, c123 = ca.sin(t1 + t2 + t3), ca.cos(t1 + t2 + t3)
    mm.body(P["Mc"], (xw, r))
    mm.kinetic_energy(0.5 * P["Jc"] * (phd + t1d) ** 2)
    mm.body(P["Mp1"], (xw - P["l1"] * s1, r - P["l1"] * c1), angle=t1, inertia=P["Jp1"])
    mm.body(P["Mp2"], (xw + d * s1 + P["l2"] * s12, r + d * c1 + P["l2"] * c12),
            angle=t1 + t2, inertia=P["Jp2"])
    mm.body(P["Mp3"], (xw + d * s1 + L2 * s12 + P["l3"] * s123,
                       r + d * c1 + L2 * c12 + P["l3"] * c123), angle=t1 + t2 + t3,
            inertia=P["Jp3"])
    mm.body(P["m_tray"], (xw + d * s1 + L2 * s12 + P["l_tray"] * s123,
                          r + d * c1 + L2 * c12 + P["l_tray"] * c123))
    mm.dissipation(0.5 * (P["Cp1"] * t1d ** 2 + P["Cp2"] * t2d ** 2 + P["Cp3"] * t3d ** 2
                          + P["Cc"] * phd ** 2))
    u = [mm.input(f"u[{i}]") for i in (1, 2, 3)]
    mm.force(P["a_p2"] * u[0], t2)
    mm.force(P["a_p3"] * u[1], t3)
    mm.force(P["a_c"] * u[2], ph)
    return mm.build()


def test_absolute_coordinates_give_the_same_motion_as_the_relative_formulation(coax):
    rel = relative_coordinate_model(coax)
    S = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 0], [0, 0, 0, 1.0]])  # q_abs = S q_rel
    Si = np.linalg.inv(S)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(-2, 2, 8)
        u = rng.uniform(-1, 1, 3)
        p = coax.params(m_tray=rng.uniform(0, 1))
        x_rel = np.concatenate([Si @ x[:4], Si @ x[4:]])
        f_rel = rel.rhs(x_rel, u, p)
        f_abs = coax.rhs(x, u, p)
        np.testing.assert_allclose(f_abs[4:], S @ f_rel[4:], rtol=1e-9, atol=1e-9)
