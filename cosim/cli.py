"""`cosim VERB ...` (also `python -m cosim VERB ...`): the one command line of the tool.

Exit codes (like pytest's xfail): 0 every expectation holds or is a documented known
disagreement that still disagrees; 1 any other expectation fails, or the run failed;
2 the scenario file is wrong (reported as file:line: message, no traceback). With --strict
known disagreements fail too, and so do those that now hold (their note is out of date).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path


def _scenarios() -> Path:
    """scenarios/ of the workspace (cosim/workspace.py)."""
    from .workspace import current
    return current().scenarios


def _number_arg(kind, ok, want):
    """An argparse type: `kind` (int or float) of `text`, accepted where ok(v), else the
    one-line refusal "'<text>': give <want>"."""
    def parse(text: str):
        import argparse
        try:
            v = kind(text)
        except ValueError:
            what = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{text!r}: give {want}")
        return v
    return parse


_positive_int = _number_arg(int, lambda v: v >= 2, "a whole number of 2 or more")
_percent = _number_arg(float, lambda v: 0 < v <= 100, "a per cent above 0, at most 100")
_positive = _number_arg(float, lambda v: v > 1 and math.isfinite(v), "a number above 1")


def _path(arg: str) -> Path:
    """A scenario file from a path (ends in .yaml/.yml or holds a /) or a checked name."""
    from .scenario.names import bad_name_error, name_problem
    p = Path(arg)
    if p.suffix in (".yaml", ".yml", ".ssp", ".xml"):
        return p
    problem = name_problem(arg) if "/" not in arg else \
        "give a scenario by name or as a path ending in .yaml"
    if problem:
        raise bad_name_error(arg, problem)
    return _scenarios() / f"{arg}.yaml"


def cmd_run(args) -> int:
    """The runs; refused for bad scenario files only (exit 2), they leave no --out folder
    behind that they created."""
    from .analysis.results_dir import refusal_leaves_nothing
    return refusal_leaves_nothing(args.out, lambda: _run(args))


def _build_missing(path: Path) -> None:
    """Build the workspace FMUs a scenario names that do not exist yet (`cosim init DIR &&
    cosim design --all && cosim run NAME` needs no `cosim fmu`); an FMU that exists is used as
    it is (`cosim fmu` or `make scenario` rebuild stale ones). A scenario file that does not
    load is left for the plan to report."""
    from .fmi.build import build_fmu
    from .scenario import ScenarioError, load
    from .workspace import SkipBuild, current
    ws = current()
    if not ws.found:
        return
    try:
        sc = load(path)
    except ScenarioError:
        return
    for c in sc.components.values():
        p = Path(c.fmu)
        if p.exists() or p.suffix != ".fmu" or p.parent.resolve() != ws.fmus.resolve() \
                or p.stem not in ws.registry():
            continue
        print(f"{ws.rel(p)} missing: building it from {ws.rel(ws.registry()[p.stem])}",
              file=sys.stderr)
        try:
            build_fmu(ws.load_system(p.stem), ws.fmus)
        except SkipBuild as e:          # no design yet: the plan says the FMU is missing
            print(e, file=sys.stderr)


def _run(args) -> int:
    from .analysis import outcome
    from .analysis.report import summary, warning_note, write_failure, write_results
    from .analysis.results_dir import ResultsError, check_out_root, locked, refuse_old_sweep
    from .batch.worker import exhausted
    from .master import MasterError, load_plan
    from .content_key import run_key_or_none
    from .runner import run
    from .scenario import ScenarioError
    check_out_root(args.out)            # --out naming a file: one line before any run
    # resolved once: nothing the run does (an FMU library that changes the working folder
    # while it loads) can send the results elsewhere
    args.out = os.path.abspath(args.out)
    worst = 0
    verdicts = []
    for arg in args.scenarios:
        try:
            _build_missing(_path(arg))
            plan = load_plan(_path(arg))
        except ScenarioError as e:
            print(e, file=sys.stderr)
            worst = max(worst, 2)
            verdicts.append((arg, "INVALID"))
            continue
        for note in plan.notes:
            print(note if note.startswith("warning: ") else f"note: {note}", file=sys.stderr)
        name = plan.scenario.name
        try:
            refuse_old_sweep(args.out, name)   # an old-layout sweep's results/<name>/
        except ResultsError as e:
            print(e, file=sys.stderr)
            worst = max(worst, 2)
            verdicts.append((name, "REFUSED"))
            continue
        # one run of a name at a time: a second waits, then replaces the folder as a whole
        with locked(args.out, name):
            # what the run starts from, for make report (which runs the default engine: a
            # run on another one is not what it would compute, so it gets no key)
            key = run_key_or_none(plan.scenario.file) if getattr(args, "engine", "c") == "c" \
                else None
            try:
                res = run(plan, progress=None if not args.quiet else False,
                          engine=getattr(args, "engine", "c"))
            except (MasterError, OSError, MemoryError) as e:
                if not isinstance(e, MasterError) and not exhausted(e):
                    raise
                t = getattr(e, "time_reached", None)
                if exhausted(e):
                    # the machine's limit (a full disk, ulimit -f, no memory), not the
                    # scenario's result: the previous results stay as they were
                    print(f"{plan.scenario.file}: run failed for an exhausted resource of "
                          f"this machine: {_one_line(e)}; the previous results of {name!r} "
                          "are kept (free the resource and run again)", file=sys.stderr)
                    worst = max(worst, 1)
                    verdicts.append((name, "RUN FAILED"))
                    continue
                try:
                    out = write_failure(plan, str(e), t, args.out)
                    kept = f"recorded in {out}/{name}.json"
                except OSError as w:
                    kept = f"not recorded: {w.strerror or w}"
                print(f"{plan.scenario.file}: run failed"
                      + (f" at t = {t:g} of {plan.scenario.stop_time:g} s" if t is not None
                         else "") + f": {e} ({kept})", file=sys.stderr)
                worst = max(worst, 1)
                verdicts.append((name, "RUN FAILED"))
                continue
            strict = getattr(args, "strict", False)
            try:
                out = write_results(plan, res, args.out, key=key)
            except OSError as e:        # a full disk, a quota, ulimit -f
                print(f"{plan.scenario.file}: run done but its results could not be written "
                      f"({e.strerror or e}); the previous results of {name!r} are unchanged",
                      file=sys.stderr)
                worst = max(worst, 1)
                verdicts.append((name, "NOT WRITTEN"))
                continue
        text = summary(plan, res, strict).split("\n")
        print("\n".join(text[:-1] + [f"  results in {out}/", text[-1]]))   # verdict last
        worst = max(worst, outcome.exit_code(res.verdicts, strict))
        verdicts.append((name, outcome.verdict_word(res.verdicts, strict)
                         + f": {outcome.summary_line(res.verdicts)}" + warning_note(res)))
    if len(verdicts) > 1:
        w = max(len(n) for n, _ in verdicts)
        print(f"\n{len(verdicts)} scenarios:")
        for n, v in verdicts:
            print(f"  {n.ljust(w)}  {v}")
    return worst


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:300] or type(e).__name__


def cmd_check(args) -> int:
    from .master import load_plan
    from .scenario import ScenarioError
    rc = 0
    for arg in args.scenarios:
        try:
            plan = load_plan(_path(arg))
            for note in plan.notes:
                print(note if note.startswith("warning: ") else f"note: {note}", file=sys.stderr)
            print(f"{_path(arg)}: ok")
        except ScenarioError as e:
            print(e, file=sys.stderr)
            rc = 2
    return rc


def cmd_needs(args) -> int:
    """Print the fmus/<name>.fmu files a scenario needs that do not exist yet (for make);
    with --all every fmus/ FMU it uses (make rebuilds the stale ones)."""
    from .scenario import ScenarioError, load
    names, rc = [], 0
    for arg in args.scenarios:
        try:
            sc = load(_path(arg))
        except ScenarioError as e:
            print(e, file=sys.stderr)
            if not args.keep_going:
                return 2
            rc = 2      # the others' FMUs are still listed (make scenarios builds them)
            continue
        for c in sc.components.values():
            wanted = args.all or not c.fmu.exists()
            if wanted and c.fmu.parent.name == "fmus" and c.fmu.stem not in names:
                names.append(c.fmu.stem)
    print(" ".join(names))
    return 0 if args.keep_going else rc


def cmd_list(args) -> int:
    from .scenario import ScenarioError, load
    if args.claims:
        return cmd_list_claims(args)
    rows = []
    for p in sorted(_scenarios().glob("*.yaml")):
        try:
            sc = load(p)
            comps = ", ".join(f"{c.fmu.stem}({c.interface})" for c in sc.components.values())
            n = {k: sum(e.kind == k for e in sc.expect) for k in ("claim", "fit", "check")}
            kinds = ", ".join(f"{v} {k}{'s' if v != 1 else ''}" for k, v in n.items()
                              if v) or "no expectations"
            rows.append((sc.name, f"{sc.stop_time:g} s", comps, kinds, sc.description[:60]))
        except ScenarioError as e:
            rows.append((p.stem, "", "INVALID", "", str(e)[:70]))
    w = [max((len(r[i]) for r in rows), default=0) for i in range(4)]
    for r in rows:
        print("  ".join(c.ljust(w[i]) for i, c in enumerate(r[:4])) + f"  {r[4]}")
    return 0


def cmd_list_claims(args) -> int:
    """Counts of the papers' claims per paper (reproduced out of sample, fragile, known
    disagreements, failing), then fits and our own checks apart, over every scenario and
    cross-run claim; runs the scenarios whose results are missing or stale unless --no-run."""
    from .analysis.claims import _stale, claims_table, counts, counts_by_paper
    from .master import MasterError
    from .scenario import ScenarioError
    from .runner import run_and_write
    todo = [] if args.no_run else [p for p in sorted(_scenarios().glob("*.yaml"))
                                   if _stale(p, p.stem, args.out)]
    done = []

    def run_one(p, out_root):
        """run_and_write, said on stderr: the first time this runs every scenario."""
        if not done:
            print(f"list --claims: running the {len(todo)} scenario(s) whose results in "
                  f"{args.out}/ are missing or stale (about 1 s each; --no-run runs none)",
                  file=sys.stderr)
        done.append(p)
        print(f"  [{len(done)}/{max(len(todo), len(done))}] {Path(p).stem}", file=sys.stderr,
              flush=True)
        return run_and_write(p, out_root)
    try:
        rows = claims_table(args.out, run=None if args.no_run else run_one)
    except ScenarioError as e:
        print(e, file=sys.stderr)
        return 2
    except MasterError as e:
        print(f"run failed: {e}", file=sys.stderr)
        return 1
    per = counts_by_paper(rows)
    total = counts(rows)
    cols = list(per) + ["all"]
    # scenarios of no paper (ours: furuta, the URDF robots) have a column too: name it
    print(f"{'':28s}" + "".join(f"{c or 'no paper':>10s}" for c in cols))
    for k in total:
        print(f"{k:28s}" + "".join(f"{(per[c] if c in per else total)[k]:>10d}" for c in cols))
    print("(a claim is a paper's statement on a run its design never saw; a fit is one the "
          "design saw; a check is ours: neither counts as reproduced)")
    bad = [r for r in rows if r["status"] not in ("holds", "not_run")]
    if bad:
        print("\nnot reproduced as stated:")
    for r in bad:
        wanted = f" (paper: {r['paper_value']})" if r["paper_value"] is not None else ""
        print(f"  [{r['status']}] {r['paper'] or 'no paper'} {'+'.join(r['scenarios'])} ({r['kind']}): "
              f"{r['expect']}{wanted}; ours {r['ours']}")
        if r["note"]:
            print(f"      {r['note']}")
    return 0


def _load_csv(name, out):
    from .analysis.results_dir import read_checked, split_header
    from .master.engine import Result
    got = read_checked(out, name)       # ResultsError for a truncated or stale CSV
    if got is None:
        return None
    header, data = got
    sigs, units = {}, {}
    for i, h in enumerate(header[1:], start=1):
        lab, unit = split_header(h)
        sigs[lab], units[lab] = data[:, i], ("" if unit == "1" else unit)
    return Result(name, data[:, 0], sigs, units)


def _result_for(arg, out):
    """A scenario's result from results/<name>/<name>.csv, running it first if missing."""
    from .scenario import load
    name = load(_path(arg)).name if _path(arg).exists() else arg
    res = _load_csv(name, out)
    if res is None:
        args = argparse.Namespace(scenarios=[arg], out=out, quiet=False)
        rc = cmd_run(args)
        res = _load_csv(name, out)
        if res is None:             # the run said why (one line): its exit code is ours
            raise Refused(rc or 1)
    return name, res


