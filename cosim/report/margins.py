"""The coupling margins `make report` shows: computed where missing or stale, kept otherwise.

A margin (cosim/margin.py) is current while results/margins/<name>.json carries the
scenario's content key; a damaged file is named in one line and computed again. Scenarios are
spread over worker processes (at most the cores this process may use), each writing its own
file whole, so Ctrl-C keeps every margin finished before it and the older files of the rest.
"""
from __future__ import annotations

import os
import time
from pathlib import Path


INTERRUPTED = "interrupted"


def cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:          # not Linux
        return max(1, os.cpu_count() or 1)


def _compute(args):
    """One scenario's margin, written to out_root (runs in a worker or in this process)."""
    from .. import interrupt
    from ..margin import _runs, margin, store
    from ..master import MasterError
    from ..scenario import ScenarioError
    f, out_root = args
    t0 = time.perf_counter()
    try:
        with interrupt.handling():
            m = margin(f)
            with interrupt.deferred():     # the file is renamed into place whole
                store(m, f, out_root)
        return Path(f).stem, _runs(m.runs), time.perf_counter() - t0
    except interrupt.Interrupted as e:     # handed back, not raised: the pool keeps no task
        return Path(f).stem, INTERRUPTED, e.signum
    except (ScenarioError, MasterError) as e:
        return Path(f).stem, f"not computed: {' '.join(str(e).split())[:160]}", \
            time.perf_counter() - t0


def _quiet_worker():
    """Ctrl-C reaches the whole process group: an idle worker ignores it (this process stops
    the pool); a busy one hears it through interrupt.handling() and hands its task back."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _child(f, out_root, results):
    _quiet_worker()
    results.put(_compute((f, out_root)))


def _in_processes(todo, out_root, jobs, note):
    """One process per scenario (spawn: a fresh interpreter, not a copy of one holding loaded
    FMUs), `jobs` at a time. On Ctrl-C or SIGTERM the running ones get SIGTERM (their run stops
    through interrupt.handling(); no file is half written) and Interrupted is raised here."""
    import multiprocessing as mp
    import queue
    from .. import interrupt
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    pending, running = list(todo), {}
    with interrupt.handling():
        try:
            while pending or running:
                while pending and len(running) < jobs:
                    f = pending.pop(0)
                    p = ctx.Process(target=_child, args=(str(f), str(out_root), results),
                                    daemon=True)
                    p.start()
                    running[f.stem] = p
                try:
                    r = results.get(timeout=0.5)
                except queue.Empty:
                    interrupt.check()
                    for name, p in list(running.items()):    # died without a word
                        if p.exitcode not in (None, 0):
                            del running[name]
                            note(name, f"not computed: its process stopped (exit code "
                                 f"{p.exitcode})", 0.0)
                    continue
                running.pop(r[0]).join()
                if r[1] == INTERRUPTED:
                    raise interrupt.Interrupted(r[2])
                note(*r)
        except BaseException:
            for p in running.values():
                p.terminate()
            for p in running.values():
                p.join(10)
                if p.is_alive():
                    p.kill()
            raise


def _left(done_s: list[float], left: int, jobs: int) -> str:
    if not done_s or not left:
        return ""
    s = sum(done_s) / len(done_s) * left / jobs
    return f"; about {s / 60:.0f} min left" if s >= 90 else f"; about {s:.0f} s left"


def ensure(files, out_root="results", log=print, jobs=None) -> dict[str, str]:
    """Compute the margins of `files` that are not current; {name: "cached" | "N runs" |
    "not computed: why"}. jobs: worker processes (default: the cores available)."""
    from ..margin import load_stored
    status, todo = {}, []
    for f in map(Path, files):
        doc, why = load_stored(f, out_root)
        if doc is not None:
            status[f.stem] = "cached"
            continue
        if why.startswith("damaged"):
            log(f"  {Path(out_root) / 'margins' / (f.stem + '.json')}: {why}; computed again")
        todo.append(f)
    if not todo:
        return status
    jobs = max(1, min(jobs or cores(), cores(), len(todo)))
    log(f"  coupling margins: {len(todo)} to compute ({len(status)} up to date), "
        f"{jobs} process{'es' if jobs > 1 else ''}; about 10-20 runs each")
    t0, took = time.perf_counter(), []

    def note(name, what, s):
        status[name] = what
        took.append(s)
        log(f"  margin {name}: {what}, {s:.0f} s ({len(took)} of {len(todo)}"
            f"{_left(took, len(todo) - len(took), jobs)})")
    from .. import interrupt
    if jobs == 1:
        for f in todo:
            r = _compute((f, out_root))
            if r[1] == INTERRUPTED:
                raise interrupt.Interrupted(r[2])
            note(*r)
    else:
        _in_processes(todo, out_root, jobs, note)
    log(f"  coupling margins: {len(todo)} computed in {time.perf_counter() - t0:.0f} s")
    return status
