"""Sweeps on a Dask cluster whose machines are set up unlike the client (issue 28): a
scheduler and workers that lack cosim or the packages a point needs, or run other cosim
code. Each either runs the sweep (its rows the lag loop's closed form) or stops with one
line saying what is missing where, exit 1, no traceback and no --out folder left behind.

One scheduler serves the module (it can import neither cosim nor numpy nor casadi: the
scheduler needs none of them); each test starts its own worker and stops it.
"""
from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.test_batch_sweep import _folder, _x_final
from tests.test_hardening_sweeps import WORKER_WITHOUT_COSIM, _cosim, _free_port, _one_line, _rows

ROOT = Path(__file__).resolve().parents[1]

# a Python that cannot import the packages named in argv[1] (whatever the venv holds)
HIDE = """import sys
HIDDEN = set(sys.argv.pop(1).split(","))

class Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)

sys.meta_path.insert(0, Hide())
"""
SCHEDULER = HIDE + """from distributed.cli.dask_scheduler import main
main(["--host", "127.0.0.1", "--port", sys.argv[1], "--no-dashboard"])
"""
WORKER = HIDE + """sys.argv[0] = "dask-worker"
from distributed.cli.dask_worker import main
main()
"""


def _env():
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "COSIM_SCHEDULER")}


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """(address, a Client of it to watch its workers, the folder of the logs)."""
    from distributed import Client
    where = tmp_path_factory.mktemp("cluster")
    port = _free_port()
    log = open(where / "scheduler.txt", "w")
    proc = subprocess.Popen([sys.executable, "-c", SCHEDULER, "cosim,numpy,casadi", str(port)],
                            cwd=where, env=_env(), stdout=log, stderr=log)
    address = f"tcp://127.0.0.1:{port}"
    try:
        client = Client(address, timeout="20s")
        yield address, client, where
        client.close()
    finally:
        proc.kill()
        proc.wait(timeout=30)


def _workers(client) -> int:
    return len(client.scheduler_info()["workers"])


def _start_worker(scheduler, name, script_args, env=None):
    """A worker (no nanny: its process is the one started here) that has registered."""
    address, client, where = scheduler
    wd = where / name
    wd.mkdir()
    log = open(where / f"{name}.txt", "w")
    proc = subprocess.Popen(
        [sys.executable, "-c", *script_args, address, "--nthreads", "1", "--no-nanny",
         "--no-dashboard", "--local-directory", str(wd)], cwd=wd, stdout=log, stderr=log,
        env=dict(_env(), COSIM_FMU_CACHE=str(wd / "fmus"), **(env or {})))
    t0 = time.monotonic()
    while _workers(client) < 1:
        assert proc.poll() is None, (where / f"{name}.txt").read_text()
        assert time.monotonic() - t0 < 30, "the worker did not register"
        time.sleep(0.05)
    return proc


def _stop_worker(scheduler, proc):
    proc.kill()
    proc.wait(timeout=30)
    t0 = time.monotonic()
    while _workers(scheduler[1]) and time.monotonic() - t0 < 30:
        time.sleep(0.05)


def _sweep(scheduler, tmp_path):
    scen = _folder(tmp_path)
    out = tmp_path / "new" / "out"
    p = _cosim(["sweep", str(scen), "--vary", "plant.y=0.5,2", "--vary", "ctrl.K[1,1]=1.5",
                "-q", "--scheduler", scheduler[0], "--out", str(out)], scen.parent, timeout=120)
    return p, out


