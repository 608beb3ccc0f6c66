"""SSP export (cosim.ssp): the archive validates against the SSP 1.0 schema (fmpy's reader),
runs in fmpy's SSP support and in libcosim (libcosimpy from_ssp_file), and both agree with
our own master's co-simulation run of the same system: the DIP with its LQR controller (its
CS interface, the sampled law), driven to a constant cart set-point."""
from __future__ import annotations

import textwrap
import zipfile

import numpy as np
import pytest

from cosim.runner import run_scenario
from cosim.ssp import export_ssp

STOP, STEP = 2.0, 1e-3
SIGNALS = ["plant.x[1]", "plant.x[2]", "plant.x[3]", "ctrl.u[1]"]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    from tests.conftest import build_fmu_cached
    plant, ctrl = build_fmu_cached("dip_payload"), build_fmu_cached("dip_payload_lqr")
    d = tmp_path_factory.mktemp("ssp")
    p = d / "dip_ssp.yaml"
    p.write_text(textwrap.dedent(f"""
        name: dip_ssp
        stop_time: {STOP}
        step: {STEP}
        components:
          plant: {{fmu: {plant}, interface: co-simulation, parameters: {{m3: 0.3}}}}
          ctrl: {{fmu: {ctrl}, interface: co-simulation}}
        signals:
          cart_ref: {{constant: 0.2, unit: m}}
        connections:
          - plant.x -> ctrl.x
          - cart_ref -> ctrl.r[1]
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u]
        """))
    return p


@pytest.fixture(scope="module")
def exported(scenario):
    return export_ssp(scenario, scenario.parent / "results")


@pytest.fixture(scope="module")
def ours(scenario):
    return run_scenario(scenario, progress=False, analyse=False)


def test_archive_is_valid_ssd(exported, scenario):
    from fmpy.ssp.ssd import read_ssd
    path, warnings = exported
    assert path == scenario.parent / "results" / "dip_ssp" / "dip_ssp.ssp"
    ssd = read_ssd(str(path), validate=True)      # the SSP 1.0 XML schema
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"plant", "ctrl"}
    assert {c.name for c in comps["plant"].connectors} >= {"u[1]", "x[1]", "end_stop_count"}
    # unconnected r[1] is no connector: the constant set-point is its start value
    assert "r[1]" not in {c.name for c in comps["ctrl"].connectors}
    assert len(ssd.system.connections) == 7        # x[1..6] -> ctrl, u[1] -> plant
    assert ssd.units and {u.name for u in ssd.units} >= {"m", "rad", "N"}
    with zipfile.ZipFile(path) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/dip_payload.fmu",
                                        "resources/dip_payload_lqr.fmu"]
        text = z.read("SystemStructure.ssd").decode()
    assert 'name="m3"' in text and 'name="r[1]"' in text and 'value="0.2"' in text
    assert f'stopTime="{STOP!r}"' in text and '<ssc:Real unit="rad"' in text
    assert warnings == []
    again, _ = export_ssp(scenario, path.parents[1])
    assert again.read_bytes() == path.read_bytes()      # deterministic


def test_what_ssp_cannot_carry_is_named_and_a_sine_is_carried(tmp_path, scenario):
    text = scenario.read_text().replace(
        "  cart_ref: {constant: 0.2, unit: m}",
        "  cart_ref: {sine: {amplitude: 0.1, frequency: 1}, unit: m}").replace(
        "record:", "events:\n  - {at: 1.0, set: {plant.m3: 0.5}}\nrecord:").replace(
        "name: dip_ssp", "name: dip_ssp_more")
    p = tmp_path / "dip_ssp_more.yaml"
    p.write_text(text)
    path, warnings = export_ssp(p, tmp_path)
    assert not any("cart_ref" in w for w in warnings)     # a signal-source FMU carries it
    with zipfile.ZipFile(path) as z:
        assert "resources/signal_cart_ref.fmu" in z.namelist()
        text = z.read("SystemStructure.ssd").decode()
    assert 'startElement="cart_ref" startConnector="y" endElement="ctrl"' in text
    assert any("event at t = 1 s" in w and "plant.m3" in w for w in warnings)


