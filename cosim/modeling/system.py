"""A causal continuous-time system: x' = f(x, u, p), y = g(x, u, p), with optional state events.

This is the one interface between declaring a model and everything downstream: the FMI
exporter generates C from the casadi functions held here, the controller design linearises
it, the tests integrate it. Plants (from `MechanicalModel`) and controllers (built directly
with `SystemBuilder`) are both `System`s.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+(,\d+)*\])?$")


class ModelError(ValueError):
    """A declaration is inconsistent (duplicate name, bad value, unknown symbol...)."""


@dataclass(frozen=True)
class Variable:
    """A state, input or output. `name` is the FMI name, e.g. ``theta`` or ``u[1]``."""

    name: str
    unit: str = ""
    description: str = ""
    start: float = 0.0
    # Bounds. An input's or output's are its min/max in the model description (a URDF
    # joint's effort and velocity limits). A state's are the range its start value must lie
    # in (a joint's limits: the FMU refuses a start outside them); they are not written as
    # min/max, since a penalty end stop lets the state pass them by its penetration.
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Parameter:
    """A parameter. `tunable` ones may change during a run (at event instants / between steps).

    `min`/`max` are physical bounds checked when a value is set (a mass must be > 0): the FMU
    refuses a value outside them with fmi2Error. `min_exclusive` makes `min` a strict bound.
    """

    name: str
    value: float
    unit: str = ""
    description: str = ""
    tunable: bool = False
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False

    def check(self, value: float) -> str | None:
        """Why `value` is not valid for this parameter, or None if it is."""
        if not np.isfinite(value):
            return f"{self.name} must be finite, got {value}"
        if self.min is not None:
            if self.min_exclusive and not value > self.min:
                return f"{self.name} must be > {self.min} {self.unit}".rstrip() + f", got {value}"
            if not self.min_exclusive and value < self.min:
                return f"{self.name} must be >= {self.min} {self.unit}".rstrip() + f", got {value}"
        if self.max is not None and value > self.max:
            return f"{self.name} must be <= {self.max} {self.unit}".rstrip() + f", got {value}"
        return None


@dataclass(frozen=True)
class StateEvent:
    """A state event: fires when `indicator` (scalar expression) changes sign.

    At the event the state jumps to `reset` (a full state vector expression, evaluated at the
    pre-event values). `direction` +1 fires only on - to + crossings, -1 only on + to -, 0 both.
    The FMU counts the events in an Integer output ``<name>_count``.
    """

    name: str
    description: str
    indicator: ca.SX
    reset: ca.SX
    direction: int = 0


@dataclass(frozen=True)
class TimeEvent:
    """A time event at t = value of parameter `at` (seconds): the state jumps to `reset`.

    The FMU announces it through nextEventTime, so a master must stop there.
    """

    name: str
    description: str
    at: str
    reset: ca.SX


@dataclass
class System:
    name: str
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Parameter]
    x: ca.SX
    u: ca.SX
    p: ca.SX
    xdot: ca.SX
    y: ca.SX
    events: list[StateEvent] = field(default_factory=list)
    time_events: list[TimeEvent] = field(default_factory=list)
    # Co-Simulation of a sampled law (controllers): the parameter holding the sample period.
    # None means the CS interface integrates the continuous equations.
    sample_period_parameter: str | None = None
    default_stop_time: float = 10.0
    default_step: float = 1e-3
    # Extra symbolic functions of (x, p) a declaration wants to expose (energy, mass matrix).
    extras: dict[str, ca.Function] = field(default_factory=dict)
    # FMI 3.0 arrays a declaration names: array name -> its elements' names (states, inputs,
    # outputs or parameters of one unit), e.g. {"q": ("th1", "th2", "th3")}; cosim.fmi's 3.0
    # export checks them (named vectors u[k], K[i,j] of one unit need no declaration).
    vectors: dict[str, tuple[str, ...]] = field(default_factory=dict)
    # A controller's design provenance (cosim.provenance.record), set by whoever builds it
    # from a design file; the FMU carries it in resources/ and in its modelDescription.
    provenance: dict | None = None

    def __post_init__(self):
        self.f = ca.Function("f", [self.x, self.u, self.p], [self.xdot], ["x", "u", "p"], ["xdot"])
        self.g = ca.Function("g", [self.x, self.u, self.p], [self.y], ["x", "u", "p"], ["y"])
        if self.events:
            z = ca.vertcat(*[e.indicator for e in self.events])
            self.z = ca.Function("z", [self.x, self.u, self.p], [z], ["x", "u", "p"], ["z"])
            self.reset = [ca.Function(f"reset_{e.name}", [self.x, self.u, self.p], [e.reset])
                          for e in self.events]
        else:
            self.z = None
            self.reset = []
        self.time_reset = [ca.Function(f"treset_{e.name}", [self.x, self.u, self.p], [e.reset])
                           for e in self.time_events]
        self._jac = None

    @property
    def jac(self) -> ca.Function:
        """(A, B, C, D) of the linearisation, formed on first use: a symbolic Jacobian is
        O(n) times the size of the equations, which a large robot should not pay for
        unless it is linearised."""
        if self._jac is None:
            jx = ca.jacobian(self.xdot, self.x)
            ju = ca.jacobian(self.xdot, self.u)
            cx = ca.jacobian(self.y, self.x)
            cu = ca.jacobian(self.y, self.u)
            self._jac = ca.Function("lin", [self.x, self.u, self.p], [jx, ju, cx, cu],
                                    ["x", "u", "p"], ["A", "B", "C", "D"])
        return self._jac

    # -- sizes and lookups ---------------------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.states)

    @property
    def nu(self) -> int:
        return len(self.inputs)

    @property
    def ny(self) -> int:
        return len(self.outputs)

    @property
    def np(self) -> int:
        return len(self.parameters)

    @property
    def x0(self) -> np.ndarray:
        return np.array([s.start for s in self.states], dtype=float)

    @property
    def u0(self) -> np.ndarray:
        return np.array([s.start for s in self.inputs], dtype=float)

    @property
    def p0(self) -> np.ndarray:
        return np.array([q.value for q in self.parameters], dtype=float)

    def index(self, kind: str, name: str) -> int:
        """Position of the variable `name` among `kind` ('states', 'inputs', 'outputs', 'parameters')."""
        names = [v.name for v in getattr(self, kind)]
        if name in names:
            return names.index(name)
        raise ModelError(f"{self.name}: no {kind[:-1]} named {name!r}" + suggest(name, names))

    def params(self, **overrides: float) -> np.ndarray:
        """The default parameter vector with some values replaced by name."""
        p = self.p0.copy()
        for k, v in overrides.items():
            p[self.index("parameters", k)] = v
        return p

    # -- evaluation ----------------------------------------------------------------------
    def rhs(self, x, u=None, p=None) -> np.ndarray:
        u = self.u0 if u is None else u
        p = self.p0 if p is None else p
        return np.asarray(self.f(x, u, p), dtype=float).ravel()

    def output(self, x, u=None, p=None) -> np.ndarray:
        u = self.u0 if u is None else u
        p = self.p0 if p is None else p
        return np.asarray(self.g(x, u, p), dtype=float).ravel()

    def linearize(self, x0=None, u0=None, p=None):
        """(A, B, C, D) as numpy arrays at the operating point (defaults: start values)."""
        x0 = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        u0 = self.u0 if u0 is None else np.asarray(u0, dtype=float)
        p = self.p0 if p is None else np.asarray(p, dtype=float)
        return tuple(np.asarray(m, dtype=float).reshape(m.shape) for m in
                     (ca.DM(v).full() for v in self.jac(x0, u0, p)))

    def simulate(self, t_end: float, x0=None, u=None, p=None, rtol=1e-10, atol=1e-12,
                 t_eval=None, method="DOP853"):
        """Reference integration with scipy (no events): returns scipy's OdeResult."""
        from scipy.integrate import solve_ivp

        x0 = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        p = self.p0 if p is None else np.asarray(p, dtype=float)
        if callable(u):
            def fun(t, x):
                return self.rhs(x, u(t, x), p)
        else:
            uu = self.u0 if u is None else np.asarray(u, dtype=float)

            def fun(t, x):
                return self.rhs(x, uu, p)
        return solve_ivp(fun, (0.0, t_end), x0, method=method, rtol=rtol, atol=atol,
                         t_eval=t_eval, dense_output=t_eval is None)


