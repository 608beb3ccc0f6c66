"""Run a sweep: points -> cached or run (on a backend) -> table and pictures.

Each finished point is stored as soon as it arrives (cache.PointStore), so Ctrl-C keeps
every finished point and running the same sweep again only runs the rest.
"""
from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from . import axes as ax
from . import cache, cluster, jobs, plots, table
from .spec import Sweep


@dataclass
class Outcome:
    out_dir: Path
    csv: Path | None
    parquet: Path | None
    pictures: list
    points: int
    reused: int
    ran: int
    interrupted: bool
    rows: list
    where: str = ""
    signal: int = signal.SIGINT      # what interrupted it
    lost: str = ""                   # why the cluster stopped the sweep, if it did

    @property
    def counts(self) -> dict:
        out = {}
        for r in self.rows:
            out[r.get("status", "?")] = out.get(r.get("status", "?"), 0) + 1
        return out


def input_columns(sweep: Sweep) -> list[str]:
    return [a.target + (f" [{a.unit}]" if a.unit else "") for a, _ in sweep.axes]


_METRICS = ("max_abs", "final", "iae", "ise")


def _has_column(t, col: str) -> bool:
    if col in t.columns or col.split(" (line ")[0] in t.columns:
        return True
    head, _, metric = col.rpartition(" ")
    return metric in _METRICS and any(head == lab or head.startswith(lab + "[")
                                       for lab in t.labels)


def check_plot_columns(sweep: Sweep, targets) -> None:
    """plot: color, mark and lines name columns the table will have (file:line otherwise)."""
    fixed = set(table.FIRST) | set(table.STATUS) | set(input_columns(sweep))
    line_of = getattr(sweep.plot, "line_of", lambda k: 0)
    for k in ("color", "mark", "lines"):
        cols = sweep.plot.get(k)
        for c in (cols if isinstance(cols, list) else [] if cols is None else [cols]):
            if c in fixed or any(_has_column(t, c) for t in targets):
                continue
            import difflib
            from ..scenario.errors import ScenarioError
            known = sorted(set().union(*(t.columns for t in targets)) | fixed)
            near = difflib.get_close_matches(c, known, n=1, cutoff=0.5)
            raise ScenarioError(sweep.file, line_of(k), f"plot {k}: the table has no column "
                                f"{ax.clip(c)!r}" + (f" (did you mean {ax.clip(near[0], 60)!r}?)"
                                                     if near else "; name an input, an "
                                                     "expectation (its name:) or a status column"))


def plan_jobs(sweep: Sweep, engine=None):
    """All jobs of the sweep in table order, and the FMU bytes they need."""
    pts = ax.points([a for a, _ in sweep.axes], sweep.samples, sweep.seed, len(sweep.scenarios))
    cols = input_columns(sweep)
    out, blobs, targets = [], {}, []
    for s, (path, line) in enumerate(sweep.scenarios):
        targets.append(jobs.target(path, sweep.axes, sweep.file, sweep.expect, (), engine, line))
    check_plot_columns(sweep, targets)
    for s, t in enumerate(targets):
        blobs.update(t.blobs)
        for p, pt in enumerate(pts):
            vals = [pt[a.target] for a, _ in sweep.axes]
            out.append(t.job(s * len(pts) + p, p, vals, zip(cols, vals)))
    return out, blobs


def run(sweep: Sweep, out_root: Path = Path("results"), engine=None, scheduler=None,
        workers=None, serial=False, progress=True, log=None) -> Outcome:
    from ..analysis.results_dir import SWEEPS, locked
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    got = {}
    restore = _first_interrupt_only(got)     # Ctrl-C and SIGTERM stop planning too
    try:
        # planned before the lock: a sweep refused for its scenarios leaves no results/sweeps/
        planned = _plan(sweep, Path(out_root), engine, log)
        # one sweep of a folder at a time: a second one would mix two tables
        with locked(Path(out_root) / SWEEPS, sweep.name, wait=False, what="sweep"):
            out = _run(sweep, Path(out_root), engine, scheduler, workers, serial, progress,
                       log, got, planned)
    finally:
        restore()
    return out


def _plan(sweep, out_root, engine, log):
    """(jobs, blobs) of the sweep, after checking there is room to plan and cache them."""
    rows_n, need = estimate(sweep)
    if rows_n >= 20000:
        log(f"{sweep.name}: {rows_n} rows to plan: about {need / 1e6:.0f} MB of memory and "
            f"as much disk for the cache, planning ...")
    cluster.check_room(need, out_root)
    return plan_jobs(sweep, engine)


ROW_BYTES = 1200            # measured: a planned point (its Job) and its cached row


def estimate(sweep: Sweep) -> tuple[int, int]:
    """(rows, bytes) a sweep needs to plan and cache, before anything is built."""
    rows = ax.count([a for a, _ in sweep.axes], sweep.samples) * len(sweep.scenarios)
    return rows, rows * ROW_BYTES


