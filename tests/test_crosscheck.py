"""`cosim crosscheck` (cosim/crosscheck/): two cheap scenarios exported as SSP, run by Ecos,
libcosim and fmpy, compared with our master's Jacobi run of the same archive and judged again.

The bounds are the engines' conventions, measured (cosim/crosscheck/pagedata.py explains them):
- Ecos and libcosim step the same FMUs with the same Jacobi exchange: the DIP with its LQR
  (a memoryless law) agrees to rounding, 1e-14 of range (bound 1e-12), once Ecos's controller
  output, read after its exchange, is compared with our next sample.
- fmpy starts its connectors at 0, so its first step runs the plant with u = 0 where ours
  passes the LQR's initial force: its states stay within 6 % of their range (bound 10 %); on
  the uncoupled three-link plant, where no connector exists, it agrees to 5e-12 (bound 1e-9),
  which checks its timing (row k = our t_(k+1)) and the bindings passed as its parameter set.
- Every verdict (claims, checks) is the same on every engine.
"""
from __future__ import annotations

import json
import sys
import zipfile

import pytest

from cosim.cli import main

STATES = [f"plant.x[{i}]" for i in range(1, 7)]


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    from tests.conftest import build_fmu_cached
    for name in ("dip_payload", "dip_payload_lqr", "trlm"):
        build_fmu_cached(name)
    out = tmp_path_factory.mktemp("xc")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["crosscheck", "dip_lqr_ic1", "trlm_free", "--out", str(out)])
    doc = json.loads((out / "crosscheck" / "crosscheck.json").read_text())
    return rc, buf.getvalue(), doc, out


def _rows(doc, name):
    sc = next(s for s in doc["scenarios"] if s["name"] == name)
    assert sc["status"] == "exported", sc.get("why")
    return sc, {r["engine"]: r for r in sc["engines"]}


def test_progress_lines_and_exit_code(checked):
    rc, text, doc, _ = checked
    assert rc == 0
    for name in ("dip_lqr_ic1", "trlm_free"):
        for engine in ("ecos", "libcosim", "fmpy"):
            assert f"crosscheck {name}: {engine} ran, deviation" in text
    assert "crosscheck: 2 of 2 scenarios exported; 6 of 6 engine runs ran, 6 with our verdicts" \
        in text


def test_ecos_and_libcosim_equal_ours_to_rounding(checked):
    _, _, doc, _ = checked
    sc, rows = _rows(doc, "dip_lqr_ic1")
    # our master imports the archive (its bindings: the states' start parameters) and runs
    # it exactly as it runs the scenario file's CS form
    assert sc["source_deviation"] == 0.0 and sc["not_judged"] == []
    for engine in ("ecos", "libcosim"):
        r = rows[engine]
        assert r["status"] == "ran"
        assert r["deviation"] <= 1e-12, (engine, r["worst"], r["deviation"])
        assert set(r["per_signal"]) >= set(STATES) | {"ctrl.u[1]"}
    assert rows["ecos"]["after_exchange"] == ["ctrl.u[1]"]
    assert rows["libcosim"]["after_exchange"] == []


def test_fmpy_within_its_zero_start(checked):
    _, _, doc, _ = checked
    _, rows = _rows(doc, "dip_lqr_ic1")
    r = rows["fmpy"]
    assert max(r["per_signal"][s] for s in STATES) <= 0.10
    assert r["deviation_start"] > 1e-3         # the zero-started first step shows at once
    assert any("zero-started" in n for n in r["notes"])
    _, free = _rows(doc, "trlm_free")
    for engine, row in free.items():
        assert row["deviation"] <= 1e-9, (engine, row["worst"], row["deviation"])


