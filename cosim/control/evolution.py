"""A real-coded genetic algorithm with island subpopulations (seed 000's GA for Ke, Kec, Ku).

Each island evolves on its own (tournament selection, blend crossover, Gaussian mutation,
elitism); every `migrate_every` generations each island's best individuals replace the worst
of the next island. Deterministic for a given seed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class GAResult:
    x: np.ndarray
    fun: float
    generations: int
    evaluations: int
    history: list = field(default_factory=list)   # best cost after each generation


def genetic_search(cost, bounds, islands: int = 2, population: int = 25,
                   generations: int = 100, seed: int = 0, migrate_every: int = 10,
                   migrants: int = 2, elite: int = 2, crossover_rate: float = 0.8,
                   mutation_scale: float = 0.1, stall_generations: int | None = 30,
                   initial=None, batch_cost=None) -> GAResult:
    """Minimise cost(x) over the box `bounds` [(lo, hi), ...].

    `initial`, if given, is put into every island (e.g. the untuned Ke = Kec = Ku = 1), so the
    result can only improve on it. Stops after `generations`, or after `stall_generations`
    without improvement of the best cost (None: never). `batch_cost(X)`, if given, replaces
    `cost`: it gets the candidates of every island of a generation at once (an array, one row
    per candidate) and returns their costs, so that they can run in parallel; the search is
    the same either way (evaluating draws no random numbers).
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.array(bounds, dtype=float).T
    span = hi - lo
    n = len(lo)
    evaluations = 0

    def evaluate(Ps):
        """Costs of several islands' candidates, in one batch."""
        nonlocal evaluations
        X = np.concatenate(Ps) if Ps else np.zeros((0, n))
        evaluations += len(X)
        f = (np.asarray(batch_cost(X), dtype=float) if batch_cost is not None else
             np.array([cost(x) for x in X], dtype=float))
        return np.split(f, np.cumsum([len(P) for P in Ps])[:-1])

    pops = [lo + rng.random((population, n)) * span for _ in range(islands)]
    if initial is not None:
        for P in pops:
            P[0] = np.clip(initial, lo, hi)
    fits = evaluate(pops)
    best_x, best_f = None, np.inf
    history, stall = [], 0
    gen = 0
    for gen in range(1, generations + 1):
        offspring = []
        for k in range(islands):
            P, f = pops[k], fits[k]
            order = np.argsort(f, kind="stable")
            children = [P[i].copy() for i in order[:elite]]
            while len(children) < population:
                a, b = (_tournament(rng, f) for _ in range(2))
                x1, x2 = P[a].copy(), P[b].copy()
                if rng.random() < crossover_rate:
                    w = rng.uniform(-0.25, 1.25, n)  # BLX-style blend beyond the parents
                    x1, x2 = w * x1 + (1 - w) * x2, w * x2 + (1 - w) * x1
                for x in (x1, x2):
                    mask = rng.random(n) < 1.0 / n
                    x[mask] += rng.normal(0, mutation_scale, mask.sum()) * span[mask]
                    children.append(np.clip(x, lo, hi))
            offspring.append((np.array(children[:population]), f[order[:elite]]))
        new = evaluate([c[elite:] for c, _ in offspring])
        for k, ((children, f_elite), fc) in enumerate(zip(offspring, new)):
            pops[k], fits[k] = children, np.concatenate([f_elite, fc])
        if islands > 1 and gen % migrate_every == 0:
            bests = [pops[k][np.argsort(fits[k], kind="stable")[:migrants]] for k in range(islands)]
            bestf = [np.sort(fits[k], kind="stable")[:migrants] for k in range(islands)]
            for k in range(islands):
                src = (k - 1) % islands
                worst = np.argsort(fits[k], kind="stable")[-migrants:]
                pops[k][worst], fits[k][worst] = bests[src], bestf[src]
        k_best = int(np.argmin([f.min() for f in fits]))
        i_best = int(np.argmin(fits[k_best]))
        f_now = float(fits[k_best][i_best])
        if f_now < best_f and (not np.isfinite(best_f) or f_now < best_f - 1e-12 * abs(best_f)):
            best_f, best_x, stall = f_now, pops[k_best][i_best].copy(), 0
        else:
            stall += 1
        history.append(best_f)
        if stall_generations is not None and stall >= stall_generations:
            break
    return GAResult(best_x, best_f, gen, evaluations, history)


def _tournament(rng, f, size: int = 2) -> int:
    idx = rng.integers(0, len(f), size)
    return int(idx[np.argmin(f[idx])])
