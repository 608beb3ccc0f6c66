"""senslin.c: the sensitivities' linearised pass in C (compiled with gcc at first use into
the kernel's cache folder, named by its hash). SensitivityRun uses it where it applies (no
algebraic loop, no foreign parameter column); otherwise, or without gcc, the Python pass."""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from ctypes import POINTER, c_double, c_long, c_uint, c_void_p
from pathlib import Path

import numpy as np

SRC = Path(__file__).with_name("senslin.c")
CFLAGS = ["-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-std=gnu11"]
_lib = None
BLOCK_SOLVER = True     # False: SUNDIALS' dense solver over the whole augmented system
# our FMUs' cosimGetJacobian in place of a directional call per column, from this many
# columns on (one Jacobian evaluation costs about two directional ones); 0: never
JACOBIAN_FROM = 2
# the Newton matrix's J_x exact from those Jacobians (where every operation has one), not
# by n differenced right-hand sides
EXACT_JX = True
# a step's Newton iterations reuse the ops' Jacobians of its first right-hand side
REUSE_JACOBIANS = True


_SUNDIALS_ADDR: list = []       # the dense solver's functions block_ls_install wraps


class Unavailable(RuntimeError):
    pass


FIELDS = [("P", c_long), ("n", c_long), ("nslot", c_long), ("ncomp", c_long),
          ("nops", c_long), ("cc", c_void_p), ("cf", c_void_p), ("nk", c_void_p),
          ("koff", c_void_p), ("known", c_void_p), ("seed", c_void_p), ("nx", c_void_p),
          ("xoff", c_void_p), ("kind", c_void_p), ("comp", c_void_p), ("cnt", c_void_p),
          ("aoff", c_void_p), ("a", c_void_p), ("b", c_void_p), ("gain", c_void_p),
          ("unk", c_void_p), ("pcomp", c_void_p), ("ppos", c_void_p), ("active", c_void_p),
          ("out", c_void_p), ("failed_op", c_long), ("status", c_long),
          ("rec_out", c_void_p), ("nrecme", c_long)] + [
              (n, c_void_p) for n in ("g_cnt", "g_off", "g_pos", "d_cnt", "d_off", "d_pos",
                                      "d_grp", "d_val", "fmi3", "k3off", "nk3", "nseed3",
                                      "kpos3", "u3off", "nu3", "nsens3", "upos3", "k3", "u3",
                                      "seed3", "sens3", "jf", "joff", "jac", "jk", "jn")]


class Lin(ctypes.Structure):
    _fields_ = FIELDS


class SensRhs(ctypes.Structure):
    _fields_ = [("krhs", c_void_p), ("kplan", c_void_p), ("nvdata", c_void_p),
                ("kroot", c_void_p), ("matdata", c_void_p), ("lin", c_void_p),
                ("dheld", c_void_p), ("dV", c_void_p), ("n", c_long),
                ("calls", c_long), ("failed", c_long), ("jacs", c_long), ("block", c_long),
                ("exact", c_long), ("jx_s", c_void_p), ("jx_held", c_void_p),
                ("jx_dv", c_void_p), ("jx_out", c_void_p), ("reuse", c_long),
                ("jvalid", c_long), ("jt", c_double)]


class SensRec(ctypes.Structure):
    _fields_ = [("r", c_void_p), ("y", c_void_p), ("zbuf", c_void_p), ("sens", c_void_p),
                ("nlab", c_long), ("nin", c_long), ("ncs", c_long), ("npar", c_long),
                ("in_i", c_void_p), ("in_slot", c_void_p), ("in_gain", c_void_p),
                ("cs_i", c_void_p), ("cs_slot", c_void_p), ("par_i", c_void_p),
                ("par_j", c_void_p), ("failed", c_long), ("nme", c_long), ("me_i", c_void_p),
                ("stale", c_long)]


