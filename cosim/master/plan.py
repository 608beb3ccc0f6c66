"""Stage 2 of loading: check every name of a scenario against the FMUs' model descriptions.

Reads only modelDescription.xml (no FMU is instantiated), expands vector names
(`plant.x` -> x[1]..x[n]), checks causalities, sizes and units, and detects algebraic loops.
The result is a `Plan`: everything the master needs, with value references and factors.
"""
from __future__ import annotations

import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .graph import AlgebraicLoop, schedule
from ..scenario import units
from ..scenario.errors import ScenarioError, did_you_mean
from ..scenario.schema import Quantity, Ref, Scenario

_ELEM = re.compile(r"^(.*)\[(\d+(?:,\d+)*)\]$")


@dataclass
class Var:
    comp: str
    name: str
    vr: int
    type: str            # Real, Integer, Boolean
    causality: str
    variability: str
    unit: str
    description: str
    min: float | None = None
    max: float | None = None
    initial: str | None = None


@dataclass
class CompPlan:
    name: str
    path: Path
    interface: str            # 'me' | 'cs'
    md: object                # fmpy ModelDescription
    vars: dict[str, Var]
    start_values: list[tuple[Var, float]]
    step: float | None
    feedthrough: dict[int, set | None]     # output vr -> input vrs it depends on (None: all)
    line: int


@dataclass
class Link:
    src_comp: str | None      # None: a signal
    src_vr: int | None
    signal: str | None
    index: int                # element of a vector signal
    dst_comp: str
    dst_vr: int
    gain: float
    line: int
    text: str


@dataclass
class SetAction:
    var: Var
    value: float
    text: str


@dataclass
class Recorded:
    label: str                # e.g. plant.theta or wheel_speed_ref
    comp: str | None
    var: Var | None
    signal: str | None = None
    index: int = 0
    unit: str = ""


@dataclass
class Plan:
    scenario: Scenario
    components: dict[str, CompPlan]
    links: list[Link]
    events: list[tuple[float, list[SetAction], int]]
    record: list[Recorded]
    expect_signals: dict[str, list[Recorded]] = field(default_factory=dict)

    @property
    def me(self):
        return [c for c in self.components.values() if c.interface == "me"]

    @property
    def cs(self):
        return [c for c in self.components.values() if c.interface == "cs"]


def _unit_of(v) -> str:
    if v.unit:
        return v.unit
    dt = getattr(v, "declaredType", None)
    return (getattr(dt, "unit", None) or "") if dt is not None else ""


def _read_md(comp, file):
    from fmpy import read_model_description
    p = comp.path if hasattr(comp, "path") else comp.fmu
    if not p.is_file():
        hint = ""
        if p.parent.name == "fmus":
            hint = f"; build it with `python -m cosim.fmi {p.stem}` or `make fmus`"
        raise ScenarioError(file, comp.line, f"component {comp.name!r}: FMU file "
                            f"{str(p)!r} not found{hint}")
    try:
        return read_model_description(str(p), validate=False)
    except (zipfile.BadZipFile, KeyError, OSError, Exception) as e:  # any broken FMU
        raise ScenarioError(file, comp.line, f"component {comp.name!r}: {p} is not a "
                            f"readable FMI 2.0 FMU ({type(e).__name__}: {e})") from None


