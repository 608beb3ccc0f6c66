"""The claims table the report shows, from cosim.analysis.claims (every expectation of every
scenario and the cross-run claims), in one function so that its source changes in one line.

Rows: {paper, scenarios, claim, computed, kind, paper_value, ours, status, note}.
"""
from __future__ import annotations

import re
from pathlib import Path


def paper_key(paper: str) -> str:
    """'seed 002 (coaxial ...), Figs. 9-11' -> 'seed 002'."""
    m = re.search(r"seed\s*(\d{3})", paper or "")
    return f"seed {m.group(1)}" if m else (paper or "other").split(",")[0].strip()


def claims_rows(out_root="results", scenario_names=None, scenarios_dir=None) -> list[dict]:
    """The rows of the scenarios named (all when None), each with `claim` (the statement) and
    `computed` (what was computed). Scenarios whose results are stale are run first."""
    from ..analysis.claims import claims_table
    from ..runner import run_and_write
    rows = claims_table(out_root=out_root, run=run_and_write,
                        scenarios_dir=Path(scenarios_dir) if scenarios_dir else None,
                        skip_bad=True, only=None if scenario_names is None else set(scenario_names))
    if scenario_names is not None:
        rows = [r for r in rows if set(r.get("scenarios") or []) <= set(scenario_names)]
    for r in rows:       # claims_table: expect = the claim's text, computed = the computation
        r.setdefault("claim", r.get("expect", ""))
        r.setdefault("computed", r.get("expect", ""))
    return rows
