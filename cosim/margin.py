"""`python -m cosim margin SCENARIO`: how coarse the coupling can be before a claim stops holding.

What h is depends on the scenario (`Coupling`):

- with co-simulation components, h is the communication step; every CS component keeps its
  multiple of it, and a sampled law's `sample_period` follows its step (they stay equal);
- with model exchange only, the communication step changes nothing but where the solver
  stops to record (the components are one ODE), so h is the controller's sample period: each
  component with a sampled law (its FMU declares a sample-period parameter) runs as its
  co-simulation FMU, exchanging every h through a zero-order hold, as a digital deployment
  would; with no such component there is nothing to vary.

Per claim and fit that holds as the scenario runs, the largest step tried at which that claim
still holds and the smallest at which it fails (with its value there). Every run judges every
claim, and the runs are kept by h: doubling from the scenario's step while some claim has not
failed, quartering while some claim fails at every step tried, then bisecting (in log h) the
widest bracket left until each is within `ratio` or `max_runs` runs were made; a bisection run
narrows every bracket it falls into, so a scenario costs about 10-20 runs in all, not that per
claim. "holds up to" is the largest step tried below the claim's first failure.

Also, for each controller with a stored design, the step at which its closed loop, linearised
and sampled through a zero-order hold of period h, stops being stable (cosim.control.sampling).
Stored in results/margins/<name>.json with the scenario's content key (cosim.report.cache);
`make report` computes the margins that are missing or stale (cosim/report/margins.py).
"""
from __future__ import annotations

import json
import math
import time
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import atomic, content_key

HELD = ("holds", "known_disagreement_now_holds")
KINDS = ("claim", "fit")          # the verdicts given a margin (our checks are not)
FORMAT = "cosim-margin 3"     # 3: a sampled law's states discretised as its FMU advances them (Euler)


def _s(h) -> str:
    if h is None:
        return "?"
    if h < 1e-3:
        return f"{h * 1e6:.3g} us"
    if h < 1:
        return f"{h * 1e3:.3g} ms"
    return f"{h:.3g} s"


@dataclass
class ClaimMargin:
    line: int
    text: str
    kind: str
    holds_up_to: float | None = None      # largest step tried below its first failure
    fails_at: float | None = None         # smallest step tried at which it does not hold
    failed_value: str = ""                # its value (and status) there

    def phrase(self) -> str:
        if self.fails_at is None:
            return f"holds up to h = {_s(self.holds_up_to)} (the largest step tried)"
        if self.holds_up_to is None:
            return f"fails at every step tried, from h = {_s(self.fails_at)} ({self.failed_value})"
        return (f"holds up to h = {_s(self.holds_up_to)}; fails at {_s(self.fails_at)} "
                f"({self.failed_value})")


@dataclass
class Margin:
    scenario: str
    nominal: float                        # the scenario's communication step
    varied: str                           # what h is, in words
    claims: list[ClaimMargin] = field(default_factory=list)   # those holding as run
    not_kept: list[str] = field(default_factory=list)  # claims and fits not holding as run
    holds_up_to: float | None = None      # every kept claim holds at every step tried to here
    fails_at: float | None = None         # the first step tried at which one does not
    sampled: dict = field(default_factory=dict)    # controller -> (stable below, unstable at)
    runs: int = 0
    seconds: float = 0.0

    def lines(self) -> list[str]:
        out = [f"{self.scenario}: {self.varied}"]
        if not self.claims:
            out.append("  no claim or fit to keep" + (" (none holds as the scenario runs)"
                                                      if self.not_kept else ""))
        for c in self.claims:
            out.append(f"  {c.kind} (line {c.line}) {c.text!r}: {c.phrase()}")
        if self.not_kept:
            out.append(f"  not searched (not holding as run): {len(self.not_kept)}")
        for ctrl, (ok, bad) in self.sampled.items():
            out.append(f"  sampled loop of {ctrl}: " + _sampled_words(ok, bad))
        out.append(f"  ({_runs(self.runs)}, {self.seconds:.1f} s)")
        return out

    def summary(self) -> str:
        """One line for the report's runs table."""
        parts = [self.varied]
        if self.claims:
            if self.fails_at is None:
                parts.append(f"every claim holds up to h = {_s(self.holds_up_to)} (the largest "
                             "step tried)")
            elif self.holds_up_to is None:
                parts.append(f"a claim fails at every step tried, from {_s(self.fails_at)}")
            else:
                parts.append(f"every claim holds up to h = {_s(self.holds_up_to)} (one fails "
                             f"at {_s(self.fails_at)})")
        for ctrl, (ok, bad) in self.sampled.items():
            parts.append(f"sampled {ctrl} " + (f"unstable from {_s(bad)}" if bad else
                                               f"stable up to {_s(ok)}"))
        parts.append(_runs(self.runs))
        return "; ".join(parts)


