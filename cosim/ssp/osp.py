"""libcosim's OspSystemStructure.xml (the format of the OSP demo cases), read as the parts
of a scenario, like an SSP archive (cosim/ssp/importer.py gives them the same form).

    system = read_osp("OspSystemStructure.xml")      # SspSystem

What is read: Simulators (an FMU path relative to the file; InitialValues of type Real,
Integer, Boolean, String as start values; a `stepSize` that is a whole multiple of the base
step as the component's own step), VariableConnections (direction from the FMUs' causality),
a LinearTransformation function between one output and its inputs (factor and offset,
exactly), StartTime, EndTime, BaseStepSize. What it cannot carry is named in one warning
line (a note) and left out, never approximated: Sum and VectorSum functions, variable and
signal groups (OspModelDescription.xml), the ecco algorithm (the run takes fixed base steps),
a simulator step that is not a whole multiple of the base step (the base step is used).
A proxyfmu:// source or a missing FMU is one line, exit 2.
"""
from __future__ import annotations

import math
import re
from collections import defaultdict
from pathlib import Path

from lxml import etree

from ..scenario.errors import ScenarioError
from .importer import SspComponent, SspConnection, SspSystem, _legal_names, _number

_TYPES = {"Real": float, "Integer": int, "Boolean": lambda s: s.strip().lower() in ("true", "1"),
          "String": str}


def _local(el) -> str:
    return etree.QName(el).localname


def _kids(el, name):
    return [c for c in (el if el is not None else []) if isinstance(c.tag, str)
            and _local(c) == name]


def _kid(el, name):
    k = _kids(el, name)
    return k[0] if k else None


def _causalities(fmu: Path) -> dict:
    from fmpy import read_model_description
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception:               # the plan says what is wrong with the FMU
        return {}
    return {v.name: v.causality for v in md.modelVariables}


