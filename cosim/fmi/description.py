"""modelDescription.xml and the documentation page of an FMU, from a `System`.

Variable order (and so the 1-based indices used by ModelStructure) follows the value-reference
layout of c/model.h: states, derivatives, inputs, outputs, parameters, the states' start
parameters (all Real, so a Real's
value reference is its index - 1), then the Integer event counters, whose value references
follow the last Real's (each type its own range).
"""
from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass

import casadi as ca

from cosim.modeling import ModelError, System

from .codegen import CS_MAX_INTERNAL_STEPS, CS_MAX_SAMPLES, sparsity
from .units import BASE_ORDER, DISPLAY_UNITS, base_units, per_second

from cosim import provenance as _provenance

GENERATION_TOOL = _provenance.GENERATION_TOOL
LOG_CATEGORIES = (("logEvents", "state and time events"),
                  ("logStatusWarning", "warnings"),
                  ("logStatusError", "errors (always reported)"),
                  ("logCalls", "function calls"))


@dataclass
class ScalarVariable:
    name: str
    type: str              # "Real" or "Integer"
    vr: int
    causality: str
    variability: str
    initial: str | None
    description: str
    unit: str = ""
    start: float | None = None
    derivative: int | None = None  # 1-based index of the state, for der(x)
    min: float | None = None       # parameters: the bounds fmi2SetReal enforces; inputs:
    max: float | None = None       # the range the equations clamp to; outputs: the range


PARAMETER_DERIVATIVES_TOOL = "cosim.sensitivity"


def derivative_unit(unit: str) -> str:
    """Unit of d/dt of a quantity in `unit`: "rad" -> "rad/s", "rad/s" -> "rad/s2"."""
    return per_second(unit)


def start_parameter_name(state: str) -> str:
    """"theta" -> "theta_start", "e[2]" -> "e_start[2]" (a valid structured name)."""
    base, bracket, index = state.partition("[")
    return f"{base}_start{bracket}{index}"


def variables(system: System) -> list[ScalarVariable]:
    vs: list[ScalarVariable] = []
    vr = 0
    for s in system.states:
        vs.append(ScalarVariable(s.name, "Real", vr, "local", "continuous", "exact",
                                 s.description or s.name, s.unit, s.start))
        vr += 1
    for i, s in enumerate(system.states, start=1):
        vs.append(ScalarVariable(f"der({s.name})", "Real", vr, "local", "continuous",
                                 "calculated", f"time derivative of {s.name}",
                                 derivative_unit(s.unit), derivative=i))
        vr += 1
    for v in system.inputs:
        vs.append(ScalarVariable(v.name, "Real", vr, "input", "continuous", None,
                                 v.description or v.name, v.unit, v.start,
                                 min=v.min, max=v.max))
        vr += 1
    for v in system.outputs:
        vs.append(ScalarVariable(v.name, "Real", vr, "output", "continuous", "calculated",
                                 v.description or v.name, v.unit, min=v.min, max=v.max))
        vr += 1
    for q in system.parameters:
        desc = q.description or q.name
        lo = q.min
        if lo is not None and q.min_exclusive:
            # FMI 2.0 bounds are inclusive: "> m" is ">= the next double above m"
            lo = math.nextafter(lo, math.inf)
        vs.append(ScalarVariable(q.name, "Real", vr, "parameter",
                                 "tunable" if q.tunable else "fixed", "exact", desc, q.unit,
                                 q.value, min=lo, max=q.max))
        vr += 1
    # The states' initial values as parameters: SSP tools bind values to parameters and
    # inputs only (libcosim), so a state's start is reachable there through its parameter.
    taken = {v.name for v in vs}
    for s in system.states:
        name = start_parameter_name(s.name)
        if name in taken:
            raise ModelError(f"{system.name}: the start parameter {name!r} of state {s.name!r} "
                             "has the name of another variable; rename one of them")
        vs.append(ScalarVariable(name, "Real", vr, "parameter", "fixed", "exact",
                                 f"initial value of state {s.name} (setting it before "
                                 "initialisation sets the state)", s.unit, s.start))
        vr += 1
    # The event indicators (FMI 3.0 declares them as variables; 2.0 shows them as locals).
    for e in system.events:
        vs.append(ScalarVariable(f"{e.name}_indicator", "Real", vr, "local", "continuous",
                                 "calculated", f"event indicator of {e.name}: the event fires "
                                 "when it crosses zero"
                                 + {1: " upwards", -1: " downwards"}.get(int(e.direction), "")))
        vr += 1
    # Integers get their own value references, after the last Real's: FMI 2.0 allows types
    # to share numbers, but importers that key variables by number alone (casadi) then mix
    # an event counter up with a Real.
    for k, e in enumerate(list(system.events) + list(system.time_events)):
        vs.append(ScalarVariable(f"{e.name}_count", "Integer", vr + k, "output", "discrete",
                                 "calculated", f"number of {e.name} events so far"
                                 + (f" ({e.description})" if e.description else "")))
    return vs


