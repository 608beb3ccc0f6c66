"""The exported SSP is the experiment: lqi_120deg with its wheel-speed pulse, exported at a
step its sampled LQI survives, runs in fmpy's simulate_ssp, libcosim and Ecos as in our own
master running the same archive under `communication: {order: jacobi}` (the exchange those
three use), the loop moves, the signal-source FMUs are the scenario's signals, the exported
step is checked against the sampled loop's stability bound and the claims' margins, and two
exports are the same bytes.

Measured (2026-12-24, H = 50 us, over [0, 2.2] s, max |engine - ours| / range of ours over
plant.x[1], x[3], x[8], ctrl.u[1], u[3] and the pulse): fmpy 1.4e-12 (its clock adds the
step up, so the plant's step ends differ in the last bits), libcosim 9.5e-14, Ecos 1.4e-12
(plant states; its ctrl.u is read after the new inputs were set, see test_ecos...). The
bound asserted is 1e-9 of each signal's range.
"""
from __future__ import annotations

import math
import textwrap
import zipfile

import numpy as np
import pytest

from cosim.runner import run_scenario
from cosim.ssp import export_ssp
from cosim.ssp.export import PARAMETER_SET

H = 5e-5          # below the Jacobi bound of the sampled LQI (73 us; 146 us Gauss-Seidel)
STOP = 2.2        # the pulse starts at 2 s: 0.2 s of the loop moving
SIGNALS = ["plant.x[1]", "plant.x[3]", "plant.x[8]", "ctrl.u[1]", "ctrl.u[3]",
           "wheel_speed_ref.y"]
TOL = 1e-9        # of each signal's range


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A fresh signal-FMU cache for this module (COSIM_CACHE)."""
    mp = pytest.MonkeyPatch()
    d = tmp_path_factory.mktemp("cache")
    mp.setenv("COSIM_CACHE", str(d))
    yield d
    mp.undo()


@pytest.fixture(scope="module")
def exported(tmp_path_factory, cache):
    from tests.conftest import ROOT, build_fmu_cached
    build_fmu_cached("coaxial_arm"), build_fmu_cached("coaxial_arm_lqi")
    out = tmp_path_factory.mktemp("lqi_ssp")
    path, warnings = export_ssp(ROOT / "scenarios" / "lqi_120deg.yaml", out, step=H)
    return path, warnings


@pytest.fixture(scope="module")
def ours(exported):
    """Our master on the archive itself, Jacobi exchange, the archive's step."""
    path, _ = exported
    sc = path.parent / "lqi_jacobi.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: lqi_jacobi
        system: {path}
        stop_time: {STOP}
        communication: {{order: jacobi}}
        record: [{', '.join(f'"{s}"' for s in SIGNALS)}]
        """))
    res = run_scenario(sc, progress=False, analyse=False)
    assert res.time[1] - res.time[0] == pytest.approx(H, rel=1e-12)   # the archive's step
    return res


def _ssd(path):
    return zipfile.ZipFile(path).read("SystemStructure.ssd").decode()


def _deviation(label, got, want):
    return np.max(np.abs(got - want)) / np.ptp(want)


def test_archive_carries_step_sample_period_and_the_pulse(exported):
    from fmpy.ssp.ssd import read_ssd
    path, warnings = exported
    ssd = read_ssd(str(path), validate=True)              # the SSP 1.0 schema
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"plant", "ctrl", "wheel_speed_ref"}
    bound = {(c.name, p.name): float(p.value) for c in ssd.system.elements
             for pb in c.parameterBindings for ps in pb.parameterValues for p in ps.parameters}
    assert bound[("ctrl", "sample_period")] == H            # the law sampled at the step
    assert bound[("wheel_speed_ref", "sample_period")] == H
    assert {ps.name for c in ssd.system.elements for pb in c.parameterBindings
            for ps in pb.parameterValues} == {PARAMETER_SET}
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}
    assert ("wheel_speed_ref", "y", "ctrl", "r[2]") in conns
    text = _ssd(path)
    assert f'<osp:FixedStepAlgorithm baseStepSize="{H!r}"' in text
    assert 'startTime="0.0" stopTime="10.0"' in text
    # below the bound: no stability warning; what SSP cannot carry is still said
    assert not any("unstable" in w for w in warnings)
    assert any("solver settings" in w for w in warnings)


def test_libcosim_takes_the_step_from_the_archive_and_equals_our_master(exported, ours):
    """libcosim without a step argument: the archive's osp:FixedStepAlgorithm. Its observer
    samples after each step before the inputs of t arrive, as our Jacobi record does."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    path, _ = exported
    ex = CosimExecution.from_ssp_file(str(path))            # no step_size given
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    n = round(STOP / H)
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = {}
    for lab in SIGNALS:
        comp, var = lab.split(".", 1)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(slaves[comp])}[var]
        refs[lab] = (slaves[comp], vr)
        obs.start_time_series(slaves[comp], vr, CosimVariableType.REAL)
    assert ex.simulate_until(round(STOP * 1e9))
    for lab, (idx, vr) in refs.items():
        t, _, v = obs.time_series_real_samples(idx, vr, from_step=0, sample_count=n + 1)
        t = np.asarray(t) * 1e-9
        assert len(t) >= n and np.allclose(np.diff(t), H, rtol=1e-6)   # its step is H
        k = np.rint(t / H).astype(int)
        assert _deviation(lab, np.asarray(v), ours.signals[lab][k]) <= TOL, lab