class SystemBuilder:
    """Collects declarations of states, inputs, parameters and outputs into a `System`.

    Every declaration returns the casadi symbol to write equations with.
    """

    def __init__(self, name: str, description: str = ""):
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise ModelError(f"model name {name!r} must be an identifier")
        self.name = name
        self.description = description
        self._names: set[str] = set()
        self._states: list[tuple[Variable, ca.SX]] = []
        self._derivs: dict[str, ca.SX] = {}
        self._inputs: list[tuple[Variable, ca.SX]] = []
        self._params: list[tuple[Parameter, ca.SX]] = []
        self._outputs: list[tuple[Variable, ca.SX]] = []
        self._pending_events: list[tuple] = []
        self._time_events: list[tuple] = []
        self.sample_period_parameter: str | None = None
        self.default_stop_time = 10.0
        self.default_step = 1e-3

    def _claim(self, name: str) -> None:
        if not _NAME.match(name):
            raise ModelError(f"{self.name}: {name!r} is not a valid variable name "
                             "(identifier, optionally with an index like u[1] or K[1,2])")
        if name in self._names:
            raise ModelError(f"{self.name}: {name!r} is declared twice")
        self._names.add(name)

    @staticmethod
    def _sym(name: str) -> ca.SX:
        return ca.SX.sym(re.sub(r"[\[\],]", "_", name))

    def parameter(self, name, value, unit="", description="", tunable=False,
                  min=None, max=None, positive=False) -> ca.SX:
        """Declare a parameter. `positive=True` means it must be > 0 (a mass, a length)."""
        self._claim(name)
        par = Parameter(name, float(value), unit, description, tunable,
                        0.0 if positive else min, max, min_exclusive=positive)
        why = par.check(par.value)
        if why:
            raise ModelError(f"{self.name}: default of parameter {why}")
        s = self._sym(name)
        self._params.append((par, s))
        return s

    def state(self, name, unit="", description="", start=0.0) -> ca.SX:
        self._claim(name)
        s = self._sym(name)
        self._states.append((Variable(name, unit, description, float(start)), s))
        return s

    def derivative(self, state: ca.SX, expr) -> None:
        key = str(state)
        if key not in {str(s) for _, s in self._states}:
            raise ModelError(f"{self.name}: derivative given for {key}, which is not a state")
        self._derivs[key] = ca.SX(expr)

    def input(self, name, unit="", description="", start=0.0, min=None, max=None) -> ca.SX:
        self._claim(name)
        s = self._sym(name)
        self._inputs.append((Variable(name, unit, description, float(start), min, max), s))
        return s

    def output(self, name, expr, unit="", description="", min=None, max=None) -> None:
        self._claim(name)
        self._outputs.append((Variable(name, unit, description, 0.0, min, max), ca.SX(expr)))

    def state_event(self, name, indicator, reset: dict | None = None, direction=0,
                    description="") -> None:
        """Declare a state event; `reset` maps state symbols to their post-event expressions."""
        self._claim(name + "_count")
        self._pending_events.append((name, description, ca.SX(indicator), reset or {}, direction))

    def time_event(self, name, at: str, reset: dict, description="") -> None:
        """Declare a time event at t = parameter `at` (by name); `reset` as for state events."""
        self._claim(name + "_count")
        self._time_events.append((name, description, at, reset))

    def _reset_vector(self, event, reset, xs):
        by_key = {str(k): ca.SX(v) for k, v in reset.items()}
        unknown = set(by_key) - {str(s) for s in xs}
        if unknown:
            raise ModelError(f"{self.name}: event {event} resets non-states {sorted(unknown)}")
        return ca.vertcat(*[by_key.get(str(s), s) for s in xs])

    def build(self) -> System:
        xs = [s for _, s in self._states]
        missing = [v.name for v, s in self._states if str(s) not in self._derivs]
        if missing:
            raise ModelError(f"{self.name}: no derivative declared for state(s) {missing}")
        x = ca.vertcat(*xs) if xs else ca.SX(0, 1)
        u = ca.vertcat(*[s for _, s in self._inputs]) if self._inputs else ca.SX(0, 1)
        p = ca.vertcat(*[s for _, s in self._params]) if self._params else ca.SX(0, 1)
        xdot = ca.vertcat(*[self._derivs[str(s)] for s in xs]) if xs else ca.SX(0, 1)
        y = ca.vertcat(*[e for _, e in self._outputs]) if self._outputs else ca.SX(0, 1)
        # Free symbols must all be declared: an undeclared one would silently become 0 in C.
        # Checked before System() builds casadi Functions, which would fail with a traceback.
        allowed = {str(s) for s in ca.symvar(ca.vertcat(x, u, p))}
        for what, expr in (("derivatives", xdot), ("outputs", y)):
            stray = {str(s) for s in ca.symvar(expr)} - allowed
            if stray:
                raise ModelError(f"{self.name}: {what} use undeclared symbols {sorted(stray)}")
        events = []
        for name, desc, ind, reset, direction in self._pending_events:
            events.append(StateEvent(name, desc, ind, self._reset_vector(name, reset, xs),
                                     direction))
        pnames = [q.name for q, _ in self._params]
        time_events = []
        for name, desc, at, reset in self._time_events:
            if at not in pnames:
                raise ModelError(f"{self.name}: time event {name} at unknown parameter {at!r}"
                                 + suggest(at, pnames))
            time_events.append(TimeEvent(name, desc, at, self._reset_vector(name, reset, xs)))
        sys = System(
            name=self.name, description=self.description,
            states=[v for v, _ in self._states], inputs=[v for v, _ in self._inputs],
            outputs=[v for v, _ in self._outputs], parameters=[q for q, _ in self._params],
            x=x, u=u, p=p, xdot=xdot, y=y, events=events, time_events=time_events,
            sample_period_parameter=self.sample_period_parameter,
            default_stop_time=self.default_stop_time, default_step=self.default_step,
        )
        if self.sample_period_parameter and self.sample_period_parameter not in pnames:
            raise ModelError(f"{self.name}: sample period parameter "
                             f"{self.sample_period_parameter!r} is not declared")
        return sys


def suggest(name: str, names) -> str:
    """' (did you mean X?)' or '' — shared by every user-facing lookup."""
    hint = difflib.get_close_matches(name, list(names), n=1)
    return f" (did you mean {hint[0]!r}?)" if hint else ""
