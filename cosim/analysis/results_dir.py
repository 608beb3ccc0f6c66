"""results/<name>/ written as a whole: built in a temporary folder beside it, then swapped in.

A reader sees either the previous complete folder or the new complete one, never a mix: the
swap is cosim.atomic.replace_folder (one renameat2(RENAME_EXCHANGE) on Linux). A run owns
only <name>.csv, .json, .png and .html (its animation): every other file in the folder (an
.ssp that export-ssp wrote, a user's notes) is hard-linked into the new folder before the
swap, so it survives the run. Sweeps write results/sweeps/<name>/ (a scenario may not be named `sweeps`), so a
run and a sweep of one name never touch each other's files. A lock file per results folder
(`results/.<name>.lock`, flock) makes a second run of the same name wait for the first
instead of writing into the same files.
"""
from __future__ import annotations

import fcntl
import os
import re
import shutil
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..atomic import replace_folder


class ResultsError(Exception):
    """The results folder cannot be used (one-line message)."""


class NoUsableCSV(ResultsError):
    """The last run recorded its failure and no CSV: whole results, of a failed run."""


def check_out_root(out_root, writable: bool = False) -> Path:
    """The results root as a folder (created); a file in its place is a one-line error.
    With `writable`, a folder this process cannot write into (a read-only mount) or the
    root of the file system is refused too."""
    root = Path(out_root)
    if root.exists() and not root.is_dir():
        raise ResultsError(f"--out {root}: is a file, not a folder for results")
    if writable and root.resolve() == Path(root.resolve().anchor):
        raise ResultsError(f"--out {root}: the root of the file system is not a results "
                           "folder; give a folder such as results")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ResultsError(f"--out {root}: cannot create the folder ({e.strerror})") from None
    if writable:
        try:
            tempfile.TemporaryFile(dir=root).close()
        except OSError as e:
            raise ResultsError(f"--out {root}: cannot write into it ({e.strerror})") from None
    return root


def first_missing(out_root) -> Path | None:
    """The topmost folder of `out_root` that does not exist yet (what a command creates),
    or None when it exists."""
    p = Path(os.path.abspath(out_root))
    top = None
    while not p.exists() and p != p.parent:
        top, p = p, p.parent
    return top


def remove_scaffolding(top: Path | None) -> None:
    """Remove `top` (made by this command: see first_missing) when it holds nothing but
    folders and lock files: a command refused for a bad argument leaves no trace. Anything
    else in it (results, another process's files) keeps it all."""
    if top is None or not top.is_dir() or top.is_symlink():
        return
    for d, dirs, files in os.walk(top):
        if any(not (f.startswith(".") and f.endswith(".lock")) for f in files) or \
                any(Path(d, x).is_symlink() for x in dirs):
            return
    shutil.rmtree(top, ignore_errors=True)


@contextmanager
def locked(out_root, name: str, wait: bool = True, what: str = "run"):
    """Hold results/.<name>.lock for a whole run; a second run waits (or, without `wait`,
    raises ResultsError)."""
    root = check_out_root(out_root)
    lock = root / f".{name}.lock"
    try:
        fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
    except OSError as e:        # a folder in its place, a read-only mount
        raise ResultsError(f"{lock}: cannot use it as the lock of {name!r} ({e.strerror}); "
                           f"remove it or give another --out") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if not wait:
                raise ResultsError(f"{root / name}: another {what} of {name!r} is writing "
                                   "it; wait for it to end") from None
            print(f"  waiting: another run of {name!r} holds {lock}", file=sys.stderr)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)        # releases the lock; the file stays (removing it would race)


SWEEPS = "sweeps"       # results/sweeps/<name>/: the sweeps' namespace (not a scenario name)


def sweep_folder(out_root, name: str) -> Path:
    """Where the sweep `name` writes: results/sweeps/<name>/, never a run's results/<name>/."""
    return Path(out_root) / SWEEPS / name


def old_sweep(out_root, name: str) -> Path | None:
    """results/<name>/ when it holds a sweep written before sweeps had their own folder
    (its points/ cache or its Parquet table), else None."""
    folder = Path(out_root) / name
    if name != SWEEPS and ((folder / "points").is_dir() or (folder / f"{name}.parquet").exists()):
        return folder
    return None


