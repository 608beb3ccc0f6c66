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


def _tree(d: Path) -> dict:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file()}


def test_a_sweep_and_a_run_of_one_name_coexist(tmp_path):
    """Sweeps write results/sweeps/<name>/, runs results/<name>/: a sweep named like a run
    (it used to replace the run's CSV) and a run after it leave each other's files intact."""
    scen = _folder(tmp_path)
    host, res = scen.parent, scen.parent / "results"
    assert _cosim(["run", "-q", str(scen)], host).returncode == 0
    run_files = _tree(res / "lag_loop")
    assert set(run_files) == {"lag_loop.csv", "lag_loop.json", "lag_loop.png", "lag_loop.key"}
    p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--serial", "-q", "--name",
                "lag_loop"], host)
    assert p.returncode == 0, p.stderr
    assert _tree(res / "lag_loop") == run_files                 # the run untouched
    sweep_files = _tree(res / "sweeps" / "lag_loop")
    assert [r["plant.y"] for r in _rows(res / "sweeps" / "lag_loop" / "lag_loop.csv")] == \
        ["1.0", "2.0"]
    assert len([f for f in sweep_files if f.startswith("points/")]) == 2
    # a run of the name again: it replaces its own files only, the sweep's stay as they were
    scen.write_text(scen.read_text().replace("stop_time: 1.0", "stop_time: 0.8"))
    assert _cosim(["run", "-q", str(scen)], host).returncode == 0
    assert _tree(res / "lag_loop")["lag_loop.csv"] != run_files["lag_loop.csv"]
    assert _tree(res / "sweeps" / "lag_loop") == sweep_files
    # and the sweep again reuses its points, the run's folder still untouched
    after = _tree(res / "lag_loop")
    p = _cosim(["sweep", str(scen.with_name("lag_loop.yaml")), "--vary", "plant.y=1,2",
                "--serial", "-q", "--name", "lag_loop"], host)
    assert p.returncode == 0 and _tree(res / "lag_loop") == after


def test_a_sweep_in_the_old_layout_is_resumed_and_never_replaced_by_a_run(tmp_path):
    """Before sweeps had results/sweeps/, a sweep wrote results/<name>/ (points/, .parquet):
    a sweep of that name reuses its points (copied, the old folder left as it was) and a
    run of that name refuses in one line instead of replacing its table."""
    scen = _folder(tmp_path)
    host, res = scen.parent, scen.parent / "results"
    vary = ["--vary", "plant.y=1,2,3", "--serial", "-q"]
    assert _cosim(["sweep", str(scen), *vary, "--name", "lag_loop"], host).returncode == 0
    (res / "sweeps" / "lag_loop").rename(res / "lag_loop")      # the old layout
    import shutil
    shutil.rmtree(res / "sweeps")                               # (its lock file)
    old = _tree(res / "lag_loop")
    p = _cosim(["sweep", str(scen), *vary, "--name", "lag_loop"], host)
    assert p.returncode == 0, p.stderr
    assert f"lag_loop: 3 point(s) reused from {res / 'lag_loop' / 'points'}" in p.stderr
    assert "3 reused, 0 run" in p.stdout
    assert _tree(res / "sweeps" / "lag_loop") == old            # the same table, rebuilt
    assert _tree(res / "lag_loop") == old
    r = _cosim(["run", "-q", str(scen)], host)
    assert f"{res / 'lag_loop'}: holds the sweep 'lag_loop' as written before sweeps moved" \
        in _one_line(r) and _tree(res / "lag_loop") == old


def test_a_scenario_may_not_be_named_sweeps(tmp_path):
    scen = _folder(tmp_path)
    bad = scen.with_name("sweeps.yaml")
    bad.write_text(scen.read_text().replace("name: lag_loop", "name: sweeps"))
    p = _cosim(["run", "-q", str(bad)], scen.parent)
    assert "'sweeps' is not a scenario name (results/sweeps/ holds the sweeps' folders)" \
        in _one_line(p)
    assert not (scen.parent / "results" / "sweeps").exists()


