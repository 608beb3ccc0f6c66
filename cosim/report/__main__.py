"""`python -m cosim.report` (make report): run what is out of date, draw the papers' figures,
write report/index.html and report/claims.md.

    python -m cosim.report [--out results] [--report report] [--no-run] [SCENARIO ...]

Exit codes: 0 report written; 2 a scenario or figure file is wrong (file:line: message).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path

from ..scenario import ScenarioError
from . import cache, figspec, identfigs, paperfigs, tuning
from .claims_source import claims_rows, paper_key
from ..atomic import replace_folder, write_bytes as write_atomic
from .page import write
from .runs import load_run

VERSIONED = ("numpy", "scipy", "casadi", "fmpy", "control", "matplotlib", "PyYAML", "libcosimpy",
             "dask", "distributed", "pyarrow", "tqdm", "hypothesis", "pytest")


def versions():
    from importlib import metadata
    out = [("python", sys.version.split()[0])]
    for n in VERSIONED:
        try:
            out.append((n, metadata.version(n)))
        except metadata.PackageNotFoundError:
            pass
    return out


FILE_MODE = 0o644      # readable by a web server or a colleague, whatever the umask


def _write_text(path: Path, text: str):
    write_atomic(path, text.encode(), FILE_MODE)


def _copy_if_changed(src: Path, dst: Path):
    """Copy src to dst (atomically, mode 0644) unless dst already holds the same bytes."""
    data = src.read_bytes()
    if not dst.is_file() or dst.read_bytes() != data:
        write_atomic(dst, data, FILE_MODE)
    elif dst.stat().st_mode & 0o777 != FILE_MODE:
        os.chmod(dst, FILE_MODE)


def copy_run_files(out_root: Path, names, report_dir: Path) -> dict[str, list[Path]]:
    """Each run's CSV, JSON, PNG and animation (HTML, where the plant draws itself) copied
    into report/runs/<name>/, so that the report keeps its links when it is moved or sent;
    copies of runs no longer shown are removed."""
    runs_dir = report_dir / "runs"
    kept, out = set(), {}
    for n in names:
        files = []
        for ext in ("csv", "json", "png", "html"):
            src = Path(out_root) / n / f"{n}.{ext}"
            if src.is_file():
                dst = runs_dir / n / src.name
                _copy_if_changed(src, dst)
                files.append(dst)
                kept.add(dst)
        out[n] = files
    for old in runs_dir.rglob("*") if runs_dir.is_dir() else []:
        if old.is_file() and old not in kept:
            old.unlink()
    return out


def sweep_folders(out_root: Path) -> dict[str, Path]:
    """{sweep: its folder}: results/sweeps/<name>/, and a sweep written before sweeps had a
    folder of their own (results/<name>/ with its points/ or Parquet) where no newer one of
    that name exists, so that old results stay readable."""
    from ..analysis.results_dir import SWEEPS, old_sweep
    root, found = Path(out_root), {}
    for base, pick in ((root / SWEEPS, lambda d: True),
                       (root, lambda d: old_sweep(root, d.name) is not None)):
        for d in sorted(base.iterdir()) if base.is_dir() else []:
            if d.is_dir() and not d.name.startswith(".") and d.name not in found and pick(d):
                found[d.name] = d
    return found


def sweeps(out_root: Path, report_dir: Path, log=print):
    """The sweeps' pictures and tables (see sweep_folders), copied into report/sweeps/."""
    found = []
    for name, d in sweep_folders(out_root).items():
        pngs = sorted(d.glob("*.png"))       # the sweep's pictures, not its per-point files
        if not pngs:
            continue
        if d.parent == Path(out_root):
            log(f"  {d}/: the sweep {name!r} as written before sweeps moved to "
                f"{Path(out_root) / 'sweeps'}/; shown as it is (move it there, or run the "
                "sweep again: it reuses the points)")
        copies, data = [], []
        for p in pngs:
            dst = report_dir / "sweeps" / name / p.name
            _copy_if_changed(p, dst)
            copies.append(dst)
        for f in sorted(f for f in d.iterdir() if f.suffix in (".csv", ".json", ".parquet")):
            dst = report_dir / "sweeps" / name / f.name     # the table travels with it
            _copy_if_changed(f, dst)
            data.append(dst)
        found.append((name, copies, data))
    kept = {c for _, copies, data in found for c in copies + data}
    for old in (report_dir / "sweeps").rglob("*") if (report_dir / "sweeps").is_dir() else []:
        if old.is_file() and old not in kept:
            old.unlink()
    return found


