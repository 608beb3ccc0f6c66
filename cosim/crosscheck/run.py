"""The cross-check loop: every scenario's CS form exported, run by our master and by each
engine, compared and judged again; one progress line per scenario and engine; the whole
written at once to results/crosscheck/crosscheck.json (cosim.atomic)."""
from __future__ import annotations

import importlib
import os
import shutil
import time
from pathlib import Path

from .. import atomic
from ..analysis.expect import evaluate
from . import ENGINES, Refused
from .archive import components, export
from .compare import (grid_index, deviations, engine_result, labels_of, rejudge,
                      verdict_pairs)
from .pagedata import per_engine, row_notes, summary, versions
from .stable import (at_scenario_step, from_me, me_note, me_run, me_verdicts,
                     scenario_step_fact)

ADAPTERS = {"ecos": "cosim.crosscheck.ecos", "libcosim": "cosim.crosscheck.libcosim",
            "fmpy": "cosim.crosscheck.fmpy_ssp"}
RESULT = "crosscheck.json"
TIMEOUT = 600.0         # s per engine run: beyond, the engine is shown refused (hung)
START_STEPS = 10        # "over the first steps": where a start convention shows


def adapter(engine: str):
    return importlib.import_module(ADAPTERS[engine])


def _child(conn, log_path, tmp, engine, path, labels, stop, step):
    import faulthandler
    import os
    import tempfile
    faulthandler.disable()      # a crash here is the parent's refusal line, not a dump
    os.environ["TMPDIR"] = tmp  # Ecos leaves its extracted archives behind: removed with it
    tempfile.tempdir = None
    log = open(log_path, "wb")
    for fd in (1, 2):           # the engines' native logging: kept for the refusal's reason
        os.dup2(log.fileno(), fd)
    try:
        conn.send(("ok", adapter(engine).run(path, labels, stop, step)))
    except Refused as e:
        conn.send(("refused", str(e)))
    except BaseException as e:       # the engine's own failure, reported as its refusal
        conn.send(("refused", f"{engine} failed: {type(e).__name__}: {e}"))
    finally:
        conn.close()


