"""The compiled kernel (cosim/master/kernel.c) against the Python reference loop, and instance
reuse (cosim.master.Session) against fresh runs. Both must agree bit for bit."""
from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cosim.workspace import controller_names, plant_names
from cosim.master import MasterError, Session, load_plan, run_plan
from cosim.regress.run import SCENARIOS, scenario_names
from cosim.scenario import signals as S
from tests.master_models import build

ROOT = Path(__file__).resolve().parents[1]


def scenario(tmp_path, text):
    text = textwrap.dedent(text)
    name = re.search(r"^name: (\S+)", text, re.M).group(1)
    p = tmp_path / f"{name}.yaml"       # a scenario's name equals its file's stem
    p.write_text(text)
    return p


def same(a, b):
    """Bit-identical results: samples (NaN where NaN), events, end of the run, solver work."""
    assert list(a.signals) == list(b.signals)
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k], equal_nan=True), k
    assert np.array_equal(a.time, b.time)
    assert a.events == b.events
    assert (a.diverged_at, a.failure) == (b.diverged_at, b.failure)
    assert a.stats["rhs_evals"] == b.stats["rhs_evals"]
    assert a.stats["terminated"] == b.stats["terminated"]


@pytest.fixture(scope="module")
def all_fmus(fmu):
    names = plant_names() + [c for c in controller_names()
                             if (ROOT / "controllers" / "designs" / f"{c}.yaml").is_file()]
    return {n: fmu(n) for n in names}


@pytest.mark.parametrize("name", scenario_names())
def test_kernel_equals_python_on_committed_scenario(all_fmus, name):
    """Every committed scenario: the kernel ran (no fallback) and gave the Python path's
    numbers exactly (ME-only, ME + sampled CS controller, diverging and failing runs)."""
    plan = load_plan(SCENARIOS / f"{name}.yaml")
    py = run_plan(plan, progress=False, engine="python")
    c = run_plan(plan, progress=False, engine="c")
    assert py.stats["engine"] == "python" and c.stats["engine"] == "c", c.stats["engine_note"]
    same(py, c)
    # the run did something: not a comparison of two empty results
    assert np.ptp(np.nan_to_num(c.signals[plan.record[0].label])) > 0


def _lag_loop(tmp_path, signal, ctrl="model-exchange", extra="", name="loop", stop=2):
    return scenario(tmp_path, f"""
        name: {name}
        stop_time: {stop}
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}}}
          ctrl: {{fmu: {build("gain")}, interface: {ctrl}}}
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        signals:
          ref: {signal}
        connections:
          - ref -> ctrl.r[1]
          - ctrl.u -> plant.u
          - plant.x -> ctrl.x
        record: ["plant.x[1]", "ctrl.u[1]", ref]
        {extra}
        """)


SIGNALS = {
    "square": "{square: {low: -0.1, high: 0.2, period: 0.3, duty: 0.4, start: 0.1, stop: 1.5}, unit: rad}",
    "ramp": "{ramp: {start: 0.2, stop: 1.3, from: 0, to: 20}, unit: deg}",
    "sine": "{sine: {amplitude: 0.3, frequency: 1.7, phase: 0.4, offset: 0.05, start: 0.25}}",
    "table": "{table: {points: [[0, 0], [0.3, 0.2], [0.7, -0.1], [1.6, 0.4]]}}",
    "table_hold": "{table: {points: [[0, 0], [0.3, 0.2], [0.7, -0.1], [1.6, 0.4]], "
                  "interpolation: hold}}",
    "steps": "{steps: [[0.25, 0.1], [0.5, -0.2], [1.25, 0.3]], unit: rad}",
}


@pytest.mark.parametrize("kind", sorted(SIGNALS))
@pytest.mark.parametrize("ctrl", ["model-exchange", "co-simulation"])
def test_kernel_signals_equal_python(tmp_path, kind, ctrl):
    """Each signal kind evaluated in C (left limits at breakpoints, interpolation) feeding a
    feedthrough controller, continuous or sampled: same samples as the Python path."""
    plan = load_plan(_lag_loop(tmp_path, SIGNALS[kind], ctrl))
    py, c = (run_plan(plan, progress=False, engine=e) for e in ("python", "c"))
    assert c.stats["engine"] == "c"
    same(py, c)
    assert np.ptp(c.signals["ref"]) > 0.05          # the signal moved the loop
    assert np.ptp(c.signals["ctrl.u[1]"]) > 0.05


