"""cosim.content_key: the one key of cached runs, margins and sweep points. A key changes
with anything its result depends on (the scenario's bytes, a table's rows, an FMU's bytes,
the code) and with nothing else; parts never run into each other; the three kinds of result
never share a key; and the three caches compute their keys through this one function."""
from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim import codehash, content_key as ck
from cosim.batch import cache as sweep_cache
from cosim.margin import FORMAT, margin_key
from tests.master_models import build as build_test_fmu

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """
name: keyed
stop_time: 1
step: 0.01
components:
  plant: {fmu: lag.fmu}
  ctrl: {fmu: gain.fmu, interface: co-simulation}
signals:
  ref: {table: {file: data/ref.csv}, unit: rad}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"]
record: [plant.x]
"""


@pytest.fixture
def scenario(tmp_path):
    for name in ("lag", "gain"):
        shutil.copy(build_test_fmu(name), tmp_path / f"{name}.fmu")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "ref.csv").write_text("t,r\n0,0\n1,1\n")
    (tmp_path / "data" / "unread.csv").write_text("t,r\n0,5\n1,5\n")
    f = tmp_path / "keyed.yaml"
    f.write_text(SCENARIO)
    return f


def _keys(f):
    return ck.run_key(f), margin_key(f)


def test_a_key_is_the_same_for_the_same_content_in_another_process(scenario):
    code = f"from cosim.content_key import run_key; print(run_key({str(scenario)!r}))"
    other = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.strip()
    assert other == ck.run_key(scenario)
    assert len(other) == 64 and int(other, 16) >= 0


def test_run_and_margin_keys_follow_what_the_run_reads(scenario):
    d = scenario.parent
    base = _keys(scenario)
    assert base[0] != base[1]               # a margin never passes for a run's results
    assert ck.margin_key(scenario, FORMAT) == base[1] != ck.margin_key(scenario, FORMAT + "x")
    (d / "data" / "unread.csv").write_text("t,r\n0,6\n1,6\n")
    assert _keys(scenario) == base           # a file the scenario does not read
    (d / "data" / "ref.csv").write_text("t,r\n0,0\n1,2\n")
    changed = _keys(scenario)
    assert changed[0] != base[0] and changed[1] != base[1]
    (d / "data" / "ref.csv").write_text("t,r\n0,0\n1,1\n")
    assert _keys(scenario) == base           # back to the same rows: the same key
    fmu = d / "gain.fmu"
    data = fmu.read_bytes()
    fmu.write_bytes(data + b"\0")           # one byte more (the zip still reads)
    assert ck.run_key(scenario) != base[0]
    fmu.write_bytes(data)
    scenario.write_text(SCENARIO.replace("stop_time: 1", "stop_time: 1.0"))
    assert ck.run_key(scenario) != base[0]


def test_every_key_follows_the_code(scenario, monkeypatch):
    before = (*_keys(scenario), sweep_cache.point_key("text", [], [], [1.0]))
    monkeypatch.setattr(codehash, "code_hash", lambda: "another version of the code")
    after = (*_keys(scenario), sweep_cache.point_key("text", [], [], [1.0]))
    assert all(a != b for a, b in zip(before, after))


def test_parts_never_run_into_each_other():
    k = ck.content_key
    assert k("kind", "ab", "c") != k("kind", "a", "bc")
    assert k("kind", ["a", "b"]) != k("kind", "a", "b")
    assert k("kind", b"x") != k("kind", "x")
    assert k("kind", 0.1 + 0.2) != k("kind", 0.3)         # floats by their bits
    assert k("kind", 1) != k("kind", 1.0) and k("kind", None) != k("kind", "None")
    assert k("kind", {"a": 1, "b": 2}) == k("kind", {"b": 2, "a": 1})
    assert k("run", "x") != k("margin", "x")
    point = sweep_cache.point_key
    assert point("t", [], [], [1.0]) != point("t", [], [], [1.0 + 2 ** -52])


def _calls(path: Path, name: str) -> list[int]:
    return [n.lineno for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def test_the_three_caches_key_through_the_one_function():
    pkg = ROOT / "cosim"
    # the code hash enters a key in one place only
    assert [p.relative_to(pkg).as_posix() for p in sorted(pkg.rglob("*.py"))
            if _calls(p, "code_hash")] == ["content_key.py"]
    assert _calls(pkg / "batch" / "cache.py", "content_key")            # sweep points
    assert _calls(pkg / "margin.py", "margin_key")                      # margins
    assert _calls(pkg / "report" / "cache.py", "run_key")               # runs
    assert "hashlib" not in (pkg / "report" / "cache.py").read_text()
