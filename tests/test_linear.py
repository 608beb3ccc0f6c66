"""cosim.control.linear: LQR/LQI/ZOH designs against independent computations and the papers."""
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

from cosim.control import DesignError, augment, dlqr, lqi, lqr, reduction, sampled_spectral_radius, zoh
from models import load

DIP_Q = [7200, 36, 900, 252, 18, 36]
DIP_R = 5.5
COAX_LQ_Q, COAX_LQ_R = [1, 90, 150, 1, 1, 1, 130, 1], [70, 15, 70]


def coaxial_integrated_outputs():
    """Seed 002 eq. 23: integrators on the body-3 absolute angle (x3) and the wheel speed (x8)."""
    C = np.zeros((2, 8))
    C[0, 2] = 1.0
    C[1, 7] = 1.0
    return C


@pytest.fixture(scope="module")
def dip_ab():
    A, B, _, _ = load("dip_payload").linearize()
    return A, B


@pytest.fixture(scope="module")
def coax_ab():
    A, B, _, _ = load("coaxial_arm").linearize()
    return A, B


def test_lqr_solves_the_riccati_equation_of_scipy(dip_ab):
    A, B = dip_ab
    K, S, E = lqr(A, B, DIP_Q, DIP_R)
    P = sla.solve_continuous_are(A, B, np.diag(DIP_Q), np.array([[DIP_R]]))
    np.testing.assert_allclose(S, P, rtol=1e-8)
    np.testing.assert_allclose(K, np.array([[1 / DIP_R]]) @ B.T @ P, rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ K)),
                               rtol=1e-8)


def test_zoh_matches_scipy_cont2discrete(coax_ab):
    A, B = coax_ab
    Ad, Bd = zoh(A, B, 1e-3)
    Ad2, Bd2, *_ = cont2discrete((A, B, np.eye(8), np.zeros((8, 3))), 1e-3, method="zoh")
    np.testing.assert_allclose(Ad, Ad2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, Bd2, rtol=1e-9, atol=1e-12)


def test_dlqr_tends_to_the_continuous_design_as_the_period_shrinks(dip_ab):
    A, B = dip_ab
    K, _, _ = lqr(A, B, DIP_Q, DIP_R)
    errors = [np.abs(dlqr(A, B, DIP_Q, DIP_R, T)[0] - K).max() / np.abs(K).max()
              for T in (1e-2, 1e-3, 1e-4, 1e-5)]
    assert errors[-1] < 1e-3
    # First order in T: each decade of period divides the gap by about ten.
    assert all(5 < a / b < 20 for a, b in zip(errors, errors[1:]))


def test_dlqr_eigenvalues_are_those_of_the_sampled_loop(coax_ab):
    A, B = coax_ab
    Kd, _, E = dlqr(A, B, COAX_LQ_Q, COAX_LQ_R, 1e-3)
    Ad, Bd = zoh(A, B, 1e-3)
    np.testing.assert_allclose(np.sort(np.abs(E)), np.sort(np.abs(np.linalg.eigvals(Ad - Bd @ Kd))),
                               rtol=1e-8)
    assert np.max(np.abs(E)) < 1


def test_coaxial_lq_needs_a_fast_sampler_but_a_discrete_design_does_not(coax_ab):
    """docs/reproduction.md (seed 002): the continuous LQ gain through a ZOH is unstable at 1 ms and at 0.1 ms
    (spectral radius 1.31), stable at 50 us; a design for the ZOH at 1 ms is stable."""
    A, B = coax_ab
    K, _, _ = lqr(A, B, COAX_LQ_Q, COAX_LQ_R)
    assert sampled_spectral_radius(A, B, K, 1e-3) > 1
    assert sampled_spectral_radius(A, B, K, 1e-4) == pytest.approx(1.311, abs=5e-3)
    assert sampled_spectral_radius(A, B, K, 5e-5) < 1
    Kd, _, _ = dlqr(A, B, COAX_LQ_Q, COAX_LQ_R, 1e-3)
    assert sampled_spectral_radius(A, B, Kd, 1e-3) < 1


def test_dip_lqr_stays_stable_sampled_at_10ms(dip_ab):
    A, B = dip_ab
    K, _, _ = lqr(A, B, DIP_Q, DIP_R)
    assert sampled_spectral_radius(A, B, K, 1e-2) < 1


