"""A resolved scenario as an SSP 1.0 archive (System Structure Description 1.0).

The SSD holds one System with a Component per scenario component (its FMU copied to
resources/, run through the FMU's Co-Simulation interface, as SSP tools do: a controller's
CS interface is its sampled law), a typed Connector with unit for every input and output,
a Connection per scalar link (a unit factor other than 1 as a LinearTransformation), the
component's parameters and start values as an inline ParameterBinding, the units, and the
DefaultExperiment. A state's start value is bound to the state's start parameter
(``<state>_start``, which our FMUs declare), since tools apply bindings to parameters and inputs
only. A constant signal feeding an input becomes that input's start value
(never set again, it holds).

The experiment is carried as it runs: the DefaultExperiment's start and stop time and, in
the annotation libcosim reads (``osp:FixedStepAlgorithm baseStepSize``, which our importer
reads too), the communication step; each sampled controller's sample-period parameter is
bound to its step (the scenario's own value wins). Every other signal becomes a small
signal-source FMU of its own (signal_fmu.py), a component named like the signal, connected
where the signal fed. Every component's bindings are one ParameterSet name, PARAMETER_SET,
so that Ecos applies them all at `init(parameter_set=...)`. A signal that cannot be written
is refused (ScenarioError naming its line). What SSP 1.0 cannot carry is named in the
warnings: timed scenario events, the ME solver settings (records, plots and expectations
stay in the scenario, silently: they are not part of the system); so is an
exported step beyond a sampled loop's stability bound or a claim's stored coupling margin
(step_checks.py). Written with xml.etree and zipfile only; entries are written in a fixed
order with a fixed timestamp, so the same scenario gives the same bytes.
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
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
for _p, _u in NS.items():
    ET.register_namespace(_p, _u)
_STAMP = (1980, 1, 1, 0, 0, 0)
PARAMETER_SET = "initialValues"    # one name for every component's bindings (Ecos applies one set)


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


def _platforms(paths) -> list[str] | None:
    """The platforms every component FMU has a binary for (FMI 2.0 folders), for the signal
    FMUs: the archive runs where all its FMUs run. None (the build's default) if unknown."""
    from ..fmi.platforms import PLATFORMS
    common = None
    for path in paths:
        try:
            with zipfile.ZipFile(path) as z:
                folders = {n.split("/")[1] for n in z.namelist()
                           if n.startswith("binaries/") and n.count("/") >= 2}
        except (OSError, zipfile.BadZipFile):
            return None
        common = folders if common is None else common & folders
    names = [p.name for p in PLATFORMS.values() if common and p.folder2 in common]
    return names or None


def _signal_sources(plan, h, warnings):
    """{signal: (component name, System, [(link, output name, factor, offset)])} for every
    time-varying signal that feeds an input. The outputs are the signal's elements times the
    first link's unit factor (plus its offset); a further link of the same element with
    another factor gets the ratio as a LinearTransformation. A signal that cannot be carried
    is a ScenarioError naming its line."""
    from ..fmi.units import base_units
    from ..scenario.errors import ScenarioError
    from .signal_fmu import NotExportable, signal_system
    sc = plan.scenario
    by_signal: dict[str, list] = {}
    for ln in plan.links:
        if ln.signal is not None and not isinstance(sc.signals[ln.signal], Constant):
            by_signal.setdefault(ln.signal, []).append(ln)
    taken = set(plan.components)
    out = {}
    units_of = {(cp.name, v.key): v.unit or "" for cp in plan.components.values()
                for v in cp.vars.values()}
    for name, links in by_signal.items():
        sig = sc.signals[name]
        line = sc.signal_lines.get(name, 1)
        for ln in links:
            if ln.dst_type != "Real":
                raise ScenarioError(sc.file, line, f"signals.{name}: feeds the {ln.dst_type} "
                                    f"input of {ln.dst_comp} (line {ln.line}); the SSP export "
                                    "writes signals as Real signal-source FMUs only")
        first = {}
        for ln in links:
            first.setdefault(ln.index, ln)
        gains = [first[j].gain if j in first else 1.0 for j in range(sig.width)]
        offsets = [first[j].offset if j in first else 0.0 for j in range(sig.width)]
        units = []
        for j in range(sig.width):
            u = units_of.get((first[j].dst_comp, first[j].dst_key), "") if j in first else ""
            units.append(u if base_units(u) is not None else "")
        comp = name if name not in taken else f"{name}_signal"
        taken.add(comp)
        try:
            system = signal_system(sig, h, sc.start_time, gains, units, f"signal_{comp}",
                                   sc.stop_time, offsets)
        except NotExportable as e:
            raise ScenarioError(sc.file, line, f"signals.{name}: cannot be exported as a "
                                f"signal-source FMU: {e}") from None
        wired = []
        for ln in links:
            out_name = "y" if sig.width == 1 else f"y[{ln.index + 1}]"
            g0, o0 = gains[ln.index], offsets[ln.index]
            factor = ln.gain / g0 if g0 else 1.0
            offset = ln.offset - factor * o0
            if factor != 1.0 or offset != 0.0:
                warnings.append(f"signal {name!r} feeds {ln.dst_comp} (line {ln.line}) with "
                                "another unit factor than its first input: a "
                                "LinearTransformation there, which fmpy does not apply")
            wired.append((ln, out_name, factor, offset))
        out[name] = (comp, system, wired)
    return out


def ssd_text(plan: Plan, step: float | None = None, margins_root=None
             ) -> tuple[str, dict[str, Path | bytes], list[str]]:
    """(SystemStructure.ssd text, {resource name: FMU path or bytes}, warnings), the
    communication step `step` (default: the scenario's)."""
    from ..margin import period_parameter
    from .step_checks import step_warnings
    sc = plan.scenario
    h = float(sc.step if step is None else step)
    warnings: list[str] = []
    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": sc.name})
    system = ET.SubElement(root, _q("ssd:System"), {"name": sc.name})
    elements = ET.SubElement(system, _q("ssd:Elements"))
    resources: dict[str, Path | bytes] = {}
    units: set[str] = set()
    # constant signals into inputs: start values; other signals: signal-source FMUs
    held: dict[tuple, object] = {}
    for ln in plan.links:
        if ln.signal is not None and isinstance(sc.signals[ln.signal], Constant):
            held[(ln.dst_comp, ln.dst_key)] = float(sc.signals[ln.signal](0.0)[ln.index]) * \
                ln.gain + ln.offset
    sources = _signal_sources(plan, h, warnings)
    fed_by_signal = {(ln.dst_comp, ln.dst_key) for _, _, wired in sources.values()
                     for ln, *_ in wired}
    comp_steps: dict[str, float] = {}
    sampled: dict[str, tuple[str, float]] = {}       # component -> (period parameter, period)

    def parameter_binding(comp, values):
        pb = ET.SubElement(ET.SubElement(comp, _q("ssd:ParameterBindings")),
                           _q("ssd:ParameterBinding"))
        ps = ET.SubElement(ET.SubElement(pb, _q("ssd:ParameterValues")),
                           _q("ssv:ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
        params = ET.SubElement(ps, _q("ssv:Parameters"))
        for v, x in values:
            p = ET.SubElement(params, _q("ssv:Parameter"), {"name": v.name})
            e = _type_elem(p, v, ns="ssv")
            e.set("value", _value(v.type, x))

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
        fed = {ln.dst_key for ln in plan.links if ln.dst_comp == cp.name and ln.src_comp} | \
            {k for c, k in fed_by_signal if c == cp.name}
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
        # its step: the scenario's multiple of the communication step, on the exported one
        ratio = max(1, round((cp.step or sc.step) / sc.step))
        comp_steps[cp.name] = ratio * h
        pname, _ = period_parameter(cp.path)
        if pname:
            own = [x for v, x in values if v.name == pname]
            if own:
                sampled[cp.name] = (pname, float(own[-1]))
            else:
                pv = next((v for v in cp.vars.values() if v.name == pname), None)
                if pv is not None:
                    values.append((pv, comp_steps[cp.name]))
                    sampled[cp.name] = (pname, comp_steps[cp.name])
        if values:
            parameter_binding(comp, values)
        if ratio != 1:
            _osp_annotation(comp, "osp:StepSizeHint", value=_num(comp_steps[cp.name]))
            warnings.append(f"component {cp.name!r} steps every {comp_steps[cp.name]:g} s: "
                            "said in libcosim's StepSizeHint; other tools step it every "
                            f"{h:g} s (its sampled law keeps its period)")
    for name, (cname, sysm, wired) in sources.items():
        from .signal_fmu import build_signal_fmu
        res = f"resources/{sysm.name}.fmu"
        resources[res] = build_signal_fmu(sysm, _platforms(
            [cp.path for cp in plan.components.values()]))
        comp = ET.SubElement(elements, _q("ssd:Component"), {
            "name": cname, "type": "application/x-fmu-sharedlibrary", "source": res,
            "implementation": "CoSimulation"})
        cons = ET.SubElement(comp, _q("ssd:Connectors"))
        for v in sysm.outputs:
            c = ET.SubElement(cons, _q("ssd:Connector"), {"name": v.name, "kind": "output"})
            ET.SubElement(c, _q("ssc:Real"), {"unit": v.unit} if v.unit else {})
            if v.unit:
                units.add(v.unit)
        comp_steps[cname] = h
        pb = [(p, x) for p, x in ((_Par("sample_period"), h),
                                  (_Par("start_time"), sc.start_time))]
        parameter_binding(comp, pb)
    names = {(cp.name, v.key): v.name for cp in plan.components.values()
             for v in cp.vars.values()}
    links = [(ln.src_comp, names[(ln.src_comp, ln.src_key)], ln, ln.gain, ln.offset)
             for ln in plan.links if ln.src_comp is not None]
    links += [(sources[ln.signal][0], out, ln, factor, offset)
              for _, _, wired in sources.values() for ln, out, factor, offset in wired]
    if links:
        conns = ET.SubElement(system, _q("ssd:Connections"))
        for src, src_name, ln, gain, offset in links:
            c = ET.SubElement(conns, _q("ssd:Connection"), {
                "startElement": src, "startConnector": src_name,
                "endElement": ln.dst_comp, "endConnector": names[(ln.dst_comp, ln.dst_key)]})
            if gain != 1.0 or offset != 0.0:
                lt = {"factor": _num(gain)}
                if offset != 0.0:        # a scenario's {connect, factor, offset}
                    lt["offset"] = _num(offset)
                ET.SubElement(c, _q("ssc:LinearTransformation"), lt)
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
    de = ET.SubElement(root, _q("ssd:DefaultExperiment"), {"startTime": _num(sc.start_time),
                                                          "stopTime": _num(sc.stop_time)})
    ET.SubElement(_osp_annotation(de, "osp:Algorithm"), _q("osp:FixedStepAlgorithm"),
                  {"baseStepSize": _num(h)})
    for t, acts, line in plan.events:
        warnings.append(f"event at t = {t:g} s (line {line}: "
                        f"{', '.join(a.text for a in acts)}) is not carried: SSP 1.0 has no "
                        "timed parameter changes")
    if plan.scenario.solver.method and plan.me:
        warnings.append("the solver settings of the model-exchange part are not carried "
                        "(each FMU integrates with its own co-simulation solver)")
    warnings += step_warnings(plan, h, sampled, margins_root)
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode", xml_declaration=False)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n", resources, warnings


class _Par:
    """A Real parameter binding of a signal-source FMU (what _type_elem needs)."""
    type = "Real"
    causality = "parameter"
    unit = "s"

    def __init__(self, name):
        self.name = name


def _osp_annotation(parent, tag, **attrs):
    """<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><tag .../> under
    `parent`: libcosim matches the prefixed names (osp:...) literally."""
    anns = ET.SubElement(parent, _q("ssd:Annotations"))
    ann = ET.SubElement(anns, _q("ssc:Annotation"), {"type": "com.opensimulationplatform"})
    return ET.SubElement(ann, _q(tag), attrs)


def export_ssp(scenario, out_root="results", step: float | None = None
               ) -> tuple[Path, list[str]]:
    """Write results/<name>/<name>.ssp atomically, at communication step `step` (default:
    the scenario's); return its path and the warnings."""
    from ..master import load_plan
    plan = scenario if isinstance(scenario, Plan) else load_plan(scenario)
    text, resources, warnings = ssd_text(plan, step, out_root)
    out = Path(out_root) / plan.scenario.name
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{plan.scenario.name}.ssp"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("SystemStructure.ssd", _STAMP), text.encode("utf-8"),
                   zipfile.ZIP_DEFLATED)
        for name in sorted(resources):
            data = resources[name]
            z.writestr(zipfile.ZipInfo(name, _STAMP),
                       data if isinstance(data, bytes) else data.read_bytes(),
                       zipfile.ZIP_DEFLATED)
    atomic.write_bytes(path, buf.getvalue())      # after a failed write: no half archive left
    return path, warnings
