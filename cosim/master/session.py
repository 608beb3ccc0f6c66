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

import ctypes
import itertools
import math

import numpy as np

from ..scenario import signals as S
from .engine import Master, MasterError, Result
from .interrupt import _state as _interrupt_state
from .interrupt import check as _check_interrupt
from .kernel import RET_PAUSE as _RET_PAUSE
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
        self._used = False
        self.runs = 0
        self._constants: dict = {}
        self._steps = None           # a run step by step (start/advance): its generator
        self._n_of: dict = {}
        self._final: Result | None = None
        self._states: list = []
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
        self._master, self._used = m, False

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
        self._final = None
        if self._master is None:
            self._open()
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

    def gradients(self, measures: dict, wrt, overrides=None, rtol=None, atol=None,
                  differences="auto") -> dict:
        """{name: Gradient} of several measures ({name: spec}) from one sensitivity run
        (or, falling back, the same whole-run differences); as gradient() otherwise."""
        from .gradient import check_measure, gradients, whole_run_differences
        from .sensitivity import NoDerivatives, SensitivityRun, resolve_wrt
        self._need_open()       # a closed session opens no instances again (never freed)
        specs = {n: check_measure(n, m) for n, m in measures.items()}
        ws = resolve_wrt(self.plan, wrt)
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
            self._sens = sr = (key, SensitivityRun(self.plan, ws, rtol, atol,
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
        if self.plan.scenario.adaptive is not None:
            raise ValueError("step-by-step runs use fixed communication steps; this scenario "
                             "chooses its steps (communication.adaptive): use run()")
        ov = self._overrides(overrides)
        sigs = self._signals(signals)
        self._start_args = (overrides, signals)
        if self._master is None:
            self._open()
        m = self._master
        try:
            m.use_signals(sigs)
            m.pause_k = 0
            self._steps = m.steps(ov, reset=self._used)
            self._n_of = {}             # advance(dt): grid steps per dt (this run's grid)
            self._last = math.inf
            self._used = True
            self._final = None
            self._run_token = next(_RUN_TOKENS)
            next(self._steps)
            self._last = len(m.grid) - 1    # the grid exists once the run has begun
            self._note_pause()
        except StopIteration as e:          # pragma: no cover - a run has grid point 0
            self._final, self._steps = e.value, None
        except BaseException as e:
            self._steps = None
            self._discard()
            raise _as_master_error(e) from None
        return self.time

    @property
    def time(self) -> float:
        """Where the run stands: the instant it is paused before (stop_time once over)."""
        self._need_open()
        if self._master is None or (self._steps is None and self._final is None):
            raise RuntimeError("no run started: call start() first")
        if self._steps is None:
            return float(self._final.stats.get("time_reached", self.plan.scenario.stop_time))
        return self._master.paused_t()

    @property
    def done(self) -> bool:
        return self._steps is None and self._final is not None

    def advance(self, dt: float) -> float:
        """Run the coupled system on by dt seconds (a whole number of communication steps;
        past stop_time the run ends there). Signals, events and records behave as in run():
        advancing to stop_time in pieces of any size gives run()'s result bit for bit.
        Returns the time reached."""
        try:
            n = self._n_of.get(dt)
        except TypeError:               # unhashable (a list): refused below, in one line
            n = None
        m = self._master
        if n is not None and m is not None and m.kernel_paused:
            # the kernel paused and Python touched nothing since: call it straight from here
            # (a few attribute reads and one C call: this is what an RL loop pays per step)
            k = self._kp + n
            if k < self._last:
                m.pause_k = k
                fast = self._fast_to
                if fast is not None:            # fastcall.c: k_stop and the kernel call
                    code = fast(self._fn_addr, self._kptr, self._kstop_off, k)
                else:
                    self._K.k_stop = k
                    code = self._advance_fn(self._kptr)
                if code == _RET_PAUSE:
                    self._kp = k
                    if _interrupt_state["signal"] is not None:
                        _check_interrupt()
                    return self._gl[k]
                return self._resume(self._steps, code)     # events, errors, the end
        if self._steps is None:
            self._need_paused()
        if n is None:
            h = float(m.grid[1] - m.grid[0]) if len(m.grid) > 1 else self.plan.scenario.step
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
        k = m.paused_k() + n
        # at or past the last grid point: finish (its instant is the run's last record)
        m.pause_k = k if k < self._last else math.inf
        return self._resume(self._steps, None)

    def _resume(self, steps, code):
        try:
            steps.send(code)
        except StopIteration as e:
            self._final, self._steps = e.value, None
        except BaseException as e:
            self._steps = None
            self._discard()
            raise _as_master_error(e) from None
        self._note_pause()
        return self.time

    def _note_pause(self):
        """Where a paused run stands, for advance's fast path (kernel runs)."""
        m = self._master
        if self._steps is not None and m is not None and m.kernel is not None:
            self._kp = m.paused_k()
            self._K, self._kptr = m.kernel.K, m.kernel.ptr
            self._advance_fn, self._gl = m.kernel.advance_fn, m.grid_list.list()
            from .fastcall import advance_to_fn
            from .kernel import KPlan
            self._fast_to = advance_to_fn()
            self._fn_addr = ctypes.cast(m.kernel.advance_fn, ctypes.c_void_p).value
            self._kstop_off = KPlan.k_stop.offset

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
            self._master.paused_set([(v, x)])
        except BaseException as e:
            self._steps = None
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
        st = self._master.paused_state()
        st["session"] = self._run_token
        self._states.append(st)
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
        self._master.paused_restore(st)
        return self.time

    def __repr__(self):
        if self._closed:
            return f"<Session {self.plan.scenario.name}: closed>"
        return f"<Session {self.plan.scenario.name}: " + (
            f"paused at t = {self.time:g} s>" if self._steps is not None else
            "run over>" if self._final is not None else "idle>")

    def result(self) -> Result:
        """What has been recorded so far; after the end, the run's Result."""
        self._need_open()
        if self._final is not None:
            return self._final
        self._need_paused()
        return self._master.partial_result()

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
        if self._steps is None:
            raise RuntimeError("the run is over (result() has it; reset() starts again)"
                               if self._final is not None else "no run started: call start()")

    def _close_steps(self):
        for st in getattr(self, "_states", []):
            if self._master is not None:
                self._master.free_state(st)
        self._states = []
        if getattr(self, "_steps", None) is not None:
            self._steps.close()
        self._steps = None

    def _discard(self):
        if self._master is not None:
            for st in self._states:
                self._master.free_state(st)
            self._states = []
            self._master.close()
        self._master = None

    def close(self):
        """Free the instances (fmi2Terminate, fmi2FreeInstance). The Session is then
        closed: every other call refuses with a RuntimeError (make a new Session)."""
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
