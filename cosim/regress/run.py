"""Run scenarios against their references (`make regress`) or rewrite them (`make bless`)."""
from __future__ import annotations

import hashlib
import sys
import time as _time
from pathlib import Path

import numpy as np

from .compare import Deviation, compare, format_table, load_tolerances
from .reference import Reference, BadReference, compact, provenance, read, write



def __getattr__(name):
    """SCENARIOS, REFERENCES, TOLERANCES: the current workspace's (cosim/workspace.py)."""
    from ..workspace import current
    ws = current()
    paths = {"SCENARIOS": ws.scenarios, "REFERENCES": ws.references,
             "TOLERANCES": ws.references / "tolerances.yaml", "ROOT": ws.root}
    if name in paths:
        return paths[name]
    raise AttributeError(name)


def _path(name: str) -> Path:
    """A path of __getattr__'s, or the module attribute set in its place (tests set them)."""
    return globals()[name] if name in globals() else __getattr__(name)


def scenario_names(names=None) -> list[str]:
    SCENARIOS = _path("SCENARIOS")
    available = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    if not names:
        return available
    unknown = [n for n in names if n not in available]
    if unknown:
        from cosim.scenario import ScenarioError     # bad input: exit 2, one line
        from cosim.scenario.errors import did_you_mean
        n = unknown[0]
        raise ScenarioError(SCENARIOS / f"{n}.yaml", 0, "no such scenario file"
                            + did_you_mean(n, available))
    return list(names)


def fingerprint(time: np.ndarray, signals: dict[str, np.ndarray]) -> str:
    """SHA-256 of the full-resolution results: equal hashes mean bit-identical runs."""
    h = hashlib.sha256(np.ascontiguousarray(time, dtype=float).tobytes())
    for k in sorted(signals):
        h.update(k.encode())
        h.update(np.ascontiguousarray(signals[k], dtype=float).tobytes())
    return h.hexdigest()


def as_reference(name: str, result) -> Reference:
    """The compact, comparable form of a master Result."""
    t, sig = compact(np.asarray(result.time), {k: np.asarray(v, dtype=float)
                                               for k, v in result.signals.items()})
    metrics = dict(result.metrics) if isinstance(result.metrics, dict) else {
        str(i): m for i, m in enumerate(result.metrics or [])}
    # How a run ended is part of its outcome (a diverging loop's failure time moves with it).
    metrics["run"] = {"diverged_at": result.diverged_at, "failure": result.failure,
                      "events": len(result.events)}
    # Verdicts keyed by position and text, so a reworded or reordered expectation shows.
    verdicts = {f"{i}:{v.get('expect', '')}": bool(v.get("holds"))
                for i, v in enumerate(result.verdicts or [])}
    header = provenance(getattr(result, "stats", {}).get("solver"))
    header["results_sha256"] = fingerprint(result.time, result.signals)
    return Reference(name, t, sig, metrics, verdicts, header)


def run_one(name: str):
    from cosim.runner import run_scenario
    return as_reference(name, run_scenario(_path("SCENARIOS") / f"{name}.yaml",
                                           progress=False))


def _run_or_report(name, out):
    """run_one, or None after one line saying why the run failed."""
    from cosim.master import MasterError
    try:
        return run_one(name)
    except MasterError as e:
        print(f"{name:<32} FAIL  the run failed: {e}", file=out)
        return None


def check(names=None, out=None) -> int:
    out = sys.stdout if out is None else out
    REFERENCES, ROOT = _path("REFERENCES"), _path("ROOT")
    tols = load_tolerances(_path("TOLERANCES"))
    devs: list[Deviation] = []
    failed, t0 = [], _time.perf_counter()
    for name in scenario_names(names):
        ref_path = REFERENCES / f"{name}.csv"
        if not ref_path.exists():
            print(f"{name}: no reference {_shown(ref_path, ROOT)} (make bless NAME={name})",
                  file=out)
            failed.append(name)
            continue
        t1 = _time.perf_counter()
        new = _run_or_report(name, out)
        if new is None:
            failed.append(name)
            continue
        ref = read(ref_path)
        d = compare(ref, new, tols)
        devs += d
        bad = [x for x in d if x.failed]
        same = ref.header.get("results_sha256") == new.header["results_sha256"]
        status = "FAIL" if bad else "ok"
        print(f"{name:<32} {status:<5} {_time.perf_counter() - t1:6.2f} s"
              f"{'  bit-identical' if same else '  (not bit-identical to the blessed run)'}",
              file=out)
        if bad:
            failed.append(name)
    print("\nLargest deviations (x tol = error / allowed; above 1 fails):", file=out)
    print(format_table(devs), file=out)
    print(f"\n{len(failed)} of {len(scenario_names(names))} scenarios differ from their "
          f"references{': ' + ', '.join(failed) if failed else ''} "
          f"({_time.perf_counter() - t0:.1f} s)", file=out)
    return 1 if failed else 0