def read_osp(path) -> SspSystem:
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise ScenarioError(file, 0, "no such OspSystemStructure file")
    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False,
                                                      no_network=True)).getroot()
    except etree.XMLSyntaxError as e:
        raise ScenarioError(file, e.lineno or 0, f"malformed XML: {e.msg}") from None
    if _local(root) != "OspSystemStructure":
        raise ScenarioError(file, root.sourceline, f"the root element is <{_local(root)}>, "
                            "not <OspSystemStructure>")
    notes, cannot = [], []

    def num(tag):
        el = _kid(root, tag)
        return None if el is None else _number((el.text or "").strip(), file, el.sourceline, tag)
    t0, t1, base = num("StartTime"), num("EndTime"), num("BaseStepSize")
    if base is not None and base <= 0:
        raise ScenarioError(file, _kid(root, "BaseStepSize").sourceline,
                            f"BaseStepSize must be positive, got {base:g}")
    algo = (_kid(root, "Algorithm").text or "").strip() if _kid(root, "Algorithm") is not None \
        else "fixedStep"
    if algo != "fixedStep":
        cannot.append(f"the {algo!r} algorithm (fixed base steps are taken)")
    sims = _kids(_kid(root, "Simulators"), "Simulator")
    legal, renamed = _legal_names(sims, file)
    notes += [n.replace("SSP component", "simulator") for n in renamed]
    comps, steps = {}, {}
    for el in sims:
        name, src = el.get("name", ""), el.get("source", "")
        if "://" in src:
            raise ScenarioError(file, el.sourceline, f"simulator {name!r}: source {src!r} is "
                                "not a local FMU (proxyfmu and other URIs are not run)")
        fmu = (path.parent / src).resolve()
        if not src or not fmu.is_file():
            raise ScenarioError(file, el.sourceline, f"simulator {name!r}: source {src!r} is "
                                f"not a file (relative to {path.parent})")
        comp = SspComponent(legal[name], fmu, el.sourceline, ssd_name=name)
        for iv in _kids(_kid(el, "InitialValues"), "InitialValue"):
            var = iv.get("variable", "")
            vals = [c for c in iv if isinstance(c.tag, str)]
            if not var or not vals or _local(vals[0]) not in _TYPES:
                raise ScenarioError(file, iv.sourceline, f"simulator {name!r}: initial value "
                                    f"{var!r} needs one of <Real>, <Integer>, <Boolean>, "
                                    "<String>")
            v = vals[0]
            try:
                value = _TYPES[_local(v)](v.get("value"))
                if isinstance(value, float) and not math.isfinite(value):
                    raise ValueError
            except (TypeError, ValueError):
                raise ScenarioError(file, v.sourceline, f"simulator {name!r}: initial value "
                                    f"{var!r} = {v.get('value')!r} is not a "
                                    f"{_local(v)}") from None
            comp.values[var] = (value, None)
        if el.get("stepSize"):
            steps[legal[name]] = (_number(el.get("stepSize"), file, el.sourceline,
                                          f"simulator {name!r} stepSize"), el.sourceline)
        comps[legal[name]] = comp
    if not comps:
        raise ScenarioError(file, root.sourceline, "no <Simulators>")
    causal = {n: _causalities(c.fmu) for n, c in comps.items()}

    def endpoint(v):
        sim, var = v.get("simulator", ""), v.get("name", "")
        if sim not in legal:
            raise ScenarioError(file, v.sourceline, f"connection names no simulator {sim!r}")
        return legal[sim], var

    conns = []
    cs = _kid(root, "Connections")
    funcs = {f.get("name"): f for f in (_kid(root, "Functions") if _kid(root, "Functions")
                                        is not None else []) if isinstance(f.tag, str)}
    fin, fout = defaultdict(list), defaultdict(list)     # function -> its connected variables
    for c in (cs if cs is not None else []):
        if not isinstance(c.tag, str):
            continue
        kind = _local(c)
        if kind == "VariableConnection":
            vs = _kids(c, "Variable")
            if len(vs) != 2:
                raise ScenarioError(file, c.sourceline, "a VariableConnection joins two "
                                    "<Variable>s")
            a, b = endpoint(vs[0]), endpoint(vs[1])
            ca, cb = causal[a[0]].get(a[1]), causal[b[0]].get(b[1])
            if ca == "input" and cb == "output" or (ca is None and vs[0].get("causality") ==
                                                    "input"):
                a, b = b, a         # written input first (quarter_truck does)
            conns.append(SspConnection(f"{a[0]}.{a[1]}", f"{b[0]}.{b[1]}", None, 0.0,
                                       c.sourceline))
        elif kind == "SignalConnection":
            var = _kid(c, "Variable")
            sig = _kid(c, "Signal")
            if var is None or sig is None:
                continue
            ep = endpoint(var)
            # the signal's direction: the first element written is the source
            first = next(x for x in c if isinstance(x.tag, str))
            (fout if _local(first) == "Signal" else fin)[sig.get("function")].append(
                (ep, c.sourceline))
        else:
            cannot.append(f"<{kind}> (variable and signal groups of OspModelDescription.xml)")
    for fname, f in funcs.items():
        if _local(f) == "LinearTransformation" and len(fin[fname]) == 1:
            factor = _number(f.get("factor", "1"), file, f.sourceline, f"{fname} factor")
            offset = _number(f.get("offset", "0"), file, f.sourceline, f"{fname} offset")
            (src, _), = fin[fname]
            for dst, line in fout[fname]:
                conns.append(SspConnection(f"{src[0]}.{src[1]}", f"{dst[0]}.{dst[1]}", factor,
                                           offset, line))
        else:
            cannot.append(f"the {_local(f)} function {fname!r} (its inputs "
                          + ", ".join(f"{d[0]}.{d[1]}" for d, _ in fout[fname])
                          + " keep their start values)")
    step = base
    for n, (h, line) in steps.items():
        if base is not None:
            k = h / base
            if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
                cannot.append(f"simulator {n}'s stepSize {h:g} s (not a whole multiple of the "
                              f"base step {base:g} s; the base step is used)")
                continue
        comps[n].step = h
    if cannot:
        notes.append("warning: not carried: " + "; ".join(cannot))
    return SspSystem(file, root.get("name") or path.stem, "osp", comps, conns, t0, t1, step, notes)


def osp_scenario_doc(path: Path):
    """`cosim run OspSystemStructure.xml`: the system as a whole scenario."""
    from ..scenario.names import name_problem
    from .importer import _m
    from ..scenario.experiment import default_stop
    system = read_osp(path)
    if system.stop_time is None:
        stop, why = default_stop({n: c.fmu for n, c in system.components.items()})
        if stop is None:
            raise ScenarioError(str(path), 0, f"no EndTime and {why}: write a scenario with "
                                f"`system: {path.name}` and stop_time (libcosim asks for the "
                                "end time too)")
    stem = path.parent.name if path.stem == "OspSystemStructure" else path.stem
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem)
    if name_problem(name):
        name = "osp_" + name
    return _m({"name": name, "system": str(path)}, 1)
