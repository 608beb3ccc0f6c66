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

    def job(self, index: int, point: int, values, inputs) -> Job:
        key = cache.point_key(self.text, self.guids, self.assignments, values, self.expect,
                              self.measures, self.engine)
        return Job(index, point, self.name, self.file, self.text, self.fmus, self.assignments,
                   tuple(float(v) for v in values), tuple(inputs), self.expect, self.measures,
                   self.engine, key)


def target(path: Path, axes: list, axis_file: str, expect=(), measures=(), engine=None,
           line: int = 0) -> Target:
    """Read and check one scenario for a sweep over `axes` [(Axis, line), ...]."""
    from ..master.plan import resolve
    from ..scenario.schema import parse_doc
    file = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError(axis_file, line, f"cannot read {file}: {e.strerror}") from None
    doc = overrides.read(text, file)
    plan = resolve(parse_doc(doc, file, path.parent))
    assignments = []
    for a, ln in axes:
        try:
            assignments.append(overrides.classify(overrides.read(text, file), plan, a.target, a.unit))
        except overrides.OverrideError as e:
            raise ScenarioError(axis_file, ln, f"{e} (in {file})") from None
    if expect:   # the sweep's own expectations must make sense on this scenario
        doc = overrides.read(text, file)
        overrides.add_expectations(doc, list(expect))
        try:
            resolve(parse_doc(doc, file, path.parent))
        except ScenarioError as e:
            raise ScenarioError(axis_file, e.line, f"{e.message} (an expectation of the sweep, "
                                f"checked on {file})") from None
    fmus, guids, blobs = [], [], {}
    for name, cp in plan.components.items():
        data = Path(cp.path).read_bytes()
        sha = hashlib.sha256(data).hexdigest()
        blobs[sha] = data
        fmus.append((name, sha))
        guids.append(cp.md.guid)
    return Target(plan.scenario.name, file, text, tuple(fmus), tuple(guids), tuple(assignments),
                  blobs, tuple(overrides.marked(e) for e in expect),
                  tuple(measures), engine)
