"""Error-controlled communication steps (communication.adaptive) on the split two-mass
oscillator (tests/master_models/two_mass.py): two CS FMUs coupled by force and position."""
from __future__ import annotations

import re
import textwrap

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from tests.master_models import build

K1 = K2 = 10.0
KC = 100.0


def run(tmp_path, extra="", name="two_mass", iface="co-simulation"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(textwrap.dedent(f"""
        name: {name}
        stop_time: 2
        step: 1.0e-2
        record_step: 0.1
        components:
          a: {{fmu: {build("mass_a")}, interface: {iface}}}
          b: {{fmu: {build("mass_b")}, interface: co-simulation}}
        connections: [a.x1_out -> b.x1, a.v1_out -> b.v1, b.F -> a.F]
        record: [a.x1, a.v1, b.x2, b.v2]
        """) + textwrap.dedent(extra))
    return run_scenario(p, progress=False, analyse=False)


def energy(r):
    s = r.signals
    return 0.5 * (s["a.v1"] ** 2 + K1 * s["a.x1"] ** 2 + s["b.v2"] ** 2 + K2 * s["b.x2"] ** 2
                  + KC * (s["b.x2"] - s["a.x1"]) ** 2)


def exact(t):
    def f(_, z):
        x1, v1, x2, v2 = z
        F = KC * (x2 - x1)
        return [v1, -K1 * x1 + F, v2, -K2 * x2 - F]
    return solve_ivp(f, (0, t[-1]), [0.1, 0, 0, 0], t_eval=t, rtol=1e-11, atol=1e-13).y


def test_fixed_steps_drift_and_adaptive_steps_hold_the_energy(tmp_path):
    e0 = 0.5 * (K1 + KC) * 0.1 ** 2
    fixed = run(tmp_path, name="fixed")
    assert np.max(np.abs(energy(fixed) - e0)) / e0 > 1.0       # more than doubles in 2 s
    tol = 0.05
    ad = run(tmp_path, f"communication: {{adaptive: {{tol: {tol}}}}}\n", name="adaptive")
    drift = np.max(np.abs(energy(ad) - e0)) / e0
    assert drift < 2 * tol * 2.0, drift                         # within 2 tol stop_time
    steps = ad.stats["steps"]
    assert steps["accepted"] > 200 and steps["rejected"] > 0 and steps["accepted_at_min_step"] == 0
    # the positions against the monolithic system: ten times closer than fixed steps
    ref = exact(ad.time)
    err_ad = np.max(np.abs(ad.signals["a.x1"] - ref[0]))
    err_fixed = np.max(np.abs(fixed.signals["a.x1"] - exact(fixed.time)[0]))
    assert err_ad < 0.1 * err_fixed and err_ad < tol * 2.0 * 0.1
    np.testing.assert_allclose(ad.time, np.arange(21) * 0.1, atol=1e-12)   # records on grid


@pytest.mark.parametrize("extra, iface, words", [
    ("communication: {adaptive: {tol: 0.01}}\n", "model-exchange",
     "co-simulation components only, and a is model exchange"),
    ("communication: {adaptive: {tol: 0.01, min_step: 0.1}}\n", "co-simulation",
     "need min_step <= step <= max_step"),
    ("communication: {adaptive: {tol: -1}}\n", "co-simulation", "must be > 0"),
    ("communication: {adaptive: {}}\n", "co-simulation", "needs 'tol'"),
])
def test_adaptive_refusals_name_the_line(tmp_path, extra, iface, words):
    with pytest.raises(ScenarioError, match=re.escape(words)) as e:
        run(tmp_path, extra, iface=iface)
    assert re.search(r"two_mass\.yaml:1[1-3]: ", str(e.value)), str(e.value)


def test_a_min_step_below_the_floor_is_refused_before_the_run(tmp_path):
    # the hostile case: tol and min_step of 1e-300 never ended (t + 1e-300 == t); now the
    # check refuses it at the min_step line, before any FMU is loaded
    with pytest.raises(ScenarioError) as e:
        run(tmp_path, "communication: {adaptive: {tol: 1.0e-300, min_step: 1.0e-300}}\n")
    msg = str(e.value)
    assert re.search(r"two_mass\.yaml:1[1-3]: communication\.adaptive\.min_step", msg), msg
    assert "at least 2e-06 s here (stop_time x 1e-06" in msg
    # just above the floor is accepted (stop_time 2 s: 2e-6 s)
    from cosim.scenario import load
    p = tmp_path / "sub" / "two_mass.yaml"
    p.parent.mkdir()
    p.write_text((tmp_path / "two_mass.yaml").read_text().replace("1.0e-300, min_step: 1.0e-300",
                                                                  "0.01, min_step: 2.0e-6"))
    assert load(p).adaptive.min_step == 2e-6


def test_a_default_min_step_never_falls_below_the_floor(tmp_path):
    from cosim.scenario import load
    p = tmp_path / "long.yaml"
    p.write_text(textwrap.dedent(f"""
        name: long
        stop_time: 1000
        step: 1.0e-4
        components:
          a: {{fmu: {build("mass_a")}, interface: co-simulation}}
        communication: {{adaptive: {{tol: 0.01}}}}
        """))
    # step * 1e-3 would be 1e-7 s, under both the floor 1e-3 s and step itself: step it is
    assert load(p).adaptive.min_step == 1e-4
    p.write_text(p.read_text().replace("step: 1.0e-4", "step: 1.0e-1"))
    assert load(p).adaptive.min_step == pytest.approx(1e-3)       # stop_time x 1e-6
    p.write_text(p.read_text().replace("{tol: 0.01}", "{tol: 0.01, min_step: 5.0e-4}"))
    with pytest.raises(ScenarioError, match=r"long\.yaml:7: .*min_step \(0\.0005 s\) must be at "
                       r"least 0\.001 s here"):
        load(p)


def _two_masses_at_tol(name, tol, extra=""):
    """The two masses, 20 ms at adaptive steps of tolerance `tol` (min_step 0.1 ms), one
    check that holds; `extra`: more top-level lines."""
    return textwrap.dedent(f"""
        name: {name}
        stop_time: 0.02
        step: 1.0e-3
        record_step: 1.0e-2
        components:
          a: {{fmu: {build("mass_a")}, interface: co-simulation}}
          b: {{fmu: {build("mass_b")}, interface: co-simulation}}
        connections: [a.x1_out -> b.x1, a.v1_out -> b.v1, b.F -> a.F]
        record: [a.x1]
        communication: {{adaptive: {{tol: {tol}, min_step: 1.0e-4}}}}
        expect:
          - {{signal: a.x1, metric: max_abs, below: 1, check: "bounded"}}
        """) + extra


def test_a_tolerance_never_met_is_said_in_the_results_and_on_the_verdict_line(tmp_path):
    import json
    import subprocess
    import sys
    p = tmp_path / "strict_tol.yaml"
    p.write_text(_two_masses_at_tol("strict_tol", "1.0e-300"))
    r = run_scenario(p, progress=False, analyse=False)
    st = r.stats["steps"]
    # every step missed a tolerance of 1e-300/s: each was taken at min_step (0.02 / 1e-4)
    assert st["accepted"] == st["accepted_at_min_step"] == 200, st
    assert len(r.stats["warnings"]) == 1 and "200 of 200 steps" in r.stats["warnings"][0]
    out = tmp_path / "results"
    cp = subprocess.run([sys.executable, "-m", "cosim", "run", str(p), "--out", str(out)],
                        capture_output=True, text=True, timeout=300)
    assert cp.returncode == 0, cp.stderr
    last = cp.stdout.strip().splitlines()[-1]
    assert last.startswith("  PASS: 1 holds") and "1 warning" in last, cp.stdout
    assert "warning: communication.adaptive: 200 of 200 steps" in cp.stdout
    doc = json.loads((out / "strict_tol" / "strict_tol.json").read_text())
    assert doc["warnings"] == r.stats["warnings"]


def test_the_reports_runs_table_shows_a_tolerance_never_met(tmp_path):
    """The report's runs table carries the run's warnings beside its verdict (the verdict
    alone, "1 holds", read as a clean pass)."""
    from cosim.cli import main
    from cosim.report.__main__ import build as build_report
    sc = tmp_path / "scenarios"
    sc.mkdir()
    for name, tol in (("strict_tol", "1.0e-300"), ("loose_tol", "1.0")):
        (sc / f"{name}.yaml").write_text(_two_masses_at_tol(name, tol,
                                                            'paper: "seed 002 (fixture)"\n'))
        assert main(["run", "-q", str(sc / f"{name}.yaml"), "--out", str(tmp_path / "results")]) == 0
    page = build_report(tmp_path / "results", tmp_path / "report", sc, run=False, log=lambda m: None)
    rows = {m.group(1): m.group(2) for m in re.finditer(
        r"<tr><td>(strict_tol|loose_tol)</td><td>(.*?)</td>", page.read_text())}
    assert rows["strict_tol"].startswith("1 holds (with 1 warning)"), rows
    assert "warning: communication.adaptive: 200 of 200 steps were accepted at min_step" \
        in rows["strict_tol"]
    assert rows["loose_tol"] == "1 holds"                # a run that met its tolerance: no note
