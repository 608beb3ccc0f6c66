"""The sweep table: one row per point, as CSV (values that round-trip) and Parquet.

Rows are sorted by their place in the sweep (scenario, then point index), never by when
they finished, and carry no wall-time column, so the same sweep gives the same bytes on any
number of workers. Both files are written to a temp file and renamed.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from .. import atomic

FIRST = ("point", "scenario")
STATUS = ("status", "diverged", "diverged_at", "failure", "passed")


def columns(rows: list[dict], inputs: list[str]) -> list[str]:
    cols = list(FIRST) + list(inputs) + list(STATUS)
    seen = set(cols)
    for r in rows:
        for k in r:
            if k not in seen and not k.startswith("_"):
                seen.add(k)
                cols.append(k)
    return cols


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def to_csv(rows: list[dict], cols: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write(rows: list[dict], inputs: list[str], out_dir: Path, name: str) -> tuple[Path, Path]:
    """Write <out_dir>/<name>.csv and .parquet; returns both paths."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = columns(rows, inputs)
    csv_path = out_dir / f"{name}.csv"
    atomic.write_bytes(csv_path, to_csv(rows, cols).encode())
    arrays = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {bool}:
            typ = pa.bool_()
        elif kinds <= {int} and c == "point":
            typ = pa.int64()
        elif kinds <= {float, int, bool}:
            typ = pa.float64()
            vals = [math.nan if v is None else float(v) for v in vals]
        else:
            typ = pa.string()
            vals = [None if v is None else _cell(v) for v in vals]
        arrays[c] = pa.array(vals, type=typ)
    table = pa.table(arrays)
    pq_path = out_dir / f"{name}.parquet"
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    atomic.write_bytes(pq_path, sink.getvalue().to_pybytes())
    return csv_path, pq_path


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
