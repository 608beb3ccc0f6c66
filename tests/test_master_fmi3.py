"""FMI 3.0 FMUs in the master: our 3.0 twins run like their 2.0 originals (alone, both 3.0,
mixed with 2.0, model exchange and co-simulation), arrays connect and record by element or
whole, array parameters take lists, fmpy's own simulation of a 3.0 FMU agrees, and what the
master does not support (clocks, structural parameters) is refused with file:line."""
from __future__ import annotations

import re
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.master import load_plan, run_plan
from cosim.scenario.errors import ScenarioError


def plan(tmp_path, text):
    text = textwrap.dedent(text)
    p = tmp_path / (re.search(r"^name: (\S+)", text, re.M).group(1) + ".yaml")
    p.write_text(text)
    return load_plan(p)


def run(tmp_path, text, engine="c"):
    return run_plan(plan(tmp_path, text), progress=False, engine=engine)


def dip(plant, ctrl, name="dip"):
    return f"""
        name: {name}
        stop_time: 3
        step: 1.0e-3
        record_step: 1.0e-2
        components:
          plant:
            fmu: {plant}
            interface: model-exchange
            parameters: {{m3: {{value: 0.432, unit: kg}}}}
            start: {{y: 0.1, theta: 0.1, phi: -0.1}}
          ctrl: {{fmu: {ctrl}, interface: model-exchange}}
        solver: {{method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}}
        signals:
          cart_ref: {{constant: 0, unit: m}}
        connections:
          - plant.x -> ctrl.x
          - cart_ref -> ctrl.r[1]
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u, plant.end_stop_count]
        """


@pytest.fixture(scope="module")
def dip2(tmp_path_factory, fmu):
    return run_plan(plan(tmp_path_factory.mktemp("d2"),
                         dip(fmu("dip_payload"), fmu("dip_payload_lqr"))), progress=False)


@pytest.mark.parametrize("plant3, ctrl3", [(True, True), (False, True), (True, False)])
def test_dip_lqr_with_3_0_fmus_equals_its_2_0_twins_bit_for_bit(tmp_path, fmu, fmu3, dip2,
                                                                plant3, ctrl3):
    text = dip((fmu3 if plant3 else fmu)("dip_payload"), (fmu3 if ctrl3 else fmu)("dip_payload_lqr"))
    for engine in ("c", "python"):
        res = run(tmp_path, text, engine)
        # the kernel calls the 3.0 functions (Float64 scalars, one-element arrays r, u)
        assert res.stats["engine"] == engine, res.stats["engine_note"]
        assert list(res.signals) == list(dip2.signals)
        assert abs(res.signals["plant.x[2]"]).max() > 0.05        # it moves (and balances)
        assert abs(res.signals["plant.x[2]"][-1]) < 1e-3
        for k, v in dip2.signals.items():
            assert np.array_equal(res.signals[k], v), (engine, k)
        assert res.stats["rhs_evals"] == dip2.stats["rhs_evals"]


