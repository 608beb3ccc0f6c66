"""The Furuta pendulum from components against its Lagrangian written out by hand, and its
LQR design against the closed loop it claims."""
import casadi as ca
import numpy as np
import pytest

from cosim.control.designs import load_design
from cosim.modeling import MechanicalModel
from models.furuta import model

Lr, mr, Lp, mp = 0.085, 0.095, 0.129, 0.024
R, kt, Ja, cr, cp = 8.4, 0.042, 4e-6, 5e-4, 3e-5


def hand_written():
    """Arm angle a about z, pendulum angle t from upright about the arm's axis: the pendulum's
    direction is (sin t sin a, -sin t cos a, cos t); its angular velocity in its own axes is
    (t', a' sin t, a' cos t)."""
    mm = MechanicalModel("hand")
    a, ad = mm.coordinate("a")
    t, td = mm.coordinate("t")
    V = mm.input("u[1]", "V")
    mm.kinetic_energy(0.5 * (mr * Lr**2 / 3 + Ja) * ad**2)
    com = ca.vertcat(Lr * ca.cos(a) + Lp / 2 * ca.sin(t) * ca.sin(a),
                     Lr * ca.sin(a) - Lp / 2 * ca.sin(t) * ca.cos(a), Lp / 2 * ca.cos(t))
    v = mm.rate(com)
    J = mp * Lp**2 / 12
    mm.kinetic_energy(0.5 * mp * ca.dot(v, v) + 0.5 * (J * td**2 + J * (ad * ca.sin(t))**2))
    mm.potential_energy(mp * 9.81 * com[2])
    mm.damper(cr, a)
    mm.damper(cp, t)
    mm.force(kt * (V - kt * ad) / R, a)
    return mm.build()


def test_components_equal_the_hand_written_lagrangian():
    comp, hand = model(), hand_written()
    rng = np.random.default_rng(11)
    for _ in range(20):
        x, u = rng.uniform(-3, 3, 4), rng.uniform(-10, 10, 1)
        np.testing.assert_allclose(comp.rhs(x, u), hand.rhs(x, u), rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(comp.extras["mass_matrix"](x[:2], comp.p0),
                                   hand.extras["mass_matrix"](x[:2], hand.p0), rtol=1e-13)
        for Ac, Ah in zip(comp.linearize(x, u)[:2], hand.linearize(x, u)[:2]):   # A, B
            np.testing.assert_allclose(Ac, Ah, rtol=1e-9, atol=1e-9)


def test_upright_is_unstable_and_the_lqr_design_stabilises_it():
    plant = model()
    A, B, _, _ = plant.linearize()
    assert np.max(np.linalg.eigvals(A).real) > 10          # the pendulum falls (~12 rad/s)
    d = load_design("furuta_lqr")
    K = np.asarray(d["K"])
    E = np.sort_complex(np.linalg.eigvals(A - B @ K))
    claimed = np.sort_complex(np.asarray(d["closed_loop_eigenvalues"]["real"])
                              + 1j * np.asarray(d["closed_loop_eigenvalues"]["imag"]))
    np.testing.assert_allclose(E, claimed, rtol=1e-8)
    assert np.max(E.real) < -1


@pytest.mark.parametrize("tilt_deg", [10.0])
def test_lqr_catches_the_pendulum_in_the_casadi_model(tilt_deg):
    """Closed loop on the System itself (no FMU): from 10 deg the pendulum comes upright."""
    plant = model()
    K = np.asarray(load_design("furuta_lqr")["K"])
    x0 = [0.0, np.radians(tilt_deg), 0.0, 0.0]
    res = plant.simulate(5.0, x0=x0, u=lambda t, x: -K @ x, t_eval=np.linspace(0, 5, 501))
    assert np.max(np.abs(res.y[1])) <= np.radians(tilt_deg) + 1e-9
    assert abs(res.y[1, -1]) < 1e-4 and abs(res.y[0, -1]) < 1e-3
