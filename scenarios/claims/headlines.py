"""The papers' headline numbers, one row each at the top of a paper's section of the report
(`cosim report` calls `headlines()` of scenarios/claims/headlines.py when a workspace has one):
the working-range extension (seed 000, ours against the paper's +26 %), the GA's gains against
the paper's (seed 000), and the LQI's lead over LQ at 120 deg/s with both settling times per
band (seed 002).

Rows: {"paper", "what", "paper_value", "ours", "status"} with status holds / fails / fragile
(the LQI lead: it holds at one band and not the other). Every number is read from results:
the working range from the table of the sweep scenarios/sweeps/dip_phi0_range.yaml (the FMUs
in co-simulation, |phi0| 0.001 rad apart; `make report` runs it when missing), the lead from
the runs of lq_120deg and lqi_120deg, the gains from the design file. Nothing here simulates.
"""
from __future__ import annotations

import math
from pathlib import Path


RANGE_CONTROLLERS = ("dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper",
                     "dip_payload_anfis_tuned")
PAPER_EDGE, PAPER_EXTENDED = 0.15, 0.19     # rad: the paper's phi0 range, before and after
PAPER_EXTENSION = 26.0                      # %, as the paper rounds (0.19 - 0.15) / 0.15
EXTENSION_TOL = 100 * 0.01 / PAPER_EDGE     # % points: 0.01 rad on the paper's 0.15 rad
LQI_LEAD, LQI_TOL = 1.7, 0.3                # s, the paper's Fig. 11; our stated tolerance
SETTLE = {"signal": "plant.phi_dot", "window": (2.0, 7.0), "reference": 120.0}


RANGE_SWEEP = "dip_phi0_range"     # scenarios/sweeps/dip_phi0_range.yaml
RANGE_SCENARIOS = {"dip_lqr_ic1": "dip_payload_lqr", "dip_anfis_ic1": "dip_payload_anfis",
                   "dip_anfis_paper_ic1": "dip_payload_anfis_paper",
                   "dip_anfis_tuned_ic1": "dip_payload_anfis_tuned"}


def working_ranges(out_root) -> dict | None:
    """{controller: largest |phi0| up to which every point of the phi0 sweep balances}, read
    from the sweep's table (results/sweeps/dip_phi0_range/); None when it has not been run.
    nan for a controller that does not balance from the sweep's smallest |phi0|."""
    import csv
    table = Path(out_root) / "sweeps" / RANGE_SWEEP / f"{RANGE_SWEEP}.csv"
    if not table.is_file():
        return None
    points: dict[str, list[tuple[float, bool]]] = {}
    with open(table, newline="") as f:
        for row in csv.DictReader(f):
            ctrl = RANGE_SCENARIOS.get(row.get("scenario", ""))
            if ctrl is None:
                continue
            ok = row.get("status") == "ok" and row.get("balanced holds") == "true"
            points.setdefault(ctrl, []).append((abs(float(row["plant.phi [rad]"])), ok))
    if set(points) != set(RANGE_SCENARIOS.values()):
        return None
    out = {}
    for ctrl, pts in points.items():
        reach = math.nan
        for phi0, ok in sorted(pts):
            if not ok:
                break
            reach = phi0
        out[ctrl] = reach
    return out


def _about(value, target, tol) -> str:
    if value is None or not math.isfinite(value):
        return "fails"
    return "holds" if abs(value - target) <= tol else "fails"


def seed000(out_root) -> list[dict]:
    r = working_ranges(out_root)
    rows = []
    if r is None:
        rows.append({"paper": "seed 000", "what": "working-range extension of the tuned ANFIS",
                     "paper_value": f"+{PAPER_EXTENSION:g} %", "tolerance": "",
                     "ours": f"sweep {RANGE_SWEEP} not run (make sweeps, or cosim sweep "
                             f"{RANGE_SWEEP})", "status": "not_run"})
        r = {}
    base = r.get("dip_payload_anfis", math.nan)
    for name, who in (("dip_payload_anfis_paper", "the paper's gains"),
                      ("dip_payload_anfis_tuned", "our GA's gains")):
        if not r:
            break
        ext = 100.0 * (r[name] - base) / base
        rows.append({
            "paper": "seed 000",
            "what": f"working-range extension of the ANFIS with {who} (largest balanced |phi0| "
                    "from (0.1, 0.15, phi0), against the untuned ANFIS)",
            "paper_value": f"+{PAPER_EXTENSION:g} % (|phi0| {PAPER_EDGE:g} -> {PAPER_EXTENDED:g} rad)",
            "ours": f"{ext:+.1f} % ({base:.3f} -> {r[name]:.3f} rad; LQR {r['dip_payload_lqr']:.3f} "
                    f"rad; sweep {RANGE_SWEEP}, 0.001 rad apart)",
            "status": _about(ext, PAPER_EXTENSION, EXTENSION_TOL),
            "tolerance": f"+-{EXTENSION_TOL:.1f} % points (0.01 rad)"})
    from cosim.control.designs import load_design  # noqa: E402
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
            out["seed 000"] = seed000(out_root)
        except (OSError, KeyError, ValueError) as e:    # without seed 000's designs
            log(f"  working range not read: {e}")
    return out

