"""One run's float signals over its whole time base, measured once for all of its metrics.

A sweep point judges several expectations and the summary metrics (max |y|, IAE, ISE) on
the same recorded signals; each used to copy its signals and compute |y| and finiteness
itself, at some microseconds a numpy call. WholeRun stacks the float signals once into
contiguous rows: a row holds the same numbers, in the same layout, as the copy y[mask] of a
window covering the whole run, so every metric computed on it is the same. |y|, y * y,
finiteness, max |y| and the start of the run's last 10 % are computed once, on all rows.
"""
from __future__ import annotations

import numpy as np

from . import metrics as M


class WholeRun:
    def __init__(self, res):
        t = self.time = res.time
        self.labels = [lab for lab, y in res.signals.items()
                       if len(t) > 1 and getattr(y, "dtype", None) == np.float64 and
                       len(y) == len(t)]
        self.at = {lab: i for i, lab in enumerate(self.labels)}
        self._signals = res.signals
        # the whole-run rows stand for y[mask] only on a contiguous time base (t is then
        # res.time itself, as the mask's copy of it would be)
        self.usable = bool(self.labels) and bool(t.flags.c_contiguous)
        n = len(self.labels)
        if not n:
            return
        Y = self.rows = np.array([res.signals[lab] for lab in self.labels], dtype=np.float64)
        with np.errstate(all="ignore"):     # rows that are not finite are not measured
            self.finite = np.isfinite(Y).all(axis=1).tolist()
            self.abs_and_squares = AS = np.empty((2 * n, Y.shape[1]))  # |y| rows, y*y rows
            np.abs(Y, out=AS[:n])
            np.multiply(Y, Y, out=AS[n:])
            self.abs_max = AS[:n].max(axis=1).tolist()
        self._tail = None

    def row(self, label):
        i = self.at.get(label)
        return self._signals[label] if i is None else self.rows[i]

    def has(self, labels) -> bool:
        return all(lab in self.at for lab in labels)

    def known(self, label) -> M.Known:
        """What the metric functions would compute first on this row (and on the time base)."""
        if self._tail is None:
            self._tail = M._tail(self.time)
        i = self.at[label]
        return M.Known(self.finite[i], self.abs_and_squares[i], self.abs_max[i], self._tail)
