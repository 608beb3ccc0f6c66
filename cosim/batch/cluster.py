"""Where the points run: in this process, on an embedded Dask LocalCluster, or on a cluster.

    with backend(scheduler=None, workers=None) as b:     # LocalCluster, one worker per core
        for rows in b.stream(chunks, blobs): ...           # as they finish
        rows = b.map(jobs, blobs)                          # in job order (for optimisers)

`scheduler` (or the COSIM_SCHEDULER environment variable) is the address of a running
Dask scheduler (`tcp://host:8786`); its workers need the cosim package, not the files:
the FMU bytes are scattered to them once per content hash and travel with the tasks.
A task whose worker dies (an FMU that crashes its process) becomes error rows.
"""
from __future__ import annotations

import logging
import os
import pickle
import re
import threading
from contextlib import contextmanager, suppress

import cloudpickle

from . import remote as _remote
from .worker import run_jobs

cloudpickle.register_pickle_by_value(_remote)      # see remote.py: no cosim needed to unpickle
CONNECT_S = 10.0


def _task_function():
    """What a task calls: remote.run_payload, carried by value. Dask pickles a task graph
    with plain pickle first, which names a module-level function by reference (the
    scheduler then imports cosim.batch.remote: 'Error during deserialization of the task
    graph' when the workers have cosim on their path and the scheduler has not). Plain
    pickle refuses a local function, so Dask falls back to cloudpickle, which carries this
    closure and run_payload (registered above) by value."""
    fn = _remote.run_payload

    def run_payload(payload, blobs):
        return fn(payload, blobs)
    return run_payload


class ClusterError(RuntimeError):
    """The cluster could not be reached or started (reported in one line)."""


class ClusterLost(ClusterError):
    """The cluster failed during the sweep (the scheduler went away, the workers cannot run
    the tasks): the sweep stops, its finished points are kept."""

    def __init__(self, where: str, e: BaseException):
        msg = " ".join(str(e).split())[:200]
        super().__init__(f"lost {where}: {type(e).__name__}" + (f": {msg}" if msg else ""))


class SchedulerCannotRead(ClusterLost):
    """The scheduler could not unpickle the tasks (a package missing there, or other
    versions of dask/distributed/cloudpickle than this client's)."""

    def __init__(self, where: str):
        RuntimeError.__init__(
            self, f"the Dask scheduler of {where} cannot read the sweep's tasks ('Error "
            "during deserialization of the task graph': its Python lacks a package they "
            "name, or has other versions of dask, distributed or cloudpickle): start `dask "
            "scheduler` with requirements.lock's versions of them (it needs no cosim)")


def scheduler_address(option: str | None) -> str | None:
    return option or os.environ.get("COSIM_SCHEDULER") or None


_ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


def check_address(address: str, what: str = "--scheduler") -> str:
    """A scheduler address Dask can dial: [tcp://|tls://]host:port (ClusterError if not)."""
    shown = address if len(address) <= 60 else address[:57] + "..."
    m = _ADDRESS.match(address)
    if not m:
        scheme = address.split("://", 1)[0] if "://" in address else None
        why = (f"scheme {scheme!r} is not supported (tcp:// or tls://)" if scheme and
               scheme not in ("tcp", "tls") else "give host:port, e.g. tcp://10.0.0.5:8786")
        raise ClusterError(f"{what} {shown!r}: {why}")
    if not 1 <= int(m.group(3)) <= 65535:
        raise ClusterError(f"{what} {shown!r}: port {m.group(3)} is not in 1..65535")
    return address


