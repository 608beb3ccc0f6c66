"""The parts of modelDescription.xml that FMI 2.0 and 3.0 write alike: attributes and
numbers, unit definitions, a variable's unit and bounds, log categories, the default
experiment and the inner elements of our tool annotations."""
from __future__ import annotations

import html

from cosim import provenance
from cosim.modeling import System

from .codegen import CS_MAX_INTERNAL_STEPS, CS_MAX_SAMPLES
from .units import BASE_ORDER, DISPLAY_UNITS, base_units
from .variables import Scalar

GENERATION_TOOL = provenance.GENERATION_TOOL
PARAMETER_DERIVATIVES_TOOL = "cosim.sensitivity"
LOG_CATEGORIES = (("logEvents", "state and time events"),
                  ("logStatusWarning", "warnings"),
                  ("logStatusError", "errors (always reported)"),
                  ("logCalls", "function calls"))


def attr(**kw) -> str:
    return "".join(f' {k}="{html.escape(str(v), quote=True)}"' for k, v in kw.items()
                   if v is not None)


def num(v: float) -> str:
    return repr(float(v))


def unit_definitions(vs: list[Scalar]) -> list[str]:
    """<UnitDefinitions> lines: base units, display units."""
    out: list[str] = []
    units = sorted({v.unit for v in vs if v.unit})
    if not units:
        return out
    out.append("  <UnitDefinitions>")
    for u in units:
        b = base_units(u)
        if b is None:
            out.append(f'    <Unit{attr(name=u)}/>')
            continue
        factor, exps = b
        attrs = {k: exps[k] for k in BASE_ORDER if k in exps}
        if factor != 1.0:
            attrs["factor"] = num(factor)
        disp = ""
        if u in DISPLAY_UNITS:
            dname, dfactor = DISPLAY_UNITS[u]
            disp = f"<DisplayUnit{attr(name=dname, factor=num(dfactor))}/>"
        out.append(f'    <Unit{attr(name=u)}><BaseUnit{attr(**attrs)}/>{disp}</Unit>')
    out.append("  </UnitDefinitions>")
    return out


def unit_and_bounds(v: Scalar) -> dict:
    """A variable's unit, display unit, min and max as attributes."""
    out = {}
    if v.type == "float64" and v.unit:
        out["unit"] = v.unit
        if v.unit in DISPLAY_UNITS:
            out["displayUnit"] = DISPLAY_UNITS[v.unit][0]
    if v.min is not None:
        out["min"] = num(v.min)
    if v.max is not None:
        out["max"] = num(v.max)
    return out


def log_categories() -> list[str]:
    return (["  <LogCategories>"]
            + [f"    <Category{attr(name=n, description=d)}/>" for n, d in LOG_CATEGORIES]
            + ["  </LogCategories>"])


def default_experiment(system: System) -> str:
    times = attr(startTime="0.0", stopTime=num(system.default_stop_time),
                 stepSize=num(system.default_step))
    return f"  <DefaultExperiment{times}/>"


def cosimulation_inside(system: System) -> str:
    """How Co-Simulation works inside: a sampled law with its period parameter, or the work
    one step may do before it returns an error."""
    if system.sample_period_parameter:
        sampled = attr(periodParameter=system.sample_period_parameter,
                       maxSamplesPerDoStep=CS_MAX_SAMPLES)
        return f"<SampledCoSimulation{sampled}/>"
    return f'<DoStepBudget{attr(maxInternalStepsPerDoStep=CS_MAX_INTERNAL_STEPS)}/>'


def parameter_derivatives(jacobian: bool = False) -> str:
    """Directional derivatives also take parameters as knowns (exact parameter Jacobians
    for the master's sensitivities, cosim/master/sensitivity.py); `jacobian`: the FMU
    exports the vendor function cosimGetJacobian (c/fmi2_functions.c, fmi3_functions.c;
    an attribute: a 2.0 Tool holds one element)."""
    extra = {"jacobian": "cosimGetJacobian"} if jacobian else {}
    return f'<ParameterDerivatives{attr(knowns="parameters", **extra)}/>'