def missing_sweeps(out_root: Path, scenarios_dir: Path) -> list[str]:
    """The committed sweeps (scenarios/sweeps/*.yaml) with no pictures in results/ yet."""
    sweeps_dir = Path(scenarios_dir) / "sweeps"
    names = sorted(p.stem for p in sweeps_dir.glob("*.yaml")) if sweeps_dir.is_dir() else []
    have = sweep_folders(out_root)
    return [n for n in names if n not in have or not list(have[n].glob("*.png"))]


def build(out_root=None, report_dir=None, scenarios_dir=None, run=True,
          only=None, log=print, margins=None, jobs=None) -> Path:
    """margins: compute the coupling margins that are missing or stale (default: when `run`);
    jobs: their worker processes (default: the cores available).

    The report is written whole or not at all: into a staging copy of the current report
    beside it, which then takes its place (two renames; a swap cut short between them is
    put right by the next build). A failure or an interruption leaves the previous report
    as it was, every file of it."""
    from ..workspace import current
    ws = current()
    out_root = ws.results if out_root is None else out_root
    report_dir = ws.report if report_dir is None else report_dir
    scenarios_dir = ws.scenarios if scenarios_dir is None else scenarios_dir
    final = Path(report_dir)
    _recover(final)
    stage = final.with_name(f".{final.name}.staging-{os.getpid()}")
    shutil.rmtree(stage, ignore_errors=True)
    try:
        try:
            _stage_from(final, stage)
            _build_into(out_root, stage, scenarios_dir, run, only, log, margins, jobs)
        except OSError as e:        # name the report's own path, not the staging copy's
            name = str(e.filename or final).replace(str(stage), str(final))
            raise OSError(e.errno, e.strerror, name) from None
        _swap(stage, final)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return final / "index.html"


def _stage_from(final: Path, stage: Path) -> None:
    """The staging copy starts as the current report, as hard links (no room taken, no time:
    every report file is replaced by a rename, never written in place, so the old report's
    files are never touched); a plain copy where links cannot be made."""
    stage.mkdir(parents=True)
    if not final.is_dir():
        return
    for src in sorted(final.rglob("*")):
        dst = stage / src.relative_to(final)
        if src.is_dir() and not src.is_symlink():
            dst.mkdir(exist_ok=True)
            continue
        try:
            os.link(src, dst, follow_symlinks=False)
        except OSError:
            try:
                shutil.copy2(src, dst, follow_symlinks=False)
            except OSError as e:
                raise OSError(e.errno, e.strerror, str(dst)) from None


def _old(final: Path) -> Path:
    return final.with_name(f".{final.name}.previous")


def _swap(stage: Path, final: Path) -> None:
    replace_folder(stage, final, old=_old(final))


def _recover(final: Path) -> None:
    """A swap cut short (killed between its renames): the previous report comes back; the
    staging folders of builds killed outright (kill -9) are removed."""
    from ..analysis.results_dir import _alive as alive
    for left in final.parent.glob(f".{final.name}.staging-*"):
        pid = left.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not alive(int(pid)):
            shutil.rmtree(left, ignore_errors=True)
    old = _old(final)
    if old.is_dir():
        if final.exists():
            shutil.rmtree(old, ignore_errors=True)
        else:
            replace_folder(old, final)


