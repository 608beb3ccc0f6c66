"""The stepping algorithms behind one interface: how a run gets from start_time to stop_time.

    from cosim.master.stepping import select
    alg = select(plan, master)                  # the scenario's: fixed grid or adaptive
    alg = select(plan, wrt=ws, rtol=1e-8)       # the sensitivities (their own instances)
    r = alg.run(overrides)                      # one whole run: set-up, steps, result
    alg.start(overrides); alg.advance(10)       # or in pieces (where `alg.pausable`)
    alg.set(pairs); st = alg.state(); alg.restore(st); alg.result(); alg.stop(); alg.close()

Three implementations share the master's core (engine.Master: instances, wiring, event
iteration, records) and differ in how they step it:

* `FixedGrid` (here): the communication grid k*step, CVODE for the model-exchange part,
  compiled in kernel.c where it applies (engine "c"), else engine.py's reference loop; the
  only one that pauses before a grid point (Session.start/advance, cosim.gym).
* `adaptive.AdaptiveSteps`: error-controlled communication steps (step doubling,
  rollback), chosen by the scenario (`communication: adaptive`).
* `sensitivity.SensitivityRun`: the run with forward sensitivities, chosen by whoever asks
  for derivatives (Session.gradient, cosim grad, identify).

In libcosim's words (its `algorithm`: setup, initialize, do_step, state): `start` is setup
and initialisation, `advance` the steps, `state`/`restore` the state; `run` all of them.
`select` is the one place that chooses; Session and `Master.run` (run_plan, the kernel's
path) drive whatever it returns through the methods below and nothing else.
"""
from __future__ import annotations

import ctypes
import math
import time as _time

from .engine import MasterError
from .interrupt import _state as _interrupt_state
from .interrupt import check as _check_interrupt
from .kernel import RET_PAUSE as _RET_PAUSE


class SteppingAlgorithm:
    """The interface. `run` is a whole run; `start`, `advance`, `result` the same run in
    pieces; `set`, `state`, `restore` act on a paused run (pausable algorithms only).
    This base gives a one-piece algorithm its `start`/`advance`/`result` over its `run`."""

    name = "?"              # what stats and messages call it
    pausable = False        # can a run pause before a grid point
    not_pausable = "this algorithm runs a whole run in one piece: use run()"

    def run(self, overrides=None):
        """One whole run (its instances reset first when they ran before) and its result.
        `overrides`: {component: [(Var, value)]} replacing start values for this run."""
        raise NotImplementedError

    # -- a run in pieces --------------------------------------------------------------
    def start(self, overrides=None) -> None:
        """Begin a run; a pausable algorithm pauses before the first instant."""
        self._one_piece = (overrides,)
        self._done = None

    def advance(self, n=None) -> float:
        """On by n grid steps (None: to the end); returns the time reached."""
        if n is not None:
            raise ValueError(self.not_pausable)
        if getattr(self, "_one_piece", None) is None:
            raise RuntimeError("no run started: call start() first")
        (ov,), self._one_piece = self._one_piece, None
        self._done = self.run(ov)
        return self.time

    @property
    def paused(self) -> bool:
        """A run has begun and is not over."""
        return getattr(self, "_one_piece", None) is not None

    @property
    def done(self) -> bool:
        """A run begun by start() is over (result() is its result)."""
        return getattr(self, "_done", None) is not None

    @property
    def time(self) -> float:
        res = getattr(self, "_done", None)
        if res is None:
            if self.paused:
                return float(self.plan.scenario.start_time)
            raise RuntimeError("no run started: call start() first")
        t = res.stats.get("time_reached")
        return float(t if t is not None else (res.time[-1] if len(res.time) else 0.0))

    def result(self):
        if getattr(self, "_done", None) is None:
            raise RuntimeError(self.not_pausable if self.paused else
                               "no run started: call start() first")
        return self._done

    def set(self, pairs) -> None:
        raise ValueError(self.not_pausable)

    def state(self):
        raise ValueError(self.not_pausable)

    def restore(self, st) -> None:
        raise ValueError(self.not_pausable)

    def stop(self) -> None:
        """End a begun run (free what it holds); the instances stay open."""
        self._one_piece = None

    def close(self) -> None:
        """Free what the algorithm holds (and the instances it made itself)."""
        self.stop()


class MasterSteps(SteppingAlgorithm):
    """An algorithm on a Master's open instances (the Session's, or run_plan's own)."""

    def __init__(self, master):
        self.m = master
        self.plan = master.plan
        self.ran = False            # the instances ran before: the next run resets them

    def whole(self, wall0):
        """The run from set-up to its Result, on instances begun for it (overrides set,
        reset done); what Master.run calls too."""
        raise NotImplementedError

    def run(self, overrides=None):
        self.stop()
        self._done = None
        m = self.m
        wall0 = _time.perf_counter()
        m.overrides = overrides or {}
        m.events = []
        reset, self.ran = self.ran, True
        from .component import FMUCallError
        from .loops import LoopNotConverged
        try:
            if reset:
                m.reset_instances()
            return self.whole(wall0)
        except FMUCallError as e:
            raise MasterError(str(e)) from None
        except LoopNotConverged as e:
            raise MasterError(f"at t = {m.time_now():.9g} s: {e}") from None


