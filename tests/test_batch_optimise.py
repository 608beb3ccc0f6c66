"""GA and DE on the sweep runner find a gain through the FMUs, the same on any backend.

The lag x' = (-x + 2u)/0.5 under u = -K x from x0 = 1 has J(K) = int x^2 + u^2 dt
= (1 + K^2) tau / (2 (1 + 2K)) (for a long run), minimal at K = (sqrt(5) - 1)/2.
"""
from __future__ import annotations

import math
import shutil

import pytest

from cosim.batch import cluster, optimise
from tests.master_models import build

SCENARIO = """name: lag_lq
stop_time: 4.0
step: 0.01
components:
  plant: {fmu: FMUDIR/lag.fmu, interface: model-exchange}
  ctrl: {fmu: FMUDIR/gain.fmu, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}
signals:
  r: {constant: 0, unit: rad}
connections:
  - plant.x -> ctrl.x
  - r -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u]
"""
K_OPT = (math.sqrt(5.0) - 1.0) / 2.0


def _problem(tmp_path, **kw):
    d = tmp_path / "fmus"
    d.mkdir(exist_ok=True)
    for n in ("lag", "gain"):
        shutil.copy(build(n), d / f"{n}.fmu")
    text = SCENARIO.replace("FMUDIR", str(d))
    return optimise.Problem(
        scenarios=[(str(tmp_path / "lag_lq.yaml"), text)],
        parameters=[("ctrl.K[1,1]", -0.4, 3.0)],
        measures={"J": {"metric": "ise", "signals": ["plant.x[1]", "ctrl.u[1]"]},
                  "end": {"metric": "final_abs", "signals": ["plant.x[1]"]}},
        cost="J", fail_if=("end", 0.5), **kw)


def _j(K):
    return (1 + K * K) * 0.5 / (2 * (1 + 2 * K))


def test_ga_finds_the_analytic_optimum_the_same_serially_and_on_a_cluster(tmp_path):
    p = _problem(tmp_path)
    opts = dict(islands=2, population=8, generations=12, migrate_every=3, stall_generations=None)
    res, ev = optimise.ga(p, cluster.Serial(), seed=4, **opts)
    assert res.x[0] == pytest.approx(K_OPT, abs=0.02)
    assert res.fun == pytest.approx(_j(K_OPT), rel=2e-3)
    assert ev.runs == 16 + 12 * 2 * 6
    with cluster.backend(workers=2) as b:
        res2, _ = optimise.ga(p, b, seed=4, **opts)
    assert list(res2.x) == list(res.x) and res2.history == res.history


def test_de_uses_the_batch_runner_and_is_deterministic(tmp_path):
    p = _problem(tmp_path)
    a, ev = optimise.de(p, cluster.Serial(), seed=2, maxiter=15, popsize=6)
    b, _ = optimise.de(p, cluster.Serial(), seed=2, maxiter=15, popsize=6)
    assert a.x[0] == pytest.approx(K_OPT, abs=0.01)
    assert a.fun == pytest.approx(_j(K_OPT), rel=2e-3)
    assert list(a.x) == list(b.x) and a.fun == b.fun
    assert ev.runs == a.nfev


def test_a_failing_candidate_costs_the_penalty(tmp_path):
    p = _problem(tmp_path, fail_cost=1.0e6)
    ev = optimise.Evaluator(p, cluster.Serial())
    # K = -0.9: pole at +1.6/s, x grows past the 0.5 bound; K = 1: fine
    c = ev([[-0.9], [1.0]])
    assert c[0] == 1.0e6
    assert c[1] == pytest.approx(_j(1.0), rel=2e-3)


@pytest.mark.parametrize("method", ["L-BFGS-B", "SLSQP"])
def test_gradient_search_finds_the_analytic_optimum_in_few_runs(tmp_path, method):
    """The exact gradient of J (sensitivities) takes L-BFGS-B / SLSQP to K_OPT from two
    starts within the bounds, in a few dozen runs (the GA above needs 160); the history
    beside the result lists every evaluation."""
    p = _problem(tmp_path)
    (tmp_path / "lag_lq.yaml").write_text(p.scenarios[0][1])
    hist = tmp_path / "history.json"
    res = optimise.gradient_search(p, starts=2, method=method, seed=1, progress=False,
                                   history_path=hist)
    assert res.x[0] == pytest.approx(K_OPT, abs=0.002)      # the long-run optimum
    assert res.fun == pytest.approx(_j(K_OPT), rel=2e-3)
    assert res.runs <= 60
    # the optimum of this run's cost itself: Brent on whole runs, no gradients
    from scipy.optimize import minimize_scalar

    from cosim.batch import measures
    from cosim.master import Session, load_plan
    from cosim.master.gradient import value_of
    with Session(load_plan(p.scenarios[0][0])) as s:
        brent = minimize_scalar(lambda k: value_of(p.measures["J"], s.run({"ctrl.K[1,1]": k})),
                                bounds=(0.3, 1.0), method="bounded",
                                options={"xatol": 1e-7})
    assert res.x[0] == pytest.approx(brent.x, abs=2e-5)
    assert res.fun <= brent.fun * (1 + 1e-8)       # (the sensitivity run: 5e-10 apart)
    import json
    doc = json.loads(hist.read_text())
    assert len(doc["history"]) > 2 and doc["best"]["fun"] == res.fun
    assert all(-0.4 <= h["x"][0] <= 3.0 for h in doc["history"])
    again = optimise.gradient_search(p, starts=2, method=method, seed=1, progress=False)
    assert again.x[0] == res.x[0] and again.runs == res.runs      # deterministic


def test_gradient_search_keeps_within_a_run_budget(tmp_path):
    """max_runs bounds all starts together: with 3 starts and 12 runs, no more than 12
    runs are made, each start is given its share and keeps its best point so far; the
    best cost found is what the history's cheapest evaluation says."""
    p = _problem(tmp_path)
    (tmp_path / "lag_lq.yaml").write_text(p.scenarios[0][1])
    free = optimise.gradient_search(p, starts=3, method="L-BFGS-B", seed=1, progress=False)
    assert free.runs > 12                                   # the budget below binds
    res = optimise.gradient_search(p, starts=3, method="L-BFGS-B", seed=1, progress=False,
                                   max_runs=12)
    assert res.runs <= 12
    assert len(res.starts) == 3 and all(s["nfev"] >= 1 for s in res.starts)
    assert res.fun == min(h["fun"] for h in res.history)
    assert res.fun >= free.fun - 1e-12                      # no better than unbounded
    with pytest.raises(ValueError, match="too few"):
        optimise.gradient_search(p, starts=2, seed=1, progress=False, max_runs=0)
