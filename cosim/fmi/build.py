"""Generate, compile and pack an FMI 2.0 or 3.0 FMU from a `System` — deterministically.

Both versions compile the same generic wrapper (c/fmu_wrapper.c) over the same model part;
`-DFMI_VERSION=3` switches its exported API to c/fmi3_functions.c.

The GUID is a hash of everything that goes into the FMU (sources, build command,
modelDescription.xml without its GUID), so an unchanged model gives an identical GUID, and
an existing FMU with that GUID is not rebuilt. Zip entries have fixed order, timestamps and
permissions, so the same model gives a byte-identical file.
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from cosim import atomic, provenance
from cosim.modeling import System

from . import codegen, description

C_DIR = Path(__file__).parent / "c"
WRAPPER_SOURCES = ("fmu_wrapper.c", "model.h")
WRAPPER_SOURCES_3 = WRAPPER_SOURCES + ("fmi3_functions.c",)   # #included by fmu_wrapper.c
PLATFORM = {2: "linux64", 3: "x86_64-linux"}                    # binaries/<platform>/
SOURCE_FILES = ["fmu_wrapper.c", "model.c", "model_casadi.c"]  # compiled, in this order
CFLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=gnu99", "-s",
          "-Wl,--build-id=none"]
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class BuildError(RuntimeError):
    """The FMU could not be built (compiler missing or failing, bad output path)."""


@dataclass
class Generated:
    """Every text file of the FMU except the binary, with the GUID filled in (a controller
    built from a design also carries resources/provenance.json, cosim.provenance)."""
    guid: str
    files: dict[str, str]  # archive path -> text


def fmi_headers_dir(fmi: int = 2) -> Path:
    """The standard FMI headers, from the installed fmpy package (never copied here)."""
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    need = ["fmi2FunctionTypes.h", "fmi2TypesPlatform.h"] + (
        ["fmi2Functions.h"] if fmi == 2 else ["fmi3Functions.h", "fmi3FunctionTypes.h",
                                              "fmi3PlatformTypes.h"])
    missing = [h for h in need if not (d / h).is_file()]
    if missing:
        raise BuildError(f"FMI {fmi}.0 headers {', '.join(missing)} not found in {d} "
                         "(is fmpy installed?)")
    return d


def compile_command(system: System, headers: str | None = None, fmi: int = 2) -> list[str]:
    headers = headers or f"$(FMI{fmi}_HEADERS)"
    version = ["-DFMI_VERSION=3"] if fmi == 3 else []
    return (["gcc"] + CFLAGS + version + [f"-I{headers}", "-I.", "-o", f"{system.name}.so"]
            + SOURCE_FILES + ["-lm"])


def generate(system: System, fmi: int = 2, arrays: bool = True) -> Generated:
    """Every file of the FMU; `arrays` (3.0 only): vectors of one unit as 3.0 arrays
    (description3), False for an all-scalar 3.0 FMU."""
    funcs = codegen.casadi_functions(system)
    src = {
        "config.h": codegen.config_h(system, funcs),
        "model.c": codegen.model_c(system, _layout3(system, arrays) if fmi == 3 else None),
        "model_casadi.c": codegen.casadi_c(funcs),
    }
    for name in (WRAPPER_SOURCES_3 if fmi == 3 else WRAPPER_SOURCES):
        src[name] = (C_DIR / name).read_text()
    src["buildDescription.txt"] = _build_text(system, fmi)
    placeholder = codegen.GUID_PLACEHOLDER
    if fmi == 3:
        from . import description3
        xml = description3.model_description(system, placeholder, arrays)
        src["buildDescription.xml"] = description3.build_description(system, SOURCE_FILES)
    else:
        xml = description.model_description(system, placeholder, SOURCE_FILES)
    h = hashlib.sha256()
    for name in sorted(src):
        h.update(name.encode() + b"\0" + src[name].encode() + b"\0")
    h.update(xml.encode())
    h.update(" ".join(compile_command(system, fmi=fmi)).encode())
    prov = provenance.of_system(system)
    prov = provenance.to_json(prov) if prov else None
    if prov is not None:        # (the modelDescription names its sha256 too)
        h.update(provenance.RESOURCE.encode() + b"\0" + prov.encode())
    d = h.hexdigest()
    guid = "{%s-%s-%s-%s-%s}" % (d[0:8], d[8:12], d[12:16], d[16:20], d[20:32])
    files = {f"sources/{k}": v.replace(placeholder, guid) for k, v in src.items()}
    files["modelDescription.xml"] = xml.replace(placeholder, guid)
    files["documentation/index.html"] = description.documentation(system, fmi)
    if prov is not None:
        files[provenance.RESOURCE] = prov
    return Generated(guid, files)


def _layout3(system: System, arrays: bool):
    from . import description3
    return description3.layout(system, arrays)


def _build_text(system: System, fmi: int = 2) -> str:
    headers = ("fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h" if fmi == 2 else
               "fmi3Functions.h, fmi3FunctionTypes.h, fmi3PlatformTypes.h, fmi2FunctionTypes.h,\n"
               "fmi2TypesPlatform.h")
    return (f"Rebuild {system.name} (Linux, gcc) from this directory with the standard FMI "
            f"headers\n({headers}) in $(FMI{fmi}_HEADERS):\n\n"
            f"    {' '.join(compile_command(system, fmi=fmi))}\n\n"
            f"fmu_wrapper.c and model.h are the generic FMI wrapper (FMI_VERSION 3 switches its\n"
            f"API to fmi3_functions.c); config.h and model.c the generated model tables;\n"
            f"model_casadi.c the casadi-generated equations.\n")


def existing_guid(fmu: Path) -> str | None:
    """GUID (FMI 3.0: instantiation token) of an already built FMU, or None if there is none
    or it is unreadable."""
    try:
        with zipfile.ZipFile(fmu) as z:
            xml = z.read("modelDescription.xml").decode()
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    for attr in (' guid="', ' instantiationToken="'):
        i = xml.find(attr)
        if i >= 0:
            j = i + len(attr)
            return xml[j: xml.find('"', j)]
    return None


def _reusable(out: Path, guid: str, binary: str) -> bool:
    """Whether the FMU already at `out` is this very build, whole: the same GUID, and every
    member intact with its binary built for it (integrity.built_problem). A damaged one is
    said in one line (stderr) and built again; one of another GUID is simply out of date."""
    from .integrity import built_problem
    if not out.is_file():
        return False
    have = existing_guid(out)
    if have is not None and have != guid:
        return False
    why = built_problem(out, guid, binary) if have is not None else "not a readable FMU"
    if why is None:
        return True
    print(f"warning: {out}: damaged ({why}); building it again", file=sys.stderr)
    return False


def compile_binary(system: System, sources: dict[str, str], workdir: Path, fmi: int = 2
                   ) -> bytes:
    if shutil.which("gcc") is None:
        raise BuildError("gcc not found on PATH: it is needed to compile FMUs")
    for name, text in sources.items():
        (workdir / name).write_text(text)
    cmd = compile_command(system, str(fmi_headers_dir(fmi)), fmi)
    res = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
    if res.returncode != 0:
        raise BuildError(f"compiling {system.name} failed:\n{res.stderr[-4000:]}")
    return (workdir / f"{system.name}.so").read_bytes()


def _zip(path: Path, entries: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            info.create_system = 3
            z.writestr(info, entries[name], compresslevel=9)


def build_fmu(system: System, out_dir="fmus", force: bool = False, verbose: bool = False,
              fmi: int = 2, arrays: bool = True) -> Path:
    """Write ``<out_dir>/<system.name>.fmu`` (ME + CS, FMI `fmi`.0) and return its path.

    `arrays=False` (FMI 3.0): every variable a scalar, for importers that cannot read arrays.

    Skips the build when an FMU with the same content hash (GUID) is already there and whole
    (a damaged one is rebuilt with a warning), unless `force`. The file is replaced
    atomically, so concurrent builders never see half a zip.
    """
    if not isinstance(system, System):
        raise BuildError(f"build_fmu needs a cosim.modeling.System (what model() or "
                         f"system(design) return), got {type(system).__name__}")
    out_dir = Path(out_dir)
    out = out_dir / f"{system.name}.fmu"
    t0 = time.perf_counter()
    if fmi not in PLATFORM:
        raise BuildError(f"FMI version {fmi!r}: this exporter writes FMI 2 or 3")
    gen = generate(system, fmi, arrays)
    binary_name = f"binaries/{PLATFORM[fmi]}/{system.name}.so"
    if not force and _reusable(out, gen.guid, binary_name):
        if verbose:
            print(f"{out}: up to date")
        return out
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BuildError(f"cannot create output directory {out_dir}: {e}") from None
    sources = {k[len("sources/"):]: v for k, v in gen.files.items() if k.startswith("sources/")}
    with tempfile.TemporaryDirectory(prefix=f"cosim_fmi_{system.name}_") as tmp:
        binary = compile_binary(system, sources, Path(tmp), fmi)
    entries = {k: v.encode() for k, v in gen.files.items()}
    entries[binary_name] = binary
    with atomic.replacing(out, mode=0o644) as tmpname:
        _zip(tmpname, entries)
    if verbose:
        print(f"{out}: built in {time.perf_counter() - t0:.2f} s", file=sys.stdout)
    return out