def library():
    global _lib
    if _lib is not None:
        return _lib
    from .kernel import cache_dir, complete_elf
    src = SRC.read_bytes()
    key = hashlib.sha256(src + " ".join(CFLAGS).encode()).hexdigest()[:16]
    d = cache_dir()
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        d = Path(tempfile.gettempdir()) / f"cosim-kernel-{os.getuid()}"
        d.mkdir(mode=0o700, exist_ok=True)
    so = d / f"senslin_{key}.so"
    if so.is_file() and not complete_elf(so):
        so.unlink()
    if not so.is_file():
        from .. import atomic
        with atomic.replacing(so) as tmp:
            try:
                r = subprocess.run(["gcc", *CFLAGS, "-o", str(tmp), "-x", "c", "-"], input=src,
                                   capture_output=True, timeout=120)
            except (OSError, subprocess.TimeoutExpired) as e:
                raise Unavailable(f"cannot compile senslin.c ({e})") from None
            if r.returncode != 0 or not complete_elf(Path(tmp)):
                raise Unavailable("compiling senslin.c failed: "
                                  + r.stderr.decode(errors="replace")[:200])
    lib = ctypes.CDLL(str(so))
    lib.senslin_size.restype = c_long
    if lib.senslin_size() != ctypes.sizeof(Lin):
        raise Unavailable("senslin.c's struct differs from its ctypes mirror")
    lib.sensrhs_size.restype = c_long
    if lib.sensrhs_size() != ctypes.sizeof(SensRhs):
        raise Unavailable("senslin.c's SensRhs differs from its ctypes mirror")
    lib.sensrec_size.restype = c_long
    if lib.sensrec_size() != ctypes.sizeof(SensRec):
        raise Unavailable("senslin.c's SensRec differs from its ctypes mirror")
    lib.block_ls_install.argtypes = [c_void_p] * 5 + [c_long, c_long]
    lib.block_ls_install.restype = c_long
    lib.block_ls_release.argtypes = [c_void_p]
    lib.block_ls_release.restype = None
    lib.lin_pass.argtypes = [POINTER(Lin), c_void_p, c_void_p, c_void_p, c_void_p]
    lib.lin_pass.restype = ctypes.c_int
    _lib = lib
    return lib


def _pinned(keep: list, x, dt) -> int:
    """The address of x as a contiguous array of dt (one element at least, so the address
    is valid), kept alive in `keep` for as long as C holds it."""
    a = np.ascontiguousarray(np.asarray(x, dtype=dt))
    if a.size == 0:
        a = np.zeros(1, dtype=dt)
    keep.append(a)
    return a.ctypes.data


