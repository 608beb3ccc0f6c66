"""Exhausted resources and broken build products (issue 20): a full disk, a file-size limit,
a gcc that hangs or writes no library, a truncated kernel in the cache, an FMU whose binary
does not load. Each is one line and exit 1 (or a fallback that says why), never a traceback,
never results written somewhere else."""
from __future__ import annotations

import os
import shutil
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


def test_a_file_size_limit_during_a_sweep_is_never_cached_as_the_points_result(tmp_path):
    """`ulimit -f` during a sweep: the points whose FMU could not be extracted were cached as
    'error' and a resume without the limit reused them (every point failed, exit 1). Now an
    exhausted resource is never a point's result: the sweep stops in one line naming the
    file, no temporary is left, and the same command without the limit gives the table of a
    sweep that never met the limit."""
    import csv
    import resource
    scen = _folder(tmp_path)
    host = scen.parent
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [sys.executable, "-m", "cosim", "sweep", str(scen), "--vary", "plant.y=0:1:30",
            "--serial", "-q"]

    def ulimit_f():
        resource.setrlimit(resource.RLIMIT_FSIZE, (3000, 3000))
    p = subprocess.run(args + ["--out", "r"], cwd=host, env=env, capture_output=True,
                       text=True, timeout=120, preexec_fn=ulimit_f)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    table = host / "r" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv"
    assert p.stderr.splitlines()[-1] == (
        f"sweep stopped: cannot write {table}: File too large; the points finished so far "
        "are kept, run the same command again to resume")
    assert not [q for q in (host / "r").rglob("*.tmp")]
    p = subprocess.run(args + ["--out", "r"], cwd=host, env=env, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    fresh = subprocess.run(args + ["--out", "fresh"], cwd=host, env=env, capture_output=True,
                           text=True, timeout=120)
    assert fresh.returncode == 0, fresh.stderr
    with open(table, newline="") as f:
        assert {r["status"] for r in csv.DictReader(f)} == {"ok"}
    assert table.read_bytes() == \
        (host / "fresh" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv").read_bytes()


def _rezip(src: Path, dst: Path, change) -> None:
    """dst: src's members through change(name, data) -> data or None (left out), valid CRCs."""
    import zipfile
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            d = change(n, z.read(n))
            if d is not None:
                out.writestr(n, d)


def _flip_binary_byte(src: Path, dst: Path) -> None:
    import zipfile
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as z:
        info = next(i for i in z.infolist() if i.filename.endswith(".so"))
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    data[at] ^= 0xFF                                       # one byte of the binary
    dst.write_bytes(bytes(data))


DAMAGES = {     # how a built FMU is damaged -> the words its warning holds
    "flipped": (_flip_binary_byte, ("CRC", "not a readable FMU")),   # a flip may break the zip
    "cut": (lambda s, d: d.write_bytes(s.read_bytes()[:5000]), ("not a readable FMU",)),
    "garbage": (lambda s, d: d.write_bytes(b"\x00" * 4096), ("not a readable FMU",)),
    "no_binary": (lambda s, d: _rezip(s, d, lambda n, x: None if n.endswith(".so") else x),
                  ("binaries/linux64/lag.so is missing",)),
    "half_binary": (lambda s, d: _rezip(s, d, lambda n, x: x[: len(x) // 2]
                                        if n.endswith(".so") else x),
                    ("not a whole shared library",)),
    "foreign": (lambda s, d: _rezip(s, d, lambda n, x: x.replace(b"{", b"(")
                                    if n.endswith(".so") else x), ("GUID missing",)),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_the_build_rebuilds_a_damaged_fmu_it_would_have_reused(damage, tmp_path, capsys):
    """make fmus kept a corrupted fmus/*.fmu (exit 0): the build's up-to-date check read the
    modelDescription's GUID only. Now build_fmu itself (make fmus, make scenario, the tests'
    build_fmu_cached: every caller) checks the FMU it would reuse, warns in one line and
    builds it again; a whole FMU is still reused untouched."""
    from cosim.fmi import build_fmu
    from tests.master_models import build, systems
    good = build("lag")
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    out = fmus / "lag.fmu"
    shutil.copy(good, out)
    before = out.stat()
    assert build_fmu(systems()["lag"](), fmus) == out           # whole: reused, silently
    assert capsys.readouterr().err == "" and out.stat().st_ino == before.st_ino
    assert out.stat().st_mtime_ns == before.st_mtime_ns
    make, words = DAMAGES[damage]
    make(good, out)
    assert out.read_bytes() != good.read_bytes()
    assert build_fmu(systems()["lag"](), fmus) == out
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"warning: {out}: damaged (") and \
        err[0].endswith("); building it again"), err
    assert any(w in err[0] for w in words), err
    assert out.read_bytes() == good.read_bytes()                # the same build, whole again
    assert sorted(p.name for p in fmus.iterdir()) == ["lag.fmu"]


def test_a_whole_fmi3_build_is_reused_and_a_damaged_one_rebuilt(tmp_path, capsys):
    """The reuse check reads FMI 3.0's instantiationToken as 2.0's guid (3.0 FMUs were
    rebuilt every time before, and a damage check on them must not warn about a whole one)."""
    from cosim.fmi import build_fmu
    from tests.master_models import systems
    out = build_fmu(systems()["lag"](), tmp_path, fmi=3)
    first = out.stat()
    assert build_fmu(systems()["lag"](), tmp_path, fmi=3) == out
    assert out.stat().st_mtime_ns == first.st_mtime_ns and capsys.readouterr().err == ""
    whole = out.read_bytes()
    _rezip(out, tmp_path / "cut.fmu",
           lambda n, x: x[:100] if n.endswith(".so") else x)
    os.replace(tmp_path / "cut.fmu", out)
    build_fmu(systems()["lag"](), tmp_path, fmi=3)
    err = capsys.readouterr().err
    assert "binaries/x86_64-linux/lag.so is not a whole shared library" in err
    assert out.read_bytes() == whole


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
    assert (host / "results" / "sweeps" / "sweep_lag_loop" / "sweep_lag_loop.csv").is_file(), s.stderr
    assert s.returncode == 1 and "every point" in s.stderr     # all points error: exit 1


def test_a_file_size_limit_during_export_ssp_is_one_line_and_keeps_the_old_archive(tmp_path):
    """`ulimit -f` below the archive's size: one line, exit 1, the archive exported before is
    byte-identical and no temporary is left (it was a traceback and a half file)."""
    scen = _folder(tmp_path)
    out = tmp_path / "r"
    first = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--out", str(out),
                            str(scen)], cwd=scen.parent, capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert first.returncode == 0, first.stderr
    ssp = out / "lag_loop" / "lag_loop.ssp"
    before = ssp.read_bytes()
    assert len(before) > 20000
    code = f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (8000, 8000))
        from cosim.cli import main
        sys.exit(main(["export-ssp", "--out", {str(out)!r}, {str(scen)!r}]))
    """
    r = _py(code, cwd=scen.parent)
    errs = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert len(errs) == 1 and "could not be written" in errs[0] and "File too large" in errs[0], errs
    assert ssp.read_bytes() == before
    assert [p.name for p in ssp.parent.iterdir()] == ["lag_loop.ssp"]


def test_a_run_failing_for_a_file_size_limit_keeps_the_previous_results(tmp_path):
    """A good run, then the same run under `ulimit -f` (its FMU cannot be extracted:
    '[Errno 27] File too large'): the failure was recorded over the good results. Now they
    stay byte for byte, and stderr says why in one line (exit 1)."""
    import resource
    scen = _folder(tmp_path)
    host = scen.parent
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "cosim", "run", "-q", str(scen), "--out", "r"]
    assert subprocess.run(cmd, cwd=host, env=env, capture_output=True, timeout=120).returncode == 0
    folder = host / "r" / "lag_loop"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert set(before) == {"lag_loop.csv", "lag_loop.json", "lag_loop.png", "lag_loop.key"}

    def ulimit_f():
        resource.setrlimit(resource.RLIMIT_FSIZE, (3000, 3000))
    p = subprocess.run(cmd, cwd=host, env=env, capture_output=True, text=True, timeout=120,
                       preexec_fn=ulimit_f)
    errs = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert len(errs) == 1 and "File too large" in errs[0], errs
    assert "exhausted resource" in errs[0] and "previous results of 'lag_loop' are kept" in errs[0]
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert not [q for q in (host / "r").iterdir() if ".tmp" in q.name or ".old" in q.name]


def test_cosim_run_writes_the_key_that_make_report_trusts(tmp_path, monkeypatch):
    """`cosim run` wrote no <name>.key, so the next `make report` ran every scenario again.
    Now the key is written with the results (the content key of what the run started from)
    and the report's cache takes them as current; a changed scenario is not."""
    from cosim.report import cache
    scen = _folder(tmp_path)
    host = scen.parent
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "cosim", "run", "-q", str(scen), "--out", "r"],
                       cwd=host, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    monkeypatch.chdir(host)
    key = (host / "r" / "lag_loop" / "lag_loop.key").read_text().strip()
    assert key == cache.run_key(scen)
    ran = []
    assert cache.ensure([scen], host / "r", log=ran.append) == {"lag_loop": "cached"}
    assert ran == []
    scen.write_text(scen.read_text().replace("stop_time: 1.0", "stop_time: 1.5"))
    assert cache.ensure([scen], host / "r", log=ran.append) == {"lag_loop": "ran"}
