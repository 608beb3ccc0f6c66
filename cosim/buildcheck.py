"""`python -m cosim.buildcheck [fmus]`: built FMUs that are damaged are removed, so that the
build that follows (make fmus) makes them again instead of trusting them.

The FMU build skips a model whose GUID (a hash of its content) equals the GUID in the
existing fmus/<name>.fmu, reading only the modelDescription. A file cut short, with a
flipped byte in its binary, or whose binary was built for another modelDescription passes
that. Here every member's CRC is tested and each binary must carry the GUID of the
modelDescription beside it (the wrapper compares them at instantiation). Only files in the
given build folder are touched; each removal is said in one line.
"""
from __future__ import annotations

import sys
import zipfile
from pathlib import Path


def whole_elf(data: bytes) -> bool:
    """A 64-bit ELF image whose section headers lie inside it (not cut short)."""
    import struct
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] != 2:
        return False
    e_shoff, = struct.unpack_from("<Q", data, 0x28)
    e_shentsize, e_shnum = struct.unpack_from("<HH", data, 0x3A)
    return 0 < e_shoff and e_shoff + e_shentsize * e_shnum <= len(data)


def archive_problem(fmu: Path) -> str | None:
    """Why any FMU (ours or not) is damaged: not a zip, a CRC error, a Linux binary that is
    not a whole ELF library; None when none of these."""
    try:
        with zipfile.ZipFile(fmu) as z:
            bad = z.testzip()
            if bad is not None:
                return f"member {bad} fails its CRC check"
            for n in z.namelist():
                if n.startswith("binaries/linux") and n.endswith(".so") and \
                        not whole_elf(z.read(n)):
                    return f"{n} is not a whole shared library"
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as e:
        return f"not a readable FMU ({type(e).__name__})"
    return None


def problem(fmu: Path) -> str | None:
    """Why `fmu` (one this project built) is not a whole, self-consistent FMU, or None."""
    try:
        with zipfile.ZipFile(fmu) as z:
            bad = z.testzip()
            if bad is not None:
                return f"member {bad} fails its CRC check"
            xml = z.read("modelDescription.xml").decode("utf-8", "replace")
            i = xml.find(' guid="')
            if i < 0:
                return "its modelDescription has no guid"
            guid = xml[i + 7: xml.index('"', i + 7)].encode()
            libs = [n for n in z.namelist() if n.startswith("binaries/") and
                    n.endswith((".so", ".dll", ".dylib"))]
            for n in libs:
                if guid not in z.read(n):
                    return f"{n} was not built for its modelDescription (GUID missing)"
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as e:
        return f"not a readable FMU ({type(e).__name__})"
    return None


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    folder = Path(args[0] if args else "fmus")
    if not folder.is_dir():
        return 0
    for fmu in sorted(folder.glob("*.fmu")):
        if not fmu.is_file() or fmu.is_symlink():
            continue
        why = problem(fmu)
        if why:
            fmu.unlink()
            print(f"{fmu}: damaged ({why}); removed, it is built again")
    return 0


if __name__ == "__main__":
    sys.exit(main())