def _slow_folder(tmp_path, stop=30.0):
    """The lag loop over `stop` seconds at 1 ms steps: some tens of ms a point."""
    scen = _folder(tmp_path, stop=stop)
    scen.write_text(scen.read_text().replace("step: 0.01", "step: 0.001"))
    return scen


def _popen(args, cwd):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(p, text, timeout=60):
    """Read p's stderr until a line holds `text`; returns what was read."""
    import time
    seen, t0 = "", time.monotonic()
    while time.monotonic() - t0 < timeout:
        line = p.stderr.readline()
        if not line:
            break
        seen += line
        if text in line:
            return seen
    raise AssertionError(f"never saw {text!r}: {seen}")


def test_two_sweeps_of_one_folder_do_not_mix(tmp_path):
    # 2000 points (seconds in all, serially): the first sweep is still writing when the
    # second one starts, whatever the machine's speed (a point costs a few ms)
    scen = _slow_folder(tmp_path, stop=5.0)
    host = scen.parent
    axes = ["--vary", "plant.y=0:1:40", "--vary", "ctrl.K[1,1]=1:2:50"]
    a = _popen(["sweep", str(scen), *axes, "--serial", "-q"], host)
    _wait_for(a, "to run on")
    b = _cosim(["sweep", str(scen), *axes, "--serial", "-q"], host)
    assert "another sweep of 'sweep_lag_loop' is writing it" in _one_line(b)
    a.communicate(timeout=300)
    assert a.returncode == 0
    assert len(_rows(host / "results" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")) == 2000


def test_lock_path_that_is_a_folder(tmp_path):
    scen = _folder(tmp_path)
    (scen.parent / "results" / "sweeps" / ".sweep_lag_loop.lock").mkdir(parents=True)
    p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--serial"], scen.parent)
    assert "cannot use it as the lock" in _one_line(p)


def test_ctrl_c_while_planning_stops_at_once(tmp_path):
    import signal
    import time
    scen = _folder(tmp_path)
    p = _popen(["sweep", str(scen), "--vary", "plant.y=0:1:1000", "--vary",
                "ctrl.K[1,1]=0:1:300", "--serial", "-q"], scen.parent)
    _wait_for(p, "rows to plan")            # 300 000 rows: seconds of planning
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    assert time.monotonic() - t0 < 10 and "Traceback" not in err


def test_sigterm_stops_a_local_cluster_sweep_and_keeps_its_points(tmp_path):
    import signal
    import time
    scen = _slow_folder(tmp_path, stop=20.0)
    host = scen.parent
    args = ["sweep", str(scen), "--vary", "plant.y=0:1:200", "--workers", "2", "-q"]
    p = _popen(args, host)
    _wait_for(p, "to run on", timeout=90)
    points = host / "results" / "sweeps" / "sweep_lag_loop" / "points"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and len(list(points.glob("*.json"))) < 2:
        time.sleep(0.01)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signal.SIGTERM, err
    assert "interrupted (SIGTERM)" in err and "points kept" in err and "Traceback" not in err
    kept = len(list(points.glob("*.json")))
    assert 0 < kept < 200
    rows = _rows(host / "results" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")
    assert len(rows) == kept and all(r["status"] == "ok" for r in rows)


def test_workers_are_capped_by_cores_and_memory():
    from cosim.batch import cluster
    said = []
    n = cluster.local_workers(1000, said.append)
    assert 1 <= n <= cluster.cores()
    mem = cluster.available_memory()
    if mem:
        assert n <= max(1, mem // cluster.WORKER_BYTES)
    assert said and "--workers 1000: using" in said[0]
    assert cluster.local_workers(1, said.append) == 1


def test_a_plan_larger_than_memory_is_refused_before_it_is_built(tmp_path, monkeypatch):
    from cosim.batch import cluster, spec, sweep
    scen = _folder(tmp_path)
    monkeypatch.chdir(scen.parent)
    monkeypatch.setattr(cluster, "available_memory", lambda: 50e6)      # 50 MB free
    sw = spec.from_args(str(scen), ["plant.y=0:1:1000", "ctrl.K[1,1]=0:1:100"])
    built = []
    monkeypatch.setattr(sweep, "plan_jobs", lambda *a: built.append(1))
    with pytest.raises(cluster.ClusterError, match="GB to plan"):
        sweep.run(sw, tmp_path / "res", serial=True, progress=False, log=lambda m: None)
    assert not built


def _damage(points: Path):
    """Each cached point file damaged in its own way; returns how many."""
    files = sorted(points.glob("*.json"))
    assert len(files) >= 10
    docs = [json.loads(f.read_text()) for f in files]
    first_x = next(k for k in docs[0]["row"] if k.endswith(" final"))

    def edit(i, fn):
        d = json.loads(files[i].read_text())
        fn(d["row"])
        files[i].write_text(json.dumps(d))

    files[0].write_text(files[0].read_text()[:40])                          # truncated
    edit(1, lambda r: r.update({first_x: {"f": (0.123).hex()}}))            # a wrong value
    files[2].write_text(files[3].read_text())                               # another point's
    edit(4, lambda r: r.update({"status": "diverged"}))                     # a flipped status
    edit(5, lambda r: r.update({first_x: float("nan")}))                    # a NaN token
    files[6].write_text("[1, 2]")                                           # a list
    files[7].write_text("3")                                                # a number
    files[8].write_text("")                                                 # empty
    files[9].unlink()
    files[9].mkdir()                                                        # a folder
    return 9


def test_damaged_cache_files_are_run_again_with_a_warning(tmp_path):
    scen = _folder(tmp_path)
    host = scen.parent
    args = ["sweep", str(scen), "--vary", "plant.y=0:1:12", "--serial", "-q"]
    assert _cosim(args, host).returncode == 0
    table = host / "results" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv"
    want = table.read_bytes()
    n = _damage(host / "results" / "sweeps" / "sweep_lag_loop" / "points")
    p = _cosim(args, host)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert f"warning: {n} cached point file(s)" in p.stderr
    assert f"{12 - n} reused, {n} run" in p.stdout
    assert table.read_bytes() == want           # the same table as the first, clean run
    p = _cosim(args, host)                      # and now every point is sound again
    assert "12 reused, 0 run" in p.stdout and "warning" not in p.stderr


def test_a_changed_table_file_is_not_served_from_the_cache(tmp_path):
    scen = _folder(tmp_path)
    host = scen.parent
    (host / "ref.csv").write_text("t,r\n0,0\n1,0\n")
    scen.write_text(scen.read_text().replace(
        "r: {step: {at: 0.5, before: 0, after: 0.0}, unit: rad}",
        "r: {table: {file: ref.csv}, unit: rad}"))
    args = ["sweep", str(scen), "--vary", "plant.y=1,2", "--serial", "-q"]
    assert _cosim(args, host).returncode == 0
    table = host / "results" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv"
    before = {r["plant.y"]: float(r["plant.x[1] final"]) for r in _rows(table)}
    (host / "ref.csv").write_text("t,r\n0,1\n1,1\n")          # r = 1 instead of 0
    p = _cosim(args, host)
    assert "0 reused, 2 run" in p.stdout, p.stdout + p.stderr
    after = {r["plant.y"]: float(r["plant.x[1] final"]) for r in _rows(table)}
    # x' = (-x + 2 u)/0.5, u = -1.5 x + r (tests/master_models): rate 8 /s, x_inf = r / 2
    import math
    for y in before:
        assert before[y] == pytest.approx(float(y) * math.exp(-8.0), rel=1e-6)
        assert after[y] == pytest.approx(0.5 + (float(y) - 0.5) * math.exp(-8.0), rel=1e-6)


def test_a_table_file_travels_with_the_points_to_a_worker_that_cannot_see_it(tmp_path,
                                                                           monkeypatch):
    """On a cluster the scenario's table file was not sent: every point was 'invalid' on a
    worker of another machine. Here a worker whose files are elsewhere (the scenario's folder
    gone, a fresh worker cache) runs the points from the jobs' bytes alone."""
    import dataclasses
    import math
    import shutil
    from cosim.batch import spec, sweep, worker
    scen = _folder(tmp_path)
    host = scen.parent
    (host / "ref.csv").write_text("t,r\n0,1\n1,1\n")
    scen.write_text(scen.read_text().replace(
        "r: {step: {at: 0.5, before: 0, after: 0.0}, unit: rad}",
        "r: {table: {file: ref.csv}, unit: rad}"))
    monkeypatch.chdir(host)
    jobs, blobs = sweep.plan_jobs(spec.from_args(str(scen), ["plant.y=1,2"]))
    jobs = [dataclasses.replace(j, file=str(tmp_path / "elsewhere" / scen.name)) for j in jobs]
    shutil.rmtree(host)                                  # nothing of the host is readable
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "worker-cache"))
    monkeypatch.setattr(worker, "_verified", set())
    rows = worker.run_jobs(jobs, blobs)
    assert [r["status"] for r in rows] == ["ok", "ok"], [r.get("failure") for r in rows]
    for r in rows:       # r = 1 from the table: x_inf = 1/2 (see the test above)
        assert r["plant.x[1] final"] == pytest.approx(0.5 + (r["plant.y"] - 0.5) * math.exp(-8.0),
                                                      rel=1e-6)


def test_a_sweep_where_every_point_fails_exits_1(tmp_path):
    scen = _folder(tmp_path)
    # tau (plant.tau) must be > 0 in the FMU: every point is invalid
    p = _cosim(["sweep", str(scen), "--vary", "plant.tau=-1,-2", "--serial", "-q"], scen.parent)
    assert p.returncode == 1 and "every point of sweep_lag_loop ended in error or invalid" \
        in p.stderr and "Traceback" not in p.stderr, p.stderr


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _readme_cluster(tmp_path, port):
    """`dask scheduler` and two `dask worker`s as the README starts them (on 127.0.0.1),
    without the cosim package on their path and outside the checkout."""
    dask = str(Path(sys.executable).with_name("dask"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "COSIM_SCHEDULER")}
    where = tmp_path / "cluster"
    where.mkdir()
    log = open(where / "log.txt", "w")
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], cwd=where, env=env, stdout=log, stderr=log)
    workers = []
    for i in (1, 2):
        wd = where / f"w{i}"
        wd.mkdir()
        # `dask worker` on a machine without cosim: this venv has it installed (editable, as
        # `make venv` does), so the worker starts with that install's finder taken away
        workers.append(subprocess.Popen(
            [sys.executable, "-c", WORKER_WITHOUT_COSIM, f"tcp://127.0.0.1:{port}",
             "--nthreads", "1", "--no-dashboard", "--no-nanny",   # a nanny's child would
             "--local-directory", str(wd)], cwd=wd,                # get the install back
            env=dict(env, COSIM_FMU_CACHE=str(wd / "fmus")), stdout=log, stderr=log))
    return sched, workers