def _jacobi_loop(archive, n, grid):
    """An independent Jacobi loop over the archive's DIP and LQR (fmpy's FMU2Slave, the
    archive's bindings set before initialisation): plant states at t_0 .. t_n, stepping from
    grid[k] by grid[k+1] - grid[k]."""
    import tempfile
    import numpy as np
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from cosim.crosscheck.archive import bindings
    d = tempfile.mkdtemp()
    zipfile.ZipFile(archive).extractall(d)
    fmus = {}
    for name, file in (("plant", "dip_payload"), ("ctrl", "dip_payload_lqr")):
        fmu = f"{d}/resources/{file}.fmu"
        md = read_model_description(fmu)
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), instanceName=name,
                      modelIdentifier=md.coSimulation.modelIdentifier)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        for comp, var, type_, x in bindings(archive):
            if comp == name and type_ == "Real":
                s.setReal([vr[var]], [x])
        s.enterInitializationMode()
        fmus[name] = (s, vr)
    (p, pv), (c, cv) = fmus["plant"], fmus["ctrl"]
    xs, cx = ([v[f"x[{i}]"] for i in range(1, 7)] for v in (pv, cv))
    c.setReal(cx, p.getReal(xs))
    p.setReal([pv["u[1]"]], c.getReal([cv["u[1]"]]))
    p.exitInitializationMode()
    c.exitInitializationMode()
    out = [p.getReal(xs)]
    for k in range(n):
        x, u = p.getReal(xs), c.getReal([cv["u[1]"]])      # Jacobi: both read, then set
        p.setReal([pv["u[1]"]], u)
        c.setReal(cx, x)
        for s in (p, c):
            s.doStep(grid[k], grid[k + 1] - grid[k])
        out.append(p.getReal(xs))
    return np.array(out)


def test_the_last_bit_is_the_time_grid(checked):
    """The explanation the page gives for the last-bit differences, checked with an
    independent loop: stepping on our grid (t_k = k h in doubles) reproduces our master bit
    for bit, stepping on integer nanoseconds (t_k = k 10^6 ns / 1e9) reproduces libcosim bit
    for bit, on an accumulated grid (t += h) Ecos, and the grids differ in the last bit."""
    import numpy as np
    from cosim.crosscheck import libcosim
    from cosim.crosscheck.archive import components, export
    from cosim.crosscheck.compare import labels_of
    from cosim.runner import run
    from tests.conftest import ROOT
    _, _, doc, out = checked
    a = export(ROOT / "scenarios" / "dip_lqr_ic1.yaml", out / "again")
    res = run(a.plan, progress=False, analyse=False)
    n = 1000                                    # 1 s of the run at 1 ms
    ours = np.array([res.signals[s][: n + 1] for s in STATES]).T
    mine = _jacobi_loop(a.path, n, [k * 1e-3 for k in range(n + 1)])
    assert np.array_equal(mine, ours)
    ns = _jacobi_loop(a.path, n, [k * 1_000_000 / 1e9 for k in range(n + 1)])
    labels = labels_of(a.plan, STATES, components(a.path))
    got = libcosim.run(a.path, labels, 1.0, 1e-3)
    theirs = np.array([got[s][1] for s in STATES]).T          # t_1 .. t_n
    assert np.array_equal(ns[1:], theirs)
    assert 0 < np.max(np.abs(ns - mine)) < 1e-12
    from cosim.crosscheck import ecos              # Ecos: t_(k+1) = t_k + h, accumulated
    acc = [0.0]
    for _ in range(n):
        acc.append(acc[-1] + 1e-3)
    got = ecos.run(a.path, labels, 1.0, 1e-3)
    assert np.array_equal(_jacobi_loop(a.path, n, acc)[1:],
                          np.array([got[s][1][1:] for s in STATES]).T)


