"""Stage 2 of loading: check every name of a scenario against the FMUs' model descriptions.

Reads only modelDescription.xml (no FMU is instantiated), expands vector names
(`plant.x` -> x[1]..x[n]), checks causalities, sizes and units, and detects algebraic loops.
The result is a `Plan`: everything the master needs, with value references and factors.
"""
from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import modelvars
from .platform import binary_problem
from .graph import AlgebraicLoop, schedule
from .modelvars import TYPES, Var, num as _num, unit_of as _unit_of  # noqa: F401 (API)
from ..scenario import units
from ..scenario.errors import ScenarioError, did_you_mean
from ..scenario.schema import Quantity, Ref, Scenario

_ELEM = re.compile(r"^(.*)\[(\d+(?:,\d+)*)\]$")


@dataclass
class CompPlan:
    name: str
    path: Path
    interface: str            # 'me' | 'cs'
    md: object                # fmpy ModelDescription
    vars: dict[str, Var]
    start_values: list[tuple[Var, float]]
    step: float | None
    feedthrough: dict[tuple, set | None]   # output key -> input keys it depends on (None: all)
    line: int
    start_lines: dict = field(default_factory=dict)   # (type, vr) -> its scenario line


@dataclass
class Link:
    """One scalar connection. Values travel as float64 (exact for Integer, Boolean and
    Enumeration), except String links (src_type == dst_type == "String"). Read with the
    accessor of src_type, written with that of dst_type; `conversion` says what happens
    between: "" (same type), "to_real" (Integer/Boolean/Enumeration into Real: the number,
    Boolean as 0/1), and `gain` (unit factor, Real only) is applied after it."""
    src_comp: str | None      # None: a signal
    src_vr: int | None
    signal: str | None
    index: int                # element of a vector signal
    dst_comp: str
    dst_vr: int
    gain: float
    line: int
    text: str
    src_type: str = "Real"    # a signal is Real
    dst_type: str = "Real"
    conversion: str = ""
    dst_discrete: bool = False    # a discrete input of an ME component: set in event mode only
    offset: float = 0.0           # added after the gain (an SSP LinearTransformation's offset)

    @property
    def src_key(self):
        return None if self.src_comp is None else (self.src_type, self.src_vr)

    @property
    def dst_key(self):
        return (self.dst_type, self.dst_vr)