def trlm(plant, ctrl, iface="model-exchange", name="trlm3"):
    return f"""
        name: {name}
        stop_time: 1
        step: 1.0e-3
        record_step: 1.0e-2
        components:
          plant:
            fmu: {plant}
            interface: {iface}
            start: {{th1: {{value: 45, unit: deg}}, th2: {{value: 90, unit: deg}}, th3: {{value: -90, unit: deg}}}}
          ctrl: {{fmu: {ctrl}, interface: model-exchange}}
        solver: {{method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}}
        signals:
          setpoint: {{constant: [90, 30, 30], unit: deg}}
        connections:
          - plant.x -> ctrl.x
          - setpoint -> ctrl.r
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u, "ctrl.u[2]", setpoint]
        """


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_trlm_pid_with_whole_array_links_equals_2_0(tmp_path, fmu, fmu3, fmu3_scalars, iface):
    """trlm_pid 3.0 has Float64 arrays r[3] and u[3]: `setpoint -> ctrl.r` and `ctrl.u ->
    plant.u` join whole arrays, `ctrl.u[2]` is one element; the plant runs ME or CS. The
    plant's states are the arrays q, dq and the controller's rate_f, I: the scenario's 2.0
    names (start th1, th2, th3) still find them. The all-scalar 3.0 twins give the 2.0 run
    bit for bit; with arrays the ME state vectors are in the 3.0 order (q then dq, not the
    pairs th1, th1_dot, ...), so CVODE's norms and LU sum in another order: equal to 1e-5 of
    each signal's range (measured 3.1e-6, ctrl.u[1])."""
    r2 = run(tmp_path, trlm(fmu("trlm"), fmu("trlm_pid"), iface, "t2"))
    r3 = run(tmp_path, trlm(fmu3("trlm"), fmu3("trlm_pid"), iface, "t3"))
    r3s = run(tmp_path, trlm(fmu3_scalars("trlm"), fmu3_scalars("trlm_pid"), iface, "t3s"))
    # the kernel moves the three-element arrays whole (one reference, nValues 3)
    assert r3.stats["engine"] == "c", r3.stats["engine_note"]
    assert [k for k in r3.signals if k.startswith("ctrl.u")] == [
        "ctrl.u[1]", "ctrl.u[2]", "ctrl.u[3]"]
    assert np.ptp(r3.signals["ctrl.u[2]"]) > 1.0
    assert r3.signals["plant.x[1]"][0] == r2.signals["plant.x[1]"][0] == np.deg2rad(45)
    worst = 0.0
    for k, v in r2.signals.items():
        assert np.array_equal(r3s.signals[k], v), k
        worst = max(worst, np.abs(r3.signals[k] - v).max() / (np.ptp(v) or 1.0))
    assert 0.0 < worst < 1e-5


def test_trlm_all_co_simulation_with_array_states_equals_2_0_bit_for_bit(tmp_path, fmu, fmu3):
    """Co-simulation integrates inside the FMU in its own (2.0) order: the 3.0 trlm with the
    array states q, dq and trlm_pid give the 2.0 run bit for bit."""
    def cs(text):
        return text.replace("interface: model-exchange}", "interface: co-simulation}")
    r2 = run(tmp_path, cs(trlm(fmu("trlm"), fmu("trlm_pid"), "co-simulation", "c2")))
    r3 = run(tmp_path, cs(trlm(fmu3("trlm"), fmu3("trlm_pid"), "co-simulation", "c3")))
    assert r3.stats["engine"] == "c", r3.stats["engine_note"]
    assert np.ptp(r3.signals["plant.x[3]"]) > 0.5
    for k, v in r2.signals.items():
        assert np.array_equal(r3.signals[k], v), k


def test_array_states_answer_to_their_2_0_names_and_as_arrays(tmp_path, fmu3):
    """The 3.0 trlm's q[k] are also th<k> (its annotation): a scenario written for the 2.0
    FMU sets, records and sweeps them by those names (labels as written), `plant.q` is the
    array element by element, and a name that is neither says what there is."""
    text = f"""
        name: alias
        stop_time: 0.05
        step: 1.0e-3
        components:
          plant:
            fmu: {fmu3("trlm")}
            interface: co-simulation
            start: {{th2: 0.5, "dq[3]": 0.25}}
        record: [plant.th2, plant.q, plant.th3_dot]
        """
    res = run(tmp_path, text)
    assert list(res.signals) == ["plant.th2", "plant.q[1]", "plant.q[2]", "plant.q[3]",
                                 "plant.th3_dot"]
    assert res.signals["plant.th2"][0] == res.signals["plant.q[2]"][0] == 0.5
    assert np.array_equal(res.signals["plant.th2"], res.signals["plant.q[2]"])
    assert res.signals["plant.th3_dot"][0] == 0.25
    with pytest.raises(ScenarioError, match=r"has no variable or vector 'th4'"):
        plan(tmp_path, text.replace("plant.th3_dot", "plant.th4"))


