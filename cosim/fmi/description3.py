"""The FMI 3.0 writer: modelDescription.xml and sources/buildDescription.xml from the
version-free variables (variables.py).

float64 is Float64, int32 Int32; arrays as the list groups them (`Dimension` elements, start
values row by row, an element renamed from its scalar name carries that name in an
annotation so scenarios written for the 2.0 FMU find it); `time` is the independent
variable after every other reference; a derivative names its state's variable by value
reference; ModelStructure lists value references, an array's dependencies the union of its
elements'; the event indicators are EventIndicators.
"""
from __future__ import annotations

from cosim import provenance
from cosim.modeling import System

from .mdxml import (GENERATION_TOOL, PARAMETER_DERIVATIVES_TOOL, attr, cosimulation_inside,
                    default_experiment, log_categories, num, parameter_derivatives,
                    unit_and_bounds, unit_definitions)
from . import codegen
from .variables import ModelVariables, Scalar, Variable

TYPE = {"float64": "Float64", "int32": "Int32"}


def model_description(ml: ModelVariables, system: System, token: str,
                      source_files: list[str]) -> str:
    owner = ml.owners()
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + attr(
               fmiVersion="3.0", modelName=system.name, instantiationToken=token,
               description=system.description or system.name,
               generationTool=GENERATION_TOOL, variableNamingConvention="structured") + ">"]
    caps = dict(canGetAndSetFMUState="true", canSerializeFMUState="true",
                providesDirectionalDerivatives="true", providesAdjointDerivatives="true")
    out.append(f'  <ModelExchange{attr(modelIdentifier=system.name, needsCompletedIntegratorStep="true", **caps)}/>')
    out.append(f'  <CoSimulation{attr(modelIdentifier=system.name, **caps, canHandleVariableCommunicationStepSize="true", maxOutputDerivativeOrder=0, hasEventMode="false", mightReturnEarlyFromDoStep="false" if system.sample_period_parameter else "true", canReturnEarlyAfterIntermediateUpdate="false")}/>')
    out += unit_definitions(ml.scalars)
    out += log_categories()
    out.append(default_experiment(system))
    out.append("  <ModelVariables>")
    out.append(f'    <Float64{attr(name="time", valueReference=ml.time_vr, causality="independent", variability="continuous", description="simulation time", unit="s" if any(v.unit == "s" for v in ml.scalars) else None)}/>')
    for w in ml.variables:
        out += _variable_xml(w, owner, ml)
    out.append("  </ModelVariables>")

    def deps(known: list[Scalar]) -> str:
        """Dependencies on variables (an array once, whichever elements)."""
        got = []
        for k in known:
            if owner[k.vr].vr not in got:
                got.append(owner[k.vr].vr)
        return " ".join(map(str, got))

    def unknown(tag, vr, known=()):
        return f'    <{tag} valueReference="{vr}" dependencies="{deps(known)}"/>'

    def merged(scalars, dep_lists):
        """One (value reference, knowns) per variable: an array's elements' unioned."""
        acc: dict[int, dict[int, Scalar]] = {}
        for v, known in zip(scalars, dep_lists):
            acc.setdefault(owner[v.vr].vr, {}).update({k.vr: k for k in known})
        return [(vr, [ks[r] for r in sorted(ks)]) for vr, ks in acc.items()]

    # derivatives in the description's state order (arrays flattened)
    ders = [w for w in ml.variables if w.head.derivative_of is not None]
    cont = merged([e for w in ders for e in w.elements],
                  [ml.derivative_deps[e.derivative_of] for w in ders for e in w.elements])
    init = merged([e for w in ders for e in w.elements],
                  [ml.initial_derivative_deps[e.derivative_of] for w in ders for e in w.elements])
    out.append("  <ModelStructure>")
    out += [unknown("Output", vr, k) for vr, k in merged(ml.outputs, ml.output_deps)]
    out += [unknown("Output", v.vr) for v in ml.counters]
    out += [unknown("ContinuousStateDerivative", vr, k) for vr, k in cont]
    out += [unknown("InitialUnknown", vr, k)
            for vr, k in merged(ml.outputs, ml.initial_output_deps)]
    out += [unknown("InitialUnknown", v.vr) for v in ml.counters]
    out += [unknown("InitialUnknown", vr, k) for vr, k in init]
    out += [unknown("EventIndicator", v.vr, k) for v, k in zip(ml.indicators, ml.indicator_deps)]
    out.append("  </ModelStructure>")
    out.append("  <Annotations>")
    out.append(f'    <Annotation type="{GENERATION_TOOL}">{cosimulation_inside(system)}'
               '</Annotation>')
    # fmi3GetDirectionalDerivative also takes parameters as knowns, as the 2.0 FMU does
    pd = parameter_derivatives(codegen.has_jacobian(system))
    out.append(f'    <Annotation type="{PARAMETER_DERIVATIVES_TOOL}">{pd}'
               '</Annotation>')
    prov = provenance.of_system(system)
    if prov:
        out.append(f'    <Annotation type="{provenance.TOOL}">{provenance.annotation(prov)}'
                   '</Annotation>')
    out.append("  </Annotations>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _variable_xml(w: Variable, owner: dict[int, Variable], ml: ModelVariables) -> list[str]:
    v = w.head
    attrs = dict(name=w.name, valueReference=v.vr, description=v.description,
                 causality=v.causality, variability=v.variability)
    names = w.element_names()
    renamed = [e.name for e in w.elements] != names
    if w.dims:
        attrs["description"] = "; ".join(
            f"{n}{' = ' + e.name if renamed else ''}: {e.description}"
            for n, e in zip(names, w.elements))
    if v.causality != "parameter" and v.initial is not None:
        attrs["initial"] = v.initial
    attrs.update(unit_and_bounds(v))
    if v.start is not None:
        attrs["start"] = " ".join(num(e.start) for e in w.elements)
    if v.derivative_of is not None:
        attrs["derivative"] = owner[ml.states[v.derivative_of].vr].vr
    tag = TYPE[v.type]
    if not w.dims:
        return [f"    <{tag}{attr(**attrs)}/>"]
    lines = [f"    <{tag}{attr(**attrs)}>"]
    if renamed:
        lines.append(f'      <Annotations><Annotation type="{GENERATION_TOOL}">'
                     f'<Elements{attr(names=" ".join(e.name for e in w.elements))}/>'
                     f'</Annotation></Annotations>')
    lines += [f'      <Dimension start="{d}"/>' for d in w.dims]
    lines.append(f"    </{tag}>")
    return lines


def extra_sources(system: System, source_files: list[str]) -> dict[str, str]:
    """sources/buildDescription.xml: how another tool compiles the binary."""
    files = "\n".join(f'      <SourceFile{attr(name=f)}/>' for f in source_files)
    return {"buildDescription.xml":
            f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration{attr(modelIdentifier=system.name)}>\n'
            f'    <SourceFileSet language="C99">\n'
            f'{files}\n'
            f'    </SourceFileSet>\n'
            f'    <Library name="m"/>\n'
            f'  </BuildConfiguration>\n'
            f'</fmiBuildDescription>\n'}
