"""modelDescription.xml (FMI 3.0) and sources/buildDescription.xml of an FMU, from a `System`.

The variables, their value references and units are those of the FMI 2.0 description
(`description.variables`): Real becomes Float64, Integer Int32; a derivative names its state by
value reference; ModelStructure lists value references (dependencies from casadi's structural
sparsity, as for 2.0), and the event indicators are variables of their own.

Arrays (`layout`): the 2.0 scalars of one vector become one Float64 array when they share one
unit, causality, variability and bounds (an FMI 3.0 array has one of each): named vectors
`name[k]` / `name[i,j]` with every index present (1-D, or a row-major matrix), and the vectors a
model declares in `System.vectors` (trlm: `q` = th1..th3). A state array brings its
derivatives `der(name)` and start parameters `name_start` along. Everything else, and any
vector whose elements differ in unit (a plant's state or output vector x mixes m, rad, m/s,
rad/s), stays scalar. An array has the value reference of its first element; the binary maps
it to the 2.0 references of its elements (model.c: V3_LEN, V3_OFF, V3_ELEM), and its state
vector follows ModelStructure's ContinuousStateDerivative order (X3_ORDER).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from itertools import product

import casadi as ca

from cosim import provenance
from cosim.modeling import ModelError, System

from .codegen import CS_MAX_INTERNAL_STEPS, CS_MAX_SAMPLES, sparsity
from .description import (GENERATION_TOOL, LOG_CATEGORIES, ScalarVariable, _attr, _num,
                          start_parameter_name, unit_and_bounds, unit_definitions, variables)

TYPE3 = {"Real": "Float64", "Integer": "Int32"}
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+(?:,\d+)?)\]$")
_SAME = ("type", "causality", "variability", "initial", "unit", "min", "max")


@dataclass
class Variable3:
    """A 3.0 variable: a scalar (one element, no dims) or an array of the 2.0 scalars
    `elements` (row-major) with dimensions `dims`; it has its first element's value reference."""
    name: str
    elements: list[ScalarVariable]
    dims: tuple[int, ...] = ()

    @property
    def head(self) -> ScalarVariable:
        return self.elements[0]

    @property
    def vr(self) -> int:
        return self.head.vr

    def element_names(self) -> list[str]:
        """The structured names of the elements as 3.0 tools write them (q[1], K[1,2])."""
        if not self.dims:
            return [self.name]
        return [f"{self.name}[{','.join(map(str, ix))}]"
                for ix in product(*[range(1, d + 1) for d in self.dims])]


def _uniform(elems: list[ScalarVariable]) -> str | None:
    """Why these 2.0 scalars cannot be one 3.0 array, or None."""
    for a in _SAME:
        vals = {getattr(e, a) for e in elems}
        if len(vals) > 1:
            return f"their {a}s differ ({', '.join(sorted(map(str, vals)))})"
    return None


def _indexed_groups(vs: list[ScalarVariable], taken: set[str]):
    """Named vectors name[k] / name[i,j] whose index set is complete: (name, dims, elements)."""
    found: dict[str, list[tuple[tuple[int, ...], ScalarVariable]]] = {}
    for v in vs:
        m = _INDEXED.match(v.name)
        if m and v.name not in taken and v.derivative is None:
            found.setdefault(m.group(1), []).append(
                (tuple(int(i) for i in m.group(2).split(",")), v))
    for base, items in found.items():
        idx = [ix for ix, _ in items]
        if len({len(ix) for ix in idx}) != 1:
            continue
        dims = tuple(max(ix[d] for ix in idx) for d in range(len(idx[0])))
        full = set(product(*[range(1, d + 1) for d in dims]))
        if set(idx) != full or len(idx) != len(full):
            continue                       # e.g. r_int[2] alone: no r_int[1]
        yield base, dims, [v for _, v in sorted(items, key=lambda t: t[0])]


def variables3(system: System, arrays: bool = True) -> list[Variable3]:
    """The 3.0 variables in 2.0 value-reference order (arrays=False: every one a scalar)."""
    vs = variables(system)
    if not arrays:
        return [Variable3(v.name, [v]) for v in vs]
    by_name = {v.name: v for v in vs}
    state_names = {s.name for s in system.states}
    groups: list[tuple[str, tuple[int, ...], list[ScalarVariable]]] = []
    taken: set[str] = set()
    for name, members in getattr(system, "vectors", {}).items():
        members = list(members)
        unknown = [m for m in members if m not in by_name or by_name[m].derivative is not None
                   or m in taken]
        if unknown or not members:
            raise ModelError(f"{system.name}: vector {name!r}: {unknown or 'no members'} "
                             "are not states, inputs, outputs or parameters (or are in "
                             "another vector)")
        elems = [by_name[m] for m in members]
        why = _uniform(elems)
        if why:
            raise ModelError(f"{system.name}: vector {name!r} cannot be one FMI 3.0 array: "
                             f"{why}")
        groups.append((name, (len(elems),), elems))
        taken.update(members)
        if members[0] in state_names:
            groups.append((start_parameter_name(name),
                           (len(elems),), [by_name[start_parameter_name(m)] for m in members]))
            taken.update(start_parameter_name(m) for m in members)
    for base, dims, elems in _indexed_groups(vs, taken):
        if _uniform(elems) is None:
            groups.append((base, dims, elems))
            taken.update(e.name for e in elems)
    # a state array's derivatives form the array der(name), element for element
    for name, dims, elems in list(groups):
        if elems[0].name in state_names:
            groups.append((f"der({name})", dims, [by_name[f"der({e.name})"] for e in elems]))
    grouped = {e.vr: (name, dims, elems) for name, dims, elems in groups for e in elems}
    out: list[Variable3] = []
    names: set[str] = set()
    done: set[str] = set()
    for v in vs:
        if v.vr in grouped:
            name, dims, elems = grouped[v.vr]
            if name in done:
                continue
            w = Variable3(name, elems, dims)
            done.add(name)
        else:
            w = Variable3(v.name, [v])
        if w.name in names:
            raise ModelError(f"{system.name}: FMI 3.0 array {w.name!r} has the name of another "
                             "variable; rename one of them")
        names.add(w.name)
        out.append(w)
    names2 = {v.name for v in vs}
    for w in out:
        if w.dims and w.name in names2 and w.name not in {e.name for e in w.elements}:
            raise ModelError(f"{system.name}: FMI 3.0 array {w.name!r} has the name of another "
                             "variable; rename one of them")
    return out