@dataclass
class SetAction:
    var: Var
    value: object             # float (Real), int (Integer, Enumeration), bool, str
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
    # one-line notes on how the scenario was read (cs_feedthrough assumptions, an SSP's
    # renamed components): `cosim check` and `cosim run` print them, the JSON keeps them
    notes: list[str] = field(default_factory=list)

    @property
    def me(self):
        return [c for c in self.components.values() if c.interface == "me"]

    @property
    def cs(self):
        return [c for c in self.components.values() if c.interface == "cs"]

    def cs_outputs_to_me(self) -> dict[str, list[tuple]]:
        """Per CS component, the keys of its outputs that feed ME inputs directly. Only a
        change of one of these when sampled restarts the ME part (event iteration and
        solver restart); a CS output feeding only CS inputs or records never does."""
        kinds = {c.name: c.interface for c in self.components.values()}
        out: dict[str, list[tuple]] = {c.name: [] for c in self.cs}
        for ln in self.links:
            if ln.src_comp is not None and kinds[ln.src_comp] == "cs" and \
                    kinds[ln.dst_comp] == "me" and ln.src_key not in out[ln.src_comp]:
                out[ln.src_comp].append(ln.src_key)
        return out

    def reads_before_inputs(self, comp: str, key: tuple) -> bool:
        """Whether the output `key` of co-simulation component `comp` waits for no
        connected input of its instant (graph.schedule reads it before any input is set):
        its sample in V is then what the FMU would give, and records copy it from there
        rather than read the FMU between setting inputs and stepping."""
        cp = self.components[comp]
        if cp.interface != "cs" or key not in cp.feedthrough:
            return False
        deps = cp.feedthrough[key]
        connected = {ln.dst_key for ln in self.links if ln.dst_comp == comp}
        return not (connected if deps is None else set(deps) & connected)

    def feedthrough_keys(self) -> dict[tuple, set | None]:
        """{(comp, output key): input keys} for the evaluation order. A CS output is sampled
        at its communication points after its inputs were set (then held), so it depends on
        the inputs its ModelStructure names, as an ME output does; under
        `communication.order: jacobi` it depends on none (it is sampled first), and under
        `solver.cs_feedthrough: assume_none` one that declares no dependencies neither."""
        sc = self.scenario
        jacobi = sc.order == "jacobi"
        none = sc.solver.cs_feedthrough == "assume_none"
        out = {}
        for cp in self.components.values():
            for key, deps in cp.feedthrough.items():
                if cp.interface == "cs" and (jacobi or (none and deps is None)):
                    deps = set()
                out[(cp.name, key)] = deps
        return out

    def assumed_none(self) -> list[str]:
        """The CS outputs taken to have no feedthrough by `cs_feedthrough: assume_none`
        (connected ones that declare no dependencies), as comp.var labels."""
        if self.scenario.solver.cs_feedthrough != "assume_none" or self.scenario.order == "jacobi":
            return []
        used = {(ln.src_comp, ln.src_key) for ln in self.links if ln.src_comp is not None}
        names = {(cp.name, v.key): f"{cp.name}.{v.name}" for cp in self.components.values()
                 for v in cp.vars.values()}
        return sorted(names[(cp.name, key)] for cp in self.cs
                      for key, deps in cp.feedthrough.items()
                      if deps is None and (cp.name, key) in used)

    def schedule(self):
        """The evaluation order: graph.Action lists whose `vrs` are (type, vr) keys. Under
        `communication.order: jacobi` every CS output is read before anything is set (they
        depend on nothing there, so moving them first keeps the dependency order)."""
        extra = self.recorded_samples()
        cs = {c.name for c in self.cs}
        if self.scenario.order == "jacobi":
            # recorded CS outputs are sampled with the others (the CSV shows what was held)
            extra = extra + [(r.comp, r.var.key) for r in self.record if r.var is not None
                             and r.comp in cs and r.var.causality == "output"
                             and r.var.type != "String" and (r.comp, r.var.key) not in extra]
        actions = schedule([_KeyLink(ln) for ln in self.links], self.feedthrough_keys(), extra)
        if self.scenario.order == "jacobi":
            first = [a for a in actions if a.kind == "get" and a.comp in cs]
            actions = first + [a for a in actions if not (a.kind == "get" and a.comp in cs)]
        return actions

    def recorded_samples(self) -> list[tuple]:
        """(comp, key) of the recorded co-simulation Real outputs that wait for no input: read
        into V with the other samples (before any input of the instant is set), and
        recorded from there."""
        out = []
        for r in self.record:
            if r.var is not None and r.var.type == "Real" and r.var.causality == "output" \
                    and (r.comp, r.var.key) not in out and self.reads_before_inputs(r.comp, r.var.key):
                out.append((r.comp, r.var.key))
        return out


class _KeyLink:
    """A Link seen by graph.schedule with typed keys in place of value references."""

    def __init__(self, ln: Link):
        self.link, self.line, self.text = ln, ln.line, ln.text
        self.src_comp, self.src_vr = ln.src_comp, ln.src_key
        self.dst_comp, self.dst_vr = ln.dst_comp, ln.dst_key


# parsed model descriptions by file identity (path, inode, size, mtime): a fresh run of a
# scenario parsed each FMU's XML again, about 1 ms an FMU; the objects are only read
_MD_CACHE: dict = {}
_MD_KEEP = 64


