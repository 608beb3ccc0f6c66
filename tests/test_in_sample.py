"""In-sample detection: a claim judged on a run its controller's design saw is refused at load
time (file:line, naming the design's run), unless labelled fit; the committed scenarios pass."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cosim.analysis.claims import load_claims
from cosim.scenario import ScenarioError, load
from cosim.scenario.in_sample import seen_intervals

ROOT = Path(__file__).resolve().parents[1]


def project(tmp_path, scenarios, designs):
    """A copy of some committed scenarios and design files in a fresh project layout."""
    (tmp_path / "scenarios" / "tables").mkdir(parents=True)
    (tmp_path / "controllers" / "designs").mkdir(parents=True)
    for n in scenarios:
        shutil.copy(ROOT / "scenarios" / f"{n}.yaml", tmp_path / "scenarios")
    for t in (ROOT / "scenarios" / "tables").iterdir():
        shutil.copy(t, tmp_path / "scenarios" / "tables")
    for n in designs:
        shutil.copy(ROOT / "controllers" / "designs" / f"{n}.yaml",
                    tmp_path / "controllers" / "designs")
    return tmp_path / "scenarios"


def test_the_des_own_step_is_found_in_the_multistep_run_and_only_its_first_5_s(tmp_path):
    sc_dir = project(tmp_path, ["trlm_pid_multistep"], ["trlm_pid"])
    f = sc_dir / "trlm_pid_multistep.yaml"
    seen = seen_intervals(load(f))
    assert [(c, t0, t1) for c, _, t0, t1 in seen] == [("trlm_pid", 0.0, 5.0)]
    text = f.read_text()
    # one of the first-step rows back to a claim: refused at its line
    i = text.index('fit: "th2 overshoots')
    bad = text[:i] + "claim" + text[i + 3:]
    f.write_text(bad)
    with pytest.raises(ScenarioError) as err:
        load(f)
    line = bad[:bad.rindex("  - {", 0, i)].count("\n") + 1     # the expectation's line
    assert str(err.value).startswith(f"{f}:{line}:") and "trlm_pid" in str(err.value)
    assert "label it fit:" in str(err.value)


def test_a_run_from_another_start_is_out_of_sample_and_the_fmu_not_the_folder_decides(tmp_path):
    sc_dir = project(tmp_path, ["trlm_pid_multistep"], ["trlm_pid"])
    f = sc_dir / "trlm_pid_multistep.yaml"
    text = f.read_text()
    f.write_text(text.replace("th1: {value: 45, unit: deg}", "th1: {value: 46, unit: deg}"))
    assert seen_intervals(load(f)) == []
    # no design file beside the scenarios: the controller FMU carries what its design saw
    (tmp_path / "controllers" / "designs" / "trlm_pid.yaml").unlink()
    f.write_text(text)
    assert [(c, t0, t1) for c, _, t0, t1 in seen_intervals(load(f))] == [("trlm_pid", 0.0, 5.0)]


def test_a_step_from_rest_is_found_where_the_step_happens(tmp_path):
    """The PD's tuning step starts at rest at 0 s of its own time; pd_3deg rests until its
    3 deg/s pulse at 2 s, which ends at 7 s: the seen run is 2-7 s of pd_3deg."""
    sc_dir = project(tmp_path, ["pd_3deg", "pd_120deg"], ["coaxial_arm_pd"])
    (c, _, t0, t1), = seen_intervals(load(sc_dir / "pd_3deg.yaml"))
    assert c == "coaxial_arm_pd" and t0 == pytest.approx(2.0, abs=1e-9) and t1 == pytest.approx(7.0, abs=1e-3)
    assert seen_intervals(load(sc_dir / "pd_120deg.yaml")) == []     # 120 deg/s: not seen


def test_a_training_grid_point_is_seen_and_a_point_off_the_grid_is_not(tmp_path):
    sc_dir = project(tmp_path, ["dip_anfis_ic1", "dip_anfis_ic2"], ["dip_payload_anfis"])
    assert seen_intervals(load(sc_dir / "dip_anfis_ic1.yaml")) == []   # (0.1, 0.1, -0.1)
    (_, what, t0, t1), = seen_intervals(load(sc_dir / "dip_anfis_ic2.yaml"))
    assert "(0.1, 0.15, -0.15)" in what and (t0, t1) == (0.0, 5.0)
    f = sc_dir / "dip_anfis_ic2.yaml"              # another payload: not a training run
    f.write_text(f.read_text().replace("m3: {value: 0.432", "m3: {value: 0.2"))
    assert seen_intervals(load(f)) == []


def test_a_cross_run_claim_on_a_seen_run_is_refused(tmp_path):
    sc_dir = project(tmp_path, ["dip_anfis_ic2", "dip_lqr_ic2"], ["dip_payload_anfis"])
    (sc_dir / "claims").mkdir()
    f = sc_dir / "claims" / "seed_000.yaml"
    f.write_text("paper: seed 000\nclaims:\n"
                 "  - {runs: [dip_lqr_ic2, dip_anfis_ic2], combine: signal_difference,\n"
                 "     metric: max_abs, signal: \"plant.x[1]\", above: 0.005, claim: \"differ\"}\n")
    with pytest.raises(ScenarioError) as err:
        load_claims(f)
    assert str(err.value).startswith(f"{f}:3:") and "dip_anfis_ic2" in str(err.value)
    f.write_text(f.read_text().replace('claim: "differ"', 'fit: "differ"'))
    assert load_claims(f)[1]


def test_every_committed_scenario_and_claim_file_loads():
    """No committed claim is judged on a run its design saw (loading would refuse it)."""
    for p in sorted((ROOT / "scenarios").glob("*.yaml")):
        load(p)
    for p in sorted((ROOT / "scenarios" / "claims").glob("*.yaml")):
        load_claims(p)
