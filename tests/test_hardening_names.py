"""Scenario names: injection through make's NAME, and the CLI's name rule (issue 13)."""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import pytest

from cosim.cli import main
from cosim.scenario.names import name_problem
from tests.master_models import ROOT

HOSTILE_NAMES = [
    "; touch {canary}",
    "$(shell touch {canary})",
    "`touch {canary}`",
    "$$(touch {canary})",
    "x' ; touch {canary} ; '",
    "\"; touch {canary}; \"",
    "a && touch {canary}",
    "a | touch {canary}",
    "$${{IFS}}touch${{IFS}}{canary}",
]


def _make(args, env=None, timeout=60):
    # -o: the shared virtual environment is never rebuilt by a test
    return subprocess.run(["make", "-s", "-o", ".venv/.installed", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture
def stub_python(tmp_path):
    """A PYTHON that records its argument vector (one JSON list per call) and does nothing."""
    log = tmp_path / "argv.log"
    stub = tmp_path / "python"
    stub.write_text(f"#!{sys.executable}\nimport json, sys\n"
                    f"open({str(log)!r}, 'a').write(json.dumps(sys.argv[1:]) + '\\n')\n")
    stub.chmod(stub.stat().st_mode | stat.S_IEXEC)
    return stub, log


@pytest.mark.parametrize("target", ["scenario", "regress", "bless"])
@pytest.mark.parametrize("pattern", HOSTILE_NAMES)
def test_make_passes_name_as_one_argument(target, pattern, tmp_path, stub_python):
    stub, log = stub_python
    canary = tmp_path / "canary"
    name = pattern.format(canary=canary)
    _make([target, f"NAME={name}", f"PYTHON={stub}"])
    assert not canary.exists(), f"{target}: NAME reached a shell: {name!r}"
    calls = [json.loads(x) for x in log.read_text().splitlines()]
    # the calls that carry NAME (after `--`; `cosim fmu` gets the names `cosim needs` printed)
    cli = [c for c in calls if c[:2] == ["-m", "cosim"] and "--" in c]
    assert cli, calls
    for c in cli:       # the raw value (make's $$ is the user's text) arrives as one argument
        assert c[-1] == name, c


def test_make_scenario_refuses_hostile_name_before_any_run(tmp_path):
    canary = tmp_path / "canary"
    for pattern in HOSTILE_NAMES[:3]:
        p = _make(["scenario", f"NAME={pattern.format(canary=canary)}"])
        assert p.returncode != 0
        assert "Traceback" not in p.stderr
        assert not canary.exists()


def test_make_bless_force_only_when_one(tmp_path, stub_python):
    stub, log = stub_python
    _make(["bless", "NAME=lqi_120deg", "FORCE=1", f"PYTHON={stub}"])
    _make(["bless", "NAME=lqi_120deg", "FORCE=yes; touch x", f"PYTHON={stub}"])
    calls = [json.loads(x) for x in log.read_text().splitlines()]
    calls = [c for c in calls if c[:3] == ["-m", "cosim", "bless"]]
    assert calls == [["-m", "cosim", "bless", "--force", "--", "lqi_120deg"],
                     ["-m", "cosim", "bless", "--", "lqi_120deg"]]


@pytest.mark.parametrize("target", ["scenario", "regress", "bless"])
def test_make_name_that_reads_like_an_option_stays_a_name(target, tmp_path, stub_python):
    """NAME=--force is a (bad) name after `--`, never the option (bless rewrote all 51)."""
    stub, log = stub_python
    _make([target, "NAME=--force", f"PYTHON={stub}"])
    calls = [json.loads(x) for x in log.read_text().splitlines()]
    cli = [c for c in calls if c[:2] == ["-m", "cosim"] and "--" in c]
    assert cli
    for c in cli:
        assert c[-2:] == ["--", "--force"], c


def test_regress_reads_a_dash_name_after_double_dash_as_a_name(capsys):
    from cosim.regress.run import main as regress_main
    assert regress_main(["bless", "--", "--force"]) == 2     # refused as a name: nothing blessed
    assert "does not start with -" in capsys.readouterr().err
    assert regress_main(["check", "--frobnicate"]) == 2
    assert "unknown option" in capsys.readouterr().err


@pytest.mark.parametrize("name, words", [
    ("..", "names a folder"), (".", "names a folder"), ("a" * 101, "at most 100"),
    ("a b", "letters, digits"), ("é", "letters, digits"), ("", "non-empty"),
])
def test_name_rule(name, words):
    assert words in name_problem(name)


@pytest.mark.parametrize("name", ["lqi_120deg", "a.b-c_1", "a" * 100, "..."])
def test_valid_names(name):
    assert name_problem(name) is None


@pytest.mark.parametrize("arg", ["..", ".", "a" * 300, "; rm -rf x", "../x"])
def test_cli_refuses_bad_name_in_one_line(arg, tmp_path, capsys):
    assert main(["run", arg, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario name" in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_file_whose_name_differs_from_stem_is_refused(tmp_path, capsys):
    (tmp_path / "other").mkdir()
    f = tmp_path / "mine.yaml"
    f.write_text("description: x\nname: other\nstop_time: 1\ncomponents: {}\n")
    assert main(["run", str(f), "--out", str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{f}:2: ") and "differs from the file name 'mine'" in err
    assert list((tmp_path / "other").iterdir()) == []
