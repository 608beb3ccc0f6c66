"""The content hash of the code that decides results, for the caches of runs (the report's),
coupling margins and sweep points: a change to the master, a solver default, a metric or
a verdict rule then recomputes what it could have changed, instead of serving numbers the
current code would not give.

It covers every .py and .c file of the cosim package except the report's own (cosim/report
draws and writes pages; it decides no number). Models, controllers and designs reach the
results through the FMUs, whose bytes the caches already hash.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent
_LEFT_OUT = ("report",)


def code_files() -> list[Path]:
    """The files hashed, in a fixed order."""
    files = [p for p in ROOT.rglob("*") if p.suffix in (".py", ".c") and p.is_file()
             and "__pycache__" not in p.parts
             and p.relative_to(ROOT).parts[0] not in _LEFT_OUT]
    return sorted(files, key=lambda p: p.relative_to(ROOT).as_posix())


@functools.lru_cache(maxsize=None)
def code_hash() -> str:
    h = hashlib.sha256(b"cosim code 1\n")
    for p in code_files():
        h.update(p.relative_to(ROOT).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()