def cmd_plot(args) -> int:
    from .analysis.expect import evaluate
    from .analysis.plots import plot_result
    from .master import load_plan
    from .scenario import ScenarioError
    for arg in args.scenarios:
        try:
            plan = load_plan(_path(arg))
        except ScenarioError as e:
            print(e, file=sys.stderr)
            return 2
        name, res = _result_for(arg, args.out)
        from .analysis.results_dir import read_doc
        doc = read_doc(args.out, name)      # fields checked: ResultsError in one line
        if doc is not None:      # how the run ended is in its JSON, not in the CSV
            res.failure, res.diverged_at = doc.get("failure"), doc.get("diverged_at")
            res.stats["time_reached"] = doc.get("time_reached")
        evaluate(plan, res)
        p = Path(args.out) / name / f"{name}.png"
        plot_result(plan, res, p)       # replaced whole (cosim.atomic), never half-drawn
        print(p)
    return 0


def cmd_margin(args) -> int:
    """The largest communication step at which a scenario's claims all hold, and where its
    controllers' sampled loops stop being stable (cosim/margin.py)."""
    from .margin import margin
    from .master import MasterError
    from .scenario import ScenarioError
    rc = 0
    for arg in args.scenarios:
        try:
            m = margin(_path(arg), max_factor=args.max_factor, max_runs=args.max_runs,
                       ratio=1 + args.within / 100)
        except ScenarioError as e:
            print(e, file=sys.stderr)
            return 2
        except MasterError as e:
            print(f"{arg}: run failed: {e}", file=sys.stderr)
            rc = 1
            continue
        print("\n".join(m.lines()))
        from .margin import store
        print(f"  stored in {store(m, _path(arg), args.out)} (the report shows it)")
    return rc


