"""A model description's variables as the plan's `Var`s, per FMI version (1.0, 2.0, 3.0).

`describe(spec, md)` gives, for any version, the scalar variables by name and the direct
feedthrough of each output (the input keys it depends on, None: every input); `refusal(md)`
says why an FMU cannot run here. The plan above uses these and never asks the version.

- FMI 1.0: parameters are `variability="parameter"` (fmpy reads them as causality
  parameter, variability fixed); an output's direct feedthrough is its `DirectDependency`
  list of input names; without one it depends on every input in model exchange (as the
  1.0 standard says) and on none in co-simulation (as fmpy and libcosim step them).
- FMI 2.0: ModelStructure/Outputs `dependencies`.
- FMI 3.0: arrays expanded into elements (fmi3vars), ModelStructure/Output.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field, replace

from . import fmi3vars

TYPES = ("Real", "Integer", "Boolean", "Enumeration", "String")


@dataclass
class Var:
    comp: str
    name: str
    vr: int
    type: str            # Real, Integer, Boolean, Enumeration, String
    causality: str
    variability: str
    unit: str
    description: str
    min: float | None = None
    max: float | None = None
    initial: str | None = None
    declared: str = ""           # declaredType name (Enumerations: which enumeration)
    items: dict = field(default_factory=dict)    # Enumeration: item name -> value
    ftype: str = ""              # FMI 3.0: the declared type (Float32, UInt16, Binary, ...)

    @property
    def key(self) -> tuple[str, int]:
        """(type, value reference): value references are unique per type only (FMI 2.0
        2.2.7), e.g. dip_payload's Real y and Integer end_stop_count are both 0."""
        return (self.type, self.vr)

    @property
    def discrete(self) -> bool:
        """Set only in initialisation or event mode (FMI 2.0 3.2.3): every non-Real, and a
        Real of variability discrete (or fixed/tunable/constant)."""
        return self.type != "Real" or self.variability != "continuous"


SUPPORTED = ("1.0", "2.0", "3.0")


def refusal(md) -> str | None:
    """Why this FMU cannot run in the master (its version, 3.0 clocks), or None."""
    v = str(getattr(md, "fmiVersion", ""))
    if fmi3vars.is_fmi3(md):
        return fmi3vars.refusal(md)
    if v not in SUPPORTED:
        return f"is FMI {v}; this master runs FMI 1.0, 2.0 and 3.0 FMUs"
    return None


def describe(spec, md) -> tuple[dict, dict]:
    """(name -> Var, output key -> input keys it depends on or None) for one component."""
    if fmi3vars.is_fmi3(md):
        return _describe3(spec, md)
    vars_ = _vars12(spec, md)
    in_keys = {v.key for v in vars_.values() if v.causality == "input"}
    if md.fmiVersion == "1.0":
        return vars_, _feedthrough1(spec, vars_, in_keys, md.coSimulation is not None)
    ft = {}
    for u in md.outputs:
        key = (u.variable.type, u.variable.valueReference)
        ft[key] = None if u.dependencies is None else {
            (d.type, d.valueReference) for d in u.dependencies
            if (d.type, d.valueReference) in in_keys and d.causality == "input"}
    return vars_, ft


def unit_of(v) -> str:
    if v.unit:
        return v.unit
    dt = getattr(v, "declaredType", None)
    return (getattr(dt, "unit", None) or "") if dt is not None else ""


