"""The report's headline rows: the LQI lead per band from two stored runs whose settling times
are known in closed form (first-order lags: 2 % at ln(50) tau, 5 % at ln(20) tau)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.conftest import ROOT


def _headlines():
    """The repository's own scenarios/claims/headlines.py (a workspace file, not the package)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("headlines_under_test",
                                                  ROOT / "scenarios" / "claims" / "headlines.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


seed002 = _headlines().seed002

T = np.arange(0.0, 10.0 + 1e-9, 1e-3)


def store(out, name, tau):
    """A wheel speed stepping to 120 deg/s at 2 s with time constant tau, in rad/s."""
    d = out / name
    d.mkdir(parents=True)
    y = np.where(T >= 2, np.radians(120) * (1 - np.exp(-(T - 2) / tau)), 0.0)
    np.savetxt(d / f"{name}.csv", np.column_stack([T, y]), delimiter=",",
               header="time[s],plant.phi_dot[rad/s]", comments="", fmt="%.12g")
    (d / f"{name}.json").write_text(json.dumps({"expectations": []}))


def test_the_lqi_lead_shows_both_settling_times_per_band_and_is_fragile_when_they_disagree(tmp_path):
    store(tmp_path, "lq_120deg", 1.0)
    store(tmp_path, "lqi_120deg", 0.45)
    (row,) = seed002(tmp_path)
    # 2 %: 3.91 - 1.76 = 2.15 s (outside 1.7 +- 0.3); 5 %: 3.00 - 1.35 = 1.65 s (inside)
    lead2, lead5 = (0.55 * math.log(50), 0.55 * math.log(20))
    assert f"lead {lead2:.2f} s" in row["ours"] and f"lead {lead5:.2f} s" in row["ours"]
    assert f"LQ {math.log(50):.2f} s" in row["ours"] and f"LQI {0.45 * math.log(20):.2f} s" in row["ours"]
    assert row["status"] == "fragile"


@pytest.mark.parametrize("tau, status", [(0.5, "holds"), (0.9, "fails")])
def test_the_lqi_lead_holds_or_fails_at_both_bands(tmp_path, tau, status):
    store(tmp_path, "lq_120deg", 1.0)
    store(tmp_path, "lqi_120deg", tau)       # 0.5: 1.96 s and 1.50 s; 0.9: 0.39 s and 0.30 s
    assert seed002(tmp_path)[0]["status"] == status


def _phi0_table(out, reach):
    """A phi0 sweep table as `cosim sweep dip_phi0_range` writes it: each controller balances
    up to `reach[scenario]` and not beyond (one isolated balanced point past a failure too,
    which must not count: the range ends at the first failure)."""
    h = _headlines()
    RANGE_SCENARIOS, RANGE_SWEEP = h.RANGE_SCENARIOS, h.RANGE_SWEEP
    d = out / "sweeps" / RANGE_SWEEP
    d.mkdir(parents=True)
    rows = ["point,scenario,plant.theta [rad],plant.phi [rad],status,balanced holds"]
    k = 0
    for sc in RANGE_SCENARIOS:
        for i in range(301):
            phi = -0.40 + 0.001 * i
            ok = abs(phi) <= reach[sc] + 1e-12 or abs(abs(phi) - 0.35) < 1e-9
            rows.append(f"{k},{sc},0.15,{phi:.6g},ok,{'true' if ok else 'false'}")
            k += 1
    (d / f"{RANGE_SWEEP}.csv").write_text("\n".join(rows) + "\n")


def test_the_working_range_is_read_from_the_phi0_sweep_and_nothing_is_simulated(tmp_path):
    seed000 = _headlines().seed000
    reach = {"dip_lqr_ic1": 0.17, "dip_anfis_ic1": 0.16, "dip_anfis_paper_ic1": 0.2,
             "dip_anfis_tuned_ic1": 0.22}
    _phi0_table(tmp_path, reach)
    paper, tuned = seed000(tmp_path)[:2]
    # (0.2 - 0.16) / 0.16 = +25.0 %: within +-6.7 points of 26; (0.22 - 0.16) / 0.16 = +37.5 %
    assert paper["ours"].startswith("+25.0 % (0.160 -> 0.200 rad; LQR 0.170 rad")
    assert tuned["ours"].startswith("+37.5 % (0.160 -> 0.220 rad")
    assert (paper["status"], tuned["status"]) == ("holds", "fails")


def test_the_working_range_says_not_run_without_its_sweep(tmp_path):
    seed000 = _headlines().seed000
    rows = seed000(tmp_path)
    assert rows[0]["status"] == "not_run" and "make sweeps" in rows[0]["ours"]


def test_the_headlines_module_runs_nothing():
    """The report reads results: the headline module imports no simulation layer."""
    import ast
    from pathlib import Path
    tree = ast.parse((ROOT / "scenarios" / "claims" / "headlines.py").read_text())
    mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | \
        {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not {m for m in mods if m and any(k in m for k in ("loop", "runner", "master",
                                                                "models", "controllers"))}
