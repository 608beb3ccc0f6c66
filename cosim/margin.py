"""`python -m cosim margin SCENARIO`: how far the communication step can grow.

Two numbers per scenario:

- the largest communication step h at which every claim that holds at the scenario's own
  step still holds (and the run still ends as it should), found by doubling h until one
  fails, then bisecting (in log h) between the last step that held and the first that did
  not; the record step grows with h (a whole multiple of it);
- for each controller with a stored design, the step at which its closed loop, linearised
  and sampled through a zero-order hold of period h, stops being stable (spectral radius 1;
  cosim.control.sampling), found the same way.

The first is measured on the nonlinear co-simulation, the second is the linear prediction:
a claim may fail before the loop goes unstable (accuracy) or, for a controller integrated
with the plant (model exchange), the sampled-loop bound says what a sampled deployment would
need. Each run takes a few seconds; a margin search takes about 10-15 runs. The result is
stored in results/margins/<name>.json with the content key of the scenario (its bytes, tables
and FMUs, as the report's cache): the report shows it beside the scenario's runs while the
key still matches.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

HELD = ("holds", "known_disagreement_now_holds")


@dataclass
class Margin:
    scenario: str
    nominal: float
    claims: list[str]                     # the claims that hold at the nominal step
    holds_up_to: float | None = None      # largest step tried at which they all hold
    fails_at: float | None = None         # smallest step tried at which one does not
    failed: list[str] = field(default_factory=list)
    sampled: dict = field(default_factory=dict)   # controller -> (stable below, unstable at)
    runs: int = 0

    def lines(self) -> list[str]:
        out = [f"{self.scenario}: nominal step {_s(self.nominal)}, {len(self.claims)} claims "
               "holding there"]
        if not self.claims:
            out.append("  no claim holds at the nominal step: nothing to keep")
        elif self.fails_at is None:
            out.append(f"  every claim still holds at h = {_s(self.holds_up_to)} (the largest "
                       "step tried)")
        else:
            out.append(f"  every claim holds up to h = {_s(self.holds_up_to)}; at "
                       f"{_s(self.fails_at)}: " + "; ".join(self.failed))
        for ctrl, (ok, bad) in self.sampled.items():
            if bad is None:
                out.append(f"  sampled loop of {ctrl}: stable up to at least {_s(ok)}")
            elif ok is None:
                out.append(f"  sampled loop of {ctrl}: unstable already at {_s(bad)}")
            else:
                out.append(f"  sampled loop of {ctrl}: stable up to {_s(ok)}, unstable from "
                           f"{_s(bad)} (linearised, zero-order hold)")
        out.append(f"  ({self.runs} runs)")
        return out


    def summary(self) -> str:
        """One line for the report."""
        parts = []
        if self.claims:
            parts.append(f"claims hold up to h = {_s(self.holds_up_to)}"
                         + (f" (one fails at {_s(self.fails_at)})" if self.fails_at else
                            " (the largest step tried)"))
        for ctrl, (ok, bad) in self.sampled.items():
            parts.append(f"sampled {ctrl} " + (f"unstable from {_s(bad)}" if bad else
                                               f"stable up to {_s(ok)}"))
        return "; ".join(parts) or "no claim holds at the nominal step"


def store(m: "Margin", scenario_file, out_root="results") -> Path:
    """results/margins/<name>.json (atomic, 0644) with the scenario's content key."""
    import json
    import os
    import tempfile
    from .report.cache import content_key
    d = Path(out_root) / "margins"
    d.mkdir(parents=True, exist_ok=True)
    doc = {"key": content_key(Path(scenario_file)), "summary": m.summary(),
           "lines": m.lines(), "holds_up_to": m.holds_up_to, "fails_at": m.fails_at,
           "sampled": {k: list(v) for k, v in m.sampled.items()}}
    fd, tmp = tempfile.mkstemp(prefix=f".{m.scenario}.", dir=d)
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=1)
    os.chmod(tmp, 0o644)
    path = d / f"{m.scenario}.json"
    os.replace(tmp, path)
    return path


def stored_summary(scenario_file, out_root="results") -> str | None:
    """The stored margin's line while the scenario's content is unchanged, else None."""
    import json
    from .report.cache import content_key
    f = Path(out_root) / "margins" / f"{Path(scenario_file).stem}.json"
    try:
        doc = json.loads(f.read_text())
        return doc["summary"] if doc.get("key") == content_key(Path(scenario_file)) else None
    except (OSError, ValueError, KeyError):
        return None
    except Exception:           # an unreadable scenario: nothing to show
        return None


def _s(h) -> str:
    if h is None:
        return "?"
    if h < 1e-3:
        return f"{h * 1e6:.3g} us"
    if h < 1:
        return f"{h * 1e3:.3g} ms"
    return f"{h:.3g} s"


def _doc_at_step(path: Path, h: float):
    from .scenario import load_yaml
    from .scenario.schema import read_text
    doc = load_yaml(read_text(path, str(path)), str(path))
    rs = doc.get("record_step")
    doc["step"] = h
    if rs is not None:
        doc["record_step"] = h * max(1, math.ceil(float(rs) / h - 1e-9))
    return doc


def holding_claims(path: Path, h: float):
    """(claims holding, all judged claims' statements by status) of the run at step h."""
    from .master.plan import resolve
    from .runner import run
    from .scenario.schema import parse_doc
    sc = parse_doc(_doc_at_step(path, h), str(path), path.parent, path.stem)
    res = run(resolve(sc), progress=False)
    verdicts = [v for v in res.verdicts if v.get("kind") == "claim" or v.get("metric") == "ending"]
    return {(v.get("claim") or v["expect"]) for v in verdicts if v.get("status") in HELD}


def _search(ok, h0, max_factor, iterations):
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


def margin(path, max_factor=1024.0, iterations=5, sampled=True) -> Margin:
    from .scenario import load
    path = Path(path)
    sc = load(path)
    m = Margin(sc.name, sc.step, [])
    base = holding_claims(path, sc.step)
    m.runs = 1
    m.claims = sorted(base)
    failed = {}

    def ok(h):
        m.runs += 1
        now = holding_claims(path, h)
        lost = sorted(base - now)
        if lost:
            failed[h] = lost
        return not lost
    if base:
        m.holds_up_to, m.fails_at = _search(ok, sc.step, max_factor, iterations)
        m.failed = failed.get(m.fails_at, [])
    if sampled:
        m.sampled = sampled_margins(sc, max_factor, iterations)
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
        out[name] = _search(lambda h: bool(stable(h)), h0, max_factor * sc.step / h0,
                            iterations)
    return out
