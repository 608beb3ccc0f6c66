"""`cosim grad SCENARIO --measure MEASURE --wrt ctrl.Kp[1],plant.m3`: the gradient of one
measure of a scenario run w.r.t. named parameters, from the master's sensitivities.

MEASURE is `metric:signal[,signal...]` (e.g. `itae:plant.x[1],plant.x[3]`) or an inline
mapping in the form of cosim.batch.measures (`{metric: sum_sq, signals: [...], window:
[0, 5], scale: 1000}`); --reference, --window and --scale complete the short form. Prints a
table (parameter, its value and unit, the derivative and its unit, how it was taken) and
writes it as JSON (atomically) to <out>/<scenario>/gradient_<metric>.json or --json FILE.

Exit codes: 0 the gradient was computed; 1 the run failed; 2 bad input (a name that is not
a parameter, a parameter that cannot be differenced, a measure without a gradient such as
settling time, an FMU without derivatives unless --differences), one line, no traceback.

The verbs' CLI calls `add_arguments(parser)` and `main(args)` (or `add_parser(sub)`).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("scenario", help="scenario name (scenarios/<name>.yaml) or path")
    p.add_argument("--measure", required=True, metavar="MEASURE",
                   help="metric:signal[,signal] (sum_sq, ise, iae, itae, final, final_abs, "
                   "max_abs) or an inline mapping {metric: ..., signals: [...], ...}")
    p.add_argument("--wrt", required=True, metavar="NAMES",
                   help="comma-separated parameters or state start values, e.g. "
                   "ctrl.Kp[1],plant.m3")
    p.add_argument("--reference", help="subtracted from each signal: a number (the signal's "
                   "unit) or recorded names, comma-separated, one per signal")
    p.add_argument("--window", help="t0,t1: the measure's time window, s")
    p.add_argument("--scale", type=float, help="factor of the measure (default 1)")
    p.add_argument("--rtol", type=float, help="solver tolerance of the sensitivity run "
                   "(default the scenario's)")
    p.add_argument("--differences", action="store_true",
                   help="where an FMU gives no derivatives, take central differences of "
                   "whole runs (2 runs a parameter) instead of refusing")
    p.add_argument("--sensitivities", action="store_true",
                   help="also write every recorded signal's sensitivities as a CSV, "
                   "<out>/<scenario>/sensitivities.csv (columns d(label)/d(parameter))")
    p.add_argument("--out", default="results", help="results directory")
    p.add_argument("--json", help="write the JSON here instead")


def add_parser(sub) -> None:
    g = sub.add_parser("grad", help="gradient of a scenario measure w.r.t. parameters "
                       "(forward sensitivities)")
    add_arguments(g)
    g.set_defaults(fn=main)


def parse_measure(args) -> tuple[str, dict]:
    """(label, spec) from the flags; ValueError (one line) when they make no measure."""
    import yaml
    from .master.sensitivity import split_names
    text = args.measure.strip()
    if text.startswith("{"):
        try:
            spec = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ValueError(f"--measure: not a mapping ({str(e).splitlines()[0]})") from None
        if not isinstance(spec, dict):
            raise ValueError("--measure: give metric:signals or a mapping {metric, signals}")
    else:
        metric, colon, sigs = text.partition(":")
        if not colon or not sigs:
            raise ValueError(f"--measure {text!r}: give metric:signal[,signal], e.g. "
                             "itae:plant.x[1]")
        spec = {"metric": metric.strip(), "signals": split_names(sigs)}
    if args.reference is not None:
        refs = []
        for r in split_names(args.reference):
            try:
                refs.append(float(r))
            except ValueError:
                refs.append(r)
        spec["reference"] = refs[0] if len(refs) == 1 else refs
    if args.window is not None:
        try:
            a, b = (float(x) for x in args.window.split(","))
        except ValueError:
            raise ValueError(f"--window {args.window!r}: give t0,t1 in s") from None
        spec["window"] = [a, b]
    if args.scale is not None:
        spec["scale"] = args.scale
    return str(spec.get("metric")), spec


def table(G, values: dict, scenario: str) -> str:
    from .master.gradient import _per
    head = (f"d({G.measure})/d(p) of {scenario}: {G.measure} = {G.value:.10g} {G.unit}")
    rows = [("parameter", "value", "unit", f"d {G.measure}/dp", "unit", "how")]
    for k, g in G.grad.items():
        u = G.wrt_units.get(k, "")
        rows.append((k, f"{values.get(k, math.nan):.6g}", u or "1", f"{g:.10g}",
                     _per(G.unit, u), G.how[k]))
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [head] + ["  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip() for r in rows]
    return "\n".join(lines + [f"note: {n}" for n in G.notes])


def main(args) -> int:
    from .cli import _path
    from .master import MasterError, Session, load_plan
    from .master.sensitivity import GradientError, NoDerivatives
    from .atomic import write_bytes as write_atomic
    from .scenario import ScenarioError
    try:
        label, spec = parse_measure(args)
        plan = load_plan(_path(args.scenario))
    except (ScenarioError, ValueError) as e:
        print(e, file=sys.stderr)
        return 2
    name = plan.scenario.name
    try:
        with Session(plan) as s:
            G = s.gradient(spec, args.wrt, rtol=args.rtol, name=label,
                           differences="auto" if args.differences else "never")
            values = dict(G.at)
    except NoDerivatives as e:
        print(f"{e}; or pass --differences for central differences of whole runs",
              file=sys.stderr)
        return 2
    except (GradientError, ValueError) as e:
        print(e, file=sys.stderr)
        return 2
    except MasterError as e:
        print(f"{name}: the run failed: {e}", file=sys.stderr)
        return 1
    print(table(G, values, name))
    out = Path(args.json) if args.json else Path(args.out) / name / f"gradient_{label}.json"
    doc = {"scenario": name, "measure_spec": spec, **G.as_dict(),
           "parameters": {k: {"value": v, "unit": G.wrt_units[k]} for k, v in values.items()}}
    try:
        write_atomic(out, (json.dumps(doc, indent=1, default=_num) + "\n").encode())
    except OSError as e:
        print(f"{out}: cannot write ({e.strerror})", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    if args.sensitivities and G.result is not None:
        from .master.gradient import write_sensitivities
        sp = out.parent / "sensitivities.csv"
        try:
            write_sensitivities(sp, G.result)
        except OSError as e:
            print(f"{sp}: cannot write ({e.strerror})", file=sys.stderr)
            return 1
        print(f"wrote {sp}")
    return 0


def _num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)


def cli(argv=None) -> int:
    """`python -m cosim.grad_cli ...` is `cosim grad ...`."""
    from .cli import main as cosim
    return cosim(["grad", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    from cosim.cli import entry
    entry(["grad", *sys.argv[1:]])