def _md_key(p):
    st = p.stat()
    return (str(p.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)


def _read_md(comp, file):
    p = comp.path if hasattr(comp, "path") else comp.fmu
    try:
        key = _md_key(p)
    except OSError:
        key = None
    if key is not None and key in _MD_CACHE:
        return _MD_CACHE[key]
    md = _parse_md(comp, file, p)
    if key is not None:
        if len(_MD_CACHE) >= _MD_KEEP:
            _MD_CACHE.pop(next(iter(_MD_CACHE)))
        _MD_CACHE[key] = md
    return md


def _parse_md(comp, file, p):
    from fmpy import read_model_description
    if not p.is_file():
        hint = ""
        if p.parent.name == "fmus":
            hint = f"; build it with `cosim fmu {p.stem}` or `make fmus`"
        raise ScenarioError(file, comp.line, f"component {comp.name!r}: FMU file "
                            f"{str(p)!r} not found{hint}")
    try:
        return read_model_description(str(p), validate=False)
    except (zipfile.BadZipFile, KeyError, OSError, Exception) as e:  # any broken FMU
        from .fmi3vars import unreadable
        why = unreadable(p)             # said at its element, where that explains it
        raise ScenarioError(file, comp.line, f"component {comp.name!r}: {p} " + (
            why or f"is not a readable FMI 1.0, 2.0 or 3.0 FMU ({type(e).__name__}: {e})")) \
            from None


def resolve(sc: Scenario) -> Plan:
    file = sc.lines_of or sc.file       # messages name what the lines number
    comps: dict[str, CompPlan] = {}
    for spec in sc.components.values():
        md = _read_md(spec, file)
        why = modelvars.refusal(md)
        if why:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} {why}")
        if spec.interface == "auto":
            # the continuous interface when there is one: it couples into the one ODE
            spec.interface = "me" if md.modelExchange is not None and spec.step is None else "cs"
        if spec.interface == "me" and md.modelExchange is None:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} has no "
                                "model-exchange interface; use interface: co-simulation")
        if spec.interface == "cs" and md.coSimulation is None:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} has no "
                                "co-simulation interface; use interface: model-exchange")
        part = md.modelExchange if spec.interface == "me" else md.coSimulation
        why = binary_problem(spec.fmu, part.modelIdentifier, md.fmiVersion.startswith("3"))
        if why:
            raise ScenarioError(file, spec.line, f"component {spec.name!r}: {spec.fmu} {why}")
        vars_, ft = modelvars.describe(spec, md)
        cp = CompPlan(spec.name, spec.fmu, spec.interface, md, vars_, [],
                      spec.step or (sc.step if spec.interface == "cs" else None), ft, spec.line)
        for kind, entries in (("parameter", spec.parameters), ("start", spec.start)):
            for name, q, v in _entries(file, cp, entries):
                if v.causality == "structuralParameter":
                    raise ScenarioError(file, q.line, f"{spec.name}.{name} is a structural "
                                        "parameter (it sizes arrays); changing it needs FMI 3.0 "
                                        "configuration mode, which this master does not use")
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
                cp.start_lines[(v.type, v.vr)] = (q.line, f"{spec.name}.{kind}.{name}")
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
        if con.src.var is None:
            s = sc.signals[con.src.comp]
            if s.width != len(dsts) and s.width != 1:
                raise ScenarioError(file, con.line, f"signal {s.name!r} has {s.width} values "
                                    f"but {con.dst.text} has {len(dsts)} inputs")
            for i, d in enumerate(dsts):
                elem = i if s.width > 1 else 0
                if d.ftype == "Binary":
                    raise ScenarioError(file, con.line, f"{d.comp}.{d.name} is Binary: it is "
                                        "recorded (as its byte count) but not connected")
                if d.type != "Real" or s.names:
                    _typed_signal(file, con.line, s, elem, d)
                    me_disc = d.discrete and comps[d.comp].interface == "me"
                    links.append(Link(None, None, s.name, elem, d.comp, d.vr, 1.0, con.line,
                                      con.text, "Real", d.type, "", me_disc))
                    continue
                me_disc = d.discrete and comps[d.comp].interface == "me"
                if me_disc and not _piecewise_constant(s):
                    raise ScenarioError(file, con.line, f"{d.comp}.{d.name} is a discrete "
                                        f"input (set only at events) but signal {s.name!r} "
                                        "changes continuously; use constant, step, pulse, "
                                        "square, piecewise or a table with hold")
                gain = _factor(file, con.line, s.unit, d, f"signal {s.name!r}")
                links.append(Link(None, None, s.name, i if s.width > 1 else 0, d.comp, d.vr,
                                  gain, con.line, con.text, "Real", "Real", "", me_disc))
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
                for v in (s, d):
                    if v.ftype == "Binary":
                        raise ScenarioError(file, con.line, f"{v.comp}.{v.name} is Binary: it "
                                            "is recorded (as its byte count), never connected "
                                            f"({con.text!r})")
                conv = _conversion(file, con, s, d)
                if con.factor is not None:
                    # an explicit transformation replaces the unit conversion (it is one)
                    if not s.type == d.type == "Real":
                        raise ScenarioError(file, con.line, f"{con.text!r}: factor and offset "
                                            f"apply to Real variables; {s.comp}.{s.name} is "
                                            f"{s.type}, {d.comp}.{d.name} {d.type}")
                    gain = con.factor
                else:
                    gain = _factor(file, con.line, s.unit, d, f"{s.comp}.{s.name}") \
                        if s.type == d.type == "Real" else 1.0
                me_disc = d.discrete and comps[d.comp].interface == "me"
                if me_disc and comps[s.comp].interface == "me" and not s.discrete:
                    raise ScenarioError(file, con.line, f"{d.comp}.{d.name} is a discrete "
                                        f"input (set only at events) but {s.comp}.{s.name} is "
                                        "continuous; feed it a discrete output or a "
                                        "co-simulation output (held between steps)")
                links.append(Link(s.comp, s.vr, None, 0, d.comp, d.vr, gain, con.line,
                                  con.text, s.type, d.type, conv, me_disc, con.offset))
        for ln in links[-len(dsts):]:
            key = (ln.dst_comp, ln.dst_key)
            if key in fed:
                name = next(v.name for v in comps[ln.dst_comp].vars.values()
                            if v.key == ln.dst_key)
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
                if (cp.name, v.key) in fed:
                    raise ScenarioError(file, s.value.line, f"{s.target.text} is connected "
                                        f"(line {fed[(cp.name, v.key)].line}); an event cannot set it")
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
                # every type but String (text is recorded when asked for by name), and
                # no name its FMU declares twice
                if v.causality in ("output", "input") and v.type != "String" and \
                        v.name not in getattr(cp.vars, "duplicates", {}):
                    add(Ref(cp.name, v.name, cp.line, f"{cp.name}.{v.name}"))
        for s in sc.signals:
            add(Ref(s, None, 0, s))
    def numeric(recs, line, what):
        for rec in recs:
            if rec.var is not None and rec.var.type == "String":
                raise ScenarioError(file, line, f"{rec.label} is a String: {what} needs a "
                                    "numeric signal (record it to keep its text)")
        return recs

    expect_signals = {}
    for e in sc.expect:
        for r in e.signals:
            expect_signals[r.text] = numeric(add(r), e.line, f"metric {e.metric}")
        ref = e.options.get("reference")
        if isinstance(ref, Ref):
            expect_signals[ref.text] = numeric(add(ref), e.line, "a reference")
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
            for rec in numeric(add(r), p.line, "a plot"):
                if p.unit:
                    _factor_units(file, p.line, rec.unit, p.unit, rec.label)
    plan = Plan(sc, comps, links, events, record, expect_signals)
    plan.notes = list(sc.notes)
    assumed = plan.assumed_none()
    if assumed:
        comps_ = sorted({a.split(".", 1)[0] for a in assumed})
        plan.notes.append(
            f"{file}: solver.cs_feedthrough: assume_none: {', '.join(assumed[:4])}"
            + (f" and {len(assumed) - 4} more" if len(assumed) > 4 else "")
            + " declare no dependencies and are taken to have no direct feedthrough: "
            f"{', '.join(comps_)} exchange them as Jacobi (sampled before the inputs of the "
            "instant are set)")
    check_loops(plan)
    from .adaptive import check_adaptive
    why = check_adaptive(plan)
    if why:
        raise ScenarioError(file, sc.adaptive.line, why)
    return plan


