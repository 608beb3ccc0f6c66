"""Step-response and size metrics of sampled signals (numpy arrays over time).

Conventions (control textbook): for a response y from y0 = y(t_start) towards a target r,
the step size is d = r - y0; rise time is from 10 % to 90 % of d; overshoot is the largest
excursion beyond r in the direction of d, in % of |d|; settling time is measured from the
window start until y stays within the band (default 2 % of |d|) of r; steady-state error
is |r - mean(y over the last 5 % of the window)|; reach time is from the window start to the
first sample at or beyond r. A signal that never settles has an
infinite settling time, and so has one that enters the band only within the last 10 %
of the window (TAIL: too late to tell it stays); NaN samples (a diverged run) make every metric infinite/NaN.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Known(NamedTuple):
    """What a caller measuring several metrics on one signal y has computed already, as
    these functions would (cosim.analysis.whole_run): whether y is finite, |y|, max |y| and
    _tail(t)."""
    finite: bool
    abs: np.ndarray
    abs_max: float
    tail: int


def _finite(y):
    return bool(np.isfinite(y).all())


def settling_time(t, y, target, band=None, rel_band=0.02, known: Known | None = None):
    if not (_finite(y) if known is None else known.finite):
        return math.inf
    d = abs(target - y[0])
    tol = band if band is not None else rel_band * (d if d > 0 else max(abs(target), 1e-12))
    dev = known.abs if known is not None and target == 0 else np.abs(y - target)  # |y - 0| = |y|
    outside = (dev > tol).nonzero()[0]
    if not len(outside):
        return 0.0
    last = int(outside[-1])
    # settled means staying in the band over at least the window's tail (TAIL), not just
    # entering it at the last samples
    if last == len(y) - 1 or last + 1 > (_tail(t) if known is None else known.tail):
        return math.inf
    return float(t[last + 1] - t[0])


def overshoot(t, y, target):
    if not _finite(y):
        return math.inf
    d = target - y[0]
    if d == 0:
        return 0.0
    beyond = (y - target) * np.sign(d)
    return float(max(0.0, beyond.max()) / abs(d) * 100.0)


def rise_time(t, y, target, lo=0.1, hi=0.9):
    if not _finite(y):
        return math.inf
    d = target - y[0]
    if d == 0:
        return 0.0
    frac = (y - y[0]) / d
    i_lo = np.nonzero(frac >= lo)[0]
    i_hi = np.nonzero(frac >= hi)[0]
    if not len(i_lo) or not len(i_hi):
        return math.inf
    return float(t[i_hi[0]] - t[i_lo[0]])


def reach_time(t, y, target):
    """Time from the window start until y first reaches the target (the step's full size)."""
    if not _finite(y):
        return math.inf
    d = target - y[0]
    if d == 0:
        return 0.0
    hit = np.nonzero((y - y[0]) / d >= 1.0)[0]
    return float(t[hit[0]] - t[0]) if len(hit) else math.inf


def correlation(ya, yb):
    """Pearson correlation of two signals over the window: -1 when they move as mirror
    images (symmetrically, in opposite directions), +1 when in step; NaN if one is constant."""
    if not (_finite(ya) and _finite(yb)) or np.std(ya) == 0 or np.std(yb) == 0:
        return math.nan
    return float(np.corrcoef(ya, yb)[0, 1])


def steady_state_error(t, y, target, tail=0.05):
    if not _finite(y):
        return math.inf
    n = max(1, int(round(len(y) * tail)))
    return float(abs(target - np.mean(y[-n:])))


def iae(t, y, target=0.0):
    if not _finite(y):
        return math.inf
    return float(np.trapezoid(np.abs(y - target), t))


def ise(t, y, target=0.0):
    if not _finite(y):
        return math.inf
    return float(np.trapezoid((y - target) ** 2, t))


def max_abs(t, y):
    return float(np.max(np.abs(y))) if _finite(y) else math.inf


def peak_to_peak(t, y):
    """max(y) - min(y) over the window: how far a signal swings, whatever its offset (a height
    that sways about a non-zero level)."""
    return float(np.max(y) - np.min(y)) if _finite(y) else math.inf


def mean_abs(t, y):
    return float(np.mean(np.abs(y))) if _finite(y) else math.inf


def final_value(t, y):
    return float(y[-1])


TAIL = 0.10   # the share of a window that "at the end" means: judged over it, not one sample


def _tail(t, share=TAIL):
    """Index where the last `share` of the window begins (at least the last sample)."""
    return min(len(t) - 1, int(np.searchsorted(t, t[-1] - share * (t[-1] - t[0]), "left")))


def balanced(t, ys, limit, tol, known: list | None = None):
    """Stayed upright: every angle within `limit` throughout and within `tol` over the last
    TAIL of the window (a swing that happens to pass 0 at the last sample is not balanced).
    known: a Known (or None) per signal."""
    tail = None
    for j, y in enumerate(ys):
        k = known[j] if known else None
        if not (_finite(y) if k is None else k.finite):
            return False
        a = np.abs(y) if k is None else k.abs
        if (a.max() if k is None else k.abs_max) > limit:
            return False
        if tail is None:
            tail = _tail(t) if k is None else k.tail
        if a[tail:].max() > tol:
            return False
    return True


def sign_changes(t, y, target=0.0):
    """How often y - target changes sign over the window (samples at the target skipped):
    a link that turns back and forth, an oscillation."""
    if not _finite(y):
        return math.nan
    s = np.sign(y - target)
    s = s[s != 0]
    return float(np.count_nonzero(s[1:] != s[:-1]))
