"""Gradient tuning beside the papers' own optimisers (results/fits/*_gradient_tuning.json,
written by `make tuning`): per paper, one row per optimiser with its final cost, the runs it
used and its wall time. These are fits of ours (designs tuned to a cost), never claims."""
from __future__ import annotations

import json
from pathlib import Path


def _valid(doc) -> bool:
    if not isinstance(doc, dict) or not isinstance(doc.get("paper"), str):
        return False
    rows = doc.get("rows")
    if not isinstance(rows, list) or not rows:
        return False
    for r in rows:
        if not isinstance(r, dict) or not isinstance(r.get("optimiser"), str):
            return False
        if not all(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool)
                   for k in ("cost", "runs")):
            return False
        w = r.get("wall_time_s")
        if w is not None and (not isinstance(w, (int, float)) or isinstance(w, bool)):
            return False
    return True


def load(out_root, log=print) -> dict[str, list[dict]]:
    """{paper key: [comparison]}; a damaged file is named in one line and left out."""
    out: dict[str, list[dict]] = {}
    for f in sorted((Path(out_root) / "fits").glob("*_gradient_tuning.json")):
        try:
            doc = json.loads(f.read_text())
        except (OSError, ValueError):
            doc = None
        if not _valid(doc):
            log(f"  {f}: damaged (not what make tuning writes); not shown")
            continue
        out.setdefault(doc["paper"], []).append(doc)
    return out


def _fmt_time(w) -> str:
    return "" if w is None else f"{w:.1f} s"


def rows_text(doc) -> list[tuple[str, str, str, str]]:
    return [(r["optimiser"], f"{r['cost']:.8g}", str(int(r["runs"])), _fmt_time(r["wall_time_s"]))
            for r in doc["rows"]]
