"""A thin CVODE driver over the SUNDIALS libraries that ship with fmpy.

fmpy's own CVodeSolver drives a single FMU; the master needs one solver over the stacked
states of several FMUs with its own right-hand side, root function, stop times (so no
step crosses a time event) and restarts. The callbacks receive raw addresses: the master
copies the state vector into its fixed buffer with one memmove, so that every FMU call
uses pointers computed once.
"""
from __future__ import annotations

import ctypes
from ctypes import CFUNCTYPE, byref, c_double, c_int, c_long, c_void_p

import numpy as np
from fmpy.sundials.libraries import sundials_core, sundials_cvode, sundials_nvecserial
from fmpy.sundials.libraries import sundials_sunlinsoldense, sundials_sunmatrixdense

RHS = CFUNCTYPE(c_int, c_double, c_void_p, c_void_p, c_void_p)
ROOT = CFUNCTYPE(c_int, c_double, c_void_p, c_void_p, c_void_p)
CV_ADAMS, CV_BDF, CV_NORMAL = 1, 2, 1
CV_SUCCESS, CV_TSTOP_RETURN, CV_ROOT_RETURN = 0, 1, 2


def _fn(lib, name, argtypes, restype=c_int):
    f = lib[name]           # a fresh function object: fmpy's own prototypes stay untouched
    f.argtypes, f.restype = argtypes, restype
    return f


_ctx_create = _fn(sundials_core, "SUNContext_Create", [c_int, c_void_p])
_ctx_free = _fn(sundials_core, "SUNContext_Free", [c_void_p])
_nv_new = _fn(sundials_nvecserial, "N_VNew_Serial", [c_long, c_void_p], c_void_p)
_nv_destroy = _fn(sundials_core, "N_VDestroy", [c_void_p], None)
_nv_data = _fn(sundials_core, "N_VGetArrayPointer", [c_void_p], c_void_p)
_mat = _fn(sundials_sunmatrixdense, "SUNDenseMatrix", [c_long, c_long, c_void_p], c_void_p)
_mat_destroy = _fn(sundials_core, "SUNMatDestroy", [c_void_p], None)
_ls = _fn(sundials_sunlinsoldense, "SUNLinSol_Dense", [c_void_p, c_void_p, c_void_p], c_void_p)
_ls_free = _fn(sundials_core, "SUNLinSolFree", [c_void_p])
_create = _fn(sundials_cvode, "CVodeCreate", [c_int, c_void_p], c_void_p)
_init = _fn(sundials_cvode, "CVodeInit", [c_void_p, RHS, c_double, c_void_p])
_reinit = _fn(sundials_cvode, "CVodeReInit", [c_void_p, c_double, c_void_p])
_svtol = _fn(sundials_cvode, "CVodeSVtolerances", [c_void_p, c_double, c_void_p])
_rootinit = _fn(sundials_cvode, "CVodeRootInit", [c_void_p, c_int, ROOT])
_setls = _fn(sundials_cvode, "CVodeSetLinearSolver", [c_void_p, c_void_p, c_void_p])
_maxstep = _fn(sundials_cvode, "CVodeSetMaxStep", [c_void_p, c_double])
_maxnum = _fn(sundials_cvode, "CVodeSetMaxNumSteps", [c_void_p, c_long])
_stoptime = _fn(sundials_cvode, "CVodeSetStopTime", [c_void_p, c_double])
_clearstop = _fn(sundials_cvode, "CVodeClearStopTime", [c_void_p])
_noinact = _fn(sundials_cvode, "CVodeSetNoInactiveRootWarn", [c_void_p])
_cvode = _fn(sundials_cvode, "CVode", [c_void_p, c_double, c_void_p, c_void_p, c_int])
_rootinfo = _fn(sundials_cvode, "CVodeGetRootInfo", [c_void_p, c_void_p])
_free = _fn(sundials_cvode, "CVodeFree", [c_void_p], None)
_userdata = _fn(sundials_cvode, "CVodeSetUserData", [c_void_p, c_void_p])
_nsteps = _fn(sundials_cvode, "CVodeGetNumSteps", [c_void_p, c_void_p])
_nrhs = _fn(sundials_cvode, "CVodeGetNumRhsEvals", [c_void_p, c_void_p])
_tcur = _fn(sundials_cvode, "CVodeGetCurrentTime", [c_void_p, c_void_p])
_laststep = _fn(sundials_cvode, "CVodeGetLastStep", [c_void_p, c_void_p])
_initstep = _fn(sundials_cvode, "CVodeSetInitStep", [c_void_p, c_double])
ERRFN = CFUNCTYPE(None, c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, c_int,
                  c_void_p, c_void_p)
_clear_err = _fn(sundials_core, "SUNContext_ClearErrHandlers", [c_void_p])
_push_err = _fn(sundials_core, "SUNContext_PushErrHandler", [c_void_p, ERRFN, c_void_p])


class CVodeError(RuntimeError):
    pass


