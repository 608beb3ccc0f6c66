"""The figures: paper layouts declared in scenarios/figures/, failed runs cut at their failure,
each panel at its own scale, byte-identical PNGs for the same data, overlays of two runs."""
from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from cosim.analysis import figstyle as S
from cosim.cli import main
from cosim.report import figspec
from cosim.scenario import ScenarioError
from tests.test_analysis_results import GOOD, _scenario
from tests.conftest import ROOT


def test_the_committed_figure_files_are_valid_and_name_existing_scenarios():
    papers = figspec.load_all()
    assert [p.paper for p in papers] == ["seed 000", "seed 001", "seed 002"]
    fig11 = next(f for f in papers[2].figures if f.name == "fig11_lq_vs_lqi")
    assert fig11.runs == {"LQ": "lq_120deg", "LQI": "lqi_120deg"}
    # seed 002's order: body 3, body 2, body 1, wheel speed
    assert [p.signal for p in fig11.panels] == ["plant.theta_tip", "plant.x[2]", "plant.x[1]",
                                                "plant.phi_dot"]
    # the paper's Figs. 2-4 (free response) and Fig. 4 (control surface, a picture of make
    # design) are declared; a figure at 3 deg/s is not titled as the paper's 120 deg/s one
    names = {f.name for p in papers for f in p.figures}
    assert {"fig02_link1_free", "fig03_link2_free", "fig04_link3_free",
            "fig04_control_surface"} <= names
    surface = next(f for f in papers[0].figures if f.name == "fig04_control_surface")
    assert surface.image.is_file() and not surface.runs
    assert not any("3 deg/s" in f.title and f.title.startswith(("Fig. 10", "Fig. 11"))
                   for f in papers[2].figures)
    # R(k) legends say the mass
    assert all("m3 = " in label for f in papers[0].figures if "load" in f.name for label in f.runs)


@pytest.mark.parametrize("body, line, words", [
    ("    runs: {LQ: lq_120degg}\n    panels: [{signal: plant.phi_dot}]", 5, "did you mean 'lq_120deg'"),
    ("    runs: {LQ: lq_120deg}\n    panels: [{signal: plant.phi_dot, colour: red}]", 6, "unknown key 'colour'"),
    ("    runs: {LQ: lq_120deg}\n    panels: [{signal: plant.phi_dot, error: true}]", 6, "needs a setpoint"),
    ("    runs: {LQ: lq_120deg}\n    panels: [{signal: plant.phi_dot, unit: dgr}]", 6, "unit"),
    ("    image: controllers/designs/no_such.png", 5, "no such PNG"),
    ("    image: controllers/designs/dip_payload_anfis_surface.png\n    runs: {LQ: lq_120deg}", 3,
     "either runs: and panels:"),
])
def test_a_wrong_figure_file_is_reported_at_its_line(tmp_path, body, line, words):
    f = tmp_path / "figures" / "x.yaml"
    f.parent.mkdir()
    f.write_text('paper: "seed 002"\nfigures:\n  - name: a\n    title: t\n' + body + "\n")
    with pytest.raises(ScenarioError) as e:
        figspec.load(f, scenarios_dir=ROOT / "scenarios")
    assert e.value.line == line and words in str(e.value)


def test_a_fall_ends_the_drawn_part_of_a_run():
    t = np.linspace(0, 6, 601)
    theta = 0.1 * np.exp(3 * t)                  # leaves 45 deg at ln(7.854)/3 = 0.687 s
    doc = {"expectations": [{"metric": "balanced", "value": False, "signals": ["th"]}]}
    tf, how = S.failure_time(doc, t, {"th": theta})
    assert how == "fell" and tf == pytest.approx(math.log(math.radians(45) / 0.1) / 3, abs=0.011)
    tc, yc = S.cut(t, theta, tf)
    assert tc[-1] <= tf + 0.011 and yc.max() < math.radians(60)   # not scaled to the blow-up
    assert S.failure_time({"diverged_at": 2.5}, t)[0] == 2.5
    assert S.failure_time({"expectations": [{"metric": "balanced", "value": True,
                                             "signals": ["th"]}]}, t, {"th": theta}) == (None, "")


def test_a_tiny_signal_keeps_a_readable_scale_of_its_own():
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    tip = 0.0076 * np.sin(np.linspace(0, 6, 200))     # the arm tip, deg
    S.readable_limits(ax, [tip])
    lo, hi = ax.get_ylim()
    assert -0.0087 < lo < -0.0076 and 0.0076 < hi < 0.0087     # 6 % margins
    S.readable_limits(ax, [np.zeros(10)])               # flat: a span, not a degenerate axis
    lo, hi = ax.get_ylim()
    assert hi > lo
    plt.close(fig)


def test_legends_wrap_and_never_cut():
    text = "plant.x[3]: body 3 absolute angle theta1 + theta2 + theta3"
    w = S.wrap(text)
    assert w.replace("\n", " ") == text and max(len(x) for x in w.splitlines()) <= S.LEGEND_WIDTH


