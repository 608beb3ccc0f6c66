"""FMUs for every OS: Linux (gcc), Windows and macOS on Intel and Apple silicon (zig, from the
same sources). The Windows and macOS binaries are built and read here, never run: their
export tables (read with lief, an independent PE/Mach-O reader) must list every function the
standard's headers declare, for the right CPU; the build stays byte-for-byte reproducible;
the zig compiler gives the same results as gcc where both can be run (Linux)."""
from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from cosim.fmi import build_fmu
from cosim.fmi.build import SOURCE_FILES, fmi_headers_dir
from cosim.fmi.platforms import ALL, Platform, compile_line
from tests.conftest import load_any_system

import lief     # pinned (test extra), as ziglang is (the build): a missing one fails, never skips


def _declared(fmi: int) -> set[str]:
    """Every function the standard's header declares for export (fmpy's copy of it)."""
    text = (fmi_headers_dir(fmi) / f"fmi{fmi}Functions.h").read_text()
    return set(re.findall(rf"^\s*FMI{fmi}_Export\s+\w+TYPE\s+(fmi{fmi}\w+);", text, re.M))


# The vendor function our FMUs declare (ParameterDerivatives jacobian="cosimGetJacobian").
VENDOR = {"cosimGetJacobian"}

# Symbols every macOS dylib exports, whatever its source (the linker defines them).
MACHO_LINKER = {"__mh_dylib_header", "___dso_handle"}


def _exports(data: bytes) -> tuple[str, list[tuple[str, set[str]]]]:
    """(format, [(cpu, exported names)]) of one library, names without Mach-O's '_'."""
    if data[:2] == b"MZ":
        pe = lief.PE.parse(list(data))
        return "PE", [(str(pe.header.machine).split(".")[-1],
                       {e.name for e in pe.get_export().entries})]
    if data[:4] == b"\x7fELF":
        elf = lief.ELF.parse(list(data))
        return "ELF", [(str(elf.header.machine_type).split(".")[-1],
                        {s.name for s in elf.exported_symbols})]
    fat = lief.MachO.parse(list(data))
    out = []
    for b in fat:
        names = {s.name for s in b.exported_symbols}
        assert MACHO_LINKER <= names | MACHO_LINKER
        out.append((str(b.header.cpu_type).split(".")[-1],
                    {n[1:] for n in names - MACHO_LINKER}))
    return "MachO", out


EXPECTED = {   # FMI version -> archive folder -> (format, CPUs)
    2: {"linux64": ("ELF", ["X86_64"]), "win64": ("PE", ["AMD64"]),
        "darwin64": ("MachO", ["X86_64", "ARM64"])},
    3: {"x86_64-linux": ("ELF", ["X86_64"]), "x86_64-windows": ("PE", ["AMD64"]),
        "x86_64-darwin": ("MachO", ["X86_64"]), "aarch64-darwin": ("MachO", ["ARM64"])},
}


@pytest.fixture(scope="module")
def every_os(tmp_path_factory):
    """dip_payload (plant) and dip_payload_lqr (controller), FMI 2.0 and 3.0, every OS."""
    out = tmp_path_factory.mktemp("every_os")
    return {(fmi, name): build_fmu(load_any_system(name), out / f"fmi{fmi}", fmi=fmi,
                                   platforms=ALL)
            for fmi in (2, 3) for name in ("dip_payload", "dip_payload_lqr")}


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_binary_exports_exactly_the_fmi_api_for_its_cpu(every_os, fmi):
    api = _declared(fmi)
    assert len(api) == (44 if fmi == 2 else 75)
    api |= VENDOR
    for name in ("dip_payload", "dip_payload_lqr"):
        with zipfile.ZipFile(every_os[fmi, name]) as z:
            binaries = {n.split("/")[1]: z.read(n) for n in z.namelist()
                        if n.startswith("binaries/")}
        assert sorted(binaries) == sorted(EXPECTED[fmi]), name
        for folder, data in binaries.items():
            fmt, slices = _exports(data)
            want_fmt, cpus = EXPECTED[fmi][folder]
            assert fmt == want_fmt and [c for c, _ in slices] == cpus, (name, folder)
            for cpu, names in slices:
                assert names == api, (name, folder, cpu, sorted(names ^ api)[:5])


