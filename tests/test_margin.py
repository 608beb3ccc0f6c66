"""`cosim margin`: the step bracket it reports is checked by running (or linearising) again at
both ends, independently of the search."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from cosim.control.sampling import check_sampled
from cosim.margin import holding_claims, margin, sampled_margins, store, stored_summary
from tests.master_models import build as build_test_fmu

LOOP = """
name: loop
stop_time: 2
step: 0.01
components:
  plant: {{fmu: {lag}, parameters: {{k: 2}}}}
  ctrl: {{fmu: {gain}}}
solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
signals:
  ref: {{step: {{at: 0.5, after: 10}}}}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"]
record: [plant.x]
expect:
  - {{metric: settling_time, signal: "plant.x[1]", window: [0.5, 2], below: 0.6, claim: "settles fast"}}
  - {{metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], above: 5, claim: "overshoots",
     known_disagreement: "a first-order loop cannot overshoot"}}
"""


def test_the_claim_margin_brackets_the_step_where_a_claim_stops_holding(tmp_path):
    f = tmp_path / "loop.yaml"
    f.write_text(LOOP.format(lag=build_test_fmu("lag"), gain=build_test_fmu("gain")))
    m = margin(f, max_factor=64, iterations=4, sampled=False)
    assert m.claims == ["settles fast"]          # the known disagreement is not kept
    assert m.holds_up_to is not None and m.fails_at is not None
    assert m.fails_at / m.holds_up_to <= 2 ** (1 / 16) * (1 + 1e-9)
    assert holding_claims(f, m.holds_up_to) >= {"settles fast"}          # run again: holds
    assert "settles fast" not in holding_claims(f, m.fails_at)           # and fails
    assert m.failed == ["settles fast"]
    assert "every claim holds up to h =" in "\n".join(m.lines())
    # stored for the report while the scenario is unchanged
    store(m, f, tmp_path / "results")
    assert stored_summary(f, tmp_path / "results").startswith("claims hold up to h = ")
    f.write_text(f.read_text().replace("below: 0.6", "below: 0.7"))
    assert stored_summary(f, tmp_path / "results") is None


def test_the_sampled_margin_of_the_coaxial_lq_is_between_50_and_100_us():
    """docs/reproduction.md: the LQ gains through a ZOH are unstable at 0.1 ms (1.31)."""
    sc = SimpleNamespace(step=1e-3, components={"ctrl": SimpleNamespace(
        fmu=Path("fmus/coaxial_arm_lq.fmu"))})
    ok, bad = sampled_margins(sc, iterations=6)["coaxial_arm_lq"]
    assert 50e-6 < ok < bad <= 100e-6 and bad / ok <= 2 ** (1 / 64) * (1 + 1e-9)
    assert check_sampled("coaxial_arm_lq", ok, warn=False).stable
    assert not check_sampled("coaxial_arm_lq", bad, warn=False).stable
