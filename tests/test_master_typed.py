"""Typed variables, discrete inputs, FMU-requested termination and the CS restart rule,
against analytic solutions and fmpy, with the hand-written test FMU typed_probe
(tests/fmi_models/c/typed_probe.c: x' = u + ud + k_in + (b_in ? bias : 0) + 0.5 (mode_in - 1),
strict about FMI 2.0's rule that discrete inputs are set only in event/initialisation mode)."""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from tests.fmi_models.c_fmu import build_c_fmu


@pytest.fixture(scope="module")
def probe():
    return build_c_fmu("typed_probe")


def run(tmp_path, text, name=None, engine="c"):
    text = textwrap.dedent(text)
    if name:                       # the file is named after the scenario
        text = re.sub(r"^name: \S+", f"name: {name}", text, count=1, flags=re.M)
    p = tmp_path / (re.search(r"^name: (\S+)", text, re.M).group(1) + ".yaml")
    p.write_text(text)
    return run_scenario(p, progress=False, analyse=False, engine=engine)


ENGINES = pytest.mark.parametrize("engine", ["c", "python"])


def test_typed_connections_use_each_types_accessor(tmp_path, probe):
    """Integer, Boolean, Enumeration, String links, and Integer `count` (value reference 0,
    like Real `x`) into a Real input: the receiver must get the count, never x."""
    res = run(tmp_path, f"""
        name: typed
        stop_time: 1
        step: 0.01
        components:
          src: {{fmu: {probe}, interface: co-simulation,
                 start: {{k_in: 3, b_in: true, mode_in: fast, label_in: hi, x: 2.0}}}}
          dst: {{fmu: {probe}, interface: model-exchange}}
        connections:
          - src.k_out -> dst.k_in
          - src.b_out -> dst.b_in
          - src.mode_out -> dst.mode_in
          - src.label_out -> dst.label_in
          - src.count -> dst.u
        record: [src.x, dst.x, dst.k_in, dst.b_in, dst.mode_in, dst.label_out, dst.u, src.count]
        """)
    # the compiled kernel moves Reals only: typed links run on the Python engine, and say so
    assert res.stats["engine"] == "python" and "connected" in res.stats["engine_note"]
    s, t = res.signals, res.time
    np.testing.assert_allclose(s["src.x"], 2.0 + 5.0 * t, atol=1e-12)   # 3 + bias 1 + 0.5*2
    assert np.all(s["dst.k_in"] == 6) and np.all(s["dst.b_in"] == 0)
    assert np.all(s["dst.mode_in"] == 3)
    assert list(s["dst.label_out"]) == ["seen:seen:hi"] * len(t)
    # u is the Integer count (0), not src.x (2 + 5 t) read through fmi2GetReal
    assert np.all(s["dst.u"] == 0) and np.all(s["src.count"] == 0)
    np.testing.assert_allclose(s["dst.x"], 7.0 * t, atol=1e-9)           # k_in 6 + 0.5*2


def test_dip_payload_integer_output_is_not_the_cart_position(tmp_path, fmu, probe):
    """dip_payload: Real y and Integer end_stop_count (which once shared value reference 0;
    each type has its own range now) are read with their own accessors."""
    plant = fmu("dip_payload")
    res = run(tmp_path, f"""
        name: dip_vr0
        stop_time: 0.2
        step: 0.01
        components:
          plant: {{fmu: {plant}, start: {{y: 0.3}}}}
          p: {{fmu: {probe}, interface: model-exchange}}
        connections: [plant.end_stop_count -> p.k_in]
        record: [plant.y, p.k_in, plant.end_stop_count]
        """)
    assert np.all(np.abs(res.signals["plant.y"]) > 0.1)
    assert np.all(res.signals["p.k_in"] == 0) and np.all(res.signals["plant.end_stop_count"] == 0)


@pytest.mark.parametrize("con, words", [
    ("a.x -> b.k_in", ["cannot connect a.x (Real) to b.k_in (Integer)"]),
    ("a.label_out -> b.u", ["(String)", "Integer/Boolean/Enumeration into Real"]),
    ("a.mode_out -> b.level_in", ["enumeration 'Mode'", "'Level'"]),
    ("wave -> b.ud", ["discrete input", "changes continuously"]),
    ("a.yf -> b.ud", ["discrete input", "is continuous"]),
])
def test_type_rules_refused_at_load_time(tmp_path, probe, con, words):
    p = tmp_path / "bad.yaml"
    p.write_text(textwrap.dedent(f"""
        name: bad
        stop_time: 1
        step: 0.01
        components:
          a: {{fmu: {probe}, interface: model-exchange}}
          b: {{fmu: {probe}, interface: model-exchange}}
        signals:
          wave: {{sine: {{amplitude: 1, frequency: 1}}}}
        connections:
          - {con}
        """))
    with pytest.raises(ScenarioError) as e:
        run_scenario(p, progress=False, analyse=False)
    msg = str(e.value)
    assert msg.startswith(f"{p}:11:"), msg
    for w in words:
        assert w in msg, msg


def test_discrete_input_set_only_at_events_equals_fmpy(tmp_path, probe):
    """A step into the discrete Real input ud: the FMU refuses it in continuous-time mode, so
    the run finishing shows the rule held; one discrete update is counted (the event
    iteration at the step), and x matches fmpy and the analytic ramp."""
    res = run(tmp_path, f"""
        name: disc
        stop_time: 1
        step: 0.01
        components:
          p: {{fmu: {probe}, interface: model-exchange, start: {{k_in: 1}}}}
        signals:
          s: {{step: {{at: 0.505, before: 0, after: 2}}}}
        connections: [s -> p.ud]
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        record: [p.x, p.count, p.ud]
        """)
    t = res.time
    np.testing.assert_allclose(res.signals["p.x"], t + 2 * np.maximum(t - 0.505, 0), atol=1e-9)
    assert res.signals["p.count"][-1] == 1 and res.signals["p.count"][0] == 0
    inp = np.array([(0.0, 0.0), (0.505, 0.0), (0.505, 2.0), (1.0, 2.0)],
                   dtype=[("time", float), ("ud", float)])
    ref = simulate_fmu(str(probe), stop_time=1, output_interval=0.01, input=inp,
                       start_values={"k_in": 1}, output=["x", "count"], record_events=False)
    # (fmpy adds a sample at the event; x is continuous, so compare on our grid)
    np.testing.assert_allclose(np.interp(t, ref["time"], ref["x"]), res.signals["p.x"], atol=1e-9)
    assert ref["count"][-1] == res.signals["p.count"][-1]


@ENGINES
@pytest.mark.parametrize("interface, fmi_type", [("model-exchange", "ModelExchange"),
                                                  ("co-simulation", "CoSimulation")])
