"""From a sweep (or an optimiser's candidates) to self-contained jobs and the FMU bytes.

`Target` is one scenario made ready for many points: its file's text, its FMUs read once
(bytes by sha256, GUIDs for the cache key), and each axis classified against the FMUs'
model descriptions. Checking happens here, on the host, before any point runs: a bad
scenario, axis or extra expectation is a ScenarioError with the file and line.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from ..scenario.errors import ScenarioError
from . import cache, overrides
from .worker import Job


@dataclass
class Target:
    name: str
    file: str
    text: str
    fmus: tuple                 # ((component, sha256), ...)
    guids: tuple
    assignments: tuple
    blobs: dict                 # sha256 -> bytes
    expect: tuple
    measures: tuple
    engine: str | None
    names: tuple = ()           # table columns of the extra expectations (None: their text)
    tables: tuple = ()          # ((signal, sha256), ...): table files, sent like the FMUs
    columns: frozenset = frozenset()    # the verdict columns its rows can have
    labels: tuple = ()                  # recorded signals (metric columns '<label> final')

    def job(self, index: int, point: int, values, inputs, cached: bool = True,
            summary: bool = True) -> Job:
        data = [sha for _, sha in self.fmus] + [sha for _, sha in self.tables]
        key = cache.point_key(self.text, self.guids, self.assignments, values,
                              self.expect + self.names, self.measures,
                              self.engine, data) if cached else ""
        return Job(index, point, self.name, self.file, self.text, self.fmus, self.assignments,
                   tuple(float(v) for v in values), tuple((c, float(v)) for c, v in inputs),
                   self.expect, self.measures,
                   self.engine, key, self.names, summary, self.tables)


def target(path: Path, axes: list, axis_file: str, expect=(), measures=(), engine=None,
           line: int = 0) -> Target:
    """Read and check one scenario for a sweep over `axes` [(Axis, line), ...]."""
    file = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError(axis_file, line, f"cannot read {file}: {e.strerror}") from None
    return target_from_text(file, text, axes, axis_file, expect, measures, engine)


def target_from_text(file: str, text: str, axes: list, axis_file: str = "", expect=(),
                     measures=(), engine=None) -> Target:
    """As `target`, for a scenario given as text (`file` names it in messages; relative
    FMU paths are taken from the working directory or the folder `file` is in)."""
    from ..master.plan import resolve
    from ..scenario.schema import parse_doc
    path = Path(file)
    axis_file = axis_file or file
    doc = overrides.read(text, file)
    plan = resolve(parse_doc(doc, file, path.parent))
    assignments = []
    for a, ln in axes:
        try:
            assignments.append(overrides.classify(overrides.read(text, file), plan, a.target, a.unit))
        except overrides.OverrideError as e:
            raise ScenarioError(axis_file, ln, f"{e} (in {file})") from None
    names = tuple(e.get("name") for e in expect)
    expect = [_without(e, "name") for e in expect]
    full = plan
    if expect:   # the sweep's own expectations must make sense on this scenario
        doc = overrides.read(text, file)
        overrides.add_expectations(doc, list(expect))
        try:
            full = resolve(parse_doc(doc, file, path.parent))
        except ScenarioError as e:
            raise ScenarioError(axis_file, e.line, f"{e.message} (an expectation of the sweep, "
                                f"checked on {file})") from None
    own = list(full.scenario.expect)
    given = [None] * (len(own) - len(names)) + list(names)
    verdicts = {g or e.describe() for e, g in zip(own, given)} | {
        "run reaches stop_time", f"run {getattr(full.scenario, 'ending', None)} before stop_time"}
    columns = frozenset(verdicts | {f"{v} holds" for v in verdicts})
    labels = tuple(r.label for r in full.record)
    fmus, guids, blobs = [], [], {}
    for name, cp in plan.components.items():
        data = Path(cp.path).read_bytes()
        sha = hashlib.sha256(data).hexdigest()
        blobs[sha] = data
        fmus.append((name, sha))
        guids.append(cp.md.guid)
    tables = []
    for sig, f in overrides.table_files(overrides.read(text, file), path.parent):
        data = f.read_bytes()           # the schema has read it: it is a file
        sha = hashlib.sha256(data).hexdigest()
        blobs[sha] = data
        tables.append((sig, sha))
    return Target(plan.scenario.name, file, text, tuple(fmus), tuple(guids), tuple(assignments),
                  blobs, tuple(overrides.marked(e) for e in expect),
                  tuple(measures), engine, names, tuple(tables), columns, labels)


def _without(m, key):
    """A copy of a YAML mapping without `key`, keeping its line numbers."""
    out = overrides.marked(m)
    out.pop(key, None)
    return out
