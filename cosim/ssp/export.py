"""A resolved scenario as an SSP 1.0 archive (System Structure Description 1.0).

The SSD holds one System with a Component per scenario component (its FMU copied to
resources/, run through the FMU's Co-Simulation interface, as SSP tools do: a controller's
CS interface is its sampled law), a typed Connector with unit for every input and output,
a Connection per scalar link (a unit factor other than 1 as a LinearTransformation), the
component's parameters and start values as an inline ParameterBinding, the units, and the
DefaultExperiment. A state's start value is bound to the state's start parameter
(``<state>_start``, which our FMUs declare), since tools apply bindings to parameters and inputs
only. A constant signal feeding an input becomes that input's start value
(never set again, it holds). What SSP 1.0 cannot carry is named in the warnings: timed
scenario events, time-varying signals, records, expectations, the ME solver settings.
Written with xml.etree and zipfile only; entries are written in a fixed order with a fixed
timestamp, so the same scenario gives the same bytes.
"""
from __future__ import annotations

import io
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

from .. import atomic
from ..fmi.units import BASE_ORDER, base_units
from ..master.plan import Plan
from ..scenario.signals import Constant

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)
_STAMP = (1980, 1, 1, 0, 0, 0)


def _q(tag: str) -> str:
    p, name = tag.split(":")
    return f"{{{NS[p]}}}{name}"


def _num(x) -> str:
    return repr(float(x))


def _value(type_, x) -> str:
    if type_ == "Real":
        return _num(x)
    if type_ == "Boolean":
        return "true" if x else "false"
    if type_ == "String":
        return str(x)
    return str(int(x))


def _type_elem(parent, v, ns="ssc"):
    """<ssc:Real unit=.../>, <ssc:Integer/>, ... for a connector (or ssv: for a value)."""
    attrs = {}
    if v.type == "Real" and v.unit and ns == "ssc":
        attrs["unit"] = v.unit
    if v.type == "Enumeration" and ns == "ssc":
        attrs["name"] = v.declared
    return ET.SubElement(parent, _q(f"{ns}:{v.type}"), attrs)


def _start_parameter_name(state: str) -> str:
    base, bracket, index = state.partition("[")
    return f"{base}_start{bracket}{index}"


def _bindable(cp, v):
    """The variable a start value of `v` is bound to: a state's start parameter when the FMU
    declares one (``theta_start`` for ``theta``; SSP tools such as libcosim apply bindings to
    parameters and inputs only), else `v` itself."""
    if v.causality in ("parameter", "input"):
        return v
    name = _start_parameter_name(v.name)
    for w in cp.vars.values():
        if w.name == name and w.causality == "parameter" and w.type == v.type:
            return w
    return v


