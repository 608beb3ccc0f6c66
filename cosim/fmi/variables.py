"""The variables of an FMU, version-free: built once from a `System`, written by the FMI 2.0
and 3.0 writers (description2.py, description3.py) and laid out for the C core (model.c).

Scalars follow the value-reference layout of c/model.h: states, derivatives, inputs,
outputs, parameters, the states' start parameters, the event indicators (all float64, so a
float's value reference is its position), then the int32 event counters, whose references
follow the last float's (each type its own range: importers that key variables by number
alone, casadi's among them, would mix them up), then `time`.

Variables group scalars: one per scalar, or (`arrays=True`, for a version that has arrays)
the scalars of one vector as one array when they share one unit, causality, variability
and bounds: named vectors `name[k]` / `name[i,j]` with every index present (1-D, or a
row-major matrix), and the vectors a model declares in `System.vectors` (trlm: `q` =
th1..th3). A state array brings its derivatives `der(name)` and start parameters
`name_start` along. Everything else (a plant's x mixes m, rad, m/s, rad/s) stays scalar.
An array has the value reference of its first element.

Dependencies are casadi's structural sparsity of (f, g, z) in (x, u), and in (x, u, p) at
initialisation, as lists of the known scalars (in value-reference order).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from itertools import product

import casadi as ca

from cosim.modeling import ModelError, System

from .codegen import sparsity
from .units import per_second

_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+(?:,\d+)?)\]$")
_SAME = ("type", "causality", "variability", "initial", "unit", "min", "max")


@dataclass
class Scalar:
    name: str
    type: str              # "float64" or "int32"
    vr: int
    causality: str
    variability: str
    initial: str | None
    description: str
    unit: str = ""
    start: float | None = None
    derivative_of: int | None = None   # der(x): the index of its state x in system.states
    min: float | None = None       # parameters: the bounds the core enforces; inputs: the
    max: float | None = None       # range the equations clamp to; outputs: the range


@dataclass
class Variable:
    """One variable of a model description: a scalar (one element, no dims) or an array of
    `elements` (row-major) with dimensions `dims`, at its first element's value reference."""
    name: str
    elements: list[Scalar]
    dims: tuple[int, ...] = ()

    @property
    def head(self) -> Scalar:
        return self.elements[0]

    @property
    def vr(self) -> int:
        return self.head.vr

    def element_names(self) -> list[str]:
        """The structured names of the elements (q[1], K[1,2]); a scalar's own name."""
        if not self.dims:
            return [self.name]
        return [f"{self.name}[{','.join(map(str, ix))}]"
                for ix in product(*[range(1, d + 1) for d in self.dims])]


@dataclass
class Layout:
    """What the C core needs to know about the variables (model.c tables)."""
    length: dict[int, int]            # float vr -> variable length (0: a further element)
    elements: dict[int, list[int]]    # a variable's vr -> the references of its elements
    state_order: list[int]            # description's continuous state i -> model state index
    names: dict[str, str]             # scalar name -> its element's name (th1 -> q[1])


@dataclass
class ModelVariables:
    scalars: list[Scalar]
    variables: list[Variable]
    states: list[Scalar]
    derivatives: list[Scalar]
    inputs: list[Scalar]
    outputs: list[Scalar]
    parameters: list[Scalar]          # the declared parameters (not the start parameters)
    indicators: list[Scalar]
    counters: list[Scalar]
    time_vr: int
    # structural dependencies, one list of known scalars per unknown
    output_deps: list[list[Scalar]] = field(default_factory=list)
    derivative_deps: list[list[Scalar]] = field(default_factory=list)
    indicator_deps: list[list[Scalar]] = field(default_factory=list)
    initial_output_deps: list[list[Scalar]] = field(default_factory=list)
    initial_derivative_deps: list[list[Scalar]] = field(default_factory=list)

    def owners(self) -> dict[int, Variable]:
        """A scalar's value reference -> the variable holding it (itself, or its array)."""
        return {e.vr: w for w in self.variables for e in w.elements}

    def state_order(self) -> list[int]:
        """The continuous states in the order of the variables' derivatives, arrays
        flattened (the order of FMI 3.0's ContinuousStateDerivative list)."""
        return [e.derivative_of for w in self.variables for e in w.elements
                if e.derivative_of is not None]

    def layout(self) -> Layout:
        length, elements, names = {}, {}, {}
        for w in self.variables:
            for e, name in zip(w.elements, w.element_names()):
                length[e.vr] = 0
                names[e.name] = name
            length[w.vr] = len(w.elements)
            elements[w.vr] = [e.vr for e in w.elements]
        return Layout(length, elements, self.state_order(), names)


def start_parameter_name(state: str) -> str:
    """"theta" -> "theta_start", "e[2]" -> "e_start[2]" (a valid structured name)."""
    base, bracket, index = state.partition("[")
    return f"{base}_start{bracket}{index}"