def _build_into(out_root, report_dir, scenarios_dir, run, only, log, margins, jobs) -> Path:
    out_root, report_dir, scenarios_dir = Path(out_root), Path(report_dir), Path(scenarios_dir)
    files = sorted(scenarios_dir.glob("*.yaml"))
    if only:
        files = [f for f in files if f.stem in only]
    papers_figs = figspec.load_all(scenarios_dir / "figures")
    done = {}
    if run:
        done = cache.ensure(files, out_root, log)
        ran = sum(v == "ran" for v in done.values())
        log(f"  {ran} run, {sum(v == 'cached' for v in done.values())} up to date"
            + "".join(f"; {n}: {v}" for n, v in done.items() if v not in ("ran", "cached")))
    # a scenario that no longer loads is left out, whatever results it left behind
    from ..analysis.results_dir import damage
    from ..scenario import load as load_scenario
    names = []
    for f in files:
        try:
            load_scenario(f)
        except ScenarioError as e:
            log(f"  {f.stem}: left out: the scenario no longer loads ({e}); its old results "
                f"in {out_root}/{f.stem}/ are not shown")
            continue
        why = damage(out_root, f.stem)
        if why:         # (make report ran it again if it could: see cache.is_current)
            log(f"  {f.stem}: left out: its results are damaged ({why})")
            continue
        names.append(f.stem)
    stale = _stale(files, names, done, out_root, run)
    for n, why in stale.items():
        log(f"  {n}: its old results are shown marked stale ({why})")
    if run if margins is None else margins:
        from . import margins as margin_cache
        margin_cache.ensure([f for f in files if f.stem in names], out_root, log, jobs)
    stored = _margins([f for f in files if f.stem in names], out_root, log)
    docs = {}
    for n in names:
        j = out_root / n / f"{n}.json"
        docs[n] = json.loads(j.read_text()) if j.is_file() else None
    rows = claims_rows(str(out_root), names, scenarios_dir)
    _attach_margins(rows, docs, stored)
    for r in rows:
        why = [f"{s}: {stale[s]}" for s in r.get("scenarios") or [] if s in stale]
        if why:
            r["stale"] = "; ".join(why)
    heads = workspace_headlines(out_root, names, log)
    tuned = tuning.load(out_root, log)
    fig_dir = report_dir / "figures"
    papers = []
    keys = sorted({paper_key((d or {}).get("paper", "")) for d in docs.values() if d}
                  | {p.paper for p in papers_figs})
    for key in keys:
        pf = next((p for p in papers_figs if p.paper == key), None)
        figs = []
        for fig in (pf.figures if pf else []):
            if only and not set(fig.runs.values()) <= set(only):
                continue
            if fig.image is not None:         # drawn elsewhere: copied as it is
                png = fig_dir / f"{fig.name}.png"
                _copy_if_changed(fig.image, png)
                figs.append((fig, png, ""))
                continue
            if fig.identification is not None:        # a cosim identify fit
                png = fig_dir / f"{fig.name}.png"
                try:
                    text = identfigs.draw(fig, out_root, png)
                except LookupError as e:
                    figs.append((fig, None, str(e)))
                    continue
                figs.append((dataclasses.replace(fig, caption=" ".join(
                    x for x in (fig.caption, text) if x)), png, ""))
                continue
            runs = {s: load_run(s, out_root, scenarios_dir) if s in names else None
                    for s in fig.runs.values()}       # (left out: scenarios that do not load)
            missing = [s for s, r in runs.items() if r is None]
            if missing:
                figs.append((fig, None, "no results for " + ", ".join(missing)))
                continue
            png = fig_dir / f"{fig.name}.png"
            paperfigs.draw(fig, runs, png)
            figs.append((fig, png, ""))
        scen = [(n, docs[n]) for n in names if docs[n] and paper_key(docs[n].get("paper", "")) == key]
        prow = [r for r in rows if r.get("paper") == key]
        if not (figs or scen or prow):
            continue
        papers.append({"key": key, "title": pf.title if pf else "", "rows": prow,
                       "figures": figs, "scenarios": scen, "headlines": heads.get(key, []),
                       "tuning": tuned.get(key, [])})
    drawn = {png for p in papers for _, png, _ in p["figures"] if png is not None}
    for old in fig_dir.glob("*.png") if fig_dir.is_dir() else []:
        if old not in drawn:            # a figure no longer declared leaves the report
            old.unlink()
    used = sorted({Path(c.fmu) for f in files for c in _components(f)})
    fmus = [(p.stem, cache.fmu_guid(p), cache._sha(p)) for p in used if p.is_file()]
    absent = missing_sweeps(out_root, scenarios_dir)
    if absent:
        log(f"  sweeps not in {out_root / 'sweeps'}/ yet: {', '.join(absent)}; `make sweeps` adds them "
            f"(about 15 s on 2 cores), then `make report` shows them")
    run_files = copy_run_files(out_root, [n for n in names if docs[n]], report_dir)
    page, md = write(report_dir, papers, sweeps(out_root, report_dir, log), versions(),
                     fmus, out_root, run_files=run_files, missing_sweeps=absent,
                     margins={n: d["summary"] for n, d in stored.items()}, stale=stale)
    _write_text(report_dir / "index.html", page)
    from . import compat        # results/crosscheck/ (make crosscheck), when present
    compat.write(out_root, report_dir, _write_text)
    _write_text(report_dir / "claims.md", md)
    return report_dir / "index.html"


def _stale(files, names, done, out_root, ran) -> dict[str, str]:
    """{scenario: why its results are not what it gives now}: this build tried to run it
    and could not (its FMU cut short, a broken binary, a changed GUID that no longer loads,
    a failed run), or, without running, its content key is not the one of its results."""
    out = {}
    for f in files:
        if f.stem not in names:
            continue
        st = done.get(f.stem)
        if st is not None and st not in ("ran", "cached"):
            out[f.stem] = ("it no longer " + ("loads" if st.startswith("invalid") else "runs")
                           + ": " + " ".join(st.split(": ", 1)[-1].split())[:300])
        elif not ran and not cache.is_current(f, f.stem, out_root):
            out[f.stem] = ("its scenario, tables, FMUs or code changed since these results "
                           "(make report runs it again)")
    return out