def test_png_bytes_depend_only_on_the_data(tmp_path):
    import matplotlib.pyplot as plt
    paths = []
    for i in range(2):
        with S.style():
            fig, ax = plt.subplots()
            ax.plot([0, 1, 2], [0, 1, 0], label="a")
            S.legend(ax)
            paths.append(tmp_path / f"{i}.png")
            S.save_png(fig, paths[-1])
    data = [p.read_bytes() for p in paths]
    assert data[0] == data[1] and b"Software" not in data[0] and b"matplotlib" not in data[0]


def test_compare_of_runs_without_common_signals_says_so(tmp_path, capsys):
    out = tmp_path / "results"
    a = _scenario(tmp_path, GOOD)
    assert main(["run", "-q", str(a), "--out", str(out)]) == 0
    rc = main(["compare", str(a), str(a), "--signals", "plant.phi_dot", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "plant.phi_dot is not recorded in loop" in err and "plant.x[1]" in err
    assert main(["compare", str(a), str(a), "--out", str(out)]) == 0
    assert (out / "compare_loop_vs_loop.png").stat().st_size > 10_000


def test_a_solver_stop_ends_the_run_where_the_solver_stopped():
    t = np.linspace(0, 10, 1001)
    y = np.where(t < 2.0, 0.0, np.exp(np.minimum(200 * (t - 2.0), 700)))   # blows up after 2 s
    y[t > 2.01] = np.nan
    doc = {"failure": "solver stopped: too much work (...) at t = 2.00850085 s"}
    tf, how = S.failure_time(doc, t, {"y": y})
    assert (tf, how) == (2.00850085, "solver stopped")
    part = S.scale_part(t, y, tf)                 # the scale ignores the last 2 % (the blow-up)
    assert part.max() == 0.0
    first_nan = t[np.isnan(y)][0]                # no time in the message: the first NaN
    assert S.failure_time({"failure": "an FMU call failed"}, t, {"y": y})[0] == first_nan


def test_the_papers_time_is_read_from_a_number_or_its_text():
    from cosim.analysis.marks import paper_seconds
    assert paper_seconds(2.5) == 2.5 and paper_seconds("about 3 s") == 3.0
    assert paper_seconds("stable after 2.5 sec") == 2.5 and paper_seconds("faster") is None


def test_compare_lq_and_lqi_draws_the_papers_fig_11(fmu, tmp_path, capsys):
    """`cosim compare lq_120deg lqi_120deg`: seed 002's Fig. 11 layout from the figure file
    (body 3, body 2, body 1, wheel speed) into results/; another order gets one panel per
    shared signal."""
    for name in ("coaxial_arm", "coaxial_arm_lq", "coaxial_arm_lqi"):
        fmu(name)
    out = tmp_path / "results"
    assert main(["compare", "lq_120deg", "lqi_120deg", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "the layout of Fig. 11" in printed
    assert (out / "compare_lq_120deg_vs_lqi_120deg.png").stat().st_size > 50_000
    assert main(["compare", "lqi_120deg", "lq_120deg", "--out", str(out)]) == 0
    assert "layout" not in capsys.readouterr().out.splitlines()[-1]


def test_a_figure_naming_a_signal_the_run_did_not_record_is_reported_at_its_line(tmp_path):
    from cosim.report import paperfigs
    from cosim.report.runs import Run
    f = tmp_path / "figures" / "x.yaml"
    f.parent.mkdir()
    f.write_text('paper: "seed 002"\nfigures:\n  - name: a\n    runs: {LQ: lq_120deg}\n'
                 '    panels:\n      - {signal: plant.phi_dott}\n')
    fig = figspec.load(f, scenarios_dir=ROOT / "scenarios").figures[0]
    t = np.linspace(0, 1, 11)
    run = Run("lq_120deg", t, {"plant.phi_dot": t}, {"plant.phi_dot": "rad/s"}, {},
              csv_path=tmp_path / "lq_120deg.csv")
    with pytest.raises(ScenarioError) as e:
        paperfigs.draw(fig, {"lq_120deg": run}, tmp_path / "a.png")
    assert e.value.line == 6 and "did you mean 'plant.phi_dot'" in str(e.value)


def test_each_signal_of_a_settling_claim_shows_its_own_settling_time():
    """A verdict over several signals keeps the worst time; each panel marks its own
    (exp(-a t) enters a 2 % band at ln(50)/a), and the band is 2 % of that signal's step."""
    from types import SimpleNamespace
    from cosim.analysis.marks import settling_geometry
    t = np.linspace(0, 6, 6001)
    fast, slow = np.exp(-4 * t), 2 * np.exp(-2 * t)
    spec = SimpleNamespace(unit=None, options={"reference": 0, "band": "2%"})
    v = {"metric": "settling_time", "value": math.log(50) / 2, "window": None}
    t0, t1, target, half, ts = settling_geometry(v, spec, t, fast, "rad")
    assert (t0, t1, target) == (0.0, 6.0, 0.0) and half == pytest.approx(0.02)
    assert ts == pytest.approx(math.log(50) / 4, abs=2e-3)
    assert settling_geometry(v, spec, t, slow, "rad")[4] == pytest.approx(math.log(50) / 2, abs=2e-3)
