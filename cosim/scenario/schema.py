"""Scenario file schema: parse and check a YAML scenario without touching any FMU.

Stage 1 of loading (stage 2, `cosim/master/plan.py`, checks names against model descriptions). Every
mistake raises ScenarioError(file, line, message) pointing at the offending line.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path


from . import signal_kinds
from . import signals as sig
from . import units
from .errors import ScenarioError, did_you_mean
from .names import name_problem
from .varnames import IDENT, NameSyntaxError, split_connection, split_name
from .yamlnodes import MDict, MList, load_yaml

INTERFACES = {"model-exchange": "me", "me": "me", "co-simulation": "cs", "cs": "cs",
              "auto": "auto"}    # auto: model exchange if the FMU has it, else co-simulation
LOOP_JACOBIANS = ("auto", "differences")
CS_FEEDTHROUGH = ("declared", "assume_none")   # solver.cs_feedthrough (see Solver)
SOLVERS = ("cvode-bdf", "cvode-adams")   # CVODE from fmpy's SUNDIALS (BDF for stiff loops)
METRICS = ("settling_time", "overshoot", "rise_time", "steady_state_error", "iae", "ise",
           "max_abs", "final_value", "value_at", "balanced", "event_count", "mean_abs",
           "reach_time", "correlation", "ratio_max_abs", "peak_to_peak", "sign_changes",
           "bound_excess")
TWO_SIGNAL_METRICS = ("correlation", "ratio_max_abs")   # signals: [a, b]
COMPARISONS = ("below", "above", "equals", "between", "is", "about")
# claim: a paper's statement, tested on a run its controller's design never saw;
# fit: a target a design was tuned to (or a run it saw); check: our own sanity check
# (end stops, energy, no divergence), no paper's statement. Only claims count as reproduced.
KINDS = ("claim", "fit", "check")
DEFAULT_BAND = "2%"        # settling band, relative to the step (as MATLAB's stepinfo)
ALT_BAND = "5%"            # the other common band: a verdict that flips between them says so


@dataclass
class Ref:
    """`comp.var` (var: any FMI variable name, a vector prefix like `x` or an element
    `x[2]`; split at the first dot, cosim/scenario/varnames.py), or a signal."""
    comp: str
    var: str | None
    line: int
    text: str


@dataclass
class Quantity:
    value: float | list
    unit: str | None
    line: int
    shape: tuple | None = ()     # a list value: its nesting as written ((2, 3): 2 rows of 3;
                                 # None: rows of different lengths), flattened in `value`


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    fmu_text: str
    interface: str          # 'me' | 'cs'
    parameters: dict[str, Quantity]
    start: dict[str, Quantity]
    step: float | None
    line: int


@dataclass
class ConnectionSpec:
    src: Ref
    dst: Ref
    line: int
    text: str
    # {connect: "a.y -> b.u", factor: f, offset: o}: b.u = f a.y + o in the FMU variables'
    # own units, exactly (no unit conversion of the master's); None: a plain connection
    factor: float | None = None
    offset: float = 0.0


@dataclass
class SetSpec:
    target: Ref
    value: Quantity


@dataclass
class EventSpec:
    at: float
    sets: list[SetSpec]
    line: int


@dataclass
class ExpectSpec:
    metric: str
    signals: list[Ref]
    comparison: str
    threshold: object
    unit: str | None
    window: tuple[float, float] | None
    options: dict
    claim: str
    known_disagreement: str | None
    line: int
    kind: str = "claim"            # one of KINDS: "claim", "fit" or "check"
    paper_value: object = None     # the paper's number or statement (None: our own check)

    def describe(self) -> str:
        s = ",".join(r.text for r in self.signals)
        thr = self.threshold
        u = self.unit or ""
        if self.metric in ("settling_time", "rise_time", "reach_time"):
            u = "s"
        elif self.metric == "overshoot":
            u = "%"
        elif self.metric in ("balanced", "event_count", "correlation", "ratio_max_abs",
                             "sign_changes"):
            u = ""
        u = f" {u}" if u else ""
        w = f" in [{self.window[0]:g}, {self.window[1]:g}] s" if self.window else ""
        if self.comparison == "about":
            thr = f"{thr:g} +- {self.options['tol']:g}"
        b = self.options.get("band")
        if self.metric == "settling_time":
            w += f", band {b}" if isinstance(b, str) else f", band {b:g} {self.unit or ''}".rstrip()
        return f"{self.metric}({s}){w} {self.comparison} {thr}{u}"


@dataclass
class PlotSpec:
    title: str
    signals: list[Ref]
    unit: str | None
    line: int


@dataclass
class Solver:
    method: str = "cvode-bdf"
    rtol: float = 1e-6
    atol: float = 1e-8
    max_step: float = math.inf
    line: int = 0
    loop_tol: float = 1e-12      # algebraic loops: |G(y) - y| <= tol * max(1, |G(y)|)
    loop_max_iter: int = 50      # Newton iterations per solve before the run stops
    # the loop Jacobian: "auto" takes it from fmi2GetDirectionalDerivative where every
    # member FMU provides it (forward differences otherwise), "differences" always differences
    loop_jacobian: str = "auto"
    # a CS output whose ModelStructure declares no dependencies: "declared" takes the
    # standard's reading (it depends on every input), "assume_none" takes it to depend on
    # none (sampled before the inputs of the instant are set: Jacobi, as fmpy and libcosim)
    cs_feedthrough: str = "declared"


@dataclass
class Scenario:
    file: str
    name: str
    description: str
    paper: str
    stop_time: float
    step: float
    components: dict[str, ComponentSpec]
    solver: Solver
    signals: dict[str, sig.Signal]
    signal_lines: dict[str, int]
    connections: list[ConnectionSpec]
    events: list[EventSpec]
    record: list[Ref]
    plots: list[PlotSpec]
    expect: list[ExpectSpec]
    known_disagreement: str | None
    line_of: dict[str, int] = field(default_factory=dict)
    record_step: float = 0.0
    ending: str | None = None       # None: the run must reach stop_time (see ENDINGS)
    gym: "GymSpec | None" = None    # the scenario as a Gymnasium environment (cosim.gym)
    adaptive: "Adaptive | None" = None   # error-controlled communication steps (opt-in)
    # how co-simulation components are coupled at a communication point (see ORDERS)
    order: str = "gauss-seidel"
    notes: list = field(default_factory=list)   # how the file was read (an SSP's renames)
    start_time: float = 0.0     # the run's first instant (recorded time starts there)
    threads: int = 1            # communication.threads: CS steps on this many lanes
    lines_of: str = ""          # what its lines number, when not `file` (an archive's SSD)


# communication.adaptive.min_step >= stop_time * MIN_STEP_RATIO (stated in the README)
MIN_STEP_RATIO = 1e-6


@dataclass
class Adaptive:
    """`communication: {adaptive: {tol, min_step, max_step}}`: co-simulation steps chosen
    by step doubling on the coupling variables (cosim/master/adaptive.py)."""
    tol: float
    min_step: float
    max_step: float
    line: int = 0


@dataclass
class GymSpec:
    """`gym:` of a scenario: what an agent sees and sets, and what it is paid."""
    step: float                                  # seconds of simulation per env step
    observations: list[Ref]
    actions: list[tuple[Ref, float, float]]      # (input, low, high) in the FMU's unit
    reward: dict[str, float]                     # quadratic: -dt sum w y^2 per step
    terminate: dict[str, float]                  # |y| above the limit ends the episode
    line: int = 0


# How a run may end before stop_time and still be judged (`ending:`); without it a run that
# stops early fails every verdict, however its expectations read.
ENDINGS = {"diverges": "the states blow up or the solver gives up",
           "terminates": "an FMU asks to terminate"}

TOP_KEYS = {
    "ending": "how the run is expected to end before stop_time: diverges or terminates",
    "name": "the scenario's name (results go to results/<name>/)",
    "description": "what the experiment shows",
    "paper": "which seed paper, figure and claim it reproduces",
    "stop_time": "end of the run, s", "step": "communication step, s",
    "start_time": "first instant of the run, s (default: the FMUs' DefaultExperiment "
                  "startTime, else 0)",
    "record_step": "interval of the recorded samples, s (a multiple of step; default step)",
    "components": "the FMUs", "solver": "integrator for the model-exchange part",
    "signals": "reference/input sources", "connections": "`src -> dst` wiring",
    "events": "parameter/input changes at given times", "record": "what to save",
    "plots": "figure panels", "expect": "the paper's claims, checked",
    "known_disagreement": "where the reproduction disagrees with the paper, and why",
    "gym": "the scenario as a Gymnasium environment: step, observations, actions, reward",
    "communication": "how co-simulation components are coupled and stepped: {order: "
                     "gauss-seidel|jacobi, adaptive: {tol, min_step, max_step}, threads: N}",
    "system": "an SSP archive (.ssp) whose components, bindings and connections this runs",
}


class Checker:
    """Helpers that raise ScenarioError at the right line (public: the claims and figure
    files are checked with it, so their mistakes read like a scenario's)."""

    def __init__(self, file: str):
        self.file = file

    def fail(self, line, msg):
        raise ScenarioError(self.file, line, msg)

    def mapping(self, v, line, what) -> MDict:
        if not isinstance(v, dict):
            self.fail(getattr(v, "line", line), f"{what} must be a mapping (key: value), "
                      f"got {kind_of(v)}")
        return v

    def keys(self, m: MDict, allowed, what, required=()):
        for k in m:
            if k not in allowed:
                self.fail(m.line_of(k), f"unknown key {k!r} in {what}" + did_you_mean(k, allowed))
        for k in required:
            if k not in m:
                self.fail(m.line, f"{what} needs {k!r}")

    def number(self, v, line, what, positive=False, nonneg=False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            hint = ""
            if isinstance(v, str) and re.fullmatch(r"[-+]?[0-9]+(\.[0-9]*)?[eE][-+]?[0-9]+", v.strip()):
                # YAML 1.1 needs a dot and a signed exponent: 1e-5 and 1e5 are text
                m = re.fullmatch(r"([-+]?[0-9]+)(\.[0-9]*)?[eE]([-+]?)([0-9]+)", v.strip())
                hint = (f" (YAML reads {v.strip()} as text: write "
                        f"{m.group(1)}{m.group(2) or '.0'}e{m.group(3) or '+'}{m.group(4)})")
            self.fail(line, f"{what} must be a number, got {kind_of(v)} {str(v)[:40]!r}{hint}")
        try:
            v = float(v)
        except OverflowError:           # an integer of hundreds of digits
            self.fail(line, f"{what} is too large a number ({len(str(v))} digits)")
        if not math.isfinite(v):
            self.fail(line, f"{what} must be finite, got {v}")
        if positive and v <= 0:
            self.fail(line, f"{what} must be > 0, got {v:g}")
        if nonneg and v < 0:
            self.fail(line, f"{what} must be >= 0, got {v:g}")
        return v

    def numbers(self, v, line, what):
        """A number or a list of numbers (vector signals); a list of rows (a matrix
        parameter, given row by row) is flattened row-major."""
        if isinstance(v, list):
            if not v:
                self.fail(line, f"{what} must not be an empty list")
            if all(isinstance(x, list) for x in v):
                return [y for i, x in enumerate(v) for y in self.numbers(x, v.line_of(i), what)]
            return [self.number(x, v.line_of(i), what) for i, x in enumerate(v)]
        return self.number(v, line, what)

    def levels(self, v, line, what, names: list):
        """Values of a piecewise-constant signal: numbers, true/false (1/0) for Boolean
        inputs, or Enumeration item names (coded 0, 1, ... in `names`, mapped to the items'
        values once the master knows which enumeration the signal drives)."""
        def one(x, ln):
            if isinstance(x, bool):
                return 1.0 if x else 0.0
            if isinstance(x, str):
                if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", x):
                    self.fail(ln, f"{what} must be a number, true/false or an enumeration "
                              f"item name, got {x[:40]!r}")
                if x not in names:
                    names.append(x)
                return float(names.index(x))
            return self.number(x, ln, what)
        if isinstance(v, list):
            if not v:
                self.fail(line, f"{what} must not be an empty list")
            return [one(x, v.line_of(i)) for i, x in enumerate(v)]
        return one(v, line)

    def string(self, v, line, what) -> str:
        if not isinstance(v, str) or not v.strip():
            self.fail(line, f"{what} must be a non-empty string, got {kind_of(v)}")
        return v

    def unit(self, v, line, what="unit"):
        if v is None:
            return None
        self.string(v, line, what)
        try:
            units.check_known(v)
        except units.UnitError as e:
            self.fail(line, f"{what}: {e}")
        return units.canonical(v)

    def ref(self, text, line, what, allow_signal=True) -> Ref:
        if not isinstance(text, str):
            self.fail(line, f"{what} must be a name like plant.theta, got {kind_of(text)}")
        try:
            comp, var = split_name(text)
        except NameSyntaxError as e:
            self.fail(line, f"{what}: {e} (write comp.var, e.g. plant.theta, "
                      "ctrl.p_Crane.e[1], m.der(x))")
        if var is None and not allow_signal:
            self.fail(line, f"{what} {text.strip()!r} must be comp.var (e.g. plant.theta)")
        return Ref(comp, var, line, text.strip())

    def quantity(self, v, line, what) -> Quantity:
        if isinstance(v, dict):
            self.keys(v, ("value", "unit"), what, required=("value",))
            return Quantity(self.numbers(v["value"], v.line_of("value"), what),
                            self.unit(v.get("unit"), v.line_of("unit")), v.line,
                            _nesting(v["value"]))
        if isinstance(v, (bool, str)):
            # Boolean, String and Enumeration-item values: the plan checks them by type
            return Quantity(v if isinstance(v, bool) else str(v), None, line)
        return Quantity(self.numbers(v, line, what), None, line, _nesting(v))


def kind_of(v) -> str:
    return {dict: "a mapping", MDict: "a mapping", list: "a list", MList: "a list",
            str: "a string", bool: "a boolean", int: "a number", float: "a number",
            type(None): "nothing"}.get(type(v), type(v).__name__)


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file (stage 1, no FMU touched)."""
    path = Path(path)
    if not path.is_absolute() and not path.exists():
        from ..workspace import current
        inside = current().root / path     # a workspace path, from any folder
        path = inside if inside.is_file() else path
    file = str(path)
    if not path.is_file():
        near = [p.stem for p in path.parent.glob("*.yaml")] if path.parent.is_dir() else []
        raise ScenarioError(file, 0, "no such scenario file" + did_you_mean(path.stem, near))
    stem = path.stem if path.suffix in (".yaml", ".yml") else None
    if path.suffix == ".ssp":       # an archive made by any SSP tool, run as it is
        from ..ssp.importer import ssp_scenario_doc
        # its lines are the SSD's: messages name <archive>:SystemStructure.ssd:<line>
        sc = parse_doc(ssp_scenario_doc(path), f"{file}:SystemStructure.ssd",
                       base=path.parent)
        sc.file, sc.lines_of = file, f"{file}:SystemStructure.ssd"
    elif path.suffix == ".xml":     # libcosim's OspSystemStructure.xml, run as it is
        from ..ssp.osp import osp_scenario_doc
        sc = parse_doc(osp_scenario_doc(path), file, base=path.parent)
    else:
        sc = parse(read_text(path, file), file, base=path.parent, stem=stem)
    from .in_sample import refuse_in_sample
    refuse_in_sample(sc)        # a claim on a run its controller's design saw must be a fit
    return sc


def read_text(path: Path, file: str) -> str:
    """The file as UTF-8 text; undecodable bytes or an unreadable file are a one-line error."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioError(file, 0, f"cannot read the file: {e.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise ScenarioError(file, line, f"not UTF-8 text (byte 0x{data[e.start]:02x} at "
                            f"offset {e.start}); save the file as UTF-8") from None


def parse(text: str, file: str, base: Path | None = None, stem: str | None = None) -> Scenario:
    return parse_doc(load_yaml(text, file), file, base, stem)


def parse_doc(doc, file: str, base: Path | None = None, stem: str | None = None) -> Scenario:
    """Check an already-read YAML document (cosim.batch edits one per sweep point)."""
    c = Checker(file)
    doc = c.mapping(doc, 1, "a scenario file")
    if "system" in doc:         # an SSP archive's components and connections (cosim.ssp)
        from ..ssp.importer import merge_system
        doc = merge_system(doc, file, base)
    notes = list(getattr(doc, "notes", []))
    c.keys(doc, TOP_KEYS, "the scenario", required=("name", "components"))
    if "stop_time" not in doc or "start_time" not in doc:
        _default_times(c, doc, base)
    L = doc.line_of
    name = c.string(doc["name"], L("name"), "name")
    bad = name_problem(name)
    if bad:
        c.fail(L("name"), f"name {name[:40]!r}: {bad}")
    if stem is not None and name != stem:
        # results go to results/<name>/: a name unlike the file's would overwrite another's
        c.fail(L("name"), f"name {name!r} differs from the file name {stem!r}; they must be "
               "equal (rename one)")
    stop = c.number(doc["stop_time"], L("stop_time"), "stop_time", positive=True)
    start = c.number(doc.get("start_time", 0.0), L("start_time"), "start_time", nonneg=True)
    if start >= stop:
        c.fail(L("start_time") if "start_time" in doc else L("stop_time"),
               f"start_time ({start:g} s) must be below stop_time ({stop:g} s)")
    step = c.number(doc.get("step", 1e-3), L("step"), "step", positive=True)
    if stop - start < step * (1 - 1e-12):
        c.fail(L("stop_time"), f"stop_time ({stop:g} s) is below the step ({step:g} s)"
               if not start else f"the run from {start:g} s to {stop:g} s is shorter than the "
               f"step ({step:g} s)")
    if (stop - start) / step > 5e7:
        c.fail(L("step"), f"step {step:g} s gives {(stop - start)/step:.3g} communication "
               "points; too many")
    rstep = step
    if "record_step" in doc:
        rstep = c.number(doc["record_step"], L("record_step"), "record_step", positive=True)
        k = rstep / step
        if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
            c.fail(L("record_step"), f"record_step ({rstep:g} s) must be a whole multiple of "
                   f"step ({step:g} s)")
        if rstep > stop - start:
            c.fail(L("record_step"), f"record_step ({rstep:g} s) is above stop_time ({stop:g} s)"
                   if not start else f"record_step ({rstep:g} s) is longer than the run")
    comps = _components(c, doc["components"], L("components"), base, step)
    solver = _solver(c, doc.get("solver"), L("solver"))
    signals, sig_lines = _signals(c, doc.get("signals", MDict()), L("signals"), base, stop)
    for s in signals:
        if s in comps:
            c.fail(sig_lines[s], f"signal {s!r} has the name of a component; rename one")
    conns = _connections(c, doc.get("connections", MList()), L("connections"))
    events = _events(c, doc.get("events", MList()), L("events"), stop)
    for e in events:
        if e.at < start:
            c.fail(e.line, f"event at {e.at:g} s is before start_time ({start:g} s)")
    record = _reflist(c, doc.get("record", MList()), L("record"), "record entry")
    plots = _plots(c, doc.get("plots", MList()), L("plots"))
    expect = _expects(c, doc.get("expect", MList()), L("expect"), stop)
    known = doc.get("known_disagreement")
    if known is not None:
        c.string(known, L("known_disagreement"), "known_disagreement")
    # Names used anywhere must be a component or a signal (stage 1 can check that much).
    for r in ([x.src for x in conns] + [x.dst for x in conns] + record
              + [s for p in plots for s in p.signals] + [s for e in expect for s in e.signals]
              + [e.options["reference"] for e in expect if isinstance(e.options.get("reference"), Ref)]
              + [s.target for e in events for s in e.sets]):
        if r.var is None:
            if r.comp not in signals:
                c.fail(r.line, f"{r.text!r} is neither a signal nor comp.var"
                       + did_you_mean(r.comp, list(signals) + list(comps)))
        elif r.comp not in comps:
            c.fail(r.line, f"unknown component {r.comp!r} in {r.text!r}" + did_you_mean(r.comp, comps))
    for x in conns:
        if x.dst.var is None:
            c.fail(x.line, f"the destination of {x.text!r} must be a component input (comp.var), "
                   "not a signal")
    for e in events:
        for s in e.sets:
            if s.target.var is None:
                c.fail(s.value.line, f"events set component variables, not signals: {s.target.text!r}")
    return Scenario(file, name, doc.get("description", "") or "", doc.get("paper", "") or "",
                    stop, step, comps, solver, signals, sig_lines, conns, events, record, plots,
                    expect, known, dict(doc.lines), rstep, _ending(c, doc),
                    _gym(c, doc.get("gym"), L("gym"), step, comps),
                    _communication(c, doc.get("communication"), L("communication"), step, rstep,
                                   stop),
                    _order(c, doc.get("communication"), L("communication")), notes, start,
                    _threads(c, doc.get("communication")))


# The coupling of co-simulation components at a communication point. gauss-seidel: in
# dependency order, a CS output is sampled after the inputs of that instant were set (a
# feedthrough output sees them); jacobi: every CS output is sampled before any input of the
# instant is set (as fmpy and libcosim step a system), so no CS output sees them.
ORDERS = ("gauss-seidel", "jacobi")


def _order(c, v, line):
    if not isinstance(v, dict) or "order" not in v:
        return "gauss-seidel"
    o = v["order"]
    if o not in ORDERS:
        c.fail(v.line_of("order"), f"communication.order must be one of {', '.join(ORDERS)}, "
               f"got {str(o)[:40]!r}")
    return o


MAX_THREADS = 64


def _threads(c, v):
    """communication.threads: how many lanes step the co-simulation components of a
    communication point in parallel (the compiled kernel; 1: one after the other)."""
    if not isinstance(v, dict) or "threads" not in v:
        return 1
    n = v["threads"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_THREADS:
        c.fail(v.line_of("threads"), f"communication.threads must be a whole number from 1 "
               f"to {MAX_THREADS}, got {str(n)[:40]!r}")
    return n


def _default_times(c, doc, base):
    """start_time and stop_time from the FMUs' DefaultExperiment, where the scenario gives
    none (read from their modelDescription.xml, cosim/scenario/experiment.py)."""
    from .experiment import default_start, default_stop
    comps = doc["components"]
    fmus = {}
    if isinstance(comps, dict):
        for name, spec in comps.items():
            text = spec.get("fmu") if isinstance(spec, dict) else spec
            if isinstance(text, str) and text.strip():
                fmus[str(name)] = _fmu_path(text, base)
    if "start_time" not in doc:
        t0 = default_start(fmus)
        if t0:
            doc["start_time"] = t0
            doc.lines["start_time"] = doc.line_of("components")
    if "stop_time" in doc:
        return
    t1, why = default_stop(fmus)
    if t1 is None or not t1 > 0:
        c.fail(doc.line_of("components"), "give stop_time: " + (why or f"the FMUs' "
               f"DefaultExperiment stopTime is {t1:g} s") + " (stop_time: end of the run, s)")
    doc["stop_time"] = t1
    doc.lines["stop_time"] = doc.line_of("components")


def _communication(c, v, line, step, rstep, stop):
    if v is None:
        return None
    v = c.mapping(v, line, "communication")
    c.keys(v, ("adaptive", "order", "threads"), "communication")
    if "adaptive" not in v:
        return None
    a = c.mapping(v["adaptive"], v.line_of("adaptive"), "communication.adaptive")
    c.keys(a, ("tol", "min_step", "max_step"), "communication.adaptive", required=("tol",))
    tol = c.number(a["tol"], a.line_of("tol"), "communication.adaptive.tol", positive=True)
    # a floor relative to the run's length: at most 1/MIN_STEP_RATIO steps at min_step, and
    # t + min_step always moves t (a min_step of 1e-300 would never end)
    # (or step, when smaller: never smaller steps than the fixed-step run would take)
    floor = min(stop * MIN_STEP_RATIO, step)
    lo = c.number(a.get("min_step", min(step, max(step * 1e-3, floor))), a.line_of("min_step"),
                  "communication.adaptive.min_step", positive=True)
    if lo < floor * (1 - 1e-12):
        c.fail(a.line_of("min_step"), f"communication.adaptive.min_step ({lo:g} s) must be at "
               f"least {floor:g} s here (stop_time x {MIN_STEP_RATIO:g}, or step if smaller: "
               f"at most {1 / MIN_STEP_RATIO:.0e} steps at min_step)")
    hi = c.number(a.get("max_step", rstep), a.line_of("max_step"),
                  "communication.adaptive.max_step", positive=True)
    if not lo <= step <= hi:
        c.fail(a.line, f"communication.adaptive: need min_step <= step <= max_step "
               f"({lo:g} <= {step:g} <= {hi:g} s; step is the first step tried)")
    return Adaptive(tol, lo, hi, a.line)


def _gym(c, v, line, step, comps):
    if v is None:
        return None
    v = c.mapping(v, line, "gym")
    c.keys(v, ("step", "observations", "actions", "reward", "terminate"), "gym",
           required=("observations", "actions"))
    h = c.number(v.get("step", step), v.line_of("step"), "gym.step", positive=True)
    n = h / step
    if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
        c.fail(v.line_of("step"), f"gym.step ({h:g} s) must be a whole multiple of step ({step:g} s)")
    obs = _reflist(c, v["observations"], v.line_of("observations"), "gym observation")
    acts = []
    for ln, item in mappings(c, v["actions"], v.line_of("actions"), "gym.actions",
                              "{name, low, high}", "an action"):
        c.keys(item, ("name", "low", "high"), "an action", required=("name", "low", "high"))
        ref = c.ref(item["name"], item.line_of("name"), "action")
        lo = c.number(item["low"], item.line_of("low"), "action low")
        hi = c.number(item["high"], item.line_of("high"), "action high")
        if not lo < hi:
            c.fail(item.line_of("high"), f"action {ref.text}: high ({hi:g}) must be above "
                   f"low ({lo:g})")
        acts.append((ref, lo, hi))
    if not acts:
        c.fail(v.line_of("actions"), "gym.actions must list at least one input")

    def weights(key, what, positive):
        if key not in v:
            return {}
        m = c.mapping(v[key], v.line_of(key), f"gym.{key}")
        if key == "reward":
            c.keys(m, ("quadratic",), "gym.reward", required=("quadratic",))
            m = c.mapping(m["quadratic"], m.line_of("quadratic"), "gym.reward.quadratic")
        out = {}
        for name, w in m.items():
            r = c.ref(name, m.line_of(name), what)
            out[r.text] = c.number(w, m.line_of(name), f"{what} {r.text}", positive=positive,
                                   nonneg=not positive)
        return out
    for r in obs + [a[0] for a in acts]:
        if r.var is None or r.comp not in comps:
            c.fail(r.line, f"gym: {r.text!r} must be comp.var of a component"
                   + did_you_mean(r.comp, comps))
    return GymSpec(h, obs, acts, weights("reward", "reward weight", False),
                   weights("terminate", "termination limit", True), v.line)


def _ending(c, doc):
    if "ending" not in doc:
        return None
    v = doc["ending"]
    if v not in ENDINGS:
        c.fail(doc.line_of("ending"), f"ending {v!r} must be one of: "
               + "; ".join(f"{k} ({w})" for k, w in ENDINGS.items()))
    return v


def _components(c, v, line, base, step):
    v = c.mapping(v, line, "components")
    if not v:
        c.fail(line, "components must list at least one FMU")
    out = {}
    for name, spec in v.items():
        ln = v.line_of(name)
        if not isinstance(name, str) or not IDENT.fullmatch(name):
            c.fail(ln, f"component name {name!r} must be an identifier")
        if isinstance(spec, str):
            spec = MDict(fmu=spec)
            spec.line, spec.lines = ln, {"fmu": ln}
        spec = c.mapping(spec, ln, f"component {name!r}")
        c.keys(spec, ("fmu", "interface", "parameters", "start", "step"), f"component {name!r}",
               required=("fmu",))
        text = c.string(spec["fmu"], spec.line_of("fmu"), f"{name}.fmu")
        fmu = _fmu_path(text, base)
        iface = spec.get("interface", "auto")
        if iface not in INTERFACES:
            c.fail(spec.line_of("interface"), f"interface {iface!r} of {name!r} must be "
                   "model-exchange or co-simulation" + did_you_mean(iface, INTERFACES))
        params = _quantities(c, spec.get("parameters", MDict()), spec.line_of("parameters"),
                             f"{name}.parameters")
        start = _quantities(c, spec.get("start", MDict()), spec.line_of("start"), f"{name}.start")
        cstep = None
        if "step" in spec:
            if INTERFACES[iface] == "me":
                c.fail(spec.line_of("step"), f"{name}: a step only applies to co-simulation "
                       "components (model-exchange ones run on the solver's steps)")
            cstep = c.number(spec["step"], spec.line_of("step"), f"{name}.step", positive=True)
            k = cstep / step
            if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
                c.fail(spec.line_of("step"), f"{name}.step ({cstep:g} s) must be a whole "
                       f"multiple of the communication step ({step:g} s)")
        out[name] = ComponentSpec(name, fmu, text, INTERFACES[iface], params, start, cstep, ln)
    return out


def _fmu_path(text, base):
    """`coaxial_arm` means the workspace's fmus/coaxial_arm.fmu (cosim/workspace.py); a path
    is taken from the current folder, else the scenario file's folder, else the workspace's
    root."""
    from ..workspace import current
    root = current().root
    p = Path(text)
    if p.suffix != ".fmu" and "/" not in text:
        p = Path("fmus") / f"{text}.fmu"
        return p if p.exists() or Path.cwd().resolve() == root else root / p
    if not p.is_absolute() and not p.exists():
        for folder in ([base] if base is not None else []) + [root]:
            if (folder / p).exists():
                return folder / p
    return p


def _nesting(v):
    """The shape of a nested list as written ((2, 3): two rows of three), () for a number,
    None for rows of different lengths."""
    if not isinstance(v, list):
        return ()
    subs = [_nesting(x) for x in v]
    if any(x is None for x in subs) or len(set(subs)) > 1:
        return None
    return (len(v),) + (subs[0] if subs else ())


def _quantities(c, v, line, what):
    v = c.mapping(v, line, what)
    out = {}
    for k, q in v.items():
        if not isinstance(k, str):
            c.fail(v.line_of(k), f"{what}: {k!r} is not a variable name")
        out[k] = c.quantity(q, v.line_of(k), f"{what}.{k}")
    return out


def _solver(c, v, line):
    if v is None:
        return Solver(line=line)
    v = c.mapping(v, line, "solver")
    c.keys(v, ("method", "rtol", "atol", "max_step", "loops", "cs_feedthrough"), "solver")
    cs_ft = v.get("cs_feedthrough", "declared")
    if cs_ft not in CS_FEEDTHROUGH:
        c.fail(v.line_of("cs_feedthrough"), "solver.cs_feedthrough must be one of "
               f"{', '.join(CS_FEEDTHROUGH)}, got {str(cs_ft)[:40]!r}")
    m = v.get("method", "cvode-bdf")
    if m not in SOLVERS:
        c.fail(v.line_of("method"), f"solver method {m!r} unknown" + did_you_mean(m, SOLVERS))
    rtol = c.number(v.get("rtol", 1e-6), v.line_of("rtol"), "solver.rtol", positive=True)
    atol = c.number(v.get("atol", rtol * 1e-2), v.line_of("atol"), "solver.atol", positive=True)
    if rtol >= 1:
        c.fail(v.line_of("rtol"), f"solver.rtol must be < 1, got {rtol:g}")
    ms = c.number(v.get("max_step", math.inf), v.line_of("max_step"), "solver.max_step",
                  positive=True) if "max_step" in v else math.inf
    loop_tol, loop_iter, loop_jac = Solver.loop_tol, Solver.loop_max_iter, Solver.loop_jacobian
    if "loops" in v:
        lp = c.mapping(v["loops"], v.line_of("loops"), "solver.loops")
        c.keys(lp, ("tol", "max_iter", "jacobian"), "solver.loops")
        if "tol" in lp:
            loop_tol = c.number(lp["tol"], lp.line_of("tol"), "solver.loops.tol", positive=True)
            if loop_tol >= 1:
                c.fail(lp.line_of("tol"), f"solver.loops.tol must be < 1, got {loop_tol:g}")
        if "max_iter" in lp:
            n = c.number(lp["max_iter"], lp.line_of("max_iter"), "solver.loops.max_iter",
                         positive=True)
            if n != int(n) or n > 10000:
                c.fail(lp.line_of("max_iter"), "solver.loops.max_iter must be a whole number "
                       f"from 1 to 10000, got {n:g}")
            loop_iter = int(n)
        if "jacobian" in lp:
            loop_jac = lp["jacobian"]
            if loop_jac not in LOOP_JACOBIANS:
                c.fail(lp.line_of("jacobian"), f"solver.loops.jacobian must be one of "
                       f"{', '.join(LOOP_JACOBIANS)}, got {str(loop_jac)[:40]!r}")
    return Solver(m, rtol, atol, ms, v.line, loop_tol, loop_iter, loop_jac, cs_ft)


def _signals(c, v, line, base, stop):
    v = c.mapping(v, line, "signals")
    out, lines = {}, {}
    for name, spec in v.items():
        ln = v.line_of(name)
        if not isinstance(name, str) or not IDENT.fullmatch(name):
            c.fail(ln, f"signal name {name!r} must be an identifier")
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            spec = MDict(constant=spec)
            spec.line, spec.lines = ln, {"constant": ln}
        spec = c.mapping(spec, ln, f"signal {name!r}")
        kinds = [k for k in spec if k in signal_kinds.KINDS]
        c.keys(spec, list(signal_kinds.KINDS) + ["unit"], f"signal {name!r}")
        if len(kinds) != 1:
            c.fail(spec.line, f"signal {name!r} needs exactly one of "
                   + ", ".join(signal_kinds.KINDS) + (f"; got {kinds}" if kinds else ""))
        kind = kinds[0]
        unit = c.unit(spec.get("unit"), spec.line_of("unit"), f"signal {name!r} unit") or ""
        args = spec[kind]
        kl = spec.line_of(kind)
        out[name] = signal_kinds.read(c, name, kind, args, kl, unit, base, stop)
        lines[name] = ln
    return out, lines


def _connections(c, v, line):
    if not isinstance(v, list):
        c.fail(line, f"connections must be a list of 'src -> dst' strings, got {kind_of(v)}")
    out = []
    for i, item in enumerate(v):
        ln = v.line_of(i)
        factor, offset = None, 0.0
        if isinstance(item, dict):       # a linear transformation: {connect, factor, offset}
            c.keys(item, ("connect", "factor", "offset"), "a connection", required=("connect",))
            factor = c.number(item.get("factor", 1.0), item.line_of("factor"), "connection factor")
            offset = c.number(item.get("offset", 0.0), item.line_of("offset"), "connection offset")
            item = item["connect"]
        if not isinstance(item, str):
            c.fail(ln, f"connection must be a string 'src -> dst' (or {{connect: 'src -> dst', "
                   f"factor: f, offset: o}}), got {kind_of(item)}")
        try:
            a, b = split_connection(item)
        except NameSyntaxError as e:
            c.fail(ln, f"connection {e}")
        src = c.ref(a, ln, "connection source")
        dst = c.ref(b, ln, "connection destination")
        out.append(ConnectionSpec(src, dst, ln, item.strip(), factor, offset))
    return out


def mappings(c, v, line, what, form, item_name):
    """The (line, mapping) items of a list of mappings, or fail naming the expected form."""
    if not isinstance(v, list):
        c.fail(line, f"{what} must be a list of {form}, got {kind_of(v)}")
    return [(v.line_of(i), c.mapping(item, v.line_of(i), item_name)) for i, item in enumerate(v)]


def _events(c, v, line, stop):
    out = []
    for ln, item in mappings(c, v, line, "events", "{at: t, set: {comp.var: value}}",
                              "an event"):
        c.keys(item, ("at", "set", "note"), "an event", required=("at", "set"))
        at = c.number(item["at"], item.line_of("at"), "event time `at`", nonneg=True)
        if at > stop:
            c.fail(item.line_of("at"), f"event at {at:g} s is after stop_time ({stop:g} s)")
        sets = c.mapping(item["set"], item.line_of("set"), "event `set`")
        if not sets:
            c.fail(item.line_of("set"), "event `set` is empty")
        specs = []
        for k, val in sets.items():
            kl = sets.line_of(k)
            specs.append(SetSpec(c.ref(k, kl, "event target", allow_signal=False),
                                 c.quantity(val, kl, f"value of {k}")))
        out.append(EventSpec(at, specs, ln))
    return sorted(out, key=lambda e: e.at)


def _reflist(c, v, line, what):
    if isinstance(v, str):
        v = MList([v])
        v.line, v.lines = line, [line]
    if not isinstance(v, list):
        c.fail(line, f"{what} must be a list of names, got {kind_of(v)}")
    return [c.ref(x, v.line_of(i), what) for i, x in enumerate(v)]


def _plots(c, v, line):
    out = []
    for ln, item in mappings(c, v, line, "plots", "{title, signals, unit}", "a plot"):
        c.keys(item, ("title", "signals", "unit"), "a plot", required=("signals",))
        out.append(PlotSpec(str(item.get("title", "")),
                            _reflist(c, item["signals"], item.line_of("signals"), "plot signal"),
                            c.unit(item.get("unit"), item.line_of("unit")), ln))
    return out


_EXPECT_KEYS = ("metric", "signal", "signals", "window", "unit", "claim", "fit", "check", "paper",
                "known_disagreement", "band", "reference", "at", "limit", "tol") + COMPARISONS


def _expects(c, v, line, stop):
    return [expect_item(c, item, ln, stop)
            for ln, item in mappings(c, v, line, "expect", "{metric, signal, below/above/...}",
                                      "an expectation")]


def _band(c, v, line):
    """`band: 2%` (of the step, as stepinfo) or an absolute number in the expectation's unit."""
    if isinstance(v, str):
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*%\s*", v)
        if not m or not 0 < float(m.group(1)) < 100:
            c.fail(line, f"band {v!r}: give a percentage of the step like 2% or an absolute "
                         "number in the expectation's unit")
        return f"{float(m.group(1)):g}%"
    return c.number(v, line, "band", positive=True)


def band_fraction(band) -> float | None:
    """0.02 for '2%'; None for an absolute band."""
    return float(band[:-1]) / 100.0 if isinstance(band, str) else None


def expect_item(c, item, ln, stop, extra_keys=()):
    """One expectation mapping -> ExpectSpec (scenarios and cross-run claims share this)."""
    c.keys(item, _EXPECT_KEYS + tuple(extra_keys), "an expectation", required=("metric",))
    E = item.line_of
    metric = item["metric"]
    if metric not in METRICS:
        c.fail(E("metric"), f"unknown metric {metric!r}" + did_you_mean(metric, METRICS))
    if ("signal" in item) == ("signals" in item):
        c.fail(ln, "an expectation needs exactly one of signal: or signals:")
    refs = _reflist(c, item.get("signal", item.get("signals")), E("signal") if "signal" in item
                    else E("signals"), "expectation signal")
    if metric in TWO_SIGNAL_METRICS and len(refs) != 2:
        c.fail(E("signals") if "signals" in item else E("signal"),
               f"metric {metric} compares two scalar signals: signals: [a, b]")
    comps = [k for k in COMPARISONS if k in item]
    if len(comps) != 1:
        c.fail(ln, "an expectation needs exactly one of " + ", ".join(COMPARISONS))
    comp = comps[0]
    thr = item[comp]
    if comp == "between":
        if not isinstance(thr, list) or len(thr) != 2:
            c.fail(E(comp), "between must be [low, high]")
        thr = [c.number(x, E(comp), "between bound") for x in thr]
        if thr[0] > thr[1]:
            c.fail(E(comp), f"between [{thr[0]:g}, {thr[1]:g}]: low is above high")
    elif comp == "about":
        thr = c.number(thr, E(comp), "about")
        if "tol" not in item:
            c.fail(E(comp), f"about {thr:g} needs tol: the stated tolerance around it "
                            "(in the expectation's unit)")
    elif comp == "is":
        if not isinstance(thr, bool):
            c.fail(E(comp), f"`is` takes true or false, got {thr!r}")
    else:
        thr = c.number(thr, E(comp), comp)
    if metric == "balanced" and comp != "is":
        c.fail(E(comp), "metric balanced is checked with `is: true` or `is: false`")
    if metric != "balanced" and comp == "is":
        c.fail(E(comp), f"metric {metric} is a number; compare it with below/above/equals/between")
    window = None
    if "window" in item:
        w = item["window"]
        if not isinstance(w, list) or len(w) != 2:
            c.fail(E("window"), "window must be [t_start, t_end] in s")
        window = (c.number(w[0], E("window"), "window start", nonneg=True),
                  c.number(w[1], E("window"), "window end", nonneg=True))
        if window[1] <= window[0]:
            c.fail(E("window"), f"window [{window[0]:g}, {window[1]:g}] is empty")
        if window[1] > stop * (1 + 1e-12):
            c.fail(E("window"), f"window ends at {window[1]:g} s, after stop_time ({stop:g} s)")
    opts = {}
    for k in ("limit", "tol"):
        if k in item:
            opts[k] = c.number(item[k], E(k), k, positive=True)
    if "band" in item:
        if metric != "settling_time":
            c.fail(E("band"), f"band applies to settling_time, not to {metric}")
        opts["band"] = _band(c, item["band"], E("band"))
    elif metric == "settling_time":
        opts["band"] = DEFAULT_BAND
    if "at" in item:
        opts["at"] = c.number(item["at"], E("at"), "at", nonneg=True)
        if opts["at"] > stop:
            c.fail(E("at"), f"at {opts['at']:g} s is after stop_time ({stop:g} s)")
    elif metric == "value_at":
        c.fail(ln, "metric value_at needs at: <time in s>")
    if "reference" in item:
        r = item["reference"]
        if isinstance(r, str):
            opts["reference"] = c.ref(r, E("reference"), "reference")
        else:
            opts["reference"] = c.number(r, E("reference"), "reference")
    kd = item.get("known_disagreement")
    if kd is not None:
        c.string(kd, E("known_disagreement"), "known_disagreement")
    kinds = [k for k in KINDS if k in item]
    if len(kinds) != 1:
        c.fail(ln, "an expectation is a claim: (a paper's statement, tested on a run whose "
                   "design did not use it), a fit: (a target a design was tuned to) or a "
                   "check: (our own sanity check, not the paper's); give exactly one"
                   + (f", not {' and '.join(kinds)}" if kinds else ""))
    kind = kinds[0]
    text = c.string(item[kind], E(kind), kind)
    paper = item.get("paper")
    if paper is not None and not isinstance(paper, (str, int, float)) or isinstance(paper, bool):
        c.fail(E("paper"), "paper: the paper's number or statement (a number or a string)")
    if paper is None and comp == "about":
        paper = thr
    return ExpectSpec(metric, refs, comp, thr, c.unit(item.get("unit"), E("unit")), window,
                      opts, text, kd, ln, kind, paper)
