"""Sweeps (cosim.batch): values reach the FMUs, bad points become rows, results do not depend
on where or in what order the points ran, and an interrupted sweep resumes.

The loop is tests/master_models' first-order lag under a static gain: x' = (-x + k u)/tau,
u = -K x + r, so x(t) = x_inf + (x0 - x_inf) exp(-(1 + kK) t / tau), x_inf = k r / (1 + kK),
which the tests hold the table's numbers to.
"""
from __future__ import annotations

import csv
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.batch import spec, sweep
from tests.master_models import build

ROOT = Path(__file__).resolve().parents[1]
TAU, K_PLANT = 0.5, 2.0

LAG = """name: lag_loop
stop_time: {stop}
step: 0.01
components:
  plant: {{fmu: fmus/lag.fmu, interface: model-exchange}}
  ctrl: {{fmu: fmus/gain.fmu, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}}
signals:
  r: {{step: {{at: 0.5, before: 0, after: 0.0}}, unit: rad}}
connections:
  - plant.x -> ctrl.x
  - r -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x]
expect:
  - {{metric: final_value, signal: "plant.x[1]", below: 0.5, claim: "decays below 0.5"}}
"""


def _folder(tmp_path, stop=1.0, name="lag_loop"):
    """A scenario folder holding its FMUs (relative paths: only this folder can read them)."""
    d = tmp_path / "host"
    (d / "fmus").mkdir(parents=True, exist_ok=True)
    for n in ("lag", "gain"):
        shutil.copy(build(n), d / "fmus" / f"{n}.fmu")
    p = d / f"{name}.yaml"
    p.write_text(LAG.format(stop=stop).replace("name: lag_loop", f"name: {name}"))
    return p


def _x_final(x0, K, r_after, t=1.0):
    a = 1.0 + K_PLANT * K
    x_inf = K_PLANT * r_after / a
    x_half = x0 * math.exp(-a * 0.5 / TAU)           # r = 0 until 0.5 s
    return x_inf + (x_half - x_inf) * math.exp(-a * (t - 0.5) / TAU)


def test_points_reach_start_values_parameters_and_signal_settings(tmp_path, monkeypatch):
    p = _folder(tmp_path)
    monkeypatch.chdir(p.parent)
    sw = spec.from_args(str(p), ["plant.y=1,2", "ctrl.K[1,1]=0.5:1.5:3", "r.after=0,0.4"])
    out = sweep.run(sw, tmp_path / "res", serial=True, progress=False, log=lambda m: None)
    assert out.points == 12 and out.reused == 0
    rows = out.rows
    assert [r["point"] for r in rows] == list(range(12))
    # first axis slowest, last fastest
    assert [(r["plant.y"], r["ctrl.K[1,1]"], r["r.after"]) for r in rows[:3]] == \
        [(1.0, 0.5, 0.0), (1.0, 0.5, 0.4), (1.0, 1.0, 0.0)]
    for r in rows:
        want = _x_final(r["plant.y"], r["ctrl.K[1,1]"], r["r.after"])
        assert r["status"] == "ok"
        assert r["plant.x[1] final"] == pytest.approx(want, rel=1e-6, abs=1e-9)
        assert r["final_value(plant.x[1]) below 0.5 holds"] == (want < 0.5)
    text = out.csv.read_text().splitlines()
    assert text[0].startswith('point,scenario,plant.y,"ctrl.K[1,1]",r.after,status,')
    assert len(text) == 13
    import pyarrow.parquet as pq
    t = pq.read_table(out.parquet)
    assert t.num_rows == 12
    assert t.column("plant.x[1] final").to_pylist() == [r["plant.x[1] final"] for r in rows]
    assert out.pictures == []            # three axes: no picture


def test_monte_carlo_is_seeded_and_units_convert(tmp_path, monkeypatch):
    p = _folder(tmp_path)
    monkeypatch.chdir(p.parent)
    a = spec.from_args(str(p), ["plant.y=normal(1.0,0.1)"], samples=4, seed=7)
    b = spec.from_args(str(p), ["plant.y=normal(1.0,0.1)"], samples=4, seed=7)
    from cosim.batch import axes
    pa = axes.points([x for x, _ in a.axes], a.samples, a.seed)
    assert pa == axes.points([x for x, _ in b.axes], b.samples, b.seed)
    import numpy as np
    assert [q["plant.y"] for q in pa] == list(np.random.default_rng(7).normal(1.0, 0.1, 4))
    deg = spec.from_args(str(p), ["plant.y=0:90:2 deg"])
    out = sweep.run(deg, tmp_path / "res", serial=True, progress=False, log=lambda m: None)
    assert out.rows[1]["plant.y [deg]"] == 90.0
    assert out.rows[1]["plant.x[1] final"] == pytest.approx(_x_final(math.pi / 2, 1.5, 0.0), rel=1e-6)
    # a 1-D sweep draws line plots, the same bytes every time (no date or version inside)
    png = out.pictures[0].read_bytes()
    assert png[:4] == b"\x89PNG" and b"Software" not in png
    from cosim.batch import plots
    assert plots.draw(deg, out.rows, tmp_path)[0].read_bytes() == png


