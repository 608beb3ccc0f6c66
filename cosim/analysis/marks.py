"""Claims drawn on a panel: the settling band and time of a settling claim, the paper's value,
and a one-line note for a size claim (max |y|), so a figure shows what the verdict measured.

Inputs are a verdict dict (cosim.analysis.expect) and, when known, the expectation's spec
(cosim.scenario.schema.ExpectSpec) for the band and the reference, which verdicts do not carry.
"""
from __future__ import annotations

import math
import re

import numpy as np

from ..scenario import units
from . import metrics as M
from .figstyle import wrap

_TIME_METRICS = ("settling_time", "rise_time")


def _number(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) \
        and math.isfinite(float(x)) else None


def _window_target(v, spec, time, y, rec_unit, signals):
    """(mask, target, factor spec unit -> recorded unit) of an expectation on a series."""
    win = v.get("window") or (float(time[0]), float(time[-1]))
    mask = (time >= float(win[0]) - 1e-12) & (time <= float(win[1]) + 1e-12)
    if not mask.any():
        return None
    eu = spec.unit
    f = units.factor(eu, rec_unit) if eu and rec_unit else 1.0
    ref = spec.options.get("reference")
    if isinstance(ref, (int, float)):
        target = float(ref) * f
    elif ref is not None and signals is not None and ref.text in signals:
        target = float(np.asarray(signals[ref.text])[mask][-1])
    else:
        target = float(y[mask][-1])
    return mask, target, f


def settling_geometry(v, spec, time, y, rec_unit, signals=None):
    """(t0, t1, target, half-band, t_settled) in the recorded unit, or None.

    v: verdict; spec: its ExpectSpec (band, reference); y: the recorded series over `time`."""
    if v.get("metric") != "settling_time" or spec is None:
        return None
    wt = _window_target(v, spec, time, y, rec_unit, signals)
    if wt is None:
        return None
    mask, target, f = wt
    t0, t1 = float(time[mask][0]), float(time[mask][-1])
    if v.get("window"):
        t0, t1 = float(v["window"][0]), float(v["window"][1])
    yw = y[mask]
    band = spec.options.get("band", v.get("band"))
    step = abs(target - float(yw[0])) or max(abs(target), 1e-12)
    if isinstance(band, str) and band.strip().endswith("%"):
        half = float(band.strip()[:-1]) / 100.0 * step      # a fraction of the step
    elif _number(band) is not None:
        half = float(band) * f                               # absolute, in the spec's unit
    else:
        half = 0.02 * step                                   # the metric's default
    # this signal's own settling time (a verdict over several signals keeps the worst one)
    ts = M.settling_time(time[mask], yw, target, band=half)
    ts = ts if math.isfinite(ts) else None
    return t0, t1, target, half, (t0 + ts if ts is not None else None)


def rise_interval(v, spec, time, y, rec_unit, signals=None):
    """(t at 10 %, t at 90 %) of the step towards the target, as the rise-time metric
    measures it, or None."""
    if v.get("metric") != "rise_time" or spec is None:
        return None
    wt = _window_target(v, spec, time, y, rec_unit, signals)
    if wt is None:
        return None
    mask, target, _ = wt
    t, yw = time[mask], y[mask]
    d = target - yw[0]
    if d == 0 or not np.isfinite(yw).all():
        return None
    frac = (yw - yw[0]) / d
    lo, hi = np.nonzero(frac >= 0.1)[0], np.nonzero(frac >= 0.9)[0]
    if not len(lo) or not len(hi):
        return None
    return float(t[lo[0]]), float(t[hi[0]])


def draw_rise(ax, interval, colour, who=""):
    t10, t90 = interval
    ax.axvspan(t10, t90, color=colour, alpha=0.10, lw=0,
               label=wrap(f"{who + ' ' if who else ''}rise 10-90 %: {t90 - t10:.3g} s"))


def draw_band(ax, geom, factor, colour, unit="", who=""):
    """Shade the settling band over the claim's window."""
    t0, t1, target, half, _ = geom
    lo, hi = (target - half) * factor, (target + half) * factor
    u = f" {unit}" if unit else ""
    ax.fill_between([t0, t1], [lo, lo], [hi, hi], color=colour, alpha=0.15, lw=0,
                    label=wrap(f"{who + ' ' if who else ''}settling band +-{half * factor:.3g}{u}"))


