"""Finished points on disk, so that an interrupted sweep resumes where it stopped.

A point's key hashes everything its row depends on: the scenario file's content and that of
the table files it reads, the point (where each value goes and the value's exact bits), the
FMUs' GUIDs and bytes, the sweep's extra expectations and measures, and the engine. Each
finished point is one JSON file `<dir>/points/<key>.json`, written to a temp file and renamed,
so a Ctrl-C leaves either the whole row or nothing.

A cached file is never trusted blindly: it carries its key, its point and scenario and a
checksum of its row, and one that is truncated, edited, another point's or not a point file
at all is run again (the sweep warns how many). Rows of infrastructure failures (a worker or
the scheduler lost) are not stored: they say nothing about the point.
"""
from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

from .. import atomic
from ..content_key import content_key


FORMAT = 2          # bump when a row's meaning changes: old cached rows are then ignored


def point_key(text: str, guids, assignments, values, expect=(), measures=(), engine=None,
              data=()) -> str:
    """`data`: content hashes of the FMUs and table files the scenario reads; the code that
    decides results is in the key too (cosim.content_key)."""
    return content_key(f"sweep point {FORMAT}", text, sorted(guids), sorted(data),
                       [[a.section, a.owner, a.key, a.unit, float(a.factor)] for a in assignments],
                       [float(v) for v in values], list(expect), list(measures), engine)


def _digest(key: str, row) -> str:
    return hashlib.sha256((key + "\0" + json.dumps(row, sort_keys=True)).encode()).hexdigest()


class PointStore:
    def __init__(self, directory: Path, earlier: Path | None = None):
        """`earlier`: the folder of the same sweep in the layout before results/sweeps/,
        read only: its valid points are copied into this store and never changed there."""
        self.dir = Path(directory) / "points"
        self.earlier = Path(earlier) / "points" if earlier is not None else None
        self.damaged = 0            # cached files found unusable (run again)
        self.from_earlier = 0       # points taken from `earlier`

    def _file(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def get(self, key: str, point=None, scenario=None) -> dict | None:
        """The cached row of `key`, or None (missing, or not a whole, untouched file of this
        very point: then counted in `damaged` and run again)."""
        f = self._file(key)
        if not f.exists() and not f.is_symlink():
            row = self._earlier(key, point, scenario)
            if row is not None:
                self.put(key, row)
                self.from_earlier += 1
            return row
        return self._read(f, key, point, scenario)

    def _earlier(self, key, point, scenario):
        if self.earlier is None:
            return None
        f = self.earlier / f"{key}.json"
        if not f.is_file() or f.is_symlink():
            return None
        return self._read(f, key, point, scenario)

    def _read(self, f: Path, key: str, point, scenario) -> dict | None:
        try:
            doc = json.loads(f.read_text())
            ok = (isinstance(doc, dict) and doc.get("key") == key
                  and isinstance(doc.get("row"), dict)
                  and doc.get("sum") == _digest(key, doc["row"]))
            row = _decode(doc["row"]) if ok else None
            ok = ok and (point is None or row.get("point") == point) and \
                (scenario is None or row.get("scenario") == scenario) and \
                row.get("status") in STATUSES
        except (OSError, ValueError, TypeError, AttributeError, RecursionError):
            ok, row = False, None
        if not ok:
            self.damaged += 1
            return None
        return row

    def put(self, key: str, row: dict) -> None:
        if row.get("_infra"):
            return                  # a lost worker says nothing about the point
        self.dir.mkdir(parents=True, exist_ok=True)
        f = self._file(key)
        if f.is_dir() and not f.is_symlink():
            shutil.rmtree(f)        # our cache's own name: nothing else belongs there
        enc = _encode(row)
        # a full disk, ulimit -f: no half point file left behind, the OSError names `f`
        atomic.write_json(f, {"key": key, "sum": _digest(key, enc), "row": enc})


STATUSES = ("ok", "diverged", "failed", "error", "invalid")


def _encode(row: dict) -> dict:
    # floats as hex strings: exact, and NaN/inf survive (plain JSON has no NaN)
    return {k: ({"f": v.hex()} if isinstance(v, float) else v) for k, v in row.items()}


def _decode(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            if set(v) != {"f"} or not isinstance(v["f"], str):
                raise ValueError(f"cell {k!r} is not a value")
            v = float.fromhex(v["f"])
        elif isinstance(v, float) or isinstance(v, (list, dict)):
            raise ValueError(f"cell {k!r} is not as written")      # floats are stored as hex
        out[k] = v
    return out


def is_nan(x) -> bool:
    return isinstance(x, float) and math.isnan(x)
