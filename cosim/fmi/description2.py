"""The FMI 2.0 writer: modelDescription.xml from the version-free variables (variables.py).

2.0 has scalars only: every element of the list is a ScalarVariable (float64 is Real,
int32 Integer), at its 1-based index in ModelVariables; ModelStructure lists indices.
The event indicators show as locals (numberOfEventIndicators counts them).
"""
from __future__ import annotations

from cosim import provenance
from cosim.modeling import System

from .mdxml import (GENERATION_TOOL, PARAMETER_DERIVATIVES_TOOL, attr, cosimulation_inside,
                    default_experiment, log_categories, num, parameter_derivatives,
                    unit_and_bounds, unit_definitions)
from . import codegen
from .variables import ModelVariables

TYPE = {"float64": "Real", "int32": "Integer"}


def model_description(ml: ModelVariables, system: System, guid: str,
                      source_files: list[str]) -> str:
    index = {v.vr: i for i, v in enumerate(ml.scalars, start=1)}
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + attr(
               fmiVersion="2.0", modelName=system.name, guid=guid,
               description=system.description or system.name,
               generationTool=GENERATION_TOOL, variableNamingConvention="structured",
               numberOfEventIndicators=len(ml.indicators)) + ">"]
    caps = dict(canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                providesDirectionalDerivative="true", canNotUseMemoryManagementFunctions="true")
    files = "".join(f'<File name="{f}"/>' for f in source_files)
    out.append(f'  <ModelExchange{attr(modelIdentifier=system.name, **caps)}>')
    out.append(f"    <SourceFiles>{files}</SourceFiles>")
    out.append("  </ModelExchange>")
    out.append(f'  <CoSimulation{attr(modelIdentifier=system.name, canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false", maxOutputDerivativeOrder=0, **caps)}>')
    out.append(f"    <SourceFiles>{files}</SourceFiles>")
    out.append("  </CoSimulation>")
    out += unit_definitions(ml.scalars)
    out += log_categories()
    out.append(default_experiment(system))
    # a Tool element holds one child in the FMI 2.0 schema, hence a Tool for each
    out.append("  <VendorAnnotations>")
    out.append(f'    <Tool name="{GENERATION_TOOL}">{cosimulation_inside(system)}</Tool>')
    pd = parameter_derivatives(codegen.has_jacobian(system))
    out.append(f'    <Tool name="{PARAMETER_DERIVATIVES_TOOL}">{pd}</Tool>')
    prov = provenance.of_system(system)
    if prov:
        out.append(f'    <Tool name="{provenance.TOOL}">{provenance.annotation(prov)}</Tool>')
    out.append("  </VendorAnnotations>")
    out.append("  <ModelVariables>")
    for i, v in enumerate(ml.scalars, start=1):
        out.append(f"    <!-- index {i} -->")
        out.append("    <ScalarVariable" + attr(
            name=v.name, valueReference=v.vr, description=v.description,
            causality=v.causality, variability=v.variability, initial=v.initial) + ">")
        inner = unit_and_bounds(v)
        if v.start is not None:
            inner["start"] = num(v.start)
        if v.derivative_of is not None:
            inner["derivative"] = index[ml.states[v.derivative_of].vr]
        out.append(f"      <{TYPE[v.type]}{attr(**inner)}/>")
        out.append("    </ScalarVariable>")
    out.append("  </ModelVariables>")

    def unknown(v, deps=()):
        dep = " ".join(str(index[k.vr]) for k in deps)
        return f'      <Unknown index="{index[v.vr]}" dependencies="{dep}"/>'

    out.append("  <ModelStructure>")
    if ml.outputs or ml.counters:
        out.append("    <Outputs>")
        out += [unknown(v, d) for v, d in zip(ml.outputs, ml.output_deps)]
        out += [unknown(v) for v in ml.counters]
        out.append("    </Outputs>")
    if ml.states:
        out.append("    <Derivatives>")
        out += [unknown(v, d) for v, d in zip(ml.derivatives, ml.derivative_deps)]
        out.append("    </Derivatives>")
    if ml.states or ml.outputs or ml.counters:
        out.append("    <InitialUnknowns>")
        out += [unknown(v, d) for v, d in zip(ml.derivatives, ml.initial_derivative_deps)]
        out += [unknown(v, d) for v, d in zip(ml.outputs, ml.initial_output_deps)]
        out += [unknown(v) for v in ml.counters]
        out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def extra_sources(system: System, source_files: list[str]) -> dict[str, str]:
    """No build description beside the sources in 2.0 (buildDescription.txt says it)."""
    return {}