WORKER_WITHOUT_COSIM = """import sys
sys.meta_path[:] = [f for f in sys.meta_path
                    if not getattr(f, "__module__", type(f).__module__).startswith("__editable__")
                    and not type(f).__module__.startswith("__editable__")]
for k in [k for k in sys.modules if k == "cosim" or k.startswith("cosim.")]:
    del sys.modules[k]
try:
    import cosim  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("cosim is still importable")
sys.argv[0] = "dask-worker"
from distributed.cli.dask_worker import main
main()
"""


def test_the_readme_cluster_loses_a_worker_then_its_scheduler_and_resumes(tmp_path):
    """README's cluster: the workers get the package sent; a worker killed mid-sweep has its
    points re-run on the other; the scheduler killed mid-sweep stops the sweep (exit 1, the
    finished points kept); the same command resumes; the table equals the serial one."""
    import time
    scen = _slow_folder(tmp_path, stop=40.0)
    host = scen.parent
    port = _free_port()
    sched, workers = _readme_cluster(tmp_path, port)
    points = host / "results" / "sweeps" / "sweep_lag_loop" / "points"
    vary = ["--vary", "plant.y=0:1:8", "--vary", "ctrl.K[1,1]=0.5:1.5:10", "-q"]
    try:
        p = _popen(["sweep", str(scen), *vary, "--scheduler", f"tcp://127.0.0.1:{port}"], host)
        seen = _wait_for(p, "to run on", timeout=60)
        assert "cannot import cosim: sending the package" in seen, seen

        def files():
            return len(list(points.glob("*.json")))
        t0 = time.monotonic()
        while files() < 8 and time.monotonic() - t0 < 60:
            time.sleep(0.02)
        workers[0].kill()                       # a worker lost mid-sweep
        n_kill = files()
        while files() < n_kill + 12 and time.monotonic() - t0 < 60:
            time.sleep(0.02)
        sched.kill()                            # then the scheduler
        _, err = p.communicate(timeout=60)
        assert p.returncode == 1, err
        assert "sweep stopped: lost the cluster" in err and "points kept" in err, err
        assert "Traceback" not in err
        kept = files()
        assert n_kill < kept < 80
        # nothing of the lost cluster is cached as a point's result
        rows = [json.loads(f.read_text())["row"] for f in points.glob("*.json")]
        assert all(r["status"] == "ok" for r in rows)
    finally:
        for q in [*workers, sched]:
            q.kill()
            q.wait(timeout=30)
    r = _cosim(["sweep", str(scen), *vary, "--serial"], host)
    assert r.returncode == 0 and f"80 points: {kept} reused, {80 - kept} run" in r.stdout, \
        r.stdout + r.stderr
    fresh = _cosim(["sweep", str(scen), *vary, "--serial", "--out", "fresh"], host)
    assert fresh.returncode == 0
    name = "sweep_lag_loop"
    assert (host / "results" / "sweeps" / name / f"{name}.csv").read_bytes() == \
        (host / "fresh" / "sweeps" / name / f"{name}.csv").read_bytes()


