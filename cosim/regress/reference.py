"""Reference files: a scenario's recorded signals on a compact grid, with provenance.

Format (`scenarios/reference/<name>.csv`): comment lines `# key: value` (toolchain and
dependency versions, solver settings, the SHA-256 of the full-resolution results CSV, the
metrics and verdicts as JSON), then a CSV header `time,<signal>,...` and rows.
Values are written with 10 significant digits: far below any tolerance, and stable text.
"""
from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

import cosim

from .. import atomic

# Versions that results depend on: a change of any is worth seeing in the reference header.
TRACKED_PACKAGES = ("casadi", "fmpy", "numpy", "scipy", "control")
COMPACT_PERIOD = 0.02  # s: the reference grid (every k-th recorded sample)


class BadReference(ValueError):
    """A reference file that cannot be read (one-line message)."""


@dataclass
class Reference:
    name: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    metrics: dict = field(default_factory=dict)
    verdicts: dict = field(default_factory=dict)
    header: dict = field(default_factory=dict)


def provenance(solver: dict | None = None) -> dict:
    out = {"toolchain": f"cosim {cosim.__version__}"}
    for pkg in TRACKED_PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "absent"
    if solver:
        out["solver"] = json.dumps(solver, sort_keys=True)
    return out


DIVERGENCE_SAMPLES = 20  # recorded samples kept before a run's first non-finite value


def compact(time: np.ndarray, signals: dict[str, np.ndarray], period: float = COMPACT_PERIOD):
    """Pick the samples nearest to a grid of `period` (exact values, no interpolation), and
    every sample just before a diverging run's first NaN: that growth is all it shows."""
    if len(time) < 2:
        return time, signals
    grid = np.arange(time[0], time[-1] + 0.5 * period, period)
    idx = np.clip(np.searchsorted(time, grid - 1e-12), 0, len(time) - 1)
    bad = [np.flatnonzero(~np.isfinite(np.asarray(v, dtype=float))) for v in signals.values()]
    first_bad = min((b[0] for b in bad if len(b)), default=None)
    if first_bad is not None:
        idx = np.concatenate([idx, np.arange(max(first_bad - DIVERGENCE_SAMPLES, 0), first_bad)])
    idx = np.unique(idx)
    return time[idx], {k: np.asarray(v)[idx] for k, v in signals.items()}


def write(path: Path, ref: Reference) -> None:
    buf = io.StringIO()
    for k, v in ref.header.items():
        buf.write(f"# {k}: {v}\n")
    buf.write(f"# metrics: {json.dumps(ref.metrics, sort_keys=True)}\n")
    buf.write(f"# verdicts: {json.dumps(ref.verdicts, sort_keys=True)}\n")
    names = list(ref.signals)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time", *names])
    cols = [ref.time] + [np.asarray(ref.signals[n], dtype=float) for n in names]
    for row in zip(*cols):
        w.writerow([f"{v:.10g}" for v in row])
    atomic.write_text(path, buf.getvalue())      # replaced whole: never half a reference


def read(path: Path) -> Reference:
    header, lines = {}, []
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        why = "a folder" if path.is_dir() else getattr(e, "strerror", None) or "not text"
        raise BadReference(f"{path}: not a readable reference ({why}); re-bless it") from None
    if "\0" in text:
        raise BadReference(f"{path}: not a reference (NUL bytes); re-bless it")
    for line in text.splitlines():
        if line.startswith("# "):
            key, _, value = line[2:].partition(": ")
            header[key] = value
        elif line.strip():
            lines.append(line)
    rows = list(csv.reader(lines))
    try:
        names = rows[0][1:]
        if any(len(r) != len(names) + 1 for r in rows[1:]):
            raise ValueError("rows of different lengths (truncated?)")
        if len(rows) < 2 or not names:
            raise ValueError("no data rows" if names else "no signal columns")
        data = np.array(rows[1:], dtype=float).reshape(-1, len(names) + 1)
        metrics = json.loads(header.pop("metrics", "{}"))
        verdicts = json.loads(header.pop("verdicts", "{}"))
        if not isinstance(metrics, dict) or not isinstance(verdicts, dict):
            raise ValueError("its metrics and verdicts lines must be JSON mappings")
    except (IndexError, ValueError, RecursionError) as e:
        raise BadReference(f"{path}: not a complete reference ({e}); re-bless it") from None
    return Reference(path.stem, data[:, 0], {n: data[:, i + 1] for i, n in enumerate(names)},
                     metrics, verdicts, header)