def unit_definitions(vs: list[ScalarVariable]) -> list[str]:
    """<UnitDefinitions> lines (the same in FMI 2.0 and 3.0): base units, display units."""
    out: list[str] = []
    units = sorted({v.unit for v in vs if v.unit})
    if not units:
        return out
    out.append("  <UnitDefinitions>")
    for u in units:
        b = base_units(u)
        if b is None:
            out.append(f'    <Unit{_attr(name=u)}/>')
            continue
        factor, exps = b
        attrs = {k: exps[k] for k in BASE_ORDER if k in exps}
        if factor != 1.0:
            attrs["factor"] = _num(factor)
        disp = ""
        if u in DISPLAY_UNITS:
            dname, dfactor = DISPLAY_UNITS[u]
            disp = f"<DisplayUnit{_attr(name=dname, factor=_num(dfactor))}/>"
        out.append(f'    <Unit{_attr(name=u)}><BaseUnit{_attr(**attrs)}/>{disp}</Unit>')
    out.append("  </UnitDefinitions>")
    return out


def _num(v: float) -> str:
    return repr(float(v))


def unit_and_bounds(v: ScalarVariable) -> dict:
    """A variable's unit, display unit, min and max as attributes (FMI 2.0 and 3.0 alike)."""
    out = {}
    if v.type == "Real" and v.unit:
        out["unit"] = v.unit
        if v.unit in DISPLAY_UNITS:
            out["displayUnit"] = DISPLAY_UNITS[v.unit][0]
    if v.min is not None:
        out["min"] = _num(v.min)
    if v.max is not None:
        out["max"] = _num(v.max)
    return out


def _attr(**kw) -> str:
    return "".join(f' {k}="{html.escape(str(v), quote=True)}"' for k, v in kw.items()
                   if v is not None)


