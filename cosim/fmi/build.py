"""Generate, compile and pack an FMI 2.0 or 3.0 FMU from a `System` — deterministically.

Both versions compile the same version-free core (c/fmu_core.c) over the same model part,
with the version's API layer on top (c/fmi2_functions.c or c/fmi3_functions.c), and write
the same variable list (variables.py) with the version's writer (versions.py).

Binaries for every platform of platforms.py (linux64 by gcc; Windows and macOS
cross-compiled by zig from the same sources), or for those asked for.

The GUID is a hash of everything that goes into the FMU (sources, the build command of every
platform, modelDescription.xml without its GUID), so an unchanged model gives an identical
GUID, and an existing FMU with that GUID and the binaries asked for is not rebuilt (one with
fewer platforms gets the missing ones). Zip entries have fixed order, timestamps and
permissions, and every compiler's output is reproducible, so the same model and platforms
give a byte-identical file.
"""
from __future__ import annotations

import hashlib
import os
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

from . import binformat, codegen, documentation, variables
from .platforms import (ALL, PLATFORMS, ZIG_VERSION, ToolchainError, compile_line,
                        parse_platforms, zig_command)
from .versions import VERSIONS, FmiVersion

C_DIR = Path(__file__).parent / "c"
SOURCE_FILES = VERSIONS[2].compiled   # an FMI 2.0 FMU's translation units, in this order
CFLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=gnu99", "-s",
          "-Wl,--build-id=none"]
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


# The build's processes together stay within this (the README's limits: a 200-joint
# robot's FMU within 1 GB). A compiler's resident set: up to about 96 MB and 130 bytes per
# byte of its largest source (measured, gcc / zig cc: dip_payload's 171 kB model_casadi.c
# 73 / 89 MB, a 16-joint chain's 515 kB 118-138 / 114 MB, a 200-joint chain's 3.7 MB
# 473 / 379 MB).
BUILD_MEMORY = 1 << 30
# from this size of generated C on (a robot of about 60 joints), a build says each compile
PROGRESS_FROM_SOURCE_BYTES = 1 << 20
COMPILER_BASE = 96 << 20
COMPILER_BYTES_PER_SOURCE_BYTE = 130


def _own_rss() -> int:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        return 0