def _lines(path):
    return Path(path).read_bytes()


def test_diverging_point_and_fmu_error_become_rows(tmp_path, monkeypatch, fmu):
    p = _folder(tmp_path)
    monkeypatch.chdir(p.parent)
    # K = -10: closed-loop pole at +38/s, the state passes 1e8 within the run
    out = sweep.run(spec.from_args(str(p), ["ctrl.K[1,1]=1.5,-10"]), tmp_path / "res",
                    serial=True, progress=False, log=lambda m: None)
    ok, bad = out.rows
    assert ok["status"] == "ok" and not ok["diverged"]
    assert bad["status"] == "diverged" and bad["diverged"] and 0 < bad["diverged_at"] < 1.0
    assert bad["failure"] and not bad["passed"]
    # the singular pendulum's inertia vanishes at q = 0: started there, the FMU's derivatives
    # call returns fmi2Error
    d = tmp_path / "sing"
    d.mkdir()
    shutil.copy(fmu("singular_pendulum"), d / "sp.fmu")
    (d / "sp.yaml").write_text("""name: sp
stop_time: 2.0
step: 0.01
components:
  m: {fmu: sp.fmu, interface: model-exchange}
record: [m.x]
""")
    out = sweep.run(spec.from_args(str(d / "sp.yaml"), ["m.m=1e9", "m.q=0,0.3"]),
                    tmp_path / "res", serial=True, progress=False, log=lambda m: None)
    err, fine = out.rows
    assert err["status"] == "error" and "singular" in err["failure"], err["failure"]
    assert fine["status"] == "ok" and fine["failure"] == ""
    assert fine["m.x[1] final"] == pytest.approx(0.3 - 1.0 / (2 * 1e9 * 0.09) * 4.0, rel=1e-6)


def _cli(args, cwd, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "cosim", "sweep", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120, **kw)


