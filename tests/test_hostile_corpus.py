"""The hostile-input corpus (tests/hostile/, issue 13): every file, run through the real
command line in its own copy of a project layout, gives one line and exit 2, or a verdict
(exit 0/1 with the summary); never a traceback, never more than 30 s, nothing written
outside results/, no extracted FMU left behind.

A corpus file says what it expects in its first lines (`# expect: exit2|runfail|verdict|list`,
`# args: run ...`, split as a shell would); files that cannot carry a comment (UTF-16, binary)
expect exit2. `base_*.yaml` are valid scenarios put into the layout for the sweep cases.
"""
from __future__ import annotations

import os
import resource
import re
import shlex
import shutil
import subprocess
import sys
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.conftest import build_fmu_cached
from tests.master_models import ROOT, build

CORPUS = ROOT / "tests" / "hostile"
CASES = sorted(p.name for p in CORPUS.glob("*.yaml") if not p.name.startswith("base_"))
ABS_TARGET = Path("/tmp/cosim_hostile_absolute_member.txt")
TIMEOUT = 30


def _meta(path: Path):
    head = path.read_bytes()[:400].decode("latin-1")
    exp = re.search(r"^# expect: (\S+)", head, re.M)
    args = re.search(r"^# args: (.+)$", head, re.M)
    return (exp.group(1) if exp else "exit2",
            shlex.split(args.group(1)) if args else ["run", path.stem])


def _hostile_fmus(fmus: Path):
    """Broken variants of the lag FMU (made here: they are damaged on purpose)."""
    good = fmus / "lag.fmu"
    with zipfile.ZipFile(good) as z:
        members = {n: z.read(n) for n in z.namelist()}

    def write(name, items):
        with zipfile.ZipFile(fmus / f"{name}.fmu", "w") as z:
            for n, data in items.items():
                z.writestr(zipfile.ZipInfo(n), data)

    write("nobinary", {n: d for n, d in members.items() if not n.startswith("binaries/")})
    write("badbinary", {n: (b"\x7fELF garbage" if n.endswith(".so") else d)
                        for n, d in members.items()})
    write("abspath", {**members, str(ABS_TARGET): b"escaped"})
    write("dotdot", {**members, "../../cosim_hostile_dotdot.txt": b"escaped"})
    write("badxml", {**members, "modelDescription.xml": b"<fmiModelDescription"})
    write("nomd", {n: d for n, d in members.items() if n != "modelDescription.xml"})
    md = members["modelDescription.xml"].decode()
    guid = re.search(r'guid="([^"]+)"', md).group(1)
    write("guid", {**members, "modelDescription.xml":
                   md.replace(guid, "{00000000-0000-0000-0000-000000000000}").encode()})
    (fmus / "notzip.fmu").write_text("this is not a zip archive\n")
    (fmus / "empty.fmu").write_bytes(b"")
    (fmus / "dir.fmu").mkdir()


@pytest.fixture(scope="module")
def layout(tmp_path_factory):
    """A project layout: fmus/ (real and broken FMUs), scenarios/tables/."""
    root = tmp_path_factory.mktemp("layout")
    fmus = root / "fmus"
    fmus.mkdir()
    for name, path in (("lag", build("lag")), ("gain", build("gain")),
                       ("sampled_pi", build_fmu_cached("sampled_pi"))):
        shutil.copy(path, fmus / f"{name}.fmu")
    _hostile_fmus(fmus)
    tables = root / "scenarios" / "tables"
    tables.mkdir(parents=True)
    for t in CORPUS.glob("tables_*.csv"):
        shutil.copy(t, tables / t.name[len("tables_"):])
    for b in CORPUS.glob("base_*.yaml"):        # valid scenarios the sweep cases vary
        shutil.copy(b, root / "scenarios" / b.name[len("base_"):])
    return root


def _snapshot(root: Path):
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob("*") if p.is_file() and p.parts[len(root.parts)] != "results"}


def _run_case(layout: Path, work: Path, name: str):
    d = work / name
    shutil.copytree(layout, d, symlinks=True)
    shutil.copy(CORPUS / name, d / "scenarios" / name)
    outcome, args = _meta(CORPUS / name)
    before = _snapshot(d)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=d, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         errors="replace")
    try:
        out, err = p.communicate(timeout=TIMEOUT)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        rc = None
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # CPU seconds of this child (the cases run one at a time): a bound that a loaded machine
    # does not break, as wall time did (10.9 s for the YAML bomb at load 10)
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    return {"outcome": outcome, "rc": rc, "out": out, "err": err, "dir": d, "pid": p.pid,
            "elapsed": time.perf_counter() - t0, "cpu": cpu, "before": before,
            "after": _snapshot(d)}