def resolve(sc: Scenario) -> Plan:
    file = sc.file
    comps: dict[str, CompPlan] = {}
    for spec in sc.components.values():
        md = _read_md(spec, file)
        if md.fmiVersion != "2.0":
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} is FMI "
                                f"{md.fmiVersion}; this master runs FMI 2.0 FMUs")
        if spec.interface == "auto":
            # the continuous interface when there is one: it couples into the one ODE
            spec.interface = "me" if md.modelExchange is not None and spec.step is None else "cs"
        if spec.interface == "me" and md.modelExchange is None:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} has no "
                                "model-exchange interface; use interface: co-simulation")
        if spec.interface == "cs" and md.coSimulation is None:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} has no "
                                "co-simulation interface; use interface: model-exchange")
        vars_ = {}
        for v in md.modelVariables:
            if v.type not in ("Real", "Integer", "Boolean"):
                continue
            vars_[v.name] = Var(spec.name, v.name, v.valueReference, v.type, v.causality,
                                v.variability, _unit_of(v), v.description or "",
                                _num(v.min), _num(v.max), v.initial)
        ft = {}
        in_vrs = {v.vr for v in vars_.values() if v.causality == "input"}
        for u in md.outputs:
            if u.dependencies is None:
                ft[u.variable.valueReference] = None
            else:
                ft[u.variable.valueReference] = {d.valueReference for d in u.dependencies
                                                 if d.valueReference in in_vrs
                                                 and d.causality == "input"}
        cp = CompPlan(spec.name, spec.fmu, spec.interface, md, vars_, [],
                      spec.step or (sc.step if spec.interface == "cs" else None), ft, spec.line)
        for kind, entries in (("parameter", spec.parameters), ("start", spec.start)):
            for name, q in entries.items():
                v = _lookup(file, cp, name, q.line)
                if kind == "parameter" and v.causality != "parameter":
                    raise ScenarioError(file, q.line, f"{spec.name}.{name} is not a parameter "
                                        f"(it is a {v.causality}); set states and inputs under start:")
                if v.variability == "constant" or v.initial == "calculated" or (
                        kind == "start" and v.causality == "independent"):
                    why = ("it is a constant" if v.variability == "constant" else
                           "the FMU calculates it (initial=calculated)" if v.initial == "calculated"
                           else "it is the independent variable")
                    raise ScenarioError(file, q.line, f"{spec.name}.{name} cannot be given a "
                                        f"start value: {why}")
                cp.start_values.append((v, _convert(file, q, v)))
        comps[spec.name] = cp

    links: list[Link] = []
    fed: dict[tuple, Link] = {}
    for con in sc.connections:
        dsts = _expand(file, comps, con.dst)
        for d in dsts:
            if d.causality != "input":
                what = "an output" if d.causality == "output" else f"a {d.causality}"
                raise ScenarioError(file, con.line, f"{con.dst.comp}.{d.name} is {what}, not an "
                                    f"input: a connection goes output -> input ({con.text!r})")
            if d.type != "Real":
                raise ScenarioError(file, con.line, f"{con.dst.comp}.{d.name} is {d.type}; "
                                    "only Real inputs can be connected")
        if con.src.var is None:
            s = sc.signals[con.src.comp]
            if s.width != len(dsts) and s.width != 1:
                raise ScenarioError(file, con.line, f"signal {s.name!r} has {s.width} values "
                                    f"but {con.dst.text} has {len(dsts)} inputs")
            for i, d in enumerate(dsts):
                gain = _factor(file, con.line, s.unit, d, f"signal {s.name!r}")
                links.append(Link(None, None, s.name, i if s.width > 1 else 0, d.comp, d.vr,
                                  gain, con.line, con.text))
        else:
            srcs = _expand(file, comps, con.src)
            for s in srcs:
                if s.causality != "output":
                    what = "an input" if s.causality == "input" else f"a {s.causality}"
                    raise ScenarioError(file, con.line, f"{con.src.comp}.{s.name} is {what}, not "
                                        f"an output: a connection goes output -> input ({con.text!r})")
            if len(srcs) != len(dsts):
                raise ScenarioError(file, con.line, f"size mismatch in {con.text!r}: "
                                    f"{con.src.text} has {len(srcs)} elements, {con.dst.text} "
                                    f"has {len(dsts)}")
            for s, d in zip(srcs, dsts):
                if s.comp == d.comp:
                    pass  # a component feeding itself is legal if not direct feedthrough
                gain = _factor(file, con.line, s.unit, d, f"{s.comp}.{s.name}")
                links.append(Link(s.comp, s.vr, None, 0, d.comp, d.vr, gain, con.line, con.text))
        for ln in links[-len(dsts):]:
            key = (ln.dst_comp, ln.dst_vr)
            if key in fed:
                name = next(v.name for v in comps[ln.dst_comp].vars.values() if v.vr == ln.dst_vr)
                raise ScenarioError(file, con.line, f"{ln.dst_comp}.{name} is already connected "
                                    f"on line {fed[key].line} ({fed[key].text!r})")
            fed[key] = ln

    events = []
    for ev in sc.events:
        acts = []
        for s in ev.sets:
            cp = comps[s.target.comp]
            v = _lookup(file, cp, s.target.var, s.value.line)
            if v.causality == "parameter":
                if v.variability != "tunable":
                    raise ScenarioError(file, s.value.line, f"{s.target.text} is a {v.variability} "
                                        "parameter; only tunable ones change during a run "
                                        "(set it under the component's parameters: instead)")
            elif v.causality == "input":
                if (cp.name, v.vr) in fed:
                    raise ScenarioError(file, s.value.line, f"{s.target.text} is connected "
                                        f"(line {fed[(cp.name, v.vr)].line}); an event cannot set it")
            else:
                raise ScenarioError(file, s.value.line, f"{s.target.text} is a {v.causality}; "
                                    "events set tunable parameters or unconnected inputs")
            acts.append(SetAction(v, _convert(file, s.value, v), s.target.text))
        events.append((ev.at, acts, ev.line))

    record: list[Recorded] = []
    labels = set()

    def add(ref: Ref) -> list[Recorded]:
        got = []
        if ref.var is None:
            s = sc.signals[ref.comp]
            for i in range(s.width):
                lab = ref.comp if s.width == 1 else f"{ref.comp}[{i + 1}]"
                got.append(Recorded(lab, None, None, ref.comp, i, s.unit))
        else:
            for v in _expand(file, comps, ref, any_causality=True):
                got.append(Recorded(f"{v.comp}.{v.name}", v.comp, v, unit=v.unit))
        for r in got:
            if r.label not in labels:
                labels.add(r.label)
                record.append(r)
        return got

    for ref in sc.record:
        add(ref)
    if not sc.record:
        for cp in comps.values():
            for v in cp.vars.values():
                if v.causality in ("output", "input") and v.type in ("Real", "Integer"):
                    add(Ref(cp.name, v.name, cp.line, f"{cp.name}.{v.name}"))
        for s in sc.signals:
            add(Ref(s, None, 0, s))
    expect_signals = {}
    for e in sc.expect:
        for r in e.signals:
            expect_signals[r.text] = add(r)
        ref = e.options.get("reference")
        if isinstance(ref, Ref):
            expect_signals[ref.text] = add(ref)
        if e.metric == "event_count":
            for r in e.signals:
                for rec in expect_signals[r.text]:
                    if rec.var is None or rec.var.type != "Integer":
                        raise ScenarioError(file, e.line, f"event_count reads an Integer output "
                                            f"such as <event>_count; {rec.label} is not one")
        elif e.unit:
            for r in e.signals:
                for rec in expect_signals[r.text]:
                    _factor_units(file, e.line, rec.unit, e.unit, rec.label)
    for p in sc.plots:
        for r in p.signals:
            for rec in add(r):
                if p.unit:
                    _factor_units(file, p.line, rec.unit, p.unit, rec.label)
    plan = Plan(sc, comps, links, events, record, expect_signals)
    check_loops(plan)
    return plan