def refuse_old_sweep(out_root, name: str) -> None:
    """ResultsError when a run of `name` would replace an old-layout sweep's table."""
    folder = old_sweep(out_root, name)
    if folder is not None:
        raise ResultsError(f"{folder}: holds the sweep {name!r} as written before sweeps moved "
                           f"to {Path(out_root) / SWEEPS}/; a run would replace its table "
                           f"(move that folder to {sweep_folder(out_root, name)})")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True             # someone else's process: alive
    return True


def clean_stale(root: Path, name: str) -> list[Path]:
    """Remove the staging and old folders of `name` whose writer is gone (kill -9 while
    writing left them; readers must not take them for results). Returns what was removed."""
    gone = []
    for d in root.glob(f".{name}.*"):
        m = re.fullmatch(rf"\.{re.escape(name)}\.(?:tmp-|old-)(\d+)(?:-.*)?", d.name)
        if m and d.is_dir() and not d.is_symlink() and not _alive(int(m.group(1))):
            shutil.rmtree(d, ignore_errors=True)
            gone.append(d)
    return gone


def staging(out_root, name: str) -> Path:
    """A fresh temporary folder beside results/<name>/ (same file system: rename works),
    named with this process's id so that one left by a killed writer is recognised."""
    root = check_out_root(out_root)
    clean_stale(root, name)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-{os.getpid()}-", dir=root))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)       # mkdtemp makes it private; results are ordinary folders
    return tmp


def owned(name: str) -> set[str]:
    """The files of results/<name>/ a run writes (and so may replace or remove)."""
    return {f"{name}.csv", f"{name}.json", f"{name}.png", f"{name}.html", f"{name}.key"}


def _carry_over(target: Path, tmp: Path, mine: set[str]) -> None:
    """Everything in `target` that a run does not own, into `tmp` (hard links: no copy of
    the bytes, and a later change through either name is the same file)."""
    if not target.is_dir():
        return
    for p in target.iterdir():
        if p.name in mine or (tmp / p.name).exists():
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.copytree(p, tmp / p.name, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(p, tmp / p.name)


def _link_or_copy(src, dst):
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def publish(tmp: Path, target: Path, mine: set[str] | None = None) -> None:
    """Put the complete folder `tmp` at `target`, replacing what was there, atomically.
    With `mine` (the files the writer owns) the other files of `target` are kept."""
    if mine is not None:
        _carry_over(target, tmp, mine)
    replace_folder(tmp, target)


def discard(tmp: Path) -> None:
    shutil.rmtree(tmp, ignore_errors=True)


def read_checked(out_root, name: str):
    """(header, data) of results/<name>/<name>.csv, checked against the JSON written with it:
    the header and the row count must match, else ResultsError (a truncated, half-written or
    stale file is not used). None when there are no results at all."""
    import csv
    import json

    import numpy as np
    folder = Path(out_root) / name
    f, j = folder / f"{name}.csv", folder / f"{name}.json"
    if not f.exists() and not j.exists():
        return None
    try:
        # NaN/Infinity are not JSON and never written by a run (see report._jsonable)
        doc = json.loads(j.read_text(), parse_constant=_no_constant)
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        raise ResultsError(f"{j}: missing or unreadable; rerun the scenario") from None
    if not isinstance(doc, dict):
        raise ResultsError(f"{j}: not a results JSON; rerun the scenario")
    from .results_doc import problem
    why = problem(doc)              # a field of the wrong type: readers would trace back
    if why:
        raise ResultsError(f"{j}: {why}; rerun the scenario")
    info = doc.get("csv", "unchecked")     # results written before the JSON described its CSV
    if info not in ("unchecked", None) and not (
            isinstance(info, dict) and isinstance(info.get("rows"), int)
            and isinstance(info.get("header"), list)
            and all(isinstance(h, str) for h in info["header"])):
        raise ResultsError(f"{j}: its csv field is not {{file, rows, header}}; rerun the "
                           "scenario")
    if not info:
        why = doc.get("failure") if isinstance(doc, dict) else None
        raise NoUsableCSV(f"{folder}: the last run has no usable CSV"
                           + (f" (it failed: {why})" if why else "") + "; rerun the scenario")
    try:
        with open(f, newline="") as fh:
            header = next(csv.reader(fh))
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, StopIteration, ValueError, UnicodeDecodeError) as e:
        raise ResultsError(f"{f}: not a complete results CSV ({type(e).__name__}); "
                           "rerun the scenario") from None
    if info == "unchecked":
        if data.shape[1] != len(header):
            raise ResultsError(f"{f}: {data.shape[1]} columns under a header of {len(header)}; "
                               "rerun the scenario")
        return header, data
    if header != info.get("header") or data.shape != (info.get("rows"), len(header)):
        raise ResultsError(f"{f}: {data.shape[0]} rows of {data.shape[1] if data.ndim > 1 else 0}"
                           f" columns, the JSON says {info.get('rows')} of "
                           f"{len(info.get('header') or [])}: incomplete or from another run; "
                           "rerun the scenario")
    _check_finals(f, header, data, doc.get("metrics"))
    return header, data