class CLin:
    """The linearised schedule of a SensitivityRun as plain arrays for lin_pass."""

    def __init__(self, run):
        self.lib = library()
        comps = list(run.lin.values())
        index = {L.comp.name: i for i, L in enumerate(comps)}
        keep = self.keep = []

        def arr(x, dt):
            return _pinned(keep, x, dt)
        # FMI 3.0 components: their references are the master's (array elements above the
        # 32-bit range): the calls name whole arrays (Component3.directional_layout)
        is3 = [getattr(L.comp, "version", "2.0") == "3.0" for L in comps]
        koff, known, off = [], [], 0
        for L, three in zip(comps, is3):
            koff.append(off)
            known += [0] * len(L.known) if three else list(L.known)
            off += len(L.known)
        self.seed = np.zeros(max(off, 1))
        kind, comp, cnt, aoff, A, B, gain, unk = [], [], [], [], [], [], [], []

        lay3 = {}           # op index -> the 3.0 layout of its unknowns

        def add(k, c, a, b=None, g=None, u=None):
            if is3[c] and u is not None:
                lay3[len(kind)] = comps[c].comp.directional_layout(list(u))
                u = [0] * len(a)
            kind.append(k)
            comp.append(c)
            cnt.append(len(a))
            aoff.append(len(A))
            A.extend(int(x) for x in a)
            B.extend(int(x) for x in (b if b is not None else [0] * len(a)))
            gain.extend(float(x) for x in (g if g is not None else [0.0] * len(a)))
            unk.extend(int(x) for x in (u if u is not None else [0] * len(a)))
        # a component's last get with no set of it after: its derivatives in the same
        # call (the seeds are those of the end of the pass): one FMU sweep, not two
        merged = {}
        for i, (k, L, data) in enumerate(run.ops):
            if k == "get" and L.nx and not is3[index[L.comp.name]]:   # 3.0: a layout per op
                merged[L.comp.name] = i
            elif k == "set":
                merged.pop(L.comp.name, None)
        # components whose FMU exports cosimGetJacobian (FMI 2.0): one call per op and pass
        jfs = [_jacobian_function(L) if not three and JACOBIAN_FROM and
               run.P >= JACOBIAN_FROM else None for L, three in zip(comps, is3)]
        groups, deps = [], {}          # kind 5: [(known positions)], entry -> [(pos, g)]
        for i, (k, L, data) in enumerate(run.ops):
            c = index[L.comp.name]
            comp5 = None if k != "get" or merged.get(L.comp.name) == i or jfs[c] else \
                _compressed(L, data[2], run.P)
            if k == "set":
                add(0, c, data[0], data[1], data[2])
            elif comp5 is not None:
                fn, slots, vrs = data
                g_of, per_out = comp5
                first = len(A)
                add(5, c, slots, b=[len(groups), len(g_of)] + [0] * (len(slots) - 2),
                    u=vrs)
                groups.extend(g_of)
                for r, row in enumerate(per_out):
                    deps[first + r] = [(pos, g + len(groups) - len(g_of)) for pos, g in row]
            elif merged.get(L.comp.name) == i:
                fn, slots, vrs = data
                xs = list(range(L.off, L.off + L.nx))
                add(3, c, list(slots) + xs, b=[len(slots)] + [0] * (len(slots) + L.nx - 1),
                    u=list(vrs) + list(L.dx_vrs))
            else:
                fn, slots, vrs = data
                add(1, c, slots, u=vrs)
        for L in comps:
            if L.nx and L.comp.name not in merged:
                add(2, index[L.comp.name], range(L.off, L.off + L.nx), u=L.dx_vrs)
        # recorded outputs nothing reads (run.rec_me): at the seeds of the pass's end
        self.rec_me_rows, pos = [], 0
        for idx, _fn, cname, vrs in run.rec_me:
            add(4, index[cname], range(pos, pos + len(vrs)), u=vrs)
            self.rec_me_rows += [int(i) for i in idx]
            pos += len(vrs)
        self.rec_out = np.zeros((max(run.P, 1), max(pos, 1)))
        pcomp = [-1] * run.P
        ppos = [0] * run.P
        for L in comps:
            for j, pos in L.p_pos.items():
                pcomp[j] = index[L.comp.name]
                ppos[j] = pos
        self.active = np.ones(max(run.P, 1), dtype=np.int64)
        keep.append(self.active)
        nmax = max([len(L.known) for L in comps] + [len(x) for x in [cnt]] + [max(cnt or [1]), 1])
        self.out = np.zeros(max(nmax, max(cnt or [1])) + 1)
        self.cc = (c_void_p * max(len(comps), 1))(*[L.comp.c for L in comps])
        self.cf = (c_void_p * max(len(comps), 1))(*[ctypes.cast(
            L.comp.fmu.dll.fmi3GetDirectionalDerivative if three else
            L.comp.fmu.dll.fmi2GetDirectionalDerivative, c_void_p).value
            for L, three in zip(comps, is3)])
        s = self.s = Lin()
        s.P, s.n, s.nslot, s.ncomp, s.nops = run.P, run.n, run.nslot, len(comps), len(kind)
        s.cc, s.cf = ctypes.cast(self.cc, c_void_p), ctypes.cast(self.cf, c_void_p)
        s.nk = arr([len(L.known) for L in comps], np.int64)
        s.koff = arr(koff, np.int64)
        s.known = arr(known, np.uint32)
        s.seed = self.seed.ctypes.data
        s.nx = arr([L.nx for L in comps], np.int64)
        s.xoff = arr([L.off for L in comps], np.int64)
        s.kind, s.comp = arr(kind, np.int64), arr(comp, np.int64)
        s.cnt, s.aoff = arr(cnt, np.int64), arr(aoff, np.int64)
        s.a, s.b = arr(A, np.int64), arr(B, np.int64)
        s.gain, s.unk = arr(gain, np.float64), arr(unk, np.uint32)
        s.pcomp, s.ppos = arr(pcomp, np.int64), arr(ppos, np.int64)
        s.active = self.active.ctypes.data
        s.out = self.out.ctypes.data
        s.rec_out, s.nrecme = self.rec_out.ctypes.data, self.rec_out.shape[1]
        if groups:
            s.g_cnt = arr([len(g) for g in groups], np.int64)
            s.g_off = arr(np.cumsum([0] + [len(g) for g in groups])[:-1], np.int64)
            s.g_pos = arr([p for g in groups for p in g], np.int64)
            rows = [deps.get(e, []) for e in range(len(A))]
            s.d_cnt = arr([len(r) for r in rows], np.int64)
            s.d_off = arr(np.cumsum([0] + [len(r) for r in rows])[:-1], np.int64)
            s.d_pos = arr([p for r in rows for p, _ in r], np.int64)
            s.d_grp = arr([g for r in rows for _, g in r], np.int64)
            self.d_val = np.zeros(max(sum(len(r) for r in rows), 1))
            keep.append(self.d_val)
            s.d_val = self.d_val.ctypes.data
        self.compressed = len(groups)
        self.jacobians = sum(1 for f in jfs if f)
        self.exact_ok = all(kind[o] == 0 or jfs[comp[o]] for o in range(len(kind))) and \
            not groups and bool(kind)
        if self.jacobians:
            joff, size = [], 0
            for o in range(len(kind)):
                if kind[o] != 0 and jfs[comp[o]]:
                    joff.append(size)
                    size += cnt[o] * len(comps[comp[o]].known)
                else:
                    joff.append(-1)
            self.jf = (c_void_p * len(comps))(*[f or None for f in jfs])
            s.jf = ctypes.cast(self.jf, c_void_p)
            s.joff = arr(joff, np.int64)
            self.jac = np.zeros(max(size, 1))
            keep.append(self.jac)
            s.jac = self.jac.ctypes.data
            s.jk = arr(np.zeros(max(size, 1)), np.int64)
            s.jn = arr(np.zeros(max(len(A), 1)), np.int64)
        if any(is3):
            k3, k3off, nk3, nseed3, kpos3 = [], [], [], [], []
            for L, three in zip(comps, is3):
                rvs, pos, nval = L.comp.directional_layout(L.known) if three else ([], [0] * len(L.known), 0)
                k3off.append(len(k3))
                k3 += rvs
                nk3.append(len(rvs))
                nseed3.append(nval)
                kpos3 += pos
            u3, u3off, nu3, nsens3, upos3 = [], [], [], [], [0] * len(A)
            for o in range(len(kind)):
                rvs, pos, nval = lay3.get(o, ([], [], 0))
                u3off.append(len(u3))
                u3 += rvs
                nu3.append(len(rvs))
                nsens3.append(nval)
                upos3[aoff[o]: aoff[o] + len(pos)] = pos
            s.fmi3 = arr([int(x) for x in is3], np.int64)
            s.k3off, s.nk3, s.nseed3 = arr(k3off, np.int64), arr(nk3, np.int64), arr(nseed3, np.int64)
            s.kpos3, s.k3 = arr(kpos3, np.int64), arr(k3, np.uint32)
            s.u3off, s.nu3, s.nsens3 = arr(u3off, np.int64), arr(nu3, np.int64), arr(nsens3, np.int64)
            s.upos3, s.u3 = arr(upos3, np.int64), arr(u3, np.uint32)
            self.seed3 = np.zeros(max(nseed3 + [1]))
            self.sens3 = np.zeros(max(nsens3 + [1]))
            keep += [self.seed3, self.sens3]
            s.seed3, s.sens3 = self.seed3.ctypes.data, self.sens3.ctypes.data
        self.comps = comps
        self.ref = ctypes.byref(s)

    def run(self, S, dheld, dV, dX, active):
        self.active[: len(active)] = active
        r = self.lib.lin_pass(self.ref, S.ctypes.data, dheld.ctypes.data, dV.ctypes.data,
                              dX.ctypes.data if dX is not None else None)
        if r:
            op = self.s.failed_op
            c = self.comps[int(np.frombuffer((ctypes.c_int64 * self.s.nops).from_address(
                self.s.comp), dtype=np.int64)[op])].comp
            c.check(int(self.s.status), c.DIRECTIONAL)

    def rhs(self, kernel, dheld, dV, n):
        """(address of sens_rhs, its user data): CVODE calls the kernel's right-hand side
        and this pass without Python. dheld and dV must stay the arrays given."""
        from fmpy.sundials.libraries import sundials_core
        r = self.r = SensRhs()
        r.krhs, r.kplan, r.kroot = kernel.rhs_fn, kernel.ptr, kernel.root_fn
        r.nvdata = ctypes.cast(sundials_core.N_VGetArrayPointer, c_void_p).value
        from fmpy.sundials.libraries import sundials_sunmatrixdense
        r.matdata = ctypes.cast(sundials_sunmatrixdense.SUNDenseMatrix_Data, c_void_p).value
        r.lin = ctypes.addressof(self.s)
        r.dheld, r.dV, r.n = dheld.ctypes.data, dV.ctypes.data, n
        self.rhs_keep = [dheld, dV]
        if EXACT_JX and n and self.exact_ok:
            nslot = max(int(self.s.nslot), 1)
            bufs = [np.eye(n), np.zeros((n, nslot)), np.zeros((n, nslot)), np.zeros((n, n))]
            self.rhs_keep += bufs
            r.jx_s, r.jx_held, r.jx_dv, r.jx_out = [b.ctypes.data for b in bufs]
            r.exact = 1
        r.reuse = int(REUSE_JACOBIANS and self.exact_ok)
        return (ctypes.cast(self.lib.sens_rhs, c_void_p).value,
                ctypes.cast(self.lib.sens_root, c_void_p).value, ctypes.addressof(r))

    def use_jacobian(self, solver):
        """The block-diagonal Newton Jacobian (sens_jac) on this solver."""
        from fmpy.sundials.libraries import sundials_cvode
        f = sundials_cvode["CVodeSetJacFn"]
        f.argtypes, f.restype = [c_void_p, c_void_p], ctypes.c_int
        if f(solver.mem, ctypes.cast(self.lib.sens_jac, c_void_p).value) < 0:
            raise Unavailable("CVodeSetJacFn failed")

    def use_block_solver(self, solver, n):
        """The Newton systems solved block by block (senslin.c's block_ls_install) on this
        solver, whose matrix sens_jac then fills in its first block only. False (the dense
        solver stays) where the SUNDIALS build's tables are not the ones expected."""
        from fmpy.sundials.libraries import (sundials_core, sundials_sunlinsoldense,
                                             sundials_sunmatrixdense)
        if not BLOCK_SOLVER:
            return False
        if not _SUNDIALS_ADDR:           # looked up once per process

            def addr(lib, name):
                return ctypes.cast(lib[name], c_void_p).value
            _SUNDIALS_ADDR[:] = [addr(sundials_sunlinsoldense, "SUNLinSolSetup_Dense"),
                                 addr(sundials_sunlinsoldense, "SUNLinSolSolve_Dense"),
                                 addr(sundials_sunmatrixdense, "SUNDenseMatrix_Data"),
                                 addr(sundials_core, "N_VGetArrayPointer")]
        ok = self.lib.block_ls_install(solver.LS, *_SUNDIALS_ADDR, solver.n, n) == 0
        if ok:
            self.r.block = 1
            solver.on_close = lambda: self.lib.block_ls_release(solver.LS)
        return ok

    def recorder(self, run, solver, sens):
        """(address of sens_record, its user data) for kernel.c's record hook: each
        recorded row's sensitivities into sens (rows, labels, P), as run._record_sens.
        The maps are built once; each run gives its solver vector and sens array."""
        q = getattr(self, "q", None)
        if q is not None:
            self.rec_keep[0] = sens
            self.r.jvalid = 0
            q.r, q.y, q.sens, q.stale, q.failed = ctypes.addressof(self.r), solver.y, \
                sens.ctypes.data, 1, 0
            return ctypes.cast(self.lib.sens_record, c_void_p).value, ctypes.addressof(q)
        keep = self.rec_keep = [sens]

        def arr(x, dt):
            return _pinned(keep, x, dt)
        q = self.q = SensRec()
        q.r, q.y, q.sens = ctypes.addressof(self.r), solver.y, sens.ctypes.data
        q.zbuf = arr(np.zeros(max(run.m.NZ, 1)), np.float64)
        q.nlab = sens.shape[1]
        q.nin, q.ncs, q.npar = len(run.rec_input), len(run.rec_cs), len(run.rec_param)
        q.in_i = arr([x[0] for x in run.rec_input], np.int64)
        q.in_slot = arr([x[1] for x in run.rec_input], np.int64)
        q.in_gain = arr([x[2] for x in run.rec_input], np.float64)
        q.cs_i = arr([x[0] for x in run.rec_cs], np.int64)
        q.cs_slot = arr([x[1] for x in run.rec_cs], np.int64)
        q.par_i = arr([x[0] for x in run.rec_param], np.int64)
        q.par_j = arr([x[1] for x in run.rec_param], np.int64)
        q.nme, q.me_i = len(self.rec_me_rows), arr(self.rec_me_rows, np.int64)
        q.stale = 1
        return ctypes.cast(self.lib.sens_record, c_void_p).value, ctypes.addressof(q)