def _runs(n: int) -> str:
    return f"{n} run" + ("" if n == 1 else "s")


def _sampled_words(ok, bad) -> str:
    if bad is None:
        return f"stable up to at least {_s(ok)}"
    if ok is None:
        return f"unstable already at {_s(bad)}"
    return f"stable up to {_s(ok)}, unstable from {_s(bad)} (linearised, zero-order hold)"


# --- what h is ---------------------------------------------------------------------------------

@dataclass
class Coupling:
    follow: dict          # component -> (its step / the communication step, period parameter or None)
    varied: str           # in words
    integrated: bool      # True: the scenario runs these components as model exchange


def period_parameter(fmu: Path) -> tuple[str | None, float | None]:
    """(name, start) of the sample-period parameter a sampled law's FMU declares, else Nones."""
    import xml.etree.ElementTree as ET
    try:
        with zipfile.ZipFile(fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None, None
    tag = root.find(".//SampledCoSimulation")
    name = tag.get("periodParameter") if tag is not None else None
    if not name or root.find("CoSimulation") is None:
        return None, None
    for v in root.iter("ScalarVariable"):
        if v.get("name") == name:
            real = v.find("Real")
            try:
                return name, float(real.get("start"))
            except (AttributeError, TypeError, ValueError):
                return name, None
    return name, None


def coupling(sc, plan) -> Coupling:
    cs = [c.name for c in plan.cs]
    if cs:
        follow = {}
        for n in cs:
            spec = sc.components[n]
            ratio = round((spec.step or sc.step) / sc.step)
            p, _ = period_parameter(spec.fmu)
            follow[n] = (ratio, p if p and p not in spec.parameters else None)
        said = ", ".join(f"{n} every {'h' if r == 1 else f'{r} h'}"
                         + (", its sample period with it" if p else "")
                         for n, (r, p) in follow.items())
        return Coupling(follow, f"h = the communication step ({said})", False)
    follow = {}
    for n, spec in sc.components.items():
        p, _ = period_parameter(spec.fmu)
        if p:
            follow[n] = (1, p if p not in spec.parameters else None)
    if not follow:
        return Coupling({}, "nothing to vary: model exchange only and no sampled controller "
                        "(the communication step only sets where the solver stops)", True)
    names = ", ".join(follow)
    return Coupling(follow, f"h = {names}'s sample period ({names} integrated with the plant "
                    "as the scenario runs it; here its co-simulation FMU, zero-order hold, "
                    "exchanging every h)", True)


def _mdict(line, **kv):
    from .scenario.yamlnodes import MDict
    d = MDict(kv)
    d.line, d.lines = line, {k: line for k in kv}
    return d


def doc_at_step(path: Path, h: float, cp: Coupling | None = None):
    """The scenario's YAML document with communication step h (record step the nearest whole
    multiple of h to the scenario's), the components `cp` names following h."""
    from .scenario import load_yaml
    from .scenario.schema import read_text
    doc = load_yaml(read_text(path, str(path)), str(path))
    rs = doc.get("record_step")
    doc["step"] = h
    if rs is not None:
        doc["record_step"] = h * max(1, round(float(rs) / h))
    for name, (ratio, param) in (cp.follow.items() if cp else ()):
        comps = doc["components"]
        spec = comps[name]
        if isinstance(spec, str):
            spec = comps[name] = _mdict(comps.line_of(name), fmu=spec)
        spec["interface"] = "co-simulation"
        spec["step"] = ratio * h
        spec.lines.setdefault("step", spec.line)
        if param:
            if "parameters" not in spec:
                spec["parameters"] = _mdict(spec.line)
                spec.lines["parameters"] = spec.line
            spec["parameters"][param] = ratio * h
            spec["parameters"].lines.setdefault(param, spec["parameters"].line)
    return doc


def verdicts_at(path: Path, h: float | None, cp: Coupling | None = None) -> dict:
    """{line: verdict} of the run at step h (None: the scenario as it is)."""
    from .master.plan import resolve
    from .runner import run
    from .scenario import load
    from .scenario.schema import parse_doc
    sc = load(path) if h is None else parse_doc(doc_at_step(path, h, cp), str(path),
                                                path.parent, path.stem)
    res = run(resolve(sc), progress=False)
    return {v["line"]: v for v in res.verdicts if v.get("kind") in KINDS and v.get("line")}


def holding_claims(path, h, cp: Coupling | None = None) -> set[str]:
    """The statements of the claims and fits that hold in the run at step h."""
    return {v["claim"] or v["expect"] for v in verdicts_at(Path(path), h, cp).values()
            if v.get("status") in HELD}


def _value(v) -> str:
    from .analysis.claims import _fmt
    if v is None:
        return "absent"
    s = _fmt(v.get("value"), v.get("unit"))
    return s if v.get("status") == "fails" else f"{s}, {v.get('status', '').replace('_', ' ')}"


# --- the search --------------------------------------------------------------------------------

def bracket(tried: dict, key) -> tuple[float | None, float | None]:
    """(largest h below the first failure of `key`, its first failure or None) over the runs
    tried: {h: {key: held}}."""
    fails = [h for h, ok in tried.items() if not ok.get(key, False)]
    first = min(fails) if fails else None
    holds = [h for h, ok in tried.items() if ok.get(key, False) and (first is None or h < first)]
    return (max(holds) if holds else None), first


def next_step(tried: dict, keys, lo_limit, hi_limit, ratio) -> float | None:
    """The next h to run, or None when every bracket is narrow enough or at a limit."""
    hs = sorted(tried)
    br = {k: bracket(tried, k) for k in keys}
    if any(f is None for _, f in br.values()) and hs[-1] < hi_limit * (1 - 1e-9):
        return min(2 * hs[-1], hi_limit)
    if any(lo is None for lo, _ in br.values()) and hs[0] > lo_limit * (1 + 1e-9):
        return max(hs[0] / 4, lo_limit)
    wide = [(f / lo, lo, f) for lo, f in br.values() if lo and f and f / lo > ratio]
    if not wide:
        return None
    _, lo, f = max(wide)
    return math.sqrt(lo * f)


def margin(path, max_factor=1024.0, ratio=2 ** (1 / 16), max_runs=24, min_factor=1 / 256,
           sampled=True, log=None) -> Margin:
    """Per-claim step margins of one scenario (see the module docstring); `log(line)` hears
    about each run."""
    from .master import MasterError, load_plan
    path = Path(path)
    t0 = time.perf_counter()
    plan = load_plan(path)
    sc = plan.scenario
    cp = coupling(sc, plan)
    m = Margin(sc.name, sc.step, cp.varied)
    if cp.follow and any(e.kind in KINDS for e in sc.expect):   # (checks alone: nothing)
        nominal = verdicts_at(path, None)
        m.runs = 1
        keep = {ln: v for ln, v in nominal.items() if v.get("status") in HELD}
        m.not_kept = [v["claim"] or v["expect"] for ln, v in nominal.items() if ln not in keep]
        tried, seen = {}, {}

        def run_at(h):
            try:
                vs = verdicts_at(path, h, cp)
            except MasterError as e:     # the coupling broke the run: every claim fails there
                vs = {ln: {"value": None, "unit": "", "status": f"run failed: {e}"[:120]}
                      for ln in keep}
            m.runs += 1
            seen[h] = vs
            tried[h] = {ln: vs.get(ln, {}).get("status") in HELD for ln in keep}
            if log:
                lost = sum(not ok for ok in tried[h].values())
                log(f"  {sc.name}: h = {_s(h)}: {len(keep) - lost} of {len(keep)} hold")
        if keep:
            if not cp.integrated:        # the scenario's own step is its nominal run
                seen[sc.step] = nominal
                tried[sc.step] = {ln: True for ln in keep}
            else:
                run_at(sc.step)
            while m.runs < max_runs:
                h = next_step(tried, keep, sc.step * min_factor, sc.step * max_factor, ratio)
                if h is None:
                    break
                run_at(h)
            for ln, v in keep.items():
                lo, f = bracket(tried, ln)
                m.claims.append(ClaimMargin(ln, v["claim"] or v["expect"], v["kind"], lo, f,
                                            _value(seen[f].get(ln)) if f else ""))
            fails = [c.fails_at for c in m.claims if c.fails_at]
            m.fails_at = min(fails) if fails else None
            below = [h for h in tried if m.fails_at is None or h < m.fails_at]
            m.holds_up_to = max(below) if below else None
    if sampled:
        m.sampled = sampled_margins(sc, max_factor)
    m.seconds = time.perf_counter() - t0
    return m


def sampled_margins(sc, max_factor=1024.0, iterations=8) -> dict:
    """{controller: (stable below, unstable at)} for each component with a stored design,
    starting the search at the scenario's step (or lower when already unstable there)."""
    from .control.designs import design_path, load_design
    from .control.sampling import check_sampled
    out = {}
    for comp in sc.components.values():
        name = comp.fmu.stem
        if not design_path(name).is_file():
            continue
        design = load_design(name)

        def stable(h, name=name, design=design):
            try:
                return check_sampled(name, h, design, warn=False).stable
            except Exception:       # a design this check cannot linearise
                return None
        h0 = sc.step
        s0 = stable(h0)
        if s0 is None:
            continue
        while not s0 and h0 > sc.step / 1e4:      # unstable at the step: look below it
            h0 /= 4
            s0 = stable(h0)
        if not s0:
            out[name] = (None, h0)
            continue
        out[name] = _double_then_bisect(lambda h: bool(stable(h)), h0,
                                        max_factor * sc.step / h0, iterations)
    return out


def _double_then_bisect(ok, h0, max_factor, iterations):
    """(largest h that is ok, smallest h that is not or None) from h0 (ok) upwards."""
    lo, hi = h0, None
    h = h0
    while h < h0 * max_factor:
        h = min(2 * h, h0 * max_factor)
        if ok(h):
            lo = h
        else:
            hi = h
            break
    if hi is None:
        return lo, None
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


# --- stored margins ----------------------------------------------------------------------------

def margin_key(scenario_file) -> str:
    """The content key of the scenario (its bytes, tables, FMUs) under this format's name."""
    return content_key.margin_key(scenario_file, FORMAT)


def margin_path(name: str, out_root="results") -> Path:
    return Path(out_root) / "margins" / f"{name}.json"


def store(m: Margin, scenario_file, out_root="results") -> Path:
    """results/margins/<name>.json, written whole (temp file + rename, 0644): an interrupted
    write leaves the previous file as it was."""
    doc = {"format": FORMAT, "key": margin_key(scenario_file), "scenario": m.scenario,
           "nominal": m.nominal, "varied": m.varied, "summary": m.summary(), "lines": m.lines(),
           "holds_up_to": m.holds_up_to, "fails_at": m.fails_at,
           "claims": [dict(asdict(c), phrase=c.phrase()) for c in m.claims],
           "not_kept": m.not_kept, "sampled": {k: list(v) for k, v in m.sampled.items()},
           "runs": m.runs, "seconds": round(m.seconds, 2)}
    return atomic.write_json(margin_path(m.scenario, out_root), doc, 0o644, indent=1)


def load_stored(scenario_file, out_root="results") -> tuple[dict | None, str]:
    """(the stored margin, "current") while the scenario's content is unchanged; otherwise
    (None, why): "missing", "stale", or "damaged: ..." (one line)."""
    f = margin_path(Path(scenario_file).stem, out_root)
    if not f.is_file():
        return None, "missing"
    try:
        doc = json.loads(f.read_text())
        if not isinstance(doc, dict):
            raise ValueError("not a JSON object")
        if doc.get("format") != FORMAT:
            return None, "stale"          # an older format: computed again
        for k, t in (("key", str), ("summary", str), ("claims", list), ("runs", int)):
            if not isinstance(doc.get(k), t):
                raise ValueError(f"field {k!r} missing or not a {t.__name__}")
        for c in doc["claims"]:
            if not (isinstance(c, dict) and isinstance(c.get("line"), int)
                    and isinstance(c.get("phrase"), str)):
                raise ValueError("a claim entry without line and phrase")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        return None, f"damaged: {' '.join(str(e).split())[:120]}"
    try:
        current = doc["key"] == margin_key(scenario_file)
    except Exception:           # an unreadable scenario: nothing to show
        return None, "stale"
    return (doc, "current") if current else (None, "stale")


def stored_summary(scenario_file, out_root="results") -> str | None:
    """The stored margin's line while the scenario's content is unchanged, else None."""
    doc, _ = load_stored(scenario_file, out_root)
    return doc["summary"] if doc else None
