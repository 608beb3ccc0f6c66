"""Seed 000: the cart double inverted pendulum with payload, against physics and the paper."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.control import lqr
from cosim.modeling.checks import energy_drift, mass_matrix_extremes, zero_friction
from models import load

# The paper's printed linearisation (section 2.2), gain (eq. 10) and weights.
A_PRINTED = np.array([
    [0, 0, 0, 1, 0, 0],
    [0, 0, 0, 0, 1, 0],
    [0, 0, 0, 0, 0, 1],
    [0, -4.437, 0.338, -0.119, 0.007, 0.022],
    [0, 118.580, -76.521, 0.362, -0.273, 0.180],
    [0, -114.001, 109.224, -0.041, 0.303, -0.215],
])
B_PRINTED = np.array([[0, 0, 0, 0.570, -1.725, 0.196]]).T
K_PRINTED = np.array([36.18, -498.75, 661.54, 37.55, -5.30, 69.36])
Q = [7200, 36, 900, 252, 18, 36]
R = 5.5
TABLE2_M3 = {1: 92.74e-3, 2: 234e-3, 3: 432e-3, 4: 686.5e-3, 5: 997.5e-3}   # kg, R(1)..R(5)


@pytest.fixture(scope="module")
def dip():
    return load("dip_payload")


def test_mass_matrix_is_symmetric_positive_definite(dip):
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(-0.5, 0.5, 1000), rng.uniform(-np.pi, np.pi, (1000, 2))])
    for m3 in (0.0, TABLE2_M3[5]):
        asym, min_eig = mass_matrix_extremes(dip, q, dip.params(m3=m3))
        assert asym < 1e-14
        assert min_eig > 1e-4


def test_energy_is_conserved_without_friction(dip):
    p = zero_friction(dip, ["c1", "c2", "c3"])
    drift, xs = energy_drift(dip, [0.1, 0.1, -0.1, 0, 0, 0], 10.0, p)
    assert np.max(np.abs(xs[:, 1])) > 1.0      # the links really fell and swung
    assert drift < 1e-8


def test_upright_is_an_equilibrium_for_every_payload(dip):
    for m3 in TABLE2_M3.values():
        np.testing.assert_allclose(dip.rhs(np.zeros(6), [0.0], dip.params(m3=m3)), 0, atol=1e-15)
    # ...and any cart position, since nothing depends on y
    np.testing.assert_allclose(dip.rhs([0.3, 0, 0, 0, 0, 0]), 0, atol=1e-15)


def test_printed_A_B_give_the_printed_gain():
    """python-control from the paper's own A, B, Q, R: the printed K, to 0.1 % of |K|.

    Entry by entry, every gain is within 0.1 % except k5 (-5.3066 for the printed -5.30,
    0.12 %: the printed A has only three decimals)."""
    K, _, _ = lqr(A_PRINTED, B_PRINTED, Q, R)
    K = K.ravel()
    assert np.linalg.norm(K - K_PRINTED) / np.linalg.norm(K_PRINTED) < 1e-3
    rel = np.abs(K - K_PRINTED) / np.abs(K_PRINTED)
    assert np.all(rel[[0, 1, 2, 3, 5]] < 1e-3)
    assert rel[4] < 1.5e-3


def test_our_linearisation_reproduces_the_printed_A_and_B_to_their_digits(dip):
    """With link 1 0.37 m and link 2 0.36 m (Table 1's L and L0 swapped, docs/reproduction.md), every
    printed entry of A and B is matched to within one unit of its third decimal, except A[4,6]
    (printed 0.022; the Lagrangian gives -0.0038, a misprint: no reading of Table 1 gives it)."""
    A, B, _, _ = dip.linearize()
    ok = np.ones_like(A, dtype=bool)
    ok[3, 5] = False
    err = np.abs(A - A_PRINTED)
    assert np.all(err[ok] < 1e-3), err
    assert abs(A[3, 5] - (-0.0038)) < 1e-4 and abs(A[3, 5] - A_PRINTED[3, 5]) > 0.02
    assert np.all(np.abs(B - B_PRINTED) < 1e-3), B.ravel()


def test_the_lengths_as_labelled_miss_the_printed_A():
    """The other reading (L = 0.36, L0 = 0.37 as Table 1 labels them) misses the large entries
    by up to 5 %: the swap is what the printed linearisation needs."""
    dip = load("dip_payload")
    A, _, _, _ = dip.linearize(np.zeros(6), [0.0], dip.params(L=0.36, L0=0.37))
    big = np.abs(A_PRINTED) > 1
    rel = np.abs(A - A_PRINTED)[big] / np.abs(A_PRINTED)[big]
    assert rel.max() > 0.03


def test_our_lqr_gain_matches_the_printed_K_entry_by_entry(dip):
    """python-control on our A, B with the paper's Q, R: every entry of eq. (10) within 1 %
    (k5 the largest, 0.6 %)."""
    A, B, _, _ = dip.linearize()
    K, _, E = lqr(A, B, Q, R)
    rel = np.abs(K.ravel() - K_PRINTED) / np.abs(K_PRINTED)
    assert np.all(rel < 0.01), rel
    assert np.all(E.real < 0)


def lqr_run(dip, y0, theta0, phi0, m3, t_end=10.0):
    """Nonlinear plant with u = -K_printed x; stops early if a link falls past 1 rad."""
    p = dip.params(m3=m3)

    def fell(t, x):
        return 1.0 - max(abs(x[1]), abs(x[2]))
    fell.terminal = True
    return solve_ivp(lambda t, x: dip.rhs(x, -K_PRINTED @ x, p), (0, t_end),
                     [y0, theta0, phi0, 0, 0, 0], method="LSODA", rtol=1e-9, atol=1e-11,
                     events=fell, dense_output=True)


def test_printed_gain_balances_the_nonlinear_plant(dip):
    res = lqr_run(dip, 0.1, 0.1, -0.1, TABLE2_M3[3])
    assert res.status == 0
    late = res.sol(np.linspace(6.0, 10.0, 401))
    assert np.max(np.abs(late[1:3])) < 1e-3
    # The cart stays well inside the rail (end stops at +-0.5 m never reached).
    assert np.max(np.abs(res.sol(np.linspace(0, 10, 2001))[0])) < 0.5


@pytest.mark.parametrize("x0, m3, balances", [
    ((0.1, 0.15, -0.15), TABLE2_M3[3], True),
    ((0.1, 0.15, -0.19), TABLE2_M3[3], False),     # the paper: only the tuned ANFIS balances
    ((0.1, 0.05, -0.08), TABLE2_M3[1], True),
    ((0.1, 0.05, -0.08), TABLE2_M3[2], True),
    ((0.1, 0.05, -0.08), TABLE2_M3[3], True),
    ((0.1, 0.05, -0.08), TABLE2_M3[4], True),
    ((0.1, 0.05, -0.08), TABLE2_M3[5], False),     # the paper: LQR fails at R(5)
])
def test_which_cases_the_printed_lqr_balances(dip, x0, m3, balances):
    """What our physics gives (it agrees with the paper's claims). 'Balances' means the
    angles have decayed below 1e-2 rad by 20 s; R(1) is slow (closed-loop decay 0.33 1/s)."""
    res = lqr_run(dip, *x0, m3, t_end=20.0)
    ok = res.status == 0 and np.max(np.abs(res.sol(20.0)[1:3])) < 1e-2
    assert ok == balances


def test_end_stop_event_fires_at_the_rail_ends_only(dip):
    z = dip.z
    p = dip.p0
    L = dip.params()[dip.index("parameters", "rail_half_length")]
    for y, sign in ((0.0, -1), (0.49, -1), (-0.49, -1), (0.51, 1), (-0.51, 1)):
        assert np.sign(float(z([y, 0, 0, 0, 0, 0], [0], p))) == sign
    assert float(z([L, 0, 0, 0, 0, 0], [0], p)) == pytest.approx(0, abs=1e-15)
    # The free dynamics ignore the rail entirely.
    x = np.array([0.2, 0.1, -0.1, 0.3, 0.2, -0.1])
    np.testing.assert_array_equal(dip.rhs(x, [1.0]), dip.rhs(x, [1.0], dip.params(rail_half_length=5)))


@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_end_stop_reset_is_a_rigid_impulse_on_the_cart(dip, e):
    p = dip.params(restitution=e)
    reset = dip.reset[0]
    x = np.array([0.5, 0.2, -0.3, 0.8, 1.5, -2.0])
    after = np.asarray(reset(x, [0], p)).ravel()
    np.testing.assert_array_equal(after[:3], x[:3])           # positions do not jump
    assert after[3] == pytest.approx(-e * x[3], abs=1e-14)    # cart velocity reversed
    # The rail pushes on the cart only: the link momenta dT/dtheta', dT/dphi' are unchanged.
    M = np.asarray(dip.extras["mass_matrix"](x[:3], p))
    dp = M @ (after[3:] - x[3:])
    np.testing.assert_allclose(dp[1:], 0, atol=1e-12)
    T = dip.extras["kinetic_energy"]
    if e == 1.0:
        assert float(T(after, p)) == pytest.approx(float(T(x, p)), rel=1e-12)
    else:
        assert float(T(after, p)) < float(T(x, p))
    # Moving inward at the stop (already bounced): nothing happens.
    inward = x * np.array([1, 1, 1, -1, 1, 1])
    np.testing.assert_array_equal(np.asarray(reset(inward, [0], p)).ravel(), inward)


def test_hybrid_run_bounces_off_the_end_stop_and_loses_the_restitution_energy(dip):
    """Event-driven run (scipy root finding + the model's reset): frictionless, links upright at
    rest, cart sliding at 1 m/s. It reaches the stop at t = 0.5 s exactly (upright is an
    equilibrium in the moving frame); the impact keeps the link momenta and, for a single
    impulse with restitution e, removes (1 - e^2) of the kinetic energy of the relative
    normal motion: T_after = T_before - (1 - e^2) / 2 * y_dot^2 / (M^-1)_yy."""
    from scipy.integrate import solve_ivp

    e = 0.5
    p = dip.params(restitution=e, c1=0, c2=0, c3=0)
    x = np.array([0.0, 0, 0, 1.0, 0, 0])
    T = dip.extras["kinetic_energy"]

    def hit(t, x):
        return float(dip.z(x, [0], p))
    hit.terminal, hit.direction = True, 1
    res = solve_ivp(lambda t, x: dip.rhs(x, [0.0], p), (0, 2), x, method="DOP853",
                    rtol=1e-12, atol=1e-14, events=hit)
    assert res.status == 1 and res.t_events[0][0] == pytest.approx(0.5, abs=1e-9)
    before = res.y_events[0][0]
    after = np.asarray(dip.reset[0](before, [0], p)).ravel()
    Minv_yy = np.linalg.inv(np.asarray(dip.extras["mass_matrix"](before[:3], p)))[0, 0]
    expected_loss = (1 - e ** 2) / 2 * before[3] ** 2 / Minv_yy
    assert float(T(before, p)) - float(T(after, p)) == pytest.approx(expected_loss, rel=1e-9)
    assert after[3] == pytest.approx(-e * before[3])
    assert after[4] != 0                                  # the impact sets the links swinging
    # Right after the reset the cart is at the stop (to the root finder's precision) and
    # moves inward: the indicator decreases, no new event.
    assert float(dip.z(after, [0], p)) == pytest.approx(0, abs=1e-12)
    assert dip.rhs(after, [0.0], p)[0] < 0


def test_a_cart_pushed_against_the_stop_rests_there(dip):
    """A constant outward push (a fallen pendulum's controller): the impulse alone would let
    the cart slip through; the backstop holds it within a few millimetres of the rail end,
    with the spring balancing the push (k * penetration = f)."""
    from scipy.integrate import solve_ivp

    f = 50.0
    p = dip.params(c2=0.5, c3=0.5)      # damp the link swing the push sets off
    L = p[dip.index("parameters", "rail_half_length")]
    k = p[dip.index("parameters", "stop_stiffness")]
    x0 = np.array([0.0, np.pi, np.pi, 0, 0, 0])     # links hanging: no toppling
    res = solve_ivp(lambda t, x: dip.rhs(x, [f], p), (0, 5), x0, method="LSODA",
                    rtol=1e-8, atol=1e-10, dense_output=True)
    y = res.sol(np.linspace(0, 5, 5001))[0]
    assert np.max(y) < L + 0.01
    assert res.sol(5.0)[0] - L == pytest.approx(f / k, rel=0.05)