_JAC_CACHE: dict = {}


def _jacobian_function(L):
    """The address of cosimGetJacobian in L's FMU where its description declares it (our
    FMI 2.0 FMUs, `<ParameterDerivatives ... jacobian="cosimGetJacobian"/>`), else None."""
    import zipfile
    path = str(L.cp.path)
    if path not in _JAC_CACHE:
        try:
            with zipfile.ZipFile(path) as z:
                text = z.read("modelDescription.xml").decode("utf-8", "replace")
        except (OSError, KeyError, zipfile.BadZipFile):
            text = ""
        _JAC_CACHE[path] = 'jacobian="cosimGetJacobian"' in text
    if not _JAC_CACHE[path]:
        return None
    try:
        return ctypes.cast(L.comp.fmu.dll.cosimGetJacobian, c_void_p).value
    except AttributeError:
        return None


def _compressed(L, vrs, P):
    """A get of outputs whose declared dependencies (the model structure's, exact for our
    FMUs, which generate them from casadi's sparsity) let fewer FMU calls than columns give
    its Jacobian: groups of knowns no output depends on two of (greedy colouring), and per
    output its (known position, group) pairs. None where it does not pay or is not safe:
    a foreign FMU, parameters of this component among the columns (FMI 2.0 dependencies
    leave parameters out), or an output without declared dependencies."""
    from .sensitivity import has_parameter_derivatives
    if L.params or not has_parameter_derivatives(L.cp.path) or \
            str(getattr(L.cp.md, "fmiVersion", "2")).startswith("3"):
        return None
    outs = {u.variable.valueReference: u for u in L.cp.md.outputs}
    pos = {vr: i for i, vr in enumerate(L.known)}
    rows = []
    for vr in vrs:
        u = outs.get(vr)
        if u is None or u.dependencies is None:
            return None
        rows.append(sorted({pos[d.valueReference] for d in u.dependencies
                            if d.valueReference in pos}))
    colour: dict[int, int] = {}
    for k in sorted({p for r in rows for p in r}):
        taken = {colour[q] for r in rows if k in r for q in r if q in colour}
        colour[k] = next(c for c in range(len(taken) + 1) if c not in taken)
    ng = max(colour.values(), default=-1) + 1
    if ng >= P or len(vrs) < 2:
        return None
    groups = [[k for k, c in colour.items() if c == g] for g in range(ng)]
    return groups, [[(p, colour[p]) for p in r] for r in rows]
