"""`python -m cosim sweep SCENARIO|SWEEP_FILE --vary target=values ...`

Exit codes: 0 the sweep ran (every point is a row, whatever its verdicts); 1 the cluster
could not be used or was lost, a file could not be written, or every point ended in error
(the finished points are kept); 2 a bad sweep (file:line: message, or the flag); 130 (143)
interrupted by Ctrl-C (SIGTERM), every finished point kept (run the same command again to
resume).
"""
from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sub) -> None:
    s = sub.add_parser("sweep", help="run a scenario over many points (grid, list, Monte "
                       "Carlo) on Dask; table + pictures in results/sweeps/<sweep>/")
    s.add_argument("target", help="a scenario (name or file) with --vary, or a sweep file "
                   "(scenarios/sweeps/<name>.yaml, by path or name)")
    s.add_argument("--vary", action="append", default=[], metavar="TARGET=VALUES",
                   help="plant.m3=0:1.2:25 (lo:hi:n, ends included), a,b,c, "
                   "normal(mu,sigma) or uniform(lo,hi); a trailing unit: \"0:10:5 deg\"")
    s.add_argument("--samples", type=int, help="draws of the random axes")
    s.add_argument("--seed", type=int, default=None, help="seed of the draws (default 0)")
    s.add_argument("--name", help="results/sweeps/<name>/ (default sweep_<scenario>)")
    s.add_argument("--out", default=None, help="results folder (default: the workspace's results/)")
    s.add_argument("--engine", help="passed to the runner (e.g. python)")
    s.add_argument("--workers", type=int, help="workers of the embedded cluster (default: one "
                   "per core)")
    s.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:port); "
                   "default $COSIM_SCHEDULER, else an embedded LocalCluster")
    s.add_argument("--serial", action="store_true", help="run every point in this process")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.set_defaults(fn=cmd_sweep, kept="every finished point is kept; the same command resumes")


ENGINES = ("c", "python")


def check_args(args) -> str | None:
    """Why the flags cannot make a sweep (one line), or None."""
    from ..analysis.results_dir import ResultsError, check_out_root
    from .axes import clip
    from .cluster import ClusterError, check_address, scheduler_address
    if args.workers is not None and args.workers < 1:
        return f"--workers {args.workers}: must be >= 1"
    if args.seed is not None and not 0 <= args.seed < 2**128:
        return f"--seed {clip(args.seed)}: must be a whole number from 0 to 2**128-1"
    if args.samples is not None and args.samples < 1:
        return f"--samples {clip(args.samples)}: must be >= 1"
    if args.engine is not None and args.engine not in ENGINES:
        return f"--engine {clip(args.engine)!r}: valid engines are {', '.join(ENGINES)}"
    try:
        address = scheduler_address(args.scheduler)
        if address and not args.serial:
            check_address(address, "--scheduler" if args.scheduler else "COSIM_SCHEDULER")
        check_out_root(args.out, writable=True)
    except (ClusterError, ResultsError) as e:
        return str(e)
    return None


def cmd_sweep(args) -> int:
    """The sweep; refused for a bad argument or file (exit 2), or stopped before it wrote
    anything (exit 1: a cluster it cannot use), it leaves no --out folder behind that it
    created."""
    from ..analysis.results_dir import refusal_leaves_nothing
    return refusal_leaves_nothing(args.out, lambda: _sweep(args), codes=(1, 2))


def _sweep(args) -> int:
    from ..scenario import ScenarioError
    from . import spec
    from .cluster import ClusterError
    from .sweep import run
    why = check_args(args)
    if why:
        print(why, file=sys.stderr)
        return 2
    args.out = str(Path(args.out).resolve())        # one place, whatever the cwd later is
    try:
        f = spec.sweep_path(args.target)
        if f is not None:
            if args.vary or args.samples is not None:
                print(f"{f}: a sweep file sets its own axes; drop --vary/--samples or sweep "
                      "the scenario itself", file=sys.stderr)
                return 2
            sw = spec.from_file(f)
            if args.seed is not None:
                sw.seed = args.seed
            if args.name:
                sw.name = spec.cli_name(args.name)
        else:
            sw = spec.from_args(args.target, args.vary, args.samples,
                                0 if args.seed is None else args.seed, args.name)
        out = run(sw, Path(args.out), args.engine, args.scheduler, args.workers, args.serial,
                  progress=not args.quiet)
    except ScenarioError as e:
        print(str(e).replace("command line:0: ", ""), file=sys.stderr)
        return 2
    except ClusterError as e:
        print(e, file=sys.stderr)
        return 1
    except OSError as e:        # a full disk, a quota, a folder that went away
        print(f"sweep stopped: cannot write {e.filename or args.out}: {e.strerror or e}; the "
              "points finished so far are kept, run the same command again to resume",
              file=sys.stderr)
        return 1
    counts = ", ".join(f"{v} {k}" for k, v in sorted(out.counts.items()))
    print(f"{sw.name}: {out.points} points: {out.reused} reused, {out.ran} run"
          + (f" ({counts})" if counts else ""))
    for p in [out.csv, out.parquet, *out.pictures]:
        if p is not None:
            print(f"  {p}")
    kept = f"{len(out.rows)} of {out.points} points kept" + (f" in {out.csv}" if out.csv else "")
    if out.lost:
        print(f"sweep stopped: {out.lost}; {kept}; run the same command again to resume",
              file=sys.stderr)
        return 1
    if out.interrupted:
        import signal
        print(f"interrupted ({signal.Signals(out.signal).name}): {len(out.rows)} of "
              f"{out.points} points kept" + (f" in {out.csv}" if out.csv else "")
              + "; run the same command again to resume", file=sys.stderr)
        return 128 + int(out.signal)
    bad = [r for r in out.rows if r.get("status") in ("error", "invalid")]
    if out.rows and len(bad) == len(out.rows):
        why = " ".join(str(bad[0].get("failure", "")).split())[:200]
        print(f"every point of {sw.name} ended in error or invalid (the first: {why})",
              file=sys.stderr)
        return 1
    return 0
