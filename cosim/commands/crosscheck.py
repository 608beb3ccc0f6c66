"""`cosim crosscheck [NAMES...] [--engines ecos,libcosim,fmpy]`: each scenario's CS form
exported as an SSP and run by other engines, compared with our master's run of the same
archive and judged again (cosim/crosscheck/); results/crosscheck/crosscheck.json, one progress
line per scenario and engine. Exit 0 when every difference (deviation, verdict) is explained by
a note (a refusal is a result, with its reason), 1 when one is not (--strict: when any verdict
differs), 2 for bad input."""
from __future__ import annotations

import sys


def add_arguments(ap) -> None:
    ap.add_argument("names", nargs="*", help="scenario names or paths (default: every "
                                             "scenario of the workspace)")
    ap.add_argument("--engines", default=None, metavar="LIST",
                    help="comma-separated, from ecos,libcosim,fmpy (default: all three)")
    ap.add_argument("--out", default=None,
                    help="results folder (default: the workspace's results/; writes "
                         "crosscheck/ inside)")
    ap.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--strict", action="store_true",
                    help="exit 1 when any verdict differs, even where a note explains why")


def _engines(text):
    from ..analysis.results_dir import ResultsError
    from ..crosscheck import ENGINES
    if text is None:
        return ENGINES
    names = [e.strip() for e in text.split(",") if e.strip()]
    bad = [e for e in names if e not in ENGINES]
    if bad or not names:
        what = f"unknown engine {bad[0]!r}" if bad else "empty"
        raise ResultsError(f"--engines {text!r}: {what}; choose from {','.join(ENGINES)}")
    return tuple(dict.fromkeys(names))


def run(args) -> int:
    from ..cli import _path
    from ..crosscheck.run import crosscheck
    from ..scenario.schema import load
    from ..workspace import current
    from ..analysis.results_dir import check_out_root
    engines = _engines(args.engines)
    check_out_root(args.out)            # --out naming a file: one line (ResultsError)
    files = [_path(n) for n in args.names] if args.names else current().scenario_files()
    from ..scenario import ScenarioError
    for f in files:
        if f.suffix not in (".yaml", ".yml"):
            raise ScenarioError(str(f), 0, "cosim crosscheck takes scenario files (.yaml): it "
                                "exports their archives itself")
        load(f)               # a bad or missing file: its one line, exit 2, nothing run
    say = (lambda *_: None) if args.quiet else (lambda s: print(s, flush=True))
    doc = crosscheck(files, engines, args.out, say=say)
    s = doc["summary"]
    dev = "-" if s["max_deviation"] is None else f"{s['max_deviation']:.2g}"
    print(f"crosscheck: {s['exported']} of {s['scenarios']} scenarios exported; {s['ran']} of "
          f"{s['runs']} engine runs ran, {s['verdicts_equal']} with our verdicts"
          + (f" ({s['stable_step']} scenarios at a stable step)" if s.get("stable_step") else "")
          + "; max deviation "
          f"{dev} of range; {s['unexplained']} with an unexplained difference "
          f"({doc['seconds']:.1f} s) -> {args.out}/crosscheck/crosscheck.json",
          file=sys.stderr if args.quiet else sys.stdout)
    if s["unexplained"] or (args.strict and s["verdicts_equal"] < s["ran"]):
        return 1
    return 0