def test_verdicts_equal_and_not_trivial(checked):
    _, _, doc, _ = checked
    for name in ("dip_lqr_ic1", "trlm_free"):
        sc, rows = _rows(doc, name)
        ours = [v["status"] for v in sc["ours"]]
        assert ours and "holds" in ours
        for engine, r in rows.items():
            assert r["verdicts_equal"], (name, engine, r["verdicts"])
            assert [v["theirs"] for v in r["verdicts"]] == ours
    # the balance claim on the DIP was judged on each engine's own signals: the settling time
    # it reads differs between engines as their signals do (fmpy's by more than rounding)
    _, rows = _rows(doc, "dip_lqr_ic1")
    st = {e: next(v for v in r["verdicts"] if v["expect"].startswith("settling_time"))
          for e, r in rows.items()}
    assert abs(st["libcosim"]["value_theirs"] - st["libcosim"]["value_ours"]) < 1e-9
    assert st["fmpy"]["value_theirs"] != st["fmpy"]["value_ours"]


def test_a_refused_scenario_says_why(tmp_path):
    from cosim.crosscheck.run import crosscheck
    from tests.conftest import ROOT
    doc = crosscheck([ROOT / "scenarios" / "dip_lqr_payload_change.yaml"], out_root=tmp_path,
                     say=lambda s: None, write=False)
    sc = doc["scenarios"][0]
    # SSP 1.0 has no timed parameter changes: the exporter names the event, and so do we
    assert sc["status"] == "refused" and sc["engines"] == []
    assert "cannot carry the experiment" in sc["why"] and "event at t = 3 s" in sc["why"]


def test_an_engine_that_cannot_run_is_refused_with_its_reason(checked, tmp_path, monkeypatch):
    """An archive whose FMU lost its binary: each engine's row is `refused` with the engine's
    own reason; an engine whose package cannot be imported likewise; never a traceback."""
    from cosim.crosscheck.archive import Archive, components, cs_plan
    from cosim.crosscheck.compare import labels_of
    from cosim.crosscheck.run import run_engine
    from cosim.runner import run
    from tests.conftest import ROOT
    _, _, doc, out = checked
    sc, _ = _rows(doc, "dip_lqr_ic1")
    good = zipfile.ZipFile(sc["archive"])
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(broken, "w") as z:
        for info in good.infolist():
            data = good.read(info)
            if info.filename == "resources/dip_payload_lqr.fmu":
                import io
                src, buf = zipfile.ZipFile(io.BytesIO(data)), io.BytesIO()
                with zipfile.ZipFile(buf, "w") as inner:
                    for i in src.infolist():
                        if not i.filename.startswith("binaries/"):
                            inner.writestr(i, src.read(i))
                data = buf.getvalue()
            z.writestr(info, data)
    plan = cs_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")
    res = run(plan, progress=False)
    archive = Archive("dip_lqr_ic1", plan, broken, [])
    labels = labels_of(plan, res.signals, components(broken))
    for engine in ("ecos", "libcosim", "fmpy"):
        r = run_engine(engine, archive, res, labels)
        assert r["status"] == "refused", (engine, r)
        assert r["why"] and "\n" not in r["why"].strip(), r["why"]
        if engine != "libcosim":        # libcosim's own message names no file
            assert "dip_payload_lqr.so" in r["why"], r["why"]
    import builtins
    real_import = builtins.__import__

    def no_tbb(name, *a, **kw):     # what loading libecosc.so raises without libtbb12
        if name == "ecospy":
            raise OSError("libtbb.so.12: cannot open shared object file: No such file or "
                          "directory")
        return real_import(name, *a, **kw)
    # the import failures reach the engine's child only through a fork of this process
    import multiprocessing as mp

    from cosim.crosscheck import run as run_mod
    monkeypatch.setattr(run_mod, "_CTX", mp.get_context("fork"))
    monkeypatch.setattr(builtins, "__import__", no_tbb)
    r = run_engine("ecos", archive, res, labels)
    assert r["status"] == "refused" and "libtbb.so.12" in r["why"] and "install libtbb12" \
        in r["why"], r["why"]
    monkeypatch.setattr(builtins, "__import__", real_import)
    monkeypatch.setitem(sys.modules, "ecospy", None)        # not importable
    r = run_engine("ecos", archive, res, labels)
    assert r["status"] == "refused" and "ecospy is not installed" in r["why"]