def check_loops(plan: Plan):
    ft = {}
    for cp in plan.components.values():
        for vr, deps in cp.feedthrough.items():
            # A co-simulation component's outputs are held over a step: no loop through it.
            ft[(cp.name, vr)] = set() if cp.interface == "cs" else deps
    try:
        return schedule(plan.links, ft)
    except AlgebraicLoop as loop:
        names = {}
        for cp in plan.components.values():
            for v in cp.vars.values():
                names[(cp.name, v.vr)] = f"{cp.name}.{v.name}"
        path = " -> ".join(names[(n[1], n[2])] for n in loop.cycle)
        line = loop.links[0].line if loop.links else 0
        raise ScenarioError(plan.scenario.file, line, f"algebraic loop: {path} -> ... (each "
                            "output depends directly on the input before it); break it with "
                            "a co-simulation component or a state") from None


def _lookup(file, cp: CompPlan, name: str, line: int) -> Var:
    if name in cp.vars:
        return cp.vars[name]
    raise ScenarioError(file, line, f"{cp.name} ({cp.path.name}) has no variable {name!r}"
                        + did_you_mean(name, cp.vars))


def _expand(file, comps, ref: Ref, any_causality=False) -> list[Var]:
    cp = comps[ref.comp]
    if ref.var in cp.vars:
        return [cp.vars[ref.var]]
    elems = []
    for v in cp.vars.values():
        m = _ELEM.match(v.name)
        if m and m.group(1) == ref.var:
            elems.append((tuple(int(i) for i in m.group(2).split(",")), v))
    if not elems:
        raise ScenarioError(file, ref.line, f"{cp.name} ({cp.path.name}) has no variable or "
                            f"vector {ref.var!r}" + did_you_mean(ref.var, _vector_names(cp)))
    return [v for _, v in sorted(elems, key=lambda e: e[0])]


def _vector_names(cp):
    names = set(cp.vars)
    for n in cp.vars:
        m = _ELEM.match(n)
        if m:
            names.add(m.group(1))
    return sorted(names)


def _num(text):
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _convert(file, q: Quantity, v: Var) -> float:
    if isinstance(q.value, list):
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} takes one number, got a list")
    x = float(q.value)
    if q.unit is not None:
        x *= _factor_units(file, q.line, q.unit, v.unit, f"{v.comp}.{v.name}")
    # bounds the model description declares (min/max attributes), in the FMU's unit
    if v.min is not None and x < v.min or v.max is not None and x > v.max:
        lo = "-inf" if v.min is None else f"{v.min:g}"
        hi = "inf" if v.max is None else f"{v.max:g}"
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} = {x:g} {v.unit} is outside its "
                            f"declared range [{lo}, {hi}] {v.unit}".rstrip())
    return x


def _factor(file, line, from_unit, dst: Var, what) -> float:
    if not from_unit:      # a signal without a unit is given in the FMU's unit
        return 1.0
    return _factor_units(file, line, from_unit, dst.unit, f"{what} -> {dst.comp}.{dst.name}")


def _factor_units(file, line, a, b, what) -> float:
    try:
        return units.factor(a, b)
    except units.UnitError as e:
        raise ScenarioError(file, line, f"{what}: {e}") from None
