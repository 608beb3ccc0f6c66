"""The claims table: every expectation of every scenario, and the cross-run claims.

One API for the report and for `python -m cosim list --claims`:

    from cosim.analysis.claims import claims_table, counts
    from cosim.runner import run_and_write
    rows = claims_table(out_root="results", run=run_and_write)
    # each row: {"paper": "seed 000", "scenarios": ["dip_lqr_ic1"], "expect": "...",
    #            "computed": "settling_time(plant.y) ... below 3 s",
    #            "kind": "claim" | "fit" | "check", "paper_value": 2.5 | "about 2.5 s" | None,
    #            "ours": "2.43 s", "status": "holds" | "fails" | "known_disagreement" |
    #            "known_disagreement_now_holds" | "fragile", "note": "..."}
    print(counts(rows))             # paper claims only; fits and checks counted apart
    print(counts_by_paper(rows))    # {"seed 000": {...}, ...}

A scenario's rows come from its results/<name>/<name>.json; a scenario whose results are
missing, older than its file, or written before the verdicts had a `status` is run first by
the `run` callable the caller gives (cosim.runner.run_and_write: this module judges, it does
not run anything itself). Without `run` such a scenario gives rows of status "not_run".

Cross-run claims compare two runs (LQI settles 1.7 s sooner than LQ; LQR and ANFIS give the
same response): they live in scenarios/claims/<paper>.yaml, e.g.

    paper: seed 002
    claims:
      - runs: [lq_120deg, lqi_120deg]
        combine: difference          # metric(first run) - metric(second run)
        metric: settling_time
        signal: plant.phi_dot
        window: [2, 7]
        reference: 120
        unit: deg/s
        band: 2%
        about: 1.7
        tol: 0.3
        claim: "LQI settles the wheel speed 1.7 s sooner than LQ"

`combine` is one of: difference (m(a) - m(b)), ratio (m(a) / m(b)), signal_difference (the
metric of the series a(t) - b(t): max_abs of it says whether two responses are identical).
The expectation keys are those of a scenario's `expect:` entries, parsed by the same code, and
the verdict is made by the same code (cosim.analysis.expect), so the statuses mean the same.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..scenario import ScenarioError
from ..scenario import load as load_scenario
from ..scenario.errors import did_you_mean
from ..scenario.in_sample import in_sample_message, overlaps, seen_intervals
from ..scenario import Checker, expect_item, mappings
from ..scenario.yamlnodes import load_yaml
from . import expect as X



def _scenarios_dir() -> Path:
    from ..workspace import current
    return current().scenarios
COMBINE = ("difference", "ratio", "signal_difference")
STATUSES = ("holds", "fails", "known_disagreement", "known_disagreement_now_holds",
            "fragile", "not_run")
FRAGILE = ("fragile",)    # verdicts that move with the band or the window's end


# --- cross-run claim files -------------------------------------------------------------

def load_claims(path) -> tuple[str, list[tuple[list[str], str, object]]]:
    """A claims file -> (paper, [(run names, combine, ExpectSpec)]); ScenarioError with
    file:line for a mistake (unknown key, unknown scenario, bad expectation)."""
    path = Path(path)
    file = str(path)
    c = Checker(file)
    try:
        doc = load_yaml(path.read_text(), file)
    except OSError as err:
        raise ScenarioError(file, 0, f"cannot read: {err.strerror}") from None
    doc = c.mapping(doc, 1, "a claims file")
    c.keys(doc, ("paper", "description", "claims"), "a claims file",
           required=("paper", "claims"))
    paper = c.string(doc["paper"], doc.line_of("paper"), "paper")
    known = sorted(p.stem for p in path.parent.parent.glob("*.yaml"))
    out = []
    for ln, item in mappings(c, doc["claims"], doc.line_of("claims"), "claims",
                              "{runs: [a, b], combine, metric, signal, ...}", "a claim"):
        if "runs" not in item:
            c.fail(ln, "a cross-run claim needs runs: [scenario_a, scenario_b]")
        runs = item["runs"]
        if not isinstance(runs, list) or len(runs) != 2 or not all(isinstance(r, str) for r in runs):
            c.fail(item.line_of("runs"), "runs: takes two scenario names, e.g. [lq_120deg, lqi_120deg]")
        for r in runs:
            if r not in known:
                c.fail(item.line_of("runs"), f"no scenario {r!r} in {path.parent.parent}/"
                       + did_you_mean(r, known))
        comb = item.get("combine", "difference")
        if comb not in COMBINE:
            c.fail(item.line_of("combine"), f"combine {comb!r}: one of {', '.join(COMBINE)}")
        spec = expect_item(c, item, ln, math.inf, extra_keys=("runs", "combine"))
        if spec.metric in ("balanced", "event_count"):
            c.fail(item.line_of("metric"), f"metric {spec.metric} does not compare two runs")
        if spec.kind == "claim":
            _refuse_in_sample(c, ln, runs, spec, path.parent.parent)
        out.append((list(runs), comb, spec))
    return paper, out


def _refuse_in_sample(c, line, runs, spec, scenarios_dir):
    """A cross-run claim on a window of a run its controller's design saw must be a fit."""
    for r in runs:
        f = Path(scenarios_dir) / f"{r}.yaml"
        try:
            sc = load_scenario(f)
        except ScenarioError:
            continue            # reported where that scenario is loaded itself
        for ctrl, what, t0, t1 in seen_intervals(sc):
            if overlaps(spec.window, sc.stop_time, t0, t1):
                c.fail(line, f"run {r}: " + in_sample_message(ctrl, what, t0, t1))


