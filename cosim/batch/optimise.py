"""Optimisation on the sweep runner: a cost written from scenario measures, minimised by the
island GA (seed 000) or by scipy's differential evolution (seed 001), every candidate run as
FMU co-simulations on the same backends as a sweep (serial, LocalCluster, a scheduler).

    problem = Problem(
        scenarios=[("ic1", text1), ("ic2", text2)],           # scenario files' text (or paths)
        parameters=[("ctrl.Ke", 0.5, 2.0), ("ctrl.Kec", 0.5, 2.0), ("ctrl.Ku", 0.5, 2.0)],
        measures={"F": {"metric": "sum_sq", "signals": [...], "window": [0, 5], "scale": 1000},
                  "upright": {"metric": "final_abs", "signals": [...], "window": [0, 5]}},
        cost="F", fail_if=("upright", 0.01), fail_cost=1e6)
    with cluster.backend() as b:
        res = ga(problem, b, islands=2, population=25, generations=1000, seed=0)

Gradient methods (`gradient_search`: scipy's L-BFGS-B or SLSQP within the bounds, multi-start
from a seeded Latin hypercube of the box) take each cost's exact gradient from the master's
sensitivities (Session.gradient), one sensitivity run per scenario and iterate, in-process.

The cost of a candidate is the sum over scenarios of the `cost` measure (or measures); a scenario run
that did not finish ok (diverged, failed, FMU error) or whose `fail_if` measure reaches the
threshold costs `fail_cost` instead. Same seed, same result, on any number of workers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import axes as ax
from . import measures as ms
from .jobs import target_from_text


@dataclass
class Problem:
    scenarios: list                  # [(name or path, text or None), ...] or [path, ...]
    parameters: list                 # [(target, lo, hi), ...] in the FMU's units
    measures: dict
    cost: str | list                 # a measure, or several summed
    fail_if: tuple | None = None     # (measure, threshold): at or above it the run failed
    fail_cost: float = 1.0e6
    engine: str | None = None

    def __post_init__(self):
        for name, spec in list(self.measures.items()):
            self.measures[name] = ms.check(name, spec)
        for c in self.cost_terms:
            if c not in self.measures:
                raise ms.MeasureError(f"cost {c!r} is not one of the measures "
                                      f"({', '.join(self.measures)})")
        if self.fail_if and self.fail_if[0] not in self.measures:
            raise ms.MeasureError(f"fail_if {self.fail_if[0]!r} is not one of the measures")
        for t, lo, hi in self.parameters:
            ax.parse_values(t, [lo, hi])       # the target's form
            if not lo < hi:
                raise ValueError(f"{t}: bounds ({lo}, {hi}) must have lo < hi")

    @property
    def cost_terms(self) -> list:
        return [self.cost] if isinstance(self.cost, str) else list(self.cost)

    @property
    def bounds(self):
        return [(float(lo), float(hi)) for _, lo, hi in self.parameters]


@dataclass
class Evaluator:
    """cost(X) for many candidates at once, each candidate one run per scenario."""
    problem: Problem
    backend: object
    evaluations: int = 0
    runs: int = 0
    failures: dict = field(default_factory=dict)     # status -> count
    bar: object = None          # a tqdm bar advanced once per batch (a GA generation)

    def __post_init__(self):
        p = self.problem
        axes = [(ax.parse_values(t, [lo, hi]), 0) for t, lo, hi in p.parameters]
        self.targets = []
        for item in p.scenarios:
            name, text = (item, None) if isinstance(item, (str, Path)) else item
            if text is None:
                text = Path(name).read_text()
            self.targets.append(target_from_text(str(name), text, axes,
                                                 measures=tuple(p.measures.items()),
                                                 engine=p.engine))
        self.blobs = {}
        for t in self.targets:
            self.blobs.update(t.blobs)

    def rows(self, X) -> list[list[dict]]:
        """The table rows of each candidate (one per scenario)."""
        X = np.atleast_2d(np.asarray(X, float))
        cols = [t for t, _, _ in self.problem.parameters]
        jobs = []
        n = len(self.targets)
        for i, x in enumerate(X):
            for s, tg in enumerate(self.targets):
                jobs.append(tg.job(i * n + s, i, x, zip(cols, x), cached=False, summary=False))
        got = self.backend.map(jobs, self.blobs)
        self.evaluations += len(X)
        self.runs += len(jobs)
        if self.bar is not None:
            self.bar.update(1)
        return [got[i * n:(i + 1) * n] for i in range(len(X))]

    def __call__(self, X) -> np.ndarray:
        return np.array([self.cost(rs) for rs in self.rows(X)], float)

    def cost(self, rows) -> float:
        p = self.problem
        total = 0.0
        for r in rows:
            bad = r.get("status") != "ok"
            v = sum((r.get(c, math.nan) for c in p.cost_terms), 0.0)
            if p.fail_if and not bad:
                f = r.get(p.fail_if[0], math.nan)
                bad = not (isinstance(f, float) and f < p.fail_if[1])
            if bad or not (isinstance(v, float) and math.isfinite(v)):
                self.failures[r.get("status")] = self.failures.get(r.get("status"), 0) + 1
                total += p.fail_cost
            else:
                total += v
        return total


def ga(problem: Problem, backend, seed: int = 0, initial=None, progress: bool = True,
       **options):
    """Seed 000's island GA (cosim.control.evolution) with every generation's candidates
    of all islands evaluated in one batch."""
    from ..control.evolution import genetic_search
    ev = Evaluator(problem, backend)
    ev.bar = _bar(options.get("generations", 100) + 1, "gen", progress)
    try:
        res = genetic_search(None, problem.bounds, seed=seed, initial=initial, batch_cost=ev,
                             **options)
    finally:
        ev.bar.close()
    res.runs = ev.runs
    return res, ev


def _bar(total, unit, progress):
    """A progress bar with an estimate of the time left, shown only to a person watching a
    terminal (not under -q, in a pipe or in CI); tqdm with disable=True costs nothing."""
    import sys

    from tqdm import tqdm
    from .sweep import show_progress
    return tqdm(total=total, unit=unit, file=sys.stderr, disable=not show_progress(progress),
                dynamic_ncols=True, smoothing=0.1)


def de(problem: Problem, backend, seed: int = 0, progress: bool = True, **options):
    """scipy's differential evolution, its population evaluated by the batch runner
    (`workers` is a map over the candidates; `updating='deferred'` as scipy requires)."""
    from scipy.optimize import differential_evolution
    ev = Evaluator(problem, backend)

    def one(x):           # scipy calls it only for the final polish, if asked
        return float(ev([x])[0])

    def batch_map(func, candidates):
        return list(ev(list(candidates)))

    opts = {"polish": False, "tol": 1e-8, "maxiter": 100, "popsize": 15}
    opts.update(options)
    ev.bar = _bar(opts["maxiter"] + 1, "gen", progress)
    try:
        res = differential_evolution(one, problem.bounds, workers=batch_map,
                                     updating="deferred", rng=seed, **opts)
    finally:
        ev.bar.close()
    res.runs = ev.runs
    return res, ev


@dataclass
class GradientResult:
    x: np.ndarray                    # the best point, in the parameters' units
    fun: float
    runs: int                        # sensitivity runs (one per scenario and evaluation)
    wall_time_s: float
    starts: list                     # per start: {x0, x, fun, nit, nfev, message}
    history: list                    # every evaluation: {start, x, fun, grad_norm}
    method: str


def gradient_search(problem: Problem, starts: int = 4, method: str = "L-BFGS-B",
                    seed: int = 0, maxiter: int = 60, initial=None, progress: bool = True,
                    rtol=None, history_path=None, max_runs=None) -> GradientResult:
    """Multi-start gradient descent within the bounds: `starts` points of a seeded Latin
    hypercube of the box (plus `initial`, if given), each minimised by scipy's L-BFGS-B or
    SLSQP over the box scaled to [0, 1]^n, with the cost's gradient from the sensitivities.
    A run that fails or trips `fail_if` costs `fail_cost` with a zero gradient (the line
    search backs off). `max_runs`: all starts together use at most this many runs, each
    start an equal share of what the ones before it left (a start stopped by it keeps its
    best point so far). Deterministic for a seed; one progress line per start on stderr."""
    import sys
    import time as _t

    from scipy.optimize import minimize
    from scipy.stats import qmc

    from ..master import Session, load_plan
    from ..master.sensitivity import GradientError
    if method not in ("L-BFGS-B", "SLSQP"):
        raise ValueError(f"method {method!r}: give L-BFGS-B or SLSQP")
    t0 = _t.perf_counter()
    names = [t for t, _, _ in problem.parameters]
    lo = np.array([b[0] for b in problem.bounds])
    hi = np.array([b[1] for b in problem.bounds])
    plans = []
    for item in problem.scenarios:
        name, text = (item, None) if isinstance(item, (str, Path)) else item
        plans.append(load_plan(Path(name)) if text is None else _plan_from_text(name, text))
    sessions = [Session(p) for p in plans]
    terms = [(c, problem.measures[c]) for c in problem.cost_terms]
    fail = problem.measures.get(problem.fail_if[0]) if problem.fail_if else None
    runs = 0
    history: list = []

    limit = [math.inf]          # the current start's last allowed run (max_runs)

    def cost_grad(x, start):
        nonlocal runs
        if runs + len(sessions) * (2 if fail is not None else 1) > limit[0]:
            raise _OutOfRuns
        ov = dict(zip(names, (float(v) for v in x)))
        f, g = 0.0, np.zeros(len(x))
        for s in sessions:
            try:
                got = s.gradients(dict(terms), names, overrides=ov, rtol=rtol)
                runs += 1
                for c, _ in terms:
                    G = got[c]
                    if not math.isfinite(G.value):
                        raise GradientError("not finite")
                    f += G.value
                    g += np.array([G.grad[n] for n in names])
                if fail is not None:
                    from ..master.gradient import value_of
                    v = value_of(fail, s.run(ov))
                    runs += 1
                    if not v < problem.fail_if[1]:
                        raise GradientError("fail_if")
            except GradientError:
                return problem.fail_cost, np.zeros(len(x))
        history.append({"start": start, "x": [float(v) for v in x], "fun": f,
                        "grad_norm": float(np.linalg.norm(g)), "runs": runs})
        return f, g

    x0s = qmc.LatinHypercube(d=len(names), rng=seed).random(starts)
    if initial is not None:
        x0s = np.vstack([(np.asarray(initial, float) - lo) / (hi - lo), x0s])
    out = []
    try:
        for i, z0 in enumerate(x0s):
            def fz(z, i=i):
                f, g = cost_grad(lo + z * (hi - lo), i)
                return f, g * (hi - lo)           # chain rule of the scaling
            if max_runs is not None:
                limit[0] = runs + (max_runs - runs) // (len(x0s) - i)
            n0 = len(history)
            try:
                r = minimize(fz, z0, jac=True, method=method,
                             bounds=[(0.0, 1.0)] * len(names),
                             options={"maxiter": maxiter, **(
                                 {"ftol": 1e-10} if method == "SLSQP" else {})})
                x = lo + np.clip(r.x, 0, 1) * (hi - lo)
                got = {"fun": float(r.fun), "nit": int(r.nit), "nfev": int(r.nfev),
                       "message": str(r.message)}
            except _OutOfRuns:
                mine = history[n0:]
                if not mine:
                    break                   # the budget is spent: no further start
                b = min(mine, key=lambda h: h["fun"])
                x = np.array(b["x"])
                got = {"fun": float(b["fun"]), "nit": None, "nfev": len(mine),
                       "message": f"stopped by the budget of {max_runs} runs"}
            out.append({"x0": (lo + z0 * (hi - lo)).tolist(), "x": x.tolist(), **got})
            if progress:
                print(f"  {method} start {i + 1}/{len(x0s)}: cost {got['fun']:.6g} after "
                      f"{got['nfev']} evaluations ({runs} runs, {_t.perf_counter() - t0:.1f} s)",
                      file=sys.stderr, flush=True)
    finally:
        for s in sessions:
            s.close()
    if not out:
        raise ValueError(f"max_runs {max_runs}: too few for one evaluation "
                         f"({len(sessions)} run(s) each)")
    best = min(out, key=lambda o: o["fun"])
    res = GradientResult(np.array(best["x"]), best["fun"], runs, _t.perf_counter() - t0,
                         out, history, method)
    if history_path is not None:
        import json

        from ..atomic import write_bytes as write_atomic
        write_atomic(Path(history_path), (json.dumps(
            {"method": method, "seed": seed, "parameters": names, "best": best,
             "runs": runs, "wall_time_s": res.wall_time_s, "starts": out,
             "history": history}, indent=1) + "\n").encode())
    return res


class _OutOfRuns(Exception):
    """gradient_search's run budget (max_runs) is spent for this start."""


def _plan_from_text(file, text):
    """A scenario's plan from its text, as the sweep runner reads it (`file` names it in
    messages; relative FMU paths from the working directory or the folder `file` is in)."""
    from ..master.limits import check_size
    from ..master.plan import resolve
    from ..scenario.schema import parse_doc
    from .overrides import read
    plan = resolve(parse_doc(read(text, str(file)), str(file), Path(str(file)).parent))
    check_size(plan)
    return plan