def read_doc(out_root, name: str) -> dict | None:
    """results/<name>/<name>.json, its fields checked (results_doc.problem), or None when
    there is none; ResultsError for an unreadable or mistyped one."""
    import json
    j = Path(out_root) / name / f"{name}.json"
    if not j.is_file():
        return None
    try:
        doc = json.loads(j.read_text(), parse_constant=_no_constant)
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        raise ResultsError(f"{j}: unreadable; rerun the scenario") from None
    from .results_doc import problem
    why = problem(doc)
    if why:
        raise ResultsError(f"{j}: {why}; rerun the scenario")
    return doc


def damage(out_root, name: str) -> str | None:
    """Why results/<name>/ is damaged (read_checked's one line), or None: whole, absent, or
    the record of a failed run."""
    try:
        read_checked(out_root, name)
    except NoUsableCSV:
        return None
    except ResultsError as e:
        return str(e)
    return None


def _no_constant(name):
    raise ValueError(f"{name} is not JSON")


def _check_finals(f, header, data, metrics) -> None:
    """The CSV's last values are the ones its JSON recorded (a zeroed or edited CSV of the
    right shape is refused; the numbers are written as repr, so they match exactly)."""
    if not isinstance(metrics, dict) or not len(data):
        return
    col = {split_header(h)[0]: i for i, h in enumerate(header) if h.endswith("]")}
    for lab, m in metrics.items():
        final = m.get("final") if isinstance(m, dict) else None
        i = col.get(lab)
        if i is None or not isinstance(final, (int, float)) or isinstance(final, bool):
            continue
        last = float(data[-1, i])
        if last != float(final) and not (last != last and final != final):
            raise ResultsError(f"{f}: {lab} ends at {last:.6g}, its JSON recorded "
                               f"{float(final):.6g}: edited or from another run; rerun the "
                               "scenario")


def read_signals(out_root, name: str):
    """(time, {label: values}, {label: unit}) of a checked results CSV (see read_checked);
    ResultsError when it is missing, truncated or not the one its JSON describes."""
    got = read_checked(out_root, name)
    if got is None:
        raise ResultsError(f"{Path(out_root) / name}: no results; run the scenario first")
    header, data = got
    sigs, units = {}, {}
    for i, h in enumerate(header[1:], start=1):
        lab, unit = split_header(h)
        sigs[lab], units[lab] = data[:, i], ("" if unit == "1" else unit)
    return data[:, 0], sigs, units


def split_header(field: str) -> tuple[str, str]:
    """(label, unit) of a results CSV header field: `ctrl.K[1,2] [N/m]` (the unit is the
    last ` [...]`; a unit never holds ` [`), or the form written before it, `ctrl.K[1,2][N/m]`
    (no space: the last `[...]`), which stored results and older runs still carry. A field
    without a unit is a label of unit 1."""
    if not field.endswith("]"):
        return field, "1"
    j = field.rfind(" [")
    if j >= 0:
        return field[:j], field[j + 2:-1]
    j = field.rindex("[")
    return field[:j], field[j + 1:-1]


def refusal_leaves_nothing(out, work, codes=(2,)) -> int:
    """work() -> an exit code. A refusal (exit 2, or a ScenarioError/ResultsError raised for
    bad input) removes the folders of `out` that work() created: a command refused for a bad
    argument leaves no --out folder behind. `codes`: the exit codes that do so (the folders
    go only while they hold nothing but folders and lock files)."""
    from ..scenario import ScenarioError
    made = first_missing(out)
    try:
        rc = work()
    except (ScenarioError, ResultsError):       # exit 2 from cosim.cli.main: bad input too
        remove_scaffolding(made)
        raise
    if rc in codes:
        remove_scaffolding(made)
    return rc
