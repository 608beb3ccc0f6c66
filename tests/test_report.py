"""`make report` on a small fixture (two runs of a first-order loop, one figure): the report is
self-contained, byte-identical when rebuilt from unchanged results, rebuilt only where the
content changed, and renders in a real browser (Debian's chromium, headless): a screenshot
that is not blank, every image loaded, no console message, nothing fetched from the network.

`make test` installs chromium when it is missing (apt-get install -y chromium), saying so first;
the browser test skips, saying why, where no browser is installed or with `make test BROWSER=0`.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cosim.report.__main__ import build
from tests.master_models import build as build_test_fmu

LOOP = """
name: {name}
description: "first-order loop, plant gain {k}"
paper: "seed 002 (fixture), Fig. 11"
stop_time: 2
step: 0.01
components:
  plant: {{fmu: {lag}, parameters: {{k: {k}}}}}
  ctrl: {{fmu: {gain}}}
solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
signals:
  ref: {{step: {{at: 0.5, after: 10}}, unit: deg}}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"]
record: [plant.x, ctrl.u, ref]
expect:
  - {{metric: settling_time, signal: "plant.x[1]", window: [0.5, 2], below: 0.6, claim: "settles fast"}}
  - {{metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], above: 5, claim: "overshoots",
     known_disagreement: "a first-order loop cannot overshoot"}}
  - {{metric: overshoot, signal: "plant.x[1]", window: [0.5, 2], below: 1, check: "never beyond the set-point"}}
"""

FIGURE = """
paper: "seed 002"
title: "fixture"
figures:
  - name: fig_loop
    title: "the two loops overlaid"
    runs: {low gain: loop_a, high gain: loop_b}
    panels:
      - {title: "response", signal: "plant.x[1]", setpoint: ref, unit: deg, quantity: x}
      - {title: "error", signal: "plant.x[1]", setpoint: ref, error: true, unit: deg, quantity: e}