def num(text):
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _vars12(spec, md) -> dict:
    """The variables of a 1.0 or 2.0 FMU by name. A name declared twice (some FMI 1.0
    exports repeat one: OSP dp-ship's DPController) keeps its first declaration and is
    listed in `.duplicates` (name -> lines), which the plan refuses to use."""
    vars_ = fmi3vars.Variables()
    lines = {}
    for v in md.modelVariables:
        if v.type not in TYPES:
            continue
        lines.setdefault(v.name, []).append(getattr(v, "sourceline", None))
        if v.name in vars_:
            continue
        dt = getattr(v, "declaredType", None)
        items = {}
        if v.type == "Enumeration" and dt is not None:
            items = {it.name: int(it.value) for it in dt.items}
        vars_[v.name] = Var(spec.name, v.name, v.valueReference, v.type, v.causality,
                            v.variability, unit_of(v) if v.type == "Real" else "",
                            v.description or "", num(v.min), num(v.max), v.initial,
                            getattr(dt, "name", "") or "", items)
    vars_.duplicates = {n: ls for n, ls in lines.items() if len(ls) > 1}
    return vars_


def _feedthrough1(spec, vars_, in_keys, cosim) -> dict:
    """FMI 1.0 outputs: DirectDependency names the inputs an output depends on directly;
    without it, every input in model exchange, none in co-simulation (DirectDependency is
    part of the model-exchange description; fmpy and libcosim read a 1.0 co-simulation
    output after the step only). fmpy does not read the element: it is read here."""
    import xml.etree.ElementTree as ET
    deps = {}
    try:
        with zipfile.ZipFile(spec.fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        for sv in root.iter("ScalarVariable"):
            dd = sv.find("DirectDependency")
            if dd is not None:
                deps[sv.get("name")] = [(n.text or "").strip() for n in dd.findall("Name")]
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        deps = {}
    ft = {}
    for v in vars_.values():
        if v.causality != "output":
            continue
        names = deps.get(v.name)
        if names is None:
            ft[v.key] = set() if cosim else None
            continue
        ft[v.key] = {
            vars_[n].key for n in names if n in vars_ and vars_[n].key in in_keys}
    return ft


def _describe3(spec, md) -> tuple[dict, dict]:
    """The scalar elements of a 3.0 FMU as Vars (arrays as name[i] / name[i,j]) and the
    outputs' dependencies (every element of an output on every element of its inputs)."""
    vars_, by_vr = {}, {}
    elems = fmi3vars.elements(md)
    for e in elems:
        v = e.var
        t = fmi3vars.ENGINE_TYPE[e.ftype]
        dt = getattr(v, "declaredType", None)
        items = {}
        if t == "Enumeration" and dt is not None:
            items = {it.name: int(it.value) for it in dt.items}
        lo, hi = num(getattr(v, "min", None)), num(getattr(v, "max", None))
        if e.ftype in fmi3vars.INT_RANGE:
            a, b = fmi3vars.INT_RANGE[e.ftype]
            lo, hi = (a if lo is None else lo), (b if hi is None else hi)
        var = Var(spec.name, e.name, e.vr, t, v.causality, v.variability,
                  unit_of(v) if t == "Real" else "", v.description or "", lo, hi,
                  v.initial, getattr(dt, "name", "") or "", items, e.ftype)
        vars_[e.name] = var
        by_vr.setdefault(e.real_vr, []).append(var.key)
    # an array element under the name it has in the FMI 2.0 twin (trlm: th1 is q[1])
    aliases = {}
    names = fmi3vars.element_aliases(spec.fmu) if any(e.size > 1 for e in elems) else {}
    for e in elems:
        alias = names.get(e.real_vr, [])[e.index:e.index + 1]
        if alias and alias[0] not in vars_ and len(names[e.real_vr]) == e.size:
            aliases[alias[0]] = replace(vars_[e.name], name=alias[0])
    vars_ = fmi3vars.Variables(vars_, aliases)
    in_keys = {v.key for v in vars_.values() if v.causality == "input"}
    ft = {}
    for u in md.outputs:
        keys = by_vr.get(u.variable.valueReference, [])
        deps = None if u.dependencies is None else {
            k for d in u.dependencies if d.causality == "input"
            for k in by_vr.get(d.valueReference, []) if k in in_keys}
        for key in keys:
            ft[key] = None if deps is None else set(deps)
    return vars_, ft