def claim_files(root=None) -> list[Path]:
    """scenarios/claims/*.yaml of the workspace (or of `root`)."""
    return sorted(Path(root or _scenarios_dir() / "claims").glob("*.yaml"))


# --- stored results ----------------------------------------------------------------------

def _json_path(name, out_root):
    return Path(out_root) / name / f"{name}.json"


def _stale(scenario_file: Path, name: str, out_root) -> bool:
    j = _json_path(name, out_root)
    if not j.is_file() or j.stat().st_mtime < scenario_file.stat().st_mtime:
        return True
    try:
        doc = json.loads(j.read_text())
    except ValueError:
        return True
    exps = doc.get("expectations", []) if isinstance(doc, dict) else None
    return not isinstance(exps, list) or any(not isinstance(v, dict) or "status" not in v
                                             for v in exps)


def read_csv(name, out_root):
    """results/<name>/<name>.csv -> (time, {label: values}, {label: unit}), checked against
    its JSON (a truncated or stale CSV is a ResultsError, not silently short data)."""
    from .results_dir import read_signals
    return read_signals(out_root, name)


def _stored(name, out_root, scenario=None):
    """A stored run as an object the verdict code reads (time, signals, units, failure, and
    the scenario it ran, for where its inputs change)."""
    doc = json.loads(_json_path(name, out_root).read_text())
    t, sigs, units = read_csv(name, out_root)
    return SimpleNamespace(name=name, time=t, signals=sigs, units=units,
                           failure=doc.get("failure"), diverged_at=doc.get("diverged_at"),
                           scenario=scenario)


# --- cross-run evaluation -------------------------------------------------------------------

def _labels(res, ref):
    """Recorded labels a reference names (a scalar, or every element of a vector prefix)."""
    if ref.text in res.signals:
        return [ref.text]
    labs = [k for k in res.signals if k.startswith(ref.text + "[")]
    if not labs:
        raise KeyError(f"{res.name} did not record {ref.text} (record: it in the scenario)")
    return labs


def _plan_for(res, refs):
    """The little of a Plan that expect._metric reads: which recorded arrays a name means."""
    sig = {r.text: [SimpleNamespace(label=lab, unit=res.units.get(lab) or None)
                    for lab in _labels(res, r)] for r in refs}
    return SimpleNamespace(expect_signals=sig)


def _refs(e):
    ref = e.options.get("reference")
    return list(e.signals) + ([ref] if hasattr(ref, "text") else [])


def _one_metric(e, res, band=None):
    plan = _plan_for(res, _refs(e))
    mask = X._window(res, e.window)
    series = [(lab, y[mask]) for r in e.signals for lab, y in X._series(plan, res, r, e.unit)]
    return X._metric(plan, res, e, res.time[mask], series, mask, band=band)


def _signal_difference(e, a, b):
    """The metric of a(t) - b(t), b interpolated onto a's grid (the runs share their grid)."""
    diff = SimpleNamespace(name=f"{a.name}-{b.name}", time=a.time, signals={}, units={},
                           failure=a.failure or b.failure, diverged_at=None)
    for r in e.signals:
        for lab in _labels(a, r):
            diff.signals[lab] = a.signals[lab] - np.interp(a.time, b.time, b.signals[lab])
            diff.units[lab] = a.units.get(lab, "")
    return _one_metric(e, diff)


def cross_value(e, combine, a, b, band=None):
    if combine == "signal_difference":
        return _signal_difference(e, a, b)
    va, vb = _one_metric(e, a, band), _one_metric(e, b, band)
    if combine == "difference":
        return va - vb
    return va / vb if vb else math.inf


def judge_cross(e, combine, a, b):
    failed = bool(a.failure or b.failure)
    value = cross_value(e, combine, a, b)
    holds = X._holds(e, value, failed)
    t = a.time if len(a.time) <= len(b.time) else b.time      # both runs must cover a window
    variants = X.variant_values(e, t, lambda ev, band: cross_value(ev, combine, a, b, band),
                                lambda t0, t1: min(X.steady_until(getattr(r, "scenario", None), t0, t1)
                                                   for r in (a, b)))
    v = X.verdict(e, value, holds, [r.text for r in e.signals], failed=failed,
                  variants=variants)
    v["expect"] = f"{combine}[{a.name}, {b.name}]: {v['expect']}"
    if combine != "signal_difference" and v["unit"] and combine == "ratio":
        v["unit"] = ""
    return v


# --- the table -------------------------------------------------------------------------------

def _paper_of(text: str) -> str:
    m = re.search(r"seed\s*(\d{3})", text or "")
    return f"seed {m.group(1)}" if m else (text or "").split(",")[0].strip()