def cmd_compare(args) -> int:
    """Overlay two or more runs that recorded the same signals (seed 002's Fig. 11:
    lq_120deg lqi_120deg) into results/compare_<a>_vs_<b>.png."""
    from .analysis.plots import SignalMismatch, plot_compare
    from .scenario import ScenarioError
    if len(args.scenarios) < 2:
        print("compare needs two or more runs, e.g. lq_120deg lqi_120deg", file=sys.stderr)
        return 2
    if len(args.scenarios) > MAX_COMPARE:
        print(f"compare: {len(args.scenarios)} runs; at most {MAX_COMPARE} in one picture",
              file=sys.stderr)
        return 2
    if args.output is not None:
        o = Path(args.output)
        if o.suffix.lower() != ".png" or o.is_dir():
            print(f"-o {str(o)[:80]}: " + ("is a folder" if o.is_dir() else "the picture is a "
                  "PNG") + "; give a file name ending in .png", file=sys.stderr)
            return 2
    if args.unit is not None:
        from .scenario import units
        try:
            units.check_known(args.unit)
        except units.UnitError as e:
            print(f"--unit {args.unit[:40]!r}: {e}", file=sys.stderr)
            return 2
    try:
        results = [_result_for(a, args.out) for a in args.scenarios]
    except ScenarioError as e:
        print(e, file=sys.stderr)
        return 2
    from .analysis.results_dir import read_doc
    docs = {}
    for name, _ in results:
        doc = read_doc(args.out, name)      # fields checked: ResultsError in one line
        if doc is not None:
            docs[name] = doc
    if args.unit is not None:       # every overlaid signal must convert to it
        from .analysis.plots import common_signals
        from .scenario import units
        try:
            labels = common_signals(results, args.signals)
        except SignalMismatch:
            labels = []
        for lab in labels:
            for n, r in results:
                try:
                    units.factor(r.units.get(lab, ""), args.unit)
                except units.UnitError:
                    print(f"--unit {args.unit!r}: {n}'s {lab} is in "
                          f"{r.units.get(lab) or 'no unit'}, which does not convert to it",
                          file=sys.stderr)
                    return 2
    out = Path(args.output or Path(args.out) / _compare_name([n for n, _ in results]))
    if not args.signals and not args.unit and _paper_layout(results, args.out, out):
        return 0
    try:
        plot_compare(results, out, args.signals, args.unit, docs=docs)
    except SignalMismatch as e:
        print(f"cannot overlay {' and '.join(n for n, _ in results)}: {e}", file=sys.stderr)
        return 2
    print(out)
    return 0