def test_a_scheduler_port_that_never_answers_times_out(tmp_path):
    import socket
    import time
    scen = _folder(tmp_path)
    with socket.socket() as s:              # accepts connections, never says a word
        s.bind(("127.0.0.1", 0))
        s.listen(8)
        port = s.getsockname()[1]
        t0 = time.monotonic()
        p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--scheduler",
                    f"tcp://127.0.0.1:{port}"], scen.parent, timeout=90)
    assert time.monotonic() - t0 < 45
    assert "cannot reach the Dask scheduler" in _one_line(p, rc=1)


def test_a_scheduler_without_workers_says_so(tmp_path):
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        import time
        time.sleep(4)
        scen = _folder(tmp_path)
        p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--scheduler",
                    f"tcp://127.0.0.1:{port}"], scen.parent, timeout=90)
        assert "has no workers" in _one_line(p, rc=1)
    finally:
        sched.kill()
        sched.wait(timeout=30)


def _on_a_terminal(args, cwd, env=None):
    """Run cosim with stderr on a pseudo-terminal; returns (exit code, what the terminal got)."""
    import pty
    import fcntl
    import struct
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))   # 120 columns
    e = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    e.pop("CI", None) if "CI" not in (env or {}) else None
    p = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd, env=e,
                         stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            b = os.read(master, 65536)
        except OSError:
            break
        if not b:
            break
        chunks.append(b)
    p.wait(timeout=120)
    os.close(master)
    return p.returncode, b"".join(chunks).decode(errors="replace")