@pytest.mark.parametrize("args, message", [
    (["--vary", "plant.y=1:2"], "--vary plant.y=1:2: plant.y: value '1:2' is not a number"),
    (["--vary", "plant.y=1:2:0"], "whole number of points n >= 1"),
    (["--vary", "plant.yy=1,2"], "no variable 'yy' (did you mean 'y'?)"),
    (["--vary", "nope.y=1,2"], "no component or signal 'nope'"),
    (["--vary", "r.high=1,2"], "a step signal has no setting 'high'"),
    (["--vary", "plant.y=normal(1,0.1)"], "give the number of draws"),
    (["--vary", "plant.y=1,2 furlong"], "unknown unit 'furlong'"),
])
def test_bad_sweeps_exit_2_with_one_line(tmp_path, args, message):
    p = _folder(tmp_path)
    r = _cli([str(p), *args, "--serial", "-q"], cwd=p.parent)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_bad_sweep_file_names_file_and_line(tmp_path):
    p = _folder(tmp_path)
    f = p.parent / "bad.yaml"
    f.write_text(f"sweep:\n  name: bad\n  scenario: {p}\n  vary:\n    plant.y: 1,2\n"
                 "    ctrl.K[1,1]: 1:2:x\n")
    r = _cli([str(f), "--serial", "-q"], cwd=p.parent)
    assert r.returncode == 2
    assert r.stderr.strip() == f"{f}:6: ctrl.K[1,1]: n 'x' is not a number"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path):
    p = _folder(tmp_path, stop=4.0)
    host = p.parent
    args = [str(p), "--vary", "plant.y=0.5:2:12", "--vary", "ctrl.K[1,1]=0.2:1.8:10",
            "-q", "--out", "res"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", *args, "--workers", "1"],
                            cwd=host, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    points = host / "res" / "sweeps" / "sweep_lag_loop" / "points"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 90 and len(list(points.glob("*.json"))) < 5:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = len(list(points.glob("*.json")))
    assert 5 <= kept < 120
    part = _rows(host / "res" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")
    assert len(part) - 1 == kept and "run the same command again to resume" in err
    r = _cli([*args, "--serial"], cwd=host)
    assert r.returncode == 0, r.stderr
    assert f"120 points: {kept} reused, {120 - kept} run" in r.stdout
    resumed = (host / "res" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv").read_bytes()
    fresh = _cli([*args, "--serial", "--out", "fresh"], cwd=host)
    assert fresh.returncode == 0, fresh.stderr
    assert "120 points: 0 reused, 120 run" in fresh.stdout
    assert resumed == (host / "fresh" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv").read_bytes()
    # the partial table was the resumed one's first rows, not a different computation
    assert part == _rows(host / "res" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")[:1] + \
        [row for row in _rows(host / "res" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")[1:]
         if row in part[1:]]


def _start(cmd, cwd, env):
    return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def test_real_scheduler_and_workers_without_the_files_give_the_serial_table(tmp_path):
    p = _folder(tmp_path)
    host = p.parent
    dask = str(Path(sys.executable).with_name("dask"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    sched_file = tmp_path / "scheduler.json"
    procs = [_start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--scheduler-file", str(sched_file), "--no-dashboard"], tmp_path, env)]
    try:
        for i in (1, 2):
            wd = tmp_path / f"worker{i}"
            wd.mkdir()
            wenv = dict(env, COSIM_FMU_CACHE=str(wd / "fmu-cache"))
            t0 = time.monotonic()
            while not sched_file.exists() and time.monotonic() - t0 < 60:
                time.sleep(0.05)
            procs.append(_start([dask, "worker", "--scheduler-file", str(sched_file),
                                 "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                                 "--local-directory", str(wd)], wd, wenv))
        import json
        from distributed import Client
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        args = [str(p), "--vary", "plant.y=0.5,1,2", "--vary", "ctrl.K[1,1]=0.2:1.8:5",
                "--vary", "r.after=0,0.3", "-q"]
        rd = _cli([*args, "--scheduler", address, "--out", "dist"], cwd=host)
        assert rd.returncode == 0, rd.stderr
        assert f"on the cluster at {address}" in rd.stderr
        rs = _cli([*args, "--serial", "--out", "serial"], cwd=host)
        assert rs.returncode == 0, rs.stderr
        name = "sweep_lag_loop"
        dist = (host / "dist" / "sweeps" / name / f"{name}.csv").read_bytes()
        assert dist == (host / "serial" / "sweeps" / name / f"{name}.csv").read_bytes()
        assert len(dist.splitlines()) == 31
        assert (host / "dist" / "sweeps" / name / f"{name}.parquet").read_bytes() == \
            (host / "serial" / "sweeps" / name / f"{name}.parquet").read_bytes()
        # both workers received the FMUs as bytes, keyed by content hash
        import hashlib
        shas = {hashlib.sha256((host / "fmus" / f"{n}.fmu").read_bytes()).hexdigest()
                for n in ("lag", "gain")}
        caches = [{f.stem for f in (tmp_path / f"worker{i}" / "fmu-cache").glob("*.fmu")}
                  for i in (1, 2)]
        assert all(c in (set(), shas) for c in caches) and shas in caches
    finally:
        for pr in reversed(procs):
            pr.terminate()
        for pr in procs:
            try:
                pr.wait(timeout=20)
            except subprocess.TimeoutExpired:
                pr.kill()


def test_sweep_file_names_its_expectation_columns(tmp_path, monkeypatch):
    p = _folder(tmp_path)
    monkeypatch.chdir(p.parent)
    f = p.parent / "named.yaml"
    f.write_text(f"""sweep:
  name: named
  scenario: {p}
  vary:
    ctrl.K[1,1]: 0.5,1.5
  expect:
    - {{name: small at 1 s, metric: final_value, signal: "plant.x[1]", below: 0.05,
       claim: "decays below 0.05 within 1 s"}}
""")
    out = sweep.run(spec.from_file(f), tmp_path / "res", serial=True, progress=False,
                    log=lambda m: None)
    slow, fast = out.rows
    # x(1) = exp(-(1 + 2K)/0.5): K = 0.5 -> 0.018, K = 1.5 -> 0.0003 (both below 0.05)
    assert slow["small at 1 s"] == pytest.approx(math.exp(-4.0), rel=1e-6)
    assert fast["small at 1 s"] == pytest.approx(math.exp(-8.0), rel=1e-5)
    assert slow["small at 1 s holds"] and fast["small at 1 s holds"]


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "scenarios" / "sweeps").glob("*.yaml")))
def test_committed_sweeps_are_valid(name, monkeypatch, fmu):
    monkeypatch.chdir(ROOT)
    sw = spec.from_file(ROOT / "scenarios" / "sweeps" / f"{name}.yaml")
    for path, _ in sw.scenarios:
        for c in ("dip_payload", "dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_tuned"):
            fmu(c)
    jobs, blobs = sweep.plan_jobs(sw)
    n = math.prod(len(a.values) for a, _ in sw.axes)
    assert len(jobs) == len(sw.scenarios) * n
    assert all(sha in blobs for j in jobs for _, sha in j.fmus)
    # a parameter goes under parameters:, a state under start:
    where = {"plant.m3": "parameters", "plant.theta": "start", "plant.phi": "start"}
    for a, (axis, _) in zip(jobs[0].assignments, sw.axes):
        assert a.section == where[axis.target]
