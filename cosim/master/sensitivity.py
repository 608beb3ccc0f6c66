"""Forward sensitivities of a whole scenario run: d(recorded signal)/d(parameter).

The stepping algorithm beside the fixed-grid and adaptive ones. It runs the plan on the
master's core (the same instances, wiring, event iteration and records as `engine.Master`,
through its public names; nothing of the master changes), on kernel.c's loop where every
part is compiled (README: where it runs), and integrates,
with the same CVODE from fmpy's SUNDIALS (fmpy ships CVODE, not CVODES), the ODE augmented
by one sensitivity column per parameter:

    x' = f(x, p),    s_j' = J_x(x, p) s_j + df/dp_j       (simultaneous corrector: CVODE's
                                                           error test covers x and every s_j)

Both terms of s_j' come from one linearised pass over the coupled system per column: the
schedule's get/set actions in their order, each FMU's part by fmi2GetDirectionalDerivative
with its states seeded by s_j, its inputs by the sensitivities of their sources (times the
link's gain) and, for our FMUs, the parameter p_j by 1 (our FMUs take parameters as knowns,
declared by `<Tool name="cosim.sensitivity"><ParameterDerivatives .../>` in VendorAnnotations:
casadi's forward mode in (x, u, p), exact). A foreign FMU's parameter column is differenced
at fixed state (event mode, where a tunable parameter may be set): `notes` says so.

Events. Time events (signal breakpoints, FMU time events, scenario `set` actions) happen at
instants that do not depend on p: s+ = R_x s- + R_p, the reset map differenced through the
FMU states (fmi2GetFMUstate/SetFMUstate) when an event changed a state, the identity
otherwise; a `set` of a parameter being differentiated ends its influence after the set
(its value no longer depends on the start value). State events move with p: the saltation
correction s+ = R_x (s- + f- tau) + R_p - f+ tau, tau = -(z_x s-) / (z_x f-), with z_x by
differences of the indicators and R_x, R_p by differences of the event iteration along
s- + f- tau (tangent to the switching surface, so the event fires for every perturbed
pre-state) (an indicator is assumed to depend on p only through the
states, as for a ball's height or an end stop's position).

Algebraic loops: the implicit function theorem on the loop's linearisation, dy = (I -
G_y)^-1 b per column, G_y from the members' directional derivatives (m + 1 linear passes
per linearisation point, shared by the columns).

Co-simulation parts: a CS output sampled at t_k is held over [t_k, t_k+1) (README, the
sampled hold); its sensitivity is the chain rule over the FMU's step, taken by differences
of one fmi2DoStep from the saved FMU state (restored after), seeded by the sensitivities of
its inputs at t_k: the ZOH timeline of the README, discretely.
"""
from __future__ import annotations

import ctypes
import math
import time as _time
import zipfile
from ctypes import c_double, c_uint
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .cvode import CV_ROOT_RETURN, Cvode, CVodeError, _nv_data
from .engine import Master, MasterError
from .plan import Plan, Var
from .stepping import SteppingAlgorithm

TOOL = "cosim.sensitivity"
TUNABLE = ("tunable",)


class GradientError(ValueError):
    """Bad input for a sensitivity run (one line: what is wrong and what would be valid)."""


class NoDerivatives(GradientError):
    """An FMU of the plan gives no derivatives for the sensitivities (a foreign ME FMU
    without fmi2GetDirectionalDerivative, a CS FMU that cannot get and set its state):
    gradients then come from central differences of whole runs (Session.gradient)."""


@dataclass
class Wrt:
    """One parameter of the sensitivities: a parameter of a component or a state's start."""
    label: str               # "ctrl.K[1,1]", "plant.theta"
    comp: str
    var: Var
    kind: str                # "parameter" | "start"
    unit: str
    how: str = ""            # "exact" | "differences at fixed state" | "initial condition"


@dataclass
class SensitivityResult:
    time: np.ndarray
    signals: dict            # label -> values (as a Result's)
    sens: dict               # label -> (n_samples, n_wrt) d(signal)/d(wrt_j)
    units: dict
    wrt: list
    events: list
    stats: dict
    notes: list = field(default_factory=list)

    def d(self, label: str, wrt: str) -> np.ndarray:
        j = [w.label for w in self.wrt].index(wrt)
        return self.sens[label][:, j]


_PD_CACHE: dict = {}


def has_parameter_derivatives(path) -> bool:
    """Whether an FMU declares parameters as directional-derivative knowns (ours do)."""
    try:
        st = Path(path).stat()
        key = (str(path), st.st_mtime_ns, st.st_size)
    except OSError:
        return False
    if key not in _PD_CACHE:
        _PD_CACHE[key] = _read_pd(path)
    return _PD_CACHE[key]


