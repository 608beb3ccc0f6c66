"""Claims drawn on a panel: the settling band and time of a settling claim, the paper's value,
and a one-line note for a size claim (max |y|), so a figure shows what the verdict measured.

Inputs are a verdict dict (cosim.analysis.expect) and, when known, the expectation's spec
(cosim.scenario.schema.ExpectSpec) for the band and the reference, which verdicts do not carry.
"""
from __future__ import annotations

import math

import numpy as np

from ..scenario import units
from .figstyle import wrap

_TIME_METRICS = ("settling_time", "rise_time")


def _number(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) \
        and math.isfinite(float(x)) else None


def settling_geometry(v, spec, time, y, rec_unit, signals=None):
    """(t0, t1, target, half-band, t_settled) in the recorded unit, or None.

    v: verdict; spec: its ExpectSpec (band, reference); y: the recorded series over `time`."""
    if v.get("metric") != "settling_time" or spec is None:
        return None
    win = v.get("window") or (float(time[0]), float(time[-1]))
    t0, t1 = float(win[0]), float(win[1])
    mask = (time >= t0 - 1e-12) & (time <= t1 + 1e-12)
    if not mask.any():
        return None
    yw = y[mask]
    eu = spec.unit
    f = units.factor(eu, rec_unit) if eu and rec_unit else 1.0
    ref = spec.options.get("reference")
    if isinstance(ref, (int, float)):
        target = float(ref) * f
    elif ref is not None and signals is not None and ref.text in signals:
        target = float(np.asarray(signals[ref.text])[mask][-1])
    else:
        target = float(yw[-1])
    band = spec.options.get("band", v.get("band"))
    step = abs(target - float(yw[0])) or max(abs(target), 1e-12)
    if isinstance(band, str) and band.strip().endswith("%"):
        half = float(band.strip()[:-1]) / 100.0 * step      # a fraction of the step
    elif _number(band) is not None:
        half = float(band) * f                               # absolute, in the spec's unit
    else:
        half = 0.02 * step                                   # the metric's default
    ts = _number(v.get("value"))
    return t0, t1, target, half, (t0 + ts if ts is not None else None)


def draw_settling(ax, geom, factor, colour, who=""):
    """Shade the band over the window, mark when the response stays inside it."""
    t0, t1, target, half, t_set = geom
    lo, hi = (target - half) * factor, (target + half) * factor
    ax.fill_between([t0, t1], [lo, lo], [hi, hi], color=colour, alpha=0.13, lw=0,
                    label=wrap(f"{who + ' ' if who else ''}settling band +-{half * factor:.3g}"))
    if t_set is not None:
        ax.axvline(t_set, color=colour, lw=0.9, ls="--",
                   label=wrap(f"{who + ' ' if who else ''}settled {t_set - t0:.3g} s after "
                              f"{t0:g} s"))
    else:
        ax.text(0.99, 0.04, wrap(f"{who + ': ' if who else ''}never settles in the band"),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color=colour)


def draw_paper_value(ax, v, t0):
    """The paper's number for a time claim, as a vertical line after the window start."""
    pv = _number(v.get("paper_value"))
    if pv is None or v.get("metric") not in _TIME_METRICS:
        return False
    ax.axvline(t0 + pv, color="k", lw=1.0, ls=":", label=wrap(f"paper: {pv:g} s after {t0:g} s"))
    return True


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
