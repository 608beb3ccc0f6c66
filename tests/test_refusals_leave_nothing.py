"""Every verb that writes, refused for a bad argument, leaves nothing behind (issue 28, the
second round's 120 low findings: a verb exited 2 but had already made its --out folder).

Each case runs `cosim.cli.main` in-process in a fresh copy of a `cosim init` workspace, with
its output arguments (--out, --report, -o, --json, --synthesize, init's DIR) pointing at
folders that do not exist yet, and asserts: exit 2; exactly one line on stderr, naming the
argument or file at fault; no traceback; no file or folder added anywhere in the case's
folder; no /tmp/cosim_<pid>_* folder left by this process."""
from __future__ import annotations

import glob
import os
import shutil
from pathlib import Path

import pytest

from cosim.cli import main

BAD_URDF = ("<robot name='r'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
            "<child link='b'/><axis xyz='nan 0 1'/></joint><link name='b'/></robot>")

# verb case -> (argv, what the one line must name); {N}, {N2}: folders that do not exist,
# {W}: the workspace
CASES = {
    "run": (["run", "nosuch", "--out", "{N}"], "nosuch.yaml"),
    "sweep-axis": (["sweep", "cartpole_lqr", "--vary", "nosuch=1:2", "--out", "{N}"],
                   "--vary nosuch"),
    "sweep-samples": (["sweep", "cartpole_lqr", "--vary", "plant.m=1:2", "--samples", "0",
                       "--out", "{N}"], "--samples"),
    "sweep-file": (["sweep", "{W}/nosuch_sweep.yaml", "--out", "{N}"], "nosuch_sweep"),
    "margin": (["margin", "nosuch", "--out", "{N}"], "nosuch.yaml"),
    "margin-no-fmu": (["margin", "cartpole_lqr", "--out", "{N}"], "cartpole_lqr.yaml:"),
    "compare": (["compare", "nosuch", "nosuch2", "--out", "{N}", "-o", "{N2}/x.png"],
                "nosuch.yaml"),
    "compare-png": (["compare", "a", "b", "--out", "{N}", "-o", "{N2}/x.txt"], "-o"),
    "export-ssp": (["export-ssp", "nosuch", "--out", "{N}"], "nosuch.yaml"),
    "export-ssp-no-fmu": (["export-ssp", "cartpole_lqr", "--out", "{N}"], "cartpole_lqr.yaml:"),
    "report": (["report", "nosuch", "--out", "{N}", "--report", "{N2}"], "nosuch.yaml"),
    "report-no-run": (["report", "nosuch", "--no-run", "--out", "{N}", "--report", "{N2}"],
                      "nosuch.yaml"),
    "regress": (["regress", "nosuch"], "nosuch.yaml"),
    "bless": (["bless", "nosuch"], "nosuch.yaml"),
    "design": (["design", "nosuch"], "nosuch"),
    "fmu": (["fmu", "nosuch", "--out", "{N}"], "nosuch"),
    "fmu-urdf-missing": (["fmu", "--urdf", "{W}/missing.urdf", "--out", "{N}"], "missing.urdf"),
    "fmu-urdf-bad": (["fmu", "--urdf", "{W}/bad.urdf", "--out", "{N}"], "bad.urdf:1"),
    "init-urdf-missing": (["init", "{N}", "--from-urdf", "{W}/missing.urdf"], "missing.urdf"),
    "init-urdf-bad": (["init", "{N}", "--from-urdf", "{W}/bad.urdf"], "bad.urdf:1"),
    "animate": (["animate", "nosuch", "--out", "{N}", "--no-open"], "nosuch"),
    "grad": (["grad", "nosuch", "--measure", "x", "--wrt", "p", "--out", "{N}"], "--measure"),
    "grad-json": (["grad", "cartpole_lqr", "--measure", "x", "--wrt", "p", "--json",
                   "{N2}/g.json"], "--measure"),
    "identify": (["identify", "nosuch", "--data", "x.csv", "--fit", "a=1:2", "--out", "{N}"],
                 "nosuch.yaml"),
    "identify-synthesize": (["identify", "cartpole_lqr", "--synthesize", "{N2}/d.csv",
                             "--signals", "nosuch", "--out", "{N}"], "cartpole_lqr.yaml:"),
    "plot": (["plot", "nosuch", "--out", "{N}"], "nosuch.yaml"),
    "sampled": (["sampled", "nosuch", "0.01"], "nosuch.yaml"),
}


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    root = tmp_path_factory.mktemp("refusal_ws")
    assert main(["init", str(root / "ws")]) == 0
    (root / "ws" / "bad.urdf").write_text(BAD_URDF)
    return root / "ws"


