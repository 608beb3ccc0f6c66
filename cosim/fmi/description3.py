"""modelDescription.xml (FMI 3.0) and sources/buildDescription.xml of an FMU, from a `System`.

The variables, their value references and units are those of the FMI 2.0 description
(`description.variables`): Real becomes Float64, Integer Int32; a derivative names its state by
value reference; ModelStructure lists value references (dependencies from casadi's structural
sparsity, as for 2.0), and the event indicators are variables of their own.
"""
from __future__ import annotations

import casadi as ca

from cosim.modeling import System

from .codegen import CS_MAX_INTERNAL_STEPS, CS_MAX_SAMPLES, sparsity
from .description import (GENERATION_TOOL, LOG_CATEGORIES, _attr, _num, unit_definitions,
                          variables)
from .units import DISPLAY_UNITS

TYPE3 = {"Real": "Float64", "Integer": "Int32"}


def model_description(system: System, token: str) -> str:
    vs = variables(system)
    by_name = {v.name: v for v in vs}
    state_vr = [by_name[s.name].vr for s in system.states]
    der_vr = [by_name[f"der({s.name})"].vr for s in system.states]
    in_vr = [by_name[v.name].vr for v in system.inputs]
    out_vr = [by_name[v.name].vr for v in system.outputs]
    par_vr = [by_name[q.name].vr for q in system.parameters]
    ind_vr = [by_name[f"{e.name}_indicator"].vr for e in system.events]
    cnt_vr = [v.vr for v in vs if v.type == "Integer"]

    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + _attr(
               fmiVersion="3.0", modelName=system.name, instantiationToken=token,
               description=system.description or system.name,
               generationTool=GENERATION_TOOL, variableNamingConvention="structured") + ">"]
    caps = dict(canGetAndSetFMUState="true", canSerializeFMUState="true",
                providesDirectionalDerivatives="true", providesAdjointDerivatives="true")
    out.append(f'  <ModelExchange{_attr(modelIdentifier=system.name, needsCompletedIntegratorStep="true", **caps)}/>')
    out.append(f'  <CoSimulation{_attr(modelIdentifier=system.name, **caps, canHandleVariableCommunicationStepSize="true", maxOutputDerivativeOrder=0, hasEventMode="false", mightReturnEarlyFromDoStep="false" if system.sample_period_parameter else "true", canReturnEarlyAfterIntermediateUpdate="false")}/>')
    out += unit_definitions(vs)
    out.append("  <LogCategories>")
    for name, desc in LOG_CATEGORIES:
        out.append(f"    <Category{_attr(name=name, description=desc)}/>")
    out.append("  </LogCategories>")
    out.append(f'  <DefaultExperiment{_attr(startTime="0.0", stopTime=_num(system.default_stop_time), stepSize=_num(system.default_step))}/>')
    out.append("  <ModelVariables>")
    # the independent variable; its value reference follows the Integers' (c/model.h VR_TIME)
    time_vr = max(v.vr for v in vs) + 1 if vs else 0
    out.append(f'    <Float64{_attr(name="time", valueReference=time_vr, causality="independent", variability="continuous", description="simulation time", unit="s" if any(v.unit == "s" for v in vs) else None)}/>')
    for v in vs:
        attrs = dict(name=v.name, valueReference=v.vr, description=v.description,
                     causality=v.causality, variability=v.variability)
        if v.causality != "parameter" and v.initial is not None:
            attrs["initial"] = v.initial
        if v.type == "Real" and v.unit:
            attrs["unit"] = v.unit
            if v.unit in DISPLAY_UNITS:
                attrs["displayUnit"] = DISPLAY_UNITS[v.unit][0]
        if v.min is not None:
            attrs["min"] = _num(v.min)
        if v.max is not None:
            attrs["max"] = _num(v.max)
        if v.start is not None:
            attrs["start"] = _num(v.start)
        if v.derivative is not None:
            attrs["derivative"] = state_vr[v.derivative - 1]
        out.append(f"    <{TYPE3[v.type]}{_attr(**attrs)}/>")
    out.append("  </ModelVariables>")

    xu = ca.vertcat(system.x, system.u)
    xup = ca.vertcat(system.x, system.u, system.p)
    known_xu = state_vr + in_vr
    known_xup = known_xu + par_vr

    def deps(cols, known):
        return " ".join(str(known[c]) for c in cols)

    def unknown(tag, vr, dep):
        return f'    <{tag} valueReference="{vr}" dependencies="{dep}"/>'

    dep_y = sparsity(system.y, xu)
    dep_f = sparsity(system.xdot, xu)
    init_f = sparsity(system.xdot, xup)
    init_y = sparsity(system.y, xup)
    z = ca.vertcat(*[e.indicator for e in system.events]) if system.events else ca.SX(0, 1)
    dep_z = sparsity(z, xu)
    out.append("  <ModelStructure>")
    out += [unknown("Output", out_vr[i], deps(dep_y[i], known_xu)) for i in range(system.ny)]
    out += [unknown("Output", vr, "") for vr in cnt_vr]
    out += [unknown("ContinuousStateDerivative", der_vr[i], deps(dep_f[i], known_xu))
            for i in range(system.nx)]
    out += [unknown("InitialUnknown", out_vr[i], deps(init_y[i], known_xup))
            for i in range(system.ny)]
    out += [unknown("InitialUnknown", vr, "") for vr in cnt_vr]
    out += [unknown("InitialUnknown", der_vr[i], deps(init_f[i], known_xup))
            for i in range(system.nx)]
    out += [unknown("EventIndicator", ind_vr[i], deps(dep_z[i], known_xu))
            for i in range(len(system.events))]
    out.append("  </ModelStructure>")
    # How Co-Simulation works inside (a sampled law, the work one fmi3DoStep may do).
    out.append("  <Annotations>")
    if system.sample_period_parameter:
        out.append(f'    <Annotation type="{GENERATION_TOOL}"><SampledCoSimulation'
                   f'{_attr(periodParameter=system.sample_period_parameter, maxSamplesPerDoStep=CS_MAX_SAMPLES)}/></Annotation>')
    else:
        out.append(f'    <Annotation type="{GENERATION_TOOL}">'
                   f'<DoStepBudget{_attr(maxInternalStepsPerDoStep=CS_MAX_INTERNAL_STEPS)}/></Annotation>')
    out.append("  </Annotations>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def build_description(system: System, source_files: list[str]) -> str:
    """sources/buildDescription.xml: how another tool compiles the 3.0 binary."""
    files = "\n".join(f'      <SourceFile{_attr(name=f)}/>' for f in source_files)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration{_attr(modelIdentifier=system.name)}>\n'
            f'    <SourceFileSet language="C99">\n'
            f'{files}\n'
            f'      <PreprocessorDefinition name="FMI_VERSION" value="3"/>\n'
            f'    </SourceFileSet>\n'
            f'    <Library name="m"/>\n'
            f'  </BuildConfiguration>\n'
            f'</fmiBuildDescription>\n')