def check_loops(plan: Plan):
    """The schedule, with every algebraic loop checked to be solvable: Real continuous
    variables only (Newton needs them; an Integer, Boolean or String or a discrete input
    on a loop is refused with the line of a connection on it)."""
    actions = plan.schedule()
    names = {}
    for cp in plan.components.values():
        for v in cp.vars.values():
            names[(cp.name, v.key)] = f"{cp.name}.{v.name}"
    by_dst = {(ln.dst_comp, ln.dst_key): ln for ln in plan.links}
    for a in actions:
        if a.kind != "loop":
            continue
        path = " -> ".join(names[(n[1], n[2])] for n in a.nodes)
        for m in a.members:
            for key in m.vrs:
                bad = key[0] != "Real"
                ln = by_dst.get((m.comp, key)) if m.kind == "set" else None
                if ln is not None and ln.dst_discrete:
                    bad = True
                if bad:
                    line = ln.line if ln is not None else next(
                        (x.line for x in plan.links if x.src_comp == m.comp and x.src_key == key), 0)
                    raise ScenarioError(plan.scenario.lines_of or plan.scenario.file, line, f"algebraic loop {path}: "
                                        f"{names[(m.comp, key)]} is {key[0]}"
                                        f"{' and discrete' if ln is not None and ln.dst_discrete else ''}"
                                        "; a loop is solved over Real continuous variables only "
                                        "(break it with a state or an output without direct feedthrough)")
    return actions