def model_variables(system: System, arrays: bool = False) -> ModelVariables:
    """The variables of `system`; `arrays`: vectors of one kind as arrays (see above)."""
    vs = _scalars(system)
    by_name = {v.name: v for v in vs}
    nx, nu, ny, np_ = system.nx, system.nu, system.ny, system.np
    ne = len(system.events)
    states, ders = vs[:nx], vs[nx:2 * nx]
    inputs, outputs = vs[2 * nx:2 * nx + nu], vs[2 * nx + nu:2 * nx + nu + ny]
    pars = vs[2 * nx + nu + ny:2 * nx + nu + ny + np_]
    indicators = [by_name[f"{e.name}_indicator"] for e in system.events]
    counters = [v for v in vs if v.type == "int32"]
    ml = ModelVariables(vs, _group(system, vs) if arrays else [Variable(v.name, [v]) for v in vs],
                        states, ders, inputs, outputs, pars, indicators, counters,
                        time_vr=max(v.vr for v in vs) + 1 if vs else 0)
    xu = ca.vertcat(system.x, system.u)
    xup = ca.vertcat(system.x, system.u, system.p)
    known_xu = states + inputs
    known_xup = known_xu + pars

    def deps(rows, known):
        return [[known[c] for c in cols] for cols in rows]

    z = ca.vertcat(*[e.indicator for e in system.events]) if ne else ca.SX(0, 1)
    ml.output_deps = deps(sparsity(system.y, xu), known_xu)
    ml.derivative_deps = deps(sparsity(system.xdot, xu), known_xu)
    ml.indicator_deps = deps(sparsity(z, xu), known_xu)
    ml.initial_output_deps = deps(sparsity(system.y, xup), known_xup)
    ml.initial_derivative_deps = deps(sparsity(system.xdot, xup), known_xup)
    return ml


def _scalars(system: System) -> list[Scalar]:
    vs: list[Scalar] = []
    vr = 0
    for s in system.states:
        vs.append(Scalar(s.name, "float64", vr, "local", "continuous", "exact",
                         s.description or s.name, s.unit, s.start))
        vr += 1
    for i, s in enumerate(system.states):
        vs.append(Scalar(f"der({s.name})", "float64", vr, "local", "continuous",
                         "calculated", f"time derivative of {s.name}", per_second(s.unit),
                         derivative_of=i))
        vr += 1
    for v in system.inputs:
        vs.append(Scalar(v.name, "float64", vr, "input", "continuous", None,
                         v.description or v.name, v.unit, v.start, min=v.min, max=v.max))
        vr += 1
    for v in system.outputs:
        vs.append(Scalar(v.name, "float64", vr, "output", "continuous", "calculated",
                         v.description or v.name, v.unit, min=v.min, max=v.max))
        vr += 1
    for q in system.parameters:
        lo = q.min
        if lo is not None and q.min_exclusive:
            # bounds are inclusive in FMI: "> m" is ">= the next double above m"
            lo = math.nextafter(lo, math.inf)
        vs.append(Scalar(q.name, "float64", vr, "parameter",
                         "tunable" if q.tunable else "fixed", "exact", q.description or q.name,
                         q.unit, q.value, min=lo, max=q.max))
        vr += 1
    # The states' initial values as parameters: SSP tools bind values to parameters and
    # inputs only (libcosim), so a state's start is reachable there through its parameter.
    taken = {v.name for v in vs}
    for s in system.states:
        name = start_parameter_name(s.name)
        if name in taken:
            raise ModelError(f"{system.name}: the start parameter {name!r} of state {s.name!r} "
                             "has the name of another variable; rename one of them")
        vs.append(Scalar(name, "float64", vr, "parameter", "fixed", "exact",
                         f"initial value of state {s.name} (setting it before "
                         "initialisation sets the state)", s.unit, s.start))
        vr += 1
    for e in system.events:
        vs.append(Scalar(f"{e.name}_indicator", "float64", vr, "local", "continuous",
                         "calculated", f"event indicator of {e.name}: the event fires "
                         "when it crosses zero"
                         + {1: " upwards", -1: " downwards"}.get(int(e.direction), "")))
        vr += 1
    for k, e in enumerate(list(system.events) + list(system.time_events)):
        vs.append(Scalar(f"{e.name}_count", "int32", vr + k, "output", "discrete",
                         "calculated", f"number of {e.name} events so far"
                         + (f" ({e.description})" if e.description else "")))
    return vs


def _uniform(elems: list[Scalar]) -> str | None:
    """Why these scalars cannot be one array, or None."""
    for a in _SAME:
        vals = {getattr(e, a) for e in elems}
        if len(vals) > 1:
            return f"their {a}s differ ({', '.join(sorted(map(str, vals)))})"
    return None


def _indexed_groups(vs: list[Scalar], taken: set[str]):
    """Named vectors name[k] / name[i,j] whose index set is complete: (name, dims, elements)."""
    found: dict[str, list[tuple[tuple[int, ...], Scalar]]] = {}
    for v in vs:
        m = _INDEXED.match(v.name)
        if m and v.name not in taken and v.derivative_of is None:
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


def _group(system: System, vs: list[Scalar]) -> list[Variable]:
    """The variables with vectors of one kind as arrays, in value-reference order."""
    by_name = {v.name: v for v in vs}
    state_names = {s.name for s in system.states}
    groups: list[tuple[str, tuple[int, ...], list[Scalar]]] = []
    taken: set[str] = set()
    for name, members in getattr(system, "vectors", {}).items():
        members = list(members)
        unknown = [m for m in members if m not in by_name
                   or by_name[m].derivative_of is not None or m in taken]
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
    out: list[Variable] = []
    names: set[str] = set()
    done: set[str] = set()
    for v in vs:
        if v.vr in grouped:
            name, dims, elems = grouped[v.vr]
            if name in done:
                continue
            w = Variable(name, elems, dims)
            done.add(name)
        else:
            w = Variable(v.name, [v])
        if w.name in names:
            raise ModelError(f"{system.name}: FMI 3.0 array {w.name!r} has the name of another "
                             "variable; rename one of them")
        names.add(w.name)
        out.append(w)
    scalar_names = {v.name for v in vs}
    for w in out:
        if w.dims and w.name in scalar_names and w.name not in {e.name for e in w.elements}:
            raise ModelError(f"{system.name}: FMI 3.0 array {w.name!r} has the name of another "
                             "variable; rename one of them")
    return out
