"""Is an FMU file whole? Checks the build runs before it reuses an FMU it built earlier, and
export-ssp before it packs one.

The build skips a model whose GUID (a hash of its generated content) equals the GUID in the
existing FMU, which reads only the modelDescription. A file cut short, with a flipped byte in
its binary, without its binary, or whose binary was built for another modelDescription passes
that; here every member's CRC is tested and each binary must be a whole shared library of its
OS (ELF, PE, Mach-O) that carries the GUID beside it (the wrapper compares them at
instantiation).
"""
from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

from . import binformat

_ZIP_ERRORS = (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError, zlib.error)


def whole_elf(data: bytes) -> bool:
    """A 64-bit ELF image whose section headers lie inside it (not cut short)."""
    from ..elf import whole_elf as whole
    return whole(data[:64], len(data))


def whole_library(name: str, data: bytes) -> bool | None:
    """Whether the binary at archive path `name` is a whole library of its kind (by suffix);
    None for a member that is no library this checks."""
    if not name.startswith("binaries/"):
        return None
    if name.endswith(".so"):
        return whole_elf(data)
    if name.endswith(".dll"):
        return binformat.whole_pe(data)
    if name.endswith(".dylib"):
        return binformat.whole_macho(data)
    return None


def archive_problem(fmu: Path) -> str | None:
    """Why any FMU (ours or not) is damaged: not a zip, a CRC error, a binary (.so, .dll,
    .dylib) that is not a whole library; None when none of these."""
    try:
        with zipfile.ZipFile(fmu) as z:
            bad = z.testzip()
            if bad is not None:
                return f"member {bad} fails its CRC check"
            for n in z.namelist():
                if whole_library(n, z.read(n)) is False:
                    return f"{n} is not a whole shared library"
    except _ZIP_ERRORS as e:
        return f"not a readable FMU ({type(e).__name__})"
    return None


def built_problem(fmu: Path, guid: str, binaries) -> str | None:
    """Why `fmu`, an FMU this project built whose modelDescription has `guid`, cannot be
    reused as it is (each member of `binaries`, one archive path or several, must be there,
    whole, and built with that GUID); None when it can."""
    why = archive_problem(fmu)
    if why:
        return why
    for binary in [binaries] if isinstance(binaries, str) else binaries:
        try:
            with zipfile.ZipFile(fmu) as z:
                if binary not in z.namelist():
                    return f"{binary} is missing"
                data = z.read(binary)
        except _ZIP_ERRORS as e:
            return f"not a readable FMU ({type(e).__name__})"
        if whole_library(binary, data) is False:
            return f"{binary} is not a whole shared library"
        if guid.encode() not in data:
            return f"{binary} was not built for its modelDescription (GUID missing)"
    return None