def _fmt(v, unit):
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:               # NaN, as the results JSON stores it
        return "undefined"
    if isinstance(v, str):      # inf written to JSON as a string
        return v
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, float) and math.isnan(v):
        return "undefined"          # e.g. the difference of two runs that never settle
    return f"{v:.4g}" + (f" {unit}" if unit else "")


def _ours(v):
    if v.get("variants"):      # a fragile verdict: the stated value and the ones that flip it
        shown = ["as stated"] + list(v.get("flips_with") or [])
        stated = f"as stated (band {v['band']})" if v.get("band") and "band " in \
            " ".join(v["variants"]) else "as stated"
        return ", ".join(f"{stated if k == 'as stated' else k}: {_fmt(v['variants'][k], v['unit'])}"
                         for k in shown if k in v["variants"])
    if v.get("band_values"):
        return ", ".join(f"{b}: {_fmt(x, v['unit'])}" for b, x in v["band_values"].items())
    return _fmt(v["value"], v["unit"])


def _row(paper, names, v):
    note = v.get("known_disagreement") or ""
    if v.get("status") == "fragile":
        note = ("fragile, flips with " + " and ".join(v.get("flips_with") or []) + ": "
                + _ours(v) + (f". {note}" if note else ""))
    return {"paper": paper, "scenarios": names, "expect": v["claim"] or v["expect"],
            "computed": v["expect"], "kind": v.get("kind", "claim"),
            "paper_value": v.get("paper_value"), "ours": _ours(v),
            "status": v.get("status", "not_run"), "note": note}


def claims_table(out_root="results", run=None, scenarios_dir=None,
                 skip_bad=False, only=None) -> list[dict]:
    """Every expectation of scenarios/*.yaml and scenarios/claims/*.yaml as a row (see the
    module docstring). run(scenario_file, out_root) runs a scenario whose results are missing
    or stale (cosim.runner.run_and_write); without it their rows say status "not_run". A
    scenario file that does not load raises ScenarioError (file:line), or with `skip_bad`
    is left out (the report says so itself). `only`: the scenario names to read (the others,
    e.g. results the report found damaged, are not read at all)."""
    scenarios_dir = Path(scenarios_dir or _scenarios_dir())
    rows, available = [], {}
    for p in sorted(scenarios_dir.glob("*.yaml")):
        try:
            sc = load_scenario(p)
        except ScenarioError:
            if skip_bad:
                continue
            raise
        if only is not None and sc.name not in only:
            continue
        if _stale(p, sc.name, out_root):
            if run is None:
                rows += [{"paper": _paper_of(sc.paper), "scenarios": [sc.name],
                          "expect": e.claim, "computed": e.describe(), "kind": e.kind,
                          "paper_value": e.paper_value, "ours": "not run", "status": "not_run",
                          "note": e.known_disagreement or ""} for e in sc.expect]
                continue
            run(p, out_root)
        available[sc.name] = p
        doc = json.loads(_json_path(sc.name, out_root).read_text())
        rows += [_row(_paper_of(sc.paper), [sc.name], v) for v in doc["expectations"]]
    for f in claim_files(scenarios_dir / "claims"):
        paper, claims = load_claims(f)
        for runs, comb, e in claims:
            if not all(r in available for r in runs):
                rows.append({"paper": paper, "scenarios": runs, "expect": e.claim,
                             "computed": e.describe(), "kind": e.kind, "paper_value": e.paper_value,
                             "ours": "not run", "status": "not_run",
                             "note": e.known_disagreement or ""})
                continue
            a, b = (_stored(r, out_root, load_scenario(available[r])) for r in runs)
            rows.append(_row(paper, runs, judge_cross(e, comb, a, b)))
    return rows


REPRODUCED = ("holds", "known_disagreement_now_holds")


def counts(rows) -> dict:
    """The headline numbers, of the papers' claims only: tried, reproduced out of sample,
    fragile (the verdict moves with the window or the band), known disagreements, failing,
    not run; then fits (a design saw them) and checks (ours), counted apart and never as
    reproduced."""
    claims = [r for r in rows if r["kind"] == "claim"]
    st = [r["status"] for r in claims]
    fits = [r for r in rows if r["kind"] == "fit"]
    checks = [r for r in rows if r["kind"] == "check"]
    return {
        "paper claims tried": sum(s != "not_run" for s in st),
        "reproduced out of sample": sum(s in REPRODUCED for s in st),
        "fragile": sum(s in FRAGILE for s in st),
        "known disagreements": st.count("known_disagreement"),
        "failing": st.count("fails"),
        "not run": st.count("not_run"),
        "fits (not counted)": len(fits),
        "fits holding": sum(r["status"] in REPRODUCED for r in fits),
        "checks (ours, not counted)": len(checks),
        "checks holding": sum(r["status"] in REPRODUCED for r in checks),
    }


def counts_by_paper(rows) -> dict[str, dict]:
    """counts() per paper, papers in name order."""
    return {p: counts([r for r in rows if r["paper"] == p])
            for p in sorted({r["paper"] for r in rows})}
