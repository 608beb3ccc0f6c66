"""Hand-written C test FMUs (tests/fmi_models/c/<name>.c + <name>.xml), for cases the
casadi-generated FMUs cannot express (typed inputs, discrete inputs, termination).

    path = build_c_fmu("typed_probe")     # build/test-fmus/typed_probe.fmu

Rebuilt only when the source or the model description changed.
"""
from __future__ import annotations

import hashlib
import subprocess
import tempfile
import zipfile
from pathlib import Path

from cosim.fmi.build import fmi_headers_dir

HERE = Path(__file__).resolve().parent / "c"
OUT = Path(__file__).resolve().parents[2] / "build" / "test-fmus"


def build_c_fmu(name: str, variant: str | None = None) -> Path:
    """`variant`: another model description for the same C (c/<variant>.xml), packed as
    build/test-fmus/<variant>.fmu (e.g. one that declares no output dependencies)."""
    src, xml = HERE / f"{name}.c", HERE / f"{variant or name}.xml"
    # the shared headers beside the sources (osc1_model.h) are part of every build
    headers = b"".join(h.read_bytes() for h in sorted(HERE.glob("*.h")))
    digest = hashlib.sha256(src.read_bytes() + xml.read_bytes() + headers).hexdigest()[:16]
    fmu = OUT / f"{variant or name}.fmu"
    stamp = OUT / f"{variant or name}.fmu.src"
    if fmu.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return fmu
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / f"{name}.so"
        subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-Wall", "-Werror",
                        f"-I{fmi_headers_dir()}", "-o", str(so), str(src), "-lm"], check=True)
        part = Path(tmp) / "part.fmu"
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(xml, "modelDescription.xml")
            # FMI 3.0 names the platform folder <arch>-<os>
            plat = "x86_64-linux" if b'fmiVersion="3.0"' in xml.read_bytes() else "linux64"
            z.write(so, f"binaries/{plat}/{name}.so")
            z.write(src, f"sources/{name}.c")
            for h in sorted(HERE.glob("*.h")):
                if h.name.encode() in src.read_bytes():
                    z.write(h, f"sources/{h.name}")
        part.replace(fmu)
    stamp.write_text(digest)
    return fmu