MAX_COMPARE = 12


def _compare_name(names) -> str:
    """compare_<a>_vs_<b>.png, shortened with a hash of the names when it would not make a
    file name (at most 255 bytes)."""
    full = "compare_" + "_vs_".join(names) + ".png"
    if len(full.encode()) <= 200:
        return full
    import hashlib
    h = hashlib.sha256("\0".join(names).encode()).hexdigest()[:12]
    return f"compare_{names[0][:60]}_vs_{len(names) - 1}_more_{h}.png"


def _paper_layout(results, out_root, out) -> bool:
    """Draw the overlay in a paper's layout when a figure file declares these runs in this
    order (lq_120deg lqi_120deg: seed 002's Fig. 11); False when none does."""
    from .report import figspec, paperfigs
    from .report.runs import load_run
    from .scenario import ScenarioError
    names = [n for n, _ in results]
    try:
        papers = figspec.load_all()
    except ScenarioError:
        return False
    fig = next((f for p in papers for f in p.figures if list(f.runs.values()) == names), None)
    if fig is None:
        return False
    runs = {n: load_run(n, out_root) for n in names}
    if any(r is None for r in runs.values()):
        return False
    try:
        paperfigs.draw(fig, runs, out)
    except ScenarioError:
        return False
    print(f"{out} (the layout of {fig.title}, {fig.file}:{fig.line})")
    return True