def _fmpy_parameters(path, **override):
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
    params = {f"{c.name}.{p.name}": (p.type, p.value) for c in read_ssd(str(path)).system.elements
              for pb in c.parameterBindings for ps in pb.parameterValues for p in ps.parameters}
    params.update({k: ("Real", v) for k, v in override.items()})
    return ParameterSet(name="bindings", parameters=[
        Parameter(name=k, type=t, value=v) for k, (t, v) in params.items()])


def test_fmpy_equals_our_master_from_just_before_the_pulse(exported, ours):
    """fmpy's Python loop costs about 120 us a step, so it starts at 1.9 s: the loop is
    exactly at rest before the pulse (asserted on our run), the FMUs start at rest, and
    the signal source's start_time is set to the run's start. fmpy ignores the bindings
    (passed as its parameter set) and labels the values after the step from t_k with t_k,
    so its row k is our t_(k+1)."""
    from fmpy.ssp.simulation import simulate_ssp
    path, _ = exported
    k0 = round(1.9 / H)
    assert all(np.all(ours.signals[s][: round(2.0 / H)] == 0.0) for s in SIGNALS)
    t0 = k0 * H
    ref = simulate_ssp(str(path), start_time=t0, stop_time=STOP, step_size=H,
                       parameter_set=_fmpy_parameters(path, **{
                           "wheel_speed_ref.start_time": t0}))
    n = len(ref)
    assert n >= round((STOP - t0) / H) - 1
    for lab in SIGNALS:
        want = ours.signals[lab][k0 + 1: k0 + 1 + n]
        assert _deviation(lab, ref[lab][: len(want)], want) <= TOL, lab


def test_ecos_equals_our_master(exported, ours):
    """Ecos takes the step as an argument and applies the bindings as one named parameter
    set (PARAMETER_SET). Read after each step, the plant's outputs and the pulse are our
    Jacobi run's; Ecos has already set the new inputs then, so a feedthrough output (the
    LQI's u) reads as the law evaluated on them, which is not what was held: not compared."""
    from ecospy import EcosSimulation, SimulationListener
    path, _ = exported
    sim = EcosSimulation(H, ssp_path=str(path))
    labels = [s for s in SIGNALS if not s.startswith("ctrl.")]
    ids = [s.replace(".", "::", 1) for s in labels]
    rows = []

    class Record(SimulationListener):
        def post(self, info):
            rows.append([info.time] + [sim.get_real(i) for i in ids])
    sim.add_listener("record", Record())
    assert sim.init(0.0, PARAMETER_SET)
    assert sim.get_real("ctrl::sample_period") == H         # the binding applied
    rows.append([0.0] + [sim.get_real(i) for i in ids])
    sim.step(round(STOP / H))
    sim.terminate()
    sim.free()
    a = np.array(rows)
    assert np.all(np.isfinite(a)) and a[-1, 0] == pytest.approx(STOP, abs=H / 2)
    k = np.rint(a[:, 0] / H).astype(int)
    for j, lab in enumerate(labels):
        assert _deviation(lab, a[:, j + 1], ours.signals[lab][k]) <= TOL, lab


