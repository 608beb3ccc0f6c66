"""Seed 001's PID gains: L-BFGS-B with exact gradients against the DE, same cost, same runs.

A `fit:` result of ours (a design tuned to a cost), never a reproduced claim. Both optimisers
tune the 9 gains (Kp, Ki, Kd per joint) of trlm_pid in the co-simulation of trlm_pid_step
(trlm + trlm_pid, model exchange, CVODE rtol 1e-7) on the design's cost
(controllers/trlm_pid.py): J = sum_i int_0^5 t |th_i - r_i| dt + 1e-4 int_0^5 |tau|^2 dt
(trapezoid on the scenario's 10 ms record grid), within the design's box
(Kp 1..400, Ki 0..1500, Kd 0.5..60):

- DE: cosim.batch.optimise.de with the design's options (seed 0, popsize 5, maxiter 18,
  Latin hypercube init, no polish): one whole run per candidate (kernel engine).
- L-BFGS-B: cosim.batch.optimise.gradient_search, 4 starts of a seeded Latin hypercube of
  the same box, each gradient one sensitivity run (9 columns); then the same 4 starts with
  a budget fixed before the search, 10 % of the DE's runs for all of them (issue 27's goal:
  the DE's cost or lower with at most 10 % of its simulations).

Seed 000 (`--seed000`): the tuned ANFIS's Ke, Kec, Ku by L-BFGS-B on the GA's own problem
(controllers/dip_payload_anfis_tuned.problem(): F over the two nominal initial states,
a run that does not balance costs 1e6), from the GA's box, against the GA's stored result
(controllers/designs/dip_payload_anfis_tuned.yaml: its F and evaluations; each evaluation
is two runs).

Run: `python bench/gradient_tuning.py [--starts N] [--seed000]`; writes
results/fits/seed001_gradient_tuning.json (seed000_...) with both optimisers' results and
L-BFGS-B's history.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.batch import cluster, optimise  # noqa: E402
from cosim.atomic import write_bytes as write_atomic  # noqa: E402

NAMES = [f"ctrl.{k}[{i}]" for i in (1, 2, 3) for k in ("Kp", "Ki", "Kd")]
BOX = [(1.0, 400.0), (0.0, 1500.0), (0.5, 60.0)] * 3
MEASURES = {
    "itae": {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
             "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"], "window": [0, 5]},
    "torque": {"metric": "ise", "signals": ["ctrl.u[1]", "ctrl.u[2]", "ctrl.u[3]"],
               "window": [0, 5], "scale": 1.0e-4},
}
DE = {"popsize": 5, "maxiter": 18, "tol": 1e-8, "mutation": (0.5, 1.0),
      "recombination": 0.7, "polish": False, "init": "latinhypercube"}


def reached(g, target, whose) -> list:
    """A row for the first L-BFGS-B evaluation at or below `target` (its cost and the runs
    used until then, counted as the DE's and GA's are: every run), if any."""
    first = next((h for h in g.history if h["fun"] <= target), None)
    return [] if first is None else [
        (f"L-BFGS-B, until it first reaches {whose} cost", first["fun"], first["runs"], None)]


def table(paper, what, rows, note) -> dict:
    """The report's form of a comparison (cosim/report/tuning.py reads it): one row per
    optimiser, its final cost, the runs it used and its wall time (None: not measured here)."""
    return {"paper": paper, "what": what, "note": note,
            "rows": [{"optimiser": o, "cost": float(c), "runs": int(r),
                      "wall_time_s": None if w is None else float(w)} for o, c, r, w in rows]}


def problem():
    sc = ROOT / "scenarios/trlm_pid_step.yaml"
    return optimise.Problem(scenarios=[(str(sc), sc.read_text())],
                            parameters=[(n, lo, hi) for n, (lo, hi) in zip(NAMES, BOX)],
                            measures=json.loads(json.dumps(MEASURES)),
                            cost=["itae", "torque"], fail_cost=1e6)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--seed000", action="store_true")
    a = ap.parse_args()
    if a.seed000:
        return seed000(a)
    out = {}
    t0 = time.perf_counter()
    res, ev = optimise.de(problem(), cluster.Serial(), seed=0, progress=False, **DE)
    out["de"] = {"cost": float(res.fun), "x": res.x.tolist(), "runs": ev.runs,
                 "wall_time_s": time.perf_counter() - t0}
    print(f"DE: cost {res.fun:.6g} with {ev.runs} runs in {out['de']['wall_time_s']:.1f} s",
          flush=True)
    hist = ROOT / "results/fits/seed001_lbfgsb_history.json"
    g = optimise.gradient_search(problem(), starts=a.starts, method="L-BFGS-B", seed=0,
                                 maxiter=a.maxiter, history_path=hist)
    # the best point's cost on a whole (kernel) run, as the DE measured its candidates
    check = optimise.Evaluator(problem(), cluster.Serial())
    whole = float(check([g.x])[0])
    out["lbfgsb"] = {"cost": g.fun, "cost_whole_run": whole, "x": g.x.tolist(),
                     "runs": g.runs, "wall_time_s": g.wall_time_s, "starts": g.starts,
                     "first_start_runs": g.starts[0]["nfev"], "first_start_cost": g.starts[0]["fun"]}
    print(f"L-BFGS-B ({a.starts} starts): cost {g.fun:.6g} with {g.runs} sensitivity runs "
          f"in {g.wall_time_s:.1f} s", flush=True)
    # issue 27's goal as a budget fixed before the search: the same starts, all of them
    # within 10 % of the DE's runs
    budget = out["de"]["runs"] // 10
    gb = optimise.gradient_search(problem(), starts=a.starts, method="L-BFGS-B", seed=0,
                                  maxiter=a.maxiter, max_runs=budget, progress=False)
    whole_b = float(check([gb.x])[0])
    out["lbfgsb_budget"] = {"budget_runs": budget, "cost": gb.fun, "cost_whole_run": whole_b,
                            "x": gb.x.tolist(), "runs": gb.runs,
                            "wall_time_s": gb.wall_time_s, "starts": gb.starts,
                            "reaches_de": whole_b <= out["de"]["cost"]}
    print(f"L-BFGS-B ({a.starts} starts within {budget} runs): cost {whole_b:.6g} with "
          f"{gb.runs} runs in {gb.wall_time_s:.1f} s: "
          f"{'reaches' if whole_b <= out['de']['cost'] else 'does not reach'} the DE's cost",
          flush=True)
    out["note"] = ("fit: gains tuned to a cost on the paper's step; not a reproduced claim. "
                   "Runs: DE whole runs (kernel); L-BFGS-B sensitivity runs (9 columns, "
                   "the compiled kernel)")
    out.update(table("seed 001", "the 9 PID gains of trlm_pid on trlm_pid_step, the design's "
                     "cost J (ITAE of the 3 joints + 1e-4 ISE of the torques, 0-5 s), the DE's box",
                     [("differential evolution (the paper's optimiser; the design's options)",
                       out["de"]["cost"], out["de"]["runs"], out["de"]["wall_time_s"]),
                      (f"L-BFGS-B, exact gradients, {a.starts} starts", whole, g.runs,
                       g.wall_time_s),
                      (f"L-BFGS-B, the same {a.starts} starts within 10 % of the DE's runs "
                       f"({budget})", whole_b, gb.runs, gb.wall_time_s),
                      *reached(g, out["de"]["cost"], "the DE's")], out["note"]))
    write_atomic(ROOT / "results/fits/seed001_gradient_tuning.json",
                 (json.dumps(out, indent=1) + "\n").encode())


def seed000(a):
    import yaml
    from controllers import dip_payload_anfis_tuned as tuned
    d = yaml.safe_load((ROOT / "controllers/designs/dip_payload_anfis_tuned.yaml").read_text())
    tu = d["tuning"]
    ga = {"F": tu["F_tuned"], "evaluations": tu["evaluations"],
          "runs": 2 * tu["evaluations"], "gains": [d["scaling"][k] for k in ("Ke", "Kec", "Ku")]}
    print(f"GA (stored design): F {ga['F']:.6g} with {ga['runs']} runs", flush=True)
    hist = ROOT / "results/fits/seed000_lbfgsb_history.json"
    import os
    os.chdir(ROOT)           # the problem's scenarios name fmus/ relative to the workspace
    g = optimise.gradient_search(tuned.problem(), starts=a.starts, method="L-BFGS-B", seed=0,
                                 maxiter=a.maxiter, history_path=hist)
    whole = float(optimise.Evaluator(tuned.problem(), cluster.Serial())([g.x])[0])
    print(f"L-BFGS-B ({a.starts} starts): F {g.fun:.6g} (whole run {whole:.6g}) at "
          f"{g.x.tolist()} with {g.runs} runs in {g.wall_time_s:.1f} s", flush=True)
    note = "fit: gains tuned to the GA's cost; not a reproduced claim"
    write_atomic(ROOT / "results/fits/seed000_gradient_tuning.json", (json.dumps(
        {"ga": ga, "lbfgsb": {"F": g.fun, "F_whole_run": whole, "x": g.x.tolist(), "runs": g.runs,
                              "wall_time_s": g.wall_time_s, "starts": g.starts},
         "note": note,
         **table("seed 000", "the tuned ANFIS's scaling gains Ke, Kec, Ku on the GA's own cost F "
                 "(both nominal initial states), the GA's box",
                 [("genetic algorithm (the paper's optimiser; our stored design)", ga["F"],
                   ga["runs"], None),
                  (f"L-BFGS-B, exact gradients, {a.starts} starts", whole, g.runs,
                   g.wall_time_s), *reached(g, ga["F"], "the GA's")], note)}, indent=1)
        + "\n").encode())


if __name__ == "__main__":
    main()