def test_progress_with_an_estimate_on_a_terminal_only(tmp_path):
    scen = _folder(tmp_path)
    host = scen.parent
    base = ["sweep", str(scen), "--vary", "plant.y=0:1:30", "--serial"]
    rc, tty = _on_a_terminal([*base, "--out", "a"], host)
    assert rc == 0 and "30/30" in tty and "<00:" in tty      # counts and the time left
    rc, quiet = _on_a_terminal([*base, "--out", "b", "-q"], host)
    assert rc == 0 and "30/30" not in quiet
    rc, ci = _on_a_terminal([*base, "--out", "c"], host, env={"CI": "true"})
    assert rc == 0 and "30/30" not in ci
    piped = _cosim([*base, "--out", "d"], host)
    assert piped.returncode == 0 and "30/30" not in piped.stderr


def test_ga_progress_counts_its_generations(tmp_path, monkeypatch):
    from cosim.batch import cluster, optimise, sweep
    from tests.test_batch_optimise import _problem
    monkeypatch.setattr(sweep, "show_progress", lambda wanted: bool(wanted))
    bars = []
    real = optimise._bar

    def spy(total, unit, progress):
        bars.append(real(total, unit, progress))
        return bars[-1]
    monkeypatch.setattr(optimise, "_bar", spy)
    res, ev = optimise.ga(_problem(tmp_path), cluster.Serial(), seed=4, islands=2,
                          population=6, generations=5, stall_generations=None)
    assert bars[0].total == 6 and bars[0].n == 6        # the first population + 5 generations
    optimise.ga(_problem(tmp_path), cluster.Serial(), seed=4, islands=2, population=6,
                generations=2, stall_generations=None, progress=False)
    assert bars[1].disable