def _entries(file, cp: CompPlan, entries: dict):
    """(name, Quantity, Var) for each parameter or start entry; an array or vector name
    with a list value (nested lists row-major for a matrix) gives one per element."""
    from dataclasses import replace
    for name, q in entries.items():
        if name in cp.vars or not isinstance(q.value, list):
            yield name, q, _lookup(file, cp, name, q.line)
            continue
        elems = _expand(file, {cp.name: cp}, Ref(cp.name, name, q.line, name))
        flat = list(_flatten(q.value))
        if len(flat) != len(elems):
            raise ScenarioError(file, q.line, f"{cp.name}.{name} has {len(elems)} elements, "
                                f"got {len(flat)} values (a matrix is given row by row)")
        want, got = _shape_of(elems), q.shape
        if got is None or [d for d in got if d != 1] != [d for d in want if d != 1]:
            # a matrix transposed, or flattened, has the right count and the wrong order
            raise ScenarioError(file, q.line, f"{cp.name}.{name} is {' x '.join(map(str, want))}"
                                f": give {_rows_words(want)}; got "
                                + ("lists of different lengths" if got is None else
                                   _rows_words(got)))
        for v, x in zip(elems, flat):
            yield v.name, replace(q, value=x), v


def _shape_of(elems) -> tuple:
    """The array shape of elements named name[i] or name[i,j,...] (their largest
    indices); a plain vector x[1]..x[n] is (n,)."""
    idx = [tuple(int(i) for i in _ELEM.match(v.name).group(2).split(",")) for v in elems
           if _ELEM.match(v.name)]
    if not idx or len({len(i) for i in idx}) != 1:
        return (len(elems),)
    return tuple(max(i[k] for i in idx) for k in range(len(idx[0])))


def _rows_words(shape) -> str:
    if len(shape) == 1:
        return f"a list of {shape[0]}"
    if len(shape) == 2:
        return f"{shape[0]} lists of {shape[1]} (row by row)"
    return "nested lists of shape " + " x ".join(map(str, shape))


def _flatten(x):
    for e in x:
        if isinstance(e, list):
            yield from _flatten(e)
        else:
            yield e


def _unambiguous(file, cp: CompPlan, name: str, line: int):
    lines = getattr(cp.vars, "duplicates", {}).get(name)
    if lines:
        at = " and ".join(str(x) for x in lines if x is not None)
        raise ScenarioError(file, line, f"{cp.name}.{name}: {cp.path.name} declares "
                            f"{name!r} {len(lines)} times (modelDescription.xml lines {at}), "
                            "so the name does not say which variable is meant")