def model_description(system: System, guid: str, source_files: list[str]) -> str:
    vs = variables(system)
    nx, nu, ny, np_ = system.nx, system.nu, system.ny, system.np
    ne = len(system.events)
    idx_state, idx_der = 1, 1 + nx
    idx_in, idx_out, idx_par = 1 + 2 * nx, 1 + 2 * nx + nu, 1 + 2 * nx + nu + ny
    idx_cnt = idx_par + np_ + nx + ne      # after the start parameters and the indicators

    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<fmiModelDescription" + _attr(
               fmiVersion="2.0", modelName=system.name, guid=guid,
               description=system.description or system.name,
               generationTool=GENERATION_TOOL, variableNamingConvention="structured",
               numberOfEventIndicators=ne) + ">"]
    caps = dict(canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                providesDirectionalDerivative="true", canNotUseMemoryManagementFunctions="true")
    files = "".join(f'<File name="{f}"/>' for f in source_files)
    out.append(f'  <ModelExchange{_attr(modelIdentifier=system.name, **caps)}>')
    out.append(f"    <SourceFiles>{files}</SourceFiles>")
    out.append("  </ModelExchange>")
    out.append(f'  <CoSimulation{_attr(modelIdentifier=system.name, canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false", maxOutputDerivativeOrder=0, **caps)}>')
    out.append(f"    <SourceFiles>{files}</SourceFiles>")
    out.append("  </CoSimulation>")

    out += unit_definitions(vs)
    out.append("  <LogCategories>")
    for name, desc in LOG_CATEGORIES:
        out.append(f"    <Category{_attr(name=name, description=desc)}/>")
    out.append("  </LogCategories>")
    out.append(f'  <DefaultExperiment{_attr(startTime="0.0", stopTime=_num(system.default_stop_time), stepSize=_num(system.default_step))}/>')

    # Tells a master how Co-Simulation works inside: a sampled law with this period
    # parameter, and the work one fmi2DoStep may do before it returns fmi2Error.
    out.append("  <VendorAnnotations>")
    if system.sample_period_parameter:
        out.append(f'    <Tool name="{GENERATION_TOOL}"><SampledCoSimulation'
                   f'{_attr(periodParameter=system.sample_period_parameter, maxSamplesPerDoStep=CS_MAX_SAMPLES)}/></Tool>')
    else:
        out.append(f'    <Tool name="{GENERATION_TOOL}">'
                   f'<DoStepBudget{_attr(maxInternalStepsPerDoStep=CS_MAX_INTERNAL_STEPS)}/></Tool>')
    # fmi2GetDirectionalDerivative also takes parameters as knowns (exact parameter
    # Jacobians for the master's sensitivities, cosim/master/sensitivity.py); a Tool element
    # holds one child in the FMI 2.0 schema, hence a second Tool
    out.append(f'    <Tool name="{PARAMETER_DERIVATIVES_TOOL}"><ParameterDerivatives'
               f'{_attr(knowns="parameters")}/></Tool>')
    prov = _provenance.of_system(system)
    if prov:                    # a tool entry of its own: FMI 2.0 allows one element in each
        out.append(f'    <Tool name="{_provenance.TOOL}">{_provenance.annotation(prov)}</Tool>')
    out.append("  </VendorAnnotations>")
    out.append("  <ModelVariables>")
    for i, v in enumerate(vs, start=1):
        out.append(f"    <!-- index {i} -->")
        out.append("    <ScalarVariable" + _attr(
            name=v.name, valueReference=v.vr, description=v.description,
            causality=v.causality, variability=v.variability, initial=v.initial) + ">")
        inner = unit_and_bounds(v)
        if v.start is not None:
            inner["start"] = _num(v.start)
        if v.derivative is not None:
            inner["derivative"] = v.derivative
        out.append(f"      <{v.type}{_attr(**inner)}/>")
        out.append("    </ScalarVariable>")
    out.append("  </ModelVariables>")

    # Dependencies from casadi's structural sparsity.
    xu = ca.vertcat(system.x, system.u)
    xup = ca.vertcat(system.x, system.u, system.p)
    known_xu = [idx_state + i for i in range(nx)] + [idx_in + i for i in range(nu)]
    known_xup = known_xu + [idx_par + i for i in range(np_)]

    def deps(cols, known):
        return " ".join(str(known[c]) for c in cols)

    out.append("  <ModelStructure>")
    dep_y = sparsity(system.y, xu)
    dep_f = sparsity(system.xdot, xu)
    n_counts = ne + len(system.time_events)
    if ny or n_counts:
        out.append("    <Outputs>")
        for i in range(ny):
            out.append(f'      <Unknown index="{idx_out + i}" dependencies="{deps(dep_y[i], known_xu)}"/>')
        for k in range(n_counts):
            out.append(f'      <Unknown index="{idx_cnt + k}" dependencies=""/>')
        out.append("    </Outputs>")
    if nx:
        out.append("    <Derivatives>")
        for i in range(nx):
            out.append(f'      <Unknown index="{idx_der + i}" dependencies="{deps(dep_f[i], known_xu)}"/>')
        out.append("    </Derivatives>")
    init_f = sparsity(system.xdot, xup)
    init_y = sparsity(system.y, xup)
    if nx or ny or n_counts:
        out.append("    <InitialUnknowns>")
        for i in range(nx):
            out.append(f'      <Unknown index="{idx_der + i}" dependencies="{deps(init_f[i], known_xup)}"/>')
        for i in range(ny):
            out.append(f'      <Unknown index="{idx_out + i}" dependencies="{deps(init_y[i], known_xup)}"/>')
        for k in range(n_counts):
            out.append(f'      <Unknown index="{idx_cnt + k}" dependencies=""/>')
        out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def documentation(system: System, fmi: int = 2) -> str:
    """documentation/index.html: the variable and parameter table."""
    e = html.escape
    rows = []
    for v in variables(system):
        start = "" if v.start is None else _num(v.start)
        rows.append(f"<tr><td><code>{e(v.name)}</code></td><td>{v.vr}</td><td>{v.type}</td>"
                    f"<td>{v.causality}</td><td>{v.variability}</td><td>{e(v.unit)}</td>"
                    f"<td>{start}</td><td>{e(v.description)}</td></tr>")
    bounds = []
    for q in system.parameters:
        lo = "" if q.min is None else (">" if q.min_exclusive else ">=") + f" {q.min:g}"
        hi = "" if q.max is None else f"<= {q.max:g}"
        if lo or hi:
            bounds.append(f"<li><code>{e(q.name)}</code> {e(lo)} {e(hi)}</li>")
    sampled = ""
    if system.sample_period_parameter:
        sampled = (f"<p>Co-Simulation runs the law sampled with period "
                   f"<code>{e(system.sample_period_parameter)}</code> (zero-order hold; states "
                   f"advanced by x += Ts&middot;f once per sample). Model Exchange exposes the "
                   f"continuous law.</p>")
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{e(system.name)}</title></head><body>
<h1>{e(system.name)}</h1>
<p>{e(system.description)}</p>
<p>FMI {fmi}.0 Model Exchange and Co-Simulation FMU generated by {GENERATION_TOOL} from a casadi
model. Co-Simulation integrates with an embedded adaptive Dormand&ndash;Prince 5(4) method
(rtol 1e-10, atol 1e-12, no step-size memory across communication steps); state events are
located to 1e-12 s, time events are hit exactly. One fmi2DoStep takes at most
{CS_MAX_INTERNAL_STEPS} internal steps (accepted or rejected; a sampled law at most
{CS_MAX_SAMPLES} samples) and returns fmi2Error past that. Tunable parameters may change in event mode
(Model Exchange) or between steps (Co-Simulation); values outside their bounds are refused with
fmi2Error.</p>
{sampled}
<h2>Variables</h2>
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>name</th><th>value reference</th><th>type</th><th>causality</th><th>variability</th>
<th>unit</th><th>start</th><th>description</th></tr>
{chr(10).join(rows)}
</table>
<h2>Parameter bounds</h2>
<ul>{''.join(bounds) or '<li>none</li>'}</ul>
</body></html>
"""
