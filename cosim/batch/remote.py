"""The code a Dask task carries by value, so that neither the scheduler nor a worker needs the
cosim package to unpickle a task.

Current Dask's scheduler unpickles the task graph too; a task that named `cosim.batch.worker`
by reference failed there (`No module named 'cosim'`) when `dask scheduler` runs without the
package, as the README starts it. So the function a task runs is this module's, pickled by
value (cloudpickle; cluster._task_function makes sure Dask's plain pickle does not name it
by reference), and its jobs travel as plain pickle bytes, opened on the worker only (its
rows come back as pickle bytes, opened by the client only).
Nothing here imports cosim at module level.
"""
from __future__ import annotations


def run_payload(payload: bytes, blobs: dict) -> bytes:
    """Run one task's jobs on a worker (`payload`: pickle of a list of worker.Job); their
    rows go back as one pickle too. As a list of dicts, Dask sized and serialised every row
    on the worker's event loop (ms a task, taken through the GIL from the next task's run);
    as bytes it moves one buffer."""
    import pickle

    from cosim.batch.worker import run_jobs
    return pickle.dumps(run_jobs(pickle.loads(payload), blobs))


def package_hash():
    """(version, sha256 of every .py file of the cosim package this process imports), or
    (None, why) when it cannot import cosim. Works for a folder and for a zip on sys.path."""
    import hashlib
    import os
    import zipfile
    try:
        import cosim
    except Exception as e:  # noqa: BLE001 - any failure to import is the answer
        return None, f"{type(e).__name__}: {e}"
    root = os.path.dirname(os.path.abspath(cosim.__file__))
    h = hashlib.sha256()
    if os.path.isdir(root):
        files = []
        for d, dirs, names in os.walk(root):
            dirs[:] = sorted(x for x in dirs if x != "__pycache__")
            files += [os.path.join(d, n) for n in names if n.endswith(".py")]
        for f in sorted(files, key=lambda f: os.path.relpath(f, root)):
            h.update(os.path.relpath(f, root).replace(os.sep, "/").encode() + b"\0")
            with open(f, "rb") as fh:
                h.update(fh.read() + b"\0")
    else:                       # .../cosim-<hash>.zip/cosim
        archive = root[:root.rindex(".zip") + 4]
        with zipfile.ZipFile(archive) as z:
            for n in sorted(x for x in z.namelist() if x.startswith("cosim/") and
                            x.endswith(".py") and "__pycache__" not in x):
                h.update(n[len("cosim/"):].encode() + b"\0" + z.read(n) + b"\0")
    return cosim.__version__, h.hexdigest()


# what a sweep point imports on a worker (cosim.batch.worker.run_job and what it calls)
POINT_MODULES = ("cosim.batch.worker", "cosim.master.plan", "cosim.master.session",
                 "cosim.scenario.schema", "cosim.analysis.expect", "cosim.runner")


def missing_module():
    """None when this process can import what a sweep point needs, else (the missing
    package, the error): a worker without numpy made every point an error row."""
    import importlib
    for name in POINT_MODULES:
        try:
            importlib.import_module(name)
        except ImportError as e:
            return (e.name or name).split(".")[0], f"{type(e).__name__}: {e}"
    return None
