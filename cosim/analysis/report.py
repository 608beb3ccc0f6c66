"""Write results/<name>/: <name>.csv, <name>.json, <name>.png (and <name>.html, an animation,
where the plant draws itself); print the summary table."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (np.floating, np.integer)):
        return _jsonable(v.item())
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def write_csv(res, path: Path):
    """Numbers as repr (the shortest text that reads back to the same double: the file
    equals the run bit for bit); String columns as CSV text fields."""
    labels = list(res.signals)
    header = csv_header(res)
    cols = [np.asarray(res.time)] + [np.asarray(res.signals[lab]) for lab in labels]
    text = [c.tolist() if c.dtype == object else [repr(float(x)) for x in c.tolist()]
            for c in cols]
    with open(path, "w", newline="") as fh:
        # RFC 4180: a label holding a comma or a quote (ctrl.K[1,2]) is quoted, so is text
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(zip(*text))


def csv_header(res) -> list[str]:
    """`time [s]`, then `<label> [<unit>]` per signal (`1` for a dimensionless one): the unit
    is the last ` [...]` of the field, so `m.y[1] [m]` and `m.'a b' [1]` read back whole
    (results_dir.split_header reads this and the older `label[unit]` form)."""
    return ["time [s]"] + [f"{lab} [{res.units.get(lab) or '1'}]" for lab in res.signals]


def write_json(plan, res, path: Path):
    sc = plan.scenario
    doc = {
        "scenario": sc.name, "file": sc.file, "description": sc.description, "paper": sc.paper,
        "known_disagreement": sc.known_disagreement,
        "passed": res.passed, "diverged_at": res.diverged_at, "failure": res.failure,
        "events": [{"time": t, "what": w} for t, w in res.events[:1000]],
        "stats": res.stats, "expectations": res.verdicts, "metrics": res.metrics,
        "time_reached": res.stats.get("time_reached"), "stop_time": sc.stop_time,
        # what a reader checks the CSV against (a truncated or foreign file is refused)
        "csv": {"file": f"{sc.name}.csv", "rows": int(len(res.time)), "header": csv_header(res)},
    }
    if warnings_of(res):            # only when there are: the other runs' files are unchanged
        doc["warnings"] = warnings_of(res)
    path.write_text(json.dumps(_jsonable(doc), indent=1) + "\n")


def write_results(plan, res, out_root="results", key: str | None = None) -> Path:
    """results/<name>/ as a whole: written into a temporary folder beside it and swapped in
    when complete (see results_dir); the caller holds results_dir.locked(out_root, name).
    `key`: the content key of what the run came from (cosim.content_key.run_key, taken
    before the run), written as <name>.key with the rest, so that `make report` knows the
    results are current; without it an older key is dropped, never carried over."""
    from .. import interrupt
    from .plots import plot_result
    from .results_dir import discard, owned, publish, staging
    name = plan.scenario.name
    tmp = staging(out_root, name)
    try:
        write_csv(res, tmp / f"{name}.csv")
        write_json(plan, res, tmp / f"{name}.json")
        plot_result(plan, res, tmp / f"{name}.png")
        from ..animation import write_for_run
        write_for_run(plan, res, tmp)       # <name>.html where the plant draws itself
        if key:
            (tmp / f"{name}.key").write_text(key + "\n")
        interrupt.check()           # interrupted while writing: the old results stay
        publish(tmp, Path(out_root) / name, owned(name))
    except BaseException:
        discard(tmp)
        raise
    return Path(out_root) / name


def write_failure(plan, message: str, time_reached, out_root="results") -> Path:
    """A run that failed replaces results/<name>/ by its JSON alone (failure, time reached):
    the previous run's CSV and PNG would otherwise pass for this one's."""
    from .results_dir import discard, owned, publish, staging
    sc = plan.scenario
    tmp = staging(out_root, sc.name)
    try:
        doc = {"scenario": sc.name, "file": sc.file, "passed": False, "failure": message,
               "time_reached": time_reached, "stop_time": sc.stop_time, "csv": None}
        (tmp / f"{sc.name}.json").write_text(json.dumps(_jsonable(doc), indent=1) + "\n")
        publish(tmp, Path(out_root) / sc.name, owned(sc.name))
    except BaseException:
        discard(tmp)
        raise
    return Path(out_root) / sc.name


def _fmt(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "inf" if v == math.inf else f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def warnings_of(res) -> list[str]:
    """What the master says about a run that finished but not as asked (stats["warnings"]:
    e.g. adaptive steps that missed their tolerance)."""
    return [str(w) for w in (res.stats or {}).get("warnings") or []]


def warning_note(res) -> str:
    """' (with 1 warning, above)' for a verdict line, or ''."""
    n = len(warnings_of(res))
    return f" (with {n} warning{'s' if n != 1 else ''}, above)" if n else ""


def summary(plan, res, strict: bool = False) -> str:
    from . import outcome
    sc = plan.scenario
    st = res.stats
    from .expect import early_end
    ended = early_end(plan, res)
    how_far = (f"{sc.stop_time:g} s simulated" if ended is None else
               f"ended early at t = {ended[1]:.6g} s of {sc.stop_time:g} s")
    lines = [f"{sc.name}: {how_far} in {st.get('wall_time_s', 0):.2f} s "
             f"({st.get('realtime_factor') or 0:.0f}x real time, {st.get('rhs_evals', 0)} rhs, "
             f"{len(res.events)} events)"]
    if res.diverged_at is not None:
        lines.append(f"  diverged at t = {res.diverged_at:g} s (|state| > 1e8 or not finite)")
    if res.failure:
        lines.append(f"  {res.failure}")
    rows = [("expectation", "value", "wanted", "verdict")]
    for v in res.verdicts:
        unit = f" {v['unit']}" if v["unit"] else ""
        wanted = f"{v['comparison']} {_fmt(v['threshold'])}{unit}"
        verdict = outcome.label(outcome.status(v))
        rows.append((v["expect"], _fmt(v["value"]) + unit, wanted, verdict))
    if len(rows) > 1:
        w = [max(len(r[i]) for r in rows) for i in range(4)]
        for j, r in enumerate(rows):
            lines.append("  " + "  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip())
            if j == 0:
                lines.append("  " + "  ".join("-" * x for x in w))
    seen = set()
    for v in res.verdicts:
        if v["known_disagreement"] and v["known_disagreement"] not in seen:
            seen.add(v["known_disagreement"])
            now = " (now holds: update this note)" if outcome.status(v) == outcome.NOW_HOLDS else ""
            lines.append(f"  known disagreement{now} (line {v['line']}): {v['known_disagreement']}")
    for w in warnings_of(res):
        lines.append(f"  warning: {w}")
    word = "FAIL" if outcome.failed(res.verdicts, strict) else "PASS"
    lines.append(f"  {word}: {outcome.summary_line(res.verdicts)}"
                 + (" (--strict: documented disagreements fail)" if strict and word == "FAIL"
                    and not outcome.failed(res.verdicts) else "") + warning_note(res))
    return "\n".join(lines)