def test_array_element_written_alone_keeps_the_other_elements(tmp_path, fmu, fmu3):
    """Only r[2] is connected: a 3.0 array is set whole, so r[1] and r[3] must keep their
    start values while r[2] follows the signal, as the 2.0 twin's scalar r[k] do, on both
    engines."""
    text = """
        name: NAME
        stop_time: 0.2
        step: 1.0e-3
        components:
          ctrl: {fmu: FMU, interface: co-simulation}
        signals:
          s: {steps: [[0, 0.5], [0.1, -0.5]]}
        connections:
          - s -> ctrl.r[2]
        record: [ctrl.u]
        """
    r2 = run(tmp_path, text.replace("NAME", "e2").replace("FMU", str(fmu("trlm_pid"))))
    for engine in ("c", "python"):
        r3 = run(tmp_path, text.replace("NAME", "e3").replace("FMU", str(fmu3("trlm_pid"))),
                 engine=engine)
        assert np.ptp(r3.signals["ctrl.u[2]"]) > 1.0
        # one element of an array, set through the shadow copy the engines share
        assert r3.stats["engine"] == engine, r3.stats.get("engine_note")
        for k, v in r2.signals.items():
            assert np.array_equal(r3.signals[k], v), (engine, k)


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_array_elements_linked_and_recorded_one_by_one_run_in_the_kernel(tmp_path, fmu,
                                                                         fmu3, iface):
    """Single elements of 3.0 arrays on every path the kernel takes: torques u[k] of the
    controller's output array into the plant's input array one link each and out of order,
    a set-point into r[3] alone (r[1], r[2] keep their start), and records of q[2] and
    u[3] alone. Both engines equal the 2.0 twins' run bit for bit in co-simulation, and
    each other bit for bit in model exchange (where the 3.0 state order differs)."""
    def text(name, plant, ctrl):
        return f"""
            name: {name}
            stop_time: 0.5
            step: 1.0e-3
            components:
              plant: {{fmu: {plant}, interface: {iface},
                       start: {{th1: 0.3, th2: -0.2, th3: 0.1}}}}
              ctrl: {{fmu: {ctrl}, interface: co-simulation}}
            solver: {{method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}}
            signals:
              s: {{steps: [[0, 0.5], [0.2, -0.5]]}}
            connections:
              - plant.x -> ctrl.x
              - s -> ctrl.r[3]
              - ctrl.u[3] -> plant.u[3]
              - ctrl.u[1] -> plant.u[1]
              - ctrl.u[2] -> plant.u[2]
            record: [plant.th2, "ctrl.u[3]", plant.x]
            """
    r2 = run(tmp_path, text("el2", fmu("trlm"), fmu("trlm_pid")))
    got = {}
    for engine in ("c", "python"):
        got[engine] = run(tmp_path, text("el3", fmu3("trlm"), fmu3("trlm_pid")), engine=engine)
        assert got[engine].stats["engine"] == engine, got[engine].stats.get("engine_note")
    assert np.ptp(got["c"].signals["plant.th2"]) > 0.05
    for k, v in got["c"].signals.items():
        assert np.array_equal(got["python"].signals[k], v), k
        if iface == "co-simulation":
            assert np.array_equal(r2.signals[k], v), k
        else:
            assert np.max(np.abs(r2.signals[k] - v)) <= 1e-6 * (1 + np.ptp(v)), k


def test_cs_3_0_plant_alone_equals_fmpy(tmp_path, fmu3):
    """An independent check: fmpy's own co-simulation of the 3.0 plant with the same
    constant input gives the master's samples (fmpy steps from output point to output
    point when the FMU accepts variable steps, so the master steps 10 ms too). The plant's
    q, dq and u are arrays: fmpy sets q and u whole, the scenario writes th2."""
    p = fmu3("trlm")
    res = run(tmp_path, f"""
        name: cs3
        stop_time: 0.5
        step: 1.0e-2
        record_step: 1.0e-2
        components:
          plant: {{fmu: {p}, interface: co-simulation, start: {{th2: 0.3}}}}
        signals:
          tau: {{constant: [0.5, -0.2, 0.1]}}
        connections:
          - tau -> plant.u
        record: [plant.x]
        """)
    ref = simulate_fmu(str(p), fmi_type="CoSimulation", stop_time=0.5, step_size=1e-3,
                       output_interval=1e-2, start_values={"q": [0.0, 0.3, 0.0]},
                       input=np.array([(0.0, (0.5, -0.2, 0.1))], dtype=[
                           ("time", float), ("u", float, (3,))]),
                       output=[f"x[{i}]" for i in range(1, 7)])
    assert np.ptp(res.signals["plant.x[1]"]) > 1e-2
    assert res.stats["engine"] == "c", res.stats["engine_note"]      # the kernel's fmi3DoStep
    for i in range(1, 7):
        np.testing.assert_allclose(res.signals[f"plant.x[{i}]"], ref[f"x[{i}]"],
                                   rtol=0, atol=1e-12)


