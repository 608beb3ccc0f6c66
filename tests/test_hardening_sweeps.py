"""Sweeps tried as a careless user and a hostile machine would (issue 20): names that collide
with runs, damaged caches, lost workers, kills and exhausted resources. Every refusal is one
line with exit 2, every failure exit 1 saying what was kept; never a traceback.

The loop is tests/test_batch_sweep.py's first-order lag under a static gain.
"""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_batch_sweep import _folder

ROOT = Path(__file__).resolve().parents[1]


def _cosim(args, cwd, timeout=120, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT), **kw.pop("env", {})}
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, **kw)


def _one_line(p, rc=2):
    errs = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == rc, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout
    assert len(errs) == 1, errs
    return errs[0]


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_sweep_and_a_run_never_share_a_folder(tmp_path):
    scen = _folder(tmp_path)
    host = scen.parent
    assert _cosim(["run", "-q", str(scen)], host).returncode == 0
    run_csv = (host / "results" / "lag_loop" / "lag_loop.csv").read_bytes()
    # a sweep named like the run would have replaced the run's CSV
    p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--serial", "--name", "lag_loop"],
               host)
    assert "holds the results of the run 'lag_loop'" in _one_line(p)
    assert (host / "results" / "lag_loop" / "lag_loop.csv").read_bytes() == run_csv
    # and a run named like a sweep would have replaced the sweep's table
    p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--serial", "--name", "other"],
               host)
    assert p.returncode == 0, p.stderr
    table = (host / "results" / "other" / "other.csv").read_bytes()
    other = scen.with_name("other.yaml")
    other.write_text(scen.read_text().replace("name: lag_loop", "name: other"))
    p = _cosim(["run", "-q", str(other)], host)
    assert "holds the results of the sweep 'other'" in p.stderr and p.returncode == 2
    assert (host / "results" / "other" / "other.csv").read_bytes() == table
