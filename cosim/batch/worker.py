"""What a worker does with one sweep point: FMU bytes in, one table row out.

Everything a point needs travels with it (the scenario file's text, the FMU bytes by
content hash, the values and where they go), so a worker needs no shared file system: FMUs
are written once per content hash into the worker's temp directory and reused. Whatever
happens in the run, the point becomes a row: `status` is ok, diverged, failed (the solver
or the run reported a failure), error (an FMU call failed, or anything unexpected) or
invalid (the value is not acceptable to the scenario, e.g. outside the FMU's min/max).
"""
from __future__ import annotations

import errno
import hashlib
import math
import os
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .. import atomic
from . import measures, overrides


@dataclass(frozen=True)
class Job:
    index: int                       # place in the sweep's table (rows are sorted by it)
    point: int                       # the point's index among the axes' points
    scenario: str                    # the scenario's name (a table column)
    file: str                        # where the scenario came from (for messages)
    text: str                        # the scenario file's content
    fmus: tuple                      # ((component, sha256), ...)
    assignments: tuple               # overrides.Assignment per axis
    values: tuple                    # the point, one value per axis (axis units)
    inputs: tuple                    # ((column, value), ...) as the table shows them
    expect: tuple = ()               # the sweep's extra expectations (YAML mappings)
    measures: tuple = ()             # ((name, spec), ...)
    engine: str | None = None
    key: str = ""                    # cache key (cache.point_key)
    names: tuple = ()                # table columns of the extra expectations
    summary: bool = True             # per-signal metric columns (optimisers need only measures)
    tables: tuple = ()               # ((signal, sha256), ...) of the table files it reads
    extra: dict = field(default_factory=dict, compare=False, hash=False)


def fmu_cache_dir() -> Path:
    d = Path(os.environ.get("COSIM_FMU_CACHE") or Path(tempfile.gettempdir()) / "cosim-fmus")
    d.mkdir(parents=True, exist_ok=True)
    return d


_verified: set = set()


def materialise(sha: str, data: bytes | None, suffix: str = ".fmu") -> Path:
    """The worker-local file of an FMU (or a table), written (atomically) on first use."""
    p = fmu_cache_dir() / f"{sha}{suffix}"
    if p.is_file() and sha not in _verified:     # once per process: a truncated copy is rewritten
        if hashlib.sha256(p.read_bytes()).hexdigest() == sha:
            _verified.add(sha)
        elif data is not None:
            p.unlink()
    if not p.is_file():
        if data is None:
            raise FileNotFoundError(f"FMU {sha[:12]} is not in the worker cache and was not sent")
        if hashlib.sha256(data).hexdigest() != sha:
            raise ValueError(f"FMU bytes do not match their hash {sha[:12]}")
        atomic.write_bytes(p, data)
        _verified.add(sha)
    return p


def run_jobs(jobs: list, blobs: dict) -> list[dict]:
    """Run several points (one Dask task); `blobs` maps sha256 -> FMU bytes."""
    return [run_job(j, blobs) for j in jobs]


def run_job(job: Job, blobs: dict) -> dict:
    row = {"point": job.point, "scenario": job.scenario}
    row.update(dict(job.inputs))
    reuse = all(a.section != "signal" for a in job.assignments)
    try:
        if reuse:       # values of variables: one resolved plan and its instances per process
            base = _base(job, blobs)
            plan, over = base.plan, base.overrides(job)
        else:           # a signal setting changes the plan itself: resolve this point's file
            plan, over = _plan(job, blobs), []
    except Exception as e:  # noqa: BLE001 - a bad point is a row, never a crash of the sweep
        return _failed(row, "invalid", _why(e), e)
    try:
        res = base.run(over, job.summary) if reuse else _run(plan, job.engine)
    except Exception as e:  # noqa: BLE001 - an FMU error, a Zeno burst, anything: a row
        if reuse:       # its instances are in an unknown state: the next point starts afresh
            _drop_base(job)
        return _failed(row, "error", _why(e), e)
    row["status"] = ("diverged" if res.diverged_at is not None else
                     "failed" if res.failure else "ok")
    row["diverged"] = res.diverged_at is not None
    row["diverged_at"] = math.nan if res.diverged_at is None else float(res.diverged_at)
    row["failure"] = res.failure or (f"diverged at t = {res.diverged_at:.6g} s (a state "
                                     "beyond 1e8 or not finite)" if row["diverged"] else "")
    row["passed"] = bool(res.passed) and row["status"] == "ok"
    _verdict_columns(row, res.verdicts, job.names)
    for lab, m in (res.metrics.items() if job.summary else ()):
        for k, col in _metric_columns(lab):
            if k in m:
                row[col] = _float(m[k])
    for name, spec in job.measures:
        try:
            row[name] = measures.evaluate(spec, res)
        except measures.MeasureError as e:
            return _failed(row, "invalid", str(e))
        except Exception as e:  # noqa: BLE001 - still a row
            return _failed(row, "error", _why(e))
    row["_wall_time_s"] = float(res.stats.get("wall_time_s", math.nan))   # not in the table
    return row