def test_fmu_termination_ends_the_run_cleanly_like_fmpy(tmp_path, probe, interface, fmi_type,
                                                        engine):
    res = run(tmp_path, engine=engine, text=f"""
        name: term
        stop_time: 1
        step: 0.01
        components:
          p: {{fmu: {probe}, interface: {interface}, start: {{k_in: 2, t_end: 0.55}}}}
        record: [p.x]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    assert res.failure is None and res.diverged_at is None
    assert res.stats["terminated_at"] == pytest.approx(0.55)
    assert "p " in res.stats["terminated"] + " " and "0.55" in res.stats["terminated"]
    ref = simulate_fmu(str(probe), fmi_type=fmi_type, stop_time=1, output_interval=0.01,
                       start_values={"k_in": 2, "t_end": 0.55}, output=["x"])
    # samples up to the end instant itself, the last valid sample included (as fmpy)
    # (fmpy may list the end instant twice: its grid point and the final sample)
    keep = np.append(np.diff(ref["time"]) > 1e-12, True)
    rt, rx = ref["time"][keep], ref["x"][keep]
    assert res.time[-1] == pytest.approx(0.55, abs=1e-12) and rt[-1] == pytest.approx(0.55)
    assert len(res.time) == len(rt)
    np.testing.assert_allclose(rt, res.time, atol=1e-12)
    np.testing.assert_allclose(rx, res.signals["p.x"], atol=1e-9)


def test_terminating_run_writes_results_and_exits_by_verdicts(tmp_path, probe):
    import json
    import subprocess
    import sys
    p = tmp_path / "term_cli.yaml"
    p.write_text(textwrap.dedent(f"""
        name: term_cli
        stop_time: 1
        step: 0.01
        components:
          p: {{fmu: {probe}, interface: co-simulation, start: {{k_in: 2, t_end: 0.5}}}}
        record: [p.x]
        ending: terminates            # the FMU ends the run at t_end: expected, so judged
        expect:
          - {{metric: final_value, signal: p.x, between: [0.99, 1.01], claim: "x = 2 t up to the end"}}
        """))
    out = subprocess.run([sys.executable, "-m", "cosim", "run", str(p), "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert out.returncode == 0, out.stdout + out.stderr
    doc = json.loads((tmp_path / "term_cli" / "term_cli.json").read_text())
    assert "fmi2Terminated" in doc["stats"]["terminated"]
    assert doc["stats"]["terminated_at"] == 0.5 and doc["time_reached"] == 0.5
    rows = (tmp_path / "term_cli" / "term_cli.csv").read_text().splitlines()
    assert rows[-1].startswith("0.5,") and float(rows[-1].split(",")[1]) == pytest.approx(1.0)


@ENGINES
def test_unconnected_cs_component_costs_the_me_part_nothing(tmp_path, fmu, probe, engine):
    """trlm free response with and without an unconnected CS FMU: the ME part is not
    restarted at communication points (within 1.5x the right-hand sides, same answer)."""
    plant = fmu("trlm")
    base = f"""
        name: tf
        stop_time: 10
        step: 1.0e-3
        record_step: 1.0e-2
        components:
          plant: {{fmu: {plant}, interface: model-exchange,
                   start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
          EXTRA
        solver: {{method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}}
        record: [plant.x]
        """
    alone = run(tmp_path, base.replace("EXTRA", ""), "alone", engine)
    both = run(tmp_path, base.replace("EXTRA", f"cs: {{fmu: {probe}, interface: co-simulation}}"),
               "both", engine)
    assert both.stats["engine"] == engine, both.stats["engine_note"]
    assert both.stats["rhs_evals"] <= 1.5 * alone.stats["rhs_evals"]
    for i in range(1, 7):
        k = f"plant.x[{i}]"
        assert np.max(np.abs(both.signals[k] - alone.signals[k])) < 1e-5


@ENGINES
def test_cs_feedthrough_output_is_recorded_on_time_with_or_without_me(tmp_path, probe, engine):
    """yf = 3 u (direct feedthrough) of a CS FMU, u a ramp: recorded at t_k it is 3 u(t_k),
    whether or not a model-exchange component is in the scenario."""
    base = f"""
        name: ft
        stop_time: 0.5
        step: 0.01
        components:
          cs: {{fmu: {probe}, interface: co-simulation}}
          EXTRA
        signals:
          r: {{ramp: {{start: 0, stop: 1, from: 0, to: 1}}}}
        connections: [r -> cs.u]
        record: [cs.yf]
        """
    a = run(tmp_path, base.replace("EXTRA", ""), "a", engine)
    b = run(tmp_path, base.replace("EXTRA", f"me: {{fmu: {probe}, interface: model-exchange}}"),
            "b", engine)
    assert a.stats["engine"] == b.stats["engine"] == engine, b.stats["engine_note"]
    np.testing.assert_allclose(a.signals["cs.yf"], 3 * a.time, atol=1e-12)
    np.testing.assert_array_equal(a.signals["cs.yf"], b.signals["cs.yf"])


def test_unit_rule_is_symmetric_and_csv_round_trips(tmp_path, probe):
    """A side without a unit takes the other's (no conversion) in both directions: unitless
    yf into u [m/s], a signal in [m] into unitless ud; two declared units must agree. The
    CSV reads back to the very doubles of the run, String columns included."""
    from cosim.analysis.report import write_csv
    res = run(tmp_path, f"""
        name: units
        stop_time: 0.3
        step: 0.01
        components:
          a: {{fmu: {probe}, interface: co-simulation, start: {{label_in: "x,y"}}}}
          b: {{fmu: {probe}, interface: model-exchange}}
        signals:
          r: {{ramp: {{start: 0, stop: 1, from: 0, to: 1}}, unit: m/s}}
          d: {{constant: 0.25, unit: m}}
        connections: [r -> a.u, a.yf -> b.u, d -> b.ud]
        record: [b.x, b.u, b.ud, a.label_out]
        """)
    assert np.all(res.signals["b.ud"] == 0.25)
    # b.u is a.yf sampled at t after a's inputs of t were set (3 u(t): yf has direct
    # feedthrough), held over the step: the sampled-hold rule of master/README.md
    np.testing.assert_allclose(res.signals["b.u"], 3 * res.time, atol=1e-12)
    f = tmp_path / "units.csv"
    write_csv(res, f)
    import csv
    rows = list(csv.reader(f.read_text().splitlines()))
    assert rows[0] == ["time [s]", "b.x [m]", "b.u [m/s]", "b.ud [1]", "a.label_out [1]"]
    back = np.array([[float(x) for x in r[:4]] for r in rows[1:]])
    for j, lab in enumerate(["b.x", "b.u", "b.ud"], start=1):
        np.testing.assert_array_equal(back[:, j], res.signals[lab])     # bit for bit
    assert {r[4] for r in rows[1:]} == {"seen:x,y"}
    p = tmp_path / "bad.yaml"
    p.write_text(f"name: bad\nstop_time: 1\nstep: 0.01\ncomponents:\n"
                 f"  a: {{fmu: {probe}, interface: model-exchange}}\n"
                 f"  b: {{fmu: {probe}, interface: model-exchange}}\n"
                 f"connections: [a.x -> b.u]\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml:7: a.x -> b.u: unit mismatch"):
        run_scenario(p, progress=False, analyse=False)


@ENGINES
def test_cs_termination_off_the_record_grid_keeps_the_last_sample(tmp_path, probe, engine):
    """A CS FMU ends the run at 0.55 s, between records (every 0.1 s), beside an ME
    component: the result still ends with the sample at 0.55 s (x = 2 t of the CS probe;
    the ME probe integrates 1 + 0.5 (mode - 1) = 1 up to there)."""
    res = run(tmp_path, engine=engine, text=f"""
        name: term_grid
        stop_time: 1
        step: 0.01
        record_step: 0.1
        components:
          p: {{fmu: {probe}, interface: co-simulation, start: {{k_in: 2, t_end: 0.55}}}}
          q: {{fmu: {probe}, interface: model-exchange, start: {{k_in: 1}}}}
        record: [p.x, q.x]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    np.testing.assert_allclose(res.time, [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55], atol=1e-12)
    np.testing.assert_allclose(res.signals["p.x"], 2 * res.time, atol=1e-9)
    np.testing.assert_allclose(res.signals["q.x"], res.time, atol=1e-7)


def test_recorded_string_is_kept_and_has_no_numeric_measure(tmp_path, probe):
    """A String output recorded in a judged run: its text in the CSV, no numeric metric
    (was a traceback in the summary metrics); a metric or plot of it is refused at load."""
    from cosim.analysis.report import write_csv
    text = f"""
        name: strs
        stop_time: 0.1
        step: 0.01
        components:
          a: {{fmu: {probe}, interface: co-simulation, start: {{label_in: "x,y"}}}}
        record: [a.x, a.label_out]
        """
    p = tmp_path / "strs.yaml"
    p.write_text(textwrap.dedent(text))
    res = run_scenario(p, progress=False)
    assert list(res.signals["a.label_out"]) == ["seen:x,y"] * len(res.time)
    assert res.metrics["a.label_out"] == {"unit": res.units["a.label_out"], "type": "String",
                                          "final": "seen:x,y"}
    assert res.metrics["a.x"]["max_abs"] == 0.0
    write_csv(res, tmp_path / "strs.csv")
    assert (tmp_path / "strs.csv").read_text().splitlines()[1].endswith(',"seen:x,y"')
    bad = textwrap.dedent(text) + "expect:\n  - {metric: max_abs, signal: a.label_out, below: 1, claim: t}\n"
    p.write_text(bad)
    with pytest.raises(ScenarioError, match=r"strs.yaml:9: a.label_out is a String"):
        run_scenario(p, progress=False)


TYPED_SIGNALS = """
    name: typed_sig
    stop_time: 1
    step: 0.01
    components:
      p: {{fmu: {probe}, interface: {iface}}}
    signals:
      k: {{steps: [[0, 1], [0.5, 3]]}}
      b: {{step: {{at: 0.3, before: false, after: true}}}}
      m: {{steps: [[0, "off"], [0.7, fast]]}}   # quoted: YAML 1.1 reads off as false
    connections: [k -> p.k_in, b -> p.b_in, m -> p.mode_in]
    record: [p.x, p.k_in, p.b_in, p.mode_in]
    """


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_signals_drive_integer_boolean_and_enumeration_inputs(tmp_path, probe, iface):
    """x' = k_in + (b_in ? 1 : 0) + 0.5 (mode_in - 1) with k 1 -> 3 at 0.5 s, b on at 0.3 s,
    mode off (1) -> fast (3) at 0.7 s, the enumeration given by item names."""
    res = run(tmp_path, TYPED_SIGNALS.format(probe=probe, iface=iface))
    t, s = res.time, res.signals
    k = np.where(t >= 0.5 - 1e-12, 3, 1)
    np.testing.assert_array_equal(s["p.k_in"], k)
    np.testing.assert_array_equal(s["p.b_in"], (t >= 0.3 - 1e-12).astype(float))
    np.testing.assert_array_equal(s["p.mode_in"], np.where(t >= 0.7 - 1e-12, 3, 1))
    ramp = lambda a: np.maximum(t - a, 0)       # noqa: E731
    x = t + 2 * ramp(0.5) + ramp(0.3) + 0.5 * 2 * ramp(0.7)
    np.testing.assert_allclose(s["p.x"], x, atol=1e-9)


@pytest.mark.parametrize("change, message", [
    ("k: {{steps: [[0, 1], [0.5, 3]]}}", None),
    ("k: {{ramp: {{start: 0, stop: 1, from: 0, to: 3}}}}", "must be piecewise constant"),
    ("k: {{constant: 1.5}}", "Integer takes integer values, got 1.5"),
    ("b: {{constant: 2}}", "Boolean takes true/false or 0/1, got 2"),
    ("m: {{constant: medium}}", "'medium' is not an item of"),
    ("m: {{constant: 4}}", "4 is not a value of"),
    ("m: {{step: {{at: 0.7, after: fast}}}}", "give 'before'"),
    ("k: {{constant: fast}}", "drive Enumeration inputs only; k_in is Integer"),
    ("k: {{constant: 1.0e+12}}", "Integer takes integer values, got 1e+12 (a 32-bit integer)"),
])
def test_wrong_typed_signals_are_refused_with_their_line(tmp_path, probe, change, message):
    name = change.split(":")[0]
    lines = TYPED_SIGNALS.format(probe=probe, iface="co-simulation").splitlines()
    text = "\n".join(f"      {change.format()}" if ln.strip().startswith(name + ":") else ln
                     for ln in lines)
    if message is None:
        run(tmp_path, text)
        return
    with pytest.raises(ScenarioError, match=re.escape(message)) as e:
        run(tmp_path, text)
    assert re.search(r"typed_sig\.yaml:(8|9|10|11): ", str(e.value)), str(e.value)
