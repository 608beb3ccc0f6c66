"""The co-simulation master: one coupled ODE for all model-exchange FMUs, CS FMUs on a grid.

Algorithm (FMI 2.0 call sequences, section 3.2.3 for ME and 4.2.4 for CS):

* set-up: instantiate, setupExperiment, start values, initialization mode, outputs
  propagated through the connections in dependency order, exit initialization mode, event
  iteration (fmi2NewDiscreteStates until no component needs more), continuous-time mode.
* continuous part: the states of every ME component are stacked into one vector
  integrated by CVODE (BDF: the coaxial loops are stiff). At each right-hand-side
  evaluation: fmi2SetTime / fmi2SetContinuousStates per component, then the outputs are
  propagated through the connections in the order of `graph.schedule`, then
  fmi2GetDerivatives. Event indicators of all components form CVODE's root function.
* events: state events (roots), time events (the FMUs' nextEventTime, signal breakpoints,
  scenario events), step events (fmi2CompletedIntegratorStep). The solver never steps
  over a time event (CVodeSetStopTime). At an event every ME component enters event mode,
  the scenario's `set` values are applied, the event iteration runs with propagation
  between iterations, the states are read back and CVODE restarts.
* co-simulation components are stepped at their communication points with inputs taken
  from the values at that instant; their outputs after fmi2DoStep(t, h) are held over
  [t, t+h) by the continuous part (a zero-order hold, as a sampled controller acts). A
  change of held outputs is a discontinuity for the ME part: event iteration and restart.
* signals, records and the divergence check use exact times; records are on the
  communication grid k*step, event instants are listed separately in `Result.events`.
"""
from __future__ import annotations

import bisect
import ctypes
import math
import re
import sys
import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import interrupt
from .plan import Plan
from ..scenario.signals import Constant
from .component import Component, FMUCallError, ptr
from .cvode import CV_ROOT_RETURN, Cvode, CVodeError, _nv_data
from .loops import LOOP_STATS, LoopNotConverged, LoopSolver

DIVERGED = 1e8      # |state| beyond this: the run is stopped and marked diverged
# An event indicator within this of zero at a (re)start is moved clearly into its domain
# (FMI 2.0: z > 0 or z <= 0), so that leaving it is seen; CVODE ignores a root function that
# starts at zero (a cart left exactly at its end stop would otherwise leave the rail unseen).
Z_EPS = 1e-10


MAX_EVENTS = 2_000_000     # events per run: past it the run stops (an unbounded loop otherwise)
EVENTS_NOTED = 10_000      # a run with more time events known ahead says so before it starts



def _checker(c, field):
    """c.check naming the call of a kernel field in the component's own FMI version
    (fmi2GetDerivatives, fmi3GetContinuousStateDerivatives, fmiGetDerivatives)."""
    name = c.call_name(field)
    return lambda status, _what: c.check(status, name)

class MasterError(RuntimeError):
    """A run-time failure (an FMU call failed, the solver gave up)."""


@dataclass
class Result:
    """The recorded run. `signals[label]` are arrays over `time`, in the FMU's (or signal's)
    unit, `units[label]` that unit. `events` lists (time, what) for every event instant."""
    name: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[tuple[float, str]] = field(default_factory=list)
    diverged_at: float | None = None
    failure: str | None = None
    stats: dict = field(default_factory=dict)
    metrics: list = field(default_factory=list)       # filled by cosim.analysis
    verdicts: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(v.get("holds") for v in self.verdicts)


ENGINES = ("c", "python")


