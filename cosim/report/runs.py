"""A finished run as the report reads it: results/<name>/<name>.csv and .json, and the
scenario file it came from (parsed, never run: for the expectations' bands and references)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scenario import ScenarioError
from ..scenario import load as load_scenario



@dataclass
class Run:
    name: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    doc: dict                        # the results JSON
    scenario: object = None          # cosim.scenario.schema.Scenario, or None if unreadable
    csv_path: Path | None = None
    json_path: Path | None = None

    def spec_of(self, verdict):
        """The ExpectSpec a verdict came from (matched by its line), or None."""
        if self.scenario is None:
            return None
        return next((e for e in self.scenario.expect if e.line == verdict.get("line")), None)


def read_csv(path: Path):
    """A results CSV, checked against the JSON written with it (header, rows)."""
    from ..analysis.results_dir import read_signals
    return read_signals(Path(path).parent.parent, Path(path).stem)


def load_run(name: str, out_root="results", scenarios_dir: Path | None = None) -> Run | None:
    """The run's results, or None when its CSV or JSON is missing."""
    if scenarios_dir is None:
        from ..workspace import current
        scenarios_dir = current().scenarios
    d = Path(out_root) / name
    c, j = d / f"{name}.csv", d / f"{name}.json"
    if not (c.is_file() and j.is_file()):
        return None
    t, sigs, units = read_csv(c)
    doc = json.loads(j.read_text())
    try:
        sc = load_scenario(Path(scenarios_dir) / f"{name}.yaml")
    except ScenarioError:
        sc = None
    return Run(name, t, sigs, units, doc, sc, c, j)
