"""Compare a scenario run with its reference: per-signal |new - ref| <= atol + rtol*|ref|.

Tolerances have defaults here and may be overridden per scenario (and per signal) in
`scenarios/reference/tolerances.yaml`; metrics use their own tolerance; verdicts must match.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .reference import Reference

# Results are deterministic on one machine; these allow for last-bit differences between CPUs
# and libm builds while still seeing a 1 % change in any parameter or gain by orders of magnitude.
DEFAULT_TOLERANCE = {"atol": 1e-7, "rtol": 1e-6}
METRIC_TOLERANCE = {"atol": 1e-6, "rtol": 1e-5}


@dataclass
class Deviation:
    scenario: str
    item: str          # signal name, "metric:<name>", "verdict:<name>", or "structure"
    excess: float      # max over time of |err| / allowed; > 1 fails; inf for a structural change
    time: float | None
    error: float | None
    reference: float | None
    message: str = ""

    @property
    def failed(self) -> bool:
        return not self.excess <= 1.0


def load_tolerances(path: Path) -> dict:
    """The tolerances file, checked: every tolerance a mapping of atol/rtol to numbers >= 0
    (BadReference, one line `file:line: message`, otherwise)."""
    from ..scenario.errors import ScenarioError
    from ..scenario.yamlnodes import load_yaml
    from .reference import BadReference
    if not path.exists():
        return {}
    try:
        data = load_yaml(path.read_text(), str(path), empty=True)
    except (OSError, UnicodeDecodeError) as e:
        raise BadReference(f"{path}: cannot read it ({' '.join(str(e).split())[:120]})") \
            from None
    except ScenarioError as e:
        raise BadReference(str(e)) from None
    if data is None:
        return {}

    def bad(line, msg):
        raise BadReference(f"{path}:{line}: {msg}")
    if not isinstance(data, dict):
        bad(getattr(data, "line", 1), "expected a mapping with 'default', 'metrics', "
            "'scenarios'")
    for k in data:
        if k not in ("default", "metrics", "scenarios"):
            bad(data.line_of(k), f"unknown key {str(k)[:40]!r} (valid: default, metrics, "
                "scenarios)")
    _tol(bad, "default", data.get("default"), data.line_of("default"))
    _tol(bad, "metrics", data.get("metrics"), data.line_of("metrics"))
    scs = data.get("scenarios") or {}
    if not isinstance(scs, dict):
        bad(data.line_of("scenarios"), "scenarios: must map scenario names to "
            "{default, signals}")
    for name, sc in scs.items():
        sc = sc or {}
        if not isinstance(sc, dict) or set(sc) - {"default", "signals"}:
            bad(scs.line_of(name), f"scenarios: {str(name)[:40]}: must be a mapping "
                "{default, signals}")
        _tol(bad, f"scenarios: {name}: default", sc.get("default"), _line(sc, "default"))
        sigs = sc.get("signals") or {}
        if not isinstance(sigs, dict):
            bad(_line(sc, "signals"), f"scenarios: {name}: signals: must map signals to "
                "{atol, rtol}")
        for sig, t in sigs.items():
            _tol(bad, f"scenarios: {name}: signals: {sig}", t, sigs.line_of(sig))
    return data


def _line(m, key) -> int:
    return m.line_of(key) if hasattr(m, "line_of") else 0


def _tol(bad, where, t, line) -> None:
    if t is None:
        return
    if not isinstance(t, dict):
        bad(line, f"{where}: must be a mapping such as {{rtol: 1.0e-6}}")
    for k, v in t.items():
        if k not in ("atol", "rtol"):
            bad(t.line_of(k), f"{where}: unknown tolerance {str(k)[:40]!r} (valid: atol, rtol)")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or \
                not math.isfinite(v):
            bad(t.line_of(k), f"{where}: {k} must be a number >= 0, got {str(v)[:40]!r}")


def tolerance_for(tols: dict, scenario: str, signal: str) -> dict:
    out = dict(DEFAULT_TOLERANCE)
    out.update(tols.get("default", {}) or {})
    sc = (tols.get("scenarios", {}) or {}).get(scenario, {}) or {}
    out.update(sc.get("default", {}) or {})
    out.update((sc.get("signals", {}) or {}).get(signal, {}) or {})
    return out


def compare(ref: Reference, new: Reference, tols: dict | None = None) -> list[Deviation]:
    tols = tols or {}
    name = ref.name
    devs: list[Deviation] = []
    if len(ref.time) != len(new.time) or not np.allclose(ref.time, new.time, rtol=0, atol=1e-9):
        devs.append(Deviation(name, "structure", math.inf, None, None, None,
                              f"time grid changed: {len(ref.time)} rows "
                              f"[{ref.time[0]:g}..{ref.time[-1]:g}] -> {len(new.time)} rows "
                              f"[{new.time[0]:g}..{new.time[-1]:g}]"))
        return devs
    for sig in sorted(set(ref.signals) | set(new.signals)):
        if sig not in new.signals or sig not in ref.signals:
            where = "reference" if sig not in ref.signals else "new run"
            devs.append(Deviation(name, sig, math.inf, None, None, None,
                                  f"signal missing in the {where}"))
            continue
        r, n = ref.signals[sig], new.signals[sig]
        t = tolerance_for(tols, name, sig)
        with np.errstate(invalid="ignore"):
            allowed = t["atol"] + t["rtol"] * np.abs(r)
            err = np.abs(n - r)
            # A diverged run records NaN: equal where both are NaN, infinitely off where one is.
            ratio = np.where(np.isnan(r) & np.isnan(n), 0.0,
                             np.where(np.isnan(err), np.inf, err / allowed))
        err = np.where(np.isnan(err), np.inf, err)
        k = int(np.argmax(ratio))
        devs.append(Deviation(name, sig, float(ratio[k]), float(ref.time[k]), float(err[k]),
                              float(r[k])))
    mt = dict(METRIC_TOLERANCE)
    mt.update(tols.get("metrics", {}) or {})
    flat_ref, flat_new = _flatten(ref.metrics), _flatten(new.metrics)
    for key in sorted(set(flat_ref) | set(flat_new)):
        a, b = flat_ref.get(key), flat_new.get(key)
        devs.append(_compare_value(name, f"metric:{key}", a, b, mt))
    for key in sorted(set(ref.verdicts) | set(new.verdicts)):
        a, b = ref.verdicts.get(key), new.verdicts.get(key)
        ok = a == b
        devs.append(Deviation(name, f"verdict:{key}", 0.0 if ok else math.inf, None, None, None,
                              "" if ok else f"verdict {a!r} -> {b!r}"))
    return devs


def _compare_value(name, item, a, b, tol) -> Deviation:
    if isinstance(a, bool) or isinstance(b, bool) or not _is_num(a) or not _is_num(b):
        ok = a == b
        return Deviation(name, item, 0.0 if ok else math.inf, None, None, None,
                         "" if ok else f"{a!r} -> {b!r}")
    a, b = float(a), float(b)
    if math.isnan(a) and math.isnan(b) or a == b:
        return Deviation(name, item, 0.0, None, 0.0, a)
    err = abs(a - b)
    allowed = tol["atol"] + tol["rtol"] * abs(a)
    return Deviation(name, item, err / allowed if math.isfinite(err) else math.inf, None, err, a,
                     f"{a:.6g} -> {b:.6g}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, list):
            for i, item in enumerate(v):
                if isinstance(item, dict):
                    out.update(_flatten(item, f"{key}[{i}]."))
                else:
                    out[f"{key}[{i}]"] = item
        else:
            out[key] = v
    return out


def format_table(devs: list[Deviation], limit: int = 15) -> str:
    """The largest deviations first: where in time, how big, and by how much over tolerance."""
    rows = sorted(devs, key=lambda d: -d.excess if math.isfinite(d.excess) else -1e300)[:limit]
    head = f"{'scenario':<28} {'signal':<34} {'x tol':>9} {'at t/s':>8} {'|err|':>10} {'ref':>11}"
    lines = [head, "-" * len(head)]
    for d in rows:
        excess = "inf" if not math.isfinite(d.excess) else f"{d.excess:.3g}"
        t = "" if d.time is None else f"{d.time:.3f}"
        e = "" if d.error is None else f"{d.error:.3g}"
        r = "" if d.reference is None else f"{d.reference:.4g}"
        flag = "  FAIL" if d.failed else ""
        lines.append(f"{d.scenario:<28} {d.item:<34} {excess:>9} {t:>8} {e:>10} {r:>11}{flag}"
                     + (f"  {d.message}" if d.message else ""))
    return "\n".join(lines)