def _margins(files, out_root, log=print) -> dict:
    """{scenario: its stored margin (cosim/margin.py)} for the scenarios whose margin is
    current; a damaged file is named (in one line) and left out."""
    from ..margin import load_stored, margin_path
    out = {}
    for f in files:
        doc, why = load_stored(f, out_root)
        if doc:
            out[f.stem] = doc
        elif why.startswith("damaged"):
            log(f"  {margin_path(f.stem, out_root)}: {why}; not shown")
    return out


def _attach_margins(rows, docs, stored):
    """Each claim row of a scenario gets its margin (`margin`: the phrase) by the line of its
    expectation: a scenario's rows come in the order of its results' expectations."""
    for name, doc in stored.items():
        verdicts = (docs.get(name) or {}).get("expectations") or []
        mine = [r for r in rows if r.get("scenarios") == [name]]
        if len(mine) != len(verdicts):
            continue
        by_line = {c["line"]: c["phrase"] for c in doc["claims"]}
        for r, v in zip(mine, verdicts):
            if v.get("kind") not in ("claim", "fit"):
                continue
            if v.get("line") in by_line:
                r["margin"] = by_line[v["line"]]
            elif v.get("status") not in ("holds", "known_disagreement_now_holds"):
                r["margin"] = "not searched: does not hold as run"
            elif not doc["claims"] and doc.get("varied", "").startswith("nothing to vary"):
                r["margin"] = "nothing to vary (model exchange only)"


def _components(f):
    from ..scenario import load
    try:
        return list(load(f).components.values())
    except ScenarioError:
        return []


def workspace_headlines(out_root, names, log) -> dict:
    """{paper: rows} of the workspace's scenarios/claims/headlines.py (its `headlines(out_root,
    names, log)`), or {} when it has none. The numbers are the workspace's to define: the
    package knows no paper. A module that fails is one line, and the report goes on."""
    import importlib.util
    from ..workspace import current
    f = current().scenarios / "claims" / "headlines.py"
    if not f.is_file():
        return {}
    try:
        spec = importlib.util.spec_from_file_location("cosim_workspace_headlines", f)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.headlines(out_root, names, log)
    except Exception as e:          # the workspace's code: say where, keep the report
        log(f"  {f}: headline numbers not shown ({type(e).__name__}: {e})")
        return {}


def add_arguments(ap) -> None:
    ap.add_argument("scenarios", nargs="*", help="only these scenarios (default: all)")
    ap.add_argument("--out", default=None, help="results directory (default: the workspace's "
                    "results/)")
    ap.add_argument("--report", default=None, help="report directory (default: the "
                    "workspace's report/)")
    ap.add_argument("--no-run", action="store_true", help="use the results as they are "
                    "(and the stored coupling margins: none is computed)")
    ap.add_argument("--jobs", type=int, default=None,
                    help="processes computing coupling margins (default: the cores available)")
    ap.set_defaults(kept="every run and coupling margin finished before is kept (each file "
                         "written whole), the report pages were not rewritten")


def _check_names(names) -> None:
    """Scenarios given by name must be the workspace's (a typo would give a report of none)."""
    from ..scenario.errors import did_you_mean
    from ..workspace import current
    folder = Path(current().scenarios)
    known = sorted(p.stem for p in folder.glob("*.yaml"))
    for n in names or ():
        if n not in known:
            raise ScenarioError(folder / f"{n}.yaml", 0, "no such scenario file"
                                + did_you_mean(n, known))


def run(args) -> int:
    """`cosim report`: errors of the files are ScenarioError (exit 2, cosim/cli.py)."""
    _check_names(args.scenarios)
    try:
        page = build(args.out, args.report, run=not args.no_run, only=args.scenarios or None,
                     jobs=args.jobs)
    except OSError as e:        # a full disk, a quota, a report path that is a file
        where = e.filename or args.report
        print(f"report: cannot write {where}: {e.strerror or e}; the previous report in "
              f"{args.report} is unchanged (a report is written whole or not at all); run "
              "it again when there is room", file=sys.stderr)
        return 1
    print(f"report: {page} (claims: {Path(args.report) / 'claims.md'})")
    return 0


def main(argv=None) -> int:
    """`python -m cosim.report ...` is `cosim report ...`."""
    from ..cli import main as cli
    return cli(["report", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    from ..cli import entry
    entry(["report", *sys.argv[1:]])