def test_the_pulse_moves_the_wheel_and_equals_its_definition(ours):
    """The loop is not at rest: the pulse (120 deg/s from 2 s, numpy from its YAML
    definition) is what reaches ctrl.r[2], and the wheel speed follows it."""
    t = np.arange(len(ours.time)) * H
    pulse = np.where((t >= 2.0) & (t < 7.0), 120.0, 0.0) * math.pi / 180
    np.testing.assert_array_equal(ours.signals["wheel_speed_ref.y"], pulse)
    wheel = ours.signals["plant.x[8]"]                      # phi_dot, rad/s
    assert np.ptp(wheel) > 0.5 and wheel[-1] > 0.5          # 0.2 s after the step: > 0.5 rad/s


def test_the_stability_warning_above_the_bound_and_not_below(exported, ours, tmp_path):
    """At 100 us (above the Jacobi bound, 73 us; below Gauss-Seidel's 146 us) the export
    says the sampled loop is unstable there, naming both bounds; at 50 us it does not."""
    from tests.conftest import ROOT
    _, below = exported
    _, above = export_ssp(ROOT / "scenarios" / "lqi_120deg.yaml", tmp_path, step=1e-4)
    lines = [w for w in above if "unstable" in w]
    assert len(lines) == 1 and "'ctrl' (coaxial_arm_lqi)" in lines[0]
    assert "under the Jacobi exchange" in lines[0] and "146 us" in lines[0]
    assert not any("unstable" in w for w in below)
    # and at 100 us the archive does diverge under Jacobi exchange (our master on its
    # FMUs): 0.2 s after the pulse the wheel spins at 167 rad/s (measured), against
    # 1.03 rad/s at 50 us
    sc = tmp_path / "lqi_100us.yaml"
    sc.write_text(f"name: lqi_100us\nsystem: {tmp_path / 'lqi_120deg' / 'lqi_120deg.ssp'}\n"
                  f"stop_time: {STOP}\ncommunication: {{order: jacobi}}\nrecord: [plant.x]\n")
    wild = run_scenario(sc, progress=False, analyse=False).signals["plant.x[8]"]
    assert np.max(np.abs(wild)) > 100 > 2 > np.max(np.abs(ours.signals["plant.x[8]"]))


def test_a_claim_margin_is_checked_when_one_is_stored(tmp_path):
    """With results/margins/lqi_120deg.json current (its claims held to 142 us and failed at
    149 us: the README's numbers), a step beyond that is one warning line per claim."""
    from cosim.margin import ClaimMargin, Margin, store
    from cosim.master import load_plan
    from cosim.ssp.step_checks import margin_warnings
    from tests.conftest import ROOT
    sc = ROOT / "scenarios" / "lqi_120deg.yaml"
    plan = load_plan(sc)
    m = Margin("lqi_120deg", 1e-3, "h", [ClaimMargin(37, "tip", "claim", 142e-6, 149e-6, "x"),
                                         ClaimMargin(39, "wheel", "claim", 142e-6, 149e-6, "y")])
    store(m, sc, tmp_path)
    assert margin_warnings(plan, 1e-4, tmp_path) == []
    lines = margin_warnings(plan, 1.5e-4, tmp_path)
    assert len(lines) == 2 and "(line 37) 'tip' held up to h = 142 us" in lines[0]
    assert "not checked" in margin_warnings(plan, 1e-4, tmp_path / "none")[0]


def test_two_exports_are_the_same_bytes(exported, tmp_path, monkeypatch):
    """The signal FMU rebuilt from scratch (an empty cache) and the archive: same bytes."""
    from tests.conftest import ROOT
    path, _ = exported
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    again, _ = export_ssp(ROOT / "scenarios" / "lqi_120deg.yaml", tmp_path, step=H)
    assert len(list((tmp_path / "cache" / "signal_fmus").glob("*/signal_wheel_speed_ref.fmu"))) == 1
    assert again.read_bytes() == path.read_bytes()


# --- the signal sources against their definitions ---------------------------------------------