def _lookup(file, cp: CompPlan, name: str, line: int) -> Var:
    if name in cp.vars:
        _unambiguous(file, cp, name, line)
        return cp.vars[name]
    raise ScenarioError(file, line, f"{cp.name} ({cp.path.name}) has no variable {name!r}"
                        + did_you_mean(name, cp.vars))


def _expand(file, comps, ref: Ref, any_causality=False) -> list[Var]:
    cp = comps[ref.comp]
    if ref.var in cp.vars:
        _unambiguous(file, cp, ref.var, ref.line)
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


def _typed_signal(file, line, s, elem, d: Var):
    """A signal into an Integer, Boolean or Enumeration input: piecewise constant, every
    level an integer the input accepts (Boolean 0/1 or true/false; an Enumeration's item
    values, or its item names, which are mapped here), no unit conversion."""
    where = f"signal {s.name!r} -> {d.comp}.{d.name}"
    if s.names and d.type != "Enumeration":
        raise ScenarioError(file, line, f"{where}: item names ({', '.join(s.names)}) drive "
                            f"Enumeration inputs only; {d.name} is {d.type}")
    lv = s.levels()
    if lv is None:
        raise ScenarioError(file, line, f"{where}: {d.name} is {d.type}, so the signal must "
                            "be piecewise constant (constant, step, pulse, steps, square or "
                            "a table with interpolation: hold)")
    if s.unit and d.unit and s.unit != d.unit:
        raise ScenarioError(file, line, f"{where}: {d.type} values are not converted; give "
                            f"the signal in {d.unit!r} or no unit (it has {s.unit!r})")
    if s.names:
        missing = [n for n in s.names if n not in d.items]
        if missing:
            raise ScenarioError(file, line, f"{where}: {missing[0]!r} is not an item of "
                                f"{d.declared or d.name} (items: {', '.join(d.items)})"
                                + did_you_mean(missing[0], list(d.items)))
        done = getattr(s, "mapped_for", None)
        if done is None:
            s.map_levels(np.array([float(d.items[n]) for n in s.names]))
            s.mapped_for = d.declared
        elif done != d.declared:
            raise ScenarioError(file, line, f"{where}: this signal already drives the "
                                f"enumeration {done}; item names map to one enumeration only")
        return
    vals = lv[:, elem] if lv.shape[1] > 1 else lv[:, 0]
    for v in vals:
        if d.type == "Boolean":
            if v not in (0.0, 1.0):
                raise ScenarioError(file, line, f"{where}: Boolean takes true/false or 0/1, "
                                    f"got {v:.6g}")
            continue
        if v != math.floor(v) or (not d.ftype and abs(v) > 2**31 - 1):   # 3.0: min/max below
            raise ScenarioError(file, line, f"{where}: {d.type} takes integer values, got "
                                f"{v:.6g}" + (" (a 32-bit integer)" if v == math.floor(v) else ""))
        if d.min is not None and v < d.min or d.max is not None and v > d.max:
            raise ScenarioError(file, line, f"{where}: {v:.0f} is outside {d.name}'s declared "
                                f"range [{d.min if d.min is not None else '-inf'}, "
                                f"{d.max if d.max is not None else 'inf'}]")
        if d.type == "Enumeration" and d.items and v not in d.items.values():
            raise ScenarioError(file, line, f"{where}: {v:.0f} is not a value of "
                                f"{d.declared or d.name} (items: " + ", ".join(
                                    f"{k}={x}" for k, x in d.items.items()) + ")")


def _piecewise_constant(s) -> bool:
    from ..scenario.signal_kinds import discrete
    return discrete(s)


def _conversion(file, con, s: Var, d: Var) -> str:
    """Which type conversions a connection may make: none between equal types (the same
    enumeration for Enumerations), Integer/Boolean/Enumeration into Real explicitly."""
    if s.type == d.type:
        if s.type == "Enumeration" and s.declared != d.declared:
            raise ScenarioError(file, con.line, f"{s.comp}.{s.name} is the enumeration "
                                f"{s.declared!r} but {d.comp}.{d.name} is {d.declared!r}; "
                                "an Enumeration connects to the same enumeration (or to Real)")
        return ""
    if d.type == "Real" and s.type in ("Integer", "Boolean", "Enumeration"):
        return "to_real"
    raise ScenarioError(file, con.line, f"cannot connect {s.comp}.{s.name} ({s.type}) to "
                        f"{d.comp}.{d.name} ({d.type}): connections join equal types, or "
                        "Integer/Boolean/Enumeration into Real")


