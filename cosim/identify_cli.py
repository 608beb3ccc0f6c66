"""`cosim identify SCENARIO... --data CSV... --fit plant.Cp1=0:0.5 ...`: fit named parameters
of scenarios to measured responses (cosim/batch/identify.py: weighted least squares with the
exact Jacobian from the sensitivities, bounds, covariance and 95 % intervals).

One CSV per scenario, in the same order (a `time` column in s, one column per recorded label
in that label's unit). `--fit NAME=LO:HI[:START]` per parameter (the FMU's unit; START
defaults to the middle of the box). `--sigma 0.2 deg` weights every residual by the stated
noise std (a number in the measured label's unit, or with a unit). Writes
<out>/identify/<name>/fit.json, fit.png (measured against fitted, one panel per
experiment and signal) and fit_<scenario>.csv (the measured and fitted curves the report
draws as the paper lays them out), each atomically.

`--synthesize CSV --noise 0.2 deg --seed 0` instead runs each scenario once and writes its
recorded signals plus seeded Gaussian noise as a CSV marked synthetic (one per scenario:
CSV is then a prefix, `<CSV>_<scenario>.csv`), for trying an identification before the
measurements exist.

Exit codes: 0 done; 1 a run failed or a file could not be written; 2 bad input (one line).
The verbs' CLI calls `add_arguments(parser)` and `main(args)` (or `add_parser(sub)`).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("scenarios", nargs="+", help="scenario names or paths (one experiment each)")
    p.add_argument("--data", action="append", default=[], help="measured CSV, one per scenario")
    p.add_argument("--fit", action="append", default=[], metavar="NAME=LO:HI[:START]",
                   help="a parameter to identify, e.g. plant.Cp1=0:0.5:0.1")
    p.add_argument("--sigma", help="noise std of the measurements: a number (the label's unit)"
                   " or 'VALUE UNIT', e.g. '0.2 deg'")
    p.add_argument("--synthesize", metavar="CSV", help="write synthetic data instead of fitting")
    p.add_argument("--signals", help="with --synthesize: comma-separated recorded labels")
    p.add_argument("--noise", help="with --synthesize: noise std, e.g. '0.2 deg'")
    p.add_argument("--seed", type=int, default=0, help="with --synthesize: noise seed")
    p.add_argument("--name", help="results folder name (default: the first scenario's)")
    p.add_argument("--out", default="results")
    p.add_argument("-q", "--quiet", action="store_true")


def add_parser(sub) -> None:
    g = sub.add_parser("identify", help="fit parameters to measured responses (least "
                       "squares with exact Jacobians)")
    add_arguments(g)
    g.set_defaults(fn=main)


def _sigma(text, unit):
    """A std from '0.2' (in `unit`) or '0.2 deg' (converted to `unit`)."""
    from .scenario import units
    parts = text.split()
    try:
        v = float(parts[0])
    except (ValueError, IndexError):
        raise ValueError(f"{text!r}: give a number and optionally a unit, e.g. '0.2 deg'") from None
    if len(parts) > 1:
        try:
            v *= units.factor(" ".join(parts[1:]), unit or None)
        except units.UnitError as e:
            raise ValueError(f"{text!r}: {e}") from None
    if not v > 0:
        raise ValueError(f"{text!r}: the noise std must be > 0")
    return v


def _fit_arg(text):
    name, eq, rng = text.partition("=")
    try:
        vals = [float(x) for x in rng.split(":")]
    except ValueError:
        vals = []
    if not eq or len(vals) not in (2, 3) or not vals[0] < vals[1]:
        raise ValueError(f"--fit {text!r}: give NAME=LO:HI[:START] with LO < HI")
    return name.strip(), vals


def main(args) -> int:
    from .batch.identify import (Experiment, IdentifyError, figure, identify, read_csv,
                                 synthesize, write_csv, write_fit_curves)
    from .cli import _path
    from .master import MasterError, load_plan
    from .master.sensitivity import GradientError
    from .atomic import write_bytes as write_atomic
    from .scenario import ScenarioError
    try:
        plans = [load_plan(_path(s)) for s in args.scenarios]
        if args.synthesize:
            if not args.signals or not args.noise:
                raise ValueError("--synthesize needs --signals and --noise")
            from .master.sensitivity import split_names
            labels = split_names(args.signals)
            for k, plan in enumerate(plans):
                units = {r.label: r.unit for r in plan.record}
                sig = {lab: _sigma(args.noise, units.get(lab, "")) for lab in labels
                       if lab in units}
                if not sig:
                    raise ValueError(f"{plan.scenario.name}: none of {labels} is recorded")
                data = synthesize(plan, list(sig), sig, seed=args.seed + k)
                out = Path(args.synthesize) if len(plans) == 1 else \
                    Path(f"{args.synthesize}_{plan.scenario.name}.csv")
                t = next(iter(data.values()))[0]
                write_csv(out, t, {lab: y for lab, (_, y) in data.items()},
                          comment=f"SYNTHETIC data (not measured): {plan.scenario.name} with "
                          f"seeded Gaussian noise, std {args.noise}, seed {args.seed + k}")
                print(f"wrote {out} (synthetic)")
            return 0
        if len(args.data) != len(plans):
            raise ValueError(f"give one --data CSV per scenario ({len(plans)} scenarios, "
                             f"{len(args.data)} files)")
        if not args.fit:
            raise ValueError("name at least one --fit NAME=LO:HI[:START]")
        fits = [_fit_arg(f) for f in args.fit]
        exps = []
        synthetic = False
        for plan, csvf in zip(plans, args.data):
            data = read_csv(csvf)
            synthetic |= "SYNTHETIC" in Path(csvf).read_text()[:400]
            units = {r.label: r.unit for r in plan.record}
            sig = {lab: _sigma(args.sigma, units.get(lab, "")) for lab in data} \
                if args.sigma else {}
            exps.append(Experiment(plan, data, sig, plan.scenario.name))
        params = [(n, v[0], v[1]) for n, v in fits]
        x0 = [v[2] if len(v) == 3 else (v[0] + v[1]) / 2 for _, v in fits]
        r = identify(exps, params, x0=x0, progress=not args.quiet)
    except (ScenarioError, ValueError, IdentifyError, GradientError) as e:
        print(e, file=sys.stderr)
        return 2
    except MasterError as e:
        print(f"a run failed: {e}", file=sys.stderr)
        return 1
    name = args.name or plans[0].scenario.name
    folder = Path(args.out) / "identify" / name
    doc = {"scenarios": [p.scenario.name for p in plans], "data": args.data,
           "synthetic_data": synthetic, **r.as_dict()}
    try:
        write_atomic(folder / "fit.json", (json.dumps(doc, indent=1) + "\n").encode())
        n = sum(len(f) - 1 for f in r.fits)
        write_fit_curves(r, folder, synthetic)
        figure(r, folder / "fit.png", title=name + (" (synthetic data)" if synthetic else ""),
               layout=(2, 2) if n == 4 else None, synthetic=synthetic)
    except OSError as e:
        print(f"{folder}: cannot write ({e.strerror})", file=sys.stderr)
        return 1
    print(f"identified from {r.runs} runs in {r.wall_time_s:.1f} s ({r.message})"
          + (" on SYNTHETIC data" if synthetic else ""))
    w = max(len(n) for n in r.names)
    for n, x, e, (a, b) in zip(r.names, r.x, r.stderr, r.ci95):
        print(f"  {n.ljust(w)}  {x:.6g}  +- {e:.3g} (1 sigma)   95 %: [{a:.6g}, {b:.6g}]")
    print(f"wrote {folder / 'fit.json'}, {folder / 'fit.png'}")
    return 0


def cli(argv=None) -> int:
    """`python -m cosim.identify_cli ...` is `cosim identify ...`."""
    from .cli import main as cosim
    return cosim(["identify", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    from cosim.cli import entry
    entry(["identify", *sys.argv[1:]])
