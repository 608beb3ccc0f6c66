"""The compiled fast path of the master: build kernel.c, fill its plan, drive its loop.

kernel.c is compiled with gcc at first use into a per-user cache directory
($COSIM_CACHE, else $XDG_CACHE_HOME/cosim, else ~/.cache/cosim), named by the hash of its
source and flags, so an edited kernel is rebuilt and an unchanged one loaded. `prepare`
turns a wired Master into one KPlan (or says why the kernel does not apply); `run_loop`
replaces the Python loop of Master._run: the kernel runs the stretches between events and
returns here for what Python handles (events, event iterations after co-simulation steps,
scenario sets of a co-simulation-only run, errors), with the same Master methods the
Python path uses; the model-exchange restart after a co-simulation step (event iteration,
CVodeReInit) runs in the kernel, as engine.py does it.
"""
from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time as _time
from ctypes import POINTER, Structure, c_double, c_int, c_int64, c_int8, c_uint, c_void_p
from pathlib import Path

import numpy as np

from .. import atomic
from ..scenario import signal_kinds
from . import interrupt
from .component import FMUCallError
from .cvode import _FLAGS, CVodeError, sundials_core, sundials_cvode

SRC = Path(__file__).with_name("kernel.c")
CFLAGS = ["-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-std=gnu11",
          "-pthread"]

_P = c_void_p
_I64P, _DP, _UP = POINTER(c_int64), POINTER(c_double), POINTER(c_uint)


def _check_types(m):
    """KernelUnavailable unless the component of every value the kernel moves can hand it
    to the kernel (Component.kernel_refusal: FMI 3.0 moves Float64 values and reads Int32
    scalars; the rest runs on the Python engine)."""
    def specs(ss):
        for sp in ss:
            if sp[0] == "loop":
                yield from specs(sp[1])
            else:
                yield sp
    for sp in specs(m.op_specs):
        why = m.comps[sp[1]].kernel_refusal(sp[2], "Float64")
        if why:
            raise KernelUnavailable(why)
    for r in m.plan.record:
        if r.var is not None:
            want = {"Real": "Float64", "Integer": "Int32"}.get(r.var.type, r.var.type)
            why = m.comps[r.comp].kernel_refusal([r.var.vr], want)
            if why:
                raise KernelUnavailable(why)


def _real_vrs(m, comp, vrs):
    """The FMU's value references of one get/set call (Component.kernel_vrs)."""
    try:
        return m.comps[comp].kernel_vrs(vrs)
    except ValueError as e:
        raise KernelUnavailable(str(e)) from None


def _array_call(m, comp, vrs, setter=False):
    """How the kernel moves elements of arrays (Component.kernel_array_call), or None."""
    return m.comps[comp].kernel_array_call(vrs, setter)


class KComp(Structure):
    _fields_ = [("c", _P)] + [(n, _P) for n in (
        "setTime", "setX", "getX", "getDx", "getZ", "completed", "getReal", "setReal",
        "getInteger", "getBoolean", "doStep", "enterEvent", "enterCont", "newDiscrete")] + [
            (n, c_int64) for n in ("nx", "nz", "xoff", "zoff", "is_me", "needs_completed",
                                   "cs_due", "me_index", "feeds_me", "fmi")] + [
            ("last_t", c_double), ("getDD", _P)]


class KOp(Structure):
    pass


KOp._fields_ = [("kind", c_int64), ("comp", c_int64), ("n", c_int64), ("vrs", _UP),
                ("slot", c_int64), ("idx", _I64P), ("gain", _DP), ("buf", _DP),
                ("members", POINTER(KOp)), ("nmembers", c_int64), ("alt", POINTER(KOp)),
                ("due_comp", c_int64), ("max_iter", c_int64), ("tol", c_double),
                ("jac", _DP), ("jac_ok", _I64P), ("nvr", c_int64), ("dd_n", c_int64)] + [
                    (n, _I64P) for n in ("dd_comp", "dd_col", "dd_off", "dd_cnt", "dd_rows")] + [
                    ("dd_known", _UP), ("dd_unk", _UP), ("dd_gain", _DP), ("dd_buf", _DP),
                    ("ntot", c_int64), ("pick", _I64P), ("shp", POINTER(_DP)),
                    ("flat_sh", POINTER(_DP)), ("call", _DP), ("offset", _DP)]


class KSig(Structure):
    _fields_ = [("kind", c_int64), ("width", c_int64), ("slot", c_int64), ("rhs", c_int64),
                ("n", c_int64), ("t", _DP), ("v", _DP), ("nbp", c_int64), ("bp", _DP),
                ("a", _DP), ("b", _DP), ("p", c_double * 6)]


class KRec(Structure):
    _fields_ = [("kind", c_int64), ("comp", c_int64), ("n", c_int64), ("vrs", _UP),
                ("src", _I64P), ("elem", _I64P), ("col", _I64P), ("dbuf", _DP),
                ("ibuf", POINTER(c_int)), ("nvr", c_int64), ("ntot", c_int64),
                ("pick", _I64P), ("call", _DP)]


