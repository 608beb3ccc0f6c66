"""The README and the command line tried as a new user would (issue 28): every example a
help text gives exists, help texts are whole, `list --claims` says what it runs and labels
every column, the committed pictures are what the code draws now."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _cosim(args, cwd=ROOT, module="cosim", timeout=120):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def _helps() -> dict[str, str]:
    """{verb: its --help text} ('' for the command itself), as argparse prints them."""
    import argparse
    from cosim.cli import build_parser
    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return {"": ap.format_help(), **{v: p.format_help() for v, p in sub.choices.items()}}


def test_every_scenario_a_help_text_names_as_an_example_exists():
    """`python -m cosim --help` showed `coaxial_lq_120deg`, which is no scenario (nor a
    model or a controller)."""
    known = {p.stem for p in (ROOT / "scenarios").rglob("*.yaml")} | \
        {p.stem for d in ("models", "controllers") for p in (ROOT / d).glob("*.py")}
    # frame names (--frames tool0,wrist_3_link) are the UR5's links, as its URDF names them
    from cosim.modeling.multibody.robot_data import urdf_path
    ur5 = urdf_path("ur5")
    if ur5 is not None:
        known |= set(re.findall(r'<link name="([^"]+)"', Path(ur5).read_text()))
    texts = list(_helps().values())
    named = set()
    for t in texts:
        for ex in re.findall(r"e\.g\.,? ([^;()\n]+)", " ".join(t.split())):
            named |= {w for w in re.split(r"[\s,]+", ex)
                      if re.fullmatch(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)+", w)}
    assert "lq_120deg" in named                     # the compare example is checked
    assert named <= known, sorted(named - known)


def test_the_fmi_help_gives_its_first_sentence_whole():
    """Its first line ended in 'only' (the docstring's first line, cut mid-sentence): every
    verb's description is a whole phrase (it does not end in a word that needs more)."""
    for verb, text in _helps().items():
        desc = " ".join(text.split("\n\n")[1].split())        # after the usage
        assert not re.search(r"\b(only|and|or|the|of|to|a|with|into|from|in)$", desc), \
            (verb, desc)
    out = " ".join(_cosim(["--help"], module="cosim.fmi").stdout.split())
    assert "build FMUs of the workspace's models and controllers (or of a URDF robot) into " \
        "fmus/" in out


def test_no_help_text_shows_a_doubled_percent_sign():
    """`cosim identify --help` said "95 %% intervals": the verbs' list formats its help
    text with %, the verb's own description does not."""
    for verb, text in _helps().items():
        assert "%%" not in text, (verb, text[:300])
    assert "95 % intervals" in " ".join(_helps()["identify"].split())


def test_list_claims_says_what_it_runs_and_heads_every_column(tmp_path):
    """The first `list --claims` ran every scenario without a word, and scenarios of no
    paper had a column without a header (5 number columns under 4 headers)."""
    from tests.test_report import LOOP
    from tests.master_models import build
    sc = tmp_path / "scenarios"
    sc.mkdir()
    lag, gain = build("lag"), build("gain")
    (sc / "loop_a.yaml").write_text(LOOP.format(name="loop_a", k=2, lag=lag, gain=gain))
    (sc / "loop_c.yaml").write_text(re.sub(r"(?m)^paper:.*$", "", LOOP.format(
        name="loop_c", k=4, lag=lag, gain=gain)))
    p = _cosim(["list", "--claims"], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    err = p.stderr.splitlines()
    assert re.match(r"list --claims: running the 2 scenario\(s\) whose results in \S*results/ "
                    r"are missing or stale", err[0]), err
    assert err[1:] == ["  [1/2] loop_a", "  [2/2] loop_c"]
    lines = p.stdout.splitlines()
    heads = re.split(r"\s{2,}", lines[0].strip())
    assert heads == ["no paper", "seed 002", "all"], lines[0]
    for row in lines[1:11]:
        numbers = re.findall(r"\s(\d+)(?=\s|$)", row)
        assert len(numbers) == len(heads), row
    again = _cosim(["list", "--claims"], cwd=tmp_path)
    assert again.stderr == "" and again.stdout == p.stdout      # nothing run the second time


def test_the_control_surface_reads_upright_and_is_what_the_design_draws(tmp_path):
    """Fig. 4's z label rendered upside down ("(N) n"); the committed picture is the one
    drawn from the committed design, byte for byte."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml
    from cosim.control import surface
    from cosim.control.anfis import Anfis
    designs = ROOT / "controllers" / "designs"
    d = yaml.safe_load((designs / "dip_payload_anfis.yaml").read_text())
    fis = Anfis.from_dict(d["anfis"])
    drawn = []
    real_close = plt.close

    def keep(fig):
        fig.canvas.draw()
        drawn.append(fig.axes[0].zaxis.label)
        real_close(fig)
    try:
        plt.close = keep
        png = surface.plot_rule_surface(fis, tmp_path / "s.png",
                                        "ANFIS control surface (dip_payload_anfis)")
    finally:
        plt.close = real_close
    label, = drawn
    assert label.get_text() == "u (N)" and label.get_rotation() == pytest.approx(90)
    assert png.read_bytes() == (designs / "dip_payload_anfis_surface.png").read_bytes()


def test_the_readmes_sweep_pictures_are_what_make_sweeps_draws(fmu, tmp_path):
    """docs/img/dip_payload_range.png no longer matched `make sweeps` (3 points had changed
    verdict): both committed copies are checked against a fresh sweep, byte for byte (make
    sweeps now writes them). The payload's force panel is measured after the first 0.1 s:
    over the whole run it was the kick -K x0 at t = 0, the same for every payload."""
    import csv

    import numpy as np
    import yaml
    for f in ("dip_payload", "dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper",
              "dip_payload_anfis_tuned"):
        fmu(f)
    for name in ("dip_payload_range", "dip_working_range"):
        p = _cosim(["sweep", name, "--serial", "-q", "--out", str(tmp_path)], timeout=600)
        assert p.returncode == 0, p.stderr
        drawn = tmp_path / "sweeps" / name / f"{name}.png"
        assert drawn.read_bytes() == (ROOT / "docs" / "img" / f"{name}.png").read_bytes(), \
            f"docs/img/{name}.png is not what the sweep draws: run make sweeps and commit it"
    rows = list(csv.DictReader(open(tmp_path / "sweeps" / "dip_payload_range" /
                                    "dip_payload_range.csv")))
    K = np.array(yaml.safe_load((ROOT / "controllers" / "designs" /
                                 "dip_payload_lqr.yaml").read_text())["K"][0])
    kick = abs(K @ [0.1, 0.1, -0.1, 0, 0, 0])               # |u(0)| of the LQR, any payload
    lqr = [(float(r["plant.m3 [kg]"]), float(r["max |f| after 0.1 s [N]"])) for r in rows
           if r["scenario"] == "dip_lqr_ic1" and r["balanced holds"] == "true"]
    m3, force = np.array(lqr).T
    assert len(m3) >= 8 and np.all(force < kick)             # the kick is not in the panel
    heavy = m3 >= 0.25
    assert np.all(np.diff(force[heavy]) > 0)                 # a heavier payload, more force


def test_the_readme_limits_table_states_the_checked_min_step_floor():
    from cosim.scenario.schema import MIN_STEP_RATIO
    row = next(x for x in (ROOT / "README.md").read_text().splitlines()
               if x.startswith("| `communication.adaptive.min_step`"))
    assert MIN_STEP_RATIO == 1e-6 and "stop_time x 1e-6" in row
