"""The master against fmpy (same FMU, same inputs) and against analytic solutions."""
from __future__ import annotations

import math
import re
import textwrap

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.master import MasterError
from cosim.runner import run_scenario
from tests.master_models import bouncing_ball, build, timed_kick


def scenario(tmp_path, text):
    text = textwrap.dedent(text)
    name = re.search(r"^name: (\S+)", text, re.M).group(1)
    p = tmp_path / f"{name}.yaml"       # a scenario's name equals its file's stem
    p.write_text(text)
    return p


TRLM_X0 = {"th1": 0.175, "th2": 0.25, "th3": 0.275}


def test_me_plant_alone_equals_fmpy(tmp_path, fmu):
    """TRLM free response (nonlinear, undamped): our coupled CVODE vs fmpy.simulate_fmu."""
    path = fmu("trlm")
    p = scenario(tmp_path, f"""
        name: trlm_alone
        stop_time: 3
        step: 0.01
        components:
          plant: {{fmu: {path}, start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        solver: {{rtol: 1.0e-11, atol: 1.0e-12}}
        record: [plant.x]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    ref = simulate_fmu(str(path), stop_time=3, relative_tolerance=1e-11, output_interval=0.01,
                       start_values=TRLM_X0, output=[f"x[{i}]" for i in range(1, 7)],
                       record_events=False)
    assert len(ref) == len(res.time)
    np.testing.assert_allclose(ref["time"], res.time, atol=1e-12)
    for i in range(1, 7):
        err = np.max(np.abs(ref[f"x[{i}]"] - res.signals[f"plant.x[{i}]"]))
        assert err < 1e-6, (i, err)
    # and it moved: a genuinely nonlinear oscillation, not a trivial comparison
    assert np.ptp(res.signals["plant.x[1]"]) > 0.2


def test_me_input_and_time_event_equal_fmpy(tmp_path):
    """A constant input force and the FMU's own time event (kick at t_kick)."""
    path = build("timed_kick")
    p = scenario(tmp_path, f"""
        name: kick_fmpy
        stop_time: 1
        step: 0.01
        components:
          m: {{fmu: {path}}}
        solver: {{rtol: 1.0e-11, atol: 1.0e-12}}
        signals:
          force: {{constant: 0.3, unit: N}}
        connections: [force -> m.u]
        record: ["m.x[1]", "m.x[2]"]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    inp = np.array([(0.0, 0.3), (1.0, 0.3)], dtype=[("time", float), ("u[1]", float)])
    ref = simulate_fmu(str(path), stop_time=1, relative_tolerance=1e-11, output_interval=0.01,
                       input=inp, output=["x[1]", "x[2]"], record_events=False)
    for i in (1, 2):
        assert np.max(np.abs(ref[f"x[{i}]"] - res.signals[f"m.x[{i}]"])) < 1e-6


def test_cs_plant_alone_equals_fmpy_exactly(tmp_path, fmu):
    path = fmu("trlm")
    p = scenario(tmp_path, f"""
        name: trlm_cs
        stop_time: 0.5
        step: 1.0e-3
        components:
          plant: {{fmu: {path}, interface: co-simulation, start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        record: [plant.x]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    ref = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=0.5, output_interval=1e-3,
                       start_values=TRLM_X0, output=[f"x[{i}]" for i in range(1, 7)])
    assert len(ref) == len(res.time)
    for i in range(1, 7):
        assert np.array_equal(ref[f"x[{i}]"], res.signals[f"plant.x[{i}]"]), i
    assert np.ptp(res.signals["plant.x[1]"]) > 0.01


def test_bouncing_ball_state_events_at_analytic_times(tmp_path):
    path = build("bouncing_ball")
    p = scenario(tmp_path, f"""
        name: ball
        stop_time: 2.1
        step: 0.01
        components:
          ball: {{fmu: {path}}}
        solver: {{rtol: 1.0e-12, atol: 1.0e-12}}
        """)
    res = run_scenario(p, progress=False, analyse=False)
    # (the ball leaving the ground right after a bounce is a harmless, state-preserving event)
    hits = [t for t, what in res.events if what.startswith("state event")
            and "no state change" not in what]
    expected = bouncing_ball.impact_times(5)
    assert len(hits) >= 5
    np.testing.assert_allclose(hits[:5], expected, atol=1e-8, rtol=0)
    # the FMU's own counter agrees (6th impact is at 2.20 s), the ball stays above ground
    assert len(hits) == 5 and res.signals["ball.bounce_count"][-1] == 5
    assert np.min(res.signals["ball.x[1]"]) > -1e-9


def test_time_event_of_fmu_and_scenario_event(tmp_path):
    """The FMU's kick at t_kick (nextEventTime) and a scenario input change at 0.5 s."""
    path = build("timed_kick")
    p = scenario(tmp_path, f"""
        name: kick
        stop_time: 1
        step: 0.01
        components:
          m: {{fmu: {path}}}
        solver: {{rtol: 1.0e-11, atol: 1.0e-13}}
        events:
          - at: 0.5
            set: {{"m.u[1]": 2.0}}
        record: ["m.x[1]", "m.x[2]"]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    times = {what.split(":")[0]: t for t, what in res.events}
    assert abs(times["time event"] - timed_kick.T_KICK) < 1e-12
    assert abs(times["scenario event"] - 0.5) < 1e-12
    t = res.time
    x = (timed_kick.X0 + np.where(t > timed_kick.T_KICK, timed_kick.DV * (t - timed_kick.T_KICK), 0)
         + np.where(t > 0.5, 0.5 * (2.0 / 2.0) * (t - 0.5) ** 2, 0))
    assert np.max(np.abs(res.signals["m.x[1]"] - x)) < 1e-8


def _loop(tmp_path, ctrl_iface="model-exchange", extra=""):
    return scenario(tmp_path, f"""
        name: loop
        stop_time: 2
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}}}
          ctrl: {{fmu: {build("gain")}, interface: {ctrl_iface}}}
        solver: {{rtol: 1.0e-11, atol: 1.0e-13}}
        signals:
          ref: {{step: {{at: 0.5, after: 10}}, unit: deg}}
        connections:
          - ref -> ctrl.r[1]
          - ctrl.u -> plant.u
          - plant.x -> ctrl.x
        {extra}
        """)


def test_continuous_loop_with_feedthrough_and_unit_conversion(tmp_path):
    """lag x' = (-x + k u)/tau with u = -K x + r (direct feedthrough, r given in deg)."""
    res = run_scenario(_loop(tmp_path), progress=False, analyse=False)
    t, y = res.time, res.signals["plant.x[1]"]
    tau, k, K = 0.5, 2.0, 1.5
    a = (1 + k * K) / tau
    r = math.radians(10)
    xs = k * r / (1 + k * K)
    ex = np.where(t < 0.5, np.exp(-a * t), xs + (math.exp(-a * 0.5) - xs) * np.exp(-a * (t - 0.5)))
    assert np.max(np.abs(y - ex)) < 1e-7


def test_parameter_event_in_event_mode(tmp_path):
    """The lag's tunable gain k changes at t = 1 s (payload-change style event)."""
    extra = "events:\n          - {at: 1.0, set: {plant.k: 4.0}}"
    res = run_scenario(_loop(tmp_path, extra=extra), progress=False, analyse=False)
    t, y = res.time, res.signals["plant.x[1]"]
    tau, K, r = 0.5, 1.5, math.radians(10)
    a1, a2 = (1 + 2 * K) / tau, (1 + 4 * K) / tau
    xs1, xs2 = 2 * r / (1 + 2 * K), 4 * r / (1 + 4 * K)
    x05 = math.exp(-a1 * 0.5)
    x1 = xs1 + (x05 - xs1) * math.exp(-a1 * 0.5)
    ex = np.where(t < 0.5, np.exp(-a1 * t), xs1 + (x05 - xs1) * np.exp(-a1 * (t - 0.5)))
    ex = np.where(t < 1.0, ex, xs2 + (x1 - xs2) * np.exp(-a2 * (t - 1.0)))
    assert np.max(np.abs(y - ex)) < 1e-7


def test_sampled_controller_is_a_zero_order_hold(tmp_path):
    """Gain as co-simulation at 0.01 s with the ME lag: the exact ZOH discretisation."""
    res = run_scenario(_loop(tmp_path, "co-simulation"), progress=False, analyse=False)
    tau, k, K, h = 0.5, 2.0, 1.5, 0.01
    ad, bd = math.exp(-h / tau), k * (1 - math.exp(-h / tau))
    x = [1.0]
    for i in range(len(res.time) - 1):
        r = math.radians(10) if res.time[i] >= 0.5 - 1e-12 else 0.0
        x.append(ad * x[-1] + bd * (-K * x[-1] + r))
    assert np.max(np.abs(res.signals["plant.x[1]"] - np.array(x))) < 1e-8
    # the controller output is held: piecewise constant, equal to -K x_k + r_k
    u = res.signals["ctrl.u[1]"]
    assert abs(u[10] - (-K * x[9])) < 1e-9 or abs(u[10] - (-K * x[10])) < 1e-9


def test_stateless_me_component_follows_its_input(tmp_path):
    """A model-exchange FMU without states (the static gain) driven by a ramp alone."""
    p = scenario(tmp_path, f"""
        name: gain_only
        stop_time: 1
        step: 0.1
        components:
          g: {{fmu: {build("gain")}}}
        signals:
          ramp: {{ramp: {{start: 0, stop: 1, from: 0, to: 2}}, unit: rad}}
        connections: ["ramp -> g.r[1]"]
        record: [g.u]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    np.testing.assert_allclose(res.signals["g.u[1]"], 2 * res.time, atol=1e-12)


def test_invalid_parameter_value_is_refused_before_the_run(tmp_path):
    """e = 2 is outside the bound the FMU enforces and declares (min/max in its
    modelDescription): refused at load time with the event's line, before any FMU runs."""
    from cosim.scenario.errors import ScenarioError
    p = scenario(tmp_path, f"""
        name: ball_bad
        stop_time: 1
        step: 0.01
        components:
          ball: {{fmu: {build("bouncing_ball")}}}
        events:
          - {{at: 0.2, set: {{ball.e: 2.0}}}}
        """)
    with pytest.raises(ScenarioError, match=r"ball_bad\.yaml:8: ball\.e = 2 is outside its "
                       r"declared range \[0, 1\]$"):
        run_scenario(p, progress=False, analyse=False)


def test_parameter_event_on_a_cosimulation_component(tmp_path):
    """The same k change at t = 1 s on the lag run as co-simulation (set between steps):
    the CS FMU's own integrator then agrees with the exact solution."""
    p = scenario(tmp_path, f"""
        name: cs_event
        stop_time: 2
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}, interface: co-simulation}}
        signals:
          u: {{constant: 0.1, unit: rad}}
        connections: ["u -> plant.u[1]"]
        events:
          - {{at: 1.0, set: {{plant.k: 4.0}}}}
        record: ["plant.x[1]"]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    t, y = res.time, res.signals["plant.x[1]"]
    tau = 0.5
    y1 = 0.2 + (1.0 - 0.2) * math.exp(-1.0 / tau)
    ex = np.where(t <= 1.0, 0.2 + 0.8 * np.exp(-t / tau), 0.4 + (y1 - 0.4) * np.exp(-(t - 1.0) / tau))
    assert np.max(np.abs(y - ex)) < 1e-5
    assert any(w == "scenario event" and abs(te - 1.0) < 1e-12 for te, w in res.events)


def test_cs_with_input_equals_fmpy_exactly(tmp_path):
    """Co-simulation with an input and the FMU's internal time event, same grid as fmpy."""
    path = build("timed_kick")
    p = scenario(tmp_path, f"""
        name: kick_cs
        stop_time: 1
        step: 0.01
        components:
          m: {{fmu: {path}, interface: co-simulation}}
        signals:
          force: {{constant: 0.3, unit: N}}
        connections: [force -> m.u]
        record: ["m.x[1]", "m.x[2]"]
        """)
    res = run_scenario(p, progress=False, analyse=False)
    inp = np.array([(0.0, 0.3), (1.0, 0.3)], dtype=[("time", float), ("u[1]", float)])
    ref = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=1, output_interval=0.01,
                       input=inp, output=["x[1]", "x[2]"])
    for i in (1, 2):
        assert np.array_equal(ref[f"x[{i}]"], res.signals[f"m.x[{i}]"]), i
    assert res.signals["m.x[2]"][-1] > timed_kick.DV      # the kick happened inside the FMU


def test_event_budget_stops_a_storm_and_a_storm_is_announced(tmp_path, monkeypatch, capsys):
    """A 2 ms square wave into the lag's input for 1 s: 1000 time events. With the budget
    lowered to 300 the run stops at the 301st (t = 0.301 s) with one line; the count is said before it starts."""
    import cosim.master.engine as E
    monkeypatch.setattr(E, "MAX_EVENTS", 300)
    monkeypatch.setattr(E, "EVENTS_NOTED", 500)
    p = tmp_path / "storm.yaml"
    p.write_text(textwrap.dedent(f"""
        name: storm
        stop_time: 1
        step: 1.0e-3
        components:
          plant: {{fmu: {build("lag")}, interface: model-exchange}}
        signals:
          sq: {{square: {{low: -1, high: 1, period: 2.0e-3}}, unit: rad}}
        connections: ["sq -> plant.u[1]"]
        """))
    with pytest.raises(MasterError) as e:
        run_scenario(p, progress=True, analyse=False)
    assert "more than 300 events by t = 0.301 s" in str(e.value) and "\n" not in str(e.value)
    assert "1000 time events ahead" in capsys.readouterr().err


def test_progress_lines_estimate_the_time_left(tmp_path):
    """2 s spent for the first 2.5 of 10 s simulated: about 6 s left."""
    import time
    from cosim.master import load_plan
    from cosim.master.engine import Master
    m = Master(load_plan(_loop(tmp_path)), progress=True)
    m._wall0 = time.perf_counter() - 2.0
    line = m.progress_line(0.25 * m.sc.stop_time)
    assert line.startswith(f"  {m.sc.name}: t = ") and "(25 %, about 6 s left)" in line, line
