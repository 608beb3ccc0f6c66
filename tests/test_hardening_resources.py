"""Exhausted resources and broken build products (issue 20): a full disk, a file-size limit,
a gcc that hangs or writes no library, a truncated kernel in the cache, an FMU whose binary
does not load. Each is one line and exit 1 (or a fallback that says why), never a traceback,
never results written somewhere else."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.test_batch_sweep import _folder

ROOT = Path(__file__).resolve().parents[1]


def _py(code, env=None, timeout=120, cwd=None):
    e = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=e, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


KERNEL = """
    from cosim.master import kernel
    try:
        kernel.library()
        print("loaded")
    except kernel.KernelUnavailable as e:
        print("unavailable:", e)
"""


def test_a_truncated_cached_kernel_is_rebuilt(tmp_path):
    env = {"COSIM_CACHE": str(tmp_path)}
    assert _py(KERNEL, env).stdout.strip() == "loaded"
    so, = (tmp_path / "kernel").glob("kernel_*.so")
    whole = so.read_bytes()
    so.write_bytes(whole[:len(whole) // 2])        # a copy cut short (it SIGBUSed every run)
    r = _py(KERNEL, env)
    assert r.returncode == 0 and r.stdout.strip() == "loaded", r.stderr
    assert so.read_bytes() == whole                 # rebuilt: gcc is deterministic here


def _fake_gcc(tmp_path, body):
    d = tmp_path / "bin"
    d.mkdir()
    g = d / "gcc"
    g.write_text("#!/bin/sh\n" + body)
    g.chmod(0o755)
    return {"PATH": f"{d}:{os.environ['PATH']}", "COSIM_CACHE": str(tmp_path / "cache")}


def test_a_compiler_output_that_is_not_a_library_is_never_cached(tmp_path):
    # writes text where the library should be, and says it succeeded
    env = _fake_gcc(tmp_path, 'while [ "$1" != "-o" ]; do shift; done; echo junk > "$2"\n')
    r = _py(KERNEL, env)
    assert "unavailable:" in r.stdout and "not an ELF file" in r.stdout, r.stdout + r.stderr
    assert not list((tmp_path / "cache" / "kernel").glob("kernel_*.so"))


def test_a_compiler_that_hangs_is_stopped(tmp_path):
    env = _fake_gcc(tmp_path, "sleep 60\n")
    r = _py("from cosim.master import kernel\nkernel.GCC_TIMEOUT_S = 2\n" +
            textwrap.dedent(KERNEL), env, timeout=40)
    assert "unavailable:" in r.stdout and "took over 2 s" in r.stdout, r.stdout + r.stderr


def test_an_fmu_that_does_not_load_leaves_the_working_folder_alone(tmp_path):
    import zipfile
    from fmpy import read_model_description
    from cosim.master.component import Component, FMUCallError
    from tests.master_models import build
    good = build("lag")
    bad = tmp_path / "badbinary.fmu"
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(bad, "w") as out:
        for n in z.namelist():
            out.writestr(n, b"\x7fELF garbage" if n.endswith(".so") else z.read(n))
    md = read_model_description(str(bad))
    cwd = os.getcwd()
    with pytest.raises(FMUCallError, match="cannot load the binary"):
        Component("plant", bad, md, "me")
    assert os.getcwd() == cwd


def _tmpfs(path: Path, size="256k"):
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({r.stderr.strip()})")


def _umount(path: Path):
    subprocess.run(["umount", "-l", str(path)], capture_output=True)


def test_a_full_disk_during_a_sweep_and_a_run_is_one_line(tmp_path):
    scen = _folder(tmp_path)
    full = tmp_path / "full"
    _tmpfs(full, "64k")
    try:
        (full / "filler").write_bytes(b"\0" * (60 * 1024))          # nearly full already
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        for args in (["sweep", str(scen), "--vary", "plant.y=0:1:20", "--serial", "-q"],
                     ["run", "-q", str(scen)]):
            p = subprocess.run([sys.executable, "-m", "cosim", *args, "--out", str(full / "r")],
                               cwd=scen.parent, env=env, capture_output=True, text=True,
                               timeout=120)
            errs = [x for x in p.stderr.splitlines() if x.strip()]
            assert p.returncode == 1 and "Traceback" not in p.stderr, (args, p.stderr)
            assert len(errs) == 1 and ("No space left" in errs[0] or "space" in errs[0]), errs
            assert not [q for q in (full / "r").rglob("*") if ".tmp" in q.name], args
    finally:
        _umount(full)


def test_a_file_size_limit_is_one_line(tmp_path):
    scen = _folder(tmp_path, stop=20.0)
    code = f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_FSIZE, (60000, 60000))
        from cosim.cli import main
        sys.exit(main(["run", "-q", {str(scen)!r}, "--out", {str(tmp_path / "r")!r}]))
    """
    r = _py(code, cwd=scen.parent)
    errs = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    # the FMU's extraction or the results (whichever passes the limit first) fails
    assert len(errs) == 1 and "File too large" in errs[0], errs


