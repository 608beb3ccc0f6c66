"""The report's headline rows: the LQI lead per band from two stored runs whose settling times
are known in closed form (first-order lags: 2 % at ln(50) tau, 5 % at ln(20) tau)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.report.headlines import seed002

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
