"""The scalar elements of an FMI 3.0 model description, as the master addresses them.

FMI 3.0 variables may be arrays behind one value reference, and value references are unique
across all types. The master works on scalars keyed (engine type, vr): each array element
`name[i]` / `name[i,j]` (row-major, 1-based) gets a synthetic reference above the 32-bit
range (never a real one), and the component maps it back to (real vr, flat index). The plan
and the component both call `elements(md)`, so they agree on every number.
"""
from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass
from itertools import product

# the engine's type names (its accessors and conversions) for each FMI 3.0 type
ENGINE_TYPE = {"Float64": "Real", "Float32": "Real",
               "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer", "UInt16": "Integer",
               "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
               "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration",
               "Binary": "Integer"}     # recorded as its byte count, never set
INT_RANGE = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
             "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
             "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
             "Enumeration": (-2**63, 2**63 - 1)}
_SYNTH = 2**32


@dataclass(frozen=True)
class Elem:
    name: str          # "u" (a scalar) or "u[2]", "A[1,2]"
    vr: int            # the master's reference: the real one for a scalar
    real_vr: int
    index: int         # flat (row-major) index in the array, 0 for a scalar
    size: int          # number of elements of the array (1 for a scalar)
    ftype: str         # the FMI 3.0 type: Float64, Int8, Binary, ...
    var: object        # fmpy's ModelVariable
    start: object      # this element's start value (str/number) or None


def is_fmi3(md) -> bool:
    return str(getattr(md, "fmiVersion", "")).startswith("3")


def _starts(v, n):
    s = v.start
    if s is None:
        return [None] * n
    if isinstance(s, (list, tuple)):
        vals = list(s)
    elif isinstance(s, str) and v.type not in ("String", "Binary"):
        vals = s.split()
    else:
        vals = [s]
    if len(vals) == 1 and n > 1:
        vals = vals * n         # one start value for every element
    return (vals + [None] * n)[:n]


def elements(md) -> list[Elem]:
    """Every scalar element of every variable of a 3.0 model description, in declaration
    order (Clock variables are skipped: the plan refuses FMUs that have them)."""
    out = []
    for v in md.modelVariables:
        if v.type not in ENGINE_TYPE:
            continue
        shape = tuple(getattr(v, "shape", ()) or ())
        if not shape:
            out.append(Elem(v.name, v.valueReference, v.valueReference, 0, 1, v.type, v,
                            _starts(v, 1)[0]))
            continue
        n = 1
        for d in shape:
            n *= max(d, 0)
        if n > MAX_ELEMENTS:
            raise ValueError(f"{v.name}: {n} elements (at most {MAX_ELEMENTS})")
        starts = _starts(v, n)
        for flat, idx in enumerate(product(*[range(1, d + 1) for d in shape])):
            name = f"{v.name}[{','.join(map(str, idx))}]"
            vr = _SYNTH + v.valueReference * 2**24 + flat
            out.append(Elem(name, vr, v.valueReference, flat, n, v.type, v, starts[flat]))
    return out


def element_aliases(path) -> dict[int, list[str]]:
    """{value reference of an array: its elements' other names} from the arrays' own
    annotation `<Annotation type="cosim.fmi"><Elements names="th1 th2 th3"/>` (cosim.fmi's
    3.0 export: the names the elements have in the FMI 2.0 twin). {} for any other FMU."""
    import xml.etree.ElementTree as ET
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return {}
    out = {}
    for v in root.iter():
        vr = v.get("valueReference")
        el = v.find("Annotations/Annotation[@type='cosim.fmi']/Elements")
        if vr is not None and el is not None and el.get("names"):
            out[int(vr)] = el.get("names").split()
    return out


class Variables(dict):
    """name -> Var, where an alias (`aliases`: other name -> its Var) is found by lookup but
    never iterated (so nothing is recorded or exported twice)."""

    def __init__(self, items=(), aliases=None):
        super().__init__(items)
        self.aliases = dict(aliases or {})
        self.duplicates: dict[str, list] = {}     # a name declared twice: its lines

    def __contains__(self, name):
        return dict.__contains__(self, name) or name in self.aliases

    def __getitem__(self, name):
        if dict.__contains__(self, name):
            return dict.__getitem__(self, name)
        if name in self.aliases:
            return self.aliases[name]
        raise KeyError(name)

    def get(self, name, default=None):
        return self[name] if name in self else default


# the most scalar elements the master expands one FMU's arrays into (each costs a Var of
# about 1 kB and a reference: 10^5 take about 0.1 GB and 1 s to load): a model description
# declaring more is refused before expansion
MAX_ELEMENTS = 100_000


def _at(v) -> str:
    line = getattr(v, "sourceline", None)
    return f" (modelDescription.xml line {line})" if line else ""