def test_a_worker_without_cosim_under_a_scheduler_without_cosim_numpy_casadi_runs(
        scheduler, tmp_path):
    """The package is sent to the worker only: sent to the scheduler too (Dask's
    upload_file), it was imported there and failed (a traceback, exit 1)."""
    from cosim.batch.cluster import PACKAGE_PLUGIN
    w = _start_worker(scheduler, "bare", [WORKER_WITHOUT_COSIM])
    try:
        p, out = _sweep(scheduler, tmp_path)
    finally:
        _stop_worker(scheduler, w)
        # the scheduler keeps the package for workers that join later: not for the others
        with contextlib.suppress(Exception):
            scheduler[1].unregister_worker_plugin(PACKAGE_PLUGIN)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert "1 worker(s) of tcp://127.0.0.1:" in p.stderr and "sending the package" in p.stderr
    rows = _rows(out / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")
    assert [r["plant.y"] for r in rows] == ["0.5", "2.0"]
    for r in rows:
        assert r["status"] == "ok", r
        want = _x_final(float(r["plant.y"]), float(r["ctrl.K[1,1]"]), 0.0)
        assert math.isclose(float(r["plant.x[1] final"]), want, rel_tol=1e-6), r


def test_a_worker_with_other_cosim_code_is_refused_in_one_line(scheduler, tmp_path):
    """Another checkout on the worker's path (one comment more): its code hash differs."""
    other = _other_cosim(tmp_path)
    w = _start_worker(scheduler, "other", [WORKER, "nothing"], {"PYTHONPATH": str(other)})
    try:
        p, out = _sweep(scheduler, tmp_path)
    finally:
        _stop_worker(scheduler, w)
    line = _one_line(p, rc=1)
    assert line.startswith("worker tcp://127.0.0.1:") and " runs cosim " in line, line
    assert ", this client cosim " in line and "restart the workers" in line, line
    theirs, mine = (x.split("(")[1][:12] for x in line.split(", this client"))
    assert theirs != mine
    assert not (tmp_path / "new").exists()


def _other_cosim(tmp_path) -> Path:
    """A copy of this checkout's cosim with one comment more: other code, another hash."""
    other = tmp_path / "other"
    shutil.copytree(ROOT / "cosim", other / "cosim",
                    ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    init = other / "cosim" / "__init__.py"
    init.write_text(init.read_text() + "# another checkout\n")
    return other


def test_a_package_an_earlier_client_sent_is_refused_then_replaced(scheduler, tmp_path):
    """The scheduler gives workers that join the package an earlier client sent (other
    code): refused in one line, and the scheduler drops it, so the worker restarted gets
    this client's package and the sweep runs (it was sent the old one again, refused again)."""
    import zipfile
    from cosim.batch.cluster import PACKAGE_PLUGIN
    from distributed.diagnostics.plugin import UploadFile
    other = _other_cosim(tmp_path)
    zf = tmp_path / "cosim-other.zip"
    with zipfile.ZipFile(zf, "w") as z:
        for f in sorted((other / "cosim").rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(other).as_posix())
    client = scheduler[1]
    client.register_plugin(UploadFile(str(zf), load=True), name=PACKAGE_PLUGIN)
    try:
        w = _start_worker(scheduler, "sent-other", [WORKER_WITHOUT_COSIM])
        try:
            p, out = _sweep(scheduler, tmp_path)
        finally:
            _stop_worker(scheduler, w)
        line = _one_line(p, rc=1)
        assert " runs cosim " in line and ", this client cosim " in line, line
        assert not (tmp_path / "new").exists()
        w = _start_worker(scheduler, "restarted", [WORKER_WITHOUT_COSIM])
        try:
            p, out = _sweep(scheduler, tmp_path)
        finally:
            _stop_worker(scheduler, w)
        assert p.returncode == 0 and "sending the package" in p.stderr, p.stderr
        rows = _rows(out / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv")
        assert [r["status"] for r in rows] == ["ok", "ok"]
    finally:
        with contextlib.suppress(Exception):
            client.unregister_worker_plugin(PACKAGE_PLUGIN)


@pytest.mark.parametrize("package", ["numpy", "fmpy"])
def test_a_worker_without_a_package_a_point_needs_is_refused_in_one_line(
        scheduler, tmp_path, package):
    """Every point used to become an error row (ModuleNotFoundError), cached as the point's
    result, and the sweep ended in two lines; now the cluster is refused before a point
    runs."""
    w = _start_worker(scheduler, f"no-{package}", [WORKER, package], {"PYTHONPATH": str(ROOT)})
    try:
        p, out = _sweep(scheduler, tmp_path)
    finally:
        _stop_worker(scheduler, w)
    line = _one_line(p, rc=1)
    assert line.startswith("worker tcp://127.0.0.1:"), line
    assert f"cannot import {package} (ModuleNotFoundError: No module named '{package}')" \
        in line, line
    assert "install requirements.lock's packages there" in line, line
    assert not (tmp_path / "new").exists()