def _libcosim_run(path, signals, stop=STOP, step=STEP):
    """libcosim (from_ssp_file) over the archive: {label: (step indices k, values)}."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    ex = CosimExecution.from_ssp_file(str(path), step_size=round(step * 1e9))
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    n = round(stop / step)
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = {}
    for lab in signals:
        comp, var = lab.split(".", 1)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(slaves[comp])}[var]
        refs[lab] = (slaves[comp], vr)
        obs.start_time_series(slaves[comp], vr, CosimVariableType.REAL)
    assert ex.simulate_until(round(stop * 1e9))
    out = {}
    for lab, (idx, vr) in refs.items():
        t, _, v = obs.time_series_real_samples(idx, vr, from_step=1, sample_count=n)
        k = np.rint(np.asarray(t) * 1e-9 / step).astype(int)
        assert len(k) >= n - 1
        if lab.startswith("ctrl."):
            # libcosim observes an output after the step to t, before the inputs of t
            # arrive; our rule (master/README.md) records it after: the sample taken at t
            k = k - 1
        out[lab] = (k, np.asarray(v))
    return out


# libcosim (and fmpy's SSP loop) exchange Jacobi: over [t_k, t_k+1) the plant gets the
# controller's output of the previous exchange. Our master samples a CS output at t_k after its
# inputs of t_k were set and holds that (the sampled hold, cosim/master/README.md), so the two
# differ by one exchange of the feedback, O(h): measured 0.3-2.5 % of each state's range and
# 2.7-3.0 % of the force's (dip_ssp and dip_lqr_ic1 at 1 ms); the bound is 5 % of the range.
COUPLING = {"atol": 1e-6, "rtol": 5e-2}


def _assert_libcosim_equals_ours(path, ours, stop=STOP):
    for lab, (k, v) in _libcosim_run(path, SIGNALS, stop).items():
        b = ours.signals[lab][k]
        bound = COUPLING["atol"] + COUPLING["rtol"] * np.max(np.abs(b))
        assert np.all(np.abs(v - b) <= bound), (lab, np.max(np.abs(v - b)))


def test_libcosim_runs_the_ssp_within_the_coupling_delay(exported, ours, tmp_path):
    path, _ = exported
    _assert_libcosim_equals_ours(path, ours)
    assert np.ptp(ours.signals["plant.x[1]"]) > 0.1         # the cart moved to 0.2 m


def test_libcosim_starts_dip_lqr_ic1_from_its_initial_state(tmp_path):
    """The scenario's start values of the states (y, theta, phi) are bound to the FMU's start
    parameters (y_start, ...): libcosim applies bindings to parameters and inputs only, and
    used to run from rest. Its run (both FMUs as co-simulation) equals our master's to the
    coupling delay (COUPLING)."""
    import yaml
    from tests.conftest import build_fmu_cached
    from tests.conftest import ROOT
    build_fmu_cached("dip_payload"), build_fmu_cached("dip_payload_lqr")
    doc = yaml.safe_load((ROOT / "scenarios" / "dip_lqr_ic1.yaml").read_text())
    doc.update(name="dip_lqr_ic1_cs", stop_time=1.0, step=STEP, expect=[], plots=[])
    doc.pop("record_step", None)
    for c in doc["components"].values():
        c["fmu"] = str(ROOT / "fmus" / f"{c['fmu']}.fmu")
        c["interface"] = "co-simulation"
    p = tmp_path / "dip_lqr_ic1_cs.yaml"
    p.write_text(yaml.safe_dump(doc))
    ours = run_scenario(p, progress=False, analyse=False)
    path, warnings = export_ssp(p, tmp_path)
    text = zipfile.ZipFile(path).read("SystemStructure.ssd").decode()
    assert 'name="theta_start"' in text and 'name="theta"' not in text
    assert not any("start values of" in w for w in warnings)
    got = _libcosim_run(path, SIGNALS, stop=1.0)
    k, theta = got["plant.x[2]"]
    assert abs(theta[0] - 0.1) < 1e-3 and abs(got["plant.x[1]"][1][0] - 0.1) < 1e-3
    _assert_libcosim_equals_ours(path, ours, stop=1.0)


def _fmpy_bindings(path):
    """fmpy's simulate_ssp takes the parameter set as an argument (it reads, but does not
    apply, the SSD's bindings): pass it the archive's own bindings, by component path."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
    params = [Parameter(name=f"{comp.name}.{p.name}", type=p.type, value=p.value)
              for comp in read_ssd(str(path)).system.elements
              for pb in comp.parameterBindings for ps in pb.parameterValues
              for p in ps.parameters]
    return ParameterSet(name="bindings", parameters=params)


