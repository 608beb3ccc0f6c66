"""`cosim identify` (cosim/batch/identify.py, cosim/identify_cli.py) on seed 002's four
friction experiments (models/coaxial_friction.py, scenarios/identify/): SYNTHETIC data made
with the paper's values (Cp1 = 0.045, Cp2 = Cp3 = 0.004, Cc = 0.430) plus seeded Gaussian
noise of 0.2 deg (an IMU-class angle), since the paper's measured curves are not digitised.
Identified from starts at 0.3x and at 3x the paper's values: each within its 95 % interval
and within 2 % of the truth; the interval's half width agrees with the scatter of repeated
noise draws (an independent check of the covariance)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cosim import identify_cli
from cosim.batch.identify import Experiment, identify, synthesize
from models.coaxial_friction import TRUE

ROOT = Path(__file__).resolve().parents[1]
EXPS = [("body1", "plant.theta1"), ("body2", "plant.theta2"), ("body3", "plant.theta3"),
        ("wheel", "plant.phi")]
NAMES = ["plant.Cp1", "plant.Cp2", "plant.Cp3", "plant.Cc"]
TRUTH = np.array([TRUE[n.split(".")[1]] for n in NAMES])
SIGMA = math.radians(0.2)


def _experiments(seed=0):
    out = []
    for k, (n, lab) in enumerate(EXPS):
        sc = ROOT / f"scenarios/identify/coaxial_friction_{n}.yaml"
        out.append(Experiment(sc, synthesize(sc, [lab], {lab: SIGMA}, seed=seed + k),
                              {lab: SIGMA}, n))
    return out


@pytest.mark.parametrize("factor", [0.3, 3.0])
def test_seed002_friction_recovered_from_far_starts(factor):
    r = identify(_experiments(), [(n, 0.0, 10 * v) for n, v in zip(NAMES, TRUTH)],
                 x0=factor * TRUTH, progress=False)
    for n, x, tr, (lo, hi) in zip(NAMES, r.x, TRUTH, r.ci95):
        assert lo <= tr <= hi, (n, x, lo, hi)
        assert abs(x - tr) <= 0.02 * tr, (n, x)
    # the residuals have the noise's size (weighted by sigma: a reduced chi-square near 1)
    assert r.ssr / r.dof == pytest.approx(1.0, abs=0.1)
    assert r.runs <= 80


def test_seed002_intervals_match_the_scatter_of_repeated_noise():
    """Five more noise draws: the spread of the estimates matches the stated standard
    errors (within a factor 2.5 for five samples)."""
    est, se = [], None
    for seed in range(10, 60, 10):
        r = identify(_experiments(seed), [(n, 0.0, 10 * v) for n, v in zip(NAMES, TRUTH)],
                     x0=TRUTH, progress=False)
        est.append(r.x)
        se = r.stderr
    spread = np.std(np.array(est), axis=0, ddof=1)
    assert np.all(spread < 2.5 * se) and np.all(spread > se / 2.5), (spread, se)


def test_cli_synthesizes_fits_and_writes_json_and_figure(tmp_path, capsys):
    sc = [str(ROOT / f"scenarios/identify/coaxial_friction_{n}.yaml") for n, _ in EXPS[2:]]
    prefix = tmp_path / "syn"
    assert identify_cli.cli(sc + ["--synthesize", str(prefix), "--signals",
                                  "plant.theta3,plant.phi", "--noise", "0.2 deg"]) == 0
    data = [str(tmp_path / f"syn_coaxial_friction_{n}.csv") for n, _ in EXPS[2:]]
    assert "SYNTHETIC" in Path(data[0]).read_text().splitlines()[0]
    rc = identify_cli.cli(sc + sum([["--data", d] for d in data], []) +
                          ["--fit", "plant.Cp3=0:0.04:0.012", "--fit", "plant.Cc=0:4.3:1.29",
                           "--sigma", "0.2 deg", "--name", "fr", "--out", str(tmp_path), "-q"])
    assert rc == 0
    doc = json.loads((tmp_path / "identify/fr/fit.json").read_text())
    assert doc["synthetic_data"] is True
    got = {p["name"]: p for p in doc["parameters"]}
    assert got["plant.Cc"]["value"] == pytest.approx(0.430, rel=0.02)
    assert (tmp_path / "identify/fr/fit.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("extra, says", [
    (["--fit", "plant.Cc=1:0"], "LO < HI"),
    (["--fit", "plant.nope=0:1"], "is a variable of its scenario"),
    (["--fit", "plant.Cc=0:1", "--fit", "ctrl.K=0:1"], "none of the scenarios"),
    ([], "--fit"),
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, says):
    sc = str(ROOT / "scenarios/identify/coaxial_friction_wheel.yaml")
    csvf = tmp_path / "d.csv"
    csvf.write_text("time,plant.phi\n0,0\n0.01,0\n")
    rc = identify_cli.cli([sc, "--data", str(csvf), "--out", str(tmp_path)] + extra)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and says in err and "\n" not in err


def _fit_folder(tmp_path):
    """A small fit (body 3 and the wheel) written by the CLI, as `make identify` writes one."""
    sc = [str(ROOT / f"scenarios/identify/coaxial_friction_{n}.yaml") for n, _ in EXPS[2:]]
    prefix = tmp_path / "syn"
    assert identify_cli.cli(sc + ["--synthesize", str(prefix), "--signals",
                                  "plant.theta3,plant.phi", "--noise", "0.2 deg"]) == 0
    data = [str(tmp_path / f"syn_coaxial_friction_{n}.csv") for n, _ in EXPS[2:]]
    assert identify_cli.cli(sc + sum([["--data", d] for d in data], []) +
                            ["--fit", "plant.Cp3=0:0.04:0.0012", "--fit", "plant.Cc=0:4.3:0.129",
                             "--sigma", "0.2 deg", "--name", "fr", "--out", str(tmp_path),
                             "-q"]) == 0
    return sc, data, tmp_path / "identify" / "fr"


def test_fit_curves_are_the_model_at_the_identified_values(tmp_path):
    """fit_<experiment>.csv (what the report draws): its measured column is the data file,
    its fitted column an independent run of the scenario at the identified values."""
    from cosim.batch.identify import read_csv, read_fit_curves
    from cosim.master import Session, load_plan
    sc, data, folder = _fit_folder(tmp_path)
    doc = json.loads((folder / "fit.json").read_text())
    x = {p["name"]: p["value"] for p in doc["parameters"]}
    t, ym, yf, unit = read_fit_curves(folder, "coaxial_friction_wheel", "plant.phi")
    assert unit == "rad"
    tm, meas = read_csv(data[1])["plant.phi"]
    assert np.array_equal(t, tm) and np.array_equal(ym, meas)
    with Session(load_plan(Path(sc[1]))) as s:
        r = s.run(x)
    assert np.allclose(yf, np.interp(t, r.time, r.signals["plant.phi"]), rtol=0, atol=1e-9)
    with pytest.raises(Exception, match="no measured and fitted columns of 'plant.theta9'"):
        read_fit_curves(folder, "coaxial_friction_wheel", "plant.theta9")


def test_report_draws_an_identification_as_the_papers_figure(tmp_path):
    """An `identification:` figure (scenarios/figures/seed002.yaml has Figs. 4-7): drawn from
    the fit, its caption giving the identified value, its interval and the paper's value, and
    whether the interval holds it, as fit.json says."""
    from cosim.report import figspec, identfigs
    _, _, folder = _fit_folder(tmp_path)
    spec = figspec.parse(
        "paper: 'seed 002'\nfigures:\n"
        "  - name: f7\n    title: 'Fig. 7: wheel'\n"
        "    identification: {fit: fr, experiment: coaxial_friction_wheel, signal: plant.phi,"
        " unit: deg}\n    paper_values: {plant.Cc: 0.430}\n", "figs.yaml")
    fig = spec.figures[0]
    cap = identfigs.draw(fig, tmp_path, tmp_path / "f7.png")
    assert (tmp_path / "f7.png").read_bytes()[:4] == b"\x89PNG"
    p = {q["name"]: q for q in json.loads((folder / "fit.json").read_text())["parameters"]}
    cc = p["plant.Cc"]
    inside = cc["ci95"][0] <= 0.430 <= cc["ci95"][1]
    assert f"Cc = {cc['value']:.5g}" in cap and "SYNTHETIC" in cap and "Cp3" not in cap
    assert ("(inside the interval" if inside else "(OUTSIDE the interval") in cap
    # no fit yet: said, not drawn
    gone = figspec.parse("paper: x\nfigures:\n  - name: g\n    identification: {fit: none, "
                         "experiment: e, signal: plant.phi}\n", "g.yaml").figures[0]
    with pytest.raises(LookupError, match="make identify"):
        identfigs.draw(gone, tmp_path, tmp_path / "g.png")
    assert not (tmp_path / "g.png").exists()


@pytest.mark.parametrize("body, says", [
    ("    identification: {fit: fr, experiment: e, signal: plant.phi}\n    runs: {a: b}\n",
     "either runs: and panels:"),
    ("    identification: {fit: fr, experiment: e, signal: plant.phi}\n"
     "    paper_values: {plant.Cc: high}\n", "must be a number"),
    ("    identification: {fit: 'f r', experiment: e, signal: plant.phi}\n", "file-name-safe"),
    ("    identification: {fit: fr, signal: plant.phi}\n", "experiment"),
])
def test_identification_figure_mistakes_name_their_line(body, says):
    from cosim.report import figspec
    from cosim.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=says) as e:
        figspec.parse("paper: x\nfigures:\n  - name: g\n" + body, "g.yaml")
    assert "g.yaml:" in str(e.value)


def test_progress_lines_are_not_repeated(capsys):
    """The last iterations refine the parameters beyond the 6 digits a progress line shows:
    ten identical lines said nothing; each line printed differs from the one before."""
    exps = _experiments()[:1]
    identify(exps, [(NAMES[0], 0.0, 10 * TRUTH[0])], x0=0.3 * TRUTH[:1], progress=True)
    lines = [x for x in capsys.readouterr().err.splitlines() if "identify: SSR" in x]
    assert len(lines) >= 3
    assert all(a != b for a, b in zip(lines, lines[1:])), lines
