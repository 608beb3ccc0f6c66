"""Sweep axes: what varies, over which values, and the points they span.

An axis names a target (`plant.m3`, `ctrl.Ke`, `cart_ref.high`) and its values:

    0:1.2:25            25 points from 0 to 1.2, both ends included
    0.1,0.15,0.2        a list
    normal(0.43,0.05)   Monte Carlo: drawn `samples` times with the sweep's seed
    uniform(0.3,0.6)

optionally followed by a unit (`"0:10:5 deg"`), converted as scenario files convert units.
Grid axes span their Cartesian product (the first axis varies slowest); Monte Carlo axes
are drawn together, `samples` draws per grid point, from one seeded generator, so a sweep
is the same points on every machine.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..scenario import units
from ..scenario.varnames import NameSyntaxError, split_assignment, split_name

_RANGE = re.compile(r"^\s*([^:]+):([^:]+):([^:]+)\s*$")
_DIST = re.compile(r"^\s*(normal|uniform)\s*\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$")
DISTRIBUTIONS = ("normal", "uniform")


class AxisError(ValueError):
    """A malformed axis; the message says what would be valid (the caller adds file:line)."""


@dataclass(frozen=True)
class Axis:
    target: str                     # comp.var or signal.setting
    values: tuple | None            # grid values (None for a Monte Carlo axis)
    dist: tuple | None = None       # ("normal", mu, sigma) | ("uniform", lo, hi)
    unit: str | None = None         # the unit the values are written in

    @property
    def random(self) -> bool:
        return self.dist is not None


def clip(text, n: int = 40) -> str:
    """A user's value as a message shows it: at most `n` characters (a 100 000-digit
    number is not echoed back whole)."""
    text = str(text).strip()
    return text if len(text) <= n else f"{text[:n - 3]}... ({len(text)} characters)"


def _num(text: str, what: str) -> float:
    try:
        v = float(text)
    except (ValueError, OverflowError):
        raise AxisError(f"{what} {clip(text)!r} is not a number") from None
    if not math.isfinite(v):
        raise AxisError(f"{what} must be finite, got {clip(text)}")
    return v


def parse_values(target: str, text, unit: str | None = None) -> Axis:
    """An axis from its target and value text (or a YAML list of numbers)."""
    try:
        # any FMI variable name after the component's (cosim/scenario/varnames.py)
        if split_name(target)[1] is None:
            raise NameSyntaxError("no dot")
    except NameSyntaxError:
        raise AxisError(f"axis {clip(target)!r} must name comp.var (a start value or parameter, "
                        "e.g. plant.m3 or crane.p_Crane.e[1]) or signal.setting (e.g. "
                        "cart_ref.high)") from None
    target = target.strip()
    if unit is not None and not isinstance(unit, str):
        raise AxisError(f"{target}: unit must be a unit name such as deg or kg, got "
                        f"{clip(unit)}")
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        text = [text]
    if isinstance(text, list):
        if not text:
            raise AxisError(f"{target}: the list of values is empty")
        vals = tuple(_num(str(v), f"{target}: value") if not isinstance(v, bool) else
                     _raise(f"{target}: value {v!r} is not a number") for v in text)
        return Axis(target, vals, None, _unit(target, unit))
    if not isinstance(text, str) or not text.strip():
        raise AxisError(f"{target}: give values as lo:hi:n, a,b,c, normal(mu,sigma) or "
                        "uniform(lo,hi)")
    body = text.strip()
    parts = body.rsplit(None, 1)
    if len(parts) == 2 and not _looks_numeric_tail(parts[1]):
        if unit is not None:
            raise AxisError(f"{target}: unit given twice ({clip(parts[1])!r} and {unit!r})")
        body, unit = parts
    unit = _unit(target, unit)
    m = _DIST.match(body)
    if m:
        a, b = _num(m.group(2), f"{target}: {m.group(1)}"), _num(m.group(3), f"{target}: {m.group(1)}")
        if m.group(1) == "normal" and b < 0:
            raise AxisError(f"{target}: normal(mu, sigma) needs sigma >= 0, got {b:g}")
        if m.group(1) == "uniform" and b < a:
            raise AxisError(f"{target}: uniform(lo, hi) needs lo <= hi, got ({a:g}, {b:g})")
        return Axis(target, None, (m.group(1), a, b), unit)
    m = _RANGE.match(body)
    if m:
        lo, hi = _num(m.group(1), f"{target}: lo"), _num(m.group(2), f"{target}: hi")
        n = _num(m.group(3), f"{target}: n")
        if n != int(n) or n < 1:
            raise AxisError(f"{target}: lo:hi:n needs a whole number of points n >= 1, got "
                            f"{clip(m.group(3))}")
        n = int(n)
        if n == 1 and lo != hi:
            raise AxisError(f"{target}: one point cannot span {lo:g}..{hi:g}; use n >= 2 or lo:lo:1")
        if n > 100000:
            raise AxisError(f"{target}: {n} points on one axis is too many (at most 100000)")
        with np.errstate(all="ignore"):
            vals = tuple(float(v) for v in np.linspace(lo, hi, n))
        if not all(map(math.isfinite, vals)):     # hi - lo beyond the largest double
            raise AxisError(f"{target}: {lo:g}:{hi:g}:{n} spans more than the largest number "
                            "(about 1.8e308)")
        return Axis(target, vals, None, unit)
    if "(" in body:
        raise AxisError(f"{target}: unknown distribution in {clip(body)!r}; known: "
                        + ", ".join(f"{d}(a,b)" for d in DISTRIBUTIONS))
    vals = tuple(_num(v, f"{target}: value") for v in body.split(",") if v.strip() or
                 _raise(f"{target}: empty entry in the list {clip(body)!r}"))
    return Axis(target, vals, None, unit)


def _raise(msg):
    raise AxisError(msg)


def _looks_numeric_tail(s: str) -> bool:
    return bool(re.match(r"^[-+0-9.,:eE()]+$", s)) or s.startswith(("normal", "uniform"))


def _unit(target, unit):
    if unit is None:
        return None
    try:
        units.check_known(unit)
    except units.UnitError as e:
        raise AxisError(f"{target}: unit: {e}") from None
    return units.canonical(unit)


def parse_cli(spec: str) -> Axis:
    """`--vary target=values`."""
    try:
        target, text = split_assignment(spec)     # an `=` inside a quoted name stays there
    except NameSyntaxError:
        raise AxisError(f"--vary {clip(spec)!r} must read target=values, e.g. "
                        "plant.m3=0:1.2:25") from None
    return parse_values(target, text)


MAX_POINTS = 1_000_000      # rows of one sweep, over all its scenarios


def count(axes: list[Axis], samples: int | None = None) -> int:
    """How many points the axes span (exact: Python integers do not overflow)."""
    return math.prod(len(a.values) for a in axes if not a.random) * (samples or 1)


def _big(n: int) -> str:
    if n < 10**12:
        return str(n)
    e = n.bit_length() * math.log10(2)             # no str() of a 1000-digit number
    return f"about 1e{int(e)}"


def check(axes: list[Axis], samples: int | None = None, scenarios: int = 1) -> int:
    """The number of points, after checking the axes make a sweep (no point is built)."""
    rand = [a for a in axes if a.random]
    seen = set()
    for a in axes:
        if a.target in seen:
            raise AxisError(f"{a.target} is varied twice")
        seen.add(a.target)
    if rand and not samples:
        raise AxisError(f"{rand[0].target} is drawn at random: give the number of draws "
                        "(--samples N, or samples: in the sweep file)")
    if samples and not rand:
        raise AxisError("samples is given but no axis is drawn at random "
                        "(use normal(mu,sigma) or uniform(lo,hi))")
    n = count(axes, samples)
    if n * scenarios > MAX_POINTS:
        rows = f"{_big(n)} points" + (f" x {scenarios} scenarios" if scenarios > 1 else "")
        raise AxisError(f"the sweep has {rows}; at most {MAX_POINTS} rows in all")
    return n


def points(axes: list[Axis], samples: int | None = None, seed: int = 0,
           scenarios: int = 1) -> list[dict]:
    """Every point of the sweep, in index order: {target: value} in the axes' units."""
    n = check(axes, samples, scenarios)
    grid = [a for a in axes if not a.random]
    rand = [a for a in axes if a.random]
    shape = [len(a.values) for a in grid]
    draws = {}
    if rand:
        rng = np.random.default_rng(seed)
        for a in rand:   # one array per axis, in axis order: adding an axis keeps the others
            kind, p, q = a.dist
            x = rng.normal(p, q, n) if kind == "normal" else rng.uniform(p, q, n)
            draws[a.target] = x
    reps = samples or 1
    g = np.arange(n) // reps
    idx = np.unravel_index(g, shape) if shape else ()
    cols = {}
    for a in axes:      # whole columns at once: a million points in seconds, not minutes
        if a.random:
            cols[a.target] = draws[a.target].tolist()
        else:
            cols[a.target] = np.asarray(a.values, float)[idx[grid.index(a)]].tolist()
    names = [a.target for a in axes]
    return [dict(zip(names, vals)) for vals in zip(*(cols[t] for t in names))]
