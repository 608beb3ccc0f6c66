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


def problem(fmu: Path) -> str | None:
    """Why `fmu` is not a whole, self-consistent FMU, or None."""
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
