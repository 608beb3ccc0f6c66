"""Signal sources of a scenario: constant, step, pulse, square, ramp, sine, steps, CSV table.

A signal is a function of time returning a vector (width 1 or more); values are in the
signal's own unit (the master multiplies by the conversion factor to the FMU's unit). Each
signal lists its breakpoints (times of discontinuity in value or slope), which the master
treats as time events so that no integration step straddles a jump. Values are
right-continuous; `left(t)` gives the limit from the left, used at the end of the
integration segment that stops at a breakpoint.
"""
from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Signal:
    name: str
    width: int
    unit: str
    breakpoints: list[float] = field(default_factory=list)

    def __call__(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __post_init__(self):
        # sorted once: `left` is called at every evaluation, so a lookup is a bisection
        self.breakpoints = sorted(self.breakpoints)

    # Enumeration item names a piecewise-constant signal was written with, in code order:
    # its values are then the codes 0, 1, ... until the master maps them to the items
    names: list[str] = field(default_factory=list, init=False, repr=False)

    def levels(self) -> np.ndarray | None:
        """Every value the signal takes (rows of width values), or None when it is not
        piecewise constant (then it cannot drive an Integer, Boolean or Enumeration)."""
        return None

    def map_levels(self, values: np.ndarray) -> None:
        """Replace each level by values[int(level)] (item codes -> enumeration values)."""
        raise TypeError(f"signal {self.name!r} has no discrete levels")

    def left(self, t: float) -> np.ndarray:
        """Limit from the left at t (differs from __call__ only at a breakpoint)."""
        return self(t - 1e-12 * max(1.0, abs(t))) if self.is_breakpoint(t) else self(t)

    def is_breakpoint(self, t: float) -> bool:
        bp = self.breakpoints
        i = bisect.bisect_left(bp, t)
        return i < len(bp) and bp[i] == t


class Constant(Signal):
    def __init__(self, name, unit, value):
        v = np.atleast_1d(np.asarray(value, dtype=float))
        super().__init__(name, v.size, unit, [])
        self.v = v

    def __call__(self, t):
        return self.v

    def left(self, t):
        return self.v

    def levels(self):
        return self.v[None, :]

    def map_levels(self, values):
        self.v[:] = values[self.v.astype(int)]


class PiecewiseConstant(Signal):
    """Value values[i] from times[i] on (values[0] before times[0] if `initial` is None)."""

    def __init__(self, name, unit, times, values, initial=None):
        vals = [np.atleast_1d(np.asarray(v, dtype=float)) for v in values]
        width = max(v.size for v in vals)
        vals = [np.broadcast_to(v, (width,)).copy() for v in vals]
        self.times = np.asarray(times, dtype=float)
        self.vals = np.array(vals)
        self.initial = (self.vals[0] if initial is None
                        else np.broadcast_to(np.asarray(initial, float), (width,)).copy())
        super().__init__(name, width, unit, [float(t) for t in times])
        self._t = [float(t) for t in times]
        self._v = [self.initial] + list(self.vals)

    def __call__(self, t):
        return self._v[bisect.bisect_right(self._t, t)]

    def left(self, t):
        return self._v[bisect.bisect_left(self._t, t)]

    def levels(self):
        return np.vstack([self.initial[None, :], self.vals])

    def map_levels(self, values):
        # new arrays (the initial row may be a view of the first value row)
        self._v = [values[v.astype(int)] for v in self._v]
        self.initial, self.vals = self._v[0], np.array(self._v[1:])


class Square(Signal):
    def __init__(self, name, unit, low, high, period, duty=0.5, start=0.0, stop=math.inf,
                 horizon=1e9):
        lo, hi = np.atleast_1d(np.asarray(low, float)), np.atleast_1d(np.asarray(high, float))
        width = max(lo.size, hi.size)
        self.lo, self.hi = np.broadcast_to(lo, (width,)), np.broadcast_to(hi, (width,))
        self.period, self.duty, self.start, self.stop = period, duty, start, stop
        bps = []
        k = 0
        end = min(stop, horizon)
        while start + k * period <= end and k < 1_000_000:
            for tb in (start + k * period, start + (k + duty) * period):
                if tb <= end:
                    bps.append(tb)
            k += 1
        if math.isfinite(stop) and stop <= horizon:
            bps.append(stop)
        super().__init__(name, width, unit, sorted(set(bps)))

    def __call__(self, t):
        if t < self.start or t >= self.stop:
            return self.lo
        ph = (t - self.start) / self.period
        return self.hi if ph - math.floor(ph) < self.duty else self.lo

    def levels(self):
        return np.vstack([self.lo, self.hi])

    def map_levels(self, values):
        self.lo = values[self.lo.astype(int)]
        self.hi = values[self.hi.astype(int)]


class Ramp(Signal):
    """From `from` (before `start`) linearly to `to` at `stop`, held after."""

    def __init__(self, name, unit, start, stop, v0, v1):
        a, b = np.atleast_1d(np.asarray(v0, float)), np.atleast_1d(np.asarray(v1, float))
        width = max(a.size, b.size)
        self.a, self.b = np.broadcast_to(a, (width,)), np.broadcast_to(b, (width,))
        self.t0, self.t1 = start, stop
        super().__init__(name, width, unit, [start, stop])

    def __call__(self, t):
        if t <= self.t0:
            return self.a
        if t >= self.t1:
            return self.b
        return self.a + (self.b - self.a) * (t - self.t0) / (self.t1 - self.t0)

    def left(self, t):
        return self(t)


class Sine(Signal):
    def __init__(self, name, unit, amplitude, frequency, phase=0.0, offset=0.0, start=0.0):
        self.A = np.atleast_1d(np.asarray(amplitude, float))
        self.f, self.ph, self.off, self.start = frequency, phase, offset, start
        super().__init__(name, self.A.size, unit, [start] if start > 0 else [])

    def __call__(self, t):
        if t < self.start:
            return self.off + self.A * math.sin(self.ph)
        return self.off + self.A * math.sin(2 * math.pi * self.f * (t - self.start) + self.ph)

    def left(self, t):
        return self(t)


class Table(Signal):
    """Piecewise-linear (or held, `interpolation: hold`) through (time, value) rows."""

    def __init__(self, name, unit, times, values, hold=False):
        self.t = np.asarray(times, float)
        self.v = np.asarray(values, float).reshape(len(times), -1)
        self.hold = hold
        bps = [float(x) for x in self.t]
        super().__init__(name, self.v.shape[1], unit, bps)

    def __call__(self, t):
        if self.hold:
            i = max(int(np.searchsorted(self.t, t, side="right")) - 1, 0)
            return self.v[i]
        return np.array([np.interp(t, self.t, self.v[:, j]) for j in range(self.v.shape[1])])

    def left(self, t):
        if self.hold:
            i = max(int(np.searchsorted(self.t, t, side="left")) - 1, 0)
            return self.v[i]
        return self(t)

    def levels(self):
        return self.v if self.hold else None


def read_csv_table(path: Path, column=None):
    """(times, values, columns) from a CSV with a header; the first column is time in s."""
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    header, data = rows[0], rows[1:]
    header = [h.strip() for h in header]
    arr = np.array([[float(c) for c in r] for r in data], dtype=float)
    return header, arr
