"""The one registry of signal kinds: what each `signals:` kind of a scenario file takes, how it
is read, which of its settings a sweep may set, whether its values are discrete and how the
compiled kernel evaluates it.

A YAML kind (`step`, `pulse`, `table`, ...) is read into one of the Signal classes of
cosim.scenario.signals; several kinds make the same class (constant, step, pulse and steps
are all piecewise constant). What the master needs to know of a signal is a property of its
class (FORMS): whether it is discrete (piecewise constant: it may drive an Integer, Boolean or
Enumeration input, or a model-exchange FMU's discrete input) and its kernel encoding, one of
KERNEL_CODES, the `enum { S_PWC = 1, ... }` of cosim/master/kernel.c (a test reads the C
source and compares). A new kind is its class in signals.py, an entry here and, for the
compiled kernel, a case in kernel.c.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import signals as sig
from .errors import did_you_mean

MAX_BREAKPOINTS = 1e6   # discontinuities of one signal within a run (each a time event)

# kernel.c: enum { S_PWC = 1, S_HOLD, S_LINEAR, S_SQUARE, S_RAMP, S_SINE }
KERNEL_CODES = {"S_PWC": 1, "S_HOLD": 2, "S_LINEAR": 3, "S_SQUARE": 4, "S_RAMP": 5, "S_SINE": 6}


class Reading:
    """What a kind's parser is given: the checker, the signal's name, unit and arguments with
    their lines, and helpers that read a setting with the message naming it."""

    def __init__(self, c, name, kind, args, line, unit, base, stop):
        self.c, self.name, self.kind, self.args, self.line = c, name, kind, args, line
        self.unit, self.base, self.stop = unit, base, stop
        self.what = f"signal {name!r} ({kind})"
        self.names: list[str] = []      # enumeration item names the levels were written with
        self._numeric: list[bool] = []  # whether each level given so far was a number

    def at(self, k):
        return self.args.line_of(k)

    def levels(self, v, line, w):
        out = self.c.levels(v, line, w, self.names)
        self._numeric.extend(not isinstance(x, str) for x in (v if isinstance(v, list) else [v]))
        if self.names and any(self._numeric):
            self.c.fail(line, f"{w}: an enumeration signal takes item names only, for every "
                        "level (no numbers, no defaults)")
        return out

    def num(self, k, default=None, **kw):
        if k not in self.args:
            return default
        return self.c.number(self.args[k], self.at(k), f"{self.what} {k}", **kw)

    def nums(self, k, default):
        return self.c.numbers(self.args[k], self.at(k), f"{self.what} {k}") \
            if k in self.args else default

    def lev(self, k, default):
        """A level of a piecewise-constant kind (item names allowed)."""
        if k in self.args:
            return self.levels(self.args[k], self.at(k), f"{self.what} {k}")
        self._numeric.append(True)
        if self.names:
            self.c.fail(self.line, f"{self.what}: an enumeration signal takes item names only, "
                        f"for every level: give {k!r}")
        return default

    def same_width(self, vals):
        widths = {len(v) for v in vals if isinstance(v, list)}
        if len(widths) > 1:
            self.c.fail(self.line, f"{self.what}: vector values have different lengths "
                        f"{sorted(widths)}")

    def after_start(self):
        t0, t1 = self.num("start", nonneg=True), self.num("stop", nonneg=True)
        if t1 <= t0:
            self.c.fail(self.at("stop"), f"{self.what}: stop ({t1:g}) must be after start "
                        f"({t0:g})")
        return t0, t1


@dataclass(frozen=True)
class Kind:
    name: str
    parse: Callable[[Reading], sig.Signal]
    args: tuple = ()            # the settings of its mapping (None: a value or a list, no mapping)
    required: tuple = ()
    sweep: tuple = ()           # the settings a sweep may set to a number
    seconds: tuple = ()         # of those, the time ones (s, Hz, rad, a fraction): no unit factor
    makes: tuple = ()           # the Signal classes it reads into


def _constant(r):
    return sig.Constant(r.name, r.unit, r.levels(r.args, r.line, r.what))


def _steps(r):
    # [[t, value], ...]: value from t on (piecewise constant), e.g. a multi-step reference
    c, args = r.c, r.args
    if not isinstance(args, list) or not args:
        c.fail(r.line, f"{r.what} must be a list of [time, value] pairs")
    ts, vs = [], []
    for i, pair in enumerate(args):
        pl = args.line_of(i)
        if not isinstance(pair, list) or len(pair) != 2:
            c.fail(pl, f"{r.what}: entry {i + 1} must be [time, value]")
        ts.append(c.number(pair[0], pl, f"{r.what} time", nonneg=True))
        vs.append(r.levels(pair[1], pl, f"{r.what} value"))
        if i and ts[-1] <= ts[-2]:
            c.fail(pl, f"{r.what}: times must increase ({ts[-1]:g} after {ts[-2]:g})")
    r.same_width(vs)
    return sig.PiecewiseConstant(r.name, r.unit, ts, vs)


def _step(r):
    return sig.PiecewiseConstant(r.name, r.unit, [r.num("at", nonneg=True)], [r.lev("after", 1.0)],
                                 initial=r.lev("before", 0.0))


def _pulse(r):
    t0, t1 = r.after_start()
    lo, hi = r.lev("low", 0.0), r.lev("high", 1.0)
    r.same_width([lo, hi])
    return sig.PiecewiseConstant(r.name, r.unit, [t0, t1], [hi, lo], initial=lo)


def _square(r):
    duty = r.num("duty", 0.5)
    if not 0 < duty < 1:
        r.c.fail(r.at("duty"), f"{r.what}: duty must be in (0, 1), got {duty:g}")
    period, t0, t1 = r.num("period", positive=True), r.num("start", 0.0, nonneg=True), \
        r.num("stop", math.inf)
    # every edge is a time event of the run: bound their number before listing them
    edges = 2 * max(0.0, min(t1, r.stop) - t0) / period
    if edges > MAX_BREAKPOINTS:
        r.c.fail(r.at("period"), f"{r.what}: period {period:g} s gives {edges:.3g} edges before "
                 f"stop_time (at most {MAX_BREAKPOINTS:g}); use a longer period")
    return sig.Square(r.name, r.unit, r.lev("low", 0.0), r.lev("high", 1.0), period, duty, t0,
                      t1, horizon=r.stop)


def _ramp(r):
    t0, t1 = r.after_start()
    return sig.Ramp(r.name, r.unit, t0, t1, r.nums("from", 0.0), r.nums("to", 1.0))


def _sine(r):
    return sig.Sine(r.name, r.unit, r.nums("amplitude", 1.0), r.num("frequency", positive=True),
                    r.num("phase", 0.0), r.num("offset", 0.0), r.num("start", 0.0, nonneg=True))


def _table(r):
    c, args, what, ln = r.c, r.args, r.what, r.line
    A = r.at
    hold = args.get("interpolation", "linear")
    if hold not in ("linear", "hold"):
        c.fail(A("interpolation"), f"{what}: interpolation must be linear or hold, got {hold!r}")
    if ("file" in args) == ("points" in args):
        c.fail(ln, f"{what} needs either file: <csv> or points: [[t, v], ...]")
    if "points" in args:
        pts = args["points"]
        if not isinstance(pts, list) or len(pts) < 2:
            c.fail(A("points"), f"{what}: points must be a list of at least two [t, v] rows")
        ts, vs = [], []
        for i, row in enumerate(pts):
            if not isinstance(row, list) or len(row) < 2:
                c.fail(pts.line_of(i), f"{what}: row {i + 1} must be [time, value, ...]")
            vals = [c.number(x, pts.line_of(i), f"{what} row {i + 1}") for x in row]
            ts.append(vals[0])
            vs.append(vals[1:])
    else:
        f = Path(c.string(args["file"], A("file"), f"{what} file"))
        if not f.is_absolute() and r.base is not None and (r.base / f).exists():
            f = r.base / f
        if not f.is_file():
            c.fail(A("file"), f"{what}: CSV file {str(f)!r} not found")
        try:
            header, arr = sig.read_csv_table(f)
        except (ValueError, IndexError) as e:
            c.fail(A("file"), f"{what}: cannot read {f} as a CSV table with a header and "
                   f"numeric rows ({e})")
        col = args.get("column")
        if col is None:
            cols = list(range(1, arr.shape[1]))
        else:
            if col not in header[1:]:
                c.fail(A("column"), f"{what}: no column {col!r} in {f}"
                       + did_you_mean(col, header[1:]))
            cols = [header.index(col)]
        if arr.shape[0] < 2 or not cols:
            c.fail(A("file"), f"{what}: {f} needs a time column, a value column and two rows")
        ts, vs = list(arr[:, 0]), arr[:, cols]
    if not all(math.isfinite(float(x)) for row in [ts, *vs] for x in np.ravel(row)):
        c.fail(A("file") if "file" in args else ln, f"{what}: times and values must be finite "
               "(no NaN or inf)")
    for i in range(1, len(ts)):
        if ts[i] <= ts[i - 1]:
            c.fail(ln, f"{what}: times must increase (row {i + 1}: {ts[i]:g} after {ts[i-1]:g})")
    return sig.Table(r.name, r.unit, ts, vs, hold=hold == "hold")


_PWC = (sig.PiecewiseConstant,)
KINDS = {k.name: k for k in (
    Kind("constant", _constant, args=None, sweep=("value",), makes=(sig.Constant,)),
    Kind("step", _step, ("at", "before", "after"), ("at",), sweep=("at", "before", "after"),
         seconds=("at",), makes=_PWC),
    Kind("pulse", _pulse, ("low", "high", "start", "stop"), ("start", "stop"),
         sweep=("low", "high", "start", "stop"), seconds=("start", "stop"), makes=_PWC),
    Kind("square", _square, ("low", "high", "period", "duty", "start", "stop"), ("period",),
         sweep=("low", "high", "period", "duty", "start", "stop"),
         seconds=("period", "duty", "start", "stop"), makes=(sig.Square,)),
    Kind("ramp", _ramp, ("start", "stop", "from", "to"), ("start", "stop"),
         sweep=("start", "stop", "from", "to"), seconds=("start", "stop"), makes=(sig.Ramp,)),
    Kind("sine", _sine, ("amplitude", "frequency", "phase", "offset", "start"), ("amplitude",
         "frequency"), sweep=("amplitude", "frequency", "phase", "offset", "start"),
         seconds=("frequency", "phase", "start"), makes=(sig.Sine,)),
    Kind("steps", _steps, args=None, makes=_PWC),
    Kind("table", _table, ("file", "column", "interpolation", "points"), makes=(sig.Table,)),
)}


def read(c, name, kind, args, line, unit, base, stop) -> sig.Signal:
    """The signal `name` of kind `kind` read from its YAML arguments (ScenarioError, with the
    file and line, for a mistake)."""
    k = KINDS[kind]
    r = Reading(c, name, kind, args, line, unit, base, stop)
    if k.args is not None:
        r.args = c.mapping(args, line, r.what)
        c.keys(r.args, k.args, r.what, required=k.required)
    s = k.parse(r)
    if r.names:
        s.names = r.names
    return s


# --- what the master needs of each Signal class ------------------------------------------------

def _rows(s, width):
    return np.array([np.broadcast_to(v, (width,)) for v in s._v])


def _table_code(s):
    if not np.all(np.diff(s.t) > 0):
        raise ValueError("table times not increasing")
    return ("S_HOLD" if s.hold else "S_LINEAR"), {"n": len(s.t), "t": s.t, "v": s.v}


def _sine_code(s):
    if np.ndim(s.off) or np.ndim(s.ph):
        raise ValueError("vector sine offset/phase")
    return "S_SINE", {"a": np.broadcast_to(s.A, (s.width,)), "p": [s.f, s.ph, s.off, s.start]}


def _square_code(s):
    bp = sorted(s.breakpoints)
    return "S_SQUARE", {"a": s.lo, "b": s.hi, "p": [s.period, s.duty, s.start, s.stop],
                        "bp": bp or [0.0], "nbp": len(bp)}


@dataclass(frozen=True)
class Form:
    """How the master uses a Signal class: `discrete(s)` (piecewise constant) and
    `kernel(s)` -> (a KERNEL_CODES name, the KSig fields: n, t, v, a, b, p, bp, nbp); the
    encoding raises ValueError for a signal the kernel cannot evaluate."""
    discrete: Callable[[sig.Signal], bool]
    kernel: Callable[[sig.Signal], tuple[str, dict]]


FORMS = {
    sig.Constant: Form(lambda s: True, lambda s: ("S_PWC", {"n": 0, "t": [0.0], "v": s.v})),
    sig.PiecewiseConstant: Form(lambda s: True, lambda s: (
        "S_PWC", {"n": len(s._t), "t": s._t, "v": _rows(s, s.width)})),
    sig.Square: Form(lambda s: True, _square_code),
    sig.Table: Form(lambda s: bool(s.hold), _table_code),
    sig.Ramp: Form(lambda s: False, lambda s: ("S_RAMP", {"a": s.a, "b": s.b,
                                                          "p": [s.t0, s.t1]})),
    sig.Sine: Form(lambda s: False, _sine_code),
}


def discrete(s) -> bool:
    """Whether the signal is piecewise constant (a subclass as its registered base; False
    for a class not registered)."""
    form = next((FORMS[c] for c in type(s).__mro__ if c in FORMS), None)
    return bool(form and form.discrete(s))


def kernel_encoding(s):
    """(kernel code, KSig fields) of the signal; None for a class the kernel does not
    evaluate (a subclass too: it may evaluate otherwise); ValueError (why) for a signal of a
    known class that the kernel cannot evaluate."""
    form = FORMS.get(type(s))
    if form is None:
        return None
    code, fields = form.kernel(s)
    return KERNEL_CODES[code], fields
