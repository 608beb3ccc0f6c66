"""Unit strings of the models ("N.m", "kg.m2", "rad/s", "V.s/rad") -> FMI <BaseUnit> exponents.

Syntax (the Modelica/FMI unit expressions): factors joined by "." (product) or "/" (quotient);
a "/" divides by the ONE factor right after it, so "rad/s.s" is rad/s*s = rad and "N.m/s2" is
N*m/s^2; a parenthesised group divides as a whole: "V/(rad/s)" is V*s/rad. Each factor is a
symbol with an optional integer exponent ("m2", "s-1") or "1". Unknown symbols still get a
<Unit> (without <BaseUnit>), so an FMU never loses a declared unit.
"""
from __future__ import annotations

import math
import re

# symbol -> (factor, {base: exponent}) in the FMI base units kg, m, s, A, K, mol, cd, rad
_SYMBOLS = {
    "1": (1.0, {}),
    "m": (1.0, {"m": 1}),
    "kg": (1.0, {"kg": 1}),
    "g": (1e-3, {"kg": 1}),
    "s": (1.0, {"s": 1}),
    "A": (1.0, {"A": 1}),
    "K": (1.0, {"K": 1}),
    "mol": (1.0, {"mol": 1}),
    "cd": (1.0, {"cd": 1}),
    "rad": (1.0, {"rad": 1}),
    "deg": (math.pi / 180.0, {"rad": 1}),
    "N": (1.0, {"kg": 1, "m": 1, "s": -2}),
    "J": (1.0, {"kg": 1, "m": 2, "s": -2}),
    "W": (1.0, {"kg": 1, "m": 2, "s": -3}),
    "V": (1.0, {"kg": 1, "m": 2, "s": -3, "A": -1}),
    "Hz": (1.0, {"s": -1}),
    "min": (60.0, {"s": 1}),
}
_FACTOR = re.compile(r"([A-Za-z]+|1)(-?\d+)?")
BASE_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# Display units offered for these units (name, factor: value_in_display = factor * value).
DISPLAY_UNITS = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
    "rad/s2": ("deg/s2", 180.0 / math.pi),
}

Dim = tuple[float, dict[str, int]]


def _mul(a: Dim, b: Dim, power: int) -> Dim:
    f, e = a[0] * b[0] ** power, dict(a[1])
    for k, v in b[1].items():
        e[k] = e.get(k, 0) + v * power
    return f, {k: v for k, v in e.items() if v}


def _parse(s: str, i: int) -> tuple[Dim, int]:
    """Parse an expression from s[i:] up to a ')' or the end; returns (dim, next index)."""
    acc: Dim = (1.0, {})
    power = 1
    need_factor = True
    while i < len(s):
        ch = s[i]
        if ch == ")":
            break
        if need_factor:
            if ch == "(":
                sub, i = _parse(s, i + 1)
                if i >= len(s) or s[i] != ")":
                    raise ValueError("unbalanced parenthesis")
                i += 1
            else:
                m = _FACTOR.match(s, i)
                if not m or m.group(1) not in _SYMBOLS:
                    raise ValueError("unknown factor")
                f, e = _SYMBOLS[m.group(1)]
                k = int(m.group(2) or 1)
                sub = (f ** k, {b: v * k for b, v in e.items()})
                i = m.end()
            acc = _mul(acc, sub, power)
            need_factor = False
            continue
        if ch not in "./":
            raise ValueError(f"unexpected {ch!r}")
        power = -1 if ch == "/" else 1  # '/' divides by the next factor only
        need_factor = True
        i += 1
    if need_factor:
        raise ValueError("missing factor")
    return acc, i


def base_units(unit: str) -> Dim | None:
    """(factor, exponents) of `unit`, or None if it is empty or not a unit we can read."""
    if not unit:
        return None
    try:
        dim, i = _parse(unit, 0)
    except ValueError:
        return None
    return dim if i == len(unit) else None


def same_dimension(a: str, b: str) -> bool:
    """Do two unit strings denote the same quantity (same exponents and factor)?"""
    da, db = base_units(a or "1"), base_units(b or "1")
    return (da is not None and db is not None and da[1] == db[1]
            and math.isclose(da[0], db[0], rel_tol=1e-12))


def times_second(unit: str) -> str:
    """The unit of the time integral of a quantity in `unit` ("rad/s" -> "rad", "m" -> "m.s").

    Appending ".s" is always right ('/' binds one factor); a trailing "/s" or "/sK" is
    simplified instead."""
    if not unit or unit == "1":
        return "s"
    m = re.fullmatch(r"(.+)/s(\d*)", unit)
    if m and not m.group(1).endswith(")"):
        k = int(m.group(2) or 1) - 1
        return m.group(1) if k == 0 else f"{m.group(1)}/s" + (str(k) if k > 1 else "")
    return f"{unit}.s"


def per_second(unit: str) -> str:
    """The unit of the time derivative ("rad" -> "rad/s", "rad/s" -> "rad/s2", "rad.s" -> "rad").

    Appending "/s" is always right ('/' binds one factor); a trailing "/sK" or ".s" is
    simplified instead."""
    if not unit or unit == "1":
        return "1/s"
    if unit.endswith(".s") and len(unit) > 2:
        return unit[:-2]
    m = re.fullmatch(r"(.+)/s(\d*)", unit)
    if m:
        return f"{m.group(1)}/s{int(m.group(2) or 1) + 1}"
    return f"{unit}/s"