def cmd_export_ssp(args) -> int:
    from .analysis.results_dir import check_out_root
    from .fmi.build import BuildError
    from .fmi.integrity import archive_problem
    from .fmi.platforms import ToolchainError
    from .master import load_plan
    from .scenario import ScenarioError
    from .ssp import export_ssp
    rc = 0
    if args.step is not None and not (0 < args.step < float("inf")):
        print(f"--step: the communication step must be a positive number of seconds, got "
              f"{args.step:g}", file=sys.stderr)
        return 2
    for arg in args.scenarios:
        check_out_root(args.out)        # --out naming a file: one line (ResultsError)
        try:
            plan = load_plan(_path(arg))
            damaged = [(c, archive_problem(Path(c.path))) for c in plan.components.values()]
            damaged = [(c, why) for c, why in damaged if why]
            if damaged:                         # never pack a damaged FMU
                c, why = damaged[0]
                print(f"{plan.scenario.file}: {c.name}: {c.path} is damaged ({why}); "
                      "rebuild or replace it", file=sys.stderr)
                rc = 2
                continue
            path, warnings = export_ssp(plan, args.out, step=args.step)
        except ScenarioError as e:
            print(e, file=sys.stderr)
            rc = 2
            continue
        except OSError as e:          # a full disk, a quota, ulimit -f: the old archive stays
            print(f"{_path(arg)}: the archive could not be written ({e.strerror or e}); "
                  "an earlier one is unchanged", file=sys.stderr)
            rc = max(rc, 1)
            continue
        except (BuildError, ToolchainError) as e:     # a signal-source FMU did not build
            print(f"{_path(arg)}: a signal-source FMU could not be built ({e}); an earlier "
                  "archive is unchanged", file=sys.stderr)
            rc = max(rc, 1)
            continue
        for w in warnings:
            print(f"warning: {_path(arg)}: {w}", file=sys.stderr)
        print(path)
        if args.fmucontainer:
            from .ssp.fmucontainer import write_container_description
            try:
                desc = write_container_description(path, plan, args.step)
            except OSError as e:
                print(f"{path}: fmucontainer's description could not be written "
                      f"({e.strerror or e})", file=sys.stderr)
                rc = max(rc, 1)
                continue
            print(f"{desc} (then: fmucontainer -container {desc.name} -fmu-directory "
                  f"{desc.parent})")
    return rc