def test_apple_silicon_slices_are_signed_and_every_macos_build_targets_macos_11(every_os):
    """arm64 macOS loads only signed code (zig signs ad hoc); both slices say macOS 11.0."""
    with zipfile.ZipFile(every_os[3, "dip_payload"]) as z:
        arm = lief.MachO.parse(list(z.read("binaries/aarch64-darwin/dip_payload.dylib"))).at(0)
        intel = lief.MachO.parse(list(z.read("binaries/x86_64-darwin/dip_payload.dylib"))).at(0)
    assert arm.has_code_signature
    assert list(arm.build_version.minos) == list(intel.build_version.minos) == [11, 0, 0]


@pytest.mark.parametrize("key", [(2, "dip_payload"), (2, "dip_payload_lqr"),
                                 (3, "dip_payload"), (3, "dip_payload_lqr")])
def test_fmpy_validates_the_every_os_fmus(every_os, key):
    from fmpy import supported_platforms
    assert validate_fmu(str(every_os[key])) == []
    # fmpy's own reading of the layout (it names 3.0's tuples by their 2.0 names)
    assert sorted(supported_platforms(str(every_os[key]))) == \
        ["c-code", "darwin64", "linux64", "win64"]


def test_every_os_build_is_byte_identical_twice_and_reused(every_os, tmp_path):
    again = build_fmu(load_any_system("dip_payload"), tmp_path, fmi=2, platforms=ALL,
                      force=True)
    assert again.read_bytes() == every_os[2, "dip_payload"].read_bytes()
    stamp = again.stat().st_mtime_ns
    build_fmu(load_any_system("dip_payload"), tmp_path, fmi=2, platforms=ALL)
    build_fmu(load_any_system("dip_payload"), tmp_path, fmi=2, platforms=["linux64"])
    assert again.stat().st_mtime_ns == stamp       # a superset serves a narrower request


def test_a_linux_only_fmu_gets_the_other_platforms_and_keeps_its_binary(every_os, tmp_path):
    lin = build_fmu(load_any_system("dip_payload"), tmp_path, platforms=["linux64"])
    with zipfile.ZipFile(lin) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == \
            ["binaries/linux64/dip_payload.so"]
    full = build_fmu(load_any_system("dip_payload"), tmp_path, platforms=ALL)
    assert full.read_bytes() == every_os[2, "dip_payload"].read_bytes()