SIG_STEP, SIG_STOP = 0.01, 1.0


@pytest.fixture(scope="module")
def signals_archive(tmp_path_factory, cache):
    """Every kind of signal into the inputs of the FMUs the module already uses."""
    from tests.conftest import build_fmu_cached
    a, c = build_fmu_cached("coaxial_arm"), build_fmu_cached("coaxial_arm_lqi")
    d = tmp_path_factory.mktemp("signals")
    p = d / "signal_kinds.yaml"
    p.write_text(textwrap.dedent(f"""
        name: signal_kinds
        stop_time: {SIG_STOP}
        step: {SIG_STEP}
        components:
          a: {{fmu: {a}, interface: co-simulation}}
          c: {{fmu: {c}, interface: co-simulation}}
        signals:
          st: {{steps: [[0, [1, 2, 3, 4, 5, 6, 7, 8]], [0.25, [-1, 0, 1, 2, 3, 4, 5, 6]],
                        [0.6, [8, 7, 6, 5, 4, 3, 2, 1]]]}}
          sq: {{square: {{low: -1, high: 2, period: 0.2, duty: 0.3, start: 0.1, stop: 0.9}}}}
          rp: {{ramp: {{start: 0.2, stop: 0.7, from: -1, to: 3}}}}
          tb: {{table: {{points: [[0, 0], [0.1, 1], [0.35, -2], [0.5, -2], [0.8, 4]]}}}}
          sn: {{sine: {{amplitude: 20, frequency: 3, phase: 0.5, offset: 2.5, start: 0.3}},
                unit: deg}}
        connections:
          - st -> c.x
          - sq -> a.u[1]
          - rp -> a.u[2]
          - tb -> a.u[3]
          - sn -> c.r[1]
        record: [a.u, c.u]
        """))
    path, _ = export_ssp(p, d)
    return path


def _numpy_signals(t):
    """The YAML definitions above, evaluated with numpy (values in the inputs' units)."""
    st = np.where((t >= 0.6)[:, None], [8.0, 7, 6, 5, 4, 3, 2, 1],
                  np.where((t >= 0.25)[:, None], [-1.0, 0, 1, 2, 3, 4, 5, 6],
                           [1.0, 2, 3, 4, 5, 6, 7, 8]))
    ph = (t - 0.1) / 0.2
    sq = np.where((t >= 0.1) & (t < 0.9) & (ph - np.floor(ph) < 0.3), 2.0, -1.0)
    rp = np.where(t <= 0.2, -1.0, np.where(t >= 0.7, 3.0, -1 + 4 * (t - 0.2) / 0.5))
    tb = np.interp(t, [0, 0.1, 0.35, 0.5, 0.8], [0, 1, -2, -2, 4])
    sn = np.where(t < 0.3, 2.5 + 20 * np.sin(0.5),
                  2.5 + 20 * np.sin(2 * np.pi * 3 * (t - 0.3) + 0.5))
    return {"st": st, "sq": sq, "rp": rp, "tb": tb, "sn": sn * np.pi / 180}     # deg -> rad


def test_signal_source_fmus_equal_the_signals_at_the_samples(signals_archive, tmp_path):
    """Each signal FMU of the archive, run alone in fmpy (co-simulation at its sample
    period), gives the scenario's signal at every sample t_k = k h, in the unit of the input
    it feeds (deg into rad): to 1e-12 of its range (measured: 0 for the piecewise
    constant, square, ramp and sine, 2.2e-16 for the table)."""
    from fmpy import simulate_fmu
    n = round(SIG_STOP / SIG_STEP) + 1
    t = np.arange(n) * SIG_STEP
    want = _numpy_signals(t)
    with zipfile.ZipFile(signals_archive) as z:
        names = sorted(x for x in z.namelist() if x.startswith("resources/signal_"))
        assert names == [f"resources/signal_{s}.fmu" for s in sorted(want)]
        for s, w in want.items():
            fmu = tmp_path / f"signal_{s}.fmu"
            fmu.write_bytes(z.read(f"resources/signal_{s}.fmu"))
            outs = ["y"] if w.ndim == 1 else [f"y[{j + 1}]" for j in range(w.shape[1])]
            res = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=SIG_STOP,
                               step_size=SIG_STEP, output_interval=SIG_STEP, output=outs)
            got = np.column_stack([res[o] for o in outs])
            w2 = w.reshape(n, -1)
            assert got.shape == w2.shape, s
            assert np.max(np.abs(got - w2)) <= 1e-12 * max(np.ptp(w2), 1.0), s


