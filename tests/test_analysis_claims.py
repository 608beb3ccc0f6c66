"""Claims and fits: two-sided `about` checks, named settling bands, band-dependent verdicts,
cross-run claims and their file:line validation, all on responses whose metrics are known in
closed form (a first-order lag: 2 % settling at ln(50) tau, 5 % at ln(20) tau)."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from cosim.analysis import claims as C
from cosim.scenario import ScenarioError
from cosim.scenario import Checker, expect_item
from cosim.scenario.yamlnodes import load_yaml

TAU = 0.5
T = np.arange(0.0, 10.0 + 1e-9, 1e-3)


def lag(name, tau=TAU, gain=1.0):
    """y = gain (1 - exp(-t / tau)): a stored run as the claims code reads it."""
    y = gain * (1 - np.exp(-T / tau))
    return SimpleNamespace(name=name, time=T, signals={"plant.y": y}, units={"plant.y": "m"},
                           failure=None, diverged_at=None)


def spec(text):
    item = load_yaml(text, "t.yaml")
    return expect_item(Checker("t.yaml"), item, 1, math.inf, extra_keys=("runs", "combine"))


def judge(e, res):
    """The verdict of one expectation on one run, as cosim.analysis.expect makes it."""
    value = C._one_metric(e, res)
    bands = {b: C._one_metric(e, res, b) for b in ("2%", "5%")} \
        if e.metric == "settling_time" else None
    return C.X.verdict(e, value, C.X._holds(e, value), ["plant.y"], bands)


def test_settling_time_uses_the_named_band_of_the_step():
    e = spec('{metric: settling_time, signal: plant.y, reference: 1, below: 9, claim: "x"}')
    assert e.options["band"] == "2%"                     # the default, as MATLAB's stepinfo
    assert C._one_metric(e, lag("a")) == pytest.approx(math.log(50) * TAU, abs=2e-3)
    assert C._one_metric(e, lag("a"), "5%") == pytest.approx(math.log(20) * TAU, abs=2e-3)


def test_a_verdict_that_flips_between_2_and_5_percent_depends_on_the_band():
    # 2 %: 1.956 s, 5 %: 1.498 s; "settles within 1.7 s" holds at 5 % only
    e = spec('{metric: settling_time, signal: plant.y, reference: 1, below: 1.7, claim: "x"}')
    v = judge(e, lag("a"))
    assert v["status"] == "fragile" and v["holds"] is False
    assert v["band_values"]["2%"] == pytest.approx(1.956, abs=2e-3)
    assert v["band_values"]["5%"] == pytest.approx(1.498, abs=2e-3)
    # a threshold both bands meet: no band dependence
    v = judge(spec('{metric: settling_time, signal: plant.y, reference: 1, below: 2.5, claim: "x"}'),
              lag("a"))
    assert v["status"] == "holds" and "band_values" not in v


def test_about_is_two_sided_and_reports_the_papers_value():
    v = judge(spec('{metric: rise_time, signal: plant.y, reference: 1, about: 1.1, tol: 0.1, '
                   'claim: "rise about 1.1 s"}'), lag("a"))      # ln(9) tau = 1.0986 s
    assert v["status"] == "holds" and v["paper_value"] == 1.1 and v["kind"] == "claim"
    slow = judge(spec('{metric: rise_time, signal: plant.y, reference: 1, about: 1.1, tol: 0.1, '
                      'claim: "x"}'), lag("b", tau=2 * TAU))
    fast = judge(spec('{metric: rise_time, signal: plant.y, reference: 1, about: 1.1, tol: 0.1, '
                      'claim: "x"}'), lag("c", tau=TAU / 2))
    assert slow["status"] == fast["status"] == "fails"


def test_status_of_fits_and_known_disagreements():
    e = spec('{metric: max_abs, signal: plant.y, below: 0.5, fit: "tuned to", '
             'known_disagreement: "measured 1.0"}')
    v = judge(e, lag("a"))
    assert (v["kind"], v["status"], v["holds"]) == ("fit", "known_disagreement", False)
    e = spec('{metric: max_abs, signal: plant.y, below: 1.5, claim: "x", known_disagreement: "y"}')
    assert judge(e, lag("a"))["status"] == "known_disagreement_now_holds"


def test_cross_run_difference_ratio_and_identical_responses():
    a, b = lag("a", tau=1.0), lag("b", tau=0.5)
    e = spec('{metric: settling_time, signal: plant.y, reference: 1, about: 1.956, tol: 0.01, '
             'claim: "b settles 1.96 s sooner"}')
    v = C.judge_cross(e, "difference", a, b)       # ln(50) (1.0 - 0.5)
    assert v["value"] == pytest.approx(1.956, abs=3e-3)
    assert v["status"] == "fragile"         # 5 %: ln(20) (1.0 - 0.5) = 1.50 s
    e = spec('{metric: rise_time, signal: plant.y, reference: 1, about: 2, tol: 0.01, claim: "x"}')
    assert C.judge_cross(e, "ratio", a, b)["value"] == pytest.approx(2.0, rel=1e-3)
    e = spec('{metric: max_abs, signal: plant.y, below: 1.0e-12, claim: "identical"}')
    assert C.judge_cross(e, "signal_difference", a, lag("a2", tau=1.0))["holds"]
    v = C.judge_cross(e, "signal_difference", a, b)
    assert not v["holds"] and v["value"] == pytest.approx(0.25, abs=1e-3)   # max of e^-t - e^-2t


@pytest.mark.parametrize("body, line, words", [
    ("  - {runs: [one], metric: max_abs, signal: p.y, below: 1, claim: x}\n", 3, ["two scenario names"]),
    ("  - {runs: [one, tow], metric: max_abs, signal: p.y, below: 1, claim: x}\n", 3, ["no scenario 'tow'", "two"]),
    ("  - {runs: [one, two], combine: sum, metric: max_abs, signal: p.y, below: 1, claim: x}\n", 3, ["combine 'sum'", "ratio"]),
    ("  - runs: [one, two]\n    metric: max_abs\n    signal: p.y\n    below: 1\n", 3, ["claim:", "fit:", "check:"]),
    ("  - {runs: [one, two], metric: balanced, signal: p.y, is: true, claim: x}\n", 3, ["does not compare"]),
])
def test_claims_file_mistakes_name_the_file_and_line(tmp_path, body, line, words):
    for n in ("one", "two"):
        (tmp_path / f"{n}.yaml").write_text("name: x\n")
    (tmp_path / "claims").mkdir()
    f = tmp_path / "claims" / "seed.yaml"
    f.write_text("paper: seed 000\nclaims:\n" + body)
    with pytest.raises(ScenarioError) as err:
        C.load_claims(f)
    msg = str(err.value)
    assert msg.startswith(f"{f}:{line}:"), msg
    for w in words:
        assert w in msg, msg


def test_committed_claims_files_load():
    files = C.claim_files()
    assert files
    for f in files:
        paper, claims = C.load_claims(f)
        assert paper.startswith("seed ") and claims


def test_counts_count_paper_claims_only_and_fits_and_checks_apart():
    rows = [{"kind": "claim", "status": s, "paper": "seed 000"} for s in
            ("holds", "holds", "fails", "known_disagreement", "fragile",
             "known_disagreement_now_holds")] + \
        [{"kind": "fit", "status": "holds", "paper": "seed 000"},
         {"kind": "check", "status": "holds", "paper": "seed 001"},
         {"kind": "check", "status": "fails", "paper": "seed 001"}]
    c = C.counts(rows)
    assert c == {"paper claims tried": 6, "reproduced out of sample": 3, "fragile": 1,
                 "known disagreements": 1, "failing": 1, "not run": 0,
                 "fits (not counted)": 1, "fits holding": 1,
                 "checks (ours, not counted)": 2, "checks holding": 1}
    per = C.counts_by_paper(rows)
    assert list(per) == ["seed 000", "seed 001"]
    assert per["seed 001"]["paper claims tried"] == 0          # only checks: nothing reproduced
    assert per["seed 001"]["checks (ours, not counted)"] == 2
    assert per["seed 000"]["reproduced out of sample"] == 3


def test_a_check_is_its_own_kind_and_never_a_claim():
    v = judge(spec('{metric: max_abs, signal: plant.y, below: 1.5, check: "stays below 1.5"}'),
              lag("a"))
    assert v["kind"] == "check" and v["status"] == "holds"
    with pytest.raises(ScenarioError, match="check:"):
        spec('{metric: max_abs, signal: plant.y, below: 1.5, check: "x", claim: "y"}')


def test_committed_scenarios_label_our_own_checks_as_checks():
    """An expectation that says it is ours (the rail has no place in the papers) is a check."""
    from pathlib import Path
    from cosim.scenario import load
    for p in sorted(Path("scenarios").glob("*.yaml")):
        for e in load(p).expect:
            if "end stop" in e.claim or "end-stop" in e.claim or "our check" in e.claim:
                assert e.kind == "check", f"{p}:{e.line}: {e.claim}"


def test_claims_table_reads_stored_runs_and_judges_cross_run_claims(tmp_path):
    """Two stored lag runs, a scenario-level verdict from their JSON and a cross-run claim."""
    sc_dir, out = tmp_path / "scenarios", tmp_path / "results"
    (sc_dir / "claims").mkdir(parents=True)
    for name, tau in (("slow", 1.0), ("fast", 0.5)):
        (sc_dir / f"{name}.yaml").write_text(
            f"name: {name}\npaper: seed 009\nstop_time: 10\nstep: 0.001\n"
            "components: {plant: {fmu: nowhere.fmu}}\n")
        d = out / name
        d.mkdir(parents=True)
        y = 1 - np.exp(-T / tau)
        np.savetxt(d / f"{name}.csv", np.column_stack([T, y]), delimiter=",",
                   header="time[s],plant.y[m]", comments="", fmt="%.10g")
        (d / f"{name}.json").write_text(json.dumps({"failure": None, "diverged_at": None,
                                                     "expectations": []}))
    (sc_dir / "claims" / "seed_009.yaml").write_text(
        "paper: seed 009\nclaims:\n"
        "  - {runs: [slow, fast], metric: settling_time, signal: plant.y, reference: 1,\n"
        "     band: 5%, about: 1.5, tol: 0.1, claim: \"fast settles 1.5 s sooner\"}\n")
    rows = C.claims_table(out, scenarios_dir=sc_dir)      # nothing runs: no runner given
    assert len(rows) == 1
    r = rows[0]
    assert r["paper"] == "seed 009" and r["scenarios"] == ["slow", "fast"]
    assert r["status"] == "fragile" and r["paper_value"] == 1.5   # 2 %: 1.96 s
    assert r["ours"].startswith("as stated (band 5%): 1.49")            # ln(20) * 0.5
    assert "band 2%: 1.95" in r["ours"]                                  # ln(50) * 0.5


def decaying_swing(name, rate=0.3, period=2.0, amp=10.0):
    """theta = amp e^(-rate t) cos(2 pi t / period) deg: a slowly decaying swing."""
    y = np.radians(amp) * np.exp(-rate * T) * np.cos(2 * np.pi * T / period)
    return SimpleNamespace(name=name, time=T, signals={"plant.y": y}, units={"plant.y": "rad"},
                           failure=None, diverged_at=None)


def judge_run(e, res):
    """The verdict as a scenario's judge() makes it, band and window variants included."""
    value = C._one_metric(e, res)
    variants = C.X.variant_values(e, res.time, lambda ev, band: C._one_metric(ev, res, band))
    return C.X.verdict(e, value, C.X._holds(e, value), ["plant.y"], variants=variants)