def test_a_port_that_answers_but_is_not_dask_is_one_line(tmp_path):
    """A web server at the scheduler's address: Dask read its bytes as a frame length and
    tried to allocate 3 EiB (a traceback)."""
    import socket
    import threading
    scen = _folder(tmp_path)
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    port = srv.getsockname()[1]

    def answer():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            try:
                c.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 10)
            except OSError:
                pass
    threading.Thread(target=answer, daemon=True).start()
    try:
        p = _cosim(["sweep", str(scen), "--vary", "plant.y=1,2", "--scheduler",
                    f"tcp://127.0.0.1:{port}"], scen.parent, timeout=90)
    finally:
        srv.close()
    assert "cannot reach the Dask scheduler" in _one_line(p, rc=1)


def test_workers_with_cosim_under_a_scheduler_without_it_run_the_sweep(tmp_path):
    """The workers have this checkout on their path, the scheduler has no cosim: Dask's
    plain pickle named the task's function by module, the scheduler could not import it
    ('Error during deserialization of the task graph', exit 1, 0 points). The task's
    function now travels by value: the sweep runs and its table equals the serial one, each
    point the lag loop's closed form."""
    import math
    import textwrap
    import time
    from tests.test_batch_sweep import _x_final
    dask = str(Path(sys.executable).with_name("dask"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "COSIM_SCHEDULER")}
    port = _free_port()
    where = tmp_path / "cluster"
    where.mkdir()
    log = open(where / "log.txt", "w")
    # a scheduler that cannot import cosim whatever the venv holds (an editable install of
    # the checkout would give it one): imports of cosim fail there as on a bare machine
    no_cosim = textwrap.dedent(f"""
        import sys

        class NoCosim:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] == "cosim":
                    raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        sys.meta_path.insert(0, NoCosim())
        from distributed.cli.dask_scheduler import main
        main(["--host", "127.0.0.1", "--port", "{port}", "--no-dashboard"])
        """)
    sched = subprocess.Popen([sys.executable, "-c", no_cosim], cwd=where, env=env, stdout=log,
                             stderr=log)
    procs = [sched]
    try:
        time.sleep(3)
        wd = where / "w1"
        wd.mkdir()
        procs.append(subprocess.Popen(
            [dask, "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1", "--no-dashboard",
             "--local-directory", str(wd)], cwd=wd, stdout=log, stderr=log,
            env=dict(env, PYTHONPATH=str(ROOT), COSIM_FMU_CACHE=str(wd / "fmus"))))
        scen = _folder(tmp_path)
        host = scen.parent
        vary = ["--vary", "plant.y=0.5,1,2", "--vary", "ctrl.K[1,1]=0.5,1.5", "-q"]
        p = _cosim(["sweep", str(scen), *vary, "--scheduler", f"tcp://127.0.0.1:{port}",
                    "--out", "dist"], host, timeout=180)
        assert p.returncode == 0, p.stderr
        assert "sending the package" not in p.stderr        # the worker had it already
        s = _cosim(["sweep", str(scen), *vary, "--serial", "--out", "serial"], host)
        assert s.returncode == 0, s.stderr
        name = "sweep_lag_loop"
        dist = host / "dist" / "sweeps" / name / f"{name}.csv"
        assert dist.read_bytes() == (host / "serial" / "sweeps" / name / f"{name}.csv").read_bytes()
        rows = _rows(dist)
        assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
        for r in rows:
            want = _x_final(float(r["plant.y"]), float(r["ctrl.K[1,1]"]), 0.0)
            assert math.isclose(float(r["plant.x[1] final"]), want, rel_tol=1e-6), r
    finally:
        for q in reversed(procs):
            q.kill()
            q.wait(timeout=30)


