"""Lagrangian mechanics: declare energies, get x' = f(x, u, p) by automatic differentiation.

With L = T - V, Rayleigh dissipation D and generalised forces Q, Lagrange's equations are

    M(q) q'' = dL/dq - (d/dq (dT/dq')) q' - dD/dq' + Q,     M = d2T/dq'2,

which is formed here symbolically with casadi and solved for q''. Nothing is transcribed
from printed expanded forms (the seed papers' contain typos).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .system import ModelError, SystemBuilder, System

GRAVITY = 9.81  # m/s^2, the seed papers' value


class MechanicalModel(SystemBuilder):
    """A planar multibody model declared by coordinates, bodies/energies and forces.

    State order: ``"blocks"`` gives x = [q; q'] (the DIP and coaxial papers), ``"pairs"``
    gives x = [q1, q1', q2, q2', ...] (the manipulator paper).
    """

    def __init__(self, name: str, description: str = "", state_order: str = "blocks",
                 expose_state: bool = True):
        super().__init__(name, description)
        # A controller needs the whole state: expose it as outputs x[1]..x[n] (DESIGN naming).
        self.expose_state = expose_state
        if state_order not in ("blocks", "pairs"):
            raise ModelError(f"{name}: state_order must be 'blocks' or 'pairs'")
        self.state_order = state_order
        self._coords: list[tuple[str, str, str, float, float, ca.SX, ca.SX]] = []
        self.T = ca.SX(0)
        self.V = ca.SX(0)
        self.D = ca.SX(0)
        self._Q: list[tuple[ca.SX, ca.SX]] = []  # (force, coordinate expression it does work on)
        self._bounds: dict[str, tuple[float, float]] = {}        # coordinate limits
        self._rate_bounds: dict[str, tuple[float, float]] = {}   # rate outputs' min/max

    # -- coordinates ---------------------------------------------------------------------
    def coordinate(self, name, unit="rad", description="", start=0.0, rate_start=0.0,
                   limits=None, rate_limit=None):
        """Declare a generalised coordinate; returns (q, q') symbols. `limits` (lo, hi): the
        range its start value must lie in; `rate_limit`: bounds +-rate_limit of the rate's
        output (a URDF joint's velocity limit)."""
        for n in (name, name + "_dot"):
            self._claim(n)
        q, qd = ca.SX.sym(name), ca.SX.sym(name + "_dot")
        if limits is not None:
            lo, hi = (float(v) for v in limits)
            if not lo <= float(start) <= hi:
                raise ModelError(f"{self.name}: coordinate {name}: start {start:g} is outside "
                                 f"its limits [{lo:g}, {hi:g}] {unit}")
            self._bounds[name] = (lo, hi)
        if rate_limit is not None:
            self._rate_bounds[name + "_dot"] = (-float(rate_limit), float(rate_limit))
        self._coords.append((name, unit, description, float(start), float(rate_start), q, qd))
        return q, qd

    @property
    def q(self) -> ca.SX:
        return ca.vertcat(*[c[5] for c in self._coords])

    @property
    def qd(self) -> ca.SX:
        return ca.vertcat(*[c[6] for c in self._coords])

    def rate(self, expr) -> ca.SX:
        """Time derivative of an expression of q (d/dt e(q) = de/dq q')."""
        return ca.jtimes(ca.SX(expr), self.q, self.qd)

    # -- energies ------------------------------------------------------------------------
    def body(self, mass, position, angle=None, inertia=None, g=GRAVITY) -> None:
        """A rigid body: `position` = (x, z) of its centre of mass, z upward; `angle` its
        orientation in the plane, `inertia` about its centre of mass."""
        pos = ca.vertcat(*position)
        vel = self.rate(pos)
        self.T += 0.5 * mass * ca.dot(vel, vel)
        self.V += mass * g * pos[1]
        if angle is not None and inertia is not None:
            w = self.rate(angle)
            self.T += 0.5 * inertia * w * w

    def kinetic_energy(self, T) -> None:
        self.T += T

    def potential_energy(self, V) -> None:
        self.V += V

    def dissipation(self, D) -> None:
        """Add a Rayleigh dissipation function D(q, q') (½ c v² for a viscous damper)."""
        self.D += D

    def damper(self, c, relative_angle) -> None:
        """A viscous damper of coefficient c on the rate of an expression of q."""
        r = self.rate(relative_angle)
        self.D += 0.5 * c * r * r

    def force(self, f, along) -> None:
        """A force/torque `f` doing work on the coordinate expression `along` (virtual work
        f·δ(along)): a motor torque between two bodies acts along their relative angle."""
        self._Q.append((ca.SX(f), ca.SX(along)))

    # -- build ---------------------------------------------------------------------------
    def generalised_forces(self) -> ca.SX:
        """Q of the declared forces (virtual work), without dissipation."""
        Q = ca.SX.zeros(self.q.shape[0], 1)
        for f, along in self._Q:
            Q += f * ca.gradient(along, self.q)
        return Q

    def build(self, qdd=None, lagrange=True) -> System:
        """`qdd`: accelerations formed elsewhere (a recursive back-end); by default they are
        solved from Lagrange's equations on the declared energies. `lagrange=False` (with
        qdd): no mass matrix or inverse dynamics from the energies either (O(n^2) and more
        in expression size; the caller adds its own extras)."""
        if not self._coords:
            raise ModelError(f"{self.name}: no coordinates declared")
        if qdd is None and not lagrange:
            raise ModelError(f"{self.name}: lagrange=False needs the accelerations qdd")
        q, qd = self.q, self.qd
        n = q.shape[0]
        L = self.T - self.V
        if lagrange:
            M = ca.hessian(self.T, qd)[0]
            dTdqd = ca.gradient(self.T, qd)
            # Rigid-body bias: M q'' + h(q, q') = forces; h from the energies alone.
            h = ca.jacobian(dTdqd, q) @ qd - ca.gradient(L, q)
        if qdd is None:
            # (written as before the bias existed, so existing FMUs stay byte-identical)
            rhs = (ca.gradient(L, q) - ca.jacobian(dTdqd, q) @ qd - ca.gradient(self.D, qd)
                   + self.generalised_forces())
            # M depends only on q; an explicit symbolic solve is exact and small for n <= 4.
            qdd = ca.solve(M, rhs)
        qdd_sym = ca.SX.sym("qdd", n)
        order = range(n)
        if self.state_order == "blocks":
            slots = [("q", i) for i in order] + [("qd", i) for i in order]
        else:
            slots = [s for i in order for s in (("q", i), ("qd", i))]
        # Register coordinates as states in the chosen order, first, so x matches the paper.
        own_states, self._states = self._states, []
        for kind, i in slots:
            name, unit, desc, start, rstart, qs, qds = self._coords[i]
            if kind == "q":
                self._states.append((_var(name, unit, desc or name, start,
                                          *self._bounds.get(name, (None, None))), qs))
                self._derivs[str(qs)] = qd[i]
            else:
                runit = f"{unit}/s" if unit else "1/s"
                self._states.append((_var(name + "_dot", runit, f"rate of {desc or name}",
                                          rstart), qds))
                self._derivs[str(qds)] = qdd[i]
        self._states += own_states
        if self.expose_state:
            # Prepended so that x[i] come first among the outputs, as a controller reads them.
            named, self._outputs = self._outputs, []
            for i, (var, sym) in enumerate(self._states, start=1):
                self._claim(f"x[{i}]")
                # a rate's bounds (velocity limit) are its output's; a position's are not
                # (a penalty end stop lets it pass its limits by the penetration)
                bounds = self._rate_bounds.get(var.name, (None, None))
                self._outputs.append((_var(f"x[{i}]", var.unit, f"state {i}: {var.description}",
                                           0.0, *bounds), sym))
            self._outputs += named
        sys = super().build()
        p = sys.p
        if lagrange:
            sys.extras["mass_matrix"] = ca.Function("M", [q, p], [M], ["q", "p"], ["M"])
        sys.extras["energy"] = ca.Function("E", [sys.x, p], [self.T + self.V], ["x", "p"], ["E"])
        sys.extras["kinetic_energy"] = ca.Function("T", [sys.x, p], [self.T], ["x", "p"], ["T"])
        sys.extras["potential_energy"] = ca.Function("V", [sys.x, p], [self.V], ["x", "p"], ["V"])
        sys.extras["dissipation"] = ca.Function("D", [sys.x, p], [self.D], ["x", "p"], ["D"])
        # Inverse dynamics of the conservative part: the torques that give q'' (gravity included)
        if lagrange:
            sys.extras["inverse_dynamics"] = ca.Function(
                "ID", [q, qd, qdd_sym, p], [M @ qdd_sym + h], ["q", "qd", "qdd", "p"],
                ["tau"])
        return sys


def _var(name, unit, description, start, lo=None, hi=None):
    from .system import Variable
    return Variable(name, unit, description, start, lo, hi)


def mass_matrix(sys: System, q, p=None) -> np.ndarray:
    p = sys.p0 if p is None else p
    return np.asarray(sys.extras["mass_matrix"](q, p))


def energy(sys: System, x, p=None) -> float:
    p = sys.p0 if p is None else p
    return float(sys.extras["energy"](x, p))