def test_balanced_judges_the_tail_not_the_last_sample():
    # 10 e^(-0.3 t) cos(pi t) deg passes 0 at t = 6.5 s, the window's end; over its last
    # 10 % (5.85-6.5 s) it still swings to 10 e^-1.8 = 1.65 deg (at 6 s)
    res = decaying_swing("a")
    assert abs(np.degrees(res.signals["plant.y"][6500])) < 1e-9
    e = spec('{metric: balanced, signal: plant.y, window: [0, 6.5], unit: deg, tol: 1.5, '
             'is: true, claim: "x"}')
    assert judge_run(e, res)["value"] is False          # the last sample alone would pass
    e = spec('{metric: balanced, signal: plant.y, window: [0, 6.5], unit: deg, tol: 1.7, '
             'is: true, claim: "x"}')
    assert judge_run(e, res)["value"] is True


def test_a_verdict_that_flips_with_the_windows_end_is_fragile_with_both_values():
    ramp = SimpleNamespace(name="r", time=T, signals={"plant.y": T.copy()}, units={"plant.y": "m"},
                           failure=None, diverged_at=None)            # y = t
    # max |y| over [0, 5] is 5: below 5.2 holds, but with the end at 5.5 s (+10 %) it is 5.5
    v = judge_run(spec('{metric: max_abs, signal: plant.y, window: [0, 5], below: 5.2, '
                       'claim: "x"}'), ramp)
    assert v["status"] == "fragile" and v["holds"] is True
    assert v["flips_with"] == ["window end 5.5 s"]
    assert v["variants"] == pytest.approx({"as stated": 5.0, "window end 4.5 s": 4.5,
                                           "window end 5.5 s": 5.5})
    assert C.counts([{"kind": "claim", "status": v["status"], "paper": "p"}])[
        "reproduced out of sample"] == 0                         # never counted as reproduced
    v = judge_run(spec('{metric: max_abs, signal: plant.y, window: [0, 5], below: 6, '
                       'claim: "x"}'), ramp)
    assert v["status"] == "holds" and "variants" not in v
    # a window ending at the end of the run is moved inwards only
    v = judge_run(spec('{metric: max_abs, signal: plant.y, below: 9.5, claim: "x"}'), ramp)
    assert v["status"] == "fragile" and v["flips_with"] == ["window end 9 s"]


def test_sign_changes_counts_the_turns_of_a_swing():
    e = spec('{metric: sign_changes, signal: plant.y, window: [0, 10], above: 9, claim: "x"}')
    v = judge_run(e, decaying_swing("a"))       # cos(pi t): zero at 0.5, 1.5, ... 9.5 s
    assert v["value"] == 10 and v["holds"]
    flat = lag("b")                              # 1 - e^(-t / tau): never crosses 0
    assert C._one_metric(e, flat) == 0