def test_a_windows_binary_cut_short_is_rebuilt_with_one_warning(every_os, tmp_path, capsys):
    src = every_os[2, "dip_payload"]
    out = tmp_path / "dip_payload.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(out, "w") as w:
        for n in z.namelist():
            d = z.read(n)
            w.writestr(n, d[: len(d) // 2] if n.endswith(".dll") else d)
    build_fmu(load_any_system("dip_payload"), tmp_path, platforms=ALL)
    err = capsys.readouterr().err.splitlines()
    assert err == [f"warning: {out}: damaged (binaries/win64/dip_payload.dll is not a whole "
                   f"shared library); building it again"]
    assert out.read_bytes() == src.read_bytes()


def test_zig_built_linux_binary_gives_gccs_results(tmp_path):
    """gcc stays the Linux compiler; zig's clang, with the flags of the Windows and macOS
    builds, compiled for Linux from the FMU's own sources, must give the same trajectories
    in both interfaces (the one OS where both can run)."""
    gcc_fmu = build_fmu(load_any_system("dip_payload"), tmp_path / "gcc", platforms=["linux64"])
    src = tmp_path / "src"
    with zipfile.ZipFile(gcc_fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
        z.extractall(src)
    zig = Platform("zig-linux", "linux64", "x86_64-linux", "so", "x86_64-linux-gnu",
                   ("-ffp-contract=off",))
    from cosim.fmi.build import CFLAGS
    from cosim.fmi.platforms import zig_command
    import subprocess
    cmd = compile_line(zig, CFLAGS, [], str(fmi_headers_dir(2)), "zig.so", SOURCE_FILES)
    res = subprocess.run(zig_command() + cmd[1:], cwd=src / "sources", capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr
    zig_so = (src / "sources" / "zig.so").read_bytes()
    assert zig_so != members["binaries/linux64/dip_payload.so"]   # really another compiler
    members["binaries/linux64/dip_payload.so"] = zig_so
    zig_fmu = tmp_path / "zig" / "dip_payload.fmu"
    zig_fmu.parent.mkdir()
    with zipfile.ZipFile(zig_fmu, "w") as z:
        for n, d in members.items():
            z.writestr(n, d)
    start = {"theta_start": 0.2, "phi_start": -0.1}
    for fmi_type in ("ModelExchange", "CoSimulation"):
        a, b = (simulate_fmu(str(f), fmi_type=fmi_type, stop_time=2.0, output_interval=0.01,
                             start_values=start, relative_tolerance=1e-10)
                for f in (gcc_fmu, zig_fmu))
        for name in a.dtype.names[1:]:
            scale = max(1.0, float(np.max(np.abs(a[name]))))
            assert np.max(np.abs(a[name] - b[name])) <= 1e-9 * scale, (fmi_type, name)
        assert np.ptp(a[a.dtype.names[1]]) > 1e-3          # it moved: not a trivial match


def test_a_missing_zig_or_an_unknown_platform_is_one_line(tmp_path, monkeypatch, capsys):
    from cosim.fmi.__main__ import main
    real = __import__("importlib.util").util.find_spec
    monkeypatch.setattr("importlib.util.find_spec",
                        lambda name, *a: None if name == "ziglang" else real(name, *a))
    assert main(["--out", str(tmp_path), "--platforms", "win64", "dip_payload"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == ["error: zig not found: Windows and macOS binaries are cross-compiled with "
                   "pip's ziglang==0.17.0 (pip install ziglang==0.17.0), or build for Linux "
                   "only with --platforms linux64"]
    assert not (tmp_path / "dip_payload.fmu").exists()
    assert main(["--out", str(tmp_path), "--platforms", "win32", "dip_payload"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "error: --platforms: unknown platform 'win32'; valid: linux64, win64, darwin64, "
        "darwin-aarch64 or all (comma-separated)"]
    monkeypatch.setenv("COSIM_PLATFORMS", "linux32")
    assert main(["--out", str(tmp_path), "dip_payload"]) == 2
    assert "COSIM_PLATFORMS: unknown platform 'linux32'" in capsys.readouterr().err


def test_whole_library_checks_see_a_cut_and_leave_other_tools_32_bit_slices_alone(every_os):
    """The reuse and export-ssp checks (integrity.whole_library): every binary of ours is
    whole, the same cut short is not; a universal file with a 32-bit slice (other tools'
    older FMUs) is not refused for it."""
    import struct
    from cosim.fmi.binformat import universal, whole_macho
    from cosim.fmi.integrity import whole_library
    with zipfile.ZipFile(every_os[2, "dip_payload"]) as z:
        for n in z.namelist():
            if n.startswith("binaries/"):
                data = z.read(n)
                assert whole_library(n, data) is True, n
                assert whole_library(n, data[: len(data) - 100]) is False, n
        fat = z.read("binaries/darwin64/dip_payload.dylib")
    i386 = struct.pack("<7I", 0xFEEDFACE, 7, 3, 6, 0, 0, 0) + b"\0" * 100
    slices = [struct.unpack_from(">iiIII", fat, 8 + 20 * i) for i in range(2)]
    x86 = fat[slices[0][2]: slices[0][2] + slices[0][3]]
    mixed = struct.pack(">II", 0xCAFEBABE, 2) + struct.pack(">iiIII", 7, 3, 4096, len(i386), 12) \
        + struct.pack(">iiIII", slices[0][0], slices[0][1], 8192, len(x86), 12)
    mixed = mixed + b"\0" * (4096 - len(mixed)) + i386 + b"\0" * (4096 - len(i386)) + x86
    assert whole_macho(mixed)
    assert universal([x86]) == x86


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_every_plant_and_controller_for_every_os_validates_and_exports_the_api(fmi, tmp_path):
    """make test-slow: every FMU `make fmus` builds, for every OS (about 80 s each version)."""
    from cosim.workspace import SkipBuild, controller_names, plant_names
    api = _declared(fmi)
    for name in plant_names() + controller_names():
        try:
            system = load_any_system(name)
        except SkipBuild:
            continue
        path = build_fmu(system, tmp_path, fmi=fmi, platforms=ALL)
        want = api | VENDOR        # exported by all (declared where it works)
        assert validate_fmu(str(path)) == [], name
        with zipfile.ZipFile(path) as z:
            for n in z.namelist():
                if n.startswith("binaries/"):
                    for _, names in _exports(z.read(n))[1]:
                        assert names == want, (name, n)