def _f(names, t):
    return [(n, t) for n in names.split()]


class KPlan(Structure):
    _fields_ = (_f("ncomp nfull nrhs nsig nrec", c_int64) +
                [("comps", POINTER(KComp)), ("full", POINTER(KOp)), ("rhs", POINTER(KOp)),
                 ("sigs", POINTER(KSig)), ("recs", POINTER(KRec))] +
                _f("V X DX Z zoff row data", _DP) + _f("NX NZ nrow ncols", c_int64) +
                [("grid", _DP), ("is_rec", POINTER(c_int8))] + _f("last k rec_i", c_int64) +
                [("tol_t", c_double)] + _f("cvmem y nvdata cvode setstop gettcur reinit initstep", _P) +
                [("stop_set", c_int64), ("stop_val", c_double), ("last_tcur", c_double),
                 ("static_times", _DP), ("nstatic", c_int64), ("next_event", _DP),
                 ("nnext", c_int64), ("hard_valid", c_int64), ("hard_cache", c_double),
                 ("seg_end", c_double)] +
                _f("phase has_me has_ops cs_every terminated term_comp n_rhs yield_every",
                   c_int64) + _f("t ti t_end tr next_pending term_t", c_double) +
                _f("hard_end cvflag err_comp err_what err_status cb_err", c_int64) +
                _f("err_t err_h", c_double) + [("comm", POINTER(KOp))] +
                _f("ncomm has_cs", c_int64) + [("me_slots", _I64P), ("nme", c_int64),
                                                 ("held", _DP)] +
                [("loop_fail", c_int64), ("loop_err", c_double)] +
                _f("loop_solves loop_iters loop_evals k_stop", c_int64) +
                [("last_yield", c_double), ("k10", c_int64)] +
                _f("loop_jacs loop_dds", c_int64) + [("pool", _P), ("par_stepped", c_int64)] +
                _f("rec_hook rec_user", _P))


RET_END, RET_DIVERGED, RET_ROOT, RET_TIME, RET_STEP, RET_CS, RET_SETS, RET_FMU, RET_CVODE, \
    RET_PROGRESS, RET_BAD, RET_NOCONV, RET_REINIT, RET_PAUSE = range(14)
P_TOP, P_INTEG_START, P_INTEGRATE, P_AFTER_EVENT = range(4)
# kernel.c's W_* codes: the KComp field whose call failed (Component.call_name names it)
WHAT = {1: "setTime", 2: "setX", 3: "getX", 4: "getDx", 5: "getZ", 6: "getReal",
        7: "setReal", 8: "getInteger", 9: "getBoolean", 10: "completed", 11: "doStep",
        12: "enterEvent", 13: "newDiscrete", 14: "enterCont", 15: "getDD"}


class KernelUnavailable(Exception):
    """The kernel does not apply (its message says why); the Python path runs instead."""


def cache_dir() -> Path:
    base = os.environ.get("COSIM_CACHE")
    if base:
        return Path(base) / "kernel"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "cosim" / "kernel"


_lib = None
GCC_TIMEOUT_S = 120


def _source() -> bytes:
    """kernel.c's bytes, from the folder or from a zip the package was imported from."""
    if SRC.is_file():
        return SRC.read_bytes()
    import pkgutil
    data = pkgutil.get_data(__package__, SRC.name)
    if data is None:
        raise KernelUnavailable(f"{SRC.name} is not in the cosim package")
    return data


def complete_elf(path: Path) -> bool:
    """A whole 64-bit ELF file (cosim.elf: a truncated library passes the magic only)."""
    from ..elf import whole_elf_file
    return whole_elf_file(path)