def test_kernel_cs_only_with_scenario_event_equals_python(tmp_path):
    """Co-simulation components alone (no ODE): the doStep loop with propagation, a scenario
    event applied at the grid point after it, Integer records."""
    p = scenario(tmp_path, f"""
        name: cs_only
        stop_time: 1.5
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}, interface: co-simulation}}
          ctrl: {{fmu: {build("gain")}, interface: co-simulation, step: 0.03}}
        signals:
          ref: {{step: {{at: 0.5, after: 0.2}}}}
        connections: ["ref -> ctrl.r[1]", ctrl.u -> plant.u, plant.x -> ctrl.x]
        events: [{{at: 0.805, set: {{plant.k: 4.0}}}}]
        """)
    plan = load_plan(p)
    py, c = (run_plan(plan, progress=False, engine=e) for e in ("python", "c"))
    assert c.stats["engine"] == "c"
    same(py, c)
    assert [e for _, e in c.events] == ["scenario event"]
    assert np.ptp(c.signals["plant.x[1]"]) > 0.1


def test_unknown_signal_falls_back_to_python_and_says_why(tmp_path):
    class Custom(S.Signal):
        def __call__(self, t):
            return np.array([0.1 * t])

        def left(self, t):
            return self(t)

    plan = load_plan(_lag_loop(tmp_path, SIGNALS["ramp"]))
    plan.scenario.signals["ref"] = Custom("ref", 1, "rad", [])
    res = run_plan(plan, progress=False)
    assert res.stats["engine"] == "python"
    assert "Custom" in res.stats["engine_note"]
    assert abs(res.signals["ref"][-1] - 0.2) < 1e-12


def _fails(tmp_path, iface="model-exchange", extra="", name="fails"):
    from tests.conftest import build_fmu_cached
    return scenario(tmp_path, f"""
        name: {name}
        stop_time: 3
        step: 0.01
        components:
          p: {{fmu: {build_fmu_cached("fails_at_one")}, interface: {iface}{extra}}}
        record: ["p.x[1]", "p.x[2]"]
        """)


@pytest.mark.parametrize("iface", ["model-exchange", "co-simulation"])
def test_fmu_error_in_kernel_is_a_master_error_with_the_fmu_message(tmp_path, iface):
    """fails_at_one returns fmi2Error ("derivatives are not finite") once t > 1 s: inside
    CVODE's right-hand side (ME) or in fmi2DoStep (CS). Both engines raise the same
    MasterError, naming the call and quoting the FMU; the kernel does not crash."""
    plan = load_plan(_fails(tmp_path, iface))
    msgs = []
    for engine in ("python", "c"):
        with pytest.raises(MasterError) as e:
            run_plan(plan, progress=False, engine=engine)
        msgs.append(str(e.value))
    assert msgs[0] == msgs[1]
    assert "derivatives are not finite" in msgs[1] and "returned Error" in msgs[1]
    assert ("fmi2GetDerivatives" if iface == "model-exchange" else "fmi2DoStep") in msgs[1]
    if iface == "model-exchange":       # CVODE gave up in the step that crossed t = 1 s
        assert msgs[1].startswith("at t = 0.99 s:") or msgs[1].startswith("at t = 1 s:"), msgs[1]


# -- instance reuse ------------------------------------------------------------------------
def test_session_runs_equal_fresh_runs_bit_for_bit(tmp_path):
    """One Session: a run that diverges (an unstable gain), the plain run, another gain.
    Each equals a fresh run of a scenario file written with that setting."""
    base = load_plan(_lag_loop(tmp_path, SIGNALS["steps"]))
    files = {}
    for name, k in (("unstable", -10), ("k3", 3)):
        p = _lag_loop(tmp_path, SIGNALS["steps"], name=name)
        p.write_text(p.read_text().replace("ctrl: {fmu: ",
                                           f"ctrl: {{parameters: {{'K[1,1]': {k}}}, fmu: "))
        files[name] = p
    fresh = {"unstable": run_plan(load_plan(files["unstable"]), progress=False),
             "base": run_plan(base, progress=False),
             "k3": run_plan(load_plan(files["k3"]), progress=False)}
    assert fresh["unstable"].diverged_at is not None and fresh["base"].diverged_at is None
    for engine in ("c", "python"):
        with Session(base, engine=engine) as s:
            same(s.run({"ctrl.K[1,1]": -10.0}), fresh["unstable"])
            same(s.run(), fresh["base"])
            same(s.run([(s.var("ctrl.K[1,1]"), 3.0)]), fresh["k3"])
            same(s.run(), fresh["base"])
            assert s.runs == 4


