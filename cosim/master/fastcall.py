"""Session.advance's one call into the kernel, as a tiny CPython extension (fastcall.c).

Built at first use into the kernel's cache folder (named by the source, the compiler flags
and the Python version), loaded from there. `advance_to(kernel, k_stop)` sets the plan's
k_stop and runs the kernel to it; where the extension cannot be built (no gcc, no Python
headers) the same call goes through ctypes, only slower (about 0.5 us a call).
"""
from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import subprocess
import sys
import sysconfig
from pathlib import Path

from .. import atomic

SRC = Path(__file__).with_name("fastcall.c")
_mod = None
_tried = False


class _NoBuild(Exception):
    """gcc gave no usable extension: nothing is cached, the ctypes path is used."""


def _build():
    from .kernel import CFLAGS, GCC_TIMEOUT_S, cache_dir, complete_elf
    include = sysconfig.get_paths().get("include")
    if not include or not (Path(include) / "Python.h").is_file():
        return None
    src = SRC.read_bytes()
    key = hashlib.sha256(src + " ".join(CFLAGS).encode() + sys.version.encode()).hexdigest()[:16]
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    so = d / f"_cosim_fastcall_{key}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
    if so.is_file() and not complete_elf(so):
        so.unlink()
    if not so.is_file():
        try:
            with atomic.replacing(so) as tmp:
                r = subprocess.run(["gcc", *CFLAGS, f"-I{include}", "-o", str(tmp), "-x", "c",
                                    "-"], input=src, capture_output=True, timeout=GCC_TIMEOUT_S)
                if r.returncode != 0 or not complete_elf(tmp):
                    raise _NoBuild
        except _NoBuild:
            return None
    loader = importlib.machinery.ExtensionFileLoader("_cosim_fastcall", str(so))
    spec = importlib.util.spec_from_file_location("_cosim_fastcall", str(so), loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def advance_to_fn():
    """The extension's advance_to, or None (then callers use ctypes)."""
    global _mod, _tried
    if not _tried:
        _tried = True
        try:
            _mod = _build()
        except (OSError, subprocess.SubprocessError, ImportError):
            _mod = None
    return None if _mod is None else _mod.advance_to