def test_me_3_0_plant_alone_equals_fmpy(tmp_path, fmu3):
    """The ME plant alone under a constant force, master (CVODE) against fmpy's CVODE."""
    p = fmu3("dip_payload")
    res = run(tmp_path, f"""
        name: me3
        stop_time: 1
        step: 1.0e-2
        components:
          plant: {{fmu: {p}, interface: model-exchange, start: {{theta: 0.05}}}}
        solver: {{method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}}
        signals:
          f: {{constant: 0.3}}
        connections:
          - f -> plant.u[1]
        record: [plant.x]
        """)
    ref = simulate_fmu(str(p), fmi_type="ModelExchange", stop_time=1, output_interval=1e-2,
                       relative_tolerance=1e-9, start_values={"theta": 0.05, "u": [0.3]},
                       output=[f"x[{i}]" for i in range(1, 7)])
    assert np.ptp(res.signals["plant.x[2]"]) > 0.05
    for i in range(1, 7):
        # two CVODE runs of a falling pendulum (its own atol each): 2.8e-6 measured
        np.testing.assert_allclose(res.signals[f"plant.x[{i}]"], ref[f"x[{i}]"], atol=1e-5)


def test_array_parameters_take_lists(tmp_path, fmu, fmu3, dip2):
    """`K: [...]` sets K[1,1]..K[1,6] row-major; the doubled gain changes the run the same
    way as on the 2.0 twin with six single entries."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu("dip_payload_lqr")))
    K = [float(v.start) for v in md.modelVariables if v.name.startswith("K[")]
    text2 = dip(fmu("dip_payload"), fmu("dip_payload_lqr"), "k2").replace(
        "interface: model-exchange}", "interface: model-exchange, parameters: {"
        + ", ".join(f'"K[1,{j + 1}]": {1.5 * k!r}' for j, k in enumerate(K)) + "}}")
    text3 = dip(fmu3("dip_payload"), fmu3("dip_payload_lqr"), "k3").replace(
        "interface: model-exchange}", "interface: model-exchange, parameters: {K: [["
        + ", ".join(repr(1.5 * k) for k in K) + "]]}}")
    r2, r3 = run(tmp_path, text2), run(tmp_path, text3)
    assert not np.array_equal(r2.signals["plant.x[2]"], dip2.signals["plant.x[2]"])
    for k, v in r2.signals.items():
        assert np.array_equal(r3.signals[k], v), k
    with pytest.raises(ScenarioError, match=r"k4.yaml:\d+: ctrl.K has 6 elements, got 2"):
        plan(tmp_path, text3.replace("name: k3", "name: k4").replace(
            "K: [[" + ", ".join(repr(1.5 * k) for k in K) + "]]", "K: [1, 2]"))


def _md_only_fmu(path, variables):
    xml = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="clocked" instantiationToken="{{0}}">
  <ModelExchange modelIdentifier="clocked"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
{variables}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
        # a stub library: these FMUs are never loaded (the tests stop at the plan), but a
        # plan refuses an FMU without a binary for this platform
        z.writestr("binaries/x86_64-linux/clocked.so", b"")
    return path


@pytest.mark.parametrize("variables, words", [
    ('    <Clock name="tick" valueReference="1" causality="input" intervalVariability="triggered"/>',
     "Clock variable 'tick' (modelDescription.xml line 6)"),
    ('    <Float64 name="y" valueReference="2" causality="output" variability="discrete" clocks="1"/>\n'
     '    <Clock name="tick" valueReference="1" causality="input" intervalVariability="triggered"/>',
     "clocked variable 'y' (modelDescription.xml line 6)"),
])
def test_clocked_fmu_refused_with_file_line_before_instantiation(tmp_path, variables, words):
    f = _md_only_fmu(tmp_path / "clocked.fmu", variables)
    with pytest.raises(ScenarioError) as e:
        plan(tmp_path, f"""
            name: clk
            stop_time: 1
            components:
              c: {{fmu: {f}, interface: model-exchange}}
            """)
    msg = str(e.value)
    assert msg.startswith(f"{tmp_path / 'clk.yaml'}:5: component 'c'") and words in msg, msg
    assert "\n" not in msg


def test_structural_parameter_and_binary_refused_with_file_line(tmp_path):
    f = _md_only_fmu(tmp_path / "sp.fmu", """
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" initial="calculated">
      <Dimension valueReference="1"/>
    </Float64>
    <Binary name="blob" valueReference="3" causality="parameter" variability="fixed" start="00ff"/>""")
    base = f"""
        name: sp
        stop_time: 1
        components:
          c: {{fmu: {f}, interface: model-exchange, parameters: {{PARAM}}}}
        """
    with pytest.raises(ScenarioError, match=r"sp.yaml:5: c.n is a structural parameter"):
        plan(tmp_path, base.replace("PARAM", "n: 3"))
    with pytest.raises(ScenarioError, match=r"sp.yaml:5: c.blob is Binary"):
        plan(tmp_path, base.replace("PARAM", "blob: 1"))
    p = plan(tmp_path, base.replace("PARAM", ""))
    # y has n = 2 elements (its size from the structural parameter's start value)
    assert [v for v in p.components["c"].vars if v.startswith("y")] == ["y[1]", "y[2]"]


@pytest.fixture(scope="module")
def probe3():
    from tests.fmi_models.c_fmu import build_c_fmu
    return build_c_fmu("typed_probe3")


def _probe_text(probe3, iface, name):
    return f"""
        name: {name}
        stop_time: 1
        step: 1.0e-2
        components:
          p:
            fmu: {probe3}
            interface: {iface}
            parameters: {{A: [[2, -1], [0.5, 3]], x_start: 0.2}}
            start: {{f32_in: 1.25, i8_in: -5, u16_in: 65534, i64_in: -1099511627776,
                     u64_in: 1099511627776, b_in: true, s_in: hello, "v[1]": 0.5}}
        solver: {{method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}}
        signals:
          v2: {{steps: [[0, -0.25], [0.5, 1.0]], unit: V}}
        connections:
          - v2 -> p.v[2]
        record: [p.f32_out, p.i8_out, p.u16_out, p.i64_out, p.u64_out, p.b_out, p.s_out,
                 p.blob, p.w, p.x]
        """


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_every_3_0_type_and_a_matrix_parameter_round_trip(tmp_path, probe3, iface):
    """Float32, Int8, UInt16, Int64, UInt64, Boolean, String and Binary each through its
    own accessor, the matrix A given row by row, one element of the input array v driven
    by a signal while the other keeps its start value; x' = -x + w[1] against the exact
    solution of that piecewise-constant input."""
    res = run(tmp_path, _probe_text(probe3, iface, "probe_" + iface[:2]))
    s = res.signals
    assert set(s["p.f32_out"]) == {2.5} and set(s["p.i8_out"]) == {5}
    assert set(s["p.u16_out"]) == {65535} and set(s["p.i64_out"]) == {-2 * 1099511627776}
    assert set(s["p.u64_out"]) == {1099511627777} and set(s["p.b_out"]) == {0}
    assert list(s["p.s_out"]) == ["seen:hello"] * len(res.time)
    assert set(s["p.blob"]) == {5}                        # Binary: its byte count
    t = res.time
    v2 = np.where(t < 0.5 - 1e-12, -0.25, 1.0)
    np.testing.assert_array_equal(s["p.w[1]"], 2 * 0.5 - 1 * v2)       # row-major A
    np.testing.assert_array_equal(s["p.w[2]"], 0.5 * 0.5 + 3 * v2)
    w1a, w1b = 2 * 0.5 + 0.25, 2 * 0.5 - 1.0
    xa = w1a + (0.2 - w1a) * np.exp(-t)
    x05 = w1a + (0.2 - w1a) * np.exp(-0.5)
    exact = np.where(t < 0.5 - 1e-12, xa, w1b + (x05 - w1b) * np.exp(-(t - 0.5)))
    np.testing.assert_allclose(s["p.x"], exact, rtol=0, atol=1e-12 if iface[0] == "c" else 1e-8)
    assert res.stats["engine"] == "python"          # Strings recorded: the Python engine


def test_out_of_range_integer_start_refused_with_file_line(tmp_path, probe3):
    text = _probe_text(probe3, "co-simulation", "probe_bad").replace("i8_in: -5", "i8_in: 200")
    with pytest.raises(ScenarioError, match=r"probe_bad.yaml:10: p.i8_in \(Integer\) = 200 "
                                            r"is outside its declared range \[-128, 127\]"):
        plan(tmp_path, text)


def test_session_reuses_3_0_instances_like_fresh_runs(tmp_path, fmu3):
    """fmi3Reset between runs: a second run, and one with an override of an element of the
    controller's gain, equal fresh runs of the same plan bit for bit, on both engines."""
    from cosim.master import Session
    p = plan(tmp_path, dip(fmu3("dip_payload"), fmu3("dip_payload_lqr"), "sess"))
    fresh = run_plan(p, progress=False)
    for engine in ("c", "python"):
        with Session(p, engine=engine, progress=False) as s:
            a = s.run()
            b = s.run({"ctrl.K[1,1]": 50.0})
            c = s.run()
        assert a.stats["engine"] == engine
        for k, v in fresh.signals.items():
            assert np.array_equal(a.signals[k], v) and np.array_equal(c.signals[k], v), k
        assert not np.array_equal(b.signals["plant.x[1]"], fresh.signals["plant.x[1]"])
    text = dip(fmu3("dip_payload"), fmu3("dip_payload_lqr"), "sess2").replace(
        "interface: model-exchange}", 'interface: model-exchange, parameters: {"K[1,1]": 50.0}}')
    other = run(tmp_path, text)
    assert np.array_equal(b.signals["plant.x[1]"], other.signals["plant.x[1]"])