class _Parser(argparse.ArgumentParser):
    """Mistakes in the flags are one line (the usage is in --help), exit 2."""

    def error(self, message):
        message = message.replace("unrecognized arguments", "unknown option or argument")
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _scenario_args(p, what="scenario name (scenarios/<name>.yaml) or path"):
    p.add_argument("scenarios", nargs="+", help=what)


def _out_arg(p, what="results folder (default: the workspace's results/)"):
    p.add_argument("--out", default=None, help=what)


def _verb(sub, name, fn, help, kept=None):
    # `help` is %-formatted in the verbs' list, `description` is printed as it is
    p = sub.add_parser(name, help=help, description=help.replace("%%", "%"))
    p.set_defaults(fn=fn, kept=kept or "results of the interrupted run not written; earlier "
                   "results are unchanged")
    return p


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    ap = _Parser(prog="cosim", description=USAGE,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"cosim {__version__}")
    ap.add_argument("--workspace", "-C", metavar="DIR", default=None,
                    help="the workspace folder (default: $COSIM_WORKSPACE, else the first "
                         "folder from here upward with a cosim.toml)")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser, metavar="VERB")

    r = _verb(sub, "run", cmd_run, "run scenarios, write results/<name>/, check expectations")
    _scenario_args(r)
    _out_arg(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.add_argument("--strict", action="store_true",
                   help="known disagreements (and those that now hold) fail too")
    r.add_argument("--engine", choices=("c", "python"), default="c",
                   help="c: compiled kernel where it applies (default); python: reference loop")
    c = _verb(sub, "check", cmd_check, "validate scenarios against their FMUs without running")
    _scenario_args(c)
    ls = _verb(sub, "list", cmd_list, "list the workspace's scenarios (--claims: the papers' "
               "claims reproduced, per paper)")
    ls.add_argument("--claims", action="store_true",
                    help="count the papers' claims reproduced out of sample per paper, fits and "
                         "checks apart (runs scenarios whose results are missing or stale)")
    ls.add_argument("--no-run", action="store_true", help="with --claims: run nothing")
    _out_arg(ls)
    from .batch.cli import add_parser as add_sweep
    add_sweep(sub)
    mg = _verb(sub, "margin", cmd_margin, "largest communication step at which every claim "
               "still holds, and where the sampled loop goes unstable")
    _scenario_args(mg)
    mg.add_argument("--max-factor", type=_positive, default=1024.0,
                    help="search steps up to this multiple of the scenario's step (1024)")
    mg.add_argument("--max-runs", type=_positive_int, default=24,
                    help="runs at most per scenario, the scenario's own included (24)")
    mg.add_argument("--within", type=_percent, default=100 * (2 ** (1 / 16) - 1),
                    help="bisect each claim's bracket until its ends are within this many "
                         "per cent (4.4)")
    _out_arg(mg, "results folder (margins/ inside)")
    cp = _verb(sub, "compare", cmd_compare, "overlay runs, e.g. lq_120deg lqi_120deg")
    _scenario_args(cp)
    cp.add_argument("--signals", nargs="*", help="labels to overlay, e.g. plant.phi_dot")
    cp.add_argument("--unit", help="display unit, e.g. deg/s")
    _out_arg(cp)
    cp.add_argument("-o", "--output", help="PNG file (default results/compare_<a>_vs_<b>.png)")
    ex = _verb(sub, "export-ssp", cmd_export_ssp, "write results/<name>/<name>.ssp (SSP 1.0) "
               "of a scenario")
    _scenario_args(ex)
    _out_arg(ex)
    ex.add_argument("--step", type=float, metavar="H",
                    help="the archive's communication step in s (default: the scenario's); "
                    "sampled controllers and signal sources are sampled every H")
    ex.add_argument("--fmucontainer", action="store_true",
                    help="also write results/<name>/fmucontainer/: fmucontainer's JSON "
                    "description with the initial states as start values (its SSP reader "
                    "skips the bindings), beside the archive's FMUs")
    from .report import __main__ as report
    report.add_arguments(_verb(sub, "report", report.run, "run what is out of date, draw the "
                               "papers' figures, write report/index.html and claims.md"))
    from .regress import run as regress
    regress.add_arguments(_verb(sub, "regress", regress.run_check, "run scenarios and compare "
                                "them with scenarios/reference/"))
    regress.add_arguments(_verb(sub, "bless", regress.run_bless, "rewrite references, say what "
                                "changed and which verdicts flipped"), bless_flags=True)
    from .commands import animate, crosscheck, design, fmu, init
    crosscheck.add_arguments(_verb(sub, "crosscheck", crosscheck.run, "run scenarios' SSP "
                                   "export in Ecos, libcosim and fmpy; compare and re-judge"))
    design.add_arguments(_verb(sub, "design", design.run, "compute controller designs into "
                               "controllers/designs/ (NAME ... or --all)"))
    fmu.add_arguments(_verb(sub, "fmu", fmu.run, "build FMUs of the workspace's models and "
                            "controllers (or of a URDF robot) into fmus/"))
    init.add_arguments(_verb(sub, "init", init.run, "write a new workspace with a worked "
                             "example that runs (--from-urdf: your robot)"))
    animate.add_arguments(_verb(sub, "animate", animate.run, "open a run's 3-D animation "
                                "(results/<name>/<name>.html, written from its CSV if missing)"))
    from . import grad_cli, identify_cli
    grad_cli.add_arguments(_verb(sub, "grad", grad_cli.main, "exact gradient of a scenario "
                                 "measure with respect to parameters, gains, start values"))
    identify_cli.add_arguments(_verb(sub, "identify", identify_cli.main, "fit parameters of "
                                     "scenarios to measured CSV files (least squares, 95 %% "
                                     "intervals)"))
    p = _verb(sub, "plot", cmd_plot, "redraw results/<name>/<name>.png from the CSV")
    _scenario_args(p)
    _out_arg(p)
    from .control import sampling
    sampling.add_arguments(_verb(sub, "sampled", sampling.run, "is a designed controller "
                                 "stable sampled at these periods?"))
    n = _verb(sub, "needs", cmd_needs, "print the fmus/<name>.fmu files scenarios use that are "
              "missing (for make)")
    _scenario_args(n)
    n.add_argument("--all", action="store_true", help="every fmus/ FMU used, missing or not")
    n.add_argument("--keep-going", action="store_true",
                   help="report a bad scenario file and list the others' FMUs (exit 0)")
    return ap


USAGE = """\
Model robots, export them as FMUs, run closed-loop co-simulations from YAML scenarios.

Every verb works on the workspace it finds from the current folder upward (a folder with a
cosim.toml; --workspace DIR or $COSIM_WORKSPACE choose another). `cosim init DIR` makes one.

    cosim init my_robot && cd my_robot
    cosim design --all && cosim run cartpole_lqr

Exit codes: 0 done (every expectation holds, or disagrees as documented); 1 a run failed or
an expectation failed; 2 bad input (file:line: message); 130 interrupted (143 by SIGTERM).
"""

def _defaults(args, ws) -> None:
    """Unset folders are the workspace's own: its results/ and report/ (paths the user gives
    are taken from the current folder, as typed)."""
    for k, default in (("out", ws.results), ("report", ws.report)):
        if hasattr(args, k) and getattr(args, k) is None and args.cmd != "fmu":
            setattr(args, k, str(default))


# Arguments that name what a verb writes: a folder (--out, --report, init's DIR) or a file
# (-o, --json, --synthesize) whose folders the verb may create.
_FOLDER_ARGS, _FILE_ARGS = ("out", "report", "dir"), ("output", "json", "synthesize")


def _leaving_nothing(args) -> int:
    """args.fn(args), but a refusal (exit 2, or an error of bad input) removes every folder
    that the verb created for its outputs: a verb refused for a bad argument leaves no
    --out (--report, -o, ...) folder behind (cosim.analysis.results_dir.remove_scaffolding
    keeps a folder that holds any file)."""
    from .analysis.results_dir import first_missing, remove_scaffolding
    paths = [getattr(args, k) for k in _FOLDER_ARGS if isinstance(getattr(args, k, None), str)]
    paths += [str(Path(getattr(args, k)).parent) for k in _FILE_ARGS
              if isinstance(getattr(args, k, None), str)]
    made = {first_missing(p) for p in paths} - {None}
    ok = False
    try:
        rc = args.fn(args)
        ok = rc != 2
        return rc
    except Refused as e:
        ok = e.code != 2
        return e.code
    finally:
        if not ok:                      # refused, or an exception (one line from main)
            for top in made:
                remove_scaffolding(top)


class Refused(Exception):
    """A refusal already said on stderr (one line): main() returns its exit code."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def main(argv=None) -> int:
    """The `cosim` command: one parser, one place that turns errors into one line and an
    exit code (2 bad input, 1 failed run, 128 + signal interrupted), one interrupt handler."""
    from . import interrupt, workspace
    from .analysis.results_dir import ResultsError
    from .master import MasterError
    from .modeling import ModelError
    from .scenario import ScenarioError
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:         # a mistake in the flags (one line printed), or --help
        return e.code if isinstance(e.code, int) else 2
    try:
        ws = workspace.use(os.path.abspath(args.workspace)) if args.workspace else \
            workspace.current()
        _defaults(args, ws)
        # SIGINT/SIGTERM set a flag the master checks after every solver call (an exception
        # inside a ctypes callback would be dropped); results are then left as they were
        with interrupt.handling():
            return _leaving_nothing(args)
    except (KeyboardInterrupt, interrupt.Interrupted) as e:
        what = getattr(e, "args", None) and e.args[0] or "SIGINT"
        print(f"interrupted ({what}): {args.kept}", file=sys.stderr)
        return 128 + getattr(e, "signum", 2)       # 130 for Ctrl-C, 143 for SIGTERM
    except (ResultsError, ScenarioError, workspace.WorkspaceError, ModelError) as e:
        print(e, file=sys.stderr)
        return 2
    except MasterError as e:
        print(f"run failed: {e}", file=sys.stderr)
        return 1
    finally:
        workspace.use(None)


def entry(argv=None) -> None:
    """The console script `cosim` and every `python -m cosim...` shim: a signal before or
    after a command (during imports, after the results are written) changes nothing."""
    import signal

    fired: list[int] = []

    def early(signum, frame):
        if not fired:
            print(f"interrupted ({signal.Signals(signum).name}) outside a run; results, if "
                  "any, are complete", file=sys.stderr)
        fired.append(signum)
        raise SystemExit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, early)
    try:
        rc = main(argv)
    except BaseException:
        # the signal came during an import: a compiled module's initialisation turns our
        # SystemExit into ImportError (scipy's did, in CI), which must not show as a traceback
        if fired:
            sys.exit(128 + fired[0])
        raise
    for s in (signal.SIGINT, signal.SIGTERM):   # done and written: a late signal is moot
        signal.signal(s, signal.SIG_IGN)
    sys.exit(rc)


if __name__ == "__main__":
    entry()