def refusal(md) -> str | None:
    """Why this 3.0 FMU cannot run in the master, or None: clocks; dimensions that are
    negative or expand into more than MAX_ELEMENTS elements; value references or names
    declared twice; start values that do not parse as their type or whose count is
    neither 1 nor the array's size."""
    seen_vr, seen_name, total = {}, {}, 0
    for v in md.modelVariables:
        if v.type == "Clock" or getattr(v, "clocks", None):
            what = "a Clock variable" if v.type == "Clock" else "a clocked variable"
            return (f"declares {what} {v.name!r}{_at(v)}; clocked FMI 3.0 FMUs are not "
                    "supported (no clocks: use an FMU without Clock variables)")
        if getattr(v, "alias", None) is not None:
            continue            # an <Alias> of a variable: its name and reference, by design
        if not v.name or not v.name.strip():
            return f"declares a variable with an empty name{_at(v)}; every variable is named"
        if not 0 <= v.valueReference < 2**32:
            return (f"gives {v.name!r}{_at(v)} the value reference {v.valueReference}; a value "
                    "reference is a whole number from 0 to 4294967295")
        if v.name in seen_name:
            return (f"declares the variable name {v.name!r} twice{_at(seen_name[v.name])}"
                    f"{_at(v).replace(' (', ' and (')}; names are unique in FMI 3.0")
        seen_name[v.name] = v
        if v.valueReference in seen_vr:
            o = seen_vr[v.valueReference]
            return (f"gives {v.name!r}{_at(v)} the value reference {v.valueReference} of "
                    f"{o.name!r}{_at(o)}; value references are unique in FMI 3.0")
        seen_vr[v.valueReference] = v
        shape = tuple(getattr(v, "shape", ()) or ())
        if any(d < 0 for d in shape):
            return (f"gives {v.name!r}{_at(v)} the dimensions "
                    f"{' x '.join(map(str, shape))}; a dimension is a count >= 0")
        n = 1
        for d in shape:
            n *= d
        total += n if shape else 0
        if total > MAX_ELEMENTS:
            return (f"declares {v.name!r}{_at(v)} with dimensions "
                    f"{' x '.join(map(str, shape)) or 'scalar'} ({n:.3g} elements); this "
                    f"master expands at most {MAX_ELEMENTS} array elements per FMU")
        why = _bad_start(v, n if shape else 1, bool(shape))
        if why:
            return f"gives {v.name!r}{_at(v)} {why}"
    return None


def _bad_start(v, n, array) -> str | None:
    """Why the start attribute of `v` does not fit its type and size, or None."""
    s = v.start
    if s is None or v.type in ("String", "Binary", "Clock") or not isinstance(s, str):
        return None
    vals = s.split()
    if len(vals) not in (1, n) or (not array and len(vals) != 1):
        size = f"{n} elements" if array else "a scalar"
        return (f"{len(vals)} start values ({s[:60]!r}); it is {size}, so give "
                f"{'1 or ' + str(n) if array else '1'}")
    for x in vals:
        try:
            if v.type == "Boolean":
                if x not in ("true", "false", "1", "0"):
                    raise ValueError
            elif v.type.startswith(("Int", "UInt")) or v.type == "Enumeration":
                lo, hi = INT_RANGE[v.type]
                if not lo <= int(x) <= hi:
                    return (f"the start value {x[:40]!r}, outside the range of "
                            f"{v.type} [{lo}, {hi}] (start={s[:60]!r})")
            else:
                f = float(x)
                if not math.isfinite(f) or (v.type == "Float32" and abs(f) > FLOAT32_MAX):
                    # 1e400 reads as inf: a start that is no number the FMU can hold
                    return (f"the start value {x[:40]!r}, which is not a finite {v.type} "
                            f"(start={s[:60]!r})")
        except ValueError:
            return (f"the start value {x[:40]!r}, which is not a{'n' if v.type[0] in 'IUE' else ''} "
                    f"{v.type} (start={s[:60]!r})")
    return None


FLOAT32_MAX = 3.4028234663852886e38


def unreadable(path) -> str | None:
    """Why fmpy could not read this FMU's model description, said at the element (fmpy's
    own error is int()'s: "invalid literal for int() with base 10: '1.5'"), or None when
    nothing here explains it: a value reference or a <Dimension> that is not a count, or a
    <Dimension valueReference> that names no variable, or one whose start is no count."""
    from lxml import etree
    try:
        with zipfile.ZipFile(path) as z:
            root = etree.fromstring(z.read("modelDescription.xml"),
                                    etree.XMLParser(resolve_entities=False, no_network=True))
    except Exception:           # noqa: BLE001 - any damage: the caller's message stands
        return None
    mv = root.find("ModelVariables")
    if mv is None:
        return None

    def count(text):
        try:
            return int(text) if text is not None and text.strip().lstrip("+").isdigit() else None
        except ValueError:
            return None
    by_vr = {}
    for v in mv:
        if not isinstance(v.tag, str):
            continue
        at = f"{v.get('name')!r} (modelDescription.xml line {v.sourceline})"
        if v.get("valueReference") is not None and count(v.get("valueReference")) is None:
            return (f"gives {at} the value reference {v.get('valueReference')[:40]!r}; a value "
                    "reference is a whole number from 0 to 4294967295")
        by_vr[v.get("valueReference")] = v
    for v in mv:
        if not isinstance(v.tag, str):
            continue
        at = f"{v.get('name')!r} (modelDescription.xml line {v.sourceline})"
        for d in v.findall("Dimension"):
            if d.get("start") is not None and count(d.get("start")) is None:
                return (f"gives {at} <Dimension start={d.get('start')[:40]!r}>; a dimension "
                        "is a whole number >= 0")
            ref = d.get("valueReference")
            if ref is not None:
                sp = by_vr.get(ref.strip())
                if sp is None:
                    return (f"gives {at} <Dimension valueReference={ref[:40]!r}>, which names "
                            "no variable of the model description")
                if count(sp.get("start")) is None:
                    return (f"gives {at} a <Dimension> of {sp.get('name')!r} (line "
                            f"{sp.sourceline}), whose start {sp.get('start')!r} is not a "
                            "whole number >= 0")
    return None