def test_adaptive_steps_roll_back_3_0_states(tmp_path, fmu, fmu3):
    """Error-controlled steps restore FMU states (fmi3GetFMUState/SetFMUState) on rejected
    steps: the 3.0 CS plant gives the 2.0 twin's accepted steps and samples."""
    text = """
        name: NAME
        stop_time: 0.5
        step: 1.0e-2
        communication: {adaptive: {tol: 1.0e-3, min_step: 1.0e-4, max_step: 0.05}}
        components:
          plant: {fmu: FMU, interface: co-simulation, start: {th2: 0.3}}
          ctrl: {fmu: CTRL, interface: co-simulation}
        signals:
          setpoint: {constant: [0.5, 0.2, -0.1]}
        connections:
          - plant.x -> ctrl.x
          - setpoint -> ctrl.r
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u]
        """
    r2 = run(tmp_path, text.replace("NAME", "ad2").replace("FMU", str(fmu("trlm")))
             .replace("CTRL", str(fmu("trlm_pid"))))
    r3 = run(tmp_path, text.replace("NAME", "ad3").replace("FMU", str(fmu3("trlm")))
             .replace("CTRL", str(fmu3("trlm_pid"))))
    assert r3.stats["steps"] == r2.stats["steps"] and r2.stats["steps"]["rejected"] > 0
    for k, v in r2.signals.items():
        assert np.array_equal(r3.signals[k], v), k


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("iface, kind", [("model-exchange", "ModelExchange"),
                                         ("co-simulation", "CoSimulation")])