def test_an_fmu_error_stops_ours_libcosim_and_fmpy_while_ecos_carries_on(tmp_path):
    """fails_at_one returns fmi2Error from its step at t = 1 s (its derivative has no real
    value there): our master fails with the FMU's message, libcosim and fmpy stop and are
    refused with theirs; Ecos runs to the stop time, which the row says."""
    from cosim.crosscheck.run import crosscheck
    from tests.conftest import build_fmu_cached
    p = tmp_path / "fails.yaml"
    p.write_text(f"name: fails\nstop_time: 2\nstep: 0.01\ncomponents:\n  p: {{fmu: "
                 f"{build_fmu_cached('fails_at_one')}, interface: co-simulation}}\n"
                 "record: [p.x]\n")
    doc = crosscheck([p], out_root=tmp_path, say=lambda s: None, write=False)
    sc = doc["scenarios"][0]
    assert "fmi2DoStep(t=1" in sc["ours_failed"]
    rows = {r["engine"]: r for r in sc["engines"]}
    assert rows["libcosim"]["status"] == "refused" and "simulate_until" in rows["libcosim"]["why"]
    assert rows["fmpy"]["status"] == "refused" and "fmi2DoStep failed" in rows["fmpy"]["why"]
    ecos = rows["ecos"]
    assert ecos["status"] == "ran" and ecos["reached"] == 2.0 and not ecos["verdicts_equal"]
    assert "carried on to t = 2 s" in ecos["notes"][0]