def test_damaged_built_fmus_are_removed_for_rebuilding(tmp_path, capsys):
    """make fmus kept a corrupted fmus/*.fmu (its GUID check reads the modelDescription
    only): cosim.buildcheck removes it, and only it."""
    import shutil
    import zipfile
    from cosim.buildcheck import main as check
    from tests.master_models import build
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    good = build("lag")
    shutil.copy(good, fmus / "ok.fmu")
    shutil.copy(good, fmus / "flipped.fmu")
    data = bytearray((fmus / "flipped.fmu").read_bytes())
    with zipfile.ZipFile(good) as z:
        info = next(i for i in z.infolist() if i.filename.endswith(".so"))
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    data[at] ^= 0xFF                                       # one byte of the binary
    (fmus / "flipped.fmu").write_bytes(bytes(data))
    (fmus / "cut.fmu").write_bytes(good.read_bytes()[:5000])
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(fmus / "foreign.fmu", "w") as out:
        for n in z.namelist():      # a binary of another model under this modelDescription
            out.writestr(n, z.read(n).replace(b"{", b"(") if n.endswith(".so") else z.read(n))
    assert check([str(fmus)]) == 0
    said = capsys.readouterr().out
    assert sorted(p.name for p in fmus.iterdir()) == ["ok.fmu"]
    for n, words in (("flipped", "CRC"), ("cut", "not a readable FMU"),
                     ("foreign", "GUID missing")):
        line = next(x for x in said.splitlines() if f"{n}.fmu: damaged" in x)
        assert words in line or n == "flipped", line     # a flip may also break the zip
    assert (fmus / "ok.fmu").read_bytes() == good.read_bytes()


def _break_binary(fmu: Path):
    import zipfile
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    with zipfile.ZipFile(fmu, "w") as z:
        for n, d in members.items():
            z.writestr(n, b"\x7fELF garbage" if n.endswith(".so") else d)


def test_a_broken_fmu_binary_is_shown_as_failed_and_outputs_stay_put(tmp_path):
    """After a passing run, the same scenario with a broken FMU binary: results/ shows the
    failure (not the previous passing run), and a sweep over it writes its table into
    results/ (fmpy's change of working folder sent both into the FMU's temporary folder)."""
    import json
    scen = _folder(tmp_path)
    host = scen.parent
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def cosim(*args):
        return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=host, env=env,
                              capture_output=True, text=True, timeout=120)
    assert cosim("run", "-q", str(scen)).returncode == 0
    _break_binary(host / "fmus" / "lag.fmu")
    r = cosim("run", "-q", str(scen))
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr, r.stderr
    folder = host / "results" / "lag_loop"
    if r.returncode == 1:
        doc = json.loads((folder / "lag_loop.json").read_text())
        assert doc["passed"] is False and doc["failure"]
        assert not (folder / "lag_loop.csv").exists()       # the old passing CSV is gone
    s = cosim("sweep", str(scen), "--vary", "ctrl.K[1,1]=1,2", "--serial", "-q")
    assert "Traceback" not in s.stderr, s.stderr
    assert (host / "results" / "sweep_lag_loop" / "sweep_lag_loop.csv").is_file(), s.stderr
    assert s.returncode == 1 and "every point" in s.stderr     # all points error: exit 1