def test_3_0_termination_is_a_clean_end_like_fmpy(tmp_path, probe3, engine, iface, kind):
    """The probe asks to end at t_end = 0.55 (ME: fmi3UpdateDiscreteStates at its time
    event; CS: fmi3DoStep's terminateSimulation with lastSuccessfulTime): the run ends
    there on both engines (Float64 scalars only, so the kernel's 3.0 calls), x as fmpy."""
    res = run(tmp_path, engine=engine, text=f"""
        name: term3
        stop_time: 1
        step: 0.01
        components:
          p: {{fmu: {probe3}, interface: {iface}, parameters: {{t_end: 0.55, x_start: 0.2}}}}
        solver: {{method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}}
        record: [p.x]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    assert res.stats["terminated_at"] == pytest.approx(0.55)
    assert "fmi3" in res.stats["terminated"]
    assert res.time[-1] == pytest.approx(0.55, abs=1e-12)
    ref = simulate_fmu(str(probe3), fmi_type=kind, stop_time=1, output_interval=0.01,
                       relative_tolerance=1e-10, start_values={"t_end": 0.55, "x_start": 0.2},
                       output=["x"])
    keep = np.append(np.diff(ref["time"]) > 1e-12, True)
    assert ref["time"][keep][-1] == pytest.approx(0.55)
    # x' = -x + w[1] with w = 0: x = 0.2 exp(-t), both against the exact solution
    np.testing.assert_allclose(res.signals["p.x"], 0.2 * np.exp(-res.time), atol=1e-9)
    np.testing.assert_allclose(ref["x"][keep], 0.2 * np.exp(-ref["time"][keep]), atol=1e-8)
    assert len(res.time) == keep.sum()


def _casadi_fmu(tmp_path, monkeypatch):
    """x' = -k x + u exported by casadi's DaeBuilder as an FMI 3.0 ME FMU (another tool's
    3.0 export, written into the working directory), compiled here."""
    import subprocess
    import casadi as ca
    from cosim.fmi.build import fmi_headers_dir
    src = tmp_path / "casadi_src"
    src.mkdir()
    dae = ca.DaeBuilder("decay3")
    x = dae.add("x", "output", "continuous", dict(start=1.0))
    u = dae.add("u", "input", "continuous", dict(start=0.0))
    k = dae.add("k", "parameter", "tunable", dict(start=2.0))
    dae.eq(dae.der(x), -k * x + u)
    with monkeypatch.context() as mp:
        mp.chdir(src)
        dae.export_fmu()
    so = tmp_path / "decay3.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", f"-I{fmi_headers_dir()}", "-o", str(so),
                    str(src / "decay3.c"), str(src / "decay3_wrap.c"), "-lm"], check=True)
    fmu = tmp_path / "decay3.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/x86_64-linux/decay3.so")
    return fmu


@pytest.mark.parametrize("engine", ["c", "python"])
def test_casadi_3_0_export_runs_in_the_master(tmp_path, monkeypatch, engine):
    fmu = _casadi_fmu(tmp_path, monkeypatch)
    res = run(tmp_path, engine=engine, text=f"""
        name: decay3
        stop_time: 2
        step: 0.01
        components:
          d: {{fmu: {fmu}, interface: model-exchange, parameters: {{k: 1.5}}}}
        solver: {{method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}}
        signals:
          u: {{constant: 0.5}}
        connections:
          - u -> d.u
        record: [d.x]
        """)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    t, x = res.time, res.signals["d.x"]
    assert x[0] == 1.0                          # the start value casadi keeps in its binary
    np.testing.assert_allclose(x, 1 / 3 + (1 - 1 / 3) * np.exp(-1.5 * t), atol=1e-8)  # 1.4e-9
    ref = simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=2, output_interval=0.01,
                       relative_tolerance=1e-10, start_values={"k": 1.5, "u": 0.5},
                       output=["x"])
    np.testing.assert_allclose(x, ref["x"], atol=1e-7)


def test_signal_levels_into_3_0_integers_use_their_own_range(tmp_path, probe3):
    """A piecewise-constant signal drives UInt64 beyond 32 bits; the same level into Int8
    is refused with the file:line and the range of Int8."""
    text = """
        name: NAME
        stop_time: 0.1
        step: 1.0e-2
        components:
          p: {fmu: FMU, interface: co-simulation}
        signals:
          n: {steps: [[0, 5000000000], [0.05, 7]]}
        connections:
          - n -> p.DST
        record: [p.u64_out]
        """.replace("FMU", str(probe3))
    res = run(tmp_path, text.replace("NAME", "big").replace("DST", "u64_in"))
    assert res.signals["p.u64_out"][0] == 5000000001 and res.signals["p.u64_out"][-1] == 8
    with pytest.raises(ScenarioError, match=r"small.yaml:10: signal 'n' -> p.i8_in: "
                                            r"5000000000 is outside i8_in.s declared range \[-128, 127\]"):
        plan(tmp_path, text.replace("NAME", "small").replace("DST", "i8_in"))