@pytest.fixture(scope="module")
def results(layout, tmp_path_factory):
    """Every case, three at a time (each is a subprocess of its own)."""
    work = tmp_path_factory.mktemp("runs")
    ABS_TARGET.unlink(missing_ok=True)
    with ThreadPoolExecutor(3) as pool:
        got = dict(zip(CASES, pool.map(lambda n: _run_case(layout, work, n), CASES)))
    # extracted FMUs of these processes (cosim_<pid>_...) must all be gone
    pids = {str(r["pid"]) for r in got.values()}
    got["_tmp_new"] = {d for d in os.listdir("/tmp")
                       if d.startswith("cosim_") and d.split("_")[1] in pids}
    return got


def test_corpus_is_large_and_covers_every_class():
    prefixes = {n.split("_")[0] for n in os.listdir(CORPUS)}
    assert len(os.listdir(CORPUS)) >= 60
    assert {"name", "arg", "out", "enc", "yaml", "limit", "table", "signal", "expect", "csv",
            "event", "fmu", "sweep"} <= prefixes


@pytest.mark.parametrize("name", CASES)
def test_hostile_case(name, results):
    r = results[name]
    text = r["out"] + r["err"]
    assert r["rc"] is not None, f"{name}: no answer within {TIMEOUT} s"
    assert "Traceback" not in text, text
    assert r["elapsed"] < TIMEOUT
    errs = [x for x in r["err"].splitlines() if x.strip()]
    allowed = r["outcome"].split("|")
    if r["rc"] == 2 and "exit2" in allowed:
        assert len(errs) == 1, errs                       # one line
        assert len(errs[0]) < 400 and ": " in errs[0]
    elif r["rc"] == 1 and "runfail" in allowed:
        assert len(errs) == 1 and "run failed" in errs[0], errs
    elif "verdict" in allowed:
        assert r["rc"] in (0, 1), (r["rc"], text)
        assert re.search(r"^  (PASS|FAIL)", r["out"], re.M), r["out"]
    elif "list" in allowed:
        assert r["rc"] == 0 and re.search(rf"^{Path(name).stem}\s+INVALID", r["out"], re.M)
    else:
        pytest.fail(f"{name}: exit {r['rc']}, expected {r['outcome']}: {text[-500:]}")
    # nothing written outside results/ (and results only as whole folders)
    assert r["before"] == r["after"], set(r["after"]) ^ set(r["before"])
    res = r["dir"] / "results"
    if res.exists():
        assert not [p for p in res.iterdir() if ".tmp-" in p.name]


def test_no_escape_and_no_leftovers(results):
    assert not ABS_TARGET.exists()
    for r in results.values():          # ../../ from the extraction folder or the layout
        if isinstance(r, dict):
            assert not (r["dir"].parent / "cosim_hostile_dotdot.txt").exists()
    assert not results["_tmp_new"], results["_tmp_new"]


def test_specific_outcomes(results):
    tiny = results["limit_tiny_max_step.yaml"]
    assert tiny["rc"] == 1 and "ended early at t = " in tiny["out"] and "PASS" not in tiny["out"]
    fast = results["limit_square_fast.yaml"]
    assert fast["rc"] in (0, 1)
    took = float(re.search(r"simulated in ([0-9.]+) s", fast["out"]).group(1))
    assert took < 15.0, took            # 2000 time events; bounded by the solver restarts
    assert results["yaml_bomb.yaml"]["cpu"] < 10
    assert "at most 2 GB" in results["limit_memory.yaml"]["err"]
    head = (results["csv_comma_header.yaml"]["dir"] / "results" / "csv_comma_header" /
            "csv_comma_header.csv").read_text().splitlines()[0]
    assert '"ctrl.K[1,2] [N/(m.s)]"' in head
    assert "differs from the file name" in results["name_differs.yaml"]["err"]
    assert "unknown" in results["expect_ref_unknown.yaml"]["err"] or \
        "neither a signal" in results["expect_ref_unknown.yaml"]["err"]