"""


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """A project directory: scenarios/ with two loops and a figure file; results/ run."""
    root = tmp_path_factory.mktemp("proj")
    sc = root / "scenarios"
    (sc / "figures").mkdir(parents=True)
    lag, gain = build_test_fmu("lag"), build_test_fmu("gain")
    for name, k in (("loop_a", 2), ("loop_b", 4)):
        (sc / f"{name}.yaml").write_text(LOOP.format(name=name, k=k, lag=lag, gain=gain))
    (sc / "figures" / "seed002.yaml").write_text(textwrap.dedent(FIGURE))
    _sweep_left(root / "results" / "sweeps" / "gain_sweep")
    (sc / "sweeps").mkdir()
    for n in ("gain_sweep", "other_sweep"):       # declared; only gain_sweep has results
        (sc / "sweeps" / f"{n}.yaml").write_text(f"sweep: {{name: {n}}}\n")
    return root


def _sweep_left(folder: Path) -> Path:
    """What a sweep leaves in its folder: a picture and a table."""
    folder.mkdir(parents=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([1, 2, 4], [0.8, 0.5, 0.3], "o-")
    fig.savefig(folder / f"{folder.name}.png", metadata={"Software": None})
    plt.close(fig)
    (folder / f"{folder.name}.csv").write_text("k,settling_time\n1,0.8\n2,0.5\n4,0.3\n")
    return folder


def _build(root, **kw):
    logs = []
    page = build(root / "results", root / "report", root / "scenarios", log=logs.append, **kw)
    return page, logs


def _tree(d: Path):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_the_report_holds_the_claims_the_figures_and_the_files(project):
    page, logs = _build(project)
    assert any("2 run, 0 up to date" in line for line in logs)
    text = page.read_text()
    # the claims table: our value, claim, verdict and the known-disagreement note
    assert "settles fast" in text and "a first-order loop cannot overshoot" in text
    assert "fails (known disagreement)" in text
    # only the papers' claims are counted; our checks are shown in a table of their own
    assert "paper claims: 2 reproduced of 4 tried (2 hold, 2 known disagreements)" in text
    assert "our checks (not the paper&#x27;s, not counted): 2 hold" in text
    claims_part, checks_part = text.split("<h3>our checks")[:2]
    assert "never beyond the set-point" not in claims_part.split("<h3>the paper")[1]
    assert "never beyond the set-point" in checks_part
    imgs = re.findall(r'<img src="([^"]+)"', text)
    assert imgs == ["figures/fig_loop.png", "sweeps/gain_sweep/gain_sweep.png"]
    assert (project / "report" / imgs[0]).stat().st_size > 20_000
    assert (project / "report" / imgs[1]).read_bytes() == \
        (project / "results/sweeps/gain_sweep/gain_sweep.png").read_bytes()
    # self-contained: every link points inside report/ (copies beside the page)
    assert 'href="sweeps/gain_sweep/gain_sweep.csv"' in text
    assert 'href="runs/loop_a/loop_a.csv"' in text and 'href="runs/loop_b/loop_b.json"' in text
    rep = project / "report"
    for link in re.findall(r'(?:href|src)="([^"#]+)"', text):
        assert not link.startswith(("/", "..")) and (rep / link).is_file(), link
    assert (rep / "runs/loop_a/loop_a.csv").read_bytes() == \
        (project / "results/loop_a/loop_a.csv").read_bytes()
    # readable by others (a web server, a colleague): no 0600 file from mkstemp
    modes = {f.relative_to(rep).as_posix(): f.stat().st_mode & 0o777
             for f in rep.rglob("*") if f.is_file()}
    assert set(modes.values()) == {0o644}, modes
    # a committed sweep that has not run yet: the page and the log say which command adds it
    assert "Not run yet: other_sweep" in text and "make sweeps" in text
    # the coupling-margin column: make report computed it; a model-exchange loop without a
    # sampled controller has no coupling to vary (tests/test_margin.py: one that has)
    assert "nothing to vary: model exchange only and no sampled controller" in text
    assert "nothing to vary (model exchange only)" in next(r for r in text.split("<tr")
                                                           if ">settles fast<" in r)
    assert any("other_sweep" in line and "make sweeps" in line for line in logs)
    assert "http://" not in text and "https://" not in text and "<script" not in text
    guid = json.loads((project / "results/loop_a/loop_a.json").read_text())  # a run was written
    assert guid["scenario"] == "loop_a"
    assert "GUID" in text and re.search(r"<code>\{?[0-9a-f-]{32,}\}?</code>", text)
    md = (project / "report" / "claims.md").read_text()
    assert "| loop_a | settles fast |" in md


def test_rebuilding_from_unchanged_results_gives_identical_files(project):
    _build(project)
    before = _tree(project / "report")
    _, logs = _build(project)
    assert any("0 run, 2 up to date" in line for line in logs)   # cached by content
    assert _tree(project / "report") == before          # byte for byte, PNGs included


def test_a_changed_scenario_file_is_run_again_and_only_it(project):
    _build(project)
    f = project / "scenarios" / "loop_b.yaml"
    f.write_text(f.read_text().replace("gain 4", "gain four"))
    _, logs = _build(project)
    assert logs[:2] == ["  ran loop_b", "  1 run, 1 up to date"]


def _chromium():
    if os.environ.get("COSIM_BROWSER") == "0":
        pytest.skip("BROWSER=0 (make test BROWSER=0): the browser test is skipped on request "
                    "and chromium was not installed")
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no chromium on this machine: `make test` installs it (apt-get install -y "
                "chromium) and could not here (no root or no Debian package source)")


# injected into a copy of the page: after load, records which images failed and which
# resources did not come from the local files
PROBE = """<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                   .map(function (i) { return i.getAttribute("src"); });
  var remote = performance.getEntriesByType("resource").map(function (r) { return r.name; })
                   .filter(function (n) { return n.indexOf("file:") !== 0; });
  var pre = document.createElement("pre");
  pre.id = "probe";
  pre.textContent = JSON.stringify({images: imgs.length, broken: broken, remote: remote});
  document.body.appendChild(pre);
});
</script>"""


def _run_browser(browser, tmp, args):
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--user-data-dir={tmp / 'profile'}", "--enable-logging=stderr", "--v=0",
           "--virtual-time-budget=10000"] + args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def _probe(browser, page: Path, tmp: Path):
    probe = page.with_name("probe.html")
    probe.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    p = _run_browser(browser, tmp, ["--dump-dom", probe.as_uri()])
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, re.S)
    assert m, f"the page did not finish loading: {p.stderr[-2000:]}"
    console = [ln for ln in p.stderr.splitlines() if ":CONSOLE" in ln]
    return json.loads(m.group(1).replace("&quot;", '"')), console


def _ink(png: Path) -> float:
    import matplotlib.image as mpimg
    a = mpimg.imread(png)[..., :3]
    return float((a.min(axis=2) < 0.9).mean())        # share of pixels that are not white


def test_the_report_renders_in_a_real_browser(project, tmp_path):
    browser = _chromium()
    page, _ = _build(project)
    report = tmp_path / "report"
    shutil.copytree(project / "report", report)
    result, console = _probe(browser, report / "index.html", tmp_path)
    assert result["images"] == 2 and result["broken"] == [] and result["remote"] == []
    assert console == []
    shot = tmp_path / "shot.png"
    p = _run_browser(browser, tmp_path, ["--window-size=1200,1800", f"--screenshot={shot}",
                                         (report / "index.html").as_uri()])
    assert shot.is_file(), p.stderr[-2000:]
    assert _ink(shot) > 0.02                           # text, tables and the figure drawn
    # the probe catches a broken image (so its empty list above means something)
    (report / "figures" / "fig_loop.png").unlink()
    result, _ = _probe(browser, report / "index.html", tmp_path)
    assert result["broken"] == ["figures/fig_loop.png"]


def test_a_blank_page_has_no_ink(tmp_path):
    browser = _chromium()
    blank = tmp_path / "blank.html"
    blank.write_text("<!DOCTYPE html><html><body></body></html>")
    shot = tmp_path / "blank.png"
    _run_browser(browser, tmp_path, ["--window-size=400,300", f"--screenshot={shot}", blank.as_uri()])
    assert _ink(shot) < 0.001


def test_claims_md_cells_carry_no_raw_html():
    from cosim.report.page import _md
    cell = _md('holds <script>alert(1)</script> | a & b\nnext')
    assert "<" not in cell and ">" not in cell and "\n" not in cell
    assert cell == "holds &lt;script&gt;alert(1)&lt;/script&gt; \\| a &amp; b next"


def test_a_scenario_that_no_longer_loads_is_left_out_with_a_note(project, tmp_path):
    """Its results stay in results/ but the report shows neither its rows nor its run."""
    import shutil as sh
    root = tmp_path / "p"
    sh.copytree(project, root)
    _build(root)
    f = root / "scenarios" / "loop_b.yaml"
    f.write_text(f.read_text().replace("stop_time:", "stop_tme:"))
    page, logs = _build(root)
    assert any("loop_b: left out: the scenario no longer loads" in x and "stop_tme" in x
               for x in logs), logs
    html_text = page.read_text()
    assert "runs/loop_a/loop_a.csv" in html_text and "runs/loop_b/" not in html_text
    assert "no results for loop_b" in html_text          # the figure that overlays it says so
    assert (root / "results" / "loop_b" / "loop_b.csv").is_file()     # nothing deleted


def test_a_report_that_cannot_be_written_says_so_in_one_line(project, tmp_path, capsys,
                                                             monkeypatch):
    """The report folder lies under a file (as a full disk would, the write fails): exit 1,
    one line naming the path, no traceback."""
    import cosim.report.__main__ as R
    real = R.build
    monkeypatch.setattr(R, "build", lambda out, rep, **kw: real(
        out, rep, project / "scenarios", **kw))          # the fixture's scenarios, not ours
    main = R.main
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    rc = main(["--out", str(project / "results"), "--report", str(blocker / "report"),
               "--no-run"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "report: cannot write" in err[0], err


def test_sweeps_are_shown_from_their_folder_and_from_the_old_layout(project, tmp_path):
    """results/sweeps/<name>/ is where sweeps write; a sweep written before that, in
    results/<name>/ with its Parquet, is still shown (with a note); every sweep is shown
    when none is missing too."""
    import shutil as sh
    root = tmp_path / "p"
    sh.copytree(project, root)
    _sweep_left(root / "results" / "sweeps" / "other_sweep")
    old = _sweep_left(root / "results" / "old_sweep")
    (old / "old_sweep.parquet").write_bytes(b"PAR1")
    # a folder of pictures that is neither a run nor a sweep is not taken for one, nor the
    # staging folder a killed writer left (kill -9 while writing)
    _sweep_left(root / "results" / "notes")
    (_sweep_left(root / "results" / ".old_sweep.tmp-1-abc") / "points").mkdir()
    _sweep_left(root / "results" / "sweeps" / ".other_sweep.tmp-1-abc")
    page, logs = _build(root, run=False)
    text = page.read_text()
    imgs = re.findall(r'<img src="([^"]+)"', text)
    assert imgs == ["figures/fig_loop.png", "sweeps/gain_sweep/gain_sweep.png",
                    "sweeps/other_sweep/other_sweep.png", "sweeps/old_sweep/old_sweep.png"]
    assert "Not run yet" not in text and 'href="sweeps/old_sweep/old_sweep.parquet"' in text
    assert [x for x in logs if "old_sweep" in x] == [
        f"  {root / 'results' / 'old_sweep'}/: the sweep 'old_sweep' as written before sweeps "
        f"moved to {root / 'results' / 'sweeps'}/; shown as it is (move it there, or run the "
        "sweep again: it reuses the points)"]


# Exhausted resources during `make report` (python -m cosim.report): a full disk and a
# file-size limit (`ulimit -f`). Both are injected from outside the process, as a user's
# machine would: a small tmpfs filled to the last byte, RLIMIT_FSIZE set before exec.

def _report_cmd(root: Path, report: Path, *more):
    import sys
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    return [sys.executable, "-m", "cosim.report", "--out", str(root / "results"),
            "--report", str(report), *more], env


def _one_failure_line(p) -> str:
    errs = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 1 and "Traceback" not in p.stderr + p.stdout, (p.returncode, p.stderr)
    assert len(errs) == 1, errs
    return errs[0]


def _no_temporaries(report: Path):
    left = [p for p in report.rglob("*") if p.name.startswith(".")]
    assert left == [], left


def test_a_full_disk_during_the_report_is_one_line_and_keeps_the_last_report(project, tmp_path):
    import shutil as sh
    root = tmp_path / "p"
    sh.copytree(project, root)
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({r.stderr.strip()})")
    try:
        report = mnt / "report"
        cmd, env = _report_cmd(root, report)
        p = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        before = _tree(report)
        assert "index.html" in before and "figures/fig_loop.png" in before
        with open(mnt / "filler", "wb") as f:          # the disk filled to the last byte
            try:
                while True:
                    f.write(b"\0" * 65536)
                    f.flush()
            except OSError:
                pass
        p = subprocess.run(cmd + ["--no-run"], cwd=root, env=env, capture_output=True,
                           text=True, timeout=300)
        line = _one_failure_line(p)
        assert line.startswith(f"report: cannot write {report}/") and \
            "No space left on device" in line, line
        assert _tree(report) == before                  # the last report, whole
        _no_temporaries(report)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_file_size_limit_during_the_report_is_one_line_and_keeps_the_last_report(project,
                                                                                  tmp_path):
    import resource
    import shutil as sh
    root = tmp_path / "p"
    sh.copytree(project, root)
    report = tmp_path / "report"
    cmd, env = _report_cmd(root, report)
    p = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    before = _tree(report)
    limit = 20000                                        # below the figure's size
    assert max(len(v) for v in before.values()) > limit

    def ulimit_f():                                      # `ulimit -f` in the child only
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    p = subprocess.run(cmd + ["--no-run"], cwd=root, env=env, capture_output=True, text=True,
                       timeout=300, preexec_fn=ulimit_f)
    line = _one_failure_line(p)
    assert line.startswith(f"report: cannot write {report}/") and "File too large" in line, line
    assert _tree(report) == before
    _no_temporaries(report)


def test_a_report_file_that_cannot_be_written_leaves_no_temporary(tmp_path):
    """Past `ulimit -f`, the copy of a run's CSV and the page itself fail with the file's
    name and leave the old file and no half-written temporary beside it."""
    import sys
    src, dst = tmp_path / "big.csv", tmp_path / "report" / "runs" / "big.csv"
    src.write_bytes(b"1,2\n" * 5000)
    dst.parent.mkdir(parents=True)
    dst.write_bytes(b"old\n")
    code = f"""
