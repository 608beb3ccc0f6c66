"""PID/PD law: derivative filter, output limit with anti-windup, rate references, and the
"modified PID" torque of seed 001 — on a unit mass and on the manipulator model."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.control.laws import Reference
from cosim.control.loop import Loop
from cosim.control.pid import Channel, pid_law, step_metrics
from cosim.modeling import MechanicalModel


def unit_mass():
    mm = MechanicalModel("unit_mass", "1 kg on a frictionless rail")
    s, _ = mm.coordinate("s", "m", "position")
    mm.body(mm.parameter("m", 1.0, "kg", positive=True), (s, 0))
    f = mm.input("u[1]", "N", "force")
    mm.force(f, s)
    return mm.build()


REF = [Reference(0, "position set-point")]


def test_derivative_filter_is_a_first_order_lag_of_the_measured_rate():
    plant = unit_mass()
    tf = 0.05
    ctrl = pid_law("pd", "", plant, [Channel(0, 1, ref=0, kd=1.0, tf=tf)], REF)
    assert [s.name for s in ctrl.states] == ["rate_f[1]"]   # PD: no integrator state
    sol = ctrl.simulate(3 * tf, u=np.array([0.0, 1.0, 0.0]), t_eval=[tf, 3 * tf])
    u = [ctrl.output(sol.y[:, k], np.array([0.0, 1.0, 0.0]))[0] for k in range(2)]
    assert u[0] == pytest.approx(-(1 - np.exp(-1)), rel=1e-8)
    assert u[1] == pytest.approx(-(1 - np.exp(-3)), rel=1e-8)


def _step(tt, v_max=0.5):
    plant = unit_mass()
    ch = Channel(0, 1, ref=0, kp=4.0, ki=4.0, kd=3.0, tt=tt, v_max=v_max)
    loop = Loop(plant, pid_law("pid", "", plant, [ch], REF))
    t = np.linspace(0, 40, 4001)
    X, U = loop.simulate(t, [0.0, 0.0], r=[1.0])
    return t, X, U


def test_output_limit_holds_and_back_calculation_reduces_windup_overshoot():
    t, X, U = _step(tt=0.05)
    _, Xw, Uw = _step(tt=1e6)          # tracking so slow it is no anti-windup at all
    assert np.max(np.abs(U)) <= 0.5 + 1e-12 and np.max(np.abs(Uw)) <= 0.5 + 1e-12
    os_aw = step_metrics(t, X[:, 0], 0.0, 1.0)["overshoot_pct"]
    os_wind = step_metrics(t, Xw[:, 0], 0.0, 1.0)["overshoot_pct"]
    assert os_aw < 0.5 * os_wind
    assert X[-1, 0] == pytest.approx(1.0, abs=1e-4)     # integral action: no offset


def test_rate_reference_tracks_a_speed_without_steady_error():
    plant = unit_mass()
    ch = Channel(0, 1, ref=0, ref_is_rate=True, kp=4.0, kd=4.0)
    loop = Loop(plant, pid_law("pd_rate", "", plant, [ch], [Reference(1, "speed")]))
    X, _ = loop.simulate(np.linspace(0, 10, 101), [0.0, 0.0], r=[0.3])
    assert X[-1, 1] == pytest.approx(0.3, abs=1e-6)
    assert X[-1, 0] == pytest.approx(X[-1, 2], abs=1e-6)   # position follows the integral of r


def test_modified_pid_torque_is_mass_matrix_times_pid_acceleration():
    from models.trlm import model

    plant = model()
    refs = [Reference(2 * i, f"set-point {i}") for i in range(3)]
    kp, kd = [3.0, 5.0, 7.0], [0.5, 1.5, 2.5]
    chans = [Channel(2 * i, 2 * i + 1, ref=i, kp=kp[i], kd=kd[i]) for i in range(3)]
    ctrl = pid_law("mpid", "", plant, chans, refs,
                   acceleration_through=plant.extras["mass_matrix"], coordinates=[0, 2, 4])
    x = np.array([0.3, 0.2, -0.4, 0.1, 0.9, -0.3])
    r = np.array([0.5, 0.1, 0.2])
    u = ctrl.output(ctrl.x0, np.concatenate([x, r]))
    q = x[[0, 2, 4]]
    a = np.array(kp) * (r - q) - np.array(kd) * x[[1, 3, 5]]
    M = np.asarray(plant.extras["mass_matrix"](q, plant.p0))
    assert np.allclose(u, M @ a, rtol=1e-12)


def test_reference_prefilter_is_a_critically_damped_second_order_filter_from_r0():
    """2-DOF PID: x_ref'' = wr^2 (r - x_ref) - 2 wr x_ref', started at r0; the PID acts on
    x_ref - x and its D term on x_ref' - rate."""
    plant = unit_mass()
    wr, r0, r = 4.0, 0.25, 1.0
    ch = Channel(0, 1, ref=0, kp=2.0, kd=3.0, wr=wr, r0=r0)
    ctrl = pid_law("pd_pre", "", plant, [ch], REF)
    assert [s.name for s in ctrl.states] == ["x_ref[1]", "x_ref_dot[1]"]
    assert ctrl.x0[0] == r0
    t = np.array([0.1, 0.5, 1.5])
    uin = np.array([0.0, 0.0, r])
    sol = ctrl.simulate(t[-1], u=uin, t_eval=t, rtol=1e-10, atol=1e-12)
    a = wr * t
    xr = r + (r0 - r) * (1 + a) * np.exp(-a)
    xrd = (r - r0) * wr * a * np.exp(-a)
    assert np.allclose(sol.y[0], xr, rtol=1e-7) and np.allclose(sol.y[1], xrd, rtol=1e-7)
    u = [ctrl.output(sol.y[:, k], uin)[0] for k in range(len(t))]
    assert np.allclose(u, 2.0 * xr + 3.0 * xrd, rtol=1e-7)   # x = rate = 0


