"""One engine's samples against our master's: alignment on the communication grid, the
deviation relative to each signal's range, and the scenario's expectations judged again on
the engine's signals with cosim.analysis.expect (the same code that judges our runs)."""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..analysis.expect import evaluate, judge
from ..master.engine import Result


class Label(NamedTuple):
    comp: str
    var: str
    type: str
    feedthrough: bool       # an output that depends on a connected input of its FMU


def _feeds_through(plan, cp, v) -> bool:
    if v.causality != "output" or v.key not in cp.feedthrough:
        return False
    deps = cp.feedthrough[v.key]
    fed = {ln.dst_key for ln in plan.links if ln.dst_comp == cp.name}
    return bool(fed) if deps is None else bool(set(deps) & fed)


def labels_of(plan, recorded, archive_components: set) -> dict:
    """{recorded label: Label} for every recorded FMU variable of a component the archive
    holds (a recorded signal source is not an FMU variable)."""
    out = {}
    for lab in recorded:
        comp, dot, var = lab.partition(".")
        cp = plan.components.get(comp)
        if not dot or cp is None or comp not in archive_components:
            continue
        v = next((v for v in cp.vars.values() if v.name == var), None)
        if v is not None:
            out[lab] = Label(comp, var, v.type, _feeds_through(plan, cp, v))
    return out


def grid_index(res, step):
    return np.rint(np.asarray(res.time) / step).astype(int)


def deviations(res, samples: dict, step: float, upto: int | None = None) -> dict:
    """{label: max |engine - ours| over the common points / range of ours} (the range is
    max - min of our signal over the whole run; a constant signal is measured against
    max(|value|, 1)); `upto`: over the points k <= upto only."""
    ks = grid_index(res, step)
    pos = {int(k): i for i, k in enumerate(ks)}
    out = {}
    for lab, (k, v) in samples.items():
        idx = [(pos[int(kk)], j) for j, kk in enumerate(k)
               if int(kk) in pos and (upto is None or kk <= upto)]
        if not idx:
            continue
        ours = np.asarray(res.signals[lab], dtype=float)
        i, j = (np.array(a) for a in zip(*idx))
        d = np.abs(np.asarray(v, dtype=float)[j] - ours[i])
        span = float(np.ptp(ours)) or max(float(np.max(np.abs(ours))), 1.0)
        out[lab] = float(np.max(d)) / span if np.all(np.isfinite(d)) else math.inf
    return out


def engine_result(res, samples: dict, step: float, name: str) -> Result:
    """The engine's samples as a Result on our time grid (for the claim evaluation): each
    signal resampled to our communication points; where the engine reports no value (its
    t_0), its first sample is held."""
    t = np.asarray(res.time, dtype=float)
    signals, diverged = {}, None
    for lab, (k, v) in samples.items():
        order = np.argsort(k)
        tk, vk = np.asarray(k)[order] * step, np.asarray(v, dtype=float)[order]
        signals[lab] = np.interp(t, tk, vk)
        bad = ~np.isfinite(vk)
        if bad.any():
            at = float(tk[np.argmax(bad)])
            diverged = at if diverged is None else min(diverged, at)
    reached = float(max((np.max(k) for k, _ in samples.values()), default=0) * step)
    return Result(name=name, time=t, signals=signals,
                  units={lab: res.units.get(lab) for lab in signals},
                  diverged_at=diverged, stats={"time_reached": reached})


def rejudge(plan, eres: Result) -> list[dict]:
    """The scenario's verdicts on the engine's signals; an expectation on a signal the
    engine did not report is `not judged` (naming the signal), never a guess."""
    try:
        return evaluate(plan, eres)
    except KeyError:
        pass
    out = []
    for e in plan.scenario.expect:
        try:
            out.append(judge(plan, eres, e))
        except KeyError as err:
            out.append({"expect": e.describe(), "kind": e.kind, "status": "not judged",
                        "holds": None, "value": None,
                        "note": f"{err.args[0]} is not reported by the engine"})
    return out


def verdict_pairs(ours: list[dict], theirs: list[dict]) -> list[dict]:
    """Side by side, by position (the same plan gives the same expectations in order)."""
    rows = []
    for i, a in enumerate(ours):
        b = theirs[i] if i < len(theirs) else {"status": "missing", "value": None}
        rows.append({"expect": a["expect"], "kind": a.get("kind"), "ours": a["status"],
                     "theirs": b["status"], "value_ours": _num(a.get("value")),
                     "value_theirs": _num(b.get("value")), "equal": a["status"] == b["status"]})
    return rows


def _num(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.floating, np.integer)):
        v = float(v)
        return v if math.isfinite(v) else str(v)
    return None if v is None else str(v)