import resource, sys
from pathlib import Path
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
from cosim.report.__main__ import _copy_if_changed, _write_text
for f in (lambda: _copy_if_changed(Path({str(src)!r}), Path({str(dst)!r})),
          lambda: _write_text(Path({str(dst.with_name('index.html'))!r}), "x" * 9000)):
    try:
        f()
    except OSError as e:
        print(e.filename, e.strerror)
"""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=60)
    assert p.stdout.splitlines() == [f"{dst} File too large",
                                     f"{dst.with_name('index.html')} File too large"], p.stderr
    assert sorted(x.name for x in dst.parent.iterdir()) == ["big.csv"]
    assert dst.read_bytes() == b"old\n"


def _damages():
    from tests.test_hardening_files import DAMAGES
    return DAMAGES


@pytest.mark.parametrize("damage", sorted(_damages()))
def test_damaged_results_are_run_again_or_left_out_never_a_traceback(damage, project, tmp_path):
    """A truncated or NUL-filled CSV, a truncated JSON, a JSON list, NaN or wrong-typed
    fields, a zeroed CSV: make report runs that scenario again; with --no-run it is left out
    with one line (its figure says 'no results'), its files left as they are."""
    import shutil as sh
    from cosim.analysis.results_dir import damage as damage_of
    root = tmp_path / "p"
    sh.copytree(project, root)
    _build(root)
    which, fn, words = _damages()[damage]
    res = root / "results"
    j, c = res / "loop_a" / "loop_a.json", res / "loop_a" / "loop_a.csv"
    target = j if which == "json" else c
    whole = target.read_bytes()
    target.write_text(fn(j.read_text(), c.read_text()))
    broken = target.read_bytes()
    assert broken != whole
    page, logs = _build(root, run=False)
    said = [x for x in logs if "loop_a" in x]
    assert len(said) == 1 and said[0].startswith("  loop_a: left out: its results are damaged (")
    assert words in said[0], said
    text = page.read_text()
    assert "runs/loop_a/" not in text and "runs/loop_b/loop_b.csv" in text
    assert "no results for loop_a" in text and target.read_bytes() == broken
    page, logs = _build(root)                            # make report: run again
    assert "  ran loop_a" in logs and damage_of(res, "loop_a") is None
    assert "runs/loop_a/loop_a.csv" in page.read_text()


def test_a_report_cut_short_after_its_figures_leaves_the_previous_report_whole(
        project, tmp_path, monkeypatch):
    """A failure late in the build (here the page itself, after the figures were drawn and
    the runs' files copied): the previous report is byte-identical, no figure of the new
    one has leaked into it, and no staging folder is left beside it. A swap killed between
    its two renames (the report folder gone, the previous one parked) is put right by the
    next build."""
    import shutil as sh
    import cosim.report.__main__ as R
    root = tmp_path / "p"
    sh.copytree(project, root)
    page, _ = _build(root, run=False)
    report = page.parent
    (report / "figures" / "fig_loop.png").write_bytes(b"the previous picture")
    before = _tree(report)

    def page_fails(*a, **kw):
        raise OSError(28, "No space left on device", str(report / "index.html"))
    monkeypatch.setattr(R, "write", page_fails)
    with pytest.raises(OSError):
        _build(root, run=False)
    assert _tree(report) == before                       # the redrawn figure did not leak
    assert sorted(p.name for p in report.parent.iterdir() if p.name.startswith(".")) == []
    monkeypatch.undo()
    report.rename(report.with_name(".report.previous"))  # killed between the renames
    dead = subprocess.Popen(["true"])
    dead.wait()                                          # a build killed outright (-9)
    (report.with_name(f".report.staging-{dead.pid}") / "figures").mkdir(parents=True)
    page, _ = _build(root, run=False)
    assert page.is_file() and _tree(report)["figures/fig_loop.png"] != b"the previous picture"
    assert sorted(p.name for p in report.parent.iterdir() if p.name.startswith(".")) == []


def test_results_margins_and_sweep_points_are_recomputed_when_the_code_changes(project,
                                                                                tmp_path,
                                                                                monkeypatch):
    """The caches' keys hold the hash of the code that decides results (cosim.codehash):
    the master, the FMU wrapper's C, the metrics are in it, the report's own drawing code is
    not; a different code hash makes `make report` run the scenarios again and gives a
    sweep point another key."""
    import shutil as sh
    from cosim import codehash
    from cosim.batch import cache as sweep_cache
    from cosim.report import cache
    rel = {p.relative_to(codehash.ROOT).as_posix() for p in codehash.code_files()}
    assert {"master/engine.py", "master/kernel.c", "fmi/c/fmu_core.c",
            "analysis/metrics.py", "scenario/schema.py"} <= rel
    assert not [r for r in rel if r.startswith("report/")]
    root = tmp_path / "p"
    sh.copytree(project, root)
    files = sorted((root / "scenarios").glob("*.yaml"))
    assert set(cache.ensure(files, root / "results", log=lambda *_: None).values()) <= {"cached", "ran"}
    assert set(cache.ensure(files, root / "results", log=lambda *_: None).values()) == {"cached"}
    key = sweep_cache.point_key("text", [], [], [1.0])
    monkeypatch.setattr(codehash, "code_hash", lambda: "another version of the code")
    assert set(cache.ensure(files, root / "results", log=lambda *_: None).values()) == {"ran"}
    assert sweep_cache.point_key("text", [], [], [1.0]) != key


def _damage_fmu(fmu: Path, how: str):
    import zipfile
    if how == "cut short":
        data = fmu.read_bytes()
        fmu.write_bytes(data[: len(data) // 2])
        return
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    with zipfile.ZipFile(fmu, "w") as z:
        for n, d in members.items():
            if how == "bad binary" and n.endswith(".so"):
                d = b"\x7fELF garbage"
            if how == "changed guid" and n == "modelDescription.xml":
                d = re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', d)
            z.writestr(n, d)


@pytest.mark.parametrize("how", ["cut short", "bad binary", "changed guid"])
def test_old_verdicts_of_a_scenario_whose_fmu_no_longer_runs_are_marked_stale(project, tmp_path,
                                                                               how):
    """loop_b's FMU is cut short, has a broken binary or another GUID than its binary: the
    scenario no longer loads or runs, and the report showed its old verdicts ("3 hold") with
    no sign. Now they are marked STALE with why, in the HTML and in claims.md, and not
    counted; loop_a is untouched."""
    import shutil as sh
    root = tmp_path / "p"
    sh.copytree(project, root)
    fmus = root / "own_fmus"
    fmus.mkdir()
    f = root / "scenarios" / "loop_b.yaml"
    text = f.read_text()
    for n in ("lag", "gain"):
        src = build_test_fmu(n)
        sh.copy(src, fmus / src.name)
        text = text.replace(str(src), str(fmus / src.name))
    f.write_text(text)
    _build(root)
    before = (root / "report" / "claims.md").read_text()
    assert "STALE" not in before
    old = json.loads((root / "results" / "loop_b" / "loop_b.json").read_text())
    _damage_fmu(fmus / build_test_fmu("lag").name, how)
    page, logs = _build(root)
    assert any(x.startswith("  loop_b: its old results are shown marked stale (it no longer")
               for x in logs), logs
    md = (root / "report" / "claims.md").read_text()
    rows_b = [x for x in md.splitlines() if x.startswith("| loop_b |")]
    rows_a = [x for x in md.splitlines() if x.startswith("| loop_a |")]
    assert rows_b and all("STALE, was: " in x for x in rows_b), rows_b
    assert rows_a and not any("STALE" in x for x in rows_a)
    assert "STALE (old verdicts of scenarios that no longer load or run" in md
    html_text = page.read_text()
    assert f"STALE, was: {len(old['expectations'])}" not in html_text    # not a count of holds
    assert re.search(r"<td>loop_b</td><td>STALE, was: [^<]*\(it no longer (loads|runs)", html_text)
    # the old results are kept (nothing deleted), only marked
    assert json.loads((root / "results" / "loop_b" / "loop_b.json").read_text()) == old


MISTYPED = [                       # (field path, wrong value): each seen to trace back
    ("expectations", "str"), ("expectations.0", "str"), ("expectations.0.value", [1]),
    ("expectations.0.status", 5), ("expectations.0.window", [1]), ("metrics", [1]),
    ("metrics.plant.x[1]", "str"), ("stats", "str"), ("stats.time_reached", "str"),
    ("diverged_at", "str"), ("time_reached", {"a": 1}), ("events", [5]), ("failure", 5),
]


def _mistype(doc, path, value):
    keys = path.split(".", 1) if path.startswith("metrics.") else path.split(".")
    obj = doc
    for k in keys[:-1]:
        obj = obj[int(k)] if isinstance(obj, list) else obj[k]
    last = keys[-1]
    obj[int(last) if isinstance(obj, list) else last] = value


@pytest.fixture(scope="module")
def built(project, tmp_path_factory):
    """The fixture project with its results and report built once."""
    import shutil as sh
    root = tmp_path_factory.mktemp("built") / "p"
    sh.copytree(project, root)
    _build(root)
    return root


@pytest.mark.parametrize("path, value", MISTYPED)
def test_a_results_json_with_mistyped_fields_is_one_line_for_report_compare_plot(
        built, tmp_path, monkeypatch, capsys, path, value):
    """report, compare, plot and list --claims read a results JSON whose field has the wrong
    type ('str' object has no attribute 'get' before): report leaves the run out and says
    why (and a report that may run runs it again), compare and plot exit 2 in one line
    naming the file and the field, list --claims counts it as not run."""
    import shutil as sh
    from cosim.cli import main
    root = tmp_path / "p"
    sh.copytree(built, root)
    j = root / "results" / "loop_a" / "loop_a.json"
    doc = json.loads(j.read_text())
    _mistype(doc, path, value)
    j.write_text(json.dumps(doc))
    page, logs = _build(root, run=False, margins=False)
    assert any(x.startswith("  loop_a: left out: its results are damaged") and
               "loop_a.json: field" in x for x in logs), logs
    assert "runs/loop_a/" not in page.read_text()
    monkeypatch.chdir(root)
    capsys.readouterr()
    for args in (["plot", "scenarios/loop_a.yaml"],
                 ["compare", "scenarios/loop_a.yaml", "scenarios/loop_b.yaml"]):
        assert main(args) == 2, args
        err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
        assert len(err) == 1 and "loop_a.json: field '" in err[0] and \
            err[0].endswith("rerun the scenario"), err
    assert main(["list", "--claims", "--no-run"]) == 0
    out = capsys.readouterr().out
    assert "not run" in out or "not_run" in out
    if (path, value) not in MISTYPED[:3]:
        return
    page, logs = _build(root, margins=False)            # may run: loop_a is run again
    assert "runs/loop_a/" in page.read_text()
    assert json.loads(j.read_text())["expectations"][0]["status"] in ("holds", "fails")
