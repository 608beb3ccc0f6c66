"""ANFIS of the loaded double inverted pendulum with GA-tuned scaling gains (seed 000, 3.3).

Ke, Kec, Ku are searched through the FMUs (plant dip_payload.fmu + the untuned
dip_payload_anfis.fmu, whose gains are tunable parameters) by the island GA of
`cosim.batch.optimise` at the paper's size: 2 subpopulations of 25, 1000 generations,
minimising the paper's objective F = 1000 (sum e_y^2 + sum e_theta^2 + sum e_phi^2), errors
sampled every 10 ms over 5 s at payload R(3), summed over the nominal initial states
(y0, theta0, phi0) = (0.1, 0.1, -0.1) and (0.1, 0.15, -0.15) only. The range-extension
point (0.1, 0.15, -0.19) and the payloads R(1)-R(5) are claims, tested out of sample by
their scenarios, so they are not in the cost. A run that does not balance (angles within
0.01 rad at 5 s) or does not finish costs DIVERGED. The paper found Ke = 1.0228,
Kec = 1.1048, Ku = 1.1066. `Objective` computes the same F with casadi (CVODES), the
independent check of the FMU runs.
"""
from __future__ import annotations

import numpy as np

from controllers import dip_payload_anfis as anfis_decl
from controllers import dip_payload_lqr as lqr_decl
from cosim.control.designs import require
from cosim.control.loop import Loop
from models.dip_payload import model

NAME = "dip_payload_anfis_tuned"
TEST_POINTS = [(0.1, 0.1, -0.1), (0.1, 0.15, -0.15), (0.1, 0.15, -0.19)]   # the paper's
COST_POINTS = TEST_POINTS[:2]   # the GA's cost: the nominal states only (issue 10)
HORIZON, SAMPLE = 5.0, 0.01
DIVERGED = 1.0e6   # cost of one test point the controller does not balance
BOUNDS = [(0.5, 2.0)] * 3   # a factor 2 around the untuned 1 (the paper gives no box; its gains are inside)
UPRIGHT = 1.0e-2   # rad: both angles within this at the end of the horizon = balanced
GA = {"islands": 2, "population": 25, "generations": 1000, "seed": 0, "migrate_every": 5,
      "migrants": 2, "elite": 2, "crossover_rate": 0.8, "mutation_scale": 0.1,
      "stall_generations": None}
PAPER = {"Ke": 1.0228, "Kec": 1.1048, "Ku": 1.1066}


class Objective:
    """F(Ke, Kec, Ku) per test point, by integrating plant + ANFIS law (casadi/CVODES)."""

    def __init__(self, anfis_design: dict, points=TEST_POINTS):
        self.plant = model()
        self.ctrl = anfis_decl.system(anfis_design)
        self.loop = Loop(self.plant, self.ctrl)
        self.t = np.arange(0.0, HORIZON + SAMPLE / 2, SAMPLE)
        self.F = self.loop.integrator(self.t, rtol=1e-7, atol=1e-9)
        self.pp = self.plant.params(m3=lqr_decl.M3_R3)
        names = [q.name for q in self.ctrl.parameters]
        self.idx = [names.index(n) for n in ("Ke", "Kec", "Ku")]
        self.points = points

    def per_point(self, gains) -> list[float]:
        pc = self.ctrl.p0.copy()
        pc[self.idx] = gains
        out = []
        for y0, th0, ph0 in self.points:
            try:
                X, _ = self.loop.simulate(self.t, [y0, th0, ph0, 0, 0, 0], pp=self.pp, pc=pc,
                                          integrator=self.F)
            except RuntimeError:   # CVODES gave up: the pendulum fell
                out.append(DIVERGED)
                continue
            balanced = np.all(np.isfinite(X)) and np.abs(X[-1, 1:3]).max() < 1e-2
            out.append(1000.0 * float(np.sum(X[:, :3] ** 2)) if balanced else DIVERGED)
        return out

    def __call__(self, gains) -> float:
        return float(sum(self.per_point(gains)))


def tuning_scenario(point) -> str:
    """The closed loop of one cost term, as a scenario (plant + untuned ANFIS FMU)."""
    y0, th0, ph0 = point
    return f"""name: dip_anfis_tuning_{y0:g}_{th0:g}_{ph0:g}
description: "GA cost term: untuned ANFIS FMU (gains overridden) from ({y0}, {th0}, {ph0})"
stop_time: {HORIZON}
step: {SAMPLE}
record_step: {SAMPLE}
components:
  plant:
    fmu: fmus/dip_payload.fmu
    interface: model-exchange
    parameters: {{m3: {{value: {lqr_decl.M3_R3}, unit: kg}}}}
    start: {{y: {y0!r}, theta: {th0!r}, phi: {ph0!r}}}
  ctrl: {{fmu: fmus/{anfis_decl.NAME}.fmu, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}}
signals:
  cart_ref: {{constant: 0, unit: m}}
connections:
  - plant.x -> ctrl.x
  - cart_ref -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x]
"""


