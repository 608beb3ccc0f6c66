"""Tunable parameters mid-run, and the sampled (zero-order-hold) Co-Simulation law.

A payload mass changed mid-run (Model Exchange in event mode, Co-Simulation between steps)
must give exactly - bit for bit - the trajectory of a fresh run started from that state with
that mass: the FMU may keep no hidden state beyond (t, x, u, p).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.conftest import load_any_system
from tests.fmi_models.harness import CS, ERROR, ME, OK, RawFMU

# (model, tunable mass, value before, value after, start state avoiding end stops)
CASES = [
    ("pendulum", "m", 0.5, 2.0, None),
    ("dip_payload", "m3", 0.432, 0.968, [0.05, 3.04, 3.24, 0.0, 0.3, -0.3]),
    ("trlm", "m3", 3.0, 4.5, [0.175, 0.0, 0.25, 0.0, 0.275, 0.0]),
    ("coaxial_arm", "m_tray", 0.0, 0.8, [0.1, -0.05, 0.08, 0.0, 0.2, 0.0, 0.0, 0.5]),
]
T1, T2 = 0.7, 1.5


def _start(system, x0):
    return system.x0 if x0 is None else np.asarray(x0, dtype=float)


def _me_integrate(f: RawFMU, t0, t1, x0):
    def rhs(t, x):
        assert f.call("fmi2SetTime", t) == OK
        assert f.set_states(x) == OK
        return f.derivatives(len(x))
    sol = solve_ivp(rhs, (t0, t1), x0, method="DOP853", rtol=1e-10, atol=1e-12,
                    t_eval=np.linspace(t0, t1, 41))
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("name,mass,before,after,x0", CASES)
def test_model_exchange_mass_change_in_event_mode_equals_fresh_run(fmu, name, mass, before,
                                                                  after, x0):
    system = load_any_system(name)
    names = [s.name for s in system.states]
    x_start = _start(system, x0)
    run = RawFMU(fmu(name), ME)
    run.init(values={**dict(zip(names, x_start)), mass: before})
    assert run.call("fmi2EnterContinuousTimeMode") == OK
    x1 = _me_integrate(run, 0.0, T1, x_start)[-1]
    assert run.set({mass: after}) != OK  # not in continuous-time mode...
    assert run.call("fmi2EnterEventMode") == OK
    assert run.set({mass: after}) == OK  # ...but at an event
    info = run.new_discrete_states()
    assert not info.valuesOfContinuousStatesChanged
    assert run.call("fmi2EnterContinuousTimeMode") == OK
    continued = _me_integrate(run, T1, T2, x1)
    run.free()

    fresh = RawFMU(fmu(name), ME)
    fresh.init(start=T1, values={**dict(zip(names, x1)), mass: after})
    assert fresh.call("fmi2EnterContinuousTimeMode") == OK
    assert np.array_equal(continued, _me_integrate(fresh, T1, T2, x1))
    fresh.free()
    # and the mass does matter
    same = RawFMU(fmu(name), ME)
    same.init(start=T1, values={**dict(zip(names, x1)), mass: before})
    assert same.call("fmi2EnterContinuousTimeMode") == OK
    assert np.abs(_me_integrate(same, T1, T2, x1) - continued).max() > 1e-4
    same.free()


def _cs_run(f: RawFMU, t, n, h, names):
    out = []
    for _ in range(n):
        assert f.do_step(t, h) == OK, f.last_error()
        t += h
        out.append(f.get(names))
    return t, np.array(out)


@pytest.mark.parametrize("name,mass,before,after,x0", CASES)
def test_co_simulation_mass_change_between_steps_equals_fresh_run(fmu, name, mass, before,
                                                                 after, x0):
    system = load_any_system(name)
    names = [s.name for s in system.states]
    h = system.default_step
    n1, n2 = round(T1 / h), round((T2 - T1) / h)
    run = RawFMU(fmu(name), CS)
    run.init(values={**dict(zip(names, _start(system, x0))), mass: before})
    t1, first = _cs_run(run, 0.0, n1, h, names)
    assert run.set({mass: after}) == OK
    _, continued = _cs_run(run, t1, n2, h, names)
    run.free()

    fresh = RawFMU(fmu(name), CS)
    fresh.init(start=t1, values={**dict(zip(names, first[-1])), mass: after})
    _, again = _cs_run(fresh, t1, n2, h, names)
    fresh.free()
    assert np.array_equal(continued, again)


# -- sampled law in Co-Simulation, continuous law in Model Exchange ----------------------------
KP, KI, TS = 2.0, 30.0, 0.01


def test_co_simulation_runs_the_sampled_law_with_zero_order_hold(fmu):
    f = RawFMU(fmu("sampled_pi"), CS)
    f.init(values={"x[1]": 1.0})
    h, t = 1e-3, 0.0
    assert f.get(["u[1]"]) == [-KP]  # the instant t = 0 is pending: law on the current input
    seen = []
    for k in range(1, 26):
        if k == 4:  # between samples: the output must not change until the next instant
            assert f.set({"x[1]": 5.0}) == OK
            assert f.get(["u[1]"]) == pytest.approx([-KP], abs=0)
        assert f.do_step(t, h) == OK
        t = k * h
        seen.append((t, f.get(["u[1]"])[0], f.get(["z"])[0]))
    # integrator state: one Euler step of Ts per committed sample (x = 1 at t=0, 5 at 0.01, 0.02)
    expected_z = {0.005: TS * 1.0, 0.015: TS * 6.0, 0.025: TS * 11.0}
    for t, u, z in seen:
        for tt, zz in expected_z.items():
            if abs(t - tt) < 1e-12:
                assert z == pytest.approx(zz, rel=1e-14)
    u_at = {round(t, 6): u for t, u, _ in seen}
    assert u_at[0.003] == -KP                         # held from the sample at 0
    assert u_at[0.009] == -KP                         # input changed at 0.003: still held
    assert u_at[0.01] == pytest.approx(-(KP * 5 + KI * TS * 1.0))    # pending at 0.01
    assert u_at[0.015] == u_at[0.01]                  # held
    assert u_at[0.02] == pytest.approx(-(KP * 5 + KI * TS * 6.0))
    f.free()


def test_co_simulation_sampled_law_with_steps_longer_than_the_period(fmu):
    f = RawFMU(fmu("sampled_pi"), CS)
    f.init(values={"x[1]": 1.0})
    assert f.do_step(0.0, 0.055) == OK  # samples at 0, 0.01, ..., 0.05 with the input held
    assert f.get(["z"])[0] == pytest.approx(6 * TS)
    assert f.get(["u[1]"])[0] == pytest.approx(-(KP + KI * 5 * TS))
    f.free()


def test_model_exchange_exposes_the_continuous_law(fmu):
    f = RawFMU(fmu("sampled_pi"), ME)
    f.init(values={"x[1]": 0.5, "r[1]": 0.2})
    assert f.call("fmi2EnterContinuousTimeMode") == OK
    assert f.set_states([0.1]) == OK
    assert f.derivatives(1) == pytest.approx([0.3])
    assert f.get(["u[1]"])[0] == pytest.approx(-(KP * 0.3 + KI * 0.1))
    f.free()


def test_a_state_start_parameter_sets_the_state_and_defaults_do_not_undo_it(fmu):
    """theta_start (fixed parameter) is theta's initial value for tools that bind values to
    parameters only; writing every default after the user's start values (fmpy's
    apply_default_start_values) leaves theta as the user set it."""
    from fmpy import simulate_fmu
    path = str(fmu("dip_payload"))
    for kind in ("ModelExchange", "CoSimulation"):
        a = simulate_fmu(path, fmi_type=kind, stop_time=0.01, output_interval=0.01,
                         start_values={"theta_start": 0.05}, output=["theta"])
        b = simulate_fmu(path, fmi_type=kind, stop_time=0.01, output_interval=0.01,
                         start_values={"theta": 0.05}, apply_default_start_values=True,
                         output=["theta"])
        assert a["theta"][0] == b["theta"][0] == 0.05
        assert np.array_equal(a["theta"], b["theta"])
    f = RawFMU(fmu("dip_payload"), CS)
    f.init()
    assert f.set({"theta_start": 0.3}) == ERROR          # fixed: before initialisation only
    assert "start parameter of state theta" in f.last_error()
    f.free()