class Master:
    """One scenario's FMU instances and the algorithm. `engine`: "c" runs the stretches
    between events in the compiled kernel (kernel.c) where it applies, "python" the
    reference implementation below; both give the same numbers."""

    def __init__(self, plan: Plan, progress: bool | None = None, engine: str = "c"):
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, not {engine!r}")
        self.plan = plan
        self.sc = plan.scenario
        self.progress = sys.stderr.isatty() if progress is None else progress
        self.comps: dict[str, Component] = {}
        self.events: list[tuple[float, str]] = []
        self.engine = engine
        self.kernel = None
        self.kernel_reason = "engine python requested" if engine == "python" else None
        self.overrides: dict[str, list] = {}    # per run: component -> [(Var, value)]
        self.signals = dict(self.sc.signals)     # a Session may swap one for a run

    # ------------------------------------------------------------------ set-up ----------
    def _instantiate(self):
        for name, cp in self.plan.components.items():
            try:
                self.comps[name] = Component(name, cp.path, cp.md, cp.interface)
            except FMUCallError as e:
                raise MasterError(str(e)) from None
        self.me = [self.comps[c.name] for c in self.plan.me]
        self.cs = [self.comps[c.name] for c in self.plan.cs]
        self.cs_step = {c.name: c.step for c in self.plan.cs}

    def _wire(self):
        """Slots of the value vector V, vectorised readers/writers, the two schedules.

        Every connected output has a slot in V (float64; Integer, Boolean and Enumeration
        values are exact there) or, for a String, in S. Each get/set action is split per
        type and uses that type's accessor. Set actions on discrete inputs of ME components
        (Link.dst_discrete) run only in initialisation and event mode, never in a
        right-hand side (rhs_ops) or another continuous-time propagation (comm_ops).
        CS outputs are read into V only at initialisation (full_ops) and at their own
        communication points, after the inputs of that instant were set (comm_ops, in
        schedule order): V holds that sample over the step (the zero-order hold the ME part
        and the other CS components see, and what the CSV records), so right-hand sides
        (rhs_ops) and event iterations (event_ops) leave them alone."""
        plan = self.plan
        actions = plan.schedule()
        self._has_loops = any(a.kind == "loop" for a in actions)
        slot = {}
        n = 0
        for a in _flat(actions):
            if a.kind == "get":
                for type_, keys in _by_type(a.vrs):
                    for key in keys if type_ != "String" else ():
                        slot[(a.comp, key)] = n
                        n += 1
        self.sig_slots = {}
        for ln in plan.links:
            if ln.signal is not None and ln.signal not in self.sig_slots:
                w = self.signals[ln.signal].width
                self.sig_slots[ln.signal] = (n, w)
                n += w
        self.V = np.zeros(max(n, 1))
        self.S: dict[tuple, str] = {}     # String outputs by (comp, key)
        self.slot = slot
        self._by_dst = {(ln.dst_comp, ln.dst_key): ln for ln in plan.links}
        self.full_ops, self.rhs_ops, self.comm_ops = [], [], []
        self.event_ops = []
        self._loop_solvers, self.loop_stats = [], dict(LOOP_STATS)
        self._comm_cache: dict[tuple, list] = {}
        self._loop_cache: dict[tuple, object] = {}
        self._loop_recs: list[list] = []        # each loop's member records (kernel.py)
        # the same actions as plain data, for the compiled kernel (Real, continuous only)
        self._op_specs, self.kernel_blocker = [], None
        for a in actions:
            if a.kind == "loop":
                recs = [r for m in a.members for r in self._action_ops(m)]
                self._loop_recs.append(recs)
                self._op_specs.append(("loop", [r["spec"] for r in recs], self._loop_names(recs),
                                       len(self._loop_recs) - 1))
                self.full_ops.append(self._loop_op(recs, lambda r: True))
                self.event_ops.append(self._loop_op(recs, lambda r: not r["cs_get"]))
                self.rhs_ops.append(self._loop_op(
                    recs, lambda r: r["iface"] == "me" and not r["discrete"]))
                self.comm_ops.append((recs, "loop"))
                continue
            for r in self._action_ops(a):
                self._op_specs.append(r["spec"])
                fn = r["fn"]
                self.full_ops.append(fn)
                if r["cs_get"]:
                    # read at its communication points only, after its inputs were set
                    self.comm_ops.append((fn, a.comp))
                    continue
                if not r["discrete"]:
                    self.comm_ops.append((fn, None))
                self.event_ops.append(fn)
                if not r["discrete"] and r["iface"] == "me":
                    self.rhs_ops.append(fn)
        self._op_specs = [x for x in self._op_specs if x is not None]
        self._wire_signals()
        # states, derivatives, event indicators
        self.NX = sum(c.nx for c in self.me)
        self.NZ = sum(c.nz for c in self.me)
        self.X = np.zeros(max(self.NX, 1))
        self.DX = np.zeros(max(self.NX, 1))
        self.Z = np.zeros(max(self.NZ, 1))
        self.zoff = np.zeros(max(self.NZ, 1))
        ox = oz = 0
        self._set_x, self._get_x, self._get_dx, self._get_z, self._set_t = [], [], [], [], []
        for c in self.me:
            self._set_t.append((c._setTime, c.c, _checker(c, "setTime")))
            if c.nx:
                self._set_x.append((c._setX, c.c, ptr(self.X, ox), c.nx, _checker(c, "setX")))
                self._get_x.append((c._getX, c.c, ptr(self.X, ox), c.nx, _checker(c, "getX")))
                self._get_dx.append((c._getDx, c.c, ptr(self.DX, ox), c.nx,
                                     _checker(c, "getDx")))
                ox += c.nx
            if c.nz:
                self._get_z.append((c._getZ, c.c, ptr(self.Z, oz), c.nz, _checker(c, "getZ")))
                oz += c.nz
        self._zero = np.zeros(1)
        self._zero8 = self._zero.ctypes.data
        self._xaddr = self.X.ctypes.data
        self._dxaddr = self.DX.ctypes.data
        self._zaddr = self.Z.ctypes.data

    def _comm_ops_for(self, due):
        """The propagation at a communication point where the CS components `due` (names)
        are sampled (cached per set of names)."""
        key = tuple(due)
        ops = self._comm_cache.get(key)
        if ops is None:
            names = set(key)
            ops = self._comm_cache[key] = [
                self._loop_op(f, lambda r, names=names: not r["discrete"] and (
                    not r["cs_get"] or r["comp"] in names)) if cn == "loop" else f
                for f, cn in self.comm_ops if cn in (None, "loop") or cn in names]
        return ops

    def _action_ops(self, a):
        """The get/set operations of one action, one per type (and, for sets, per discrete
        flag), each with what decides where it runs and its plain-data spec for the kernel."""
        comp, by_dst = self.comps[a.comp], self._by_dst
        groups = _by_type(a.vrs) if a.kind == "get" else [
            (t, ks, d) for (t, d), ks in _by_type(
                a.vrs, lambda k: (k[0], by_dst[(a.comp, k)].dst_discrete))]
        out = []
        for type_, keys, *disc in groups:
            vrs = [k[1] for k in keys]
            if a.kind == "get":
                fn = self._getter(comp, a.comp, type_, keys, vrs)
            else:
                fn = self._setter(comp, type_, [by_dst[(a.comp, k)] for k in keys], vrs)
            discrete = bool(disc and disc[0])
            spec = None
            if type_ != "Real" or discrete:
                self.kernel_blocker = (f"{a.comp} has {type_} {'inputs' if a.kind == 'set' else 'outputs'} "
                                       "connected" if type_ != "Real" else
                                       f"{a.comp} has discrete inputs (set at events only)")
            elif a.kind == "get":
                spec = ("get", a.comp, vrs, self.slot[(a.comp, keys[0])])
            else:
                lns = [by_dst[(a.comp, k)] for k in keys]
                spec = ("set", a.comp, vrs, [
                    self.slot[(ln.src_comp, ln.src_key)] if ln.signal is None
                    else self.sig_slots[ln.signal][0] + ln.index for ln in lns],
                    [ln.gain for ln in lns], [ln.offset for ln in lns])
            out.append({"fn": fn, "kind": a.kind, "comp": a.comp, "iface": comp.interface,
                        "discrete": discrete, "cs_get": a.kind == "get" and comp.interface == "cs",
                        "keys": keys, "spec": spec})
        return out

    def _loop_names(self, recs):
        """Labels of a loop's unknowns (its outputs), in slot order."""
        names = {}
        for cp in self.plan.components.values():
            for v in cp.vars.values():
                names[(cp.name, v.key)] = f"{cp.name}.{v.name}"
        return [names[(r["comp"], k)] for r in recs if r["kind"] == "get" for k in r["keys"]]

    def _loop_op(self, recs, keep):
        """The operation that solves a loop in one context: its members for which `keep`
        holds; without outputs left it is only the sets (nothing to iterate). One object per
        loop and set of members, whichever context asks (its kept Jacobian is shared by
        every context that solves the same equations, and by the kernel's loop)."""
        key = (id(recs), tuple(i for i, r in enumerate(recs) if keep(r)))
        got = self._loop_cache.get(key)
        if got is None:
            got = self._loop_cache[key] = self._make_loop_op([recs[i] for i in key[1]])
        return got

    def _make_loop_op(self, recs):
        sets = [r["fn"] for r in recs if r["kind"] == "set"]
        gets = [r for r in recs if r["kind"] == "get"]
        if not gets:
            return _sequence(sets)
        slots = [self.slot[(r["comp"], k)] for r in gets for k in r["keys"]]
        sc = self.sc.solver
        solver = LoopSolver(self.V, slots, sets, [r["fn"] for r in gets], self._loop_names(gets),
                            sc.loop_tol, sc.loop_max_iter, self.loop_stats)
        spec = self._loop_directional(recs, slots) if sc.loop_jacobian == "auto" else None
        if spec is not None:
            solver.use_directional(spec, [
                (self.comps[comp].directional_column(outs, known), rows, gain, j)
                for comp, known, gain, j, outs, rows in spec])
        self._loop_solvers.append(solver)
        return solver

    def _loop_directional(self, recs, slots):
        """The loop Jacobian from the FMUs' directional derivatives, as plain data (the
        kernel's loop reads the same list): one entry per loop input fed by an unknown,
        (component, its known value reference, the link's gain, the unknown's column, the
        component's unknown value references, their rows). None where a member does not
        provide fmi2GetDirectionalDerivative (or, FMI 3.0, an unknown is part of an array):
        the loop then takes forward differences."""
        col = {s: j for j, s in enumerate(slots)}
        outs: dict[str, tuple[list, list]] = {}
        row = 0
        for r in recs:
            if r["kind"] == "get":
                for k in r["keys"]:
                    o = outs.setdefault(r["comp"], ([], []))
                    o[0].append(k[1])
                    o[1].append(row)
                    row += 1
        entries = []
        for r in recs:
            if r["kind"] != "set" or r["comp"] not in outs:
                continue          # a member whose outputs are held here: no derivative enters
            for k in r["keys"]:
                ln = self._by_dst[(r["comp"], k)]
                j = None if ln.signal is not None else col.get(self.slot[(ln.src_comp, ln.src_key)])
                if j is not None:
                    entries.append((r["comp"], k[1], float(ln.gain), j))
        spec = []
        for comp in {e[0] for e in entries}:
            c = self.comps[comp]
            if not c.provides_directional():
                return None
        for comp, vr, gain, j in entries:
            c = self.comps[comp]
            known, unknowns = c.directional_vrs([vr]), c.directional_vrs(outs[comp][0])
            if known is None or unknowns is None:
                return None
            spec.append((comp, known[0], gain, j, unknowns, list(outs[comp][1])))
        return spec

    def _wire_signals(self):
        # constant signals are written into V once, here; the others at every evaluation
        self.signals_used = []
        for s, (a, w) in self.sig_slots.items():
            sig = self.signals[s]
            if isinstance(sig, Constant):
                self.V[a:a + w] = sig(self.sc.start_time)
            else:
                self.signals_used.append((sig, a, w))
        # in a right-hand side only the signals feeding model-exchange inputs matter
        me_names = {c.name for c in self.me}
        to_me = {ln.signal for ln in self.plan.links if ln.signal and ln.dst_comp in me_names}
        self.signals_rhs = [x for x in self.signals_used if x[0].name in to_me]

    def use_signals(self, signals: dict):
        """Run with these Signal objects (name -> Signal, same width and unit as the plan's)
        from the next run on; rewires only what depends on signals."""
        if all(self.signals[k] is v for k, v in signals.items()):
            return
        self.signals.update(signals)
        self._wire_signals()
        self._recorders()
        if self.engine == "c" and not (self.kernel_blocker or self.rec_strings):
            from .kernel import Kernel, KernelUnavailable
            try:
                if self.kernel is not None:
                    self.kernel.rewire_signals()
                else:
                    self.kernel = Kernel(self)
                self.kernel_reason = None
            except KernelUnavailable as e:
                self.kernel, self.kernel_reason = None, str(e)

    def _getter(self, comp, name, type_, keys, vrs):
        if type_ == "String":
            rd, S = comp.string_reader(vrs), self.S

            def get_str():
                for k, x in zip(keys, rd()):
                    S[(name, k)] = x
            return get_str
        # slots of one action and type are consecutive (assigned in this order)
        return comp.typed_reader(type_, vrs, self.V, self.slot[(name, keys[0])])

    def _setter(self, comp, type_, lns, vrs):
        V = self.V
        if type_ == "String":
            wr, S = comp.string_writer(vrs), self.S
            src = [(ln.src_comp, ln.src_key) for ln in lns]
            return lambda: wr([S.get(k, "") for k in src])
        idx = np.array([self.slot[(ln.src_comp, ln.src_key)] if ln.signal is None
                        else self.sig_slots[ln.signal][0] + ln.index for ln in lns])
        gains = np.array([ln.gain for ln in lns])
        offsets = np.array([ln.offset for ln in lns])
        buf = np.zeros(len(vrs))
        write = comp.typed_writer(type_, vrs, buf)
        if np.any(offsets != 0.0):      # an SSP LinearTransformation: gain * v + offset
            def op_fn(idx=idx, buf=buf, gains=gains, offsets=offsets, write=write):
                np.multiply(V[idx], gains, out=buf)
                buf += offsets
                write()
        elif np.all(gains == 1.0):
            def op_fn(idx=idx, buf=buf, write=write):
                V.take(idx, out=buf)
                write()
        else:
            def op_fn(idx=idx, buf=buf, gains=gains, write=write):
                np.multiply(V[idx], gains, out=buf)
                write()
        return op_fn

    # --------------------------------------------------------- evaluation primitives ---
    def _put_state(self, t):
        for f, c, chk in self._set_t:
            s = f(c, t)
            if s > 1:
                chk(s, "setTime")
        for f, c, p, n, chk in self._set_x:
            s = f(c, p, n)
            if s > 1:
                chk(s, "setX")

    def _signals(self, t, used=None):
        used = self.signals_used if used is None else used
        left = t >= self.seg_end
        V = self.V
        for s, a, w in used:
            V[a:a + w] = s.left(t) if left else s(t)

    def _propagate(self, t, ops):
        self._signals(t)
        for op in ops:
            op()

    def _rhs(self, t, y, ydot, _):
        try:
            ctypes.memmove(self._xaddr, _nv_data(y), self.nx8)
            self._put_state(t)
            self._signals(t, self.signals_rhs)
            for op in self.rhs_ops:
                op()
            for f, c, p, n, chk in self._get_dx:
                s = f(c, p, n)
                if s > 1:
                    chk(s, "getDx")
            if self.NX:
                ctypes.memmove(_nv_data(ydot), self._dxaddr, self.nx8)
            else:       # no continuous state: CVODE integrates one dummy state, x' = 0
                ctypes.memmove(_nv_data(ydot), self._zero8, 8)
            self.n_rhs += 1
            return 0
        except Exception as e:      # never raise through C; report after CVODE returns
            self.callback_error = e
            return -1

    def _root(self, t, y, gout, _):
        try:
            ctypes.memmove(self._xaddr, _nv_data(y), self.nx8)
            self._put_state(t)
            self._propagate(t, self.rhs_ops)
            self._read_z()
            np.add(self.Z, self.zoff, out=self.Z)
            ctypes.memmove(gout, self._zaddr, 8 * self.NZ)
            return 0
        except Exception as e:
            self.callback_error = e
            return -1

    def _read_z(self):
        for f, c, p, n, chk in self._get_z:
            s = f(c, p, n)
            if s > 1:
                chk(s, "getZ")

    def _set_domains(self, t):
        """Offsets of the event indicators for the segment starting now (see Z_EPS)."""
        if not self.NZ:
            return
        self._put_state(t)
        self._propagate(t, self.rhs_ops)
        self._read_z()
        z = self.Z[: self.NZ]
        self.zoff[: self.NZ] = np.where((z <= 0) & (z > -Z_EPS), -Z_EPS,
                                        np.where((z > 0) & (z < Z_EPS), Z_EPS, 0.0))

    def _read_x(self):
        for f, c, p, n, chk in self._get_x:
            s = f(c, p, n)
            if s > 1:
                chk(s, "getX")

    # ------------------------------------------------------------------- events --------
    def _apply_due_sets(self, t, pending_sets, tol_t):
        """Co-simulation-only runs: apply the scenario events due at grid time t (the first grid
        point at or after them), popping them from the sorted `pending_sets`."""
        due = []
        while pending_sets and pending_sets[0][0] <= t + tol_t:
            due += pending_sets.pop(0)[1]
            self.events.append((t, "scenario event"))
        if due:
            self._apply_sets(due)
            self._propagate(t, self.full_ops)

    def _apply_sets(self, sets):
        for a in sets:
            try:
                self.comps[a.var.comp].set_values([(a.var, a.value)])
            except FMUCallError as e:
                raise MasterError(f"setting {a.text} = {a.value:g}: {e}") from None

    def _event_iteration(self, t, sets=(), initial=False):
        """Event mode for all ME components (the standard's event iteration)."""
        if not initial:
            for c in self.me:
                c.enter_event_mode()
        self._apply_sets(sets)
        self._propagate(t, self.event_ops)
        self._changed = False
        for _ in range(100):
            more = False
            for c in self.me:
                needed, term, changed, nxt = c.new_discrete_states()
                self._changed |= changed
                self.next_event[c.name] = nxt
                if term:
                    self._terminate(t, f"{c.name} asked to terminate at t = {t:.9g} s "
                                    f"({c.NEW_DISCRETE}: terminateSimulation)")
                more |= needed
            self._propagate(t, self.event_ops)
            if not more:
                break
        else:
            raise MasterError(f"event iteration at t = {t:.9g} s did not converge in 100 rounds")
        for c in self.me:
            c.enter_continuous_mode()
        self._read_x()

    def _cs_restart(self, t, solver, me_slots, me_strs):
        """After the CS outputs were sampled at t: restart the ME part only if one it reads
        changed (bit for bit) since its last restart."""
        held_s = [self.S.get(x) for x in me_strs]
        if np.array_equal(self.V[me_slots], self._held_me, equal_nan=True) and \
                held_s == self._held_me_s:
            return False
        self._held_me[:] = self.V[me_slots]       # in place: the kernel shares this array
        self._held_me_s = held_s
        self._event_iteration(t)
        solver.reinit(t, self.X[: self.NX] if self.NX else [0.0])
        self._set_domains(t)
        return True

    def _last_sample(self, k, t, rec_i, is_rec, grid, tol_t):
        """A run an FMU ended keeps its last valid sample: the instant where it stands
        (grid point k) is recorded even off the record grid. Both engines record it when
        they get there after the end (the top of the loop); a CS FMU that ended at the start
        of its step (fmi2Discard, lastSuccessfulTime = t_k) is recorded here."""
        n_grid = int(np.count_nonzero(is_rec[: k + 1]))
        if rec_i == n_grid and not is_rec[k] and abs(t - grid[k]) <= tol_t:
            self._record(rec_i, t)
            rec_i += 1
        if rec_i > n_grid:
            self._final_k = k
        return rec_i

    def _ends_at(self, t_next, tol_t):
        """A CS FMU that ended the run in its step to t_next reached it (fmi2Terminated with
        lastSuccessfulTime = t_next): the run goes on to t_next for its last valid sample."""
        return self.terminated_at is not None and abs(self.terminated_at - t_next) <= tol_t

    def _terminate(self, t, why):
        """An FMU ended the simulation (FMI 2.0: ME terminateSimulation, CS fmi2Discard with
        fmi2Terminated): a clean end, not a failure; results stop at t."""
        if self.terminated is None:
            self.terminated, self.terminated_at = why, t

    # --------------------------------------------------------------------- run ---------
    def run(self) -> Result:
        """One run from instantiation to freeInstance."""
        wall0 = _time.perf_counter()
        self.t_reached = 0.0
        try:
            self.open()
            return self._run(wall0)
        except FMUCallError as e:
            err = MasterError(str(e))
            err.time_reached = self._time_now()
            raise err from None
        except MasterError as e:
            e.time_reached = self._time_now()
            raise
        except LoopNotConverged as e:
            err = MasterError(f"at t = {self._time_now():.9g} s: {e}")
            err.time_reached = self._time_now()
            raise err from None
        finally:
            self.close()

    def _time_now(self) -> float:
        """How far the run got (for a failure's message and JSON)."""
        k = getattr(self, "kernel", None)
        return float(k.K.t) if k is not None and getattr(k, "K", None) is not None \
            else self.t_reached

    def open(self):
        """Instantiate every component and wire the plan (once per Master)."""
        try:
            self._instantiate()
        except BaseException:
            self.close()
            raise
        self._wire()
        self._recorders()
        if self.engine == "c" and (self.kernel_blocker or self.rec_strings):
            # typed links, discrete inputs and String records are the Python engine's
            self.kernel_reason = self.kernel_blocker or "String variables recorded"
        elif self.engine == "c":
            from .kernel import Kernel, KernelUnavailable
            try:
                self.kernel = Kernel(self)
            except KernelUnavailable as e:
                self.kernel, self.kernel_reason = None, str(e)

    def close(self):
        for c in self.comps.values():
            c.terminate()
        self.comps = {}
        self.kernel = None

    def reset_instances(self):
        """fmi2Reset on every instance: the state fmi2Instantiate left (a Session's runs
        after the first start from here)."""
        for c in self.comps.values():
            c.reset()

    def _init(self):
        sc = self.sc
        self.seg_end = math.inf
        self.next_event = {}
        self.terminated = self.terminated_at = None
        self._final_k = None
        self._kernel_paused = False
        for ls in self._loop_solvers:
            ls.reset()
        self.loop_stats.update(LOOP_STATS)
        for name, cp in self.plan.components.items():
            c = self.comps[name]
            tol = None      # a CS FMU integrates with its own documented default tolerance
            c.setup(sc.start_time, sc.stop_time, tol)
            starts = _with_overrides(cp.start_values, self.overrides.get(name, ()))
            if starts:
                try:
                    c.set_values(starts, what=f"start value: {c.API}Set")
                except FMUCallError as e:
                    raise _start_refused(self.plan, cp, starts, e) from None
        for c in self.comps.values():
            c.enter_init()
        t0 = sc.start_time
        self._propagate(t0, self.full_ops)
        self._propagate(t0, self.full_ops)   # twice: values settle through CS outputs too
        for c in self.comps.values():
            c.exit_init()
        if self.me:
            self._event_iteration(t0, initial=True)
        else:
            self._propagate(t0, self.full_ops)

    def _recorders(self):
        """Readers of the recorded variables, each with its type's accessor. Outputs of ME
        components already in V are copied, and so are CS outputs in V that wait for no
        input (Plan.reads_before_inputs); other CS outputs are read from the FMU after the
        inputs of the instant were set (see the ordering rule in README.md)."""
        rec = self.plan.record
        self.rec_labels = [r.label for r in rec]
        self.rec_units = {r.label: r.unit for r in rec}
        n = len(rec)
        self.row = np.zeros(max(n, 1))
        ops = []
        by_comp: dict[str, list] = {}
        for i, r in enumerate(rec):
            if r.var is not None:
                by_comp.setdefault(r.comp, []).append((i, r.var))
        me = {c.name for c in self.me}
        if self.sc.order == "jacobi":   # CS outputs as sampled, before the inputs of t were set
            me |= {c.name for c in self.cs}
        from_v = [(i, self.slot[(comp, v.key)]) for comp, items in by_comp.items()
                  for i, v in items if (comp, v.key) in self.slot and (
                      comp in me or self.plan.reads_before_inputs(comp, v.key))]
        if from_v:
            ri = np.array([a for a, _ in from_v])
            vi = np.array([b for _, b in from_v])
            V, row = self.V, self.row
            ops.append(lambda: row.__setitem__(ri, V[vi]))
        in_v = {i for i, _ in from_v}
        self.rec_strings = []
        for comp, items in by_comp.items():
            c = self.comps[comp]
            todo = [(i, v) for i, v in items if i not in in_v]
            for type_, group in _by_type(todo, lambda iv: iv[1].type):
                idx = np.array([i for i, _ in group])
                vrs = [v.vr for _, v in group]
                if type_ == "String":
                    self.rec_strings.append((list(idx), c.string_reader(vrs)))
                elif np.all(np.diff(idx) == 1):     # contiguous: read straight into the row
                    ops.append(c.typed_reader(type_, vrs, self.row, int(idx[0])))
                else:
                    buf = np.zeros(len(group))
                    rd = c.typed_reader(type_, vrs, buf)
                    ops.append(lambda rd=rd, buf=buf, idx=idx: (rd(), self.row.__setitem__(idx, buf)))
        sigs = [(i, self.signals[r.signal], r.index) for i, r in enumerate(rec)
                if r.signal is not None]
        self.rec_ops, self.rec_sigs = ops, sigs

    def _record(self, k, t):
        for op in self.rec_ops:
            op()
        for i, s, j in self.rec_sigs:
            self.row[i] = s(t)[j]
        self.data[k] = self.row[: len(self.rec_labels)]
        for idx, rd in self.rec_strings:
            for i, x in zip(idx, rd()):
                self.str_data[i].append(x)

    def _run(self, wall0) -> Result:
        """One whole run, by the plan's stepping algorithm (stepping.select: the fixed grid
        below, or adaptive.py's steps)."""
        from .stepping import select
        return select(self.plan, self).whole(wall0)

    def steps(self, overrides=None, reset=True):
        """The run as a generator (Session.start/advance): it pauses at the top of grid
        point k whenever k >= self._pause_k (before anything of that instant happens: inputs
        set then act at t_k) and returns the Result when the run is over."""
        self.overrides = overrides or {}
        self.events = []
        if reset:
            self.reset_instances()
        return self._run_steps(_time.perf_counter())

    def progress_line(self, t) -> str:
        """'  name: t = 2.500 / 10 s (25 %, about 6 s left)': the time left from the pace so
        far (shown on a terminal only, every 2 s)."""
        stop = self.sc.stop_time
        spent = _time.perf_counter() - getattr(self, "_wall0", _time.perf_counter())
        left = spent * (stop - t) / t if t > 0 else math.inf
        eta = f", about {left:.0f} s left" if math.isfinite(left) else ""
        return f"  {self.sc.name}: t = {t:.3f} / {stop:g} s ({100 * t / stop:.0f} %{eta})"

    # ---------------------------------------------------- a paused run (Session) ------
    def paused_k(self) -> int:
        """The grid index the run is paused before."""
        if self._kernel_paused:
            return int(self.kernel.K.k)
        return self._at[0]

    def paused_t(self) -> float:
        if self._kernel_paused:
            return float(self.kernel.K.t)
        return self._at[1]

    def _sync_kernel(self):
        """Before Python acts on a paused kernel run: its fields into the Master (the
        kernel then takes them back when it resumes)."""
        if self._kernel_paused:
            K = self.kernel.K
            self.kernel.to_py()
            self._at = (int(K.k), float(K.t), int(K.rec_i))
            self._kernel_paused = False

    def paused_set(self, pairs, what="set by the session"):
        self._sync_kernel()
        """Set (Var, value) pairs at the instant the run is paused at. Model-exchange
        variables change in an event iteration (a discontinuity: the solver restarts), as a
        scenario event does; co-simulation ones are set now and act from this instant."""
        k, t, _ = self._at
        me = [(v, x) for v, x in pairs if self.comps[v.comp].interface == "me"]
        cs = [(v, x) for v, x in pairs if self.comps[v.comp].interface == "cs"]
        for v, x in cs:
            self.comps[v.comp].set_values([(v, x)])
        if me:
            from .plan import SetAction
            acts = [SetAction(v, x, f"{v.comp}.{v.name}") for v, x in me]
            self._handle_time_event(t, acts, self._solver, what)
        if cs and not self.me:
            self._propagate(t, self.full_ops)

    def partial_result(self) -> Result:
        """What a paused run has recorded so far (the instants before the pause)."""
        self._sync_kernel()
        k, t, rec_i = self._at
        times = self._rec_times[:rec_i].copy()
        signals = {lab: self.data[:rec_i, i].copy() for i, lab in enumerate(self.rec_labels)}
        for i, vals in self.str_data.items():
            col = np.full(rec_i, "", dtype=object)
            col[: min(len(vals), rec_i)] = vals[:rec_i]
            signals[self.rec_labels[i]] = col
        stats = {"time_reached": t, "events": len(self.events), "paused": True,
                 "engine": "c" if self.kernel is not None else "python"}
        return Result(self.sc.name, times, signals, self.rec_units, list(self.events),
                      None, None, stats)

    def paused_state(self):
        """Everything a paused run depends on: every FMU's state and the master's own."""
        self._sync_kernel()
        fmus = {}
        try:
            for name, c in self.comps.items():
                fmus[name] = c.get_state()
        except BaseException:
            for name, st in fmus.items():
                self.comps[name].free_state(st)
            raise
        k, t, rec_i = self._at
        return {"fmus": fmus, "at": self._at, "V": self.V.copy(), "S": dict(self.S),
                "X": self.X.copy(), "held": self._held_me.copy(),
                "held_s": list(self._held_me_s), "events": len(self.events),
                "str": {i: len(v) for i, v in self.str_data.items()},
                "next_event": dict(self.next_event), "terminated": (self.terminated,
                                                                    self.terminated_at),
                "pending": [(te, list(a)) for te, a in self._pending_sets],
                "zoff": self.zoff.copy()}

    def paused_restore(self, st):
        self._sync_kernel()
        k, t, rec_i = st["at"]
        for name, c in self.comps.items():
            c.set_state(st["fmus"][name])
        self.V[:] = st["V"]
        self.S.clear()
        self.S.update(st["S"])
        self.X[:] = st["X"]
        self._held_me[:] = st["held"]
        self._held_me_s = list(st["held_s"])
        del self.events[st["events"]:]
        for i, n in st["str"].items():
            del self.str_data[i][n:]
        self.data[rec_i:] = np.nan
        self.next_event.clear()
        self.next_event.update(st["next_event"])
        self.terminated, self.terminated_at = st["terminated"]
        self._pending_sets[:] = [(te, list(a)) for te, a in st["pending"]]
        self.zoff[:] = st["zoff"]
        self._at = (k, t, rec_i)
        self._hard_cache = None
        self.seg_end = math.inf
        if self._solver is not None:        # the ME part restarts here, as after an event
            self._solver.reinit(t, self.X[: self.NX] if self.NX else [0.0])
            self._set_domains(t)
        if self.kernel is not None:
            K = self.kernel.K
            K.hard_valid, K.terminated = 0, int(bool(self.terminated))
            K.next_pending = self._pending_sets[0][0] if (
                self._pending_sets and not self.me) else math.inf

    def free_state(self, st):
        for name, h in st.get("fmus", {}).items():
            if name in self.comps:
                self.comps[name].free_state(h)
        st["fmus"] = {}

    def _run_steps(self, wall0):
        """The fixed grid's run (stepping.FixedGrid drives it): a generator that pauses
        before grid point k >= self._pause_k and returns the Result."""
        self._wall0 = wall0
        sc, plan = self.sc, self.plan
        step, stop = sc.step, sc.stop_time
        rstep = sc.record_step or step
        rec_every = max(1, int(round(rstep / step)))
        if not self.plan.cs:
            # model exchange only: the solver needs to stop only where samples are recorded
            step, rec_every = rstep, 1
        grid, rec_k, gl, is_rec = self._grid(step, stop, rec_every, sc.start_time)
        self.grid, self._rec_k, self._gl = grid, rec_k, gl
        tol_t = 1e-9 * step
        self.data = np.full((len(rec_k), len(self.rec_labels)), np.nan)
        self.str_data = {i: [] for idx, _ in self.rec_strings for i in idx}
        self._reset_counters()
        self._init()
        # time events known in advance: scenario events, signal breakpoints feeding ME inputs
        sets_at: dict[float, list] = {}
        for t_e, acts, _ in plan.events:
            sets_at.setdefault(t_e, []).extend(acts)
        me_names = {c.name for c in self.me}
        breaks = set()
        for ln in plan.links:
            if ln.signal is not None and ln.dst_comp in me_names:
                breaks.update(b for b in self.signals[ln.signal].breakpoints
                              if sc.start_time < b <= stop)
        static_times = sorted(set(sets_at) | breaks)
        if len(static_times) > EVENTS_NOTED and self.progress:
            # an event storm announced before it starts (each one a solver restart)
            print(f"  {sc.name}: {len(static_times)} time events ahead (signal breakpoints "
                  "and scenario events; each restarts the solver)", file=sys.stderr, flush=True)
        # every how many communication steps each CS component steps
        cs_due = {c.name: max(1, int(round(self.cs_step[c.name] / step))) for c in self.cs}
        solver = None
        if self.me:
            y0 = self.X[: self.NX].copy() if self.NX else np.zeros(1)   # dummy state if none
            atol = self._abstol()
            method = "adams" if sc.solver.method == "cvode-adams" else "bdf"
            n = max(self.NX, 1)
            if self.NX == 0:
                self.nx8 = 0
            if self.kernel is not None:      # CVODE calls the kernel's C functions directly
                rhs, root, ud = self.kernel.rhs_fn, self.kernel.root_fn, self.kernel.ptr
            else:
                rhs, root, ud = self._rhs, self._root, None
            solver = Cvode(n, self.NZ, rhs, root, sc.start_time, y0, sc.solver.rtol, atol,
                           method, sc.solver.max_step, user_data=ud)
            self._set_domains(sc.start_time)
        t = sc.start_time
        sets0 = sets_at.pop(t, [])
        if sets0:
            self._handle_time_event(t, sets0, solver)
        diverged = failure = None
        last_report = _time.perf_counter()
        k = 0
        # CS-only runs apply scenario events at the first grid point at or after them
        pending_sets = sorted(sets_at.items())
        # loop invariants bound to locals: this loop runs once per communication step
        last = len(gl) - 1
        rec_i = 0
        cs_list = [(c, cs_due[c.name], c._doStep, c.c) for c in self.cs]
        cs_every_step = all(x[1] == 1 for x in cs_list)
        has_ops = bool(self.full_ops or self.signals_used)
        me, NX, X, row = bool(self.me), self.NX, self.X, self.row
        # CS outputs that feed ME inputs: only a change of one of them after a step
        # restarts the ME part (plan.cs_outputs_to_me)
        to_me = self.plan.cs_outputs_to_me()
        me_slots = np.array([self.slot[(cn, key)] for cn, keys in to_me.items()
                             for key in keys if key[0] != "String"], dtype=int)
        me_strs = [(cn, key) for cn, keys in to_me.items() for key in keys if key[0] == "String"]
        self._me_slots, self._me_strs = me_slots, me_strs
        feeds_me = [cs_due[cn] for cn, keys in to_me.items() if keys]
        comm_cache = self._comm_cache           # the ops at a point, by who is due there
        # the values held for the ME part, as of its last restart (event iteration)
        self._held_me = self.V[me_slots].copy()
        self._held_me_s = [self.S.get(x) for x in me_strs]
        try:
            self._solver, self._sets_at, self._static_times = solver, sets_at, static_times
            self._pending_sets, self._tol_t = pending_sets, tol_t
            self._at = (0, sc.start_time, 0)
            if self.kernel is not None:
                self.kernel.start(grid, is_rec, self.data, static_times, cs_due, solver,
                                  pending_sets[0][0] if (pending_sets and not me) else math.inf,
                                  tol_t)
                diverged, failure = yield from self.kernel.run_loop(
                    sets_at, pending_sets, static_times)
                t = self.kernel.K.t         # how far the run got (the end, or where it stopped)
                if failure and solver is not None:
                    t = max(t, solver.tret.value)
                rec_i = self.kernel.K.rec_i
                k = int(self.kernel.K.k)
            if self.kernel is None:     # the reference loop indexes them point by point
                gl, is_rec = gl.list(), is_rec.tolist()
            # the reference loop (the kernel mirrors it; it does not run after the kernel)
            while self.kernel is None:
                if k >= self._pause_k:      # Session.advance: paused before instant k
                    self._at = (k, t, rec_i)
                    yield
                    k, t, rec_i = self._at  # Session.restore may have moved the run
                # --- at grid point k (time t): CS inputs, record, then step CS -----------
                if self.terminated and t < gl[k] - tol_t:
                    break           # an FMU ended the run between grid points
                if not me and pending_sets:
                    self._apply_due_sets(t, pending_sets, tol_t)
                # CS components at a communication point of theirs (every one at the end)
                due = cs_list if (cs_every_step or k == last) else [
                    x for x in cs_list if k % x[1] == 0]
                stepping = () if k == last else due
                final = bool(self.terminated)   # the last valid sample, recorded
                if cs_list and has_ops and (stepping or is_rec[k] or final):
                    # the values of this instant reach every CS input, then the due CS
                    # outputs are sampled (in dependency order: a feedthrough output sees the
                    # inputs of t): this sample is held over [t, t + h) for every consumer
                    # and is what the CSV records at t
                    key = tuple(x[0].name for x in due)
                    ops = comm_cache.get(key)
                    if ops is None:
                        ops = self._comm_ops_for(key)
                    self._propagate(t, ops)
                    if me and due:
                        self._cs_restart(t, solver, me_slots, me_strs)
                if is_rec[k] or final:
                    self._record(rec_i, t)
                    rec_i += 1
                if (k % 10 == 0 or k == last) and not (
                        abs(row.sum()) < math.inf and
                        (not NX or np.abs(X[:NX]).max() < DIVERGED)):
                    diverged = t
                    break
                if k == last or self.terminated:
                    break
                t_next = gl[k + 1]
                if stepping:
                    for c, d, do_step, cptr in stepping:
                        # h as a difference of grid times (as fmpy does), not the nominal
                        # step: the same FMU then gives bit-identical results
                        h = (t_next if d == 1 else gl[min(k + d, last)]) - t
                        st = do_step(cptr, t, h, 1)
                        if st > 1:
                            t_end = c.cs_terminated() if st == 2 else None
                            if t_end is None:
                                c._fail(f"{c.DO_STEP}(t={t:g}, h={h:g})", st)
                            self._terminate(t_end, f"{c.name} ended the simulation in "
                                            f"{c.DO_STEP}(t={t:.9g}, h={h:g}) at t = {t_end:.9g} s "
                                            f"({c.ENDED})")
                    interrupt.check()       # Ctrl-C/SIGTERM: stop here, between steps
                    if self.terminated and not self._ends_at(t_next, tol_t):
                        break       # results up to the last completed communication point
                if me:
                    cs_next = any((k + 1) % d == 0 for d in feeds_me)
                    t = self._integrate(solver, t, t_next, static_times, sets_at, cs_next, tol_t)
                else:
                    t = t_next
                self.t_reached = t
                k += 1
                if self.progress and k % 256 == 0 and _time.perf_counter() - last_report > 2.0:
                    last_report = _time.perf_counter()
                    print(self.progress_line(t), file=sys.stderr, flush=True)
        except CVodeError as e:
            if self.callback_error is not None:
                err = self.callback_error
                raise MasterError(f"at t = {t:.9g} s: {err}") from None
            failure = f"solver stopped: {e}"
            t = max(t, solver.tret.value)       # how far the solver got
        if self.terminated and failure is None and diverged is None:
            rec_i = self._last_sample(k, t, rec_i, is_rec, grid, tol_t)
        stats = {"wall_time_s": _time.perf_counter() - wall0, "rhs_evals": self.n_rhs,
                 "time_reached": t,
                 "events": len(self.events), "realtime_factor": None,
                 "engine": "c" if self.kernel is not None else "python",
                 "engine_note": self.kernel_reason,
                 "solver": {"method": sc.solver.method, "rtol": sc.solver.rtol,
                            "atol": sc.solver.atol, "step": sc.step,
                            "record_step": sc.record_step or sc.step},
                 "terminated": self.terminated, "terminated_at": self.terminated_at}
        if self._has_loops:
            stats["loops"] = dict(self.loop_stats)
        if self.kernel is not None and getattr(self.kernel, "lanes", 1) > 1:
            stats["cs_threads"] = self.kernel.lanes     # communication.threads in use
            # the rounds of steps run on the lanes and, where that was cheaper, serially
            stats["cs_rounds_serial"], stats["cs_rounds_parallel"] = self.kernel.pool_rounds()
        if solver is not None:
            stats.update(solver.stats())
            solver.close()
        stats["realtime_factor"] = stop / stats["wall_time_s"] if stats["wall_time_s"] else None
        n_rec = rec_i if self.terminated else len(rec_k)     # an FMU's end: up to there
        times = self._rec_times[:n_rec]        # read-only, shared by the runs of this grid
        if self.terminated and n_rec and self._final_k is not None:
            times = times.copy()
            times[-1] = grid[self._final_k]   # the end instant, on the grid if not recorded
        # columns of this run's own data array (allocated per run): views, not copies
        signals = {lab: self.data[:n_rec, i] for i, lab in enumerate(self.rec_labels)}
        for i, vals in self.str_data.items():     # String columns: text, "" where not reached
            col = np.full(n_rec, "", dtype=object)
            col[: len(vals)] = vals[:n_rec]
            signals[self.rec_labels[i]] = col
        return Result(sc.name, times, signals, self.rec_units, self.events,
                      diverged, failure, stats)

    def _grid(self, step, stop, rec_every, start=0.0):
        """Communication grid (start + k step), recorded indices, the grid as a list, and
        whether each point is recorded; the same for every run of this Master (kept: a
        Session reuses them). start 0 gives k step exactly, as before start_time existed."""
        key = (step, stop, rec_every, start)
        cached = getattr(self, "_grid_cache", None)
        if cached is None or cached[0] != key:
            N = int(math.floor((stop - start) / step + 1e-9))
            grid = np.arange(N + 1) * step
            if start:
                grid = start + grid
            if stop - grid[-1] > 1e-9 * step:
                grid = np.append(grid, stop)
            # vectorised: a fresh run of 10^5-10^6 points paid tens of ms here in Python
            n = len(grid)
            rec_k = range(0, n, rec_every)      # slices and ranges: no arrays of n indices
            rec_t = grid[::rec_every]           # a read-only view (the flag is the view's)
            if (n - 1) % rec_every:
                rec_k, rec_t = np.append(np.asarray(rec_k), n - 1), np.append(rec_t, grid[-1])
            if rec_every == 1:
                is_rec = np.ones(n, dtype=np.int8)      # 0/1, the kernel's own array
            else:
                is_rec = np.zeros(n, dtype=np.int8)
                is_rec[::rec_every] = 1
                is_rec[-1] = 1
            cached = self._grid_cache = (key, grid, rec_k, GridList(grid), is_rec)
            self._rec_times = rec_t[:]          # once, not per run
            self._rec_times.setflags(write=False)
        return cached[1:]

    def _abstol(self):
        atol = np.full(max(self.NX, 1), self.sc.solver.atol)
        off = 0
        for cp, c in zip(self.plan.me, self.me):
            nominals = (ctypes.c_double * max(c.nx, 1))()
            if c.nx:
                try:
                    c.nominals(nominals)
                    atol[off:off + c.nx] *= np.maximum(np.abs(np.array(nominals[: c.nx])), 1e-12)
                except Exception:
                    pass
            off += c.nx
        return atol

    def _handle_time_event(self, t, sets, solver, what="scenario event"):
        if len(self.events) >= MAX_EVENTS:
            raise MasterError(f"more than {MAX_EVENTS} events by t = {t:.9g} s ({what}): a "
                              "budget per run; the scenario or a model produces events too "
                              "often (a fast square wave, a chattering contact)")
        # Zeno guard: events piling up (a ball at rest, chattering end stops) would stall
        # the run; stop it with a clear message instead
        if self.events and t - self.events[-1][0] < 1e-9 * max(1.0, abs(t)):
            self._burst += 1
            if self._burst > 200:
                raise MasterError(f"more than 200 events within 1e-9 s at t = {t:.9g} s "
                                  f"({what}): the model chatters (Zeno behaviour)")
        else:
            self._burst = 0
        self._hard_cache = None
        self._put_state(t)
        self.seg_end = math.inf
        self._event_iteration(t, sets)
        if what.startswith("state event") and not self._changed:
            what += " (no state change)"     # e.g. an indicator leaving zero the harmless way
        self.events.append((t, what))
        if solver is not None:
            solver.reinit(t, self.X[: self.NX] if self.NX else [0.0])
            self._set_domains(t)

    def _integrate(self, solver, t, t_end, static_times, sets_at, hard_end, tol_t):
        """Integrate the ME part from t to t_end, handling every event on the way."""
        while t < t_end - tol_t:
            # the next instant the solver must not step over (cached until passed/changed)
            if self._hard_cache is None or self._hard_cache <= t + tol_t:
                # (an FMU announcing an event at or before now is ignored, not waited for)
                th = min([x for x in self.next_event.values() if x > t + tol_t] + [math.inf])
                i = bisect.bisect_right(static_times, t + tol_t)
                if i < len(static_times):
                    th = min(th, static_times[i])
                self._hard_cache = th
            t_hard = self._hard_cache
            if hard_end:
                t_hard = min(t_hard, t_end)
            tout = min(t_end, t_hard)
            if t_hard < math.inf:
                # never step over the next discontinuity, even when it lies beyond t_end
                solver.set_stop(t_hard)
                self.seg_end = t_hard - tol_t
            else:
                self.seg_end = math.inf
            flag, tr = solver.advance(tout)
            interrupt.check()       # never raised inside CVODE's callbacks: checked here
            if self.NX:
                self.X[: self.NX] = solver.yarr
            # a real event instant (not merely the stop at a CS communication point)
            at_hard = abs(tr - t_hard) <= tol_t and not (
                hard_end and abs(tr - t_end) <= tol_t and not self._is_event_time(
                    tr, static_times, tol_t))
            self._put_state(tr)
            step_event = False
            new_step = bool(self._completing) and solver.took_step()
            for c in self._completing if new_step else ():
                if True:
                    ev, term = c.completed_step()
                    step_event |= ev
                    if term:
                        self._terminate(tr, f"{c.name} asked to terminate at t = {tr:.9g} s "
                                        f"({c.COMPLETED})")
            if flag == CV_ROOT_RETURN:
                roots = solver.roots()
                names = self._root_names(roots)
                self._handle_time_event(tr, (), solver, what="state event: " + names)
            elif at_hard and tr < math.inf:
                t_key = min((x for x in sets_at if abs(x - tr) <= tol_t), default=None)
                sets = sets_at.get(t_key, []) if t_key is not None else []
                fmu_ev = [n for n, x in self.next_event.items() if abs(x - tr) <= tol_t]
                what = ", ".join((["time event: " + ", ".join(fmu_ev)] if fmu_ev else [])
                                 + (["scenario event"] if sets else []))
                self.seg_end = math.inf
                self._handle_time_event(tr, sets, solver, what or "signal breakpoint")
            elif step_event:
                self._handle_time_event(tr, (), solver, what="step event")
            else:
                self.seg_end = math.inf
                self._propagate(tr, self.rhs_ops)
            t = tr
            if self.terminated:
                break
        return t

    def _is_event_time(self, t, static_times, tol_t):
        i = bisect.bisect_left(static_times, t - tol_t)     # a sorted list: no array per call
        if i < len(static_times) and abs(static_times[i] - t) <= tol_t:
            return True
        return any(abs(x - t) <= tol_t for x in self.next_event.values())

    def _root_names(self, roots):
        names, off = [], 0
        for cp, c in zip(self.plan.me, self.me):
            for j in range(c.nz):
                if roots[off + j]:
                    names.append(f"{c.name} indicator {j + 1}")
            off += c.nz
        return ", ".join(names) or "indicator"

    # ------------------------------- the core, as the stepping algorithms drive it ------
    # The stepping algorithms (stepping.py's interface: the fixed grid, here, in kernel.py
    # and stepping.FixedGrid; adaptive.py; sensitivity.py, sens_cs.py) step a run through
    # these names, and Session drives the algorithms only; no module but this one touches
    # an underscore attribute of a Master (tests/test_layers.py checks it). The methods
    # are the private ones themselves.
    put_state = _put_state                  # (t): time and states into the ME instances
    propagate = _propagate                  # (t, ops): signals and the schedule's actions
    read_signals = _signals                 # (t, signals): the signals' values into V
    read_indicators = _read_z               # (): the event indicators into Z
    read_states = _read_x                   # (): the instances' states into X
    event_iteration = _event_iteration      # (t, sets=()): an event at t
    set_domains = _set_domains              # (t): the indicators' sides after a restart
    initialise = _init                      # (): instantiate-to-continuous-time, as a run
    record = _record                        # (k, t): record row k
    make_grid = _grid                       # (step, stop, rec_every, start=0.0)
    abstol = _abstol                        # (): the states' absolute tolerances
    apply_sets = _apply_sets                # (actions): scenario sets
    apply_due_sets = _apply_due_sets        # (t, pending, tol_t)
    comm_ops_for = _comm_ops_for            # (names): the actions at a communication point
    handle_time_event = _handle_time_event  # (t, sets, solver, what)
    terminate_at = _terminate               # (t, why): an FMU ended the run
    ends_at = _ends_at                      # (t, tol_t)
    root_names = _root_names                # (roots): "plant indicator 1, ..."
    loop_op = _loop_op                      # (recs, keep): an algebraic loop's operation
    run_steps = _run_steps                  # (wall0): the fixed grid's run, a generator
    time_now = _time_now                    # (): how far the run got

    @property
    def links_by_dst(self):
        """{(destination component, key): Link}."""
        return self._by_dst

    @property
    def derivative_calls(self):
        """[(fmi2GetDerivatives-like function, instance, pointer, n, check)] per ME part."""
        return self._get_dx

    @property
    def completing(self):
        """The ME instances that need fmi2CompletedIntegratorStep."""
        return self._completing

    @property
    def op_specs(self):
        return self._op_specs

    @property
    def loop_recs(self):
        return self._loop_recs

    @property
    def record_times(self):
        """The record grid's times (read-only, shared by the runs of one grid)."""
        return self._rec_times

    @property
    def grid_list(self):
        """The communication grid of the current run, as a list."""
        return self._gl

    @property
    def cs_hold(self):
        """(V slots of the CS outputs the ME part reads, their values at its last restart:
        the array the kernel shares)."""
        return self._me_slots, self._held_me

    @property
    def pause_k(self):
        """The grid point a stepped run pauses before (inf: none)."""
        return self._pause_k

    @pause_k.setter
    def pause_k(self, k):
        self._pause_k = k

    @property
    def kernel_paused(self):
        """Whether a paused run is paused inside the kernel (its fields are the truth)."""
        return self._kernel_paused

    @kernel_paused.setter
    def kernel_paused(self, flag):
        self._kernel_paused = flag

    @property
    def paused_at(self):
        """(k, t, rec_i) of a run paused in Python."""
        return self._at

    @paused_at.setter
    def paused_at(self, at):
        self._at = at

    def hard_stop_changed(self) -> bool:
        """Whether an event changed the next hard stop since the last call (then cleared)."""
        if self._hard_cache is None:
            self._hard_cache = 0.0
            return True
        return False

    def begin_run(self, overrides=None):
        """The per-run state another stepping algorithm starts from, as _run_steps sets it
        (an ME-only run: no CS hold); then initialise()."""
        self.overrides = overrides or {}
        self.events = []
        self._pause_k = math.inf
        self._reset_counters()
        self._me_slots, self._held_me = np.zeros(0, dtype=int), np.zeros(0)

    def _reset_counters(self):
        """What every stepping algorithm starts a run from (the fixed grid's _run_steps and
        begin_run alike): counters, the hard-stop cache, the ME parts to complete."""
        self.n_rhs = 0
        self.nx8 = 8 * self.NX
        self.callback_error = None
        self._hard_cache = None
        self._burst = 0
        self._completing = [c for c in self.me if c.needs_completed_step]