class Cvode:
    """CVODE with a dense direct linear solver (difference-quotient Jacobian)."""

    def __init__(self, n, nz, rhs, root, t0, y0, rtol, atol, method="bdf", max_step=np.inf,
                 max_num_steps=50_000, user_data=None, block=None):
        """rhs/root: Python callables or addresses of C functions (then `user_data` is the
        pointer CVODE passes them). `block`: the Newton matrix is `block` x `block` (a
        block-diagonal system whose solver, put in afterwards, solves every block with it:
        senslin.c's block_ls_install)."""
        self.n, self.nz = n, nz
        self.ctx = c_void_p()
        if _ctx_create(0, byref(self.ctx)) != 0:
            raise CVodeError("SUNContext_Create failed")
        # keep SUNDIALS from printing to stderr: its message goes into the exception instead
        self.last_error = ""
        self._errfn = ERRFN(self._on_error)
        _clear_err(self.ctx)
        _push_err(self.ctx, self._errfn, None)
        self.y = _nv_new(n, self.ctx)
        self.abstol = _nv_new(n, self.ctx)
        self.yarr = np.ctypeslib.as_array((c_double * n).from_address(_nv_data(self.y)))
        self.yarr[:] = y0
        np.ctypeslib.as_array((c_double * n).from_address(_nv_data(self.abstol)))[:] = atol
        self.mem = _create(CV_BDF if method == "bdf" else CV_ADAMS, self.ctx)
        self._rhs = RHS(rhs)       # kept referenced: CVODE holds the raw pointers
        self._root = ROOT(root)
        self._ok(_init(self.mem, self._rhs, t0, self.y), "CVodeInit")
        if user_data is not None:
            self._ok(_userdata(self.mem, user_data), "CVodeSetUserData")
        self._ok(_svtol(self.mem, rtol, self.abstol), "CVodeSVtolerances")
        if nz:
            self._ok(_rootinit(self.mem, nz, self._root), "CVodeRootInit")
            _noinact(self.mem)
        nm = block or n
        self._yb = _nv_new(nm, self.ctx) if block else None      # only sizes the solver
        self.A = _mat(nm, nm, self.ctx)
        self.LS = _ls(self._yb or self.y, self.A, self.ctx)
        self._ok(_setls(self.mem, self.LS, self.A), "CVodeSetLinearSolver")
        if np.isfinite(max_step):
            self._ok(_maxstep(self.mem, max_step), "CVodeSetMaxStep")
        self._ok(_maxnum(self.mem, max_num_steps), "CVodeSetMaxNumSteps")
        self.tret = c_double(t0)
        self.rootsfound = (c_int * max(nz, 1))()
        self.stop = None
        self._tcur = c_double(t0)
        self._tcur_ref = byref(self._tcur)
        self._tret_ref = byref(self.tret)
        self._last_tcur = t0
        self.on_close = None        # called before the linear solver is freed

    def _on_error(self, line, func, file, msg, code, data, ctx):
        self.last_error = (msg or b"").decode("utf-8", "replace")

    def took_step(self) -> bool:
        """Whether CVODE advanced its internal time since the last call (an accepted step)."""
        _tcur(self.mem, self._tcur_ref)
        new = self._tcur.value != self._last_tcur
        self._last_tcur = self._tcur.value
        return new

    @staticmethod
    def _ok(flag, what):
        if flag < 0:
            raise CVodeError(f"{what} failed (flag {flag})")

    def set_stop(self, t):
        if self.stop != t:
            self._ok(_stoptime(self.mem, t), "CVodeSetStopTime")
            self.stop = t

    def clear_stop(self):
        if self.stop is not None:
            _clearstop(self.mem)
            self.stop = None

    def advance(self, tout):
        """Integrate towards tout; returns (flag, t reached). y holds the state at t."""
        flag = _cvode(self.mem, tout, self.y, self._tret_ref, CV_NORMAL)
        if flag == CV_TSTOP_RETURN:
            self.stop = None        # CVODE disables a stop time once reached
        if flag < 0:
            raise CVodeError(_FLAGS.get(flag, f"CVODE flag {flag}") +
                             f" at t = {self.tret.value:.9g} s")
        return flag, self.tret.value

    def roots(self) -> np.ndarray:
        self._ok(_rootinfo(self.mem, self.rootsfound), "CVodeGetRootInfo")
        return np.array(self.rootsfound[: self.nz])

    def reinit(self, t, y, warm=False):
        """Restart at (t, y). `warm`: begin with the last step size instead of CVODE's own
        estimate (a periodic restart, e.g. at every co-simulation exchange)."""
        h = c_double(0.0)
        if warm:
            _laststep(self.mem, byref(h))
        self.yarr[:] = y
        self._ok(_reinit(self.mem, t, self.y), "CVodeReInit")
        _initstep(self.mem, h.value if warm and h.value > 0 else 0.0)
        self.stop = None
        self._last_tcur = t

    def stats(self):
        a, b = c_long(), c_long()
        _nsteps(self.mem, byref(a))
        _nrhs(self.mem, byref(b))
        return {"steps_since_restart": a.value}

    def close(self):
        if self.mem:
            m = c_void_p(self.mem)
            _free(byref(m))
            self.mem = None
            if self.on_close is not None:
                self.on_close()
            _ls_free(self.LS)
            _mat_destroy(self.A)
            _nv_destroy(self.y)
            if self._yb:
                _nv_destroy(self._yb)
            _nv_destroy(self.abstol)
            _ctx_free(byref(self.ctx))

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


_FLAGS = {
    -1: "too much work (50 000 solver steps within one output interval: diverging or "
        "extremely stiff)",
    -2: "too much accuracy requested", -3: "error test failed repeatedly (the model may be "
    "diverging or discontinuous)", -4: "convergence failures (stiff or diverging model)",
    -6: "linear solver setup failed", -8: "the right-hand side failed",
    -9: "the first right-hand-side call failed", -10: "repeated right-hand-side errors",
    -12: "the root function failed",
}
