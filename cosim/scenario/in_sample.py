"""In-sample detection: a claim judged on a run its controller's design already saw.

A design file (controllers/designs/<controller>.yaml) lists under `saw:` every closed-loop
run its design computed: DE/GA cost runs, ANFIS training runs, fitted targets
(cosim.control.designs.seen_run). Each entry names the plant FMU, its start values and
parameters, the controller inputs held over the run (SI units; start values not listed are
0) and the window [0, T] s of the run's own time. The controller's FMU carries that list
(resources/provenance.json, cosim.provenance), so it is read from the FMU a scenario uses,
wherever the scenario file, the FMU or a copy of it lies. An FMU whose provenance cannot be
read (a foreign FMU, one of ours built before FMUs carried it) is said once on stderr and
judged as before: against a design file of its name in the scenario folder's
../controllers/designs/, if there is one.

A scenario repeats a seen run over [t0, t0 + d] when its controller component uses that
design's FMU, its plant component the entry's plant FMU, the plant starts where the entry
starts and has the entry's parameters (where the scenario sets them), and the controller
inputs the entry lists hold the entry's values from t0 on. t0 is 0 or, for a plant that
starts at rest with every listed input 0 (an equilibrium, held until the inputs change),
the first time an input changes. d is the entry's T, cut where an input changes again or an
event fires. A `claim:` whose window overlaps such an interval is refused at load time
unless labelled `fit:` (checks, ours, may look at any run).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .. import provenance
from . import units
from .errors import ScenarioError

TOL = 1e-9          # SI values equal within this (design files store 12 digits)
_CACHE: dict = {}   # (FMU file, mtime, size) -> its provenance
_BESIDE: dict = {}  # (design file, mtime) -> its saw: list
UNREADABLE = object()   # an FMU whose provenance cannot be read
NOT_BUILT = object()    # an FMU file that does not exist (yet)
_MODEL_NAMES: dict = {}   # the same key -> the FMU's modelName
_WARNED: set = set()   # FMU files whose missing provenance was said already


def _key(fmu):
    """(resolved file, mtime, size) of an FMU file, or None when there is no such file."""
    p = Path(fmu)
    try:
        st = p.stat()
    except OSError:
        return None
    return (str(p.resolve()), st.st_mtime_ns, st.st_size) if p.is_file() else None


def fmu_provenance(fmu):
    """The design provenance the FMU file `fmu` carries (cosim.provenance, a dict); None for
    one of our plants (no design); UNREADABLE for any other FMU (said once on stderr);
    NOT_BUILT, silently, for a file not built yet (the plan reports a missing FMU; until then
    the workspace's design file of its name is what there is to go by)."""
    key = _key(fmu)
    if key is None:
        return NOT_BUILT
    if key not in _CACHE:
        try:
            _CACHE[key] = provenance.read(fmu)
        except provenance.Unreadable as e:
            _CACHE[key] = UNREADABLE
            if key[0] not in _WARNED:
                _WARNED.add(key[0])
                print(f"warning: {fmu}: {e}; its claims are judged as written (there is no "
                      "record of what its design saw to check them against)", file=sys.stderr)
    return _CACHE[key]


def designs_dir(scenario_file) -> Path:
    """controllers/designs/ of the workspace (cosim/workspace.py) the scenario is run in:
    where a design is looked up for an FMU that does not carry its own provenance (one of
    ours built before provenance existed, or not built yet)."""
    from ..workspace import current
    return current().designs


def _seen_beside(scenario_file, controller: str):
    """The `saw:` list of a design file beside the scenario's folder, or None."""
    p = designs_dir(scenario_file) / f"{controller}.yaml"
    if not p.is_file():
        return None
    key = (str(p), p.stat().st_mtime_ns)
    if key not in _BESIDE:
        import yaml
        try:
            doc = yaml.safe_load(p.read_text()) or {}
        except (yaml.YAMLError, OSError, UnicodeDecodeError):
            doc = {}
        saw = doc.get("saw") if isinstance(doc, dict) else None
        _BESIDE[key] = saw if isinstance(saw, list) else None
    return _BESIDE[key]


def _design_runs(sc, comp):
    """(controller, saw: list) of the design behind a component's FMU, or None."""
    prov = fmu_provenance(comp.fmu)
    if prov is NOT_BUILT:
        saw = _seen_beside(sc.file, comp.fmu.stem) if sc.file else None
        return (comp.fmu.stem, saw) if saw else None
    if prov is UNREADABLE:
        return None
    return (prov["controller"], prov["saw"]) if prov else None


def _names(fmu) -> set:
    """What an entry's `plant` may name: the FMU file's stem, and the model's own name (a
    renamed copy of the plant FMU is still that plant)."""
    key = _key(fmu)
    if key is not None and key not in _MODEL_NAMES:
        _MODEL_NAMES[key] = provenance.model_name(fmu)
    return {Path(fmu).stem, _MODEL_NAMES.get(key)} - {None}


def _si(q) -> float | list | None:
    """A scenario Quantity in SI units (None for text or booleans)."""
    v = q.value
    if isinstance(v, (bool, str)):
        return None
    f = units.UNITS[units.canonical(q.unit)][1] if q.unit else 1.0
    return [x * f for x in v] if isinstance(v, list) else v * f


def _close(a, b) -> bool:
    return a is not None and abs(float(a) - float(b)) <= TOL * max(1.0, abs(float(b)))


def _input_fns(sc, ctrl: str, names):
    """{input name: t -> SI value or None (driven by a component)} for the inputs listed."""
    fns = {}
    for c in sc.connections:
        if c.dst.comp != ctrl:
            continue
        src = sc.signals.get(c.src.text) if c.src.var is None else None
        for n in names:
            base = n.split("[")[0]
            if c.dst.var == n:
                idx = None
            elif c.dst.var == base and "[" in n:
                idx = int(n[len(base) + 1:-1]) - 1
            else:
                continue
            if src is None:
                fns[n] = lambda t: None
                continue
            f = units.UNITS[units.canonical(src.unit)][1] if src.unit else 1.0

            def fn(t, s=src, i=idx, f=f):
                v = np.ravel(s(t))
                return float(v[0 if i is None else i]) * f if (i or 0) < len(v) else None
            fns[n] = fn
    for n in names:                       # an unconnected input keeps its start value, 0
        fns.setdefault(n, lambda t: 0.0)
    return fns


def seen_intervals(sc) -> list[tuple[str, str, float, float]]:
    """(controller, what, t0, t1): the intervals of this run that repeat a run a design saw."""
    out = []
    for ctrl, comp in sc.components.items():
        design = _design_runs(sc, comp)
        if design is None:
            continue
        name, saw = design
        for entry in saw:
            iv = _repeats(sc, ctrl, entry) if isinstance(entry, dict) else None
            if iv is not None:
                out.append((name, str(entry.get("what", "")), *iv))
    return out


def _repeats(sc, ctrl, entry):
    plants = [c for c in sc.components.values() if entry.get("plant") in _names(c.fmu)]
    if len(plants) != 1:
        return None
    plant = plants[0]
    start = {k: _si(q) for k, q in plant.start.items()}
    want = dict(entry.get("start") or {})
    for k in set(start) | set(want):
        if not _close(start.get(k, 0.0), want.get(k, 0.0)):
            return None
    for k, v in (entry.get("parameters") or {}).items():
        if k in plant.parameters and not _close(_si(plant.parameters[k]), v):
            return None
    inputs = dict(entry.get("inputs") or {})
    fns = _input_fns(sc, ctrl, inputs)
    grid = np.linspace(0.0, sc.stop_time, int(min(sc.stop_time / sc.step, 20000)) + 1)

    def values(t):
        return {n: fns[n](t) for n in inputs}

    def changes_after(t0):
        """The first grid time after t0 at which an input differs from its value at t0."""
        v0 = values(t0)
        for t in grid[grid > t0]:
            if any(v is None or not _close(v, v0[n]) for n, v in values(t).items()):
                return float(t)
        return math.inf
    t0 = 0.0
    at_rest = all(_close(v, 0.0) for v in start.values() if not isinstance(v, list))
    if at_rest and all(_close(v, 0.0) for v in values(0.0).values()):
        # resting with zero inputs is an equilibrium: the run starts when an input changes
        first = changes_after(0.0)
        if not math.isfinite(first):
            return None
        before = float(grid[max(0, int(np.searchsorted(grid, first)) - 1)])
        t0 = _change_time(fns, inputs, before, grid)
    now = values(t0 + 1e-9)
    if any(not _close(now[n], v) for n, v in inputs.items()):
        return None
    w = entry.get("window") or [0.0, 0.0]
    t1 = min(t0 + float(w[1]) - float(w[0]), changes_after(t0 + 1e-9),
             min((e.at for e in sc.events if e.at > t0 + 1e-12), default=math.inf))
    return (t0, t1) if t1 > t0 else None


def _change_time(fns, inputs, t_before, grid):
    """Where, between t_before and the next grid point, an input leaves its value (bisection)."""
    i = int(np.searchsorted(grid, t_before, side="right"))
    if i >= len(grid):
        return t_before
    lo, hi = t_before, float(grid[i])
    v0 = {n: fns[n](lo) for n in inputs}
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if all(_close(fns[n](mid), v0[n]) for n in inputs):
            lo = mid
        else:
            hi = mid
    return hi


def overlaps(window, stop, t0, t1) -> bool:
    a, b = window if window else (0.0, stop)
    return a < t1 - 1e-9 and b > t0 + 1e-9


def refuse_in_sample(sc) -> None:
    """ScenarioError at the first `claim:` judged on a run its controller's design saw."""
    if not any(e.kind == "claim" for e in sc.expect):
        return                  # nothing to judge, nothing to read (or to warn about)
    seen = seen_intervals(sc)
    for e in sc.expect:
        if e.kind != "claim":
            continue
        for ctrl, what, t0, t1 in seen:
            if overlaps(e.window, sc.stop_time, t0, t1):
                raise ScenarioError(sc.file, e.line, in_sample_message(ctrl, what, t0, t1))


def in_sample_message(ctrl, what, t0, t1) -> str:
    return (f"this claim is judged on {t0:g}-{t1:g} s of a run the design of {ctrl} saw "
            f"({what}; controllers/designs/{ctrl}.yaml, saw:): label it fit: (a design "
            "target, not counted as reproduced) or judge it on a run the design did not see")