def draw_settled(ax, geom, colour, who=""):
    """Mark when the response enters the band for good (or say that it never does)."""
    t0, _, _, _, t_set = geom
    after = f" after {t0:g} s" if t0 else ""
    if t_set is not None:
        ax.axvline(t_set, color=colour, lw=0.9, ls="--",
                   label=wrap(f"{who + ' ' if who else ''}settled in {t_set - t0:.3g} s{after}"))
    else:
        ax.plot([], [], " ", label=wrap(f"{who + ': ' if who else ''}never settles in the band"))


def draw_settling(ax, geom, factor, colour, who="", unit=""):
    """Band and settling time of one run."""
    draw_band(ax, geom, factor, colour, unit, who)
    draw_settled(ax, geom, colour, who)


def same_band(a, b) -> bool:
    """Two runs judged against the same band (same window, target and width)."""
    return all(abs(x - y) <= 1e-9 * max(1.0, abs(x)) for x, y in zip(a[:4], b[:4]))


def paper_seconds(pv):
    """The paper's time as a number: 2.5, or 'about 2.5 s' -> 2.5 (None if it states none)."""
    n = _number(pv)
    if n is not None:
        return n
    m = re.search(r"(\d+(?:\.\d+)?)\s*(?:s|sec|seconds?)\b", str(pv or ""))
    return float(m.group(1)) if m else None


PAPER_STYLES = (":", "-.", (0, (1, 3)), (0, (5, 2, 1, 2, 1, 2)))   # one per marker


def draw_paper_value(ax, v, t0, colour="k", index=0, who=""):
    """The paper's number for a time claim after the window start: a value ("about 3 s") as
    a vertical line, a bound ("less than 4 s", a `below` claim) as the line and the excluded
    side hatched. Each marker of a panel has its own dash pattern, in its run's colour."""
    pv = paper_seconds(v.get("paper_value"))
    if pv is None or v.get("metric") not in _TIME_METRICS:
        return False
    after = f" after {t0:g} s" if t0 else ""
    ls = PAPER_STYLES[index % len(PAPER_STYLES)]
    whose = f" ({who})" if who else ""
    if v.get("comparison") == "below":
        ax.axvline(t0 + pv, color=colour, lw=1.1, ls=ls,
                   label=wrap(f"paper{whose}: under {pv:g} s{after} (a bound)"))
        ax.axvspan(t0 + pv, ax.get_xlim()[1] if ax.get_xlim()[1] > t0 + pv else t0 + 2 * pv,
                   facecolor="none", edgecolor=colour, hatch="//", lw=0, alpha=0.25)
    else:
        ax.axvline(t0 + pv, color=colour, lw=1.1, ls=ls,
                   label=wrap(f"paper{whose}: {pv:g} s{after}"))
    return True


def draw_difference(ax, geom_a, geom_b, colour, who_a, who_b, band="", factor=1.0):
    """A double arrow between two runs' settling times at the target, with their
    difference in the legend (Fig. 11: LQ - LQI)."""
    ta, tb = geom_a[4], geom_b[4]
    if ta is None or tb is None:
        return
    y = geom_a[2] * factor             # the target, in the displayed unit
    ax.annotate("", xy=(tb, y), xytext=(ta, y),
                arrowprops={"arrowstyle": "<->", "color": colour, "lw": 1.2})
    b = f" ({band} band)" if band else ""
    ax.plot([], [], " ", label=wrap(f"settling {who_a} - {who_b}: {ta - tb:.3g} s{b}"))


def claim_note(v, who=""):
    """A short text for a claim that is not about time: what was measured against what."""
    m = v.get("metric")
    if m not in ("max_abs", "steady_state_error", "overshoot"):
        return None
    val = _number(v.get("value"))
    if val is None:
        return None
    u = f" {v['unit']}" if v.get("unit") else ""
    name = {"max_abs": "max |y|", "steady_state_error": "steady-state error",
            "overshoot": "overshoot"}[m]
    thr = v.get("threshold")
    thr = f"{v.get('comparison')} {thr:g}{u}" if isinstance(thr, (int, float)) else ""
    pv = v.get("paper_value")
    paper = f"; paper: {pv}" if pv not in (None, "") else ""
    return f"{who + ': ' if who else ''}{name} {val:.3g}{u} (claim: {thr}{paper})"
