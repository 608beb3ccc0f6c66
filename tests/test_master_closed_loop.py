"""Closed loops and the DIP end stop against an independent integration of the same equations.

The reference integrates the casadi `System`s of plant and controller directly with scipy
(Radau), with no FMU and no master: a mistake in wiring, ordering, units or event handling
in the master shows up as a difference.
"""
from __future__ import annotations

import re
import textwrap

import numpy as np
from scipy.integrate import solve_ivp

from cosim.fmi import build_fmu
from cosim.runner import run_scenario
from models.dip_payload import model as dip_model
from tests.master_models import OUT


def _write(tmp_path, text):
    text = textwrap.dedent(text)
    name = re.search(r"^name: (\S+)", text, re.M).group(1)
    p = tmp_path / f"{name}.yaml"       # a scenario's name equals its file's stem
    p.write_text(text)
    return p


def test_dip_lqr_loop_equals_direct_integration(tmp_path, fmu):
    import controllers.dip_payload_lqr as lqr
    plant = dip_model()
    ctrl = lqr.system(lqr.design())
    ctrl_fmu = build_fmu(ctrl, OUT)
    p = _write(tmp_path, f"""
        name: dip_check
        stop_time: 3
        step: 0.01
        components:
          plant: {{fmu: {fmu("dip_payload")}, start: {{y: 0.1, theta: 0.1, phi: -0.1}}}}
          ctrl: {{fmu: {ctrl_fmu}}}
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        signals:
          cart_ref: {{constant: 0.05, unit: m}}
        connections:
          - plant.x -> ctrl.x
          - cart_ref -> ctrl.r[1]
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    n = plant.nx
    pp = plant.p0

    def f(t, z):
        x = z[:n]
        u = ctrl.output(z[n:], np.concatenate([x, [0.05]]))
        return np.concatenate([plant.rhs(x, u, pp), ctrl.rhs(z[n:], np.concatenate([x, [0.05]]))])

    x0 = np.zeros(n + ctrl.nx)
    x0[:3] = [0.1, 0.1, -0.1]
    ref = solve_ivp(f, (0, 3), x0, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=res.time)
    for i in range(n):
        err = np.max(np.abs(ref.y[i] - res.signals[f"plant.x[{i + 1}]"]))
        assert err < 1e-6, (i, err)
    # the loop did something: the cart moved towards the 5 cm set-point and the links came up
    assert abs(res.signals["plant.x[1]"][-1] - 0.05) < 0.01
    assert abs(res.signals["plant.x[2]"][-1]) < 0.01


def test_dip_end_stop_is_a_state_event_at_the_right_time(tmp_path, fmu):
    """A constant force drives the cart into the rail end: event time vs scipy's root finder."""
    plant = dip_model()
    F = 6.0
    p = _write(tmp_path, f"""
        name: dip_stop
        stop_time: 1.5
        step: 0.01
        components:
          plant: {{fmu: {fmu("dip_payload")}}}
        solver: {{rtol: 1.0e-11, atol: 1.0e-12}}
        signals:
          push: {{constant: {F}, unit: N}}
        connections: [push -> plant.u]
        record: [plant.x, plant.end_stop_count]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    hits = [t for t, w in res.events if w.startswith("state event")]
    pp = plant.p0
    rail = pp[plant.index("parameters", "rail_half_length")]

    def stop(t, x):
        return x[0] - rail
    stop.terminal = True
    ref = solve_ivp(lambda t, x: plant.rhs(x, [F], pp), (0, 1.5), plant.x0, method="Radau",
                    rtol=1e-12, atol=1e-13, events=stop)
    t_hit = ref.t_events[0][0]
    assert 0.1 < t_hit < 1.5
    assert abs(hits[0] - t_hit) < 1e-8, (hits[0], t_hit)
    assert res.signals["plant.end_stop_count"][-1] >= 1
    # the stop reverses the cart: it never travels beyond the rail end
    assert np.max(res.signals["plant.x[1]"]) < rail + 1e-6


def test_coaxial_lqi_stiff_loop_equals_direct_integration(tmp_path, fmu):
    """The main scenario's loop (pole near -13 800 rad/s): master (CVODE BDF over two FMUs)
    against scipy BDF on the casadi plant and law, through the 120 deg/s pulse start."""
    import math

    import controllers.coaxial_arm_lqi as lqi
    from models.coaxial_arm import model as coax_model
    plant = coax_model()
    ctrl = lqi.system(lqi.design())
    ctrl_fmu = build_fmu(ctrl, OUT)
    p = _write(tmp_path, f"""
        name: coax_check
        stop_time: 4
        step: 0.01
        components:
          plant: {{fmu: {fmu("coaxial_arm")}}}
          ctrl: {{fmu: {ctrl_fmu}}}
        solver: {{rtol: 1.0e-9, atol: 1.0e-11}}
        signals:
          speed: {{pulse: {{low: 0, high: 120, start: 2, stop: 7}}, unit: deg/s}}
          tip: {{constant: 0}}
        connections: ["plant.x -> ctrl.x", "tip -> ctrl.r[1]", "speed -> ctrl.r[2]",
                      "ctrl.u -> plant.u"]
        record: [plant.x]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    n, pp = plant.nx, plant.p0
    w = math.radians(120)

    def f(t, z, on):
        x, xc = z[:n], z[n:]
        cin = np.concatenate([x, [0.0, w if on else 0.0]])
        return np.concatenate([plant.rhs(x, ctrl.output(xc, cin), pp), ctrl.rhs(xc, cin)])

    z0 = np.zeros(n + ctrl.nx)
    t1 = res.time[res.time <= 2.0]
    t2 = res.time[res.time >= 2.0]
    a = solve_ivp(f, (0, 2), z0, method="BDF", rtol=1e-10, atol=1e-12, args=(False,), t_eval=t1)
    b = solve_ivp(f, (2, 4), a.y[:, -1], method="BDF", rtol=1e-10, atol=1e-12, args=(True,),
                  t_eval=t2)
    ref = np.concatenate([a.y[:n], b.y[:n, 1:]], axis=1)
    for i in range(n):
        err = np.max(np.abs(ref[i] - res.signals[f"plant.x[{i + 1}]"]))
        assert err < 1e-6, (i, err)
    assert res.signals["plant.x[8]"][-1] > 0.5      # the wheel did speed up