class _Base:
    """A scenario resolved once per process, run point after point with new values.

    With the master's Session (instances kept, reset between runs) when it is there, else
    a fresh run of a copy of the plan whose start values are the point's."""

    def __init__(self, plan, engine):
        self.plan, self.engine = plan, engine
        self.session = None
        try:
            from ..master.session import Session
        except ImportError:
            Session = None
        if Session is not None:
            self.session = Session(plan, engine=engine or "c")

    def overrides(self, job: Job) -> list:
        """[(Var, value in the FMU's unit)], checked as a value in the file would be."""
        from ..master.plan import _convert
        from ..scenario.schema import Quantity
        out = []
        for a, x in zip(job.assignments, job.values):
            v = self.plan.components[a.owner].vars[a.key]
            out.append((v, _convert(job.file, Quantity(float(x), a.unit, 0), v)))
        return out

    def run(self, over: list, judge: bool = True):
        from ..analysis.expect import evaluate
        if self.session is not None:
            res = self.session.run(over)
            if judge or self.plan.scenario.expect:
                evaluate(self.plan, res, variants=False)    # the row: values and holds
            return res
        return _run(_with_starts(self.plan, over), self.engine)


def _with_starts(plan, over: list):
    """A shallow copy of the plan whose components start from the point's values."""
    import copy
    import dataclasses
    p = copy.copy(plan)
    p.components = dict(plan.components)
    for name, cp in plan.components.items():
        mine = {v.vr: (v, x) for v, x in over if v.comp == name}
        if mine:
            starts = [(v, mine.pop(v.vr)[1] if v.vr in mine else x) for v, x in cp.start_values]
            starts += list(mine.values())
            p.components[name] = dataclasses.replace(cp, start_values=starts)
    return p


_local = threading.local()      # Sessions are not thread-safe: one cache per worker thread
_KEEP = 8


def _base_key(job: Job) -> tuple:
    return (job.text, job.fmus, job.tables, repr(job.expect), job.engine)


def _drop_base(job: Job) -> None:
    old = getattr(_local, "bases", {}).pop(_base_key(job), None)
    if old is not None and old.session is not None:
        try:
            old.session.close()
        except Exception:  # noqa: BLE001 - a session that failed may not close cleanly
            pass


def _base(job: Job, blobs: dict) -> _Base:
    cache = getattr(_local, "bases", None)
    if cache is None:
        cache = _local.bases = {}
    key = _base_key(job)
    if key not in cache:
        if len(cache) >= _KEEP:
            old = cache.pop(next(iter(cache)))
            if old.session is not None:
                old.session.close()
        cache[key] = _Base(_plan(job, blobs, values=False), job.engine)
    return cache[key]


def _plan(job: Job, blobs: dict, values: bool = True):
    from ..master.plan import resolve
    from ..scenario.schema import parse_doc
    paths = {c: str(materialise(sha, blobs.get(sha))) for c, sha in job.fmus}
    doc = overrides.read(job.text, job.file)
    if values:
        overrides.apply(doc, list(job.assignments), list(job.values))
    overrides.set_fmus(doc, paths)
    overrides.set_tables(doc, {sig: str(materialise(sha, blobs.get(sha), ".csv"))
                               for sig, sha in job.tables})
    overrides.add_expectations(doc, list(job.expect))
    base = Path(job.file).parent
    return resolve(parse_doc(doc, job.file, base if base.is_dir() else None))


def _run(plan, engine):
    from ..runner import run
    if engine is None:
        return run(plan, progress=False)
    return run(plan, progress=False, engine=engine)


_COLUMNS: dict = {}


def _metric_columns(label: str) -> tuple:
    """((metric, column), ...) of a recorded signal's summary metrics (names made once)."""
    got = _COLUMNS.get(label)
    if got is None:
        got = _COLUMNS[label] = tuple((k, f"{label} {k}")
                                      for k in ("max_abs", "final", "iae", "ise"))
    return got


def _verdict_columns(row, verdicts, names=()):
    seen = {}
    own = [None] * (len(verdicts) - len(names)) + list(names)   # the sweep's come last
    for v, given in zip(verdicts, own):
        name = given or v.get("expect") or v.get("metric")
        if name in seen:
            name = f"{name} (line {v.get('line')})"
        seen[name] = True
        val = v.get("value")
        row[name] = val if isinstance(val, bool) else _float(val)
        row[f"{name} holds"] = bool(v.get("holds"))


def _failed(row, status, why, cause: BaseException | None = None):
    row.update({"status": status, "diverged": False, "diverged_at": math.nan, "failure": why,
                "passed": False})
    if cause is not None and exhausted(cause):
        row["_infra"] = True        # the machine's limit, not the point's result: never cached
    return row


# a full disk, a quota, `ulimit -f`, no memory or file handles left
_EXHAUSTED = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.ENOMEM, errno.EMFILE, errno.ENFILE}


def exhausted(e: BaseException) -> bool:
    """Whether `e`, or an error it was raised from (even `from None`), is an exhausted
    resource of the machine rather than something about the point."""
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, MemoryError) or (isinstance(e, OSError) and e.errno in _EXHAUSTED):
            return True
        e = e.__cause__ or e.__context__
    return False


def _why(e: BaseException) -> str:
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}"[:500]


def _float(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan
