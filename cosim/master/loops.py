"""Algebraic loops: the strongly connected sets of direct-feedthrough variables.

A loop (graph.py's `loop` action) is solved wherever it is evaluated: in right-hand sides,
at communication points, in event iterations and at initialisation. Its unknowns y are the
values of the loop's outputs (their slots in V); one evaluation G(y) writes y into V, sets
every input of the loop from V and reads the loop's outputs back. The solution is a fixed
point y = G(y), found by Newton's method on r(y) = G(y) - y:

* the Jacobian of r from the members' directional derivatives where every member FMU
  provides them (fmi2GetDirectionalDerivative, one call per loop input fed by an unknown,
  seed 1: dG_i/dy_j = sum over the inputs u fed by y_j of d(output i)/du times the link's
  gain; no evaluation of G), else by forward differences (h_j = sqrt(eps) max(1, |y_j|),
  n evaluations); `solver: {loops: {jacobian: differences}}` forces differences. A
  Jacobian from the FMUs after which the residual does not at least halve (or that is
  singular) is replaced by differences in that solve: an FMU whose directional derivatives
  are wrong slows its loop down but cannot stop it. The Jacobian is kept
  from one solve to the next (a loop's Jacobian changes slowly: a linear loop then costs two
  evaluations per solve) and recomputed when the residual does not at least halve;
* the start is the loop's last solution (what V holds): a loop whose inputs did not change
  is confirmed by one evaluation;
* a singular Jacobian falls back to the fixed-point step y <- G(y) (OMSimulator's order);
* converged when |r_i| <= tol max(1, |G_i(y)|) for every i (`solver: {loops: {tol, max_iter}}`).

The compiled kernel (kernel.c `solve_loop`) performs the same operations in the same order
(plain IEEE doubles, no fused multiply-add) on the same kept Jacobian (the C loop of a
context points at this object's arrays), so both engines give the same bits; each run
starts without a kept Jacobian (reset), so runs on a reused Session repeat exactly.
"""
from __future__ import annotations

import math

import numpy as np

SQRT_EPS = 1.4901161193847656e-08      # sqrt(DBL_EPSILON)
# counters of a run's loops (Result.stats["loops"]): jacobians built, and of those how many
# from directional derivatives (each `directional` call one column of one member)
LOOP_STATS = {"solves": 0, "iterations": 0, "evaluations": 0, "jacobians": 0,
              "directional": 0}


class LoopNotConverged(Exception):
    """A loop left unsolved: the message names its variables, residual and iterations."""


def lu_solve(A, b):
    """x with A x = b by Gaussian elimination with partial pivoting (A, b overwritten);
    None when A is singular. Mirrors kernel.c `lin_solve` operation for operation."""
    n = len(b)
    for c in range(n):
        p, best = c, abs(A[c][c])
        for r in range(c + 1, n):
            if abs(A[r][c]) > best:
                p, best = r, abs(A[r][c])
        if best == 0.0 or not math.isfinite(best):
            return None
        if p != c:
            A[p], A[c] = A[c], A[p]
            b[p], b[c] = b[c], b[p]
        for r in range(c + 1, n):
            f = A[r][c] / A[c][c]
            for k in range(c, n):
                A[r][k] = A[r][k] - f * A[c][k]
            b[r] = b[r] - f * b[c]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s = s - A[i][k] * x[k]
        x[i] = s / A[i][i]
    return x


class LoopSolver:
    """One loop in one evaluation context (its member set/get operations for that context).

    `slots`: V indices of the unknowns; `sets`, `gets`: the member operations (closures);
    `names`: labels of the unknowns for messages; `stats`: a dict shared by every loop of a
    run (solves, iterations, evaluations)."""

    def __init__(self, V, slots, sets, gets, names, tol, max_iter, stats):
        self.V, self.slots = V, [int(i) for i in slots]
        self.sets, self.gets = sets, gets
        self.names, self.tol, self.max_iter = names, tol, max_iter
        n = len(self.slots)
        self.J = np.zeros((max(n, 1), max(n, 1)))      # shared with the kernel's loop
        self.jac_ok = np.zeros(1, dtype=np.int64)
        self.stats = stats
        self.dd = None            # [(column(), rows, gain, j)]: the Jacobian by directional derivatives
        self.dd_spec = None       # the same as plain data for the kernel (engine._loop_directional)

    def use_directional(self, spec, columns):
        """Take the Jacobian from directional derivatives: `columns` one per loop input fed by
        an unknown, (a function giving d(its component's unknowns)/d(input), their rows, the
        link's gain, the unknown's column); `spec` the same as plain data."""
        self.dd_spec, self.dd = spec, columns

    @property
    def jacobian_source(self):
        return "directional derivatives" if self.dd is not None else "forward differences"

    def reset(self):
        """Forget the kept Jacobian (each run starts afresh: runs are reproducible)."""
        self.jac_ok[0] = 0

    def G(self, y):
        V = self.V
        for i, v in zip(self.slots, y):
            V[i] = v
        for op in self.sets:
            op()
        for op in self.gets:
            op()
        self.stats["evaluations"] += 1
        return [float(V[i]) for i in self.slots]

    def __call__(self):
        n, tol = len(self.slots), self.tol
        y = [float(self.V[i]) for i in self.slots]
        prev = math.inf
        self.stats["solves"] += 1
        J, ok = self.J, self.jac_ok
        it = 0
        fresh = False               # the Jacobian in use came from directional derivatives
        for it in range(self.max_iter):
            g = self.G(y)
            r = [gi - yi for gi, yi in zip(g, y)]
            err = 0.0
            for gi, ri in zip(g, r):
                e = abs(ri) / max(1.0, abs(gi))
                if not e <= err:         # NaN propagates into err
                    err = e
            if err <= tol:
                self.stats["iterations"] += it + 1
                return
            if err != err:
                break                    # NaN: no iteration can help
            built = False
            if not ok[0] or err > 0.5 * prev:
                self.stats["jacobians"] += 1
                if self.dd is not None and not fresh:
                    # at the members' current inputs, which G(y) just set from y
                    for i in range(n):
                        for j in range(n):
                            J[i, j] = -1.0 if i == j else 0.0
                    for column, rows, gain, j in self.dd:
                        for i, d in zip(rows, column()):
                            J[i, j] = J[i, j] + d * gain
                    self.stats["directional"] += len(self.dd)
                    built = True
                else:       # (also where the FMUs' own Jacobian just failed to help)
                    for j in range(n):
                        h = SQRT_EPS * max(1.0, abs(y[j]))
                        yj = list(y)
                        yj[j] = y[j] + h
                        gj = self.G(yj)
                        for i in range(n):
                            J[i, j] = (gj[i] - g[i]) / h - (1.0 if i == j else 0.0)
                ok[0] = 1
            fresh = built
            dy = lu_solve([[float(x) for x in J[i, :n]] for i in range(n)], [-ri for ri in r])
            if dy is None:
                ok[0] = 0
                y = g                    # fixed-point step
            else:
                y = [yi + di for yi, di in zip(y, dy)]
            prev = err
        self.stats["iterations"] += it + 1
        raise LoopNotConverged(not_converged_message(self.names, self.max_iter, err, tol, y))


def not_converged_message(names, max_iter, err, tol, y):
    vals = ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, y))
    return (f"algebraic loop {' -> '.join(names)} did not converge in {max_iter} iterations "
            f"(residual max |G(y) - y| / max(1, |G(y)|) = {err:.3g}, tol {tol:g}): {vals}; "
            "loosen solver.loops.tol, raise max_iter, or break the loop with a state or an "
            "output without direct feedthrough")