def test_a_signal_that_cannot_be_carried_is_refused_naming_its_field(tmp_path, monkeypatch):
    """Into an Integer input (signal FMUs are Real) or with more breakpoints than the
    export writes: one ScenarioError naming `signals.<name>` and its line, no archive."""
    from cosim.scenario.errors import ScenarioError
    from cosim.ssp import signal_fmu
    from tests.fmi_models.c_fmu import build_c_fmu
    probe = build_c_fmu("typed_probe")
    p = tmp_path / "refused.yaml"
    p.write_text(textwrap.dedent(f"""
        name: refused
        stop_time: 1
        step: 0.01
        components:
          m: {{fmu: {probe}, interface: co-simulation}}
        signals:
          gear: {{steps: [[0, 1], [0.5, 3]]}}
        connections:
          - gear -> m.k_in
        """))
    with pytest.raises(ScenarioError, match=r"signals\.gear: feeds the Integer input") as e:
        export_ssp(p, tmp_path)
    assert e.value.line == 8                                  # the signal's own line
    p.write_text(p.read_text().replace("gear -> m.k_in", "gear -> m.u"))
    monkeypatch.setattr(signal_fmu, "MAX_POINTS", 1)
    with pytest.raises(ScenarioError, match=r"signals\.gear: cannot be exported .* 2 "
                       r"breakpoints"):
        export_ssp(p, tmp_path)
    assert not (tmp_path / "refused" / "refused.ssp").exists()


def test_the_signal_fmu_cache_keeps_the_most_recently_used(signals_archive, cache, monkeypatch):
    """Every export adds a folder per signal content: past CACHE_KEEP the least recently
    used go (here 2 kept after the folders of this module and one new build)."""
    from cosim.scenario import signals as sg
    from cosim.ssp import signal_fmu
    before = list((cache / "signal_fmus").iterdir())
    assert len(before) >= 5                   # the five signal kinds at least
    monkeypatch.setattr(signal_fmu, "CACHE_KEEP", 2)
    s = sg.Ramp("fresh", "", 0.0, 1.0, 0.0, 1.0)
    signal_fmu.build_signal_fmu(signal_fmu.signal_system(s, 0.5, 0.0, [1.0], [""],
                                                         "signal_fresh", 1.0), ["linux64"])
    after = list((cache / "signal_fmus").iterdir())
    assert len(after) == 2 and any((d / "signal_fresh.fmu").is_file() for d in after)


def test_the_jacobi_loop_of_the_lqi_two_ways():
    """The Jacobi stability check two ways: the design's gain on the plant with the
    integrators integrated exactly (linear.sampled_spectral_radius) and the controller FMU's
    own law, its integrators advanced by forward Euler (sampling.loop_spectral_radius),
    each with the law acting on the states one exchange late. They agree where the loop is
    unstable (1e-6: they differ by the integrators' discretisation); the exact one says
    stable at 50 us and, without the delay, at 100 us (the Gauss-Seidel bound is 146 us)."""
    from cosim.control.designs import load_design
    from cosim.control.linear import sampled_spectral_radius
    from cosim.control.sampling import _workspace_module, linear_plant, loop_spectral_radius
    design = load_design("coaxial_arm_lqi")
    plant, A, B = linear_plant(design)
    ctrl = _workspace_module("coaxial_arm_lqi").system(design)
    K, C = np.asarray(design["K"]), design["C_int"]
    for T in (8e-5, 1e-4, 1.5e-4):
        exact = sampled_spectral_radius(A, B, K, T, C_int=C, delay=True)
        euler = loop_spectral_radius(plant, ctrl, T, delay=True)
        assert exact > 1 and euler == pytest.approx(exact, rel=1e-6), T
    assert sampled_spectral_radius(A, B, K, 5e-5, C_int=C, delay=True) < 1
    assert sampled_spectral_radius(A, B, K, 1e-4, C_int=C) < 1
