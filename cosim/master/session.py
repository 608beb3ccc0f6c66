"""Many runs of one plan on the same FMU instances (sweeps, Monte Carlo, optimisation).

    from cosim.master import Session, load_plan
    plan = load_plan("scenarios/dip_anfis_tuned_ic3.yaml")
    with Session(plan) as s:                       # instantiates once
        base = s.run()                             # == run_plan(plan), bit for bit
        r = s.run(overrides={"plant.m3": 0.8, "ctrl.Ke": 0.9})
        r = s.run(overrides=[(s.var("plant.theta"), 0.12)])   # (Var, value) pairs
        r = s.run(signals={"cart_ref": 0.05})        # a signal: a number (constant) or a Signal

Each run starts with fmi2Reset on every instance (the state fmi2Instantiate left), then does
exactly what a fresh run does, so a result equals a fresh run of a plan whose start values
carry the same overrides, bit for bit, whatever ran before on the session (a run that
diverged, a solver failure, an FMU error: after an error the instances are freed and the
next run instantiates them anew). FMUs are extracted once per process (component.py).
"""
from __future__ import annotations

import numpy as np

from ..scenario import signals as S
from .engine import Master, MasterError, Result
from .plan import Plan, Var


class Session:
    """Reusable instances of one plan. Not thread-safe: one run at a time per Session
    (use one Session per worker process or thread)."""

    def __init__(self, plan: Plan, engine: str = "c", progress: bool = False):
        self.plan = plan
        self.engine = engine
        self.progress = progress
        self._master: Master | None = None
        self._used = False
        self.runs = 0
        self._constants: dict = {}

    # -- variables ---------------------------------------------------------------------
    def var(self, name: str) -> Var:
        """The plan's variable `component.variable` (e.g. "plant.m3", "ctrl.x[2]")."""
        comp, _, vname = name.partition(".")
        cp = self.plan.components.get(comp)
        if cp is None or vname not in cp.vars:
            have = ", ".join(sorted(self.plan.components))
            raise ValueError(f"{name!r}: no such variable (components: {have}; write "
                             "component.variable)")
        return cp.vars[vname]

    def _overrides(self, overrides) -> dict[str, list[tuple[Var, float]]]:
        if not overrides:
            return {}
        items = overrides.items() if hasattr(overrides, "items") else overrides
        out: dict[str, list] = {}
        for key, value in items:
            v = self.var(key) if isinstance(key, str) else key
            if not isinstance(v, Var) or v.comp not in self.plan.components:
                raise ValueError(f"override {key!r}: not a variable of this plan")
            label = f"{v.comp}.{v.name}"
            if v.variability == "constant" or v.initial == "calculated" or \
                    v.causality == "independent":
                raise ValueError(f"override {label}: it cannot be given a start value "
                                 f"(variability {v.variability}, initial {v.initial})")
            x = float(value)
            if v.min is not None and x < v.min or v.max is not None and x > v.max:
                raise ValueError(f"override {label} = {x:g} {v.unit} is outside its declared "
                                 f"range [{v.min}, {v.max}]")
            out.setdefault(v.comp, []).append((v, x))
        return out

    def _signals(self, signals) -> dict:
        """The plan's signals with these replaced: {name: Signal or number(s)}."""
        base = self.plan.scenario.signals
        out = dict(base)
        for name, new in (signals or {}).items():
            if name not in base:
                raise ValueError(f"signal {name!r}: no such signal in the plan (have: "
                                 f"{', '.join(sorted(base)) or 'none'})")
            old = base[name]
            if not isinstance(new, S.Signal):
                vals = np.atleast_1d(np.asarray(new, dtype=float)).ravel()
                if vals.size not in (1, old.width):
                    raise ValueError(f"signal {name!r}: a replacement must have width "
                                     f"{old.width} (got {vals.size} values)")
                vals = np.broadcast_to(vals, (old.width,)).copy()
                key = (name, tuple(vals))
                if key not in self._constants:      # same value, same object: no rewiring
                    self._constants[key] = S.Constant(name, old.unit, vals)
                new = self._constants[key]
            if new.width != old.width or new.unit != old.unit:
                raise ValueError(f"signal {name!r}: a replacement must have width {old.width} "
                                 f"and unit {old.unit!r} as in the plan (got width "
                                 f"{new.width}, unit {new.unit!r})")
            out[name] = new
        return out

    # -- runs --------------------------------------------------------------------------
    def run(self, overrides=None, signals=None) -> Result:
        """One run. `overrides`: {"comp.var": value} or [(Var or "comp.var", value), ...],
        values in the FMU's unit: parameter values, start values of states, controller
        gains (parameters of a controller FMU). They replace the plan's start value of the
        same variable for this run only. `signals`: {name: Signal, or a number / list for a
        constant} replacing the plan's signal of that name (same width and unit) for this
        run. Raises MasterError as run_plan does; the Result of a diverged or failed
        solver run is returned as usual."""
        ov = self._overrides(overrides)
        sigs = self._signals(signals)
        if self._master is None:
            self._master = Master(self.plan, self.progress, self.engine)
            self._master.open()
            self._used = False
        m = self._master
        try:
            m.use_signals(sigs)
            if self._used:
                res = m.run_again(ov)
            else:
                m.overrides = ov
                self._used = True
                res = m.run_again(ov, reset=False)
        except BaseException:
            self._discard()      # an FMU in error state is not reused: instantiate anew
            raise
        self.runs += 1
        return res

    def _discard(self):
        if self._master is not None:
            self._master.close()
        self._master = None

    def close(self):
        """Free the instances (fmi2Terminate, fmi2FreeInstance)."""
        self._discard()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


__all__ = ["Session", "MasterError"]
