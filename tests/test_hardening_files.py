"""Damaged files given to regress, plot and compare, and their output arguments (issue 20):
one line naming the file and what is wrong, exit 2, never a traceback and never a stale or
edited result used silently."""
from __future__ import annotations

import json
import os
import re
import stat

import pytest

from cosim.cli import main
from tests.test_batch_sweep import _folder


@pytest.fixture
def two_runs(tmp_path, monkeypatch):
    """lag_loop and lag2 run once into results/."""
    scen = _folder(tmp_path)
    monkeypatch.chdir(scen.parent)
    other = scen.with_name("lag2.yaml")
    other.write_text(scen.read_text().replace("name: lag_loop", "name: lag2"))
    for s in (scen, other):
        assert main(["run", "-q", str(s)]) in (0, 1)
    return scen, other, scen.parent / "results"


def _refused(capsys, argv, words):
    rc = main(argv)
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert rc == 2 and len(err) == 1 and words in err[0], (rc, err)


DAMAGES = {
    "truncated json": ("json", lambda j, c: j[:100], "missing or unreadable"),
    "json list": ("json", lambda j, c: "[1, 2]", "not a results JSON"),
    "json NaN": ("json", lambda j, c: re.sub(r'"stop_time": [0-9.]+', '"stop_time": NaN', j),
                 "missing or unreadable"),
    "csv field wrong type": ("json", lambda j, c: j.replace('"csv": {', '"csv": 5, "x": {'),
                             "csv field"),
    "rows wrong type": ("json", lambda j, c: j.replace('"rows": ', '"rows": "many", "r": '),
                        "csv field"),
    "csv NUL-filled": ("csv", lambda j, c: "".join("\0" if ch != "\n" else ch for ch in c),
                       "not a complete results CSV"),
    "csv truncated": ("csv", lambda j, c: c[: len(c) // 2], "rerun the scenario"),
    "csv zeroed": ("csv", lambda j, c: "\n".join([c.splitlines()[0]] + [
        ",".join("0" for _ in ln.split(",")) for ln in c.splitlines()[1:]]) + "\n",
        "its JSON recorded"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_plot_and_compare_refuse_damaged_results(damage, two_runs, capsys):
    scen, other, res = two_runs
    which, fn, words = DAMAGES[damage]
    j, c = res / "lag_loop" / "lag_loop.json", res / "lag_loop" / "lag_loop.csv"
    target = j if which == "json" else c
    target.write_text(fn(j.read_text(), c.read_text()))
    _refused(capsys, ["plot", str(scen)], words)
    _refused(capsys, ["compare", str(scen), str(other)], words)


def test_compare_arguments(two_runs, capsys, tmp_path):
    scen, other, res = two_runs
    _refused(capsys, ["compare", str(scen), str(other), "-o", "x.txt"], "ending in .png")
    assert not os.path.exists("x.txt")
    (tmp_path / "d.png").mkdir()
    _refused(capsys, ["compare", str(scen), str(other), "-o", str(tmp_path / "d.png")],
             "is a folder")
    _refused(capsys, ["compare", *[str(scen)] * 50], "at most 12")
    _refused(capsys, ["compare", str(scen), str(other), "--unit", "furlong"], "unknown unit")
    _refused(capsys, ["compare", str(scen), str(other), "--unit", "N"], "does not convert")
    assert main(["compare", str(scen), str(other), "--unit", "deg", "-o", "c.png"]) == 0
    for png in ("c.png", res / "lag_loop" / "lag_loop.png"):
        assert stat.S_IMODE(os.stat(png).st_mode) == 0o666 & ~_umask()


def _umask():
    u = os.umask(0)
    os.umask(u)
    return u


def test_export_ssp_out_naming_a_file(two_runs, capsys):
    scen, _, _ = two_runs
    _refused(capsys, ["export-ssp", str(scen), "--out", str(scen)], "is a file")


def test_regress_refuses_damaged_references_and_tolerances(two_runs, monkeypatch, capsys):
    from cosim.regress import run as regress
    scen, _, _ = two_runs
    refs = scen.parent / "reference"
    refs.mkdir()
    monkeypatch.setattr(regress, "SCENARIOS", scen.parent)
    monkeypatch.setattr(regress, "REFERENCES", refs)
    monkeypatch.setattr(regress, "TOLERANCES", refs / "tolerances.yaml")
    assert regress.main(["bless", "--", "lag_loop"]) == 0
    capsys.readouterr()
    ref = refs / "lag_loop.csv"
    good = ref.read_text()
    head = "".join(ln + "\n" for ln in good.splitlines() if ln.startswith("#"))
    cases = {"garbage": "\x89PNG\0\0 not text", "header only": head + "time,plant.x[1]\n",
             "folder": None}
    for what, text in cases.items():
        ref.unlink() if ref.is_file() else ref.rmdir()
        ref.mkdir() if text is None else ref.write_text(text)
        rc = regress.main(["check", "--", "lag_loop"])
        err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
        assert rc == 2 and len(err) == 1 and "re-bless it" in err[0], (what, rc, err)
    ref.rmdir()
    ref.write_text(good)
    for tol, words in (("- 1\n- 2\n", "expected a mapping"),
                       ("default: {rtol: tight}\n", "rtol must be a number"),
                       ("default: strict\n", "must be a mapping"),
                       ("scenarios: {lag_loop: {signals: {plant.x: {atol: -1}}}}\n", "atol")):
        (refs / "tolerances.yaml").write_text(tol)
        rc = regress.main(["check", "--", "lag_loop"])
        err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
        assert rc == 2 and len(err) == 1 and words in err[0], (tol, rc, err)
    (refs / "tolerances.yaml").write_text("default: {rtol: 1.0e-6}\n")
    assert regress.main(["check", "--", "lag_loop"]) == 0
