"""The operating systems an FMU carries binaries for, and the compiler line of each.

linux64 is compiled by the system's gcc (as before); Windows and both macOS are
cross-compiled from the same sources by zig (pip's `ziglang`, pinned: the bytes of a binary
depend on its version). zig's output is reproducible as it stands: no timestamps (its PE
timestamp is a content hash), no build paths, so the same sources give the same bytes.

In FMI 2.0 one folder serves each OS (`binaries/darwin64/` on Intel and Apple silicon
alike, which is where fmpy, the FMI Library and the Reference FMUs look), so both macOS
builds go into one universal (fat) Mach-O there; FMI 3.0 names each architecture's folder
by its platform tuple.
"""
from __future__ import annotations

import importlib.util
import os
import sys
from dataclasses import dataclass

ZIG_VERSION = "0.17.0"   # = requirements.lock's ziglang pin
MACOS_MIN = "11.0"       # the first macOS on Apple silicon; both slices share it


# clang fuses a*b+c into one rounding where the CPU has FMA (arm64); gcc's x86-64 baseline
# has none: without fusing every OS computes the same roundings
SAME_ARITHMETIC = ("-ffp-contract=off",)


@dataclass(frozen=True)
class Platform:
    name: str             # what --platforms takes
    folder2: str          # binaries/<folder2>/ in FMI 2.0
    tuple3: str           # binaries/<tuple3>/ in FMI 3.0
    ext: str              # shared library suffix
    zig_target: str | None  # None: the system's gcc
    flags: tuple[str, ...] = ()


PLATFORMS = {p.name: p for p in (
    Platform("linux64", "linux64", "x86_64-linux", "so", None),
    # casadi marks its functions dllexport on Windows; only the FMI API is to be exported
    Platform("win64", "win64", "x86_64-windows", "dll", "x86_64-windows-gnu",
             ("-DCASADI_SYMBOL_EXPORT=",) + SAME_ARITHMETIC),
    Platform("darwin64", "darwin64", "x86_64-darwin", "dylib", f"x86_64-macos.{MACOS_MIN}",
             SAME_ARITHMETIC),
    Platform("darwin-aarch64", "darwin64", "aarch64-darwin", "dylib",
             f"aarch64-macos.{MACOS_MIN}", SAME_ARITHMETIC),
)}
ALL = tuple(PLATFORMS)
NATIVE = ("linux64",)


class ToolchainError(RuntimeError):
    """A compiler needed for the platforms asked for is missing (one line)."""


ENV = "COSIM_PLATFORMS"  # the default when none is given (the tests set linux64)


def parse_platforms(text: str | None, what: str = "--platforms") -> tuple[str, ...]:
    """'linux64,win64' (or 'all') -> the platforms in the table's order; None -> the
    environment's COSIM_PLATFORMS, else all. ValueError naming the unknown one and the
    valid names."""
    if text is None:
        text, what = os.environ.get(ENV) or "all", ENV
    if text.strip() == "all":
        return ALL
    names = [t.strip() for t in text.split(",") if t.strip()]
    for n in names:
        if n not in PLATFORMS:
            raise ValueError(f"{what}: unknown platform {n!r}; valid: "
                             f"{', '.join(ALL)} or all (comma-separated)")
    if not names:
        raise ValueError(f"{what}: no platform given; valid: {', '.join(ALL)} or all")
    return tuple(n for n in ALL if n in names)


def compile_line(platform: Platform, cflags: list[str], version: list[str], headers: str,
                 output: str, sources: list[str]) -> list[str]:
    """The compiler command, as written in buildDescription.txt (zig as `zig cc`)."""
    if platform.zig_target is None:
        return ["gcc"] + cflags + version + [f"-I{headers}", "-I.", "-o", output] + sources + ["-lm"]
    # zig links no build id and no local paths; -Wl,--build-id=none is gcc/ld's
    flags = [f for f in cflags if not f.startswith("-Wl,--build-id")]
    return (["zig", "cc", "-target", platform.zig_target] + flags + list(platform.flags)
            + version + [f"-I{headers}", "-I.", "-o", output] + sources + ["-lm"])


def zig_command() -> list[str]:
    """How to run the pinned zig (`python -m ziglang`), or ToolchainError in one line."""
    if importlib.util.find_spec("ziglang") is None:
        raise ToolchainError(
            f"zig not found: Windows and macOS binaries are cross-compiled with pip's "
            f"ziglang=={ZIG_VERSION} (pip install ziglang=={ZIG_VERSION}), or build for "
            f"Linux only with --platforms linux64")
    from importlib.metadata import version
    have = version("ziglang")
    if have != ZIG_VERSION:
        raise ToolchainError(
            f"ziglang {have} is installed, the build needs ziglang=={ZIG_VERSION} (the "
            f"pinned version: binaries' bytes depend on it), or --platforms linux64")
    return [sys.executable, "-m", "ziglang"]