def problem(points=COST_POINTS, engine=None):
    from cosim.batch.optimise import Problem
    return Problem(
        scenarios=[(f"controllers/{NAME}.py (cost term {i + 1})", tuning_scenario(p))
                   for i, p in enumerate(points)],
        parameters=[(f"ctrl.{k}", lo, hi) for k, (lo, hi) in zip(("Ke", "Kec", "Ku"), BOUNDS)],
        measures={"F": {"metric": "sum_sq", "signals": ["plant.x[1]", "plant.x[2]", "plant.x[3]"],
                        "window": [0.0, HORIZON], "scale": 1000.0},
                  "upright": {"metric": "final_abs", "signals": ["plant.x[2]", "plant.x[3]"],
                              "window": [0.0, HORIZON]}},
        cost="F", fail_if=("upright", UPRIGHT), fail_cost=DIVERGED, engine=engine)


def _build_fmus():
    """The FMUs the cost runs, built as `make fmus` builds them (the plant, and the untuned
    ANFIS from its stored design), so the GA tunes exactly the FMU the scenarios use."""
    from cosim.fmi import build_fmu
    from cosim.workspace import current
    ws = current()
    for name in ("dip_payload", anfis_decl.NAME):
        build_fmu(ws.load_system(name), ws.fmus)


def design(ga_options=None, backend=None) -> dict:
    import os
    import time
    from cosim.batch import cluster
    from cosim.batch.optimise import Evaluator, ga
    from cosim.control.designs import load_design
    base = load_design(anfis_decl.NAME)      # as `make design` just wrote it
    _build_fmus()
    opts = dict(GA, **(ga_options or {}))
    seed = opts.pop("seed")
    prob = problem()
    ctx = cluster.backend(os.environ.get("COSIM_SCHEDULER")) if backend is None else None
    b = backend or ctx.__enter__()
    try:
        t0 = time.perf_counter()
        res, ev = ga(prob, b, seed=seed, initial=[1.0, 1.0, 1.0], **opts)
        wall = time.perf_counter() - t0
        per_point = Evaluator(prob, b)
        rows = per_point.rows([[1.0, 1.0, 1.0], list(res.x),
                               [PAPER["Ke"], PAPER["Kec"], PAPER["Ku"]]])
        untuned, tuned, paper = ([per_point.cost([r]) for r in rs] for rs in rows)
    finally:
        if ctx is not None:
            ctx.__exit__(None, None, None)
    print(f"{NAME}: GA {res.generations} generations x {opts['islands']} x "
          f"{opts['population']}, {res.evaluations} evaluations, {ev.runs} FMU runs in "
          f"{wall:.1f} s on {b.where}; F = {res.fun:.6g}, Ke = {res.x[0]:.4f}, "
          f"Kec = {res.x[1]:.4f}, Ku = {res.x[2]:.4f} (paper {PAPER['Ke']}, {PAPER['Kec']}, "
          f"{PAPER['Ku']})", flush=True)
    out = dict(base)
    out.update({
        "controller": NAME,
        "scaling": {"Ke": float(res.x[0]), "Kec": float(res.x[1]), "Ku": float(res.x[2])},
        "tuning": {
            "objective": "F = 1000*(sum e_y^2 + sum e_theta^2 + sum e_phi^2), errors every "
                         f"{SAMPLE} s over {HORIZON} s, summed over the test points; a point "
                         f"not balanced (|theta|, |phi| >= {UPRIGHT} rad at {HORIZON} s) costs "
                         f"{DIVERGED}",
            "evaluated_by": "FMU co-simulation (fmus/dip_payload.fmu + fmus/dip_payload_anfis.fmu "
                            "with Ke, Kec, Ku overridden), cosim.batch",
            "test_points": COST_POINTS, "payload_m3": lqr_decl.M3_R3,
            "not_in_the_cost": "(0.1, 0.15, -0.19) and R(1)-R(5): claims, tested out of sample",
            "bounds": BOUNDS, "optimiser": {"method": "genetic algorithm, island model",
                                            "seed": seed, **opts},
            "generations_run": res.generations, "evaluations": res.evaluations,
            "best_F_per_generation": [float(f) for f in res.history],
            "F_untuned_per_point": untuned, "F_tuned_per_point": tuned,
            "F_untuned": float(sum(untuned)), "F_tuned": float(res.fun),
            "paper_gains": PAPER, "F_with_paper_gains_per_point": paper,
        },
    })
    out.pop("saw", None)
    out["saw"] = anfis_decl.seen_grid() + seen_cost_runs()
    return out


def seen_cost_runs() -> list[dict]:
    """The GA's cost runs: the untuned ANFIS's FMU with trial gains from COST_POINTS."""
    from cosim.control.designs import seen_run
    return [seen_run(f"GA cost run from ({y0:g}, {th0:g}, {ph0:g})", "dip_payload",
                     [0.0, HORIZON], start={"y": y0, "theta": th0, "phi": ph0},
                     inputs={"r[1]": 0.0}, parameters={"m3": lqr_decl.M3_R3})
            for y0, th0, ph0 in COST_POINTS]


def system(design: dict):
    require(design, "scaling")
    return anfis_decl.system(design, name=NAME)