def _read_pd(path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            text = z.read("modelDescription.xml").decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    # FMI 2.0: a VendorAnnotations Tool; FMI 3.0: an Annotation of the same name
    return (f'<Tool name="{TOOL}"><ParameterDerivatives' in text
            or f'<Annotation type="{TOOL}"><ParameterDerivatives' in text)


def split_names(text: str) -> list[str]:
    """"ctrl.K[1,1],plant.m3" -> ["ctrl.K[1,1]", "plant.m3"]: commas inside [] stay."""
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return [x for x in out if x]


def resolve_wrt(plan: Plan, names) -> list[Wrt]:
    """The named parameters; GradientError (one line) for a name that cannot be one."""
    out, seen = [], set()
    if isinstance(names, str):
        names = split_names(names)
    if not names:
        raise GradientError("wrt: name at least one parameter, e.g. ctrl.Kp[1] or plant.m3")
    for raw in names:
        name = raw.strip()
        comp, dot, vname = name.partition(".")
        if not dot or comp not in plan.components:
            raise GradientError(f"wrt {name!r}: not component.variable (components: "
                                + ", ".join(plan.components) + ")")
        cp = plan.components[comp]
        v = cp.vars.get(vname)
        if v is None:
            close = sorted(n for n, x in cp.vars.items() if x.causality == "parameter")
            raise GradientError(f"wrt {name!r}: {comp} has no variable {vname!r} "
                                f"(its parameters: {', '.join(close[:12])})")
        if name in seen:
            raise GradientError(f"wrt {name!r} is named twice")
        seen.add(name)
        if v.type != "Real":
            raise GradientError(f"wrt {name!r} is {v.type}: only Real parameters have "
                                "derivatives")
        if cp.interface == "me" and _state_index(cp).get(v.vr) is not None:
            out.append(Wrt(name, comp, v, "start", v.unit, "initial condition"))
            continue
        if v.causality != "parameter":
            art = "an" if v.causality[0] in "aeiou" else "a"
            raise GradientError(f"wrt {name!r} is {art} {v.causality} ({v.variability}), not "
                                "a parameter or a state's start value")
        exact = has_parameter_derivatives(cp.path) and cp.interface == "me"
        if v.variability not in TUNABLE and not exact:
            raise GradientError(f"wrt {name!r}: parameter is not tunable (variability "
                                f"{v.variability}) and {comp}'s FMU gives no parameter "
                                "derivatives: it cannot be differenced during the run")
        out.append(Wrt(name, comp, v, "parameter", v.unit,
                       "exact" if exact else "differences at fixed state"))
    return out


def _is3(cp) -> bool:
    return str(getattr(cp.md, "fmiVersion", "2")).startswith("3")


def _state_vrs(cp):
    """(states, derivatives): the master's references of the continuous states in the
    order of the FMU's state vector, and of their derivatives (FMI 3.0: array elements)."""
    if _is3(cp):
        from . import fmi3vars
        by_real: dict[int, list] = {}
        for e in sorted(fmi3vars.elements(cp.md), key=lambda e: e.index):
            by_real.setdefault(e.real_vr, []).append(e.vr)
        xs, dxs = [], []
        for d in cp.md.derivatives:
            xs += by_real[d.variable.derivative.valueReference]
            dxs += by_real[d.variable.valueReference]
        return xs, dxs
    ders = list(cp.md.derivatives)
    return ([d.variable.derivative.valueReference for d in ders],
            [d.variable.valueReference for d in ders])


def _state_index(cp) -> dict:
    """{state value reference: index in the component's state vector}."""
    got = getattr(cp, "_sens_states", None)
    if got is None:
        got = {vr: i for i, vr in enumerate(_state_vrs(cp)[0])}
        cp._sens_states = got
    return got


class _Directional:
    """One fmi2GetDirectionalDerivative call with fixed unknowns, over a seed array shared by
    every call of the component (its knowns: states, connected inputs, parameters)."""

    def __init__(self, comp, unknowns, known_vrs, seed):
        self.n = len(unknowns)
        self.f, self.c, self.check = comp.fmu.dll.fmi2GetDirectionalDerivative, comp.c, comp.check
        self.ua = (c_uint * max(self.n, 1))(*unknowns)
        self.ka = (c_uint * max(len(known_vrs), 1))(*known_vrs)
        self.nk = len(known_vrs)
        self.seed = seed
        self.buf = (c_double * max(self.n, 1))()
        self.out = np.ctypeslib.as_array(self.buf)[: self.n]

    def __call__(self):
        s = self.f(self.c, self.ua, self.n, self.ka, self.nk, self.seed, self.buf)
        if s > 1:
            self.check(s, "fmi2GetDirectionalDerivative")
        return self.out


class _Directional3:
    """The same over an FMI 3.0 component: seeds and sensitivities of array elements go
    through fmi3GetDirectionalDerivative on whole arrays (Component3.directional_layout)."""

    def __init__(self, comp, unknowns, known_vrs, seed):
        self.n = len(unknowns)
        self.f, self.c, self.check = comp.fmu.dll.fmi3GetDirectionalDerivative, comp.c, comp.check
        urv, self.upos, self.nu = comp.directional_layout(unknowns)
        krv, self.kpos, self.nk = comp.directional_layout(known_vrs)
        self.ua, self.nua = (c_uint * max(len(urv), 1))(*urv), len(urv)
        self.ka, self.nka = (c_uint * max(len(krv), 1))(*krv), len(krv)
        self.seed = np.ctypeslib.as_array(seed)[: len(known_vrs)]
        self.seed_c = (c_double * max(self.nk, 1))()
        self.seed_full = np.ctypeslib.as_array(self.seed_c)
        self.buf = (c_double * max(self.nu, 1))()
        self.sens = np.ctypeslib.as_array(self.buf)
        self.out = np.zeros(self.n)

    def __call__(self):
        self.seed_full[:] = 0.0
        self.seed_full[self.kpos] = self.seed
        s = self.f(self.c, self.ua, self.nua, self.ka, self.nka, self.seed_c, self.nk,
                   self.buf, self.nu)
        if s > 1:
            self.check(s, "fmi3GetDirectionalDerivative")
        self.out[:] = self.sens[self.upos]
        return self.out


class _CompLin:
    """The linearisation of one ME component: its knowns and directional calls."""

    def __init__(self, comp, cp, off, inputs, params):
        self.comp, self.cp, self.off, self.nx = comp, cp, off, comp.nx
        self.x_vrs, self.dx_vrs = _state_vrs(cp)
        self._D = _Directional3 if _is3(cp) else _Directional
        self.in_keys = inputs                 # connected Real continuous input keys
        self.params = params                  # [(wrt index, vr)] exact parameter columns
        known = self.x_vrs + [k[1] for k in inputs] + [vr for _, vr in params]
        self.seed_c = (c_double * max(len(known), 1))()
        self.seed = np.ctypeslib.as_array(self.seed_c)[: len(known)]
        self.known = known
        self.in_pos = {k: self.nx + i for i, k in enumerate(inputs)}
        self.p_pos = {j: self.nx + len(inputs) + i for i, (j, _) in enumerate(params)}
        self.der = self._D(comp, self.dx_vrs, known, self.seed_c) if self.nx else None

    def call(self, unknowns):
        return self._D(self.comp, unknowns, self.known, self.seed_c)


class SensitivityRun(SteppingAlgorithm):
    """One run of `plan` with the sensitivities of its records w.r.t. `wrt` (names): the
    stepping algorithm that derivatives select (stepping.py), whole runs only."""

    name = "sensitivities"
    not_pausable = "a sensitivity run goes to its end in one piece: use run()"

    def __init__(self, plan: Plan, wrt, rtol=None, atol=None, master: Master | None = None,
                 engine: str = "c"):
        """engine "c": the nominal part, the columns and the stepping loop compiled where
        they apply (kernel.c, senslin.c); "python": all of it on the Python engine (the
        oracle the compiled path is checked against)."""
        self.plan, self.sc = plan, plan.scenario
        self.wrt = wrt if wrt and isinstance(wrt[0], Wrt) else resolve_wrt(plan, wrt)
        self.rtol = rtol if rtol is not None else self.sc.solver.rtol
        self.atol = atol if atol is not None else self.sc.solver.atol
        if self.sc.adaptive is not None:
            raise GradientError(f"{self.sc.name}: error-controlled communication steps "
                                "(communication: adaptive) have no sensitivities; use fixed steps")
        self.m = master
        self.engine = engine
        self.notes: list[str] = []

    # ---------------------------------------------------------------- wiring -------
    def _open(self):
        if self.m is None:
            # the kernel's compiled right-hand side, where it applies, for the nominal part
            self.m = Master(self.plan, progress=False, engine=self.engine)
        m = self.m
        if not m.comps:
            m.open()
        # the wiring below holds the instances' addresses: built once for the same ones
        # (a Session's runs), again after the master instantiated them anew
        key = tuple((id(c), c.c) for c in m.comps.values())
        if getattr(self, "_wired_for", None) == key:
            return
        self._wired_for = None
        for c in m.comps.values():
            if not c.provides_directional() and c.interface == "me":
                raise NoDerivatives(
                    f"{c.name}: its FMU gives no fmi2GetDirectionalDerivative; take central "
                    "differences of whole runs instead (cosim grad --differences)")
        plan, P = self.plan, len(self.wrt)
        self.P = P
        me_names = [c.name for c in m.me]
        self.me_names = set(me_names)
        # links into ME components, per component: Real continuous inputs
        inputs: dict[str, list] = {n: [] for n in me_names}
        for ln in plan.links:
            if ln.dst_comp in self.me_names and ln.dst_type == "Real" and not ln.dst_discrete:
                inputs[ln.dst_comp].append(ln.dst_key)
        self.lin: dict[str, _CompLin] = {}
        off = 0
        for c in m.me:
            cp = plan.components[c.name]
            params = [(j, w.var.vr) for j, w in enumerate(self.wrt)
                      if w.comp == c.name and w.kind == "parameter" and w.how == "exact"]
            self.lin[c.name] = _CompLin(c, cp, off, inputs[c.name], params)
            off += c.nx
        self.n = off
        # the linearised schedule: (kind, comp, data) in the order of m's rhs_ops
        self.nslot = len(m.V)
        self.ops = []
        by_dst = m.links_by_dst
        for a in plan.schedule():
            if a.kind == "loop":
                inner = []
                for x in a.members:
                    if x.comp in self.me_names:
                        inner += self._lin_ops(x)
                gets = [op for op in inner if op[0] == "get"]
                if gets:
                    slots = np.concatenate([op[2][1] for op in gets])
                    self.ops.append(("loop", inner, _LoopLin(slots)))
                else:
                    self.ops += inner
                continue
            if a.comp in self.me_names:
                self.ops += self._lin_ops(a)
        # columns of parameters differenced at fixed state (foreign FMUs)
        self.fd_params = [(j, w) for j, w in enumerate(self.wrt)
                          if w.kind == "parameter" and w.how != "exact"]
        if any(plan.components[w.comp].interface == "me" for _, w in self.fd_params):
            names = ", ".join(w.label for _, w in self.fd_params)
            self.notes.append(f"{names}: the FMU gives no parameter derivatives; its "
                              "parameter columns are central differences at fixed state")
        self.cs_params = [(j, w) for j, w in self.fd_params
                          if plan.components[w.comp].interface == "cs"]
        self._records()
        # the same pass compiled (senslin.c) where it applies: no loop, no foreign column
        self.clin = None
        if self.engine == "c" and not any(op[0] == "loop" for op in self.ops) and not any(
                w.comp in self.me_names for _, w in self.fd_params) and self.n:
            from .senslin import CLin, Unavailable
            try:
                self.clin = CLin(self)
            except Unavailable as e:
                self.notes.append(f"the linearised pass runs in Python ({e})")
        self._wired_for = key

    def _lin_ops(self, a):
        """The linearised operations of one schedule action of an ME component."""
        m, L = self.m, self.lin[a.comp]
        keys = [k for k in a.vrs if k[0] == "Real"]
        if a.kind == "set":
            rows = []
            for k in keys:
                ln = m.links_by_dst[(a.comp, k)]
                if ln.dst_discrete or k not in L.in_pos:
                    continue
                src = None if ln.signal is not None else m.slot.get((ln.src_comp, ln.src_key))
                if src is not None:
                    rows.append((L.in_pos[k], src, float(ln.gain)))
            if not rows:
                return []
            return [("set", L, (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                                np.array([r[2] for r in rows])))]
        slots = [m.slot[(a.comp, k)] for k in keys if (a.comp, k) in m.slot]
        vrs = [k[1] for k in keys if (a.comp, k) in m.slot]
        return [("get", L, (L.call(vrs), np.array(slots), vrs))] if vrs else []

    def _records(self):
        """How each recorded label's sensitivity is read: from an ME output (a directional
        call per component), from the source of an input, a held CS sample, or zero."""
        m, plan = self.m, self.plan
        self.rec_fns = []            # (record index list, fn(j) -> values)
        by_comp: dict[str, list] = {}
        self.rec_zero = []
        self.rec_input = []          # (i, slot, gain)
        self.rec_cs = []             # (i, slot)
        self.rec_param = []          # (i, j)
        wrt_idx = {(w.comp, w.var.vr): j for j, w in enumerate(self.wrt) if w.kind == "parameter"}
        for i, r in enumerate(plan.record):
            if r.var is None or r.var.type != "Real":
                self.rec_zero.append(i)
                continue
            if (r.comp, r.var.vr) in wrt_idx and r.var.causality == "parameter":
                self.rec_param.append((i, wrt_idx[(r.comp, r.var.vr)]))
                continue
            if r.var.causality == "input":
                ln = m.links_by_dst.get((r.comp, r.var.key))
                if ln is None or ln.signal is not None:
                    self.rec_zero.append(i)
                else:
                    self.rec_input.append((i, m.slot[(ln.src_comp, ln.src_key)], float(ln.gain)))
                continue
            if r.comp in self.me_names:
                if r.var.causality in ("parameter", "calculatedParameter") or \
                        r.var.variability in ("constant", "fixed"):
                    self.rec_zero.append(i)
                elif (r.comp, r.var.key) in m.slot:
                    # an output the pass computes anyway (a connection's source): its slot
                    self.rec_cs.append((i, m.slot[(r.comp, r.var.key)]))
                else:
                    by_comp.setdefault(r.comp, []).append((i, r.var.vr))
            elif (r.comp, r.var.key) in m.slot:
                self.rec_cs.append((i, m.slot[(r.comp, r.var.key)]))
            else:
                self.rec_zero.append(i)     # a CS variable nobody reads: not differentiated
                self.notes.append(f"{r.label}: a co-simulation variable not connected; its "
                                  "sensitivity is not computed (0)")
        self.rec_me = [(np.array([i for i, _ in items]), self.lin[comp].call([v for _, v in items]),
                        comp, [v for _, v in items]) for comp, items in by_comp.items()]
        # outputs a foreign FMU's parameter column differences: its slots and records
        self.fd_out = {}
        flat = [x for op in self.ops for x in (op[1] if op[0] == "loop" else [op])]
        for kind, L, data in flat:
            if kind == "get":
                self.fd_out.setdefault(L.comp.name, set()).update(data[2])
        for _, _, comp, vrs in self.rec_me:
            self.fd_out.setdefault(comp, set()).update(vrs)

    # ------------------------------------------------------------ linear pass ------
    def _seed_pass(self, s, j, dV):
        """Seeds for column j: states from s (n,), inputs through the schedule; dV holds
        the sensitivities of every slot (CS slots preset: held)."""
        for L in self.lin.values():
            L.seed[:] = 0.0
            if L.nx:
                L.seed[: L.nx] = s[L.off: L.off + L.nx]
            pos = L.p_pos.get(j)
            if pos is not None and self.active[j]:
                L.seed[pos] = 1.0
        for op in self.ops:
            if op[0] == "loop":
                self._loop_pass(op[1], op[2], j, dV)
            else:
                self._op(op, j, dV)

    def _op(self, op, j, dV):
        kind, L, data = op
        if kind == "set":
            pos, src, gain = data
            L.seed[pos] = gain * dV[src]
        else:
            fn, slots, vrs = data
            dV[slots] = fn()
            fd = self.fd_me.get(j)
            if fd is not None and fd[0] == L.comp.name:
                dV[slots] += [fd[2].get(vr, 0.0) for vr in vrs]

    def _loop_pass(self, inner, ll, j, dV):
        """An algebraic loop y = G(y, ...): its sensitivities by the implicit function
        theorem, dy = (I - G_y)^-1 b, b = G's linearisation at dy = 0 (this column's seeds);
        G_y from m + 1 evaluations of the linearised members, once per linearisation point
        (the same for every column), factored once."""
        def G(dy):
            dV[ll.slots] = dy
            for op in inner:
                self._op(op, j, dV)
            return dV[ll.slots].copy()
        m = len(ll.slots)
        b = G(np.zeros(m))
        if ll.gen != self._gen:
            A = np.empty((m, m))
            for i in range(m):
                e = np.zeros(m)
                e[i] = 1.0
                A[:, i] = G(e) - b
            import scipy.linalg as sl
            ll.lu = sl.lu_factor(np.eye(m) - A)
            ll.gen = self._gen
        import scipy.linalg as sl
        dy = sl.lu_solve(ll.lu, b)
        G(dy)          # the members' seeds and slots at the solution
        dV[ll.slots] = dy

    def _lin_rhs(self, s, j, dV, out):
        self._seed_pass(s, j, dV)
        for L in self.lin.values():
            if L.nx:
                out[L.off: L.off + L.nx] = L.der()
        fd = self.fd_me.get(j)
        if fd is not None:
            L = self.lin[fd[0]]
            out[L.off: L.off + L.nx] += fd[1]

    # --------------------------------------------------------------- the run -------
    def run(self, overrides=None) -> SensitivityResult:
        wall0 = _time.perf_counter()
        self._open()
        m, sc, P, n = self.m, self.sc, self.P, self.n
        m.begin_run(overrides)
        if getattr(self, "_ran_on", None) is m:     # a run before on these instances
            for c in m.comps.values():
                c.reset()
        self._ran_on = m
        m.initialise()
        self.active = [True] * P
        self.crhs = None
        self.fd_me = {}
        self._gen = getattr(self, "_gen", 0) + 1     # never reused: loops cache by it
        # the nominal value of each wrt (parameter values read after initialisation)
        self.values = [float(m.comps[w.comp].get_value(w.var)) for w in self.wrt]
        step, stop = sc.step, sc.stop_time
        rstep = sc.record_step or step
        rec_every = max(1, int(round(rstep / step)))
        cs = list(m.cs)
        if not cs:
            step, rec_every = rstep, 1
        grid, rec_k, gl, is_rec = m.make_grid(step, stop, rec_every)
        self.gl = gl
        tol_t = 1e-9 * step
        nrec = len(rec_k)
        labels = m.rec_labels
        data = np.full((nrec, len(labels)), np.nan)
        m.data = data
        m.str_data = {i: [] for idx, _ in m.rec_strings for i in idx}
        sens = np.zeros((nrec, len(labels), P))
        # initial sensitivities: a state's start value seeds its own state
        S = np.zeros((P, max(n, 1)))
        for j, w in enumerate(self.wrt):
            if w.kind == "start":
                L = self.lin[w.comp]
                S[j, L.off + _state_index(self.plan.components[w.comp])[w.var.vr]] = 1.0
        self.dV = np.zeros((P, self.nslot))      # slot sensitivities (CS samples held)
        self.dheld = np.zeros((P, self.nslot))
        self.cs_samples = {}                     # CS sensitivities: comp -> dstate model
        sets_at: dict[float, list] = {}
        for t_e, acts, _ in self.plan.events:
            sets_at.setdefault(t_e, []).extend(acts)
        breaks = set()
        for ln in self.plan.links:
            if ln.signal is not None and ln.dst_comp in self.me_names:
                breaks.update(b for b in m.signals[ln.signal].breakpoints if 0 < b <= stop)
        self.static_times = sorted(set(sets_at) | breaks)
        self.sets_at = sets_at
        solver = None
        N = n * (1 + P)
        if m.me:
            y0 = np.concatenate([m.X[:n], S[:, :n].ravel()]) if n else np.zeros(1)
            atol_x = m.abstol()[:max(n, 1)]
            scale = np.array([max(abs(v), 1e-6) if w.kind == "parameter" else 1.0
                              for v, w in zip(self.values, self.wrt)])
            atol = np.concatenate([atol_x] + [atol_x / s for s in scale]) if n else np.ones(1)
            method = "adams" if sc.solver.method == "cvode-adams" else "bdf"
            rhs, root, ud, self.crhs = self._rhs, self._root, None, None
            if self.clin is not None and m.kernel is not None and not self.fd_params:
                # CVODE calls the kernel's right-hand side and the C pass: no Python per call
                rhs, root, ud = self.clin.rhs(m.kernel, self.dheld, self.dV, n)
                self.crhs = self.clin.r
                self.clin.active[:P] = self.active
                m.kernel.K.cb_err = 0
                m.kernel.K.seg_end = m.seg_end
            block = self.crhs is not None and P
            solver = Cvode(max(N, 1), m.NZ, rhs, root, 0.0, y0, self.rtol, atol,
                           method, sc.solver.max_step, user_data=ud, block=n if block else None)
            if block and not self.clin.use_block_solver(solver, n):
                solver.close()          # this SUNDIALS' tables are not the expected ones
                solver = Cvode(max(N, 1), m.NZ, rhs, root, 0.0, y0, self.rtol, atol,
                               method, sc.solver.max_step, user_data=ud)
            if block:
                self.clin.use_jacobian(solver)
            m.set_domains(0.0)
        self.solver = solver
        self.S = S
        cs_due = {c.name: max(1, int(round(m.cs_step[c.name] / step))) for c in cs}
        sets0 = sets_at.pop(0.0, [])
        if sets0:
            self._event(0.0, sets0, "scenario event")
        self.cosim = None
        if cs:
            from .sens_cs import CoSimSens
            self.cosim = CoSimSens(self, cs, cs_due)
        last = len(gl) - 1
        t, k, rec_i = 0.0, 0, 0
        diverged = failure = None
        # the whole run in the kernel's loop where it can be (ME only, every column and
        # record compiled): Python only for events, as in a plain kernel run
        in_kernel = (self.crhs is not None and not cs and P
                     and not self.fd_params and not m.rec_strings)
        try:
            if in_kernel:
                diverged, failure = self._kernel_loop(grid, is_rec, data, sens, tol_t)
            while not in_kernel:
                due = []
                if self.cosim is not None:
                    due = self.cosim.at_point(k, t, last)
                if is_rec[k]:
                    m.record(rec_i, t)
                    sens[rec_i] = self._record_sens()
                    rec_i += 1
                if not (np.all(np.isfinite(m.row[: len(labels)]))
                        and (not n or np.abs(m.X[:n]).max() < 1e8)):
                    diverged = t
                    break
                if k == last:
                    break
                t_next = gl[k + 1]
                if self.cosim is not None and due:
                    self.cosim.step(due, k, t, gl, last)
                if m.me:
                    t = self._integrate(t, t_next, tol_t,
                                        hard_end=bool(self.cosim and self.cosim.feeds_me))
                else:
                    t = t_next
                k += 1
        except CVodeError as e:
            if m.callback_error is not None:
                raise MasterError(f"at t = {t:.9g} s: {m.callback_error}") from None
            if self.crhs is not None and m.kernel.K.cb_err:
                raise MasterError(f"at t = {t:.9g} s: {m.kernel.fmu_error()}") from None
            if self.crhs is not None and self.crhs.failed:
                raise MasterError(f"at t = {t:.9g} s: fmi2GetDirectionalDerivative returned "
                                  f"status {int(self.clin.s.status)} in the sensitivities")
            failure = f"solver stopped: {e}"
        if self.cosim is not None:
            self.cosim.close()
        times = m.record_times[:nrec]
        signals = {lab: data[:, i] for i, lab in enumerate(labels)}
        sd = {lab: sens[:, i, :] for i, lab in enumerate(labels)}
        if self.crhs is not None:
            m.n_rhs += self.crhs.calls
        stats = {"wall_time_s": _time.perf_counter() - wall0, "rhs_evals": m.n_rhs,
                 "events": len(m.events), "parameters": P, "states": n,
                 "diverged_at": diverged, "failure": failure,
                 # which stepping loop ran (kernel.c's, or the Python one) and how the
                 # Newton systems were solved (block by block, or dense)
                 "loop": "kernel" if in_kernel else "python",
                 "newton": "block" if self.crhs is not None and self.crhs.block else "dense",
                 "solver": {"method": sc.solver.method, "rtol": self.rtol, "atol": self.atol}}
        if solver is not None:
            solver.close()
        return SensitivityResult(times, signals, sd, dict(m.rec_units), self.wrt,
                                 list(m.events), stats, list(dict.fromkeys(self.notes)))

    def close(self):
        if self.m is not None:
            self.m.close()

    def _kernel_loop(self, grid, is_rec, data, sens, tol_t):
        """The run on kernel.c's loop (kernel_advance), the augmented system on its
        CVODE and each record's sensitivities by its record hook (senslin.c sens_record);
        events come back here and are handled by the same methods as in the Python loop.
        Returns (diverged_at, failure)."""
        from . import interrupt
        from .kernel import (P_AFTER_EVENT, RET_CVODE, RET_DIVERGED, RET_END, RET_PROGRESS,
                             RET_ROOT, RET_STEP, RET_TIME)
        from .cvode import _FLAGS
        m, solver, kern = self.m, self.solver, self.m.kernel
        K = kern.K
        kern.start(grid, is_rec, data, self.static_times, {}, solver, math.inf, tol_t)
        K.rec_hook, K.rec_user = self.clin.recorder(self, solver, sens)
        K.seg_end = m.seg_end
        K.k_stop = 2 ** 62                   # no pauses
        try:
            while True:
                kern.to_c()
                code = kern.advance_fn(kern.ptr)
                kern.to_py()
                if code == RET_END:
                    return None, None
                if code == RET_DIVERGED:
                    return float(K.t), None
                if code == RET_PROGRESS:
                    interrupt.check()
                    continue
                tr = float(K.tr)
                if code in (RET_ROOT, RET_TIME, RET_STEP):
                    self._t = tr
                    self._sync()
                    m.put_state(tr)
                    if code == RET_ROOT:
                        self._state_event(tr, solver.roots())
                    elif code == RET_TIME:
                        key = min((x for x in self.sets_at if abs(x - tr) <= tol_t),
                                  default=None)
                        sets = self.sets_at.get(key, []) if key is not None else []
                        self._event(tr, sets, "time event" if not sets else "scenario event")
                    else:
                        self._event(tr, (), "step event")
                    K.phase, K.hard_valid = P_AFTER_EVENT, 0
                    self.clin.q.stale = 1
                    self.crhs.jvalid = 0
                    continue
                if self.clin.q.failed == 2 or self.crhs.failed:
                    raise MasterError(f"at t = {tr:.9g} s: a derivative call "
                                      "(fmi2GetDirectionalDerivative or cosimGetJacobian) "
                                      f"returned status {int(self.clin.s.status)} in the "
                                      "sensitivities")
                if K.cb_err or code != RET_CVODE:
                    raise MasterError(f"at t = {tr:.9g} s: {kern.fmu_error()}")
                flag = int(K.cvflag)
                return None, ("solver stopped: " + _FLAGS.get(flag, f"CVODE flag {flag}")
                              + f" at t = {tr:.9g} s")
        finally:
            K.rec_hook = K.rec_user = None

    # ------------------------------------------------------------- callbacks -------
    def _rhs(self, t, y, ydot, _):
        m = self.m
        try:
            n, P = self.n, self.P
            Y = np.ctypeslib.as_array((c_double * (n * (1 + P))).from_address(_nv_data(y)))
            D = np.ctypeslib.as_array((c_double * (n * (1 + P))).from_address(_nv_data(ydot)))
            m.X[:n] = Y[:n]
            m.put_state(t)
            m.read_signals(t, m.signals_rhs)
            for op in m.rhs_ops:
                op()
            for f, c, p, nn, chk in m.derivative_calls:
                s = f(c, p, nn)
                if s > 1:
                    chk(s, "fmi2GetDerivatives")
            D[:n] = m.DX[:n]
            self._gen += 1
            if self.fd_params:
                self._fd_columns(t)
            dV = self.dV
            if self.clin is not None and P:
                self.clin.run(Y[n:], self.dheld, dV, D[n:], self.active)
            else:
                for j in range(P):
                    dV[j] = self.dheld[j]
                    self._lin_rhs(Y[n * (j + 1): n * (j + 2)], j, dV[j],
                                  D[n * (j + 1): n * (j + 2)])
            m.n_rhs += 1
            return 0
        except Exception as e:          # never raise through C
            m.callback_error = e
            return -1

    def _root(self, t, y, gout, _):
        m = self.m
        try:
            n = self.n
            Y = np.ctypeslib.as_array((c_double * max(n, 1)).from_address(_nv_data(y)))
            m.X[:n] = Y[:n]
            m.put_state(t)
            m.propagate(t, m.rhs_ops)
            m.read_indicators()
            np.add(m.Z, m.zoff, out=m.Z)
            ctypes.memmove(gout, m.Z.ctypes.data, 8 * m.NZ)
            return 0
        except Exception as e:
            m.callback_error = e
            return -1

    def _fd_columns(self, t):
        """d(derivatives, outputs)/dp_j of foreign ME FMUs at fixed state and inputs:
        central differences in event mode (where a tunable parameter may be set), then back
        to continuous-time mode. Kept in self.fd_me[j] = (component, dder, {vr: dout})."""
        m = self.m
        self.fd_me = {}
        for j, w in self.fd_params:
            if w.comp not in self.me_names or not self.active[j]:
                continue
            c = m.comps[w.comp]
            L = self.lin[w.comp]
            vrs = sorted(self.fd_out.get(w.comp, ()))
            by_vr = {v.vr: v for v in self.plan.components[w.comp].vars.values()
                     if v.type == "Real"}
            p0 = self.values[j]
            h = 1e-6 * max(1.0, abs(p0))
            ders, outs = [], []
            c.enter_event_mode()
            for sgn in (1, -1):
                c.set_values([(w.var, p0 + sgn * h)])
                dx = np.zeros(max(L.nx, 1))
                if L.nx:
                    c.check(c._getDx(c.c, dx.ctypes.data_as(ctypes.POINTER(c_double)), L.nx),
                            "fmi2GetDerivatives")
                ders.append(dx[: L.nx])
                outs.append(np.array([c.get_value(by_vr[vr]) for vr in vrs]))
            c.set_values([(w.var, p0)])
            c.new_discrete_states()
            c.enter_continuous_mode()
            dout = (outs[0] - outs[1]) / (2 * h)
            self.fd_me[j] = (w.comp, (ders[0] - ders[1]) / (2 * h), dict(zip(vrs, dout)))

    # ------------------------------------------------------------------ records ----
    def _record_sens(self):
        """d(recorded)/d(wrt) at the current instant (after its events)."""
        m, P, n = self.m, self.P, self.n
        out = np.zeros((len(m.rec_labels), P))
        m.put_state(self._t_now())
        m.propagate(self._t_now(), m.rhs_ops)
        if self.fd_params:
            self._fd_columns(self._t_now())
        self._gen += 1
        if self.clin is not None and not self.rec_me and P:
            dV = np.zeros((P, self.nslot))
            self.clin.run(np.ascontiguousarray(self.S[:, :n]), self.dheld, dV, None, self.active)
            if self.rec_input:
                ii, ss, gg = (np.array(x) for x in zip(*self.rec_input))
                out[ii, :] = (dV[:, ss] * gg).T
            if self.rec_cs:
                ii, ss = (np.array(x) for x in zip(*self.rec_cs))
                out[ii, :] = dV[:, ss].T
            for i, j in self.rec_param:
                out[i, j] = 1.0 if self.active[j] else 0.0
            return out
        dV = np.zeros(self.nslot)
        for j in range(P):
            dV[:] = self.dheld[j]
            self._seed_pass(self.S[j, :n] if n else np.zeros(0), j, dV)
            fd = self.fd_me.get(j)
            for idx, fn, comp, vrs in self.rec_me:
                out[idx, j] = fn()
                if fd is not None and fd[0] == comp:
                    out[idx, j] += [fd[2].get(vr, 0.0) for vr in vrs]
            for i, slot, gain in self.rec_input:
                out[i, j] = gain * dV[slot]
            for i, slot in self.rec_cs:
                out[i, j] = dV[slot]
        for i, j in self.rec_param:
            out[i, j] = 1.0 if self.active[j] else 0.0
        return out

    def _t_now(self):
        return self._t if hasattr(self, "_t") else 0.0

    # -------------------------------------------------------------- integration ----
    def _sync(self):
        """x and S from the solver's vector."""
        n = self.n
        if n:
            y = self.solver.yarr
            self.m.X[:n] = y[:n]
            self.S[:, :n] = y[n:].reshape(self.P, n)

    def _reinit(self, t):
        if self.solver is None:
            return
        n = self.n
        y = np.concatenate([self.m.X[:n], self.S[:, :n].ravel()]) if n else np.zeros(1)
        self.solver.reinit(t, y)
        self.m.set_domains(t)

    def _integrate(self, t, t_end, tol_t, hard_end=False):
        import bisect
        m, solver = self.m, self.solver
        while t < t_end - tol_t:
            th = min([x for x in m.next_event.values() if x > t + tol_t] + [math.inf])
            i = bisect.bisect_right(self.static_times, t + tol_t)
            if i < len(self.static_times):
                th = min(th, self.static_times[i])
            t_hard = min(th, t_end) if hard_end else th
            tout = min(t_end, t_hard)
            if t_hard < math.inf:
                solver.set_stop(t_hard)
                m.seg_end = t_hard - tol_t
            else:
                m.seg_end = math.inf
            if self.crhs is not None:
                m.kernel.K.seg_end = m.seg_end      # the left limit of signals at breakpoints
            flag, tr = solver.advance(tout)
            self._t = tr
            self._sync()
            m.put_state(tr)
            at_event = abs(tr - th) <= tol_t and th < math.inf
            step_event = False
            if m.completing and solver.took_step():
                for c in m.completing:
                    ev, term = c.completed_step()
                    step_event |= ev
            if flag == CV_ROOT_RETURN:
                self._state_event(tr, solver.roots())
            elif at_event:
                key = min((x for x in self.sets_at if abs(x - tr) <= tol_t), default=None)
                sets = self.sets_at.get(key, []) if key is not None else []
                m.seg_end = math.inf
                self._event(tr, sets, "time event" if not sets else "scenario event")
            elif step_event:
                self._event(tr, (), "step event")
            else:
                m.seg_end = math.inf
                m.propagate(tr, m.rhs_ops)
            t = tr
        self._t = t
        return t

    # ------------------------------------------------------------------- events -----
    def _fmu_states(self):
        return [(c, c.get_state()) for c in self.m.me]

    def _restore(self, saved, t):
        for c, st in saved:
            c.set_state(st)

    def _free(self, saved):
        for c, st in saved:
            c.free_state(st)

    def _reset_map(self, t, sets, x_minus, dirs, shift=None):
        """R(x- + eps d) - R(x- - eps d) / 2 eps for each direction (dx (n,), j or None),
        R the event iteration at t (with the scenario's sets), from the saved FMU states."""
        m, n = self.m, self.n
        saved = self._fmu_states()
        cols = []
        try:
            for d, j in dirs:
                nd = float(np.max(np.abs(d))) if n else 0.0
                pj = self.wrt[j] if j is not None and self.active[j] and \
                    self.wrt[j].kind == "parameter" and self.wrt[j].var.variability == "tunable" \
                    else None
                if nd == 0 and pj is None:
                    cols.append(np.zeros(n))
                    continue
                eps = 1e-6 * max(1.0, float(np.max(np.abs(x_minus)))) / max(nd, 1e-300) \
                    if nd else 0.0
                if pj is not None:
                    eps_p = 1e-6 * max(1.0, abs(self.values[j]))
                    eps = min(eps, eps_p) if nd else eps_p
                res = []
                for sgn in (1, -1):
                    self._restore(saved, t)
                    m.X[:n] = x_minus + sgn * eps * d + (0.0 if shift is None else shift)
                    m.put_state(t)
                    extra = ()
                    if pj is not None:
                        extra = [_Set(pj.var, self.values[j] + sgn * eps)]
                    m.event_iteration(t, list(extra) + list(sets))
                    res.append(m.X[:n].copy())
                cols.append((res[0] - res[1]) / (2 * eps))
        finally:
            self._restore(saved, t)
            self._free(saved)
            m.X[:n] = x_minus
            m.put_state(t)
        return cols

    def _event(self, t, sets, what):
        """A time event (instant independent of p): s+ = R_x s- + R_p."""
        m, n = self.m, self.n
        x_minus = m.X[:n].copy()
        wrt_set = {(a.var.comp, a.var.vr) for a in sets}
        saved_cols = None
        needs_map = n and self.P and self._event_changes_state(t, sets, x_minus)
        if needs_map:
            saved_cols = self._reset_map(t, sets, x_minus,
                                         [(self.S[j, :n], j) for j in range(self.P)])
        m.put_state(t)
        m.event_iteration(t, sets)
        m.events.append((t, what))
        if saved_cols is not None:
            for j in range(self.P):
                self.S[j, :n] = saved_cols[j]
        for j, w in enumerate(self.wrt):
            if (w.comp, w.var.vr) in wrt_set:
                self.active[j] = False      # set by the scenario: no longer the wrt's value
                if self.clin is not None:
                    self.clin.active[j] = 0
        self._reinit(t)

    def _event_changes_state(self, t, sets, x_minus):
        """Whether the event iteration at t moves a state (tried on saved FMU states)."""
        m, n = self.m, self.n
        saved = self._fmu_states()
        try:
            m.event_iteration(t, list(sets))
            moved = not np.array_equal(m.X[:n], x_minus)
        finally:
            self._restore(saved, t)
            self._free(saved)
            m.X[:n] = x_minus
            m.put_state(t)
        return moved

    def _f(self, t):
        """x' at the FMUs' current state (inputs propagated)."""
        m, n = self.m, self.n
        m.put_state(t)
        m.read_signals(t, m.signals_rhs)
        for op in m.rhs_ops:
            op()
        for f, c, p, nn, chk in m.derivative_calls:
            chk(f(c, p, nn), "fmi2GetDerivatives")
        return m.DX[:n].copy()

    def _z(self, t, x):
        m, n = self.m, self.n
        m.X[:n] = x
        m.put_state(t)
        m.propagate(t, m.rhs_ops)
        m.read_indicators()
        return m.Z[: m.NZ].copy()

    def _state_event(self, t, roots):
        """Saltation: s+ = R_x (s- + f- tau_j) + R_p - f+ tau_j, tau_j = -z_x s_j / (z_x f-)
        (the event time's sensitivity), with z_x by central differences."""
        m, n, P = self.m, self.n, self.P
        x_minus = m.X[:n].copy()
        f_minus = self._f(t)
        i = int(np.flatnonzero(roots)[0])
        h = 1e-7 * max(1.0, float(np.max(np.abs(x_minus))))
        saved = self._fmu_states()

        def zdir(d):            # dz_i along d at the pre-event state, central differences
            nd = float(np.max(np.abs(d)))
            if nd == 0:
                return 0.0
            e = h / nd
            return (self._z(t, x_minus + e * d)[i] - self._z(t, x_minus - e * d)[i]) / (2 * e)
        try:
            zf = zdir(f_minus)
            zs = [zdir(self.S[j, :n]) for j in range(P)]
        finally:
            self._restore(saved, t)
            self._free(saved)
            m.X[:n] = x_minus
            m.put_state(t)
        if P and self._event_changes_state(t, (), x_minus):
            # difference the reset along the switching surface (d_j = s_j + f- tau_j is
            # tangent to it): the perturbed pre-states stay on the event's side, so the
            # FMU's event fires for each of them as it did for x-
            taus = [-zs[j] / zf if zf else 0.0 for j in range(P)]
            d = [self.S[j, :n] + f_minus * taus[j] for j in range(P)]
            # both perturbed pre-states a little past the surface (along f-, as a moment
            # later): the event fires for each whatever the rounding of z(x-); the shift is
            # common to both, so it cancels in the central difference
            shift = f_minus * (1e-9 / abs(zf)) if zf else None
            cols = self._reset_map(t, (), x_minus, [(d[j], j) for j in range(P)], shift)
            m.event_iteration(t, ())
            f_plus = self._f(t)
            for j in range(P):
                self.S[j, :n] = cols[j] - f_plus * taus[j]
        else:
            m.event_iteration(t, ())
        m.read_states()
        m.events.append((t, f"state event: indicator {i + 1}"))
        self._reinit(t)


class _LoopLin:
    def __init__(self, slots):
        self.slots, self.gen, self.lu = slots, -1, None


@dataclass
class _Set:
    """A scenario-style set action (engine._apply_sets reads .var, .value, .text)."""
    var: Var
    value: float
    text: str = "sensitivity perturbation"