def test_session_after_an_fmu_error_equals_a_fresh_run(tmp_path):
    """A run that ends in fmi2Error, then a slower clock that stays defined (rate 0.2):
    the same numbers as a fresh instance, and the same error again after it."""
    plan = load_plan(_fails(tmp_path))
    fresh_ok = run_plan(load_plan(_fails(tmp_path, extra=", parameters: {rate: 0.2}",
                                         name="slow")), progress=False)
    assert fresh_ok.diverged_at is None
    assert abs(fresh_ok.signals["p.x[1]"][-1] - 0.6) < 1e-9
    with Session(plan) as s:
        with pytest.raises(MasterError) as e1:
            s.run()
        same(s.run({"p.rate": 0.2}), fresh_ok)
        with pytest.raises(MasterError) as e2:
            s.run()
        assert str(e1.value) == str(e2.value)
        same(s.run({"p.rate": 0.2}), fresh_ok)


def test_session_on_the_dip_equals_fresh(all_fmus):
    """dip_anfis_tuned_ic3 with a heavier payload and another start angle, run after the
    committed scenario on the same instances: as fresh runs of plans with those values."""
    path = SCENARIOS / "dip_anfis_tuned_ic3.yaml"
    plan = load_plan(path)
    alt = load_plan(path)
    cp = alt.components["plant"]
    for name, x in (("m3", 0.8), ("theta", 0.12)):
        v = cp.vars[name]
        cp.start_values = [(w, y) for w, y in cp.start_values if w.vr != v.vr] + [(v, x)]
    fresh, fresh_alt = run_plan(plan, progress=False), run_plan(alt, progress=False)
    with Session(plan) as s:
        same(s.run(), fresh)
        r = s.run({"plant.m3": 0.8, "plant.theta": 0.12})
        same(r, fresh_alt)
        same(s.run(), fresh)
    assert not np.array_equal(fresh.signals["plant.x[2]"], fresh_alt.signals["plant.x[2]"])


def test_session_rejects_bad_overrides(tmp_path):
    plan = load_plan(_lag_loop(tmp_path, SIGNALS["steps"]))
    s = Session(plan)
    for bad, words in (({"plant.nope": 1}, "no such variable"),
                       ({"ctrl.u[1]": 1.0}, "cannot be given a start value"),
                       ({"nocomp.x": 1}, "no such variable")):
        with pytest.raises(ValueError, match=words):
            s.run(bad)
    # a value outside the bound the FMU enforces and declares (min in its
    # modelDescription): refused before the run, and the session goes on
    with pytest.raises(ValueError, match="tau = -1 s is outside its declared range"):
        s.run({"plant.tau": -1.0})
    assert s.run({"plant.tau": 0.25}).diverged_at is None
    s.close()


def test_cli_engine_option(tmp_path):
    """`run --engine python` and the default write the same CSV."""
    from cosim.cli import main
    p = _lag_loop(tmp_path, SIGNALS["square"])
    outs = []
    for extra in ([], ["--engine", "python"]):
        out = tmp_path / ("out" + "".join(extra))
        main(["run", "-q", str(p), "--out", str(out)] + extra)
        outs.append((out / "loop" / "loop.csv").read_text())
    assert outs[0] == outs[1] and len(outs[0].splitlines()) > 100
    assert math.isfinite(float(outs[0].splitlines()[-1].split(",")[1]))


def test_kernel_is_compiled_into_the_cache_and_without_gcc_the_python_path_runs(
        tmp_path, monkeypatch):
    """First use compiles kernel.c into $COSIM_CACHE/kernel/ (named by the source hash); with
    no compiler and no cached library, runs fall back to Python and say why."""
    from cosim.master import kernel
    plan = load_plan(_lag_loop(tmp_path, SIGNALS["sine"]))
    ref = run_plan(plan, progress=False, engine="python")
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(kernel, "_lib", None)
    res = run_plan(plan, progress=False)
    assert res.stats["engine"] == "c"
    assert len(list((tmp_path / "cache" / "kernel").glob("kernel_*.so"))) == 1
    same(ref, res)
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "empty"))
    monkeypatch.setattr(kernel, "_lib", None)
    monkeypatch.setattr(kernel.shutil, "which", lambda name: None)
    res = run_plan(plan, progress=False)
    assert res.stats["engine"] == "python" and "gcc not found" in res.stats["engine_note"]
    same(ref, res)


