"""Does an FMU carry a binary this machine can load? Checked when the plan is made, so that
`cosim check` and `cosim run` refuse it in one line naming the platforms it has, instead of
failing at t = 0 when the library is loaded.

FMI 1.0 and 2.0 name the folder binaries/<os><bits> (linux64, win64, darwin64), FMI 3.0
binaries/<arch>-<os> (x86_64-linux); the library is <modelIdentifier><extension> in it.
"""
from __future__ import annotations

import zipfile
from pathlib import Path


def _here(fmi3: bool) -> str:
    import fmpy
    return fmpy.platform_tuple if fmi3 else fmpy.platform


def binary_problem(path: Path, model_identifier: str, fmi3: bool) -> str | None:
    """Why the FMU at `path` cannot run here (no library for this platform), or None."""
    import fmpy
    plat = _here(fmi3)
    lib = f"binaries/{plat}/{model_identifier}{fmpy.sharedLibraryExtension}"
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except (zipfile.BadZipFile, OSError):
        return None                 # not a zip: reading its model description says so
    if lib in names:
        return None
    have = sorted({n.split("/")[1] for n in names
                   if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[2]})
    src = any(n.startswith("sources/") and n.endswith(".c") for n in names)
    return (f"has no binary for this platform ({lib} is missing); it has "
            + (f"binaries for {', '.join(have)}" if have else "no binaries")
            + ("; its sources/ could be compiled for this platform by the tool that made it"
               if src and not have else ""))