def test_fmpy_runs_the_ssp_like_our_master_one_step_later(exported, ours):
    """fmpy's loop starts every connector at 0, so its first step runs the plant with u = 0
    where ours and libcosim pass the controller's initial output; from rest that step changes
    nothing, and fmpy's run is ours one communication step later. fmpy labels the values
    after the step from t_k with t_k. So fmpy's plant outputs in row k are ours at t_k, its
    controller output in row k (the sample of t_(k-1)) ours at t_(k-1), to the coupling
    delay (COUPLING: its exchange is Jacobi, ours the sampled hold)."""
    from fmpy.ssp.simulation import simulate_ssp
    path, _ = exported
    ref = simulate_ssp(str(path), stop_time=STOP, step_size=STEP,
                       parameter_set=_fmpy_bindings(path))
    n = len(ref)
    assert n >= round(STOP / STEP) - 1
    for lab in SIGNALS:
        if lab.startswith("ctrl."):
            a, b = ref[lab][1:n], ours.signals[lab][: n - 1]
        else:
            a, b = ref[lab][:n], ours.signals[lab][:n]
        bound = COUPLING["atol"] + COUPLING["rtol"] * np.max(np.abs(b))
        assert np.all(np.abs(a - b) <= bound), (lab, np.max(np.abs(a - b)))


def test_typed_links_through_ssp_in_fmpy_equal_our_master(tmp_path):
    """Integer, Boolean, Integer-into-Real (the Integer `count`, value reference 0 like Real
    `x`) and a discrete Real link between two typed_probe CS FMUs: fmpy's SSP loop, reading
    and writing each connector with its type's accessor, gives our master's result (one step
    later, from its zero-started connectors; the receiver is at rest on that first step)."""
    from fmpy.ssp.simulation import simulate_ssp
    from tests.fmi_models.c_fmu import build_c_fmu
    probe = build_c_fmu("typed_probe")
    p = tmp_path / "typed_ssp.yaml"
    p.write_text(textwrap.dedent(f"""
        name: typed_ssp
        stop_time: 1
        step: 0.01
        components:
          src: {{fmu: {probe}, interface: co-simulation,
                 start: {{k_in: 3, b_in: true, mode_in: fast, x: 2.0}}}}
          dst: {{fmu: {probe}, interface: co-simulation}}
        signals:
          r: {{constant: 0.5}}
        connections:
          - r -> src.u
          - src.k_out -> dst.k_in
          - src.b_out -> dst.b_in
          - src.count -> dst.u
          - src.yf -> dst.ud
        record: [src.x, dst.x]
        """))
    ours = run_scenario(p, progress=False, analyse=False)
    path, _ = export_ssp(p, tmp_path)
    ref = simulate_ssp(str(path), stop_time=1, step_size=0.01,
                       parameter_set=_fmpy_bindings(path))
    n = len(ref)
    # x' = u + ud + k_in + (b_in ? bias : 0) + 0.5 (mode_in - 1): src 0.5 + 3 + 1 + 1,
    # dst 0 + 1.5 + 6 + 0 + 0 (count 0 into u, yf = 3 * 0.5 into ud, k 2*3, b not true)
    np.testing.assert_allclose(ours.signals["src.x"], 2.0 + 5.5 * ours.time, atol=1e-12)
    np.testing.assert_allclose(ours.signals["dst.x"], 7.5 * ours.time, atol=1e-12)
    np.testing.assert_allclose(ref["src.x"][: n - 1], ours.signals["src.x"][1:n], atol=1e-12)
    np.testing.assert_allclose(ref["dst.x"][: n - 1], ours.signals["dst.x"][: n - 1], atol=1e-12)


def test_a_component_step_travels_as_a_step_size_hint_and_its_sample_period(tmp_path, scenario):
    """A controller stepped every 2 h: its sample_period is bound to 2 h (so it samples at
    its period in a tool that steps everything every h), the step is libcosim's
    osp:StepSizeHint, and our importer gives the component that step back."""
    from cosim.master import load_plan
    from cosim.ssp.importer import read_ssp
    text = scenario.read_text().replace(
        "ctrl: {fmu: ", "ctrl: {step: 0.002, fmu: ").replace("name: dip_ssp", "name: dip_ssp2")
    p = tmp_path / "dip_ssp2.yaml"
    p.write_text(text)
    path, warnings = export_ssp(p, tmp_path)
    ssd = zipfile.ZipFile(path).read("SystemStructure.ssd").decode()
    assert '<osp:StepSizeHint value="0.002"' in ssd
    assert any("StepSizeHint" in w and "'ctrl'" in w for w in warnings)
    system = read_ssp(path)
    assert system.step == STEP and system.components["ctrl"].step == 0.002
    assert system.components["ctrl"].values["sample_period"][0] == 0.002
    assert system.components["plant"].step is None
    back = tmp_path / "back.yaml"
    back.write_text(f"name: back\nsystem: {path}\n")
    plan = load_plan(back)
    assert plan.components["ctrl"].step == 0.002 and plan.scenario.step == STEP