class FixedGrid(MasterSteps):
    """The communication grid (engine.Master's loop, kernel.c's where compiled), whole or
    paused before any grid point."""

    name = "fixed-grid"
    pausable = True
    paused = False              # a plain attribute here (advance reads it every call)

    def __init__(self, master):
        super().__init__(master)
        self._gen = None            # a run in pieces: the fixed grid's generator
        self.paused = False         # == self._gen is not None
        self._final = None
        self._states: list = []     # state()s of this run, freed when it ends
        self._last = math.inf

    def whole(self, wall0):
        m = self.m
        m.pause_k = math.inf
        try:
            next(m.run_steps(wall0))
        except StopIteration as e:
            return e.value
        raise RuntimeError("a run paused without a pause point")   # pragma: no cover

    def run(self, overrides=None):
        self._final = None
        return super().run(overrides)

    # -- a run in pieces --------------------------------------------------------------
    def start(self, overrides=None) -> None:
        self.stop()
        self._final = None
        m = self.m
        m.pause_k = 0
        self._gen = m.steps(overrides, reset=self.ran)
        self._last = math.inf
        self.ran = self.paused = True
        try:
            next(self._gen)
        except StopIteration as e:          # pragma: no cover - a run has grid point 0
            self._final, self._gen, self.paused = e.value, None, False
            return
        except BaseException:
            self._gen, self.paused = None, False
            raise
        self._last = len(m.grid) - 1    # the grid exists once the run has begun
        self._note_pause()

    @property
    def done(self) -> bool:
        return self._gen is None and self._final is not None

    @property
    def grid(self):
        """The current run's communication grid (times)."""
        return self.m.grid

    @property
    def time(self) -> float:
        if self._gen is not None:
            return self.m.paused_t()
        if self._final is not None:
            return float(self._final.stats.get("time_reached", self.plan.scenario.stop_time))
        raise RuntimeError("no run started: call start() first")

    def advance(self, n=None) -> float:
        m = self.m
        if n is not None and m.kernel_paused:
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
                return self._resume(code)       # events, errors, the end
        if self._gen is None:
            raise RuntimeError("no run paused: call start() first")
        k = math.inf if n is None else m.paused_k() + n
        # at or past the last grid point: finish (its instant is the run's last record)
        m.pause_k = k if k < self._last else math.inf
        return self._resume(None)

    def _resume(self, code):
        try:
            self._gen.send(code)
        except StopIteration as e:
            self._final, self._gen, self.paused = e.value, None, False
        except BaseException:
            self._gen, self.paused = None, False
            raise
        self._note_pause()
        return self.time

    def _note_pause(self):
        """Where a paused run stands, for advance's fast path (kernel runs)."""
        m = self.m
        if self._gen is not None and m.kernel is not None:
            self._kp = m.paused_k()
            self._K, self._kptr = m.kernel.K, m.kernel.ptr
            self._advance_fn, self._gl = m.kernel.advance_fn, m.grid_list.list()
            from .fastcall import advance_to_fn
            from .kernel import KPlan
            self._fast_to = advance_to_fn()
            self._fn_addr = ctypes.cast(m.kernel.advance_fn, ctypes.c_void_p).value
            self._kstop_off = KPlan.k_stop.offset

    def result(self):
        if self._final is not None:
            return self._final
        if self._gen is None:
            raise RuntimeError("no run started: call start() first")
        return self.m.partial_result()

    def set(self, pairs) -> None:
        self.m.paused_set(pairs)

    def state(self):
        st = self.m.paused_state()
        self._states.append(st)
        return st

    def restore(self, st) -> None:
        self.m.paused_restore(st)

    def stop(self) -> None:
        for st in self._states:
            if self.m.comps:
                self.m.free_state(st)
        self._states = []
        if self._gen is not None:
            self._gen.close()
        self._gen, self.paused = None, False


def algorithm_for(plan, wrt=None) -> type:
    """Which algorithm runs `plan`: the sensitivities when derivatives are asked for (`wrt`),
    else the adaptive steps when the scenario chooses its communication steps, else the
    fixed grid."""
    if wrt is not None:
        from .sensitivity import SensitivityRun
        return SensitivityRun
    if plan.scenario.adaptive is not None:
        from .adaptive import AdaptiveSteps
        return AdaptiveSteps
    return FixedGrid


def select(plan, master=None, engine: str = "c", wrt=None, rtol=None, atol=None):
    """The algorithm for `plan` (algorithm_for), on `master`'s open instances; the
    sensitivities make their own instances when no master is given (`engine`, `rtol`,
    `atol` are theirs)."""
    cls = algorithm_for(plan, wrt)
    if wrt is not None:
        return cls(plan, wrt, rtol, atol, master=master, engine=engine)
    if master is None:
        raise ValueError("the fixed-grid and adaptive algorithms step a Master's instances: "
                         "give master=")
    return cls(master)