def test_session_signal_override_equals_a_fresh_run(tmp_path):
    """A signal replaced for one run (a constant, then another Signal), then the plan's own
    again: each equals a fresh run of a scenario file written with that signal."""
    base = _lag_loop(tmp_path, SIGNALS["steps"])
    const = _lag_loop(tmp_path, "{constant: 0.15, unit: rad}", name="const")
    sq = _lag_loop(tmp_path, SIGNALS["square"], name="sq")
    fresh = {k: run_plan(load_plan(p), progress=False) for k, p in
             (("base", base), ("const", const), ("sq", sq))}
    square = load_plan(sq).scenario.signals["ref"]
    for engine in ("c", "python"):
        with Session(load_plan(base), engine=engine) as s:
            same(s.run(signals={"ref": 0.15}), fresh["const"])
            same(s.run(), fresh["base"])
            same(s.run(signals={"ref": square}), fresh["sq"])
            same(s.run(signals={"ref": 0.15}), fresh["const"])
            with pytest.raises(ValueError, match="width 1"):
                s.run(signals={"ref": [1.0, 2.0]})
            with pytest.raises(ValueError, match="no such signal"):
                s.run(signals={"nope": 1.0})
    assert fresh["const"].signals["ref"][-1] == 0.15


def test_fresh_run_on_a_kept_library_equals_a_newly_loaded_one(tmp_path):
    """Freed instances leave their loaded library for the next instance of the same FMU
    (component._spare): a run on it equals one after the library was unloaded and loaded
    again, and it is the same wrapper object (no second ~10 ms fmpy wrapper build)."""
    from cosim.master import component
    plan = load_plan(_lag_loop(tmp_path, SIGNALS["table"]))
    for pool in component._spare.values():
        for f in pool:
            f.freeLibrary()
    component._spare.clear()
    first = run_plan(plan, progress=False)
    kept = {k: list(v) for k, v in component._spare.items()}
    assert len(kept) == 2 and all(len(v) == 1 for v in kept.values())
    again = run_plan(plan, progress=False)
    assert all(component._spare[k][0] is v[0] for k, v in kept.items())
    same(first, again)


def _num(x: float) -> str:
    return format(x, ".17e")        # exact, and a float to YAML 1.1 (1e-12 would be a string)


def _signal_text(draw, st):
    kind = draw(st.sampled_from(["square", "ramp", "sine", "table", "hold", "steps"]))
    t = sorted(draw(st.lists(st.floats(0.0, 1.4), min_size=2, max_size=4, unique=True)))
    v = [_num(x) for x in draw(st.lists(st.floats(-0.5, 0.5), min_size=len(t),
                                        max_size=len(t)))]
    if kind == "square":
        return (f"{{square: {{low: {v[0]}, high: {v[1]}, period: {_num(0.05 + t[1])}, "
                f"duty: {_num(draw(st.floats(0.1, 0.9)))}, start: {_num(t[0])}}}}}")
    if kind == "ramp":
        t[1] = max(t[1], t[0] + 0.01)
        return f"{{ramp: {{start: {_num(t[0])}, stop: {_num(t[1])}, from: {v[0]}, to: {v[1]}}}}}"
    if kind == "sine":
        return (f"{{sine: {{amplitude: {v[0]}, frequency: {_num(1 + 3 * t[1])}, "
                f"phase: {v[1]}, start: {_num(t[0])}}}}}")
    pts = ", ".join(f"[{_num(a)}, {b}]" for a, b in zip(t, v))
    if kind == "steps":
        return f"{{steps: [{pts}]}}"
    return f"{{table: {{points: [{pts}]{', interpolation: hold' if kind == 'hold' else ''}}}}}"


def test_kernel_equals_python_on_random_loops():
    """Property: random signals (kind, breakpoints on or off the grid, values), controller
    as ME or sampled CS with its own period, a tunable-gain event: kernel == Python, bit
    for bit."""
    import tempfile

    from hypothesis import given, settings
    from hypothesis import strategies as st

    @settings(max_examples=12, deadline=None, derandomize=True, database=None)
    @given(st.data())
    def check(data):
        sig = _signal_text(data.draw, st)
        ctrl = data.draw(st.sampled_from(["model-exchange", "co-simulation"]))
        extra = ""
        if ctrl == "co-simulation":
            extra = f"step: {data.draw(st.sampled_from([0.01, 0.02, 0.05]))}"
        t_ev = data.draw(st.floats(0.05, 1.9))
        with tempfile.TemporaryDirectory() as d:
            p = _lag_loop(Path(d), sig, ctrl, name="prop",
                          extra=f"events: [{{at: {_num(t_ev)}, set: {{plant.k: 3.0}}}}]")
            if extra:
                p.write_text(p.read_text().replace("interface: co-simulation",
                                                   f"interface: co-simulation, {extra}"))
            plan = load_plan(p)
            py, c = (run_plan(plan, progress=False, engine=e) for e in ("python", "c"))
        assert c.stats["engine"] == "c"
        same(py, c)

    check()