WORKER_BYTES = 400e6        # one LocalCluster worker with its FMUs loaded (measured ~250 MB)


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def available_memory() -> float | None:
    """Bytes the machine can still give (MemAvailable), None where unknown."""
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def local_workers(wanted: int | None, log=None) -> int:
    """Workers of the embedded cluster: as asked, but at most one per core and as many as
    the free memory holds (a warning says so); at least one."""
    n = wanted or cores()
    mem = available_memory()
    cap = min(cores(), max(1, int(mem // WORKER_BYTES)) if mem else cores())
    if n > cap and log:
        log(f"warning: --workers {n}: using {cap} ({cores()} cores"
            + (f", {mem / 1e9:.1f} GB free at about {WORKER_BYTES / 1e6:.0f} MB a worker"
               if mem else "") + ")")
    return max(1, min(n, cap))


def check_room(need_bytes: float, out_root) -> None:
    """Refuse a plan that cannot fit in memory or on the results disk, before building it."""
    import shutil
    mem = available_memory()
    if mem is not None and need_bytes > 0.8 * mem:
        raise ClusterError(f"the sweep needs about {need_bytes / 1e9:.1f} GB to plan, "
                           f"{mem / 1e9:.1f} GB are free; split it into smaller sweeps")
    try:
        free = shutil.disk_usage(out_root).free
    except OSError:
        return
    if need_bytes > free:
        raise ClusterError(f"the sweep's cache needs about {need_bytes / 1e9:.1f} GB, "
                           f"{out_root} has {free / 1e9:.1f} GB free; free some space or give "
                           "another --out")


class Serial:
    """Every point in this process, in order (the reference the distributed runs equal)."""
    workers = 1
    where = "this process"

    def stream(self, chunks, blobs):
        for chunk in chunks:
            yield chunk, run_jobs(chunk, blobs)

    def map(self, jobs, blobs, chunk=None):
        return run_jobs(list(jobs), blobs)


class Dask:
    def __init__(self, client, where: str):
        self.client = client
        self.where = where
        self._scattered: dict[str, object] = {}
        self._held: list = []

    @property
    def workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def _blobs(self, blobs):
        new = {k: v for k, v in blobs.items() if k not in self._scattered}
        if new:
            futs = self.client.scatter(new, broadcast=True, hash=False)
            self._scattered.update(futs)
        return {k: self._scattered[k] for k in blobs}

    def stream(self, chunks, blobs):
        from distributed import KilledWorker, as_completed
        remote = self._blobs(blobs)
        chunks = list(chunks)
        # by value and as bytes: the scheduler unpickles them without the cosim package.
        # One graph for all: submitted one by one, this thread's later submissions held the
        # GIL that the scheduler (the event loop thread, in this process for a LocalCluster)
        # needed to send the first task (3-5 ms before a worker started)
        payloads = [pickle.dumps(chunk) for chunk in chunks]
        futs = dict(zip(self.client.map(_task_function(), payloads, blobs=remote, pure=False),
                        chunks))
        # the last stream's futures are let go only now, after this graph was sent: let go
        # when that stream ended, the client's message releasing them held this graph back
        # for its batch interval (10 ms before a worker started; every optimiser generation)
        self._held = list(futs)
        try:
            for f in as_completed(list(futs)):
                chunk = futs[f]
                try:
                    rows = pickle.loads(f.result())      # remote.run_payload's bytes
                except KilledWorker as e:
                    # every worker that tried these points died (Dask re-ran them on others
                    # first): error rows, not cached (a later run tries again)
                    rows = [_lost(j, e) for j in chunk]
                except Exception as e:  # noqa: BLE001 - the cluster itself failed
                    if "deserialization of the task graph" in str(e):
                        raise SchedulerCannotRead(self.where) from None
                    raise ClusterLost(self.where, e) from None
                yield chunk, rows
        finally:
            pending = [f for f in futs if not f.done()]
            if pending:
                self.client.cancel(pending)

    def map(self, jobs, blobs, chunk=None):
        jobs = list(jobs)
        size = chunk or max(1, -(-len(jobs) // (4 * self.workers)))
        chunks = [jobs[i:i + size] for i in range(0, len(jobs), size)]
        got = {}
        for ch, rows in self.stream(chunks, blobs):
            for j, r in zip(ch, rows):
                got[j.index] = r
        return [got[j.index] for j in jobs]


def _lost(job, e):
    from .worker import _failed, _why
    row = {"point": job.point, "scenario": job.scenario}
    row.update(dict(job.inputs))
    row = _failed(row, "error", "worker lost: " + _why(e))
    row["_infra"] = True            # not the point's own result: never cached
    return row


def quiet_logs() -> None:
    """Dask's and tornado's loggers (each with its own level and handler) to CRITICAL."""
    names = [n for n in logging.root.manager.loggerDict if n.startswith(("distributed",
                                                                         "tornado"))]
    for name in ["distributed", "tornado", *names]:
        logging.getLogger(name).setLevel(logging.CRITICAL)


def connect(address: str, log=None):
    """A Client of the scheduler at `address` whose workers run this very cosim: checked on
    connect (workers without the package get it as an uploaded zip); ClusterError otherwise.
    Every wait is bounded: a port that accepts but never answers fails after CONNECT_S."""
    from distributed import Client
    # the client's own reconnect attempts log tracebacks; what failed is said in one line
    quiet_logs()
    got = {}

    def dial():
        try:
            got["client"] = Client(address, timeout=f"{CONNECT_S:g}s")
        except BaseException as e:  # noqa: BLE001 - reported below
            got["error"] = e

    t = threading.Thread(target=dial, daemon=True)
    t.start()
    t.join(CONNECT_S + 5)
    if "client" not in got:
        e = got.get("error")
        why = f"{type(e).__name__}: {' '.join(str(e).split())[:160]}" if e else \
            f"no answer within {CONNECT_S + 5:g} s"
        raise ClusterError(f"cannot reach the Dask scheduler {address}: {why}")
    client = got["client"]
    try:
        try:
            client.wait_for_workers(1, timeout=CONNECT_S)
        except (TimeoutError, OSError):
            raise ClusterError(f"the Dask scheduler {address} has no workers (waited "
                               f"{CONNECT_S:g} s); start some: dask worker {address}") from None
        ship_package(client, address, log)
    except BaseException:
        client.close()
        raise
    return client


PACKAGE_PLUGIN = "cosim-package"     # one name: a later client's package replaces it


def ship_package(client, address, log=None) -> None:
    """Make every worker run this process's cosim: those that cannot import it get the
    package as a zip (a worker plugin: workers that join later get it too; the scheduler,
    which needs no cosim, is not sent it: it imported it on arrival and failed without it);
    a worker with another version, or without a package a point needs, is refused."""
    mine = _remote.package_hash()
    seen = client.run(_remote.package_hash)
    if any(v[0] is None for v in seen.values()):
        from distributed.diagnostics.plugin import UploadFile
        zf = package_zip(mine[1])
        if log:
            log(f"{sum(v[0] is None for v in seen.values())} worker(s) of {address} cannot "
                f"import cosim: sending the package ({zf.stat().st_size // 1024} KB)")
        try:        # load: onto sys.path, imported once
            client.register_plugin(UploadFile(str(zf), load=True), name=PACKAGE_PLUGIN)
        except Exception as e:  # noqa: BLE001 - said in one line
            raise ClusterError(f"cannot send the cosim package to the workers of {address}: "
                               f"{type(e).__name__}: {' '.join(str(e).split())[:160]}") from None
        seen = client.run(_remote.package_hash)
    bad = {w: v for w, v in seen.items() if tuple(v) != tuple(mine)}
    if bad:
        # a package an earlier client sent stays with the scheduler for workers that join:
        # dropped, restarted workers come up without it and get this client's
        with suppress(Exception):
            client.unregister_worker_plugin(PACKAGE_PLUGIN)
        w, v = next(iter(bad.items()))
        what = v[1] if v[0] is None else f"cosim {v[0]} ({v[1][:12]})"
        raise ClusterError(f"worker {w} of {address} runs {what}, this client cosim {mine[0]} "
                           f"({mine[1][:12]}); restart the workers without cosim on their path "
                           "(it is then sent) or with this checkout")
    lacking = {w: v for w, v in client.run(_remote.missing_module).items() if v}
    if lacking:
        w, (name, why) = next(iter(lacking.items()))
        raise ClusterError(f"worker {w} of {address} cannot import {name} ({why}), which a "
                           f"sweep point needs: install requirements.lock's packages there")


def package_zip(digest: str):
    """The cosim package as a zip (deterministic bytes), built once per content hash."""
    import tempfile
    import zipfile
    from pathlib import Path
    import cosim
    src = Path(cosim.__file__).resolve().parent
    out = Path(tempfile.gettempdir()) / f"cosim-{digest[:16]}.zip"
    if out.is_file():
        return out
    from .. import atomic
    with atomic.replacing(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(src.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix not in (".pyc", ".so"):
                info = zipfile.ZipInfo(f"cosim/{f.relative_to(src).as_posix()}",
                                       (1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                z.writestr(info, f.read_bytes())
    return out


@contextmanager
def backend(scheduler: str | None = None, workers: int | None = None, serial: bool = False,
            log=None):
    if serial:
        yield Serial()
        return
    from distributed import Client, LocalCluster
    address = scheduler_address(scheduler)
    cluster = None
    try:
        if address:
            client = connect(check_address(address), log)
            where = f"the cluster at {address}"
        else:
            n = local_workers(workers, log)
            import dask
            # no dashboard, so no use for the workers' statistical profiler (it samples the
            # running task's stack every 10 ms, taking the GIL from it)
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.CRITICAL)
            client = Client(cluster)
            where = f"a local cluster of {n} worker{'s' if n > 1 else ''}"
    except ClusterError:
        raise
    try:
        yield Dask(client, where)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
