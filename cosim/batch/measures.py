"""Named measures of one run, computed where the run happened (for costs and tables).

A measure is {metric, signals, window, scale, ...} over recorded labels (`plant.x[2]`),
in the FMU's units:

    sum_sq     scale * sum over samples in the window of y^2, summed over the signals
               (seed 000's F = 1000 (sum e_y^2 + sum e_theta^2 + sum e_phi^2) on a 10 ms grid)
    ise, iae   scale * integral of y^2 / |y| (trapezoid), summed over the signals
    max_abs    largest |y| in the window over the signals
    final_abs  largest |y| at the window's last sample over the signals
    itae       scale * integral of t |y| (trapezoid, t from the run's start), summed
    final      scale * y at the window's last sample, summed over the signals

`reference` (optional): subtracted from each signal first, y = signal - reference: a
number in the signal's unit, a recorded label (converted to the signal's unit), or a list
of them, one per signal. Every metric here but max_abs/final_abs at ties has a gradient
(cosim.master.gradient, Session.gradient).

A run that diverged (NaN samples) gives NaN, which a cost treats as failed.
"""
from __future__ import annotations

import math

import numpy as np

METRICS = ("sum_sq", "ise", "iae", "max_abs", "final_abs", "itae", "final")
KEYS = ("metric", "signals", "window", "scale", "reference")


class MeasureError(ValueError):
    pass


def check(name: str, spec: dict) -> dict:
    """A measure spec with defaults filled; MeasureError names the field that is wrong."""
    if not isinstance(spec, dict):
        raise MeasureError(f"measure {name!r} must be a mapping {{metric, signals, window}}")
    for k in spec:
        if k not in KEYS:
            raise MeasureError(f"measure {name!r}: unknown key {k!r} (valid: {', '.join(KEYS)})")
    m = spec.get("metric")
    if m not in METRICS:
        raise MeasureError(f"measure {name!r}: metric {m!r} unknown (valid: {', '.join(METRICS)})")
    sig = spec.get("signals")
    if isinstance(sig, str):
        sig = [sig]
    if not isinstance(sig, list) or not sig or not all(isinstance(s, str) for s in sig):
        raise MeasureError(f"measure {name!r}: signals must be a list of recorded names, "
                           "e.g. [\"plant.x[2]\"]")
    w = spec.get("window")
    if w is not None and (not isinstance(w, list) or len(w) != 2 or w[1] <= w[0]):
        raise MeasureError(f"measure {name!r}: window must be [t_start, t_end] with start < end")
    scale = spec.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)):
        raise MeasureError(f"measure {name!r}: scale must be a number")
    out = {"metric": m, "signals": list(sig), "window": None if w is None else
           (float(w[0]), float(w[1])), "scale": float(scale)}
    if "reference" in spec:
        ref = spec["reference"]
        refs = ref if isinstance(ref, list) else [ref] * len(sig)
        if len(refs) != len(sig) or not all(
                isinstance(r, (int, float, str)) and not isinstance(r, bool) for r in refs):
            raise MeasureError(f"measure {name!r}: reference must be a number, a recorded "
                               "name or a list of them, one per signal")
        out["reference"] = refs
    return out


def evaluate(spec: dict, res) -> float:
    """The measure's value on a Result."""
    t = res.time
    mask = np.ones(len(t), bool)
    if spec["window"]:
        a, b = spec["window"]
        mask = (t >= a - 1e-9) & (t <= b + 1e-9)
    ys = []
    refs = spec.get("reference") or [None] * len(spec["signals"])
    for lab, ref in zip(spec["signals"], refs):
        if lab not in res.signals:
            raise MeasureError(f"measure signal {lab!r} is not recorded (recorded: "
                               + ", ".join(sorted(res.signals)) + ")")
        y = np.asarray(res.signals[lab], float)[mask]
        if isinstance(ref, str):
            if ref not in res.signals:
                raise MeasureError(f"measure reference {ref!r} is not recorded")
            from ..scenario import units
            f = units.factor(res.units.get(ref) or None, res.units.get(lab) or None)
            y = y - f * np.asarray(res.signals[ref], float)[mask]
        elif ref is not None:
            y = y - float(ref)
        ys.append(y)
    tt = t[mask]
    if not len(tt) or any(not np.all(np.isfinite(y)) for y in ys):
        return math.nan
    m, k = spec["metric"], spec["scale"]
    if m == "sum_sq":
        return k * float(sum(np.sum(y * y) for y in ys))
    if m == "ise":
        return k * float(sum(np.trapezoid(y * y, tt) for y in ys))
    if m == "iae":
        return k * float(sum(np.trapezoid(np.abs(y), tt) for y in ys))
    if m == "itae":
        return k * float(sum(np.trapezoid(tt * np.abs(y), tt) for y in ys))
    if m == "final":
        return k * float(sum(y[-1] for y in ys))
    if m == "max_abs":
        return k * float(max(np.max(np.abs(y)) for y in ys))
    return k * float(max(abs(y[-1]) for y in ys))          # final_abs
