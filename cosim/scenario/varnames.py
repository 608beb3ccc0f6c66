"""The one rule that tells a component from its variable in `comp.var`.

A component's (or a signal's) name is an identifier: letters, digits and `_`, not starting
with a digit. A variable's name is whatever the FMU's modelDescription.xml writes, as FMI
allows it: dots (`body.frame_a.r_0[1]`), `der(x)`, array elements (`x[2]`, `R[1,2]`),
quoted names with spaces (`'my var'`), or any flat name. So `comp.var` splits at the FIRST
dot: what precedes it is the component, the rest is the variable, verbatim.

    split_name("KnuckleBoomCrane.p_Crane.e[1]")   -> ("KnuckleBoomCrane", "p_Crane.e[1]")
    split_name("cart_ref")                         -> ("cart_ref", None)      # a signal
    split_connection("a.'x -> y' -> b.u")          -> ("a.'x -> y'", "b.u")

A quoted part ('...', with \\' inside) is taken as written, so `->`, `=` and `,` in it do not
separate anything. Used by the scenario schema, the SSP importer, sweeps' `--vary` and the
Session API, so that every entry point reads a name alike.
"""
from __future__ import annotations

import re

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class NameSyntaxError(ValueError):
    """A malformed name; the message says what would be valid (the caller adds where)."""


def _outside_quotes(text: str) -> list[int]:
    """The indices of the characters of `text` outside '...' quotes. A quote left open is
    an ordinary character (a flat name such as `x'` may hold one), so then all are."""
    quoted, i, out = False, 0, []
    while i < len(text):
        ch = text[i]
        if quoted and ch == "\\" and i + 1 < len(text):
            i += 2               # an escape inside a quoted name: \' stays inside
            continue
        if ch == "'":
            quoted = not quoted
        elif not quoted:
            out.append(i)
        i += 1
    return list(range(len(text))) if quoted else out


def find_outside_quotes(text: str, sep: str) -> list[int]:
    """The positions where `sep` starts in `text` outside quoted parts."""
    spots = set(_outside_quotes(text))
    return [i for i in range(len(text)) if i in spots and text.startswith(sep, i)
            and all(j in spots for j in range(i, i + len(sep)))]


def variable_problem(var: str) -> str | None:
    """Why `var` cannot be an FMI variable name as written, or None."""
    if not var:
        return "the variable name after the dot is empty"
    if var != var.strip():
        return "a variable name does not start or end with a space"
    if any(ord(ch) < 32 for ch in var):
        return "a variable name has no control characters"
    return None


def split_name(text: str) -> tuple[str, str | None]:
    """(component, variable) of `comp.var`, or (signal, None) of a bare identifier."""
    if not isinstance(text, str):
        raise NameSyntaxError(f"a name is text like plant.theta, not {type(text).__name__}")
    text = text.strip()
    comp, dot, var = text.partition(".")
    if not IDENT.fullmatch(comp):
        raise NameSyntaxError(f"{text!r}: the part before the first dot ({comp!r}) must be a "
                         "component or signal name (an identifier: letters, digits, _)")
    if not dot:
        return comp, None
    why = variable_problem(var)
    if why:
        raise NameSyntaxError(f"{text!r}: {why}")
    return comp, var


def split_connection(text: str) -> tuple[str, str]:
    """(source, destination) of `src -> dst`; an arrow inside a quoted name is not one."""
    arrows = find_outside_quotes(text, "->")
    if len(arrows) != 1:
        raise NameSyntaxError(f"{text!r} must read 'src -> dst' with one arrow, e.g. "
                         "'plant.x -> ctrl.x'")
    i = arrows[0]
    src, dst = text[:i].strip(), text[i + 2:].strip()
    if not src or not dst:
        raise NameSyntaxError(f"{text!r} must read 'src -> dst', e.g. 'plant.x -> ctrl.x'")
    return src, dst


def split_assignment(text: str) -> tuple[str, str]:
    """(target, values) of `target=values` (sweeps' --vary); `=` in a quoted name stays."""
    eq = find_outside_quotes(text, "=")
    if not eq:
        raise NameSyntaxError(f"{text!r} must read target=values, e.g. plant.m3=0:1.2:25")
    return text[:eq[0]].strip(), text[eq[0] + 1:]
