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
        store(m, f, out_root)
        return Path(f).stem, _runs(m.runs), time.perf_counter() - t0
    except (ScenarioError, MasterError) as e:
        return Path(f).stem, f"not computed: {' '.join(str(e).split())[:160]}", \
            time.perf_counter() - t0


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
    if jobs == 1:
        for f in todo:
            note(*_compute((f, out_root)))
    else:
        import multiprocessing as mp
        # spawn: a fresh interpreter per worker, not a copy of one holding loaded FMUs
        with mp.get_context("spawn").Pool(jobs) as pool:
            try:
                for r in pool.imap_unordered(_compute, [(f, out_root) for f in todo]):
                    note(*r)
            except BaseException:
                pool.terminate()      # SIGTERM: each worker's run stops, no file half written
                raise
    log(f"  coupling margins: {len(todo)} computed in {time.perf_counter() - t0:.0f} s")
    return status