def _tree(root: Path) -> set[str]:
    out = set()
    for d, dirs, files in os.walk(root):
        dirs[:] = [x for x in dirs if x != "__pycache__"]
        out.update(os.path.relpath(os.path.join(d, x), root) for x in dirs + files)
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_refused_verb_leaves_nothing(template, tmp_path, monkeypatch, capsys, case):
    argv, names = CASES[case]
    ws = tmp_path / "ws"
    shutil.copytree(template, ws)
    monkeypatch.chdir(ws)
    argv = [a.format(N=tmp_path / "new" / "deep", N2=tmp_path / "new2" / "deep", W=ws)
            for a in argv]
    before, ours = _tree(tmp_path), f"/tmp/cosim_{os.getpid()}_*"
    tmp_before = set(glob.glob(ours))
    capsys.readouterr()
    rc = main(["--workspace", str(ws), *argv])
    err = capsys.readouterr().err
    assert rc == 2, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and names in lines[0], err
    assert _tree(tmp_path) - before == set()
    assert set(glob.glob(ours)) - tmp_before == set()


def _flag_cases():
    """For every verb of the parser: an unknown flag, and each typed or choice flag with a
    value it cannot take (generated from the parser, so a new flag is covered too)."""
    import argparse
    from cosim.cli import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for verb, p in sub.choices.items():
        out.append([verb, "dummy", "--no-such-flag"])
        for a in p._actions:
            if not a.option_strings:
                continue
            if a.type is not None and a.type is not str:
                out.append([verb, a.option_strings[-1], "x", "dummy"])
            if a.choices:
                out.append([verb, a.option_strings[-1], "zz", "dummy"])
    return out


FLAGS = _flag_cases()


@pytest.mark.parametrize("argv", FLAGS, ids=[" ".join(a[:3:2] if a[1] == "dummy" else a[:2]) for a in FLAGS])
def test_a_bad_flag_of_any_verb_is_one_line_exit_2(template, tmp_path, monkeypatch, capsys,
                                                   argv):
    monkeypatch.chdir(tmp_path)
    before = _tree(tmp_path)
    assert main(["--workspace", str(template), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert any(w in err for w in argv[1:3]) or "are required: " in err, err   # names it
    assert _tree(tmp_path) == before


EXISTING_OUT = {
    "sweep": ["sweep", "cartpole_lqr", "--vary", "plant.m=1:2:2"],
    "margin": ["margin", "cartpole_lqr"], "export-ssp": ["export-ssp", "cartpole_lqr"],
    "plot": ["plot", "cartpole_lqr"],
    "grad": ["grad", "cartpole_lqr", "--measure", "itae:plant.x[1]", "--wrt", "plant.m"],
}


@pytest.mark.parametrize("case", sorted(EXISTING_OUT))
def test_a_verb_refused_for_its_scenario_adds_nothing_to_an_existing_out(template, tmp_path,
                                                                        monkeypatch, capsys,
                                                                        case):
    """The scenario's FMU is missing (the template workspace has no fmus/): refused, and the
    --out folder that exists gets nothing (a sweep made results/sweeps/ and its lock before
    it read the scenario)."""
    ws = tmp_path / "ws"
    shutil.copytree(template, ws)
    monkeypatch.chdir(ws)
    out = tmp_path / "results"
    out.mkdir()
    assert main(["--workspace", str(ws), *EXISTING_OUT[case], "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cartpole_lqr.yaml:" in err, err
    assert list(out.iterdir()) == []