def test_committed_trlm_pid_settles_the_papers_step_within_4_s():
    """Seed 001's step (45, 90, -90) -> (90, 30, 30) deg on the full coupled model with the
    modified PID of eq. (21) (no prefilter): every joint within 2 % of its step in less than
    4 s (figs. 5-7). The DE cost (ITAE + torque) ran this step, so this is a fit; the
    multi-step claims (trlm_pid_multistep) are out of sample."""
    from controllers import trlm_pid as decl
    from cosim.control.designs import load_design

    resp = decl.StepResponse()
    gains, v_max = decl.gains_of(load_design("trlm_pid"))
    step = np.abs(np.radians(np.subtract(decl.TARGET_DEG, decl.START_DEG)))
    for m, d in zip(resp.metrics(gains, v_max), step):
        assert m["settling_time"] < 4.0
        assert abs(m["final_error"]) < 0.02 * d         # inside the band at the end


def test_committed_trlm_pid_2dof_meets_its_fit_targets():
    """The 2-DOF variant (prefilter, DE cost on the 0.6 s rise): rise time 0.6 s on every
    joint, no overshoot beyond 0.2 %, settled within 4 s, none of the step left after 2 s."""
    from controllers import trlm_pid_2dof as decl
    from cosim.control.designs import load_design

    resp = decl.StepResponse()
    gains, v_max = decl.gains_of(load_design("trlm_pid_2dof"))
    X, _ = resp.run(gains, v_max)
    for i, m in enumerate(resp.metrics(gains, v_max)):
        assert m["overshoot_pct"] <= 0.2
        assert m["settling_time"] < 4.0
        assert abs(m["rise_time"] - 0.6) <= 0.03
        after = resp.t >= 2.0
        assert np.degrees(np.abs(X[after, 2 * i] - resp.r[i]).max()) < 0.05


def _coaxial_run(name, speed_deg=3.0, t_end=8.0):
    from cosim.control.designs import load_design
    import importlib
    from models.coaxial_arm import model

    plant = model()
    ctrl = importlib.import_module(f"controllers.{name}").system(load_design(name))
    t = np.linspace(0, t_end, 801)
    X, _ = Loop(plant, ctrl).simulate(t, np.zeros(8), r=[0.0, np.radians(speed_deg)])
    return t, X


@pytest.mark.parametrize("name", ["coaxial_arm_lq", "coaxial_arm_lqi", "coaxial_arm_pd"])
def test_coaxial_controllers_keep_the_arm_tip_level_while_driving(name):
    """Seed 002, Fig. 9-11: the wheel-speed set-point 3 deg/s from rest; body 3 (the tray)
    stays within 0.1 deg of level under LQ, LQI and PD."""
    t, X = _coaxial_run(name)
    assert np.abs(np.degrees(X[:, 2])).max() < 0.1
    assert np.degrees(X[-1, 7]) > 1.5               # the robot drives


def test_lqi_lead_over_lq_depends_on_the_settling_band():
    """Seed 002 at 120 deg/s, the claim of scenarios/claims/seed_002.yaml: LQI settles the
    wheel speed 1.7 s (+-0.3 s) sooner than LQ. With the 2 % band (the default) the lead is
    0.9 s and the claim fails; with 5 % it is 1.6 s and holds: the verdict depends on the band,
    which the paper does not state. Independent of the master: casadi integration here."""
    ref = np.radians(120.0)
    t, Xq = _coaxial_run("coaxial_arm_lq", 120.0)
    _, Xi = _coaxial_run("coaxial_arm_lqi", 120.0)
    lead = {b: step_metrics(t, Xq[:, 7], 0.0, ref, band=b)["settling_time"]
            - step_metrics(t, Xi[:, 7], 0.0, ref, band=b)["settling_time"] for b in (0.02, 0.05)}
    assert abs(lead[0.05] - 1.7) <= 0.3, lead
    assert abs(lead[0.02] - 1.7) > 0.3, lead
    assert abs(Xi[-1, 7] - ref) < 1e-3 * ref


def test_pd_sways_body_1_more_than_lq():
    """Seed 002, Fig. 10 at 120 deg/s: the PD (wheel gains fitted to the paper's wheel-speed
    description, nothing about the bodies) sways body 1 more than LQ (14.9 against 11.0 deg).
    Body 2 sways less under our PD, a documented disagreement (scenarios/claims/seed_002.yaml)."""
    t, Xq = _coaxial_run("coaxial_arm_lq", 120.0)
    _, Xp = _coaxial_run("coaxial_arm_pd", 120.0)
    assert np.abs(Xp[:, 0]).max() > 1.2 * np.abs(Xq[:, 0]).max()