def test_bad_engine_name_is_one_line(capsys):
    assert main(["crosscheck", "dip_lqr_ic1", "--engines", "ecos,nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'nope'" in err and "ecos,libcosim,fmpy" in err and "\n" not in err
    assert main(["crosscheck", "dip_lqr_ic9"]) == 2          # no such scenario: nothing runs
    err = capsys.readouterr().err.strip()
    assert "dip_lqr_ic9.yaml" in err and "no such scenario file" in err and "\n" not in err


def test_report_page_reads_the_results(checked, tmp_path):
    from cosim.report.compat import page
    _, _, _, out = checked
    text = page(out)
    assert "dip_lqr_ic1" in text and "trlm_free" in text and "libcosimpy" in text
    assert text.count("equal (") == 6 and "DIFFER" not in text
    assert "not run: make crosscheck" in page(tmp_path)


def test_what_the_archive_does_not_hold_is_not_judged_never_guessed(tmp_path):
    """An expectation or record on a signal (a source the archive may carry as an FMU of the
    same name, but not a variable of it) is left out of our run of the archive and listed;
    those on component variables are kept, with Jacobi and the CS form's step."""
    from cosim.crosscheck.archive import archive_doc, cs_form_doc
    doc = cs_form_doc({"name": "s", "step": 1e-3, "stop_time": 1, "record_step": 1e-2,
                       "components": {"plant": {"fmu": "trlm", "interface": "model-exchange"}},
                       "record": ["plant.x", "setpoint"],
                       "plots": [{"title": "t", "signals": ["plant.x[1]"]}],
                       "expect": [{"metric": "max_abs", "signal": "plant.x[1]", "below": 1,
                                   "check": "small"},
                                  {"metric": "max_abs", "signal": "setpoint", "below": 1,
                                   "check": "set-point small"}]})
    assert doc["components"]["plant"]["interface"] == "co-simulation"
    assert "record_step" not in doc and "plots" not in doc
    out, left = archive_doc(doc, tmp_path / "s.ssp", {"plant", "setpoint"})
    assert out["system"] == str(tmp_path / "s.ssp") and out["communication"] == {"order": "jacobi"}
    assert out["record"] == ["plant.x"] and [e["check"] for e in out["expect"]] == ["small"]
    assert left == ["set-point small: reads setpoint, which the archive does not hold"]
    assert "components" not in out and out["step"] == 1e-3


def test_a_loop_unstable_at_its_step_runs_at_a_stable_one(tmp_path):
    """pd_3deg shortened to 0.3 s (its pulse moved to 0.1 s): its PD law, sampled at the
    communication step, is unstable under Jacobi exchange from 62.2 us, so the scenario's
    1 ms is unstable in every engine (measured here: our master, libcosim and fmpy stop with
    the FMU's error, Ecos carries on) and the cross-check runs at 25 us, the largest whole-
    nanosecond fraction of 1 ms at most half the bound. There libcosim equals our master to
    rounding, and the run is within 2e-3 of range of the scenario's own model-exchange run
    (CVODE on the continuous law: an independent integration) with the same verdicts."""
    from cosim.control.sampling import check_sampled
    from cosim.crosscheck.run import crosscheck
    from cosim.report.compat import page
    from tests.conftest import ROOT, build_fmu_cached
    for name in ("coaxial_arm", "coaxial_arm_pd"):
        build_fmu_cached(name)
    text = (ROOT / "scenarios" / "pd_3deg.yaml").read_text()
    for a, b in (("stop_time: 10", "stop_time: 0.3"), ("start: 2, stop: 7", "start: 0.1, stop: 7"),
                 ("window: [2, 10]", "window: [0.1, 0.3]"), ("name: pd_3deg", "name: pd_short")):
        assert a in text
        text = text.replace(a, b)
    p = tmp_path / "pd_short.yaml"
    p.write_text(text)
    lines = []
    doc = crosscheck([p], out_root=tmp_path, say=lines.append)
    sc = doc["scenarios"][0]
    assert sc["scenario_step"] == 1e-3 and sc["step"] == 25e-6
    assert doc["summary"]["stable_step"] == 1
    # the rule: 2 h is stable under Jacobi; the next larger fraction, 1 ms / 32, is not at 2 h
    for period, stable in ((25e-6, True), (50e-6, True), (62.5e-6, False), (1e-3, False)):
        assert check_sampled("coaxial_arm_pd", period, warn=False,
                             exchange="jacobi").stable is stable, period
    at = sc["at_scenario_step"]
    assert at["step"] == 1e-3 and "100000 internal integrator steps" in at["ours"]
    assert at["engines"]["libcosim"]["status"] == "stopped"
    assert at["engines"]["fmpy"]["status"] == "stopped"
    assert at["engines"]["ecos"]["status"] == "ran" and at["engines"]["ecos"]["reached"] > 0.3
    rows = {r["engine"]: r for r in sc["engines"]}
    assert sc["ours_failed"] is None and sc["source_deviation"] == 0.0
    assert rows["libcosim"]["deviation"] <= 1e-12, rows["libcosim"]["worst"]
    for r in rows.values():
        assert r["status"] == "ran" and r["verdicts_equal"], r
        assert r["notes"][0] == sc["step_note"] and "25 us" in sc["step_note"]
        me = r["from_me"]
        assert me["deviation"] <= 2e-3 and me["verdicts"]["equal"] == me["verdicts"]["of"] == 4
        # the reference's jump at 0.1 s shows one exchange late: its whole size at once
        assert me["same_time"] > 0.5 and me["same_time_worst"].startswith("ctrl.u")
    assert sc["from_me"]["deviation"] <= 2e-3
    html = page(tmp_path)
    assert "run at step 25 us instead of the scenario&#x27;s 1000 us" in html
    assert ("ecos carries on to t = 0.301 s without a word, plant&#x27;s values frozen from "
            "t = 0.122 s") in html
    assert "libcosim stops" in html and at["engines"]["ecos"]["largest"] > 1e3
    assert any("at the scenario's own step 1 ms" in ln for ln in lines)
