"""Evaluate a scenario's `expect` entries on a run's result: one verdict per entry."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..scenario import units
from ..scenario.schema import ALT_BAND, DEFAULT_BAND, Ref, band_fraction
from . import metrics as M
from .whole_run import WholeRun

# balanced = upright throughout (|angle| <= 45 deg) and back within 3 deg at the end; the
# run must not diverge. Override with `limit:` and `tol:` (in the expectation's unit).
BALANCE_LIMIT = math.radians(45.0)
BALANCE_TOL = math.radians(3.0)
# A verdict must not hang on where the window happens to end: it is judged again with the
# window's end moved by this share of its length either way (within the run), and with the
# other settling band; one that flips is "fragile" (both values shown, never reproduced).
WINDOW_SHIFT = 0.10


def _window(res, window):
    t = res.time
    if window is None:
        return np.ones(len(t), dtype=bool)
    return (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)


def _series(plan, res, ref: Ref, unit):
    """Recorded arrays for a reference, converted to `unit` (None: as recorded)."""
    out = []
    for rec in plan.expect_signals[ref.text]:
        y = res.signals[rec.label]
        if unit:
            y = y * units.factor(rec.unit, unit) if rec.unit else y
        out.append((rec.label, y))
    return out


def evaluate(plan, res, variants: bool = True):
    """Fill res.verdicts (list of dicts) and res.metrics (dict of computed numbers).
    variants=False: no re-judging with the other band or a moved window, so no "fragile"
    status (a sweep point's row keeps only each verdict's value and whether it holds)."""
    whole = WholeRun(res)
    verdicts = [judge(plan, res, e, variants, whole) for e in plan.scenario.expect]
    _judge_ending(plan, res, verdicts)
    res.verdicts = verdicts
    res.metrics = summary_metrics(plan, res, whole)
    return res.verdicts


def judge(plan, res, e, variants: bool = True, whole=None):
    """The verdict dict of one expectation on one run (variants: as in evaluate; whole: the
    run's WholeRun, shared by its expectations)."""
    value, labels = value_of(plan, res, e, whole=whole)
    holds = _holds(e, value, failed=bool(res.failure))
    variants = variant_values(e, res.time, lambda ev, band: value_of(plan, res, ev, band)[0],
                              lambda a, b: steady_until(plan.scenario, a, b)) if variants else {}
    return verdict(e, value, holds, labels, variants=variants, failed=bool(res.failure))


def value_of(plan, res, e, band=None, whole=None):
    """(the metric's value, the recorded labels it read) of one expectation on one run."""
    if e.window is None and whole is not None and whole.usable and \
            whole.has(rec.label for r in e.signals for rec in plan.expect_signals[r.text]):
        # the whole run: its rows are what the mask would copy (the same numbers), with
        # |y| and finiteness known where the signal is used as recorded
        series, known = [], []
        for r in e.signals:
            for rec in plan.expect_signals[r.text]:
                convert = e.unit and rec.unit
                y = whole.row(rec.label)
                series.append((rec.label, y * units.factor(rec.unit, e.unit) if convert else y))
                known.append(None if convert else whole.known(rec.label))
        return (_metric(plan, res, e, res.time, series, slice(None), band=band, known=known),
                [lab for lab, _ in series])
    mask = _window(res, e.window)
    t = res.time[mask]
    series = [(lab, y[mask]) for r in e.signals for lab, y in _series(plan, res, r, e.unit)]
    return _metric(plan, res, e, t, series, mask, band=band), [lab for lab, _ in series]


def steady_until(sc, t0, t1) -> float:
    """The latest time in [t0, t1] up to which the scenario's inputs keep the value they had
    just before t0 (no signal changes, no event): a window that ends at a set-point change or
    a payload event is not moved past it (the experiment after it is another one)."""
    if sc is None:
        return t1
    end = min([t1] + [ev.at for ev in sc.events if t0 - 1e-9 <= ev.at <= t1])
    if end <= t0:
        return t0
    ts = np.linspace(t0, end, 201)
    for s in sc.signals.values():
        try:
            v0 = np.ravel(s(max(0.0, t0 - 1e-9)))
            changed = [t for t in ts if not np.allclose(np.ravel(s(t)), v0, rtol=0, atol=1e-12)]
        except Exception:           # a signal that cannot be evaluated here: do not move
            return t0
        if changed:
            end = min(end, changed[0])
    return end


def variant_values(e, time, value, steady=None) -> dict:
    """{label: value} of the expectation judged with the other settling band and with its
    window's end moved by +-WINDOW_SHIFT of its length (inside the recorded run, and not
    past an input change: steady(a, b) gives how far the inputs stay as at a).
    value(spec, band) computes one; the nominal judgement is not among them."""
    out = {}
    if e.metric == "settling_time" and band_fraction(e.options.get("band")) is not None:
        for b in (DEFAULT_BAND, ALT_BAND):
            if b != e.options["band"]:
                out[f"band {b}"] = value(e, b)
    if e.metric == "value_at" or not len(time):
        return out
    a, b = e.window if e.window else (float(time[0]), float(time[-1]))
    d = WINDOW_SHIFT * (b - a)
    later = b + d
    if steady is not None and later <= float(time[-1]) + 1e-9 and steady(b, later) < later - 1e-9:
        later = math.inf                # the inputs change after the window: inwards only
    for end in (b - d, later):
        if a < end <= float(time[-1]) + 1e-9 and (time >= a - 1e-12).sum() > 2:
            ev = dataclasses.replace(e, window=(a, end))
            out[f"window end {end:.4g} s"] = value(ev, None)
    return out


def _holds(e, value, failed=False):
    holds = _compare(e.comparison, value, e.threshold, e.options.get("tol"))
    return bool(holds) and not (failed and e.metric != "balanced")


def verdict(e, value, holds, signals, band_values=None, failed=False, variants=None):
    """A verdict dict: what was checked, the number, whether it holds, and its status:
    holds / fails / known_disagreement / known_disagreement_now_holds / fragile (the verdict
    flips with the other settling band or with the window's end moved by +-10 %; every
    value in `variants`, the band ones also in band_values). `kind` says whether it is a paper's claim (counted as reproduced when it
    holds), a fit (a design saw it) or a check (ours)."""
    status = status_of(holds, e.known_disagreement)
    out = {
        "expect": e.describe(), "metric": e.metric, "signals": signals, "window": e.window,
        "value": value, "unit": _metric_unit(e), "comparison": e.comparison,
        "threshold": e.threshold, "holds": bool(holds), "claim": e.claim,
        "known_disagreement": e.known_disagreement, "line": e.line,
        "kind": e.kind, "paper_value": e.paper_value, "status": status,
    }
    if band_values is not None:        # cross-run callers name the band values themselves
        variants = dict(variants or {})
        variants.update({f"band {b}": v for b, v in band_values.items()
                         if b != e.options.get("band")})
    if e.options.get("band") is not None:
        out["band"] = e.options["band"]
    if variants:
        flipped = {k: v for k, v in variants.items() if _holds(e, v, failed) != bool(holds)}
        if flipped:
            out["status"] = "fragile"
            out["variants"] = {"as stated": value, **variants}
            out["flips_with"] = sorted(flipped)
            bands = {k[5:]: v for k, v in variants.items() if k.startswith("band ")}
            if bands:
                out["band_values"] = {e.options["band"]: value, **bands}
    return out


def status_of(holds, known_disagreement):
    if known_disagreement:
        return "known_disagreement_now_holds" if holds else "known_disagreement"
    return "holds" if holds else "fails"


def early_end(plan, res) -> tuple[str, float] | None:
    """(how, time reached) when the run stopped before stop_time, else None."""
    stop = plan.scenario.stop_time
    t = res.stats.get("time_reached")
    t = float(res.time[-1]) if t is None and len(res.time) else (t if t is not None else 0.0)
    terminated = res.stats.get("terminated")
    if res.diverged_at is not None or res.failure:
        return "diverges", (res.diverged_at if res.diverged_at is not None else t)
    if terminated or t < stop - 1e-9 * max(1.0, stop):
        return "terminates" if terminated else "diverges", t
    return None


def _judge_ending(plan, res, verdicts):
    """A run that ends early fails all its verdicts unless the scenario's `ending:` expects
    that ending (a tiny max_step that stops the solver at 5e-8 s must not pass as "not
    balanced"); an expected ending is a verdict of its own."""
    sc = plan.scenario
    expected = getattr(sc, "ending", None)
    ended = early_end(plan, res)
    if ended is None and expected is None:
        return
    how, t = ended if ended else (None, sc.stop_time)
    holds = ended is not None and how == expected
    if ended and not holds:
        for v in verdicts:
            v["holds"] = False
            v["status"] = "fails"       # not excused by a known disagreement either
            v["note"] = f"the run ended at t = {t:g} s of {sc.stop_time:g} s"
    verdicts.append({
        "expect": f"run {expected} before stop_time" if expected else "run reaches stop_time",
        "metric": "ending", "signals": [], "window": None, "value": t, "unit": "s",
        "comparison": "below" if expected else "equals", "threshold": sc.stop_time,
        "holds": bool(holds), "claim": "", "known_disagreement": None,
        "line": sc.line_of.get("ending", 0), "status": "holds" if holds else "fails",
        "kind": "check", "paper_value": None,   # our check of the run, not a paper's claim
    })


def _metric_unit(e):
    if e.metric in ("settling_time", "rise_time", "reach_time"):
        return "s"
    if e.metric == "overshoot":
        return "%"
    if e.metric in ("balanced", "event_count", "correlation", "ratio_max_abs", "sign_changes"):
        return ""
    return e.unit or ""


def _target(plan, res, e, series, mask):
    ref = e.options.get("reference")
    if ref is None:
        return None
    if isinstance(ref, Ref):
        # a vector reference pairs element by element with the signals (ctrl.r -> plant.x)
        return [float(y[mask][-1]) for _, y in _series(plan, res, ref, e.unit)]
    return float(ref)


def _metric(plan, res, e, t, series, mask, band=None, known=None):
    """known: per series entry a metrics.Known (or None), when the caller has them."""
    m = e.metric
    if m == "balanced":
        lim = e.options.get("limit", math.degrees(BALANCE_LIMIT) if e.unit == "deg" else BALANCE_LIMIT)
        tol = e.options.get("tol", math.degrees(BALANCE_TOL) if e.unit == "deg" else BALANCE_TOL)
        ok = res.diverged_at is None and res.failure is None
        return bool(ok and M.balanced(t, [y for _, y in series], lim, tol, known))
    if m == "event_count":
        return float(sum(y[-1] - (y[0] if e.window else 0) for _, y in series))
    if m == "bound_excess":
        return _bound_excess(plan, res, e, mask)
    if m in ("correlation", "ratio_max_abs"):     # signals [a, b]: one number from the pair
        if len(series) != 2:
            return math.nan
        (_, a), (_, b) = series
        if m == "correlation":
            return M.correlation(a, b)
        return M.max_abs(t, a) / M.max_abs(t, b) if M.max_abs(t, b) else math.inf
    vals = []
    tgt0 = _target(plan, res, e, series, mask)
    for j, (_, y) in enumerate(series):
        if len(y) == 0:
            return math.nan
        if isinstance(tgt0, list):      # one target per element (last if fewer)
            tgt = tgt0[min(j, len(tgt0) - 1)]
        else:
            tgt = tgt0 if tgt0 is not None else float(y[-1])
        if m == "settling_time":
            b = band or e.options.get("band", DEFAULT_BAND)
            frac = band_fraction(b)
            k = known[j] if known else None
            vals.append(M.settling_time(t, y, tgt, None, frac, known=k) if frac is not None
                        else M.settling_time(t, y, tgt, b, known=k))
        elif m == "overshoot":
            vals.append(M.overshoot(t, y, tgt))
        elif m == "rise_time":
            vals.append(M.rise_time(t, y, tgt))
        elif m == "reach_time":
            vals.append(M.reach_time(t, y, tgt))
        elif m == "steady_state_error":
            vals.append(M.steady_state_error(t, y, tgt))
        elif m == "iae":
            vals.append(M.iae(t, y, tgt if tgt0 is not None else 0.0))
        elif m == "ise":
            vals.append(M.ise(t, y, tgt if tgt0 is not None else 0.0))
        elif m == "max_abs":
            vals.append(M.max_abs(t, y))
        elif m == "mean_abs":
            vals.append(M.mean_abs(t, y))
        elif m == "peak_to_peak":
            vals.append(M.peak_to_peak(t, y))
        elif m == "sign_changes":      # about the reference, 0 by default
            vals.append(M.sign_changes(t, y, tgt if tgt0 is not None else 0.0))
        elif m == "final_value":
            vals.append(M.final_value(t, y))
        elif m == "value_at":
            i = int(np.argmin(np.abs(res.time - e.options["at"])))
            vals.append(float(_series(plan, res, e.signals[0], e.unit)[0][1][i]))
            break
    # several signals: the worst (largest) value decides
    if m in ("final_value", "value_at"):
        return vals[0]
    return float(max(vals)) if vals else math.nan


def _compare(kind, value, thr, tol):
    if isinstance(value, bool) or kind == "is":
        return value is thr or value == thr
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return False
    if kind == "below":
        return value < thr
    if kind == "above":
        return value > thr
    if kind == "between":
        return thr[0] <= value <= thr[1]
    if kind == "about":
        return abs(value - thr) <= tol
    if kind == "equals":
        return abs(value - thr) <= (tol if tol is not None else 1e-9 * max(1.0, abs(thr)))
    return False


def summary_metrics(plan, res, whole=None):
    """Per recorded numeric signal: max |y|, final value, IAE, ISE. A String column has
    no numeric measure: it is listed with its type and final text only. (whole: the run's
    WholeRun when the caller has it.)"""
    whole = whole or WholeRun(res)
    out, t = {}, res.time
    for lab, y in res.signals.items():
        if lab in whole.at:             # float64 over the whole time base: all at once
            out[lab] = None             # filled below, in this order
            continue
        u = res.units.get(lab, "")
        if getattr(y, "dtype", None) == object:
            out[lab] = {"unit": u, "type": "String", "final": str(y[-1]) if len(y) else ""}
        else:
            out[lab] = {"unit": u, "max_abs": M.max_abs(t, y), "final": M.final_value(t, y),
                        "iae": M.iae(t, y), "ise": M.ise(t, y)}
    fast = whole.labels
    if fast:
        # metrics.max_abs/iae/ise, element for element (np.trapezoid's own formula, each
        # signal one contiguous row summed along it): the same numbers, a sweep row faster
        n, d, fin, mx = len(fast), t[1:] - t[:-1], whole.finite, whole.abs_max   # np.diff
        with np.errstate(all="ignore"):     # rows that are not finite are not used
            AS = whole.abs_and_squares
            q = AS[:, 1:] + AS[:, :-1]                  # d * (a + b) / 2.0, in place
            q *= d
            q *= 0.5            # x * 0.5 is x / 2.0 exactly (the same real number, rounded)
            integral = np.add.reduce(q, axis=1).tolist()    # IAE rows, then ISE rows
        final = whole.rows[:, -1].tolist()
        for i, lab in enumerate(fast):
            ok = fin[i]
            out[lab] = {"unit": res.units.get(lab, ""),
                        "max_abs": mx[i] if ok else math.inf, "final": final[i],
                        "iae": integral[i] if ok else math.inf,
                        "ise": integral[n + i] if ok else math.inf}
    return out


def _bound_excess(plan, res, e, mask) -> float:
    """How far the recorded signals go beyond the min/max their FMU declares for them (a URDF
    robot's joint rates: its velocity limits), in the signals' recorded unit; 0 when inside.
    nan when none of them declares a bound (nothing to check: say so, never a silent 0)."""
    worst, bounded = 0.0, False
    for ref in e.signals:
        for rec in plan.expect_signals[ref.text]:
            var = getattr(rec, "var", None)
            lo, hi = (getattr(var, "min", None), getattr(var, "max", None)) if var else (None, None)
            if lo is None and hi is None:
                continue
            bounded = True
            y = np.asarray(res.signals[rec.label])[mask]
            if hi is not None:
                worst = max(worst, float(np.max(y - float(hi), initial=0.0)))
            if lo is not None:
                worst = max(worst, float(np.max(float(lo) - y, initial=0.0)))
    return worst if bounded else math.nan