def _run(sweep, out_root, engine, scheduler, workers, serial, progress, log, got, planned):
    from ..analysis.results_dir import old_sweep, sweep_folder
    all_jobs, blobs = planned
    out_dir = sweep_folder(out_root, sweep.name)       # never a run's results/<name>/
    old = old_sweep(out_root, sweep.name)
    store = cache.PointStore(out_dir, earlier=old)
    rows: dict[int, dict] = {}
    todo = []
    for j in all_jobs:
        r = store.get(j.key, j.point, j.scenario)
        if r is None:
            todo.append(j)
        else:
            rows[j.index] = r
    reused = len(rows)
    if store.from_earlier:
        log(f"{sweep.name}: {store.from_earlier} point(s) reused from {store.earlier}, the "
            f"folder of the layout before {out_dir.parent}/ (left as it was)")
    if store.damaged:
        log(f"warning: {store.damaged} cached point file(s) in {store.dir} were damaged, "
            "edited or not this sweep's; those points run again")
    interrupted = False
    where = lost = ""
    try:
        if todo:
            with cluster.backend(scheduler, workers, serial, log=log) as b:
                where = b.where
                log(f"{sweep.name}: {len(all_jobs)} points, {reused} reused from "
                    f"{store.dir}, {len(todo)} to run on {where}")
                _run_todo(b, todo, blobs, store, rows, progress, got)
        else:
            log(f"{sweep.name}: {len(all_jobs)} points, all {reused} reused from {store.dir}")
    except cluster.ClusterLost as e:
        lost = str(e)
    except KeyboardInterrupt:
        interrupted = True
        logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
    if interrupted or lost:     # workers stopped with the sweep: their points run next time
        rows = {i: r for i, r in rows.items() if not r.get("_infra")}
    ordered = [rows[i] for i in sorted(rows)]
    csv_p = pq_p = None
    pictures = []
    if ordered:
        csv_p, pq_p = table.write(ordered, input_columns(sweep), out_dir, sweep.name)
        if not interrupted and not lost:
            pictures = plots.draw(sweep, ordered, out_dir)
    return Outcome(out_dir, csv_p, pq_p, pictures, len(all_jobs), reused,
                   len(ordered) - reused, interrupted, ordered, where,
                   got.get("signal", signal.SIGINT), lost)


def chunks(todo: list, workers: int) -> list[list]:
    """Points grouped into tasks: a reused-instance run takes 1-3 ms and a Dask task costs
    about as much in the scheduler, so points go in groups (2 tasks per worker, at most 64
    points each; bench/sweep_workers.py): the workers stay busy and Ctrl-C loses at most
    the groups in flight. 2 tasks per worker, not 4: a 200-point sweep on 2 workers runs
    1.71-1.77x as fast as on 1, against 1.61-1.66x (2026-12-24, load 1.1-1.7); with 8,
    1.55x."""
    size = max(1, min(64, len(todo) // (2 * max(1, workers))))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _first_interrupt_only(got: dict):
    """Ctrl-C or SIGTERM stops the sweep once (KeyboardInterrupt; `got["signal"]` says
    which); a second signal while the finished points are being written is ignored, so the
    table is never left half-written. Returns the undo."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    sigs = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.getsignal(s) for s in sigs}

    def handler(signum, frame):
        for s in sigs:
            signal.signal(s, signal.SIG_IGN)
        got["signal"] = signum
        if not got.get("holding"):
            raise KeyboardInterrupt

    for s in sigs:
        signal.signal(s, handler)
    return lambda: [signal.signal(s, h) for s, h in previous.items()]


def show_progress(wanted: bool) -> bool:
    """A progress bar only for a person watching: not under -q, not into a file or pipe,
    not in CI logs."""
    return bool(wanted) and sys.stderr.isatty() and not os.environ.get("CI")


@contextmanager
def _holding(got: dict):
    """Within the block the sweep's signal handler only notes a signal; it is raised as
    KeyboardInterrupt when the block ends (the table and the cache stay one set of rows)."""
    got["holding"] = True
    try:
        yield
    finally:
        got["holding"] = False
    if "signal" in got:
        raise KeyboardInterrupt


def _run_todo(b, todo, blobs, store, rows, progress, signals):
    from tqdm import tqdm
    bar = tqdm(total=len(todo), unit="pt", file=sys.stderr, disable=not show_progress(progress),
               dynamic_ncols=True, smoothing=0.1)
    try:
        for chunk, got in b.stream(chunks(todo, b.workers), blobs):
            with _holding(signals):     # a signal lands before or after a chunk, never inside
                for j, r in zip(chunk, got):
                    rows[j.index] = r
                    store.put(j.key, r)
            bar.update(len(chunk))
    finally:
        bar.close()