def _convert(file, q: Quantity, v: Var):
    """A start or event value as the variable's type (float, int, bool or str)."""
    if v.ftype == "Binary":
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} is Binary: it is recorded (as "
                            "its byte count) but never set")
    if isinstance(q.value, list):
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} takes one value, got a list")
    if v.type != "Real":
        return _convert_typed(file, q, v)
    if isinstance(q.value, (bool, str)):
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} is Real; give a number, got "
                            f"{q.value!r}")
    x = float(q.value)
    if q.unit is not None:
        x *= _factor_units(file, q.line, q.unit, v.unit, f"{v.comp}.{v.name}")
    # bounds the model description declares (min/max attributes), in the FMU's unit
    if v.min is not None and x < v.min or v.max is not None and x > v.max:
        lo = "[-inf" if v.min is None else f"[{v.min:g}"
        if v.min is not None and v.min != 0 and math.nextafter(v.min, -math.inf) in (
                0.0, round(v.min, 12)):
            lo = f"({math.nextafter(v.min, -math.inf):g}"   # an exclusive bound, as declared
        hi = "inf" if v.max is None else f"{v.max:g}"
        u = "" if v.unit in ("", "1") else f" {v.unit}"
        raise ScenarioError(file, q.line, f"{v.comp}.{v.name} = {x:g}{u} is outside its "
                            f"declared range {lo}, {hi}]{u}")
    return x


def _convert_typed(file, q: Quantity, v: Var):
    x, where = q.value, f"{v.comp}.{v.name} ({v.type})"
    if q.unit is not None:
        raise ScenarioError(file, q.line, f"{where} takes no unit")
    if v.type == "String":
        if not isinstance(x, str):
            raise ScenarioError(file, q.line, f"{where} takes a text, got {x!r}")
        return x
    if v.type == "Boolean":
        if isinstance(x, bool) or x in (0, 1):
            return bool(x)
        raise ScenarioError(file, q.line, f"{where} takes true or false, got {x!r}")
    if v.type == "Enumeration" and isinstance(x, str):
        if x not in v.items:
            raise ScenarioError(file, q.line, f"{where}: {x!r} is not an item of "
                                f"{v.declared!r}" + did_you_mean(x, v.items))
        return v.items[x]
    if isinstance(x, (bool, str)) or float(x) != int(x):
        raise ScenarioError(file, q.line, f"{where} takes a whole number, got {x!r}")
    x = int(x)
    if v.type == "Enumeration" and v.items and x not in v.items.values():
        raise ScenarioError(file, q.line, f"{where}: {x} is not a value of {v.declared!r} "
                            f"(items: {', '.join(f'{k}={n}' for k, n in v.items.items())})")
    if v.min is not None and x < v.min or v.max is not None and x > v.max:
        raise ScenarioError(file, q.line, f"{where} = {x} is outside its declared range "
                            f"[{_bound(v.min, '-inf')}, {_bound(v.max, 'inf')}]")
    return x


def _bound(b, none):
    return none if b is None else f"{b:g}"


def _factor(file, line, from_unit, dst: Var, what) -> float:
    # Symmetric rule: a side that declares no unit is taken to be in the other side's
    # unit (no conversion, no check), whichever side it is; two declared units must have
    # the same dimension and are converted.
    if not from_unit or not dst.unit:
        return 1.0
    return _factor_units(file, line, from_unit, dst.unit, f"{what} -> {dst.comp}.{dst.name}")


def _factor_units(file, line, a, b, what) -> float:
    try:
        return units.factor(a, b)
    except units.UnitError as e:
        raise ScenarioError(file, line, f"{what}: {e}") from None