def bless(names=None, out=None, force=False) -> int:
    """Rewrite references; print what changed and every verdict that flipped. A run that
    failed, diverged or ended early is refused (exit 1) unless `force` (make bless FORCE=1):
    such a reference would bless the failure itself."""
    from cosim.master import MasterError
    out = sys.stdout if out is None else out
    REFERENCES = _path("REFERENCES")
    tols = load_tolerances(_path("TOLERANCES"))
    refused = []
    for name in scenario_names(names):
        path = REFERENCES / f"{name}.csv"
        try:
            new = run_one(name)
        except MasterError as e:
            print(f"{name:<32} REFUSED: the run failed ({e}); reference unchanged", file=out)
            refused.append(name)
            continue
        old = read(path) if path.exists() else None
        ended = new.metrics.get("run", {})
        bad_end = ended.get("diverged_at") is not None or ended.get("failure")
        # an ending the scenario declares (`ending: diverges`) and that happened is its result
        declared = any(k.split(":", 1)[-1].startswith("run ") and ok and "before" in k
                       for k, ok in new.verdicts.items())
        if bad_end and not declared and not force:
            why = (f"diverged at t = {ended['diverged_at']:g} s" if ended.get("diverged_at")
                   is not None else ended["failure"])
            print(f"{name:<32} REFUSED: the run {why}; reference unchanged "
                  "(make bless FORCE=1 if this ending is what the scenario shows)", file=out)
            refused.append(name)
            continue
        what = describe_change(compare(old, new, tols)) if old else "new reference"
        write(path, new)
        print(f"{name:<32} {what}", file=out)
        for key in sorted(set(old.verdicts if old else {}) | set(new.verdicts)):
            a = old.verdicts.get(key) if old else None
            b = new.verdicts.get(key)
            if old and a != b:
                print(f"  verdict flipped: {key.split(':', 1)[-1]}: {_word(a)} -> {_word(b)}",
                      file=out)
    if refused:
        print(f"\n{len(refused)} refused: {', '.join(refused)}", file=out)
    return 1 if refused else 0


def _word(v) -> str:
    return {True: "holds", False: "FAILS", None: "(absent)"}[v]


def describe_change(devs: list[Deviation]) -> str:
    """One line for a reviewer: how many signals/metrics moved, the worst, flipped verdicts."""
    bad = [d for d in devs if d.failed]
    if not bad:
        return "unchanged within tolerance"
    sig = sorted((d for d in bad if ":" not in d.item and d.item != "structure"),
                 key=lambda d: -d.excess)
    parts = []
    if any(d.item == "structure" for d in bad):
        parts.append(next(d.message for d in bad if d.item == "structure"))
    if sig:
        w = sig[0]
        worst = f"{w.item} by {w.error:.3g} at t = {w.time:.2f} s" if w.time is not None \
            else f"{w.item}: {w.message}"
        parts.append(f"{len(sig)} signal(s) changed, worst {worst}")
    n_metrics = sum(d.item.startswith("metric:") for d in bad)
    if n_metrics:
        parts.append(f"{n_metrics} metric(s) changed")
    parts += [f"{d.item[len('verdict:'):]}: {d.message}" for d in bad
              if d.item.startswith("verdict:")]
    return "; ".join(parts)


def add_arguments(ap, bless_flags: bool = False) -> None:
    ap.add_argument("names", nargs="*", help="scenario names (default: every scenario)")
    if bless_flags:
        ap.add_argument("--force", action="store_true",
                        help="bless a run that failed or diverged too")
    ap.set_defaults(kept="the reference being written, if any, is unchanged")


def _names(args) -> list[str]:
    from cosim.scenario.names import bad_name_error, name_problem
    # make passes NAME as one quoted argument: several names in it are split here, on spaces
    names = [n for a in args.names for n in a.split()]
    for n in names:
        if name_problem(n):
            raise bad_name_error(n, name_problem(n))
    return names


def run_check(args) -> int:
    """`cosim regress [NAME ...]`."""
    try:
        return check(_names(args))
    except BadReference as e:
        print(e, file=sys.stderr)
        return 2


def run_bless(args) -> int:
    """`cosim bless [--force] [NAME ...]`."""
    try:
        return bless(_names(args), force=args.force)
    except BadReference as e:
        print(e, file=sys.stderr)
        return 2


def main(argv=None) -> int:
    """`python -m cosim.regress check|bless [--force] [-- NAME ...]`: `cosim regress|bless`."""
    from cosim.cli import main as cli
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("check", "bless"):
        print("usage: python -m cosim.regress check|bless [scenario ...]", file=sys.stderr)
        return 2
    return cli(["regress" if argv[0] == "check" else "bless", *argv[1:]])


def _shown(p: Path, root: Path) -> str:
    try:
        return str(p.relative_to(root))
    except ValueError:
        return str(p)