def _start_refused(plan, cp, starts, e):
    """The FMU refused a start value of the scenario (outside a joint's limits, ...): bad
    input, so a ScenarioError at the scenario line of the value it names (exit 2, nothing
    recorded), rather than a failed run."""
    from ..scenario.errors import ScenarioError
    msg = str(e).split("FMU says: ", 1)[-1]
    named = [(v, x) for v, x in starts if v.name and re.search(
        rf"(?<![\w.\[]){re.escape(v.name)}(?![\w\[])", msg)] or list(starts)
    v, x = named[0]
    line, where = cp.start_lines.get((v.type, v.vr), (cp.line, f"{cp.name}.start.{v.name}"))
    what = where if (v.type, v.vr) in cp.start_lines else f"{cp.name}.{v.name} (an override)"
    shown = f"{x:g}" if isinstance(x, (int, float)) else repr(x)
    return ScenarioError(plan.scenario.lines_of or plan.scenario.file, line,
                         f"{what} = {shown}: the FMU refuses this start value ({msg.strip()})")


def _with_overrides(starts, overrides):
    """Start values with each override replacing the entry of the same variable (or
    appended), so that the FMU sees the same calls as a plan written with that value."""
    if not overrides:
        return starts
    out = list(starts)
    pos = {(v.type, v.vr): i for i, (v, _) in enumerate(out)}
    for v, x in overrides:
        key = (v.type, v.vr)
        if key in pos:
            out[pos[key]] = (v, x)
        else:
            pos[key] = len(out)
            out.append((v, x))
    return out


def _flat(actions):
    """Actions with each loop replaced by its members."""
    for a in actions:
        yield from (a.members if a.kind == "loop" else [a])


def _sequence(ops):
    def run():
        for op in ops:
            op()
    return run


def _by_type(keys, group=lambda k: k[0]):
    """[(type, [keys of that type])] (or by another grouping), in first-seen order."""
    groups: dict = {}
    for k in keys:
        groups.setdefault(group(k), []).append(k)
    return list(groups.items())


class GridList:
    """The grid as Python floats (grid.tolist()), made at the first index: the Python
    engine and Session.advance index it, a kernel run never does."""
    __slots__ = ("_grid", "_list")

    def __init__(self, grid):
        self._grid, self._list = grid, None

    def list(self) -> list:
        if self._list is None:
            self._list = self._grid.tolist()
        return self._list

    def __len__(self):
        return len(self._grid)

    def __getitem__(self, k):
        return self.list()[k]


def run_plan(plan: Plan, progress=None, engine: str = "c") -> Result:
    """One run of a resolved plan. `engine`: "c" (the compiled kernel where it applies;
    `stats["engine"]` says which ran and `stats["engine_note"]` why not) or "python"."""
    return Master(plan, progress, engine).run()