def test_spectral_radius_agrees_with_a_fine_simulation_of_the_sampled_loop(dip_ab):
    """Independent check: step the hybrid loop with scipy's ZOH and measure the decay."""
    A, B = dip_ab
    K, _, _ = lqr(A, B, DIP_Q, DIP_R)
    T = 0.02
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(6), np.zeros((6, 1))), T, method="zoh")
    x = np.ones(6)
    for _ in range(3000):
        x = Ad @ x - Bd @ (K @ x)
    rate = np.linalg.norm(x) ** (1 / 3000)
    assert rate == pytest.approx(sampled_spectral_radius(A, B, K, T), abs=2e-3)


def test_rate_integrator_is_detected_and_removed():
    """Double integrator with an integrator on the velocity: e + position is constant."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[0.0, 1.0]])
    red = reduction(A, B, C)
    assert red.rate_integrators == (0,)
    Ae, Be = augment(A, B, C)
    ctrb = np.hstack([np.linalg.matrix_power(Ae, i) @ Be for i in range(3)])
    assert np.linalg.matrix_rank(ctrb) == 2            # the stuck mode
    K, S, E = lqi(A, B, C, [1.0, 1.0, 4.0], [1.0])
    # On the subspace e = -position the weight on position is 1 + 4; the gain is split equally.
    Kr, _, _ = lqr(A, B, [5.0, 1.0], [1.0])
    np.testing.assert_allclose(K, [[Kr[0, 0] / 2, Kr[0, 1], -Kr[0, 0] / 2]], rtol=1e-10)
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ Kr)))


def test_lqi_without_rate_integrators_is_plain_lqr_on_the_augmented_plant(dip_ab):
    A, B = dip_ab
    C = np.zeros((1, 6))
    C[0, 0] = 1.0                                       # integrate the cart position
    Q = DIP_Q + [50.0]
    K, S, E = lqi(A, B, C, Q, DIP_R)
    Ae, Be = augment(A, B, C)
    K2, S2, _ = lqr(Ae, Be, Q, DIP_R)
    np.testing.assert_allclose(K, K2, rtol=1e-8)
    np.testing.assert_allclose(S, S2, rtol=1e-8)


def test_discrete_lqi_is_stable_on_its_sample_period(coax_ab):
    A, B = coax_ab
    C = coaxial_integrated_outputs()
    Q, R = [25, 10, 110, 1, 1, 1, 160, 1, 130, 1], [20, 55, 80]
    Kd, _, E = lqi(A, B, C, Q, R, sample_period=1e-3)
    assert np.max(np.abs(E)) < 1
    assert sampled_spectral_radius(A, B, Kd, 1e-3, C_int=C) == pytest.approx(np.max(np.abs(E)),
                                                                           rel=1e-9)
    K, _, _ = lqi(A, B, C, Q, R)
    assert sampled_spectral_radius(A, B, K, 1e-3, C_int=C) > 1


@pytest.mark.parametrize("call, message", [
    (lambda: lqr(np.eye(2), np.ones((2, 1)), [1, 1, 1], 1), "Q must be 2x2"),
    (lambda: lqr(np.eye(2), np.ones((2, 1)), [1, 1], [1, 1]), "R must be 1x1"),
    (lambda: lqr(np.ones((2, 3)), np.ones((2, 1)), [1, 1], 1), "A must be square"),
    (lambda: lqr(np.eye(2), np.ones((3, 1)), [1, 1], 1), "B must have 2 rows"),
    (lambda: zoh(np.eye(2), np.ones((2, 1)), 0.0), "sample period must be a positive"),
    (lambda: lqi(np.eye(2), np.ones((2, 1)), np.ones((1, 3)), [1, 1, 1], 1),
     "C_int must have 2 columns"),
    (lambda: sampled_spectral_radius(np.eye(2), np.ones((2, 1)), np.ones((1, 3)), 1e-3),
     "pass C_int"),
    (lambda: lqr([[np.nan, 0], [0, 1]], np.ones((2, 1)), [1, 1], 1), "A contains NaN"),
])
def test_bad_design_inputs_name_the_argument(call, message):
    with pytest.raises(DesignError, match=message):
        call()
