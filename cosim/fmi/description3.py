"""modelDescription.xml (FMI 3.0) and sources/buildDescription.xml of an FMU, from a `System`.

The variables, their value references and units are those of the FMI 2.0 description
(`description.variables`): Real becomes Float64, Integer Int32; a derivative names its state by
value reference; ModelStructure lists value references (dependencies from casadi's structural
sparsity, as for 2.0), and the event indicators are variables of their own.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca

from cosim.modeling import System

from .codegen import CS_MAX_INTERNAL_STEPS, CS_MAX_SAMPLES, sparsity
from .description import (GENERATION_TOOL, LOG_CATEGORIES, ScalarVariable, _attr, _num,
                          unit_definitions, variables)
from .units import DISPLAY_UNITS

TYPE3 = {"Real": "Float64", "Integer": "Int32"}
_ELEMENT = re.compile(r"^(.+)\[(\d+)\]$")


@dataclass
class Variable3:
    """A 3.0 variable: a scalar, or a 1-D array whose elements are the 2.0 scalars
    name[1..n] (consecutive value references; the array has the first one's)."""
    head: ScalarVariable
    name: str
    elements: list[ScalarVariable]

    @property
    def vr(self) -> int:
        return self.head.vr


def variables3(system: System) -> list[Variable3]:
    """The 2.0 variables; in a controller (a System with a sample period), inputs and outputs
    named r[1..n], u[1..m] (every element one unit) joined into 1-D arrays.

    A plant keeps scalars: casadi 3.8's FMI 3.0 import passes one value per value reference
    as nValues, so it cannot read an array input (u of the plant)."""
    out: list[Variable3] = []
    if not system.sample_period_parameter:
        return [Variable3(v, v.name, []) for v in variables(system)]
    for v in variables(system):
        m = _ELEMENT.match(v.name)
        if m and v.causality in ("input", "output") and v.type == "Real" and v.min is None \
                and v.max is None:
            base, k = m.group(1), int(m.group(2))
            last = out[-1] if out else None
            if last and last.name == base and len(last.elements) + 1 == k and \
                    last.elements[-1].vr + 1 == v.vr and all(
                        getattr(last.head, a) == getattr(v, a)
                        for a in ("causality", "variability", "initial", "unit")):
                last.elements.append(v)
                continue
            if k == 1:
                out.append(Variable3(v, base, [v]))
                continue
        out.append(Variable3(v, v.name, []))
    # an array only if it holds every element of that name (mixed units, e.g. a plant's state
    # vector of angles and rates, stay scalars: a 3.0 array has one unit)
    seen: dict[str, int] = {}
    for v in variables(system):
        m = _ELEMENT.match(v.name)
        if m:
            seen[m.group(1)] = seen.get(m.group(1), 0) + 1
    final: list[Variable3] = []
    for w in out:
        if w.elements and len(w.elements) != seen.get(w.name):
            final += [Variable3(e, e.name, []) for e in w.elements]
        else:
            final.append(w)
    return final


def array_lengths(system: System) -> dict[int, int]:
    """{value reference of a 2.0 Real: its 3.0 length (1 scalar, n array head, 0 element)}."""
    n = {}
    for w in variables3(system):
        if w.elements:
            n[w.vr] = len(w.elements)
            for e in w.elements[1:]:
                n[e.vr] = 0
        else:
            n[w.vr] = 1
    return n


def model_description(system: System, token: str) -> str:
    vs = variables(system)
    vs3 = variables3(system)
    # a 2.0 Real's value reference -> the 3.0 variable holding it (itself, or its array)
    owner = {e.vr: w.vr for w in vs3 for e in (w.elements or [w.head])}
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
    for w in vs3:
        v = w.head
        attrs = dict(name=w.name, valueReference=v.vr, description=v.description,
                     causality=v.causality, variability=v.variability)
        if w.elements:
            attrs["description"] = "; ".join(f"[{i}] {e.description}"
                                             for i, e in enumerate(w.elements, start=1))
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
            attrs["start"] = " ".join(_num(e.start) for e in w.elements) if w.elements \
                else _num(v.start)
        if v.derivative is not None:
            attrs["derivative"] = state_vr[v.derivative - 1]
        if w.elements:
            out.append(f"    <{TYPE3[v.type]}{_attr(**attrs)}>")
            out.append(f'      <Dimension start="{len(w.elements)}"/>')
            out.append(f"    </{TYPE3[v.type]}>")
        else:
            out.append(f"    <{TYPE3[v.type]}{_attr(**attrs)}/>")
    out.append("  </ModelVariables>")

    xu = ca.vertcat(system.x, system.u)
    xup = ca.vertcat(system.x, system.u, system.p)
    known_xu = state_vr + in_vr
    known_xup = known_xu + par_vr

    def deps(cols, known):
        """Dependencies on 3.0 variables (an array once, whichever elements)."""
        got = []
        for c in cols:
            vr = owner.get(known[c], known[c])
            if vr not in got:
                got.append(vr)
        return " ".join(str(vr) for vr in got)

    def unknown(tag, vr, dep):
        return f'    <{tag} valueReference="{vr}" dependencies="{dep}"/>'

    dep_y = sparsity(system.y, xu)
    dep_f = sparsity(system.xdot, xu)
    init_f = sparsity(system.xdot, xup)
    init_y = sparsity(system.y, xup)
    z = ca.vertcat(*[e.indicator for e in system.events]) if system.events else ca.SX(0, 1)
    dep_z = sparsity(z, xu)
    out.append("  <ModelStructure>")
    out_arrays = _merge(out_vr, dep_y, owner)
    out += [unknown("Output", vr, deps(cols, known_xu)) for vr, cols in out_arrays]
    out += [unknown("Output", vr, "") for vr in cnt_vr]
    out += [unknown("ContinuousStateDerivative", der_vr[i], deps(dep_f[i], known_xu))
            for i in range(system.nx)]
    out += [unknown("InitialUnknown", vr, deps(cols, known_xup))
            for vr, cols in _merge(out_vr, init_y, owner)]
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


def _merge(vrs, dep_lists, owner):
    """One (3.0 value reference, columns) per 3.0 variable: an array's elements' unioned."""
    merged: dict[int, list[int]] = {}
    for vr, cols in zip(vrs, dep_lists):
        acc = merged.setdefault(owner.get(vr, vr), [])
        acc += [c for c in cols if c not in acc]
    return [(vr, sorted(cols)) for vr, cols in merged.items()]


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
