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

import itertools
import math

import numpy as np

from ..scenario import signals as S
from . import stepping
from .engine import Master, MasterError, Result
from .plan import Plan, Var

_RUN_TOKENS = itertools.count(1)     # a step-by-step run's identity (never reused, unlike id())


class Session:
    """Reusable instances of one plan. Not thread-safe: one run at a time per Session
    (use one Session per worker process or thread)."""

    def __init__(self, plan: Plan, engine: str = "c", progress: bool = False):
        self.plan = plan
        self.engine = engine
        self.progress = progress
        self._master: Master | None = None
        self._alg = None             # the plan's stepping algorithm on _master (stepping.py)
        self.runs = 0
        self._constants: dict = {}
        self._n_of: dict = {}        # advance(dt): grid steps per dt (this run's grid)
        self._run_token = None       # this step-by-step run's number; state() carries it
        self._closed = False

    # -- variables ---------------------------------------------------------------------
    def var(self, name: str) -> Var:
        """The plan's variable `component.variable` (e.g. "plant.m3", "ctrl.x[2]",
        "body.der(frame_a.r_0[1])"): any FMI name after the component's first dot."""
        from ..scenario.varnames import NameSyntaxError, split_name
        try:
            comp, vname = split_name(name)   # the first dot: "crane.p_Crane.e[1]" works
        except NameSyntaxError as e:
            raise ValueError(str(e)) from None
        cp = self.plan.components.get(comp)
        if cp is None or vname not in cp.vars:
            have = ", ".join(sorted(self.plan.components))
            raise ValueError(f"{name!r}: no such variable (components: {have}; write "
                             "component.variable)")
        return cp.vars[vname]

    def _overrides(self, overrides) -> dict[str, list[tuple[Var, float]]]:
        if not overrides:
            return {}
        if not hasattr(overrides, "items") and not isinstance(overrides, (list, tuple)):
            raise ValueError(f"overrides: give {{'comp.var': value}} or [(var, value), ...], "
                             f"not {type(overrides).__name__}")
        items = list(overrides.items()) if hasattr(overrides, "items") else list(overrides)
        if any(not isinstance(i, (list, tuple)) or len(i) != 2 for i in items):
            raise ValueError("overrides: each item is a pair (variable, value)")
        out: dict[str, list] = {}
        for key, value in items:
            v = self.var(key) if isinstance(key, str) else key
            if not isinstance(v, Var) or v.comp not in self.plan.components:
                raise ValueError(f"override {key!r}: not a variable of this plan")
            label = f"{v.comp}.{v.name}"
            if v.causality == "structuralParameter":
                raise ValueError(f"override {label}: it is a structural parameter (it sizes "
                                 "arrays); changing it needs FMI 3.0 configuration mode, which "
                                 "this master does not use")
            if v.ftype == "Binary":
                raise ValueError(f"override {label}: it is Binary: recorded (as its byte "
                                 "count), never set")
            if v.variability == "constant" or v.initial == "calculated" or \
                    v.causality == "independent":
                raise ValueError(f"override {label}: it cannot be given a start value "
                                 f"(variability {v.variability}, initial {v.initial})")
            x = _finite(value, f"override {label}")
            if v.min is not None and x < v.min or v.max is not None and x > v.max:
                raise ValueError(f"override {label} = {x:g} {v.unit} is outside its declared "
                                 f"range [{v.min}, {v.max}]")
            out.setdefault(v.comp, []).append((v, x))
        return out

    def _signals(self, signals) -> dict:
        """The plan's signals with these replaced: {name: Signal or number(s)}."""
        base = self.plan.scenario.signals
        out = dict(base)
        if signals is not None and not hasattr(signals, "items"):
            raise ValueError(f"signals: give {{name: Signal or value}}, not "
                             f"{type(signals).__name__}")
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

    def _open(self):
        """Instantiate the FMUs; kept only once every one opened (a half-opened master,
        e.g. after a full disk while extracting, is closed and never reused)."""
        m = Master(self.plan, self.progress, self.engine)
        try:
            m.open()
        except BaseException:
            try:
                m.close()
            except Exception:
                pass
            raise
        self._master, self._alg = m, stepping.select(self.plan, m)

    # -- runs --------------------------------------------------------------------------
    def run(self, overrides=None, signals=None) -> Result:
        """One run. `overrides`: {"comp.var": value} or [(Var or "comp.var", value), ...],
        values in the FMU's unit: parameter values, start values of states, controller
        gains (parameters of a controller FMU). They replace the plan's start value of the
        same variable for this run only. `signals`: {name: Signal, or a number / list for a
        constant} replacing the plan's signal of that name (same width and unit) for this
        run. Raises MasterError as run_plan does; the Result of a diverged or failed
        solver run is returned as usual."""
        self._need_open()
        ov = self._overrides(overrides)
        sigs = self._signals(signals)
        self._close_steps()
        if self._master is None:
            self._open()
        try:
            self._master.use_signals(sigs)
            res = self._alg.run(ov)
        except BaseException:
            self._discard()      # an FMU in error state is not reused: instantiate anew
            raise
        self.runs += 1
        return res

    # -- gradients ---------------------------------------------------------------------
    def gradient(self, measure, wrt, overrides=None, rtol=None, atol=None, name="measure",
                 differences="auto"):
        """d(measure)/d(wrt) of one run (cosim.master.gradient.Gradient: value, grad,
        units, how each column was taken, notes). `measure`: a spec as cosim.batch.measures
        ({metric, signals, window, scale, reference}); `wrt`: names ("ctrl.Kp[1]",
        "plant.m3", a state's start "plant.theta") or one comma-separated string;
        `overrides` as for run(). The sensitivity run has its own instances (Python
        engine, kept for the next call); rtol/atol default to the scenario's solver.
        `differences`: "auto" falls back to central differences of whole runs on this
        session when an FMU gives no derivatives (the notes say so), "never" raises
        GradientError then, "always" takes them anyway."""
        got = self.gradients({name: measure}, wrt, overrides, rtol, atol, differences)
        return got[name]

    def _resolved_wrt(self, wrt, resolve_wrt):
        """resolve_wrt's answer for these names, kept for the next call with the same names
        (an optimiser asks with the same ones every time: 0.1 ms of each gradient)."""
        key = wrt if isinstance(wrt, str) else tuple(wrt)
        try:
            hit = self._wrt_cache.get(key)
        except TypeError:               # names given as unhashable objects
            return resolve_wrt(self.plan, wrt)
        except AttributeError:
            self._wrt_cache, hit = {}, None
        if hit is None:
            hit = self._wrt_cache[key] = resolve_wrt(self.plan, wrt)
        return hit

    def gradients(self, measures: dict, wrt, overrides=None, rtol=None, atol=None,
                  differences="auto") -> dict:
        """{name: Gradient} of several measures ({name: spec}) from one sensitivity run
        (or, falling back, the same whole-run differences); as gradient() otherwise."""
        from .gradient import check_measure, gradients, whole_run_differences
        from .sensitivity import NoDerivatives, resolve_wrt
        self._need_open()       # a closed session opens no instances again (never freed)
        specs = {n: check_measure(n, m) for n, m in measures.items()}
        ws = self._resolved_wrt(wrt, resolve_wrt)
        ov = self._overrides(overrides)

        def by_differences(why=""):
            return {n: whole_run_differences(self, sp, ws, n, overrides, why=why)
                    for n, sp in specs.items()}
        if differences == "always":
            return by_differences()
        key = (tuple(w.label for w in ws), rtol, atol)
        sr = getattr(self, "_sens", None)
        if sr is None or sr[0] != key:
            if sr is not None:
                sr[1].close()
            self._sens = sr = (key, stepping.select(self.plan, wrt=ws, rtol=rtol, atol=atol,
                                                    engine=self.engine))
        try:
            return gradients(sr[1], specs, ov)
        except NoDerivatives as e:
            sr[1].close()
            self._sens = None
            if differences == "never":
                raise
            return by_differences(str(e))
        except BaseException:
            sr[1].close()
            self._sens = None
            raise

    # -- a run step by step ----------------------------------------------------------
    def start(self, overrides=None, signals=None) -> float:
        """Begin a run and pause at t = 0, before the first instant (set inputs there).
        `overrides`, `signals` as for run(). Returns the time (0.0)."""
        self._need_open()
        self._close_steps()
        kind = stepping.algorithm_for(self.plan)
        if not kind.pausable:
            raise ValueError(kind.not_pausable)
        ov = self._overrides(overrides)
        sigs = self._signals(signals)
        self._start_args = (overrides, signals)
        if self._master is None:
            self._open()
        try:
            self._master.use_signals(sigs)
            self._n_of = {}
            self._run_token = next(_RUN_TOKENS)
            self._alg.start(ov)
        except BaseException as e:
            self._discard()
            raise _as_master_error(e) from None
        return self.time

    @property
    def time(self) -> float:
        """Where the run stands: the instant it is paused before (stop_time once over)."""
        self._need_open()
        if self._alg is None:
            raise RuntimeError("no run started: call start() first")
        return self._alg.time

    @property
    def done(self) -> bool:
        if self._closed:
            return self._done_when_closed
        return self._alg is not None and self._alg.done

    @property
    def paused(self) -> bool:
        """A run begun by start() is paused (advance, set, state, restore apply)."""
        return self._alg is not None and self._alg.paused

    def advance(self, dt: float) -> float:
        """Run the coupled system on by dt seconds (a whole number of communication steps;
        past stop_time the run ends there). Signals, events and records behave as in run():
        advancing to stop_time in pieces of any size gives run()'s result bit for bit.
        Returns the time reached."""
        alg = self._alg
        if alg is None or not alg.paused:
            self._need_paused()
        try:
            n = self._n_of.get(dt)
        except TypeError:               # unhashable (a list): refused below, in one line
            n = None
        if n is None:
            n = self._grid_steps(dt, alg.grid)
        try:
            return alg.advance(n)
        except BaseException as e:
            self._discard()
            raise _as_master_error(e) from None

    def _grid_steps(self, dt, grid) -> int:
        """advance(dt)'s number of grid steps, or one ValueError saying what dt may be."""
        h = float(grid[1] - grid[0]) if len(grid) > 1 else self.plan.scenario.step
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)) \
                or not math.isfinite(dt):
            raise ValueError(f"advance({dt!r}): dt must be a finite number of seconds, a "
                             f"positive multiple of the step {h:g} s (to run to the end: "
                             "while not s.done: s.advance(...), or run())")
        x = dt / h
        if not (x > 0.5 and abs(x - round(x)) <= 1e-6 * max(1.0, x)):
            raise ValueError(f"advance({dt!r}): dt must be a positive multiple of the "
                             f"step {h:g} s")
        n = self._n_of[dt] = int(round(x))
        return n

    def set(self, name: str, value) -> None:
        """Set an unconnected input or a tunable parameter at the paused instant (in the
        FMU's unit). It holds until set again; an ME variable changes in an event."""
        self._need_paused()
        v = self.var(name)
        connected = {(ln.dst_comp, ln.dst_key) for ln in self.plan.links}
        if v.causality == "input":
            if (v.comp, v.key) in connected:
                raise ValueError(f"{name}: this input is driven by a connection; set an "
                                 "unconnected input or a tunable parameter")
        elif not (v.causality == "parameter" and v.variability == "tunable"):
            raise ValueError(f"{name}: only inputs and tunable parameters can be set during a "
                             f"run (it is a {v.variability} {v.causality})")
        x = value if v.type == "String" else _finite(value, f"set({name!r}, ...)")
        if v.type != "String" and (v.min is not None and x < v.min or
                                   v.max is not None and x > v.max):
            raise ValueError(f"{name} = {x:g} is outside its declared range [{v.min}, {v.max}]")
        try:
            self._alg.set([(v, x)])
        except BaseException as e:
            self._discard()
            raise _as_master_error(e) from None

    def get(self, name: str):
        """The current value of a component variable (in the FMU's unit)."""
        self._need_open()
        if self._master is None:
            raise RuntimeError("no run started: call start() first")
        v = self.var(name)
        return self._master.comps[v.comp].get_value(v)

    def state(self):
        """The whole coupled system's state at the paused instant (every FMU's
        fmi2GetFMUstate and the master's own); give it to restore()."""
        self._need_paused()
        st = self._alg.state()
        st["session"] = self._run_token
        return st

    def restore(self, st) -> float:
        """Back to a state() of this run: FMUs, values, records after it dropped. The ME
        solver restarts there (as after an event), so continuing equals the first pass to
        within the solver's tolerance; co-simulation-only runs repeat it bit for bit."""
        self._need_paused()
        if not isinstance(st, dict) or st.get("session") != self._run_token \
                or not st.get("fmus"):
            raise ValueError("restore(): not a state of this run (a state of an earlier run, "
                             "of another Session or not from state(); take it with state() "
                             "after start())")
        self._alg.restore(st)
        return self.time

    def __repr__(self):
        if self._closed:
            return f"<Session {self.plan.scenario.name}: closed>"
        return f"<Session {self.plan.scenario.name}: " + (
            f"paused at t = {self.time:g} s>" if self.paused else
            "run over>" if self.done else "idle>")

    def result(self) -> Result:
        """What has been recorded so far; after the end, the run's Result."""
        self._need_open()
        if self.done:
            return self._alg.result()
        self._need_paused()
        return self._alg.result()

    def reset(self) -> float:
        """Start the run afresh (start() with the same overrides and signals)."""
        self._need_open()
        ov, sigs = getattr(self, "_start_args", (None, None))
        return self.start(ov, sigs)

    def _need_open(self):
        if self._closed:
            raise RuntimeError("this Session is closed (close() freed its FMU instances): "
                               "make a new Session")

    def _need_paused(self):
        self._need_open()
        if not self.paused:
            raise RuntimeError("the run is over (result() has it; reset() starts again)"
                               if self.done else "no run started: call start()")

    def _close_steps(self):
        """End a run begun by start() (its states freed); the instances stay."""
        if getattr(self, "_alg", None) is not None:
            self._alg.stop()

    def _discard(self):
        if self._master is not None:
            self._close_steps()
            self._master.close()
        self._master = self._alg = None

    def close(self):
        """Free the instances (fmi2Terminate, fmi2FreeInstance). The Session is then
        closed: every other call refuses with a RuntimeError (make a new Session); `done`
        still says whether its last stepped run had ended."""
        if not self._closed:
            self._done_when_closed = self.done
        self._close_steps()
        self._discard()
        sr = getattr(self, "_sens", None)
        if sr is not None:
            self._sens = None
            sr[1].close()
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _finite(value, what) -> float:
    """A finite number, or one ValueError saying what was given (NaN or inf would reach the
    FMU, which refuses it, and the run would be lost)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: {value!r:.40} is not a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{what}: {x} is not a finite number")
    return x


def _as_master_error(e):
    """An FMU call or loop failure inside a stepped run, as run() reports it."""
    from .component import FMUCallError
    from .loops import LoopNotConverged
    if isinstance(e, (FMUCallError, LoopNotConverged)):
        return MasterError(str(e))
    return e


__all__ = ["Session", "MasterError"]