def isolated(engine: str, path, labels: dict, stop: float, step: float,
             timeout: float = TIMEOUT) -> dict:
    """(samples, the first failure line the engine printed) from adapter(engine).run in a
    child process, so that an engine that crashes in its native code (Ecos does on an FMU
    without its binary) or hangs is a refusal with its reason, and the cross-check goes on.
    The children come from a fork server (one single-threaded process that imported the
    engines once), never forked from this process: a fork of a process with threads (a
    pytest-xdist worker's, an engine's) may crash the child, and fmpy did so once in CI."""
    import multiprocessing as mp
    import signal
    import tempfile
    ctx = _context()
    recv, send = ctx.Pipe(duplex=False)
    tmp = tempfile.mkdtemp(prefix=f"cosim-crosscheck-{engine}-")
    log_path = os.path.join(tmp, ".engine.log")
    open(log_path, "wb").close()
    log = open(log_path, "rb")
    proc = ctx.Process(target=_child, args=(send, log_path, tmp, engine, path, labels, stop,
                                            step), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(timeout):
            raise Refused(f"{engine} did not finish within {timeout:g} s")
        kind, value = recv.recv()
        proc.join(5)
        said = _last_line(log)
    except EOFError:         # the child died without an answer
        proc.join(5)
        code = proc.exitcode
        how = (f"signal {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exit code {code}")
        said = _last_line(log)
        raise Refused(f"{engine} crashed ({how}) on this archive"
                      + (f"; it said: {said}" if said else "")) from None
    finally:
        log.close()
        recv.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        shutil.rmtree(tmp, ignore_errors=True)
    if kind != "ok":
        raise Refused(value + (f"; it said: {said}" if said and said not in value else ""))
    return value, said


_CTX = None


def _context():
    """The multiprocessing context of the engines' children: a fork server that imported
    the engines' adapters once (a child then starts in milliseconds)."""
    global _CTX
    if _CTX is None:
        import multiprocessing as mp
        _CTX = mp.get_context("forkserver")
        _CTX.set_forkserver_preload(["cosim.crosscheck.run", "fmpy", "numpy"])
    return _CTX


def _last_line(log) -> str:
    """The first line an engine printed that names a failure (its native messages), else
    its last line."""
    log.seek(0)
    lines = [ln.strip() for ln in log.read().decode("utf-8", "replace").splitlines()
             if ln.strip()]
    named = [ln for ln in lines if any(w in ln.lower() for w in ("fail", "error", "cannot"))]
    pick = named[0] if named else (lines or [""])[-1]     # the first failure is the cause
    return pick[:300]


def run_engine(engine: str, archive, res, labels: dict, me=None) -> dict:
    """One engine over one archive: a row (ran with its numbers, or refused with why). Any
    failure of the engine is a refusal with its reason, never a traceback."""
    sc = archive.plan.scenario
    t0 = time.perf_counter()
    try:
        samples, said = isolated(engine, archive.path, labels, sc.stop_time, sc.step)
        if not samples:
            raise Refused(f"{engine} reported none of the recorded signals")
    except Refused as e:
        return {"engine": engine, "status": "refused", "why": str(e),
                "seconds": time.perf_counter() - t0}
    except Exception as e:           # the engine's own failure, reported as its refusal
        return {"engine": engine, "status": "refused",
                "why": f"{engine} failed: {type(e).__name__}: {e}",
                "seconds": time.perf_counter() - t0}
    seconds = time.perf_counter() - t0
    said = said if said and any(w in said.lower() for w in ("fail", "error")) else None
    if res is None:         # our master failed: the engine's run has nothing to meet
        return {"engine": engine, "status": "ran", "seconds": seconds, "said": said,
                "deviation": None, "worst": None, "after_exchange": [], "per_signal": {},
                "reached": float(max((max(k) for k, _ in samples.values()), default=0)
                                 * sc.step),
                "verdicts": [], "verdicts_equal": False}
    devs = deviations(res, samples, sc.step)
    worst = max(devs, key=devs.get) if devs else None
    late = getattr(adapter(engine), "read_after_exchange", lambda _: set())(labels)
    rest = {lab: d for lab, d in devs.items() if lab not in late}
    start = deviations(res, {lab: samples[lab] for lab in rest}, sc.step, upto=START_STEPS)
    eres = engine_result(res, samples, sc.step, engine)
    theirs = rejudge(archive.judging_plan(), eres)
    pairs = verdict_pairs(res.verdicts, theirs)
    extra = {} if me is None else {     # the scenario's ME run: what the claims are about
        "from_me": dict(from_me(me, eres, sc.step),
                        verdicts=me_verdicts(archive.judging_plan(), me, eres))}
    return {**extra,"engine": engine, "status": "ran", "seconds": seconds,
            "deviation": devs[worst] if worst else None, "worst": worst,
            # without the outputs the engine reads after its exchange (another observation
            # point, not another coupling): the deviation of what the FMUs computed
            "after_exchange": sorted(late & set(devs)),
            "deviation_before_exchange": max(rest.values()) if rest else None,
            "deviation_start": max(start.values()) if start else None,
            "end_stop_hits": _hits(res),
            "per_signal": devs, "missing": sorted(set(labels) - set(samples)),
            "verdicts": pairs, "verdicts_equal": all(p["equal"] for p in pairs),
            "said": said}


def _hits(res) -> int | None:
    """The end-stop impacts of our run, where a plant counts them (they amplify the last bit)."""
    counts = [v for lab, v in res.signals.items() if lab.endswith(".end_stop_count")]
    return int(max(float(c[-1]) for c in counts)) if counts else None


def crosscheck_one(scenario_file: Path, engines, archives: Path, say=print) -> dict:
    from ..master import MasterError
    from ..runner import run
    name = scenario_file.stem
    try:
        archive = export(scenario_file, archives, stable=True)
    except Refused as e:
        say(f"crosscheck {name}: refused ({e})")
        return {"name": name, "status": "refused", "why": str(e), "engines": []}
    failed = None
    try:
        res = run(archive.plan, progress=False, analyse=False)
        evaluate(archive.judging_plan(), res)     # judged as the scenario is (its signals)
    except MasterError as e:        # the engines still run: do they stop where we do?
        res, failed = None, str(e)
        say(f"crosscheck {name}: our master failed on the archive ({e})")
    source = {}
    try:        # the scenario file's own CS form against our run of its archive
        src = run(archive.source_plan, progress=False, analyse=False)
        if res is not None:
            source = deviations(res, {lab: (grid_index(src, archive.plan.scenario.step), y)
                                      for lab, y in src.signals.items() if lab in res.signals},
                                archive.plan.scenario.step)
    except MasterError as e:
        source = {"failed": str(e)}
    unstable = me = None
    if archive.step_note and archive.plan.scenario.step != archive.source_step:
        # the scenario's own step, measured once in every engine
        unstable = at_scenario_step(scenario_file, engines, archives, isolated)
        say(f"crosscheck {name}: {archive.step_note}; {scenario_step_fact(unstable)}")
        try:
            me = me_run(scenario_file)
        except MasterError as e:
            say(f"crosscheck {name}: the scenario's own run failed ({e})")
    has_lt = b"LinearTransformation" in _ssd_bytes(archive.path)
    labels = labels_of(archive.plan, [r.label for r in archive.plan.record],
                       components(archive.path))
    row = {"name": archive.name, "status": "exported", "file": str(scenario_file),
           "archive": str(archive.path), "step": archive.plan.scenario.step,
           "stop_time": archive.plan.scenario.stop_time, "warnings": archive.warnings,
           "not_judged": archive.not_judged,
           # our master on the scenario file's CS form vs on its archive (import, bindings)
           "source_deviation": max((v for v in source.values() if isinstance(v, float)),
                                   default=None) if "failed" not in source else None,
           "source_failed": source.get("failed"), "ours_failed": failed,
           "ours": [{"expect": v["expect"], "kind": v.get("kind"), "status": v["status"]}
                    for v in (res.verdicts if res is not None else [])],
           "step_note": archive.step_note,
           "scenario_step": archive.source_step,
           "at_scenario_step": unstable and dict(unstable, fact=scenario_step_fact(unstable)),
           "engines": []}
    if me is not None and res is not None:      # how far the stable CS run is from ME
        row["from_me"] = dict(from_me(me, res, archive.plan.scenario.step),
                              verdicts=me_verdicts(archive.judging_plan(), me, res))
        say(f"crosscheck {name}: ours at the stable step vs the scenario's ME run: "
            f"{row['from_me']['deviation']:.2g} of range ({row['from_me']['worst']}), "
            f"{row['from_me']['verdicts']['equal']}/{row['from_me']['verdicts']['of']} "
            "verdicts equal")
    for engine in engines:
        r = run_engine(engine, archive, res, labels,
                       me if "from_me" in row else None)
        r["notes"] = row_notes(engine, r, has_lt, failed)
        if archive.step_note:       # one note per row: the step it ran at (or kept), why
            r["notes"][:0] = [archive.step_note] + ([me_note(r["from_me"])]
                                                    if r.get("from_me") else [])
        row["engines"].append(r)
        if r["status"] == "ran" and r["deviation"] is None:
            say(f"crosscheck {name}: {engine} ran to t = {r['reached']:g} s where ours "
                f"failed{'; it said: ' + r['said'] if r.get('said') else ''}")
        elif r["status"] == "ran":
            eq = "verdicts equal" if r["verdicts_equal"] else "VERDICTS DIFFER"
            me_dev = (f"; vs the ME run {r['from_me']['deviation']:.2g} of range, "
                      f"{r['from_me']['verdicts']['equal']}/{r['from_me']['verdicts']['of']} "
                      "verdicts as ME's" if r.get("from_me") else "")
            say(f"crosscheck {name}: {engine} ran, deviation {r['deviation']:.2g} of range "
                f"({r['worst']}), {eq}{me_dev} ({r['seconds']:.1f} s)")
        else:
            say(f"crosscheck {name}: {engine} refused ({r['why']})")
    return row


def _ssd_bytes(path) -> bytes:
    import zipfile
    with zipfile.ZipFile(path) as z:
        return z.read("SystemStructure.ssd")


def crosscheck(scenario_files, engines=ENGINES, out_root="results", say=print,
               write=True) -> dict:
    """Cross-check scenario files on the engines; write out_root/crosscheck/crosscheck.json
    (with the archives under out_root/crosscheck/archives/) and return the document."""
    out = Path(out_root) / "crosscheck"
    t0 = time.perf_counter()
    rows = [crosscheck_one(Path(f), engines, out / "archives", say) for f in scenario_files]
    doc = {"engines": list(engines), "versions": versions(engines), "scenarios": rows,
           "seconds": time.perf_counter() - t0}
    doc["summary"] = summary(doc)
    doc["per_engine"] = per_engine(doc)
    if write:
        atomic.write_json(out / RESULT, doc, indent=1)
    return doc


def load(out_root) -> dict | None:
    """The stored document, or None when `make crosscheck` has not run."""
    import json
    p = Path(out_root) / "crosscheck" / RESULT
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None