def ssd_text(plan: Plan) -> tuple[str, dict[str, Path], list[str]]:
    """(SystemStructure.ssd text, {resource name: FMU path}, warnings)."""
    sc = plan.scenario
    warnings: list[str] = []
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": sc.name})
    system = ET.SubElement(root, _q("ssd:System"), {"name": sc.name})
    elements = ET.SubElement(system, _q("ssd:Elements"))
    resources: dict[str, Path] = {}
    units: set[str] = set()
    # constant signals into inputs: start values; other signals cannot be carried
    held: dict[tuple, object] = {}
    for ln in plan.links:
        if ln.signal is None:
            continue
        sig = sc.signals[ln.signal]
        if isinstance(sig, Constant):
            held[(ln.dst_comp, ln.dst_key)] = float(sig(0.0)[ln.index]) * ln.gain
        else:
            warnings.append(f"signal {ln.signal!r} ({type(sig).__name__.lower()}, line "
                            f"{ln.line}) is not carried: SSP 1.0 has no signal sources; "
                            f"{ln.dst_comp} input vr {ln.dst_vr} keeps its start value")
    for cp in plan.components.values():
        res = f"resources/{cp.path.name}"
        if res in resources and resources[res].resolve() != cp.path.resolve():
            res = f"resources/{cp.name}_{cp.path.name}"
        resources[res] = cp.path
        if cp.interface == "me":
            warnings.append(f"component {cp.name!r} runs as model exchange in the scenario; "
                            "in the SSP it runs its co-simulation interface")
        comp = ET.SubElement(elements, _q("ssd:Component"), {
            "name": cp.name, "type": "application/x-fmu-sharedlibrary", "source": res,
            "implementation": "CoSimulation"})
        cons = ET.SubElement(comp, _q("ssd:Connectors"))
        fed = {ln.dst_key for ln in plan.links if ln.dst_comp == cp.name and ln.src_comp}
        used = {ln.src_key for ln in plan.links if ln.src_comp == cp.name}
        for v in cp.vars.values():
            # every output (a String one only when connected: fmpy's SSP loop reads every
            # output connector and has no String accessor); an input only when a connection
            # feeds it (an unconnected input keeps its start value, and readers pair each
            # input connector with a connection: fmpy would wire it to an unrelated output)
            if (v.causality == "output" and (v.type != "String" or v.key in used)) or (
                    v.causality == "input" and v.key in fed):
                c = ET.SubElement(cons, _q("ssd:Connector"), {"name": v.name,
                                                               "kind": v.causality})
                _type_elem(c, v)
                if v.type == "Real" and v.unit:
                    units.add(v.unit)
        values = [(_bindable(cp, v), x) for v, x in cp.start_values]
        odd = [v.name for v, _ in values if v.causality not in ("parameter", "input")]
        if odd:
            warnings.append(f"component {cp.name!r}: start values of {', '.join(odd)} (not "
                            "parameters or inputs) are bound, but SSP tools may apply bindings "
                            "to parameters and inputs only (libcosim does)")
        by_key = {v.key: v for v in cp.vars.values()}
        values += [(by_key[k], x) for (cn, k), x in held.items() if cn == cp.name]
        if values:
            pb = ET.SubElement(ET.SubElement(comp, _q("ssd:ParameterBindings")),
                               _q("ssd:ParameterBinding"))
            ps = ET.SubElement(ET.SubElement(pb, _q("ssd:ParameterValues")),
                               _q("ssv:ParameterSet"), {"version": "1.0",
                                                        "name": f"{cp.name}_values"})
            params = ET.SubElement(ps, _q("ssv:Parameters"))
            for v, x in values:
                p = ET.SubElement(params, _q("ssv:Parameter"), {"name": v.name})
                e = _type_elem(p, v, ns="ssv")
                e.set("value", _value(v.type, x))
        if cp.step is not None and cp.step != sc.step:
            warnings.append(f"component {cp.name!r} steps every {cp.step:g} s in the scenario; "
                            f"the SSP has one step for all (the tool's, e.g. {sc.step:g} s)")
    links = [ln for ln in plan.links if ln.src_comp is not None]
    if links:
        conns = ET.SubElement(system, _q("ssd:Connections"))
        names = {(cp.name, v.key): v.name for cp in plan.components.values()
                 for v in cp.vars.values()}
        for ln in links:
            c = ET.SubElement(conns, _q("ssd:Connection"), {
                "startElement": ln.src_comp, "startConnector": names[(ln.src_comp, ln.src_key)],
                "endElement": ln.dst_comp, "endConnector": names[(ln.dst_comp, ln.dst_key)]})
            if ln.gain != 1.0:
                ET.SubElement(c, _q("ssc:LinearTransformation"), {"factor": _num(ln.gain)})
    if units:
        ud = ET.SubElement(root, _q("ssd:Units"))
        for u in sorted(units):
            b = base_units(u)
            unit = ET.SubElement(ud, _q("ssc:Unit"), {"name": u})
            attrs = {}
            if b is not None:
                factor, exps = b
                attrs = {k: str(exps[k]) for k in BASE_ORDER if k in exps}
                if factor != 1.0:
                    attrs["factor"] = _num(factor)
            ET.SubElement(unit, _q("ssc:BaseUnit"), attrs)
    ET.SubElement(root, _q("ssd:DefaultExperiment"), {"startTime": "0.0",
                                                     "stopTime": _num(sc.stop_time)})
    for t, acts, line in plan.events:
        warnings.append(f"event at t = {t:g} s (line {line}: "
                        f"{', '.join(a.text for a in acts)}) is not carried: SSP 1.0 has no "
                        "timed parameter changes")
    if plan.scenario.solver.method and plan.me:
        warnings.append("the solver settings of the model-exchange part are not carried "
                        "(each FMU integrates with its own co-simulation solver)")
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode", xml_declaration=False)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n", resources, warnings


def export_ssp(scenario, out_root="results") -> tuple[Path, list[str]]:
    """Write results/<name>/<name>.ssp atomically; return its path and the warnings."""
    from ..master import load_plan
    plan = scenario if isinstance(scenario, Plan) else load_plan(scenario)
    text, resources, warnings = ssd_text(plan)
    out = Path(out_root) / plan.scenario.name
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{plan.scenario.name}.ssp"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("SystemStructure.ssd", _STAMP), text.encode("utf-8"),
                   zipfile.ZIP_DEFLATED)
        for name in sorted(resources):
            z.writestr(zipfile.ZipInfo(name, _STAMP), resources[name].read_bytes(),
                       zipfile.ZIP_DEFLATED)
    atomic.write_bytes(path, buf.getvalue())      # after a failed write: no half archive left
    return path, warnings