def test_a_scheduler_that_cannot_read_the_tasks_is_said_in_one_line():
    from cosim.batch.cluster import ClusterLost, SchedulerCannotRead
    e = SchedulerCannotRead("the cluster at tcp://h:8786")
    assert isinstance(e, ClusterLost)               # the sweep keeps its finished points
    assert "scheduler of the cluster at tcp://h:8786 cannot read the sweep's tasks" in str(e)
    assert "it needs no cosim" in str(e)


@pytest.mark.parametrize("bad", [
    ["--vary", "plant.nothing=1,2"],          # found when the plan is made (after the lock)
    ["--vary", "plant.y=1:2:x"],
    ["--vary", "wheel=1"],
    ["--vary", "plant.y=1,2", "--name", "bad/name"],
])
def test_a_sweep_refused_for_a_bad_argument_leaves_no_out_folder(tmp_path, bad):
    """Exit 2 for a bad argument had already created --out (and sweeps/ and a lock in it)."""
    scen = _folder(tmp_path)
    out = tmp_path / "new" / "deeper"
    p = _cosim(["sweep", str(scen), *bad, "--serial", "-q", "--out", str(out)], scen.parent)
    _one_line(p, rc=2)
    assert not (tmp_path / "new").exists()
    # an --out that existed stays, with what was in it
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "mine.txt").write_text("x")
    p = _cosim(["sweep", str(scen), *bad, "--serial", "-q", "--out", str(keep / "r")],
               scen.parent)
    _one_line(p, rc=2)
    assert sorted(x.name for x in keep.iterdir()) == ["mine.txt"]


def test_a_run_refused_for_a_bad_file_leaves_no_out_folder_but_keeps_results(tmp_path):
    scen = _folder(tmp_path)
    bad = scen.with_name("broken.yaml")
    bad.write_text("name: broken\nstop_time: -1\n")
    out = tmp_path / "new"
    p = _cosim(["run", "-q", str(bad), "--out", str(out)], scen.parent)
    _one_line(p, rc=2)
    assert not out.exists()
    p = _cosim(["run", "-q", str(bad), str(scen), "--out", str(out)], scen.parent)
    assert p.returncode == 2 and (out / "lag_loop" / "lag_loop.csv").is_file()   # kept