def library():
    """The compiled kernel (ctypes.CDLL), built on first use."""
    global _lib
    if _lib is not None:
        return _lib
    src = _source()
    key = hashlib.sha256(src + " ".join(CFLAGS).encode()).hexdigest()[:16]
    d = cache_dir()
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:     # no writable cache (read-only home): a per-user temporary folder
        d = Path(tempfile.gettempdir()) / f"cosim-kernel-{os.getuid()}"
        d.mkdir(mode=0o700, exist_ok=True)
    so = d / f"kernel_{key}.so"
    if so.is_file() and not complete_elf(so):
        so.unlink()                  # truncated or not a library: loading it would SIGBUS
    if not so.is_file():
        if shutil.which("gcc") is None:
            raise KernelUnavailable("gcc not found on PATH (needed once to compile the kernel)")
        # atomic: concurrent processes never load half a file
        with atomic.replacing(so) as tmp:
            try:     # from stdin: the source may sit in a zip the package was sent as
                r = subprocess.run(["gcc", *CFLAGS, "-o", str(tmp), "-x", "c", "-", "-lm"],
                                   input=src, capture_output=True, timeout=GCC_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                raise KernelUnavailable(f"compiling {SRC.name} took over {GCC_TIMEOUT_S} s "
                                        "(gcc stopped)") from None
            if r.returncode != 0:
                why = r.stderr.decode(errors="replace").strip()[:300]
                raise KernelUnavailable(f"compiling {SRC.name} failed: {why}")
            if not complete_elf(tmp):
                raise KernelUnavailable(f"compiling {SRC.name} gave no shared library "
                                        "(not an ELF file); nothing cached")
    lib = ctypes.CDLL(str(so))
    sizes = (c_int64 * 5)()
    lib.kernel_sizes(sizes)
    want = [ctypes.sizeof(x) for x in (KPlan, KComp, KOp, KSig, KRec)]
    if list(sizes) != want:
        raise KernelUnavailable(f"kernel struct sizes {list(sizes)} != ctypes mirror {want}")
    lib.kernel_advance.argtypes = [c_void_p]
    lib.kernel_advance.restype = c_int
    lib.kernel_pool_new.argtypes = [c_void_p, c_int64, c_void_p]
    lib.kernel_pool_new.restype = c_void_p
    lib.kernel_pool_free.argtypes = [c_void_p]
    lib.kernel_pool_free.restype = None
    lib.kernel_pool_rounds.argtypes = [c_void_p, c_void_p]
    lib.kernel_pool_rounds.restype = None
    _lib = lib
    return lib


def _free_pool(lib, pool, pid):
    """Join the pool's threads, in the process that started them (a forked child has none
    to join: there the memory is left to the process's end)."""
    if os.getpid() == pid:
        lib.kernel_pool_free(pool)


def _addr(fn) -> int:
    return ctypes.cast(fn, c_void_p).value


class Kernel:
    """One KPlan for one wired Master, and the arrays it points into (kept alive here)."""

    def __init__(self, m):
        _check_types(m)
        self.lib = library()
        self.m = m
        self._keep = []
        K = self.K = KPlan()
        self.ptr = ctypes.addressof(K)
        self.advance_fn = self.lib.kernel_advance
        names = list(m.comps)
        self.index = {n: i for i, n in enumerate(names)}
        self.names = names
        comps = (KComp * max(len(names), 1))()
        xoff = zoff = n_me = 0
        for i, n in enumerate(names):
            c, kc = m.comps[n], comps[i]
            kc.c = c.address
            kc.fmi, kc.last_t = c.KERNEL_FMI, math.nan
            fns = c.kernel_functions()
            for field in ("getReal", "setReal", "getInteger", "getBoolean", "getDD"):
                if field in fns:
                    setattr(kc, field, _addr(fns[field]))
            if c.interface == "me":
                kc.is_me = 1
                for field in ("setTime", "setX", "getX", "getDx", "getZ", "completed",
                              "enterEvent", "enterCont", "newDiscrete"):
                    if field in fns:            # FMI 1.0 has no event or continuous mode
                        setattr(kc, field, _addr(fns[field]))
                kc.nx, kc.nz, kc.xoff, kc.zoff = c.nx, c.nz, xoff, zoff
                kc.needs_completed = int(c.needs_completed_step)
                kc.me_index = n_me
                n_me += 1
                xoff += c.nx
                zoff += c.nz
            else:
                kc.doStep = _addr(fns["doStep"])
                kc.cs_due = 1          # per run (depends on the grid step)
        self.comps = comps
        K.ncomp = len(names)
        K.comps = comps
        full, rhs, comm = [], [], []
        self.loop_names = []           # per loop KOp (its .slot): its unknowns' labels
        for spec in m.op_specs:
            if spec[0] == "loop":
                op_comm, op_event, op_rhs = self._loop_ops(spec)
                comm.append(op_comm)
                full.append(op_event)
                rhs.append(op_rhs)
                continue
            op = self._plain_op(spec)
            kind, comp = spec[0], spec[1]
            comm.append(op)             # Master.comm_ops (the kernel has no discrete sets)
            if kind == "get" and m.comps[comp].interface == "cs":
                continue                # read at its communication points only
            full.append(op)
            if m.comps[comp].interface == "me":
                rhs.append(op)
        K.full, K.nfull = self._structs(KOp, full), len(full)
        K.comm, K.ncomm = self._structs(KOp, comm), len(comm)
        K.loop_fail = -1
        self._after_ops(names, comps, rhs)
        self.lanes = self._pool(names, getattr(m.sc, "threads", 1))

    def _pool(self, names, threads):
        """communication.threads: the CS components on `threads` lanes (round robin, in the
        plan's order), stepped in parallel at each communication point (kernel.c KPool).
        A component whose FMU declares canBeInstantiatedOnlyOncePerProcess (process-wide
        state) steps on the caller's lane 0. Returns the number of lanes in use (1: none)."""
        cs = [i for i, n in enumerate(names) if self.m.comps[n].interface == "cs"]
        free = [i for i in cs if not getattr(self.m.comps[names[i]].md.coSimulation,
                                             "canBeInstantiatedOnlyOncePerProcess", False)]
        nl = min(int(threads or 1), len(free) + (len(free) < len(cs)))
        if nl < 2:
            return 1
        lane = [-1] * len(names)
        for i in cs:
            lane[i] = 0
        first = 0 if len(free) == len(cs) else 1   # lane 0 has the once-per-process ones
        for j, i in enumerate(free):
            lane[i] = (first + j) % nl
        arr = (c_int64 * max(len(lane), 1))(*lane)
        pool = self.lib.kernel_pool_new(self.ptr, nl, arr)
        if not pool:
            return 1            # no threads to be had: the serial loop, the same results
        self.K.pool = pool
        self._pool_pid = os.getpid()     # a forked child has the pool but not its threads
        import weakref
        weakref.finalize(self, _free_pool, self.lib, pool, self._pool_pid)
        self._rounds0 = (0, 0)
        return nl

    def pool_rounds(self) -> tuple[int, int]:
        """(rounds one after the other, rounds on the lanes) since this run's start."""
        out = (c_int64 * 2)()
        self.lib.kernel_pool_rounds(self.K.pool, out)
        return out[0] - self._rounds0[0], out[1] - self._rounds0[1]

    def _plain_op(self, spec):
        op = KOp()
        kind, comp, vrs = spec[0], spec[1], spec[2]
        op.kind, op.comp, op.n = (0 if kind == "get" else 1), self.index[comp], len(vrs)
        arr = _array_call(self.m, comp, vrs, setter=kind != "get")
        if arr is None:
            real = _real_vrs(self.m, comp, vrs)
            op.vrs, op.nvr = self._arr(c_uint, real), len(real)
        else:
            self._elements(op, arr)
        if kind == "get":
            op.slot = spec[3]
        else:
            op.idx = self._arr(c_int64, spec[3])
            op.gain = self._arr(c_double, spec[4])
            if any(x != 0.0 for x in spec[5]):      # NULL otherwise: v * gain, bit for bit
                op.offset = self._arr(c_double, spec[5])
            op.buf = self._arr(c_double, [0.0] * len(vrs))
        return op

    def _loop_op(self, specs, names, solver=None):
        """One loop variant: its members, unknowns (the members' get slots, in order), and
        the kept Jacobian of the Python engine's solver of the same members (shared)."""
        m, sc = self.m, self.m.sc.solver
        op = KOp()
        op.kind, op.comp, op.due_comp = 2, -1, -1
        members = [self._plain_op(x) for x in specs]
        slots = [x[3] + i for x in specs if x[0] == "get" for i in range(len(x[2]))]
        n = len(slots)
        op.n, op.idx = n, self._arr(c_int64, slots)
        op.members, op.nmembers = self._structs(KOp, members), len(members)
        op.buf = self._arr(c_double, [0.0] * max(n * (2 * n + 6), 1))
        op.max_iter, op.tol = sc.loop_max_iter, sc.loop_tol
        op.dd_n = -1                   # forward differences unless the solver has entries
        if n:
            self._keep += [solver.J, solver.jac_ok]
            op.jac = ctypes.cast(solver.J.ctypes.data, _DP)
            op.jac_ok = ctypes.cast(solver.jac_ok.ctypes.data, _I64P)
            if solver.dd_spec is not None:
                self._directional(op, solver.dd_spec)
        self._loop_by_id = getattr(self, "_loop_by_id", [])
        self._loop_by_id.append(op)
        op.slot = len(self.loop_names)
        self.loop_names.append(list(names))
        return op

    def _directional(self, op, spec):
        """The loop Jacobian from directional derivatives: the Python solver's entries
        (engine._loop_directional) as the KOp's dd_* arrays, in the same order."""
        offs, unk, rows = [], [], []
        for _, _, _, _, u, r in spec:
            offs.append(len(unk))
            unk += u
            rows += r
        op.dd_n = len(spec)
        op.dd_comp = self._arr(c_int64, [self.index[e[0]] for e in spec] or [0])
        op.dd_known = self._arr(c_uint, [e[1] for e in spec] or [0])
        op.dd_gain = self._arr(c_double, [e[2] for e in spec] or [0.0])
        op.dd_col = self._arr(c_int64, [e[3] for e in spec] or [0])
        op.dd_off = self._arr(c_int64, offs or [0])
        op.dd_cnt = self._arr(c_int64, [len(e[4]) for e in spec] or [0])
        op.dd_unk = self._arr(c_uint, unk or [0])
        op.dd_rows = self._arr(c_int64, rows or [0])
        op.dd_buf = self._arr(c_double, [0.0] * max(len(unk), 1))

    def _loop_ops(self, spec):
        """A loop's variants as engine.py builds them: at a communication point (all
        members; its CS components held, i.e. the event variant, when they are not due),
        in event iterations (no CS outputs read) and in right-hand sides (ME members only)."""
        m = self.m
        specs, names, recs = spec[1], spec[2], m.loop_recs[spec[3]]
        get_names = iter(names)
        named = [(x, [next(get_names) for _ in x[2]] if x[0] == "get" else []) for x in specs]

        def variant(keep):
            kept = [(x, nm) for x, nm in named if keep(x)]
            # the Python engine's solver of the same members (Master._loop_op: by members)
            py = m.loop_op(recs, lambda r: keep(r["spec"]))
            return self._loop_op([x for x, _ in kept], [n for _, nms in kept for n in nms],
                                 py if hasattr(py, "jac_ok") else None)

        iface = {x[1]: m.comps[x[1]].interface for x in specs}
        cs = sorted({x[1] for x in specs if iface[x[1]] == "cs"})
        steps = {m.cs_step.get(c) or m.sc.step for c in cs}
        if len(steps) > 1:
            raise KernelUnavailable("an algebraic loop joins co-simulation components with "
                                    "different steps (the Python engine solves it)")
        full = variant(lambda x: True)
        event = variant(lambda x: not (x[0] == "get" and iface[x[1]] == "cs"))
        rhs = variant(lambda x: iface[x[1]] == "me")
        if cs:
            full.due_comp = self.index[cs[0]]
            full.alt = ctypes.pointer(event)
            self._keep.append(full.alt)
        else:
            full = event
        return full, event, rhs

    def _after_ops(self, names, comps, rhs):
        K, m = self.K, self.m
        K.has_cs = int(any(c.interface == "cs" for c in m.comps.values()))
        fed = {cn for cn, keys in m.plan.cs_outputs_to_me().items() if keys}
        for i, n in enumerate(names):
            comps[i].feeds_me = int(n in fed)
        K.rhs, K.nrhs = self._structs(KOp, rhs), len(rhs)
        self._n_static = len(self._keep)     # what follows depends on signals (rewired)
        self._signals()
        self._records()
        for f in ("V", "X", "DX", "Z", "zoff", "row"):
            setattr(K, f, ctypes.cast(getattr(m, f).ctypes.data, _DP))
        K.NX, K.NZ, K.nrow, K.ncols = m.NX, m.NZ, len(m.row), len(m.rec_labels)
        K.nvdata = _addr(sundials_core.N_VGetArrayPointer)
        K.cvode = _addr(sundials_cvode.CVode)
        K.setstop = _addr(sundials_cvode.CVodeSetStopTime)
        K.gettcur = _addr(sundials_cvode.CVodeGetCurrentTime)
        K.reinit = _addr(sundials_cvode.CVodeReInit)
        K.initstep = _addr(sundials_cvode.CVodeSetInitStep)
        me = [c for c in m.comps.values() if c.interface == "me"]
        self.next_names = [c.name for c in me]
        self.next_event = np.full(max(len(me), 1), math.inf)
        K.next_event, K.nnext = ctypes.cast(self.next_event.ctypes.data, _DP), len(me)
        self.rhs_fn = _addr(self.lib.kernel_rhs)
        self.root_fn = _addr(self.lib.kernel_root)

    def rewire_signals(self):
        """After Master.use_signals: the signal tables and record columns again."""
        del self._keep[self._n_static:]      # the old tables (the kernel is not running)
        self._signals()
        self._records()
        self.K.row = ctypes.cast(self.m.row.ctypes.data, _DP)

    # -- packing helpers --------------------------------------------------------------------
    def _elements(self, op, arr):
        """A KOp's or KRec's fields for some elements of FMI 3.0 arrays (_array_call)."""
        op.vrs, op.nvr, op.ntot = self._arr(c_uint, arr["rvs"]), len(arr["rvs"]), arr["ntot"]
        op.pick = self._arr(c_int64, arr["pick"])
        op.call = self._arr(c_double, [0.0] * arr["ntot"])
        if "shp" in arr:
            op.shp = ctypes.cast(self._arr(ctypes.c_void_p, arr["shp"]), POINTER(_DP))
            op.flat_sh = ctypes.cast(self._arr(ctypes.c_void_p, arr["flat_sh"]), POINTER(_DP))

    def _arr(self, t, values):
        a = (t * max(len(values), 1))(*values)
        self._keep.append(a)
        return ctypes.cast(a, POINTER(t))

    def _np(self, a):
        a = np.ascontiguousarray(a, dtype=float)
        self._keep.append(a)
        return ctypes.cast(a.ctypes.data, _DP)

    def _structs(self, t, items):
        a = (t * max(len(items), 1))(*items)
        self._keep.append(a)
        return ctypes.cast(a, POINTER(t))

    def _signals(self):
        m = self.m
        rhs_names = {s.name for s, _, _ in m.signals_rhs}
        entries = [(s, a, 1 if s.name in rhs_names else 0) for s, a, _ in m.signals_used]
        self.sig_index = {s.name: i for i, (s, _, _) in enumerate(entries)}
        for r in m.plan.record:
            if r.signal is not None and r.signal not in self.sig_index:
                self.sig_index[r.signal] = len(entries)
                entries.append((m.signals[r.signal], 0, -1))      # recorded, never in V
        out = []
        for s, slot, rhs in entries:
            k = KSig()
            k.width, k.slot, k.rhs = s.width, slot, rhs
            try:        # how each kind is encoded: cosim.scenario.signal_kinds
                enc = signal_kinds.kernel_encoding(s)
            except ValueError as e:
                raise KernelUnavailable(f"signal {s.name!r}: {e}") from None
            if enc is None:
                raise KernelUnavailable(f"signal {s.name!r} is a {type(s).__name__}, "
                                        "which the kernel does not evaluate")
            k.kind, fields = enc
            for f, val in fields.items():
                if f in ("n", "nbp"):
                    setattr(k, f, val)
                elif f == "p":
                    k.p[:len(val)] = val
                else:
                    setattr(k, f, self._np(val))
            if rhs < 0 and s.width > 64:
                raise KernelUnavailable(f"recorded signal {s.name!r} wider than 64")
            out.append(k)
        self.K.sigs, self.K.nsig = self._structs(KSig, out), len(out)

    def _records(self):
        """The record columns as engine.Master._recorders reads them (same values)."""
        m = self.m
        groups = []
        from_v, by_comp, sigs = [], {}, []
        for col, r in enumerate(m.plan.record):
            if r.var is not None:
                # ME outputs from V, and CS ones that wait for no input (under
                # communication.order: jacobi every CS output, as sampled); other CS outputs
                # read from the FMU at the record instant
                if (r.comp, r.var.key) in m.slot and (
                        m.comps[r.comp].interface == "me" or m.sc.order == "jacobi"
                        or m.plan.reads_before_inputs(r.comp, r.var.key)):
                    from_v.append((col, m.slot[(r.comp, r.var.key)]))
                elif r.var.type == "String":
                    raise KernelUnavailable(f"{r.label} is a String")
                else:
                    by_comp.setdefault((r.comp, r.var.type), []).append((col, r.var.vr))
            elif r.signal is not None:
                sigs.append((col, self.sig_index[r.signal], r.index))
        if from_v:
            g = KRec()
            g.kind, g.n = 0, len(from_v)
            g.col = self._arr(c_int64, [c for c, _ in from_v])
            g.src = self._arr(c_int64, [s for _, s in from_v])
            groups.append(g)
        for (comp, typ), items in by_comp.items():
            g = KRec()
            g.kind = {"Real": 1, "Integer": 2, "Enumeration": 2, "Boolean": 3}[typ]
            g.comp, g.n = self.index[comp], len(items)
            arr = _array_call(m, comp, [vr for _, vr in items]) if typ == "Real" else None
            if arr is None:
                real = _real_vrs(m, comp, [vr for _, vr in items])
                g.vrs, g.nvr = self._arr(c_uint, real), len(real)
            else:
                self._elements(g, arr)
            g.col = self._arr(c_int64, [c for c, _ in items])
            g.dbuf = self._arr(c_double, [0.0] * len(items))
            g.ibuf = self._arr(c_int, [0] * len(items))
            groups.append(g)
        if sigs:
            g = KRec()
            g.kind, g.n = 4, len(sigs)
            g.col = self._arr(c_int64, [c for c, _, _ in sigs])
            g.src = self._arr(c_int64, [s for _, s, _ in sigs])
            g.elem = self._arr(c_int64, [e for _, _, e in sigs])
            groups.append(g)
        self.K.recs, self.K.nrec = self._structs(KRec, groups), len(groups)

    # -- one run ------------------------------------------------------------------------------
    def start(self, grid, is_rec, data, static_times, cs_due, solver, next_pending, tol_t):
        m, K = self.m, self.K
        if getattr(self, "_grid_of", None) is not grid:      # the same grid run after run
            self._grid_of = grid
            self._grid_keep = [np.ascontiguousarray(grid, float), np.asarray(is_rec, np.int8)]
        self._run_keep = self._grid_keep + [np.asarray(static_times or [0.0], float)]
        K.grid = ctypes.cast(self._run_keep[0].ctypes.data, _DP)
        K.is_rec = ctypes.cast(self._run_keep[1].ctypes.data, POINTER(c_int8))
        K.static_times = ctypes.cast(self._run_keep[2].ctypes.data, _DP)
        K.nstatic = len(static_times)
        K.data = ctypes.cast(data.ctypes.data, _DP)
        K.last, K.k, K.rec_i, K.k10 = len(grid) - 1, 0, 0, 0
        K.loop_fail, K.loop_solves, K.loop_iters, K.loop_evals = -1, 0, 0, 0
        K.loop_jacs = K.loop_dds = K.par_stepped = 0
        if self.lanes > 1 and os.getpid() != self._pool_pid:
            K.pool, self.lanes = None, 1         # forked: step one after the other
        if self.lanes > 1:
            out = (c_int64 * 2)()
            self.lib.kernel_pool_rounds(K.pool, out)
            self._rounds0 = (out[0], out[1])
        K.tol_t = tol_t
        for i, n in enumerate(self.names):
            self.comps[i].c = m.comps[n].address     # FMI 1.0 ME: a reset re-instantiates
            if n in cs_due:
                self.comps[i].cs_due = cs_due[n]
        K.cs_every = int(all(d == 1 for d in cs_due.values()))
        K.has_me = int(bool(m.me))
        K.has_ops = int(bool(m.full_ops or m.signals_used))
        K.phase, K.t, K.terminated, K.term_comp, K.n_rhs = P_TOP, float(grid[0]), 0, -1, 0
        K.yield_every = 256     # back in Python now and then: progress lines, Ctrl-C (2^n)
        K.last_yield = 0.0      # (kernel.c: at most every 50 ms)
        K.err_comp, K.cb_err, K.cvflag = -1, 0, 0
        K.next_pending = next_pending
        K.hard_valid = 0
        # what the ME part reads from CS outputs, and its values at the last restart
        # (the same array Master._cs_restart updates)
        me_slots, held = m.cs_hold
        slots = np.ascontiguousarray(me_slots, dtype=np.int64)
        self._run_keep.append(slots)
        K.me_slots = ctypes.cast(slots.ctypes.data, _I64P)
        K.nme = len(slots)
        K.held = ctypes.cast(held.ctypes.data, _DP)
        self.solver = solver
        if solver is not None:
            K.cvmem, K.y = solver.mem, solver.y
        else:
            K.cvmem = K.y = None

    def _to_c(self):
        m, K, s = self.m, self.K, self.solver
        K.seg_end = m.seg_end
        if m.terminated:
            K.terminated = 1
        if m.hard_stop_changed():        # an event was handled: the next hard stop changes
            K.hard_valid = 0
        ne = m.next_event
        for i, n in enumerate(self.next_names):
            self.next_event[i] = ne.get(n, math.inf)
        if s is not None:
            K.stop_set = int(s.stop is not None)
            K.stop_val = s.stop if s.stop is not None else 0.0
            K.last_tcur = s._last_tcur

    def _to_py(self):
        m, K, s = self.m, self.K, self.solver
        m.seg_end = K.seg_end
        for i, n in enumerate(self.next_names):     # the kernel's event iterations set them
            m.next_event[n] = float(self.next_event[i])
        if K.term_comp >= 0:
            m.terminate_at(K.term_t, f"{self.names[K.term_comp]} asked to terminate at t = "
                         f"{K.term_t:.9g} s ({m.comps[self.names[K.term_comp]].COMPLETED})")
            K.term_comp = -1
        if s is not None:
            s.stop = K.stop_val if K.stop_set else None
            s._last_tcur = K.last_tcur

    def _loop_error(self):
        """The loop the kernel could not solve, in the words of loops.LoopSolver."""
        from .loops import LoopNotConverged, not_converged_message
        K, i = self.K, int(self.K.loop_fail)
        names = self.loop_names[i]
        op = self._loop_by_id[i]
        y = [float(self.m.V[op.idx[j]]) for j in range(op.n)]
        return LoopNotConverged(not_converged_message(names, int(op.max_iter), float(K.loop_err),
                                                      float(op.tol), y))

    def _fmu_error(self):
        K = self.K
        if K.loop_fail >= 0:
            return self._loop_error()
        c = self.m.comps[self.names[K.err_comp]]
        what = c.call_name(WHAT[K.err_what]) if K.err_what in WHAT else "FMI call"
        if K.err_what == 11:
            what = f"{c.DO_STEP}(t={K.err_t:g}, h={K.err_h:g})"
        elif K.err_what == 15:
            what = c.DIRECTIONAL
        try:
            c._fail(what, int(K.err_status))
        except FMUCallError as e:
            return e
        return FMUCallError(f"{c.name}: {what} failed")

    def _finish_steps(self, failed):
        """fmi2DoStep of the CS components due at K.k that come after `failed` (the one
        that ended the run), in the kernel's order."""
        K, m = self.K, self.m
        if K.par_stepped:       # a parallel round: every due component was stepped
            return
        k, t = int(K.k), float(K.t)
        for i in range(failed + 1, len(self.names)):
            kc = self.comps[i]
            if kc.is_me or not (K.cs_every or k % kc.cs_due == 0):
                continue
            kk = min(k + kc.cs_due, int(K.last))
            g = self._run_keep[0]
            h = (g[k + 1] if kc.cs_due == 1 else g[kk]) - t
            c = m.comps[self.names[i]]
            st = c._doStep(c.c, t, h, 1)
            if st > 1:
                t_end = c.cs_terminated() if st == 2 else None
                if t_end is None:
                    c._fail(f"{c.DO_STEP}(t={t:g}, h={h:g})", st)

    # the names the stepping algorithms that drive kernel_advance themselves use (the
    # sensitivities' loop; engine.py when Python takes over a paused run)
    to_c = _to_c                # the Master's per-run fields into the kernel's
    to_py = _to_py              # and back, after kernel_advance returned
    fmu_error = _fmu_error      # the FMUCallError (or loop failure) the kernel flagged

    def run_loop(self, sets_at, pending_sets, static_times):
        """Master._run's loop on the kernel, a generator like it: it pauses (yields) before
        grid point m.pause_k. Returns (diverged_at, failure)."""
        from .engine import MasterError
        m, K, solver, lib = self.m, self.K, self.solver, self.lib
        advance, ptr = self.advance_fn, self.ptr
        tol_t = K.tol_t
        last_report = _time.perf_counter()
        try:
            # fast: resumed from a pause where Python touched nothing (Master._sync_kernel
            # was not called): the kernel's fields are the truth, go straight on. `code`:
            # what Session.advance got from the kernel itself (its own fast path), if any.
            fast, code = False, None
            while True:
                if code is None:
                    K.k_stop = int(min(m.pause_k, 2 ** 62))
                    if not fast:
                        self._to_c()
                    code = advance(ptr)
                if fast and code == RET_PAUSE:
                    interrupt.check()
                    m.kernel_paused = True
                    code = yield
                    fast = m.kernel_paused
                    continue
                m.kernel_paused = False
                self._to_py()
                interrupt.check()        # a signal during the C stretch stops here
                if code == RET_PAUSE:
                    m.paused_at = (int(K.k), float(K.t), int(K.rec_i))
                    m.kernel_paused = True        # the fast path, until Python syncs
                    code = yield
                    fast = m.kernel_paused
                    if not fast:
                        K.k, K.t, K.rec_i = m.paused_at[0], m.paused_at[1], m.paused_at[2]
                        K.k10 = m.paused_at[0] % 10
                    continue
                fast, code, cur = False, None, code
                if cur == RET_END:
                    break
                if cur == RET_DIVERGED:
                    return K.t, None
                tr = K.tr
                if cur == RET_ROOT:
                    names = m.root_names(solver.roots())
                    m.handle_time_event(tr, (), solver, what="state event: " + names)
                    K.phase = P_AFTER_EVENT
                elif cur == RET_TIME:
                    t_key = min((x for x in sets_at if abs(x - tr) <= tol_t), default=None)
                    sets = sets_at.get(t_key, []) if t_key is not None else []
                    fmu_ev = [n for n, x in m.next_event.items() if abs(x - tr) <= tol_t]
                    what = ", ".join((["time event: " + ", ".join(fmu_ev)] if fmu_ev else [])
                                     + (["scenario event"] if sets else []))
                    m.handle_time_event(tr, sets, solver, what or "signal breakpoint")
                    K.phase = P_AFTER_EVENT
                elif cur == RET_STEP:
                    m.handle_time_event(tr, (), solver, what="step event")
                    K.phase = P_AFTER_EVENT
                elif cur == RET_SETS:
                    m.apply_due_sets(K.t, pending_sets, tol_t)
                    K.next_pending = pending_sets[0][0] if pending_sets else math.inf
                elif cur == RET_PROGRESS:
                    if m.progress and _time.perf_counter() - last_report > 2.0:
                        last_report = _time.perf_counter()
                        print(m.progress_line(float(K.t)), file=sys.stderr, flush=True)
                elif cur == RET_FMU:
                    if K.err_what == 11 and K.err_status == 2:       # fmi2Discard in DoStep
                        c = m.comps[self.names[K.err_comp]]
                        lt = self.comps[K.err_comp].last_t
                        t_end = c.cs_terminated(None if math.isnan(lt) else lt)
                        if t_end is not None:
                            m.terminate_at(t_end, f"{c.name} ended the simulation in {c.DO_STEP}("
                                         f"t={K.err_t:.9g}, h={K.err_h:g}) at t = {t_end:.9g} s "
                                         f"({c.ENDED})")
                            if not m.ends_at(self._run_keep[0][K.k + 1], tol_t):
                                break
                            # it reached t_k+1: the other due steps at k, as Master._run
                            # makes them, then on to t_k+1 for the last valid sample
                            self._finish_steps(int(K.err_comp))
                            K.terminated, K.phase, K.err_comp = 1, P_INTEG_START, -1
                            continue
                    raise self._fmu_error()
                elif cur == RET_CVODE:
                    if K.cb_err:
                        raise MasterError(f"at t = {K.t:.9g} s: {self._fmu_error()}")
                    flag = int(K.cvflag)
                    return None, ("solver stopped: " + _FLAGS.get(flag, f"CVODE flag {flag}")
                                  + f" at t = {tr:.9g} s")
                elif cur == RET_NOCONV:
                    raise MasterError(f"event iteration at t = {tr:.9g} s did not converge "
                                      "in 100 rounds")
                elif cur == RET_REINIT:
                    return None, f"solver stopped: CVodeReInit failed (flag {K.cvflag})"
                elif cur == RET_BAD:
                    return None, f"solver stopped: CVodeSetStopTime failed (flag {K.cvflag})"
                else:
                    raise MasterError(f"kernel returned unknown code {cur}")
        except CVodeError as e:       # a restart (CVodeReInit) failed in an event handler
            return None, f"solver stopped: {e}"
        finally:
            m.n_rhs = K.n_rhs
            for key, f in (("solves", "loop_solves"), ("iterations", "loop_iters"),
                           ("evaluations", "loop_evals"), ("jacobians", "loop_jacs"),
                           ("directional", "loop_dds")):
                m.loop_stats[key] += int(getattr(K, f))
                setattr(K, f, 0)
        return None, None
