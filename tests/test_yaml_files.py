"""Every YAML file cosim reads goes through one line-aware loader (cosim.scenario.yamlnodes):
a bad scenario, sweep file, figure file, regression tolerances file or controller design is
one line `file:line: message`, the line being the one with the mistake in the file (found
here by searching the file's text), exit 2 where a command reads it."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from cosim.control import designs
from cosim.regress.compare import load_tolerances
from cosim.regress.reference import BadReference

ROOT = Path(__file__).resolve().parents[1]


def _line_of(text: str, needle: str) -> int:
    """1-based line of the first line holding `needle` (the test's own reading of the file)."""
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def _write(path: Path, text: str) -> str:
    text = textwrap.dedent(text).lstrip()
    path.write_text(text)
    return text


TOLERANCES = {        # the file, the text on the bad line, words of the message
    "a bad number": ("default: {rtol: 1.0e-6}\nscenarios:\n  lag_loop:\n    signals:\n"
                     "      plant.x: {atol: -1}\n", "atol: -1", "atol must be a number >= 0"),
    "an unknown key": ("default: {rtol: 1.0e-6}\n\nstrict: yes\n", "strict", "unknown key"),
    "an unknown tolerance": ("metrics:\n  rtol: 1.0e-3\n  reltol: 2\n", "reltol",
                             "unknown tolerance 'reltol'"),
    "a duplicate key": ("default: {rtol: 1.0e-6}\nmetrics: {}\ndefault: {atol: 1}\n",
                        "default: {atol", "duplicate key 'default'"),
    "a syntax error": ("default: {rtol: 1.0e-6\nmetrics: {}\n", "metrics", "YAML syntax error"),
    "a list": ("# tolerances\n- 1\n- 2\n", "- 1", "expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(TOLERANCES))
def test_a_bad_tolerances_file_names_its_line(tmp_path, case):
    text, needle, words = TOLERANCES[case]
    f = tmp_path / "tolerances.yaml"
    f.write_text(text)
    with pytest.raises(BadReference) as e:
        load_tolerances(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}:{_line_of(text, needle)}: ") and words in msg, msg
    assert "\n" not in msg


def test_a_good_tolerances_file_reads_as_before(tmp_path):
    import yaml
    f = tmp_path / "tolerances.yaml"
    text = (ROOT / "scenarios" / "reference" / "tolerances.yaml").read_text()
    f.write_text(text)
    assert load_tolerances(f) == yaml.safe_load(text)          # PyYAML's own reading
    f.write_text("# nothing set yet\n")
    assert load_tolerances(f) == {}


def test_regress_exits_2_on_a_bad_tolerances_file(tmp_path, monkeypatch, capsys):
    from cosim.regress import run as regress
    f = tmp_path / "tolerances.yaml"
    f.write_text("default:\n  rtol: tight\n")
    monkeypatch.setattr(regress, "TOLERANCES", f)
    assert regress.main(["check", "--", "lqi_120deg"]) == 2
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert err == [f"{f}:2: default: rtol must be a number >= 0, got 'tight'"]


@pytest.fixture
def design_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(designs, "design_dir", lambda: tmp_path)
    return tmp_path


def test_a_bad_design_file_names_its_line(design_dir):
    f = design_dir / "dip_payload_lqr.yaml"
    for text, needle, words in (
            ("controller: dip_payload_lqr\nK: [[1, 2]\nQ: 1\n", "Q: 1", "YAML syntax error"),
            ("controller: dip_payload_lqr\nK: 1\nK: 2\n", "K: 2", "duplicate key 'K'"),
            ("# a design\n- controller\n", "- controller", "expected a mapping with a "
             "'controller' field")):
        f.write_text(text)
        with pytest.raises(designs.DesignFileError) as e:
            designs.load_design("dip_payload_lqr")
        assert str(e.value).startswith(f"{f}:{_line_of(text, needle)}: ") and \
            words in str(e.value), str(e.value)


def test_a_design_field_of_the_wrong_shape_names_its_line(design_dir):
    import importlib
    decl = importlib.import_module("controllers.dip_payload_lqr")
    real = (ROOT / "controllers" / "designs" / "dip_payload_lqr.yaml").read_text()
    text = real.replace("K:", "K_was:") + "K: [[1, 2, 3, 4, 5]]\n"
    (design_dir / "dip_payload_lqr.yaml").write_text(text)
    with pytest.raises(designs.DesignFileError) as e:
        decl.system(designs.load_design("dip_payload_lqr"))
    f = design_dir / "dip_payload_lqr.yaml"
    assert str(e.value) == (f"{f}:{_line_of(text, 'K: [[1, 2, 3, 4, 5]]')}: field 'K' has "
                            "shape (1, 5), expected (1, 6)")


def test_a_design_file_reads_as_pyyaml_reads_it():
    import yaml
    for f in sorted((ROOT / "controllers" / "designs").glob("*.yaml")):
        assert designs.load_design(f.stem) == yaml.safe_load(f.read_text()), f.name


def test_the_sampling_check_exits_2_on_a_bad_design(design_dir, capsys):
    from cosim.control.sampling import main
    f = design_dir / "coaxial_arm_lq.yaml"
    f.write_text("controller: coaxial_arm_lq\nK: [1,\n")
    assert main(["coaxial_arm_lq", "1e-3"]) == 2
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith(f"error: {f}:") and "YAML syntax error" in out[0]


def test_a_bad_scenario_and_a_bad_sweep_file_name_their_line(tmp_path, capsys):
    from cosim.cli import main
    scen = tmp_path / "s.yaml"
    text = _write(scen, """
        name: s
        stop_time: 1
        step: 0.01
        components:
          p: {fmu: p.fmu}
        signals:
          r: {ramp: {start: 0, stop: 1, slope: 2}}
    """)
    assert main(["check", str(scen)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{scen}:{_line_of(text, 'slope')}: ") and "slope" in err, err
    sweep = tmp_path / "sw.yaml"
    text = _write(sweep, """
        sweep:
          name: sw
          scenarios: [s]
          vary:
            plant.m: {values: "0:1:3"}
          colour: red
    """)
    assert main(["sweep", str(sweep)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{sweep}:{_line_of(text, 'colour')}: ") and "colour" in err, err


def test_a_bad_figure_file_names_its_line(tmp_path):
    from cosim.report import figspec
    from cosim.scenario import ScenarioError
    f = tmp_path / "seed.yaml"
    text = _write(f, """
        paper: seed 000
        figures: []
        title: "x"
        title: "y"
    """)
    with pytest.raises(ScenarioError) as e:
        figspec.load_all(tmp_path)
    assert str(e.value).startswith(f"{f}:{_line_of(text, 'title: ' + chr(34) + 'y')}: ")