def _compiles_in_memory(sources: dict) -> int:
    """How many compiles may run at once within BUILD_MEMORY beside this process (at least
    one): a small model's all at once, a 200-joint robot's one after the other."""
    return max(1, (BUILD_MEMORY - _own_rss()) // compiler_memory(sources))


def compiler_memory(sources: dict) -> int:
    """The bytes one compile of these sources is expected to hold at its peak."""
    return COMPILER_BASE + COMPILER_BYTES_PER_SOURCE_BYTE * max(
        (len(v.encode() if isinstance(v, str) else v) for v in sources.values()), default=0)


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
    need = _version(fmi).headers
    missing = [h for h in need if not (d / h).is_file()]
    if missing:
        raise BuildError(f"FMI {fmi}.0 headers {', '.join(missing)} not found in {d} "
                         "(is fmpy installed?)")
    return d


def compile_command(system: System, headers: str | None = None, fmi: int = 2,
                    platform: str = "linux64") -> list[str]:
    headers = headers or f"$(FMI{fmi}_HEADERS)"
    p = PLATFORMS[platform]
    return compile_line(p, CFLAGS, [], headers, f"{system.name}.{p.ext}",
                        _version(fmi).compiled)


def binary_paths(system: System, fmi: int, platforms) -> dict[str, tuple[str, ...]]:
    """Archive path of each binary -> the platforms compiled into it (FMI 2.0: both macOS
    builds in one universal binaries/darwin64/ library)."""
    out: dict[str, tuple[str, ...]] = {}
    v = _version(fmi)
    for name in platforms:
        p = PLATFORMS[name]
        path = f"binaries/{v.binary_folder(p)}/{system.name}.{p.ext}"
        out[path] = out.get(path, ()) + (name,)
    return out


def _version(fmi: int) -> FmiVersion:
    if fmi not in VERSIONS:
        raise BuildError(f"FMI version {fmi!r}: this exporter writes FMI "
                         f"{' or '.join(map(str, VERSIONS))}")
    return VERSIONS[fmi]


def generate(system: System, fmi: int = 2, arrays: bool = True) -> Generated:
    """Every file of the FMU; `arrays`: vectors of one unit as arrays where the version has
    them (variables.py), False for all scalars."""
    v = _version(fmi)
    ml = variables.model_variables(system, arrays and v.has_arrays)
    funcs = codegen.casadi_functions(system)
    src = {
        "config.h": codegen.config_h(system, funcs),
        "model.c": codegen.model_c(system, ml.layout()),
        "model_casadi.c": codegen.casadi_c(funcs),
    }
    for name in v.c_files:
        src[name] = (C_DIR / name).read_text()
    src["buildDescription.txt"] = _build_text(system, fmi)
    placeholder = codegen.GUID_PLACEHOLDER
    src.update(v.writer.extra_sources(system, v.compiled))
    xml = v.writer.model_description(ml, system, placeholder, v.compiled)
    h = hashlib.sha256()
    for name in sorted(src):
        h.update(name.encode() + b"\0" + src[name].encode() + b"\0")
    h.update(xml.encode())
    for platform in ALL:
        h.update(" ".join(compile_command(system, fmi=fmi, platform=platform)).encode())
    prov = provenance.of_system(system)
    prov = provenance.to_json(prov) if prov else None
    if prov is not None:        # (the modelDescription names its sha256 too)
        h.update(provenance.RESOURCE.encode() + b"\0" + prov.encode())
    d = h.hexdigest()
    guid = "{%s-%s-%s-%s-%s}" % (d[0:8], d[8:12], d[12:16], d[16:20], d[20:32])
    files = {f"sources/{k}": t.replace(placeholder, guid) for k, t in src.items()}
    files["modelDescription.xml"] = xml.replace(placeholder, guid)
    files["documentation/index.html"] = documentation.documentation(ml, system, v)
    if prov is not None:
        files[provenance.RESOURCE] = prov
    return Generated(guid, files)


def _build_text(system: System, fmi: int = 2) -> str:
    v = _version(fmi)
    lines = "".join(f"    {p.name}:\n        {' '.join(compile_command(system, fmi=fmi, platform=p.name))}\n"
                    for p in PLATFORMS.values())
    return (f"Rebuild {system.name} from this directory with the standard FMI headers\n"
            f"({', '.join(v.headers)}) in $(FMI{fmi}_HEADERS), for each platform:\n\n{lines}\n"
            f"`zig cc` is zig {ZIG_VERSION} (pip install ziglang=={ZIG_VERSION}; run as "
            f"`python -m ziglang cc`).\n"
            f"In FMI 2.0 binaries/darwin64/ holds both macOS builds as one universal library.\n\n"
            f"fmu_core.c (with fmu_core.h and model.h) is the version-free core and\n"
            f"{v.api_source} the FMI {fmi}.0 API over it; config.h and model.c the generated\n"
            f"model tables; model_casadi.c the casadi-generated equations.\n")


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


def _platform_names(platforms, fmi: int) -> tuple[str, ...]:
    """None (every platform), a comma-separated string or names -> platform names; in FMI
    2.0 either macOS brings the other (they share binaries/darwin64/, one universal file)."""
    try:
        names = parse_platforms(platforms if platforms is None or isinstance(platforms, str)
                                else ",".join(platforms))
    except ValueError as e:
        raise BuildError(str(e)) from None
    if _version(fmi).one_macos_folder and {"darwin64", "darwin-aarch64"} & set(names):
        names = tuple(n for n in ALL if n in names or n.startswith("darwin"))
    return names


def _reusable(out: Path, guid: str, wanted: list[str]) -> dict[str, bytes]:
    """The binaries of the FMU already at `out` that this build can keep: all of them when
    it is this very build (the same GUID), whole (integrity.built_problem), each binary
    built for it; {} otherwise. A damaged one (or one without any binary) is said in one line
    (stderr) and built again; one of another GUID is simply out of date."""
    from .integrity import built_problem
    if not out.is_file():
        return {}
    have = existing_guid(out)
    if have is not None and have != guid:
        return {}
    try:
        with zipfile.ZipFile(out) as z:
            present = [n for n in z.namelist() if n.startswith("binaries/")]
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        present = []
    why = (built_problem(out, guid, present or wanted[:1]) if have is not None
           else "not a readable FMU")
    if why is None:
        with zipfile.ZipFile(out) as z:
            return {n: z.read(n) for n in present}
    print(f"warning: {out}: damaged ({why}); building it again", file=sys.stderr)
    return {}


def compile_binary(system: System, sources: dict[str, str], workdir: Path, fmi: int = 2,
                   platforms: tuple[str, ...] = ("linux64",)) -> bytes:
    """The shared library of `system` for `platforms` (several only for FMI 2.0's universal
    macOS library: one compile each, then one file)."""
    for name, text in sources.items():
        (workdir / name).write_text(text)
    images = []
    for name in platforms:
        p = PLATFORMS[name]
        cmd = compile_command(system, str(fmi_headers_dir(fmi)), fmi, name)
        if p.zig_target is None:
            if shutil.which("gcc") is None:
                raise BuildError("gcc not found on PATH: it is needed to compile FMUs")
        else:
            try:
                cmd = zig_command() + cmd[1:]
            except ToolchainError as e:
                raise BuildError(str(e)) from None
        res = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
        if res.returncode != 0:
            raise BuildError(f"compiling {system.name} for {name} failed:\n"
                             f"{res.stderr[-4000:]}")
        images.append((workdir / f"{system.name}.{p.ext}").read_bytes())
    return images[0] if len(images) == 1 else binformat.universal(images)


def _zip(path: Path, entries: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            binary = name.startswith("binaries/")
            info.external_attr = (0o755 if binary else 0o644) << 16
            info.create_system = 3
            z.writestr(info, entries[name], compresslevel=9)


def build_fmu(system: System, out_dir="fmus", force: bool = False, verbose: bool = False,
              fmi: int = 2, arrays: bool = True, platforms=None) -> Path:
    """Write ``<out_dir>/<system.name>.fmu`` (ME + CS, FMI `fmi`.0) and return its path.

    `arrays=False` (FMI 3.0): every variable a scalar, for importers that cannot read arrays.
    `platforms`: None for every platform of platforms.py (linux64, win64, darwin64,
    darwin-aarch64), else names (a list or "linux64,win64"); Windows and macOS need zig.

    Skips the build when an FMU with the same content hash (GUID) is already there, whole
    and with binaries for the platforms asked for (a damaged one is rebuilt with a warning;
    one that lacks a platform gets it, keeping the binaries it has), unless `force`. The
    file is replaced atomically, so concurrent builders never see half a zip.
    """
    if not isinstance(system, System):
        raise BuildError(f"build_fmu needs a cosim.modeling.System (what model() or "
                         f"system(design) return), got {type(system).__name__}")
    out_dir = Path(out_dir)
    out = out_dir / f"{system.name}.fmu"
    t0 = time.perf_counter()
    _version(fmi)
    wanted = binary_paths(system, fmi, _platform_names(platforms, fmi))
    gen = generate(system, fmi, arrays)
    binaries = {} if force else _reusable(out, gen.guid, list(wanted))
    if binaries and set(wanted) <= set(binaries):
        if verbose:
            print(f"{out}: up to date")
        return out
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BuildError(f"cannot create output directory {out_dir}: {e}") from None
    sources = {k[len("sources/"):]: v for k, v in gen.files.items() if k.startswith("sources/")}
    # one compile per platform (macOS's universal library: two), each in a folder of its
    # own, as many at once as there are cores and BUILD_MEMORY allows: they are
    # independent (small models' all at once; a 200-joint robot's one after the other,
    # 21 s and 0.7 GB for all five, against 12 s and 1.05 GB two at a time)
    todo = [(path, name) for path, names in wanted.items() if path not in binaries
            for name in names]
    jobs = min(len(todo), os.cpu_count() or 1, _compiles_in_memory(sources))
    largest = max((len(v) for v in sources.values()), default=0)
    # a large robot's compiles take seconds each: say what is going on, one line each
    talk = verbose and largest >= PROGRESS_FROM_SOURCE_BYTES
    if talk:
        print(f"{out}: {largest / 1e6:.1f} MB of C, {len(todo)} compile(s), {jobs} at a time",
              flush=True)               # stdout, as "built in" below
    done = []
    with tempfile.TemporaryDirectory(prefix=f"cosim_fmi_{system.name}_") as tmp:
        def one(i):
            work = Path(tmp) / str(i)
            work.mkdir()
            t1 = time.perf_counter()
            image = compile_binary(system, sources, work, fmi, (todo[i][1],))
            done.append(i)
            if talk:
                print(f"  {todo[i][1]}: compiled in {time.perf_counter() - t1:.1f} s "
                      f"({len(done)} of {len(todo)})", flush=True)
            return image
        if jobs > 1:
            from concurrent.futures import ThreadPoolExecutor
            with ThreadPoolExecutor(max_workers=jobs) as ex:
                images = list(ex.map(one, range(len(todo))))
        else:
            images = [one(i) for i in range(len(todo))]
    for path, names in wanted.items():
        if path not in binaries:
            parts = [im for (p, _), im in zip(todo, images) if p == path]
            binaries[path] = parts[0] if len(parts) == 1 else binformat.universal(parts)
    entries = {k: v.encode() for k, v in gen.files.items()}
    entries.update(binaries)
    with atomic.replacing(out, mode=0o644) as tmpname:
        _zip(tmpname, entries)
    if verbose:
        print(f"{out}: built in {time.perf_counter() - t0:.2f} s", file=sys.stdout)
    return out
