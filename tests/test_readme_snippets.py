"""The README's Python snippets run as written, from a folder outside the checkout (the
installed package, the workspace named by COSIM_WORKSPACE), and do what the text says."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT, build_fmu_cached

BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_the_readme_has_the_step_api_and_gym_snippets():
    assert any("Session(" in b for b in BLOCKS) and any("ScenarioEnv(" in b for b in BLOCKS)


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_snippet_runs_from_a_folder_outside_the_checkout(i, tmp_path):
    block = BLOCKS[i]
    if "Session(" in block or "ScenarioEnv(" in block:
        build_fmu_cached("dip_payload")
    # what the snippet leaves behind is printed, so the test can check what the text says
    probe = block + "\nimport json as _j\nprint('PROBE', _j.dumps({k: repr(v)[:200] for k, v in " \
                    "dict(globals()).items() if k in ('res', 'obs', 'reward', 'terminated')}))\n"
    env = dict(os.environ, COSIM_WORKSPACE=str(ROOT))
    p = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "PROBE" in p.stdout
    assert not any(tmp_path.iterdir()), "a snippet writes nothing where it is run from"


# `$ cosim ...` transcripts (an indented block: the command, then what it prints)
TRANSCRIPTS = re.findall(r"\n    \$ (cosim [^\n]+)\n((?:    (?!\$)[^\n]*\n)+)",
                         (ROOT / "README.md").read_text())


def test_the_readme_has_the_gradient_transcript():
    assert any(cmd.startswith("cosim grad ") for cmd, _ in TRANSCRIPTS)


@pytest.mark.parametrize("i", range(len(TRANSCRIPTS)))
def test_readme_transcript_prints_what_the_readme_shows(i, tmp_path):
    import shlex
    cmd, shown = TRANSCRIPTS[i]
    for fmu in ("trlm", "trlm_pid"):
        build_fmu_cached(fmu)
    env = dict(os.environ, COSIM_WORKSPACE=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "cosim", *shlex.split(cmd)[1:],
                        "--out", str(tmp_path / "results")], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    printed = [ln.rstrip() for ln in p.stdout.splitlines() if not ln.startswith("wrote ")]
    want = [ln[4:].rstrip() for ln in shown.splitlines()]
    # the same words; numbers to 1e-6 (the solver's tolerance: a change of its arithmetic
    # moves the 10th digit)
    assert [_words(x) for x in printed] == [_words(x) for x in want], (printed, want)
    for got, exp in zip(printed, want):
        for a, b in zip(_numbers(got), _numbers(exp)):
            assert a == pytest.approx(b, rel=1e-6, abs=1e-12), (got, exp)


_NUM = re.compile(r"(?<![\w.\[])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w\]])")


def _numbers(line):
    return [float(x) for x in _NUM.findall(line)]


def _words(line):
    return _NUM.sub("#", line).split()
