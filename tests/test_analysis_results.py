"""results/<name>/ files and exit codes of `python -m cosim run`."""
from __future__ import annotations

import json
import math
import textwrap

import numpy as np

from cosim.cli import main
from tests.master_models import build


def _scenario(tmp_path, expect):
    p = tmp_path / "loop.yaml"
    p.write_text(textwrap.dedent(f"""
        name: loop
        stop_time: 2
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}}}
          ctrl: {{fmu: {build("gain")}}}
        solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
        signals:
          ref: {{step: {{at: 0.5, after: 10}}, unit: deg}}
        connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"]
        record: [plant.x, ctrl.u, ref]
        expect:
        """) + textwrap.indent(expect, "  ") + "\n")
    return p


GOOD = """- {metric: settling_time, signal: "plant.x[1]", window: [0.5, 2], below: 0.6, claim: "fast"}
- {metric: final_value, signal: "plant.x[1]", unit: deg, equals: 5, tol: 0.001, claim: "k r/(1+kK)"}"""


def test_results_files_and_exit_code_zero(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["run", "-q", str(_scenario(tmp_path, GOOD)), "--out", str(out)]) == 0
    d = out / "loop"
    header = (d / "loop.csv").read_text().splitlines()[0]
    assert header == "time [s],plant.x[1] [rad],ctrl.u[1] [rad],ref [deg]"
    data = np.loadtxt(d / "loop.csv", delimiter=",", skiprows=1)
    assert data.shape == (201, 4) and data[-1, 3] == 10.0
    doc = json.loads((d / "loop.json").read_text())
    assert doc["passed"] is True and len(doc["expectations"]) == 2
    ts = doc["expectations"][0]["value"]
    assert abs(ts - math.log(50) / 8) < 0.011          # a = (1 + kK)/tau = 8 1/s
    assert (d / "loop.png").stat().st_size > 10_000
    table = capsys.readouterr().out
    assert "holds" in table and "PASS" in table


def test_a_failing_expectation_gives_exit_code_one(tmp_path, capsys):
    bad = GOOD + '\n- {metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], above: 5, claim: "x"}'
    assert main(["run", "-q", str(_scenario(tmp_path, bad)), "--out", str(tmp_path / "r")]) == 1
    assert "FAILS" in capsys.readouterr().out


def test_compare_overlays_two_runs(tmp_path, capsys):
    out = tmp_path / "results"
    a = _scenario(tmp_path, GOOD)
    assert main(["run", "-q", str(a), "--out", str(out)]) == 0
    png = tmp_path / "cmp.png"
    assert main(["compare", str(a), str(a), "--out", str(out), "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000


# exit codes follow pytest's xfail: a documented disagreement that still disagrees passes,
# one that now holds is reported (and fails under --strict, so its note gets updated)
KNOWN = ('\n- {metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], above: 5, claim: "x",'
         ' known_disagreement: "first-order lag: no overshoot"}')
NOW_HOLDS = ('\n- {metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], below: 5, claim: "x",'
             ' known_disagreement: "was 7 %"}')


def test_a_known_disagreement_passes_and_fails_under_strict(tmp_path, capsys):
    f = _scenario(tmp_path, GOOD + KNOWN)
    assert main(["run", "-q", str(f), "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "PASS: 2 hold, 1 known disagreement" in out
    assert "fails (known disagreement)" in out
    assert main(["run", "-q", "--strict", str(f), "--out", str(tmp_path / "r")]) == 1
    assert "FAIL: 2 hold, 1 known disagreement" in capsys.readouterr().out


def test_a_known_disagreement_that_now_holds_is_reported(tmp_path, capsys):
    f = _scenario(tmp_path, GOOD + NOW_HOLDS)
    assert main(["run", "-q", str(f), "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "2 hold, 1 known disagreement now holds" in out and "update" in out
    assert main(["run", "-q", "--strict", str(f), "--out", str(tmp_path / "r")]) == 1


def test_an_undocumented_failure_beside_a_known_one_fails(tmp_path, capsys):
    bad = '\n- {metric: final_value, signal: "plant.x[1]", unit: deg, above: 6, claim: "y"}'
    f = _scenario(tmp_path, GOOD + KNOWN + bad)
    assert main(["run", "-q", str(f), "--out", str(tmp_path / "r")]) == 1
    assert "FAIL: 2 hold, 1 fails, 1 known disagreement" in capsys.readouterr().out


def test_status_from_the_evaluator_wins_over_holds():
    from cosim.analysis import outcome
    v = {"holds": False, "known_disagreement": "band", "status": "fragile"}
    assert outcome.status(v) == "fragile"
    assert outcome.exit_code([v]) == 0 and outcome.exit_code([v], strict=True) == 1
    assert outcome.summary_line([v, {"holds": True}]) == "1 holds, 1 fragile"


def test_the_readmes_main_command_exits_zero_with_its_documented_disagreement(fmu, tmp_path, capsys):
    """`make scenario NAME=lqi_120deg` (README) works and exits 0 (its 1.7 s lead over LQ is a
    cross-run claim now, scenarios/claims/seed_002.yaml); a run whose one failing claim is a
    documented known disagreement (lq_3deg: three of them) exits 0 too and the summary says so;
    --strict fails it."""
    fmu("coaxial_arm"), fmu("coaxial_arm_lqi"), fmu("coaxial_arm_lq")
    assert main(["run", "-q", "lqi_120deg", "--out", str(tmp_path)]) == 0
    assert "PASS:" in capsys.readouterr().out
    assert main(["run", "-q", "lq_3deg", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "PASS: 1 holds, 3 known disagreements" in out
    assert main(["run", "-q", "--strict", "lq_3deg", "--out", str(tmp_path)]) == 1