"""The papers' headline numbers, one row each at the top of a paper's section of the report:
the working-range extension (seed 000, ours against the paper's +26 %), the GA's gains against
the paper's (seed 000), and the LQI's lead over LQ at 120 deg/s with both settling times per
band (seed 002).

Rows: {"paper", "what", "paper_value", "ours", "status"} with status holds / fails / fragile
(the LQI lead: it holds at one band and not the other). The working range is found by
bisection on the model and the stored designs (casadi CVODES, not the FMUs, as
tests/test_dip_working_range.py) and cached in results/headlines/working_range.json, keyed by
the bytes of the designs, the model and this file.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

RANGE_CONTROLLERS = ("dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper",
                     "dip_payload_anfis_tuned")
PAPER_EDGE, PAPER_EXTENDED = 0.15, 0.19     # rad: the paper's phi0 range, before and after
PAPER_EXTENSION = 26.0                      # %, as the paper rounds (0.19 - 0.15) / 0.15
EXTENSION_TOL = 100 * 0.01 / PAPER_EDGE     # % points: 0.01 rad on the paper's 0.15 rad
LQI_LEAD, LQI_TOL = 1.7, 0.3                # s, the paper's Fig. 11; our stated tolerance
SETTLE = {"signal": "plant.phi_dot", "window": (2.0, 7.0), "reference": 120.0}


def _key() -> str:
    from ..workspace import current
    ROOT = current().root
    h = hashlib.sha256(b"working range 2\n")
    for f in [ROOT / "controllers" / "designs" / f"{n}.yaml" for n in RANGE_CONTROLLERS] + \
            [ROOT / "models" / "dip_payload.py", Path(__file__)]:
        h.update(f.read_bytes() if f.is_file() else b"missing")
    return h.hexdigest()


def working_range(name: str, lo=0.10, hi=0.40, steps=9) -> float:
    """Largest |phi0| from (0.1 m, 0.15 rad, -phi0) at R(3) that the controller balances
    (upright throughout, within 3 deg over the last 10 % of 6 s), to (hi - lo) / 2**steps."""
    from cosim.control.designs import load_design
    from cosim.control.loop import Loop
    from models.dip_payload import model
    decl = _workspace_module(name)
    lqr = _workspace_module("dip_payload_lqr")
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    plant = model()
    loop = Loop(plant, decl.system(load_design(name)))
    F = loop.integrator(t, rtol=1e-7, atol=1e-9)
    pp = plant.params(m3=lqr.M3_R3)
    tail = t >= 0.9 * t[-1]

    def balanced(phi0):
        try:
            X, _ = loop.simulate(t, [0.1, 0.15, -phi0, 0, 0, 0], pp=pp, integrator=F)
        except RuntimeError:
            return False
        ang = np.abs(X[:, 1:3])
        return bool(np.all(np.isfinite(X)) and ang.max() < math.pi / 4
                    and ang[tail].max() < math.radians(3))
    if not balanced(lo) or balanced(hi):
        return math.nan
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if balanced(mid) else (lo, mid)
    return lo


def working_ranges(cache_dir: Path, log=print) -> dict:
    f = Path(cache_dir) / "working_range.json"
    key = _key()
    if f.is_file():
        try:
            doc = json.loads(f.read_text())
            if doc.get("key") == key:
                return doc["ranges"]
        except ValueError:
            pass
    log("  working range: bisection over phi0 for the four seed 000 controllers (~20 s)")
    ranges = {n: working_range(n) for n in RANGE_CONTROLLERS}
    from .files import write_atomic
    write_atomic(f, json.dumps({"key": key, "ranges": ranges}, indent=1).encode(), 0o644)
    return ranges


def _about(value, target, tol) -> str:
    if value is None or not math.isfinite(value):
        return "fails"
    return "holds" if abs(value - target) <= tol else "fails"


def seed000(cache_dir, log=print) -> list[dict]:
    r = working_ranges(cache_dir, log)
    base = r["dip_payload_anfis"]
    rows = []
    for name, who in (("dip_payload_anfis_paper", "the paper's gains"),
                      ("dip_payload_anfis_tuned", "our GA's gains")):
        ext = 100.0 * (r[name] - base) / base
        rows.append({
            "paper": "seed 000",
            "what": f"working-range extension of the ANFIS with {who} (largest balanced |phi0| "
                    "from (0.1, 0.15, phi0), against the untuned ANFIS)",
            "paper_value": f"+{PAPER_EXTENSION:g} % (|phi0| {PAPER_EDGE:g} -> {PAPER_EXTENDED:g} rad)",
            "ours": f"{ext:+.1f} % ({base:.3f} -> {r[name]:.3f} rad; LQR {r['dip_payload_lqr']:.3f} rad)",
            "status": _about(ext, PAPER_EXTENSION, EXTENSION_TOL),
            "tolerance": f"+-{EXTENSION_TOL:.1f} % points (0.01 rad)"})
    from cosim.control.designs import load_design
    tuned = load_design("dip_payload_anfis_tuned")
    s, tu = tuned["scaling"], tuned.get("tuning", {})
    p = tu.get("paper_gains", {})
    f_paper = sum(tu.get("F_with_paper_gains_per_point") or [math.nan])
    rows.append({
        "paper": "seed 000",
        "what": "GA-tuned scaling gains Ke, Kec, Ku (and the cost F on the GA's two nominal "
                "states)",
        "paper_value": f"{p.get('Ke', math.nan):.4g}, {p.get('Kec', math.nan):.4g}, "
                       f"{p.get('Ku', math.nan):.4g} (F = {f_paper:.0f} on our model)",
        "ours": f"{s['Ke']:.4g}, {s['Kec']:.4g}, {s['Ku']:.4g} (F = "
                f"{tu.get('F_tuned', math.nan):.0f}; Ku on its bound 2.0)",
        "status": "fails" if max(abs(s[k] - p.get(k, math.nan)) / p.get(k, 1.0)
                                 for k in ("Ke", "Kec", "Ku")) > 0.1 else "holds",
        "tolerance": "each gain within 10 %"})
    return rows


def seed002(out_root) -> list[dict]:
    """The LQI's lead: LQ's and LQI's settling times of the wheel speed, per band."""
    from cosim.analysis import metrics as M
    from cosim.analysis.results_dir import read_signals
    from cosim.scenario import units
    times = {}
    for name in ("lq_120deg", "lqi_120deg"):
        try:
            t, sig, unit = read_signals(out_root, name)
        except Exception:
            return [{"paper": "seed 002", "what": "LQI settles the wheel speed sooner than LQ",
                     "paper_value": f"{LQI_LEAD:g} s", "ours": f"no results for {name}",
                     "status": "not_run", "tolerance": ""}]
        a, b = SETTLE["window"]
        m = (t >= a - 1e-12) & (t <= b + 1e-12)
        y = sig[SETTLE["signal"]][m] * units.factor(unit.get(SETTLE["signal"]) or "rad/s",
                                                     "deg/s")
        times[name] = {band: M.settling_time(t[m], y, SETTLE["reference"], None, band / 100)
                       for band in (2, 5)}
    parts, verdicts = [], set()
    for band in (2, 5):
        lq, lqi = times["lq_120deg"][band], times["lqi_120deg"][band]
        lead = lq - lqi
        verdicts.add(_about(lead, LQI_LEAD, LQI_TOL))
        parts.append(f"{band} %: LQ {lq:.2f} s, LQI {lqi:.2f} s, lead {lead:.2f} s")
    return [{"paper": "seed 002",
             "what": "LQI settles the 120 deg/s wheel speed sooner than LQ (both settling "
                     "times and their difference, per band; the paper states no band)",
             "paper_value": f"{LQI_LEAD:g} s sooner",
             "ours": "; ".join(parts),
             "status": verdicts.pop() if len(verdicts) == 1 else "fragile",
             "tolerance": f"+-{LQI_TOL:g} s"}]


def headlines(out_root="results", names=(), log=print) -> dict[str, list[dict]]:
    """{paper key: [rows]} for the papers whose scenarios are among `names`."""
    out = {}
    if {"lq_120deg", "lqi_120deg"} <= set(names):
        out["seed 002"] = seed002(out_root)
    if {"dip_anfis_ic1", "dip_anfis_tuned_ic3"} <= set(names):
        try:
            out["seed 000"] = seed000(Path(out_root) / "headlines", log)
        except (ImportError, OSError, KeyError) as e:    # without seed 000's designs
            log(f"  working range not computed: {e}")
    return out


def _workspace_module(name: str):
    """controllers/<name>.py of the current workspace (cosim/workspace.py)."""
    from ..workspace import current
    return current().module(name)
