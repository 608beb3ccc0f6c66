"""Finished points on disk, so that an interrupted sweep resumes where it stopped.

A point's key hashes everything its row depends on: the scenario file's content, the point
(where each value goes and the value's exact bits), the FMUs' GUIDs, the sweep's extra
expectations and measures, and the engine. Each finished point is one JSON file
`<dir>/points/<key>.json`, written to a temp file and renamed, so a Ctrl-C leaves either the
whole row or nothing.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path


FORMAT = 1          # bump when a row's meaning changes: old cached rows are then ignored


def point_key(text: str, guids, assignments, values, expect=(), measures=(), engine=None) -> str:
    h = hashlib.sha256()
    parts = [f"format {FORMAT}", text, repr(sorted(guids)),
             repr([(a.section, a.owner, a.key, a.unit, float(a.factor).hex()) for a in assignments]),
             repr([float(v).hex() for v in values]), _canon(list(expect)),
             _canon(list(measures)), repr(engine)]
    for p in parts:
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()


def _canon(obj) -> str:
    return json.dumps(_plain(obj), sort_keys=True)


def _plain(o):
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, float):
        return o.hex()
    return o


class PointStore:
    def __init__(self, directory: Path):
        self.dir = Path(directory) / "points"

    def _file(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def get(self, key: str) -> dict | None:
        f = self._file(key)
        try:
            return json.loads(f.read_text(), object_hook=_restore)
        except (OSError, ValueError):
            return None             # missing, or not a whole file: run the point again

    def put(self, key: str, row: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        f = self._file(key)
        tmp = f.with_name(f".{f.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"row": _encode(row)}, sort_keys=False))
        os.replace(tmp, f)


def _encode(row: dict) -> dict:
    # floats as hex strings: exact, and NaN/inf survive (plain JSON has no NaN)
    return {k: ({"f": v.hex()} if isinstance(v, float) else v) for k, v in row.items()}


def _restore(d):
    if set(d) == {"f"} and isinstance(d["f"], str):
        return float.fromhex(d["f"])
    if set(d) == {"row"}:
        return d["row"]
    return d


def is_nan(x) -> bool:
    return isinstance(x, float) and math.isnan(x)