@dataclass
class Layout3:
    """What the binary needs to know about the 3.0 variables (model.c tables)."""
    length: dict[int, int]        # 2.0 Real vr -> 3.0 length (n: an array's vr, 0: an element)
    elements: dict[int, list[int]]    # 3.0 vr -> the 2.0 references of its elements
    state_order: list[int]        # 3.0 continuous state i -> 2.0 state index
    names: dict[str, str] = None  # 2.0 name -> the 3.0 name of that element (th1 -> q[1])


def layout(system: System, arrays: bool = True) -> Layout3:
    vs3 = variables3(system, arrays)
    length, elements, names = {}, {}, {}
    for w in vs3:
        for e, name3 in zip(w.elements, w.element_names()):
            length[e.vr] = 0
            names[e.name] = name3
        length[w.vr] = len(w.elements)
        elements[w.vr] = [e.vr for e in w.elements]
    return Layout3(length, elements, _state_order(system, vs3), names)


def _state_order(system: System, vs3: list[Variable3]) -> list[int]:
    """The 3.0 state vector: the ContinuousStateDerivative variables in ModelVariables order,
    each flattened (the order FMI 3.0 gives fmi3GetContinuousStates)."""
    return [e.derivative - 1 for w in vs3 for e in w.elements if e.derivative is not None]


def model_description(system: System, token: str, arrays: bool = True) -> str:
    vs = variables(system)
    vs3 = variables3(system, arrays)
    # a 2.0 Real's value reference -> the 3.0 variable holding it (itself, or its array)
    owner = {e.vr: w.vr for w in vs3 for e in w.elements}
    by_name = {v.name: v for v in vs}
    state_vr = [by_name[s.name].vr for s in system.states]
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
        out += _variable_xml(w, owner)
    out.append("  </ModelVariables>")

    xu = ca.vertcat(system.x, system.u)
    xup = ca.vertcat(system.x, system.u, system.p)
    known_xu = state_vr + in_vr
    known_xup = known_xu + par_vr

    def deps(cols, known):
        """Dependencies on 3.0 variables (an array once, whichever elements)."""
        got = []
        for c in cols:
            vr = owner[known[c]]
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
    # derivatives in the 3.0 state order (ModelVariables order, arrays flattened)
    der3 = [(w.vr, [e.derivative - 1 for e in w.elements]) for w in vs3
            if w.head.derivative is not None]
    out.append("  <ModelStructure>")
    out += [unknown("Output", vr, deps(cols, known_xu)) for vr, cols in _merge(out_vr, dep_y, owner)]
    out += [unknown("Output", vr, "") for vr in cnt_vr]
    out += [unknown("ContinuousStateDerivative", vr, deps(_union(dep_f, rows), known_xu))
            for vr, rows in der3]
    out += [unknown("InitialUnknown", vr, deps(cols, known_xup))
            for vr, cols in _merge(out_vr, init_y, owner)]
    out += [unknown("InitialUnknown", vr, "") for vr in cnt_vr]
    out += [unknown("InitialUnknown", vr, deps(_union(init_f, rows), known_xup))
            for vr, rows in der3]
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
    # fmi3GetDirectionalDerivative also takes parameters as knowns, as the 2.0 FMU does
    # (exact parameter Jacobians for the master's sensitivities)
    out.append('    <Annotation type="cosim.sensitivity"><ParameterDerivatives '
               'knowns="parameters"/></Annotation>')
    prov = provenance.of_system(system)
    if prov:
        out.append(f'    <Annotation type="{provenance.TOOL}">{provenance.annotation(prov)}'
                   '</Annotation>')
    out.append("  </Annotations>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _variable_xml(w: Variable3, owner: dict[int, int]) -> list[str]:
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
        attrs["start"] = " ".join(_num(e.start) for e in w.elements)
    if v.derivative is not None:
        attrs["derivative"] = owner[v.derivative - 1]    # a state's 2.0 vr is its index
    tag = TYPE3[v.type]
    if not w.dims:
        return [f"    <{tag}{_attr(**attrs)}/>"]
    lines = [f"    <{tag}{_attr(**attrs)}>"]
    if renamed:
        # the elements' FMI 2.0 names, so a scenario written for the 2.0 FMU finds them
        lines.append(f'      <Annotations><Annotation type="{GENERATION_TOOL}">'
                     f'<Elements{_attr(names=" ".join(e.name for e in w.elements))}/>'
                     f'</Annotation></Annotations>')
    lines += [f'      <Dimension start="{d}"/>' for d in w.dims]
    lines.append(f"    </{tag}>")
    return lines


def _union(dep_rows: list[list[int]], rows: list[int]) -> list[int]:
    return sorted({c for r in rows for c in dep_rows[r]})


def _merge(vrs, dep_lists, owner):
    """One (3.0 value reference, columns) per 3.0 variable: an array's elements' unioned."""
    merged: dict[int, list[int]] = {}
    for vr, cols in zip(vrs, dep_lists):
        acc = merged.setdefault(owner[vr], [])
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
