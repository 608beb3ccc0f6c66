"""One FMU instance behind fast, vectorised get/set calls.

fmpy's wrappers build ctypes arrays on every call; a master calls get/set thousands of times
per simulated second, so here the value-reference arrays and value buffers are built once
and the raw C functions are called with fixed pointers.
"""
from __future__ import annotations

import atexit
import ctypes
import math
import os
import shutil
import tempfile
from ctypes import POINTER, byref, c_double, c_int, c_uint
from pathlib import Path

import numpy as np
from fmpy import extract
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2EventInfo)
from fmpy import calloc, free

_DBL = POINTER(c_double)
_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class FMUCallError(RuntimeError):
    """An FMI call returned fmi2Error/fmi2Fatal (or fmi2Discard where it matters)."""


def ptr(arr: np.ndarray, offset: int = 0):
    """A double* to arr[offset] (arr must be a contiguous float64 array that outlives it)."""
    return ctypes.cast(arr.ctypes.data + 8 * offset, _DBL)


# Extracted FMUs are reused within a process (many scenarios on the same FMU) while the file
# is unchanged, and removed when the process exits: normally, on an error, and on SIGINT /
# SIGTERM (cosim.master.interrupt turns those into a normal unwinding). Folders are named
# cosim_<pid>_...; those of processes that no longer exist (killed with SIGKILL) are removed
# by the next run.
_extract_cache: dict[tuple, str] = {}
_swept = False


def _sweep_stale():
    global _swept
    if _swept:
        return
    _swept = True
    for d in Path(tempfile.gettempdir()).glob("cosim_*_*"):
        pid = d.name.split("_")[1]
        if pid.isdigit() and not Path(f"/proc/{pid}").exists() and d.is_dir():
            shutil.rmtree(d, ignore_errors=True)


def _check_members(path: Path):
    """Refuse an archive that is not a zip or whose member names escape the folder."""
    import zipfile
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except (zipfile.BadZipFile, OSError) as e:
        raise FMUCallError(f"{path}: not an FMU (not a readable zip archive: {e})") from None
    for n in names:
        parts = n.replace("\\", "/").split("/")
        if n.startswith(("/", "\\")) or ".." in parts or (len(n) > 1 and n[1] == ":"):
            raise FMUCallError(f"{path}: member {n[:80]!r} is an absolute path or contains "
                               "'..'; refusing to extract it")


def _unzip(path: Path) -> str:
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _extract_cache:
        _sweep_stale()
        _check_members(path)
        d = tempfile.mkdtemp(prefix=f"cosim_{os.getpid()}_")
        try:
            _extract_cache[key] = extract(str(path), unzipdir=d)
        except Exception as e:
            shutil.rmtree(d, ignore_errors=True)
            raise FMUCallError(f"{path}: cannot extract ({e})") from None
    return _extract_cache[key]


# fmpy's wrapper of a loaded FMU library costs ~10 ms to build (it introspects every binding),
# more than a whole run on the compiled kernel. A freed instance's wrapper (library still
# loaded) is kept here and instantiated again by the next Component of the same FMU, so a
# fresh run pays fmi2Instantiate only. Keyed by unzip directory, model identifier, interface.
_spare: dict[tuple, list] = {}


@atexit.register
def cleanup_extracted():
    for pool in _spare.values():
        for fmu in pool:
            try:
                fmu.freeLibrary()
            except Exception:
                pass
    _spare.clear()
    for d in _extract_cache.values():
        shutil.rmtree(d, ignore_errors=True)
    _extract_cache.clear()


class Component:
    """An instantiated FMU (model exchange or co-simulation). Constructing one for an FMI
    3.0 model description gives a component3.Component3 (the same methods)."""
    version = "2.0"
    # the calls named in messages (Component3 names its own)
    DO_STEP, ENDED = "fmi2DoStep", "fmi2Discard, fmi2Terminated"
    NEW_DISCRETE, COMPLETED = "fmi2NewDiscreteStates", "fmi2CompletedIntegratorStep"

    def __new__(cls, name=None, path=None, md=None, interface=None):
        if cls is Component and str(getattr(md, "fmiVersion", "")).startswith("3"):
            from .component3 import Component3
            return super().__new__(Component3)
        return super().__new__(cls)

    def __init__(self, name: str, path: Path, md, interface: str):
        self.name, self.md, self.interface = name, md, interface
        self.log: list[str] = []
        self._load(path, FMU2Model if interface == "me" else FMU2Slave)
        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._call("instantiate", lambda: self.fmu.instantiate(callbacks=self._callbacks))
        self.c = self.fmu.component
        dll = self.fmu.dll
        self._getReal, self._setReal = dll.fmi2GetReal, dll.fmi2SetReal
        self._getInteger, self._setInteger = dll.fmi2GetInteger, dll.fmi2SetInteger
        self._getBoolean, self._setBoolean = dll.fmi2GetBoolean, dll.fmi2SetBoolean
        self._reset = dll.fmi2Reset
        self.needs_completed_step = bool(interface == "me" and
                                         md.modelExchange.needsCompletedIntegratorStep)
        self.nx = md.numberOfContinuousStates if interface == "me" else 0
        self.nz = md.numberOfEventIndicators if interface == "me" else 0
        if interface == "me":
            self._setTime = dll.fmi2SetTime
            self._setX, self._getX = dll.fmi2SetContinuousStates, dll.fmi2GetContinuousStates
            self._getDx, self._getZ = dll.fmi2GetDerivatives, dll.fmi2GetEventIndicators
            self._enterEvent, self._enterCont = dll.fmi2EnterEventMode, dll.fmi2EnterContinuousTimeMode
            self._newDiscrete = dll.fmi2NewDiscreteStates
            self._completed = dll.fmi2CompletedIntegratorStep
            self._event_info = fmi2EventInfo()
        else:
            self._doStep = dll.fmi2DoStep

    def _load(self, path: Path, cls):
        """self.fmu: a spare fmpy wrapper of this FMU (its library already loaded), or a new
        one of class `cls` (FMU2Model/FMU2Slave, FMU3Model/FMU3Slave)."""
        md, name = self.md, self.name
        unzip = _unzip(path)
        part = md.modelExchange if self.interface == "me" else md.coSimulation
        self._key = (unzip, part.modelIdentifier, self.interface, md.guid)
        self._released = False
        pool = _spare.get(self._key)
        if pool:
            self.fmu = pool.pop()
            self.fmu.instanceName = name
            return
        cwd = os.getcwd()
        try:
            self.fmu = cls(guid=md.guid, unzipDirectory=unzip,
                           modelIdentifier=part.modelIdentifier, instanceName=name)
        except Exception as e:      # no binary for this platform, a broken library, ...
            # fmpy changes into the binaries/ folder to load the library and does not
            # change back when loading fails: relative output paths would land there
            os.chdir(cwd)
            raise FMUCallError(f"{name}: cannot load the binary of {path.name} "
                               f"({str(e).splitlines()[0] if str(e) else type(e).__name__})"
                               ) from None

    # -- errors ----------------------------------------------------------------------------
    def _log(self, env, instance, status, category, message):
        msg = (message or b"").decode("utf-8", "replace")
        self.log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] {msg}")
        del self.log[:-20]

    def _fail(self, what, status):
        tail = ("; FMU says: " + " | ".join(self.log[-3:])) if self.log else ""
        raise FMUCallError(f"{self.name}: {what} returned {_STATUS[status] if 0 <= status < 6 else status}{tail}")

    def _call(self, what, fn):
        try:
            return fn()
        except Exception as e:  # fmpy raises FMICallException / generic Exception
            tail = ("; FMU says: " + " | ".join(self.log[-3:])) if self.log else ""
            raise FMUCallError(f"{self.name}: {what} failed ({e}){tail}") from None

    def check(self, status, what):
        if status > 1:
            self._fail(what, status)

    # -- set-up ----------------------------------------------------------------------------
    def setup(self, start, stop, tol=None):
        self._call("fmi2SetupExperiment",
                   lambda: self.fmu.setupExperiment(tolerance=tol, startTime=start, stopTime=stop))

    def enter_init(self):
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_init(self):
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def set_values(self, pairs, what="fmi2Set"):
        """Set (Var, value) pairs, one call per type, each with its type's accessor
        (an Enumeration is set with fmi2SetInteger, as FMI 2.0 says)."""
        reals = [(v.vr, x) for v, x in pairs if v.type == "Real"]
        ints = [(v.vr, int(round(x))) for v, x in pairs if v.type in ("Integer", "Enumeration")]
        bools = [(v.vr, int(bool(x))) for v, x in pairs if v.type == "Boolean"]
        strs = [(v.vr, str(x)) for v, x in pairs if v.type == "String"]
        if reals:
            vr = (c_uint * len(reals))(*[r[0] for r in reals])
            val = (c_double * len(reals))(*[r[1] for r in reals])
            self.check(self._setReal(self.c, vr, len(reals), val), what + "Real")
        for kind, items, fn in (("Integer", ints, self._setInteger),
                                ("Boolean", bools, self._setBoolean)):
            if items:
                vr = (c_uint * len(items))(*[r[0] for r in items])
                val = (c_int * len(items))(*[r[1] for r in items])
                self.check(fn(self.c, vr, len(items), val), what + kind)
        if strs:
            self.string_writer([r[0] for r in strs])([r[1] for r in strs])

    def get_value(self, v):
        """The current value of one variable (Var), with its type's accessor."""
        if v.type == "String":
            return self.string_reader([v.vr])()[0]
        out = np.zeros(1)
        self.typed_reader(v.type, [v.vr], out)()
        return bool(out[0]) if v.type == "Boolean" else (
            int(out[0]) if v.type in ("Integer", "Enumeration") else float(out[0]))

    def get_state(self):
        """fmi2GetFMUstate: an opaque handle (free it with free_state)."""
        if not self.md.modelExchange and self.interface == "me" or not getattr(
                self.md.modelExchange if self.interface == "me" else self.md.coSimulation,
                "canGetAndSetFMUstate", False):
            raise FMUCallError(f"{self.name}: the FMU cannot get and set its state "
                               "(canGetAndSetFMUstate is false)")
        st = ctypes.c_void_p()
        self.check(self.fmu.dll.fmi2GetFMUstate(self.c, ctypes.byref(st)), "fmi2GetFMUstate")
        return st

    def set_state(self, st):
        self.check(self.fmu.dll.fmi2SetFMUstate(self.c, st), "fmi2SetFMUstate")

    def free_state(self, st):
        if not self._released and st:
            self.fmu.dll.fmi2FreeFMUstate(self.c, ctypes.byref(st))

    def reset(self):
        """fmi2Reset: back to the state fmi2Instantiate left (a new run on this instance)."""
        self.log.clear()
        self.check(self._reset(self.c), "fmi2Reset")

    def terminate(self):
        """fmi2Terminate and fmi2FreeInstance; the loaded library is kept for the next
        instance of this FMU (see _spare)."""
        if self._released:
            return
        self._released = True
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.fmi2FreeInstance(self.fmu.component)
        except Exception:
            return      # an instance that failed to free: its wrapper is not reused
        self.fmu.component = None
        _spare.setdefault(self._key, []).append(self.fmu)

    # -- fast vectorised access ------------------------------------------------------------
    def real_reader(self, vrs, out: np.ndarray, offset: int = 0):
        """A no-argument function reading the Reals `vrs` into out[offset:offset+n]."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        p = ptr(out, offset)
        f, c, check = self._getReal, self.c, self.check

        def read():
            s = f(c, vra, n, p)
            if s > 1:
                check(s, "fmi2GetReal")
        return read

    def real_writer(self, vrs, buf: np.ndarray):
        """A no-argument function writing buf (len(vrs) values) to the Reals `vrs`."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        p = ptr(buf)
        f, c, check = self._setReal, self.c, self.check

        def write():
            s = f(c, vra, n, p)
            if s > 1:
                check(s, "fmi2SetReal")
        return write

    # -- directional derivatives (the Jacobian of an algebraic loop) -------------------------
    DIRECTIONAL = "fmi2GetDirectionalDerivative"

    def provides_directional(self) -> bool:
        """Whether the model description offers fmi2GetDirectionalDerivative for this
        interface."""
        part = self.md.modelExchange if self.interface == "me" else self.md.coSimulation
        return bool(part is not None and part.providesDirectionalDerivative)

    def directional_vrs(self, vrs):
        """The value references a directional-derivative call names for the variables
        `vrs` (FMI 2.0: themselves)."""
        return list(vrs)

    def directional_column(self, unknowns, known):
        """A no-argument function returning d(unknowns)/d(known) at the current values (a
        list, one entry per unknown), from one fmi2GetDirectionalDerivative call with seed 1."""
        n = len(unknowns)
        ua, ka = (c_uint * n)(*unknowns), (c_uint * 1)(known)
        seed, out = (c_double * 1)(1.0), (c_double * n)()
        f, c, check, what = self._directional_call(), self.c, self.check, self.DIRECTIONAL

        def column():
            s = f(c, ua, n, ka, 1, seed, out)
            if s > 1:
                check(s, what)
            return list(out)
        return column

    def _directional_call(self):
        """The FMU's directional derivative with the FMI 2.0 arguments."""
        return self.fmu.dll.fmi2GetDirectionalDerivative

    def int_reader(self, vrs, boolean=False):
        """Reads Integer (or, with `boolean`, Boolean) variables; returns a list of ints."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        buf = (c_int * n)()
        f, c = (self._getBoolean if boolean else self._getInteger), self.c
        what = "fmi2GetBoolean" if boolean else "fmi2GetInteger"

        def read():
            self.check(f(c, vra, n, buf), what)
            return list(buf)
        return read

    def typed_reader(self, type_, vrs, out: np.ndarray, offset: int = 0):
        """Like real_reader for any non-String type: reads `vrs` with the accessor of
        `type_` (Integer and Enumeration: fmi2GetInteger, Boolean: fmi2GetBoolean) and
        stores them as float64 (exact) in out[offset:offset+n]."""
        if type_ == "Real":
            return self.real_reader(vrs, out, offset)
        rd = self.int_reader(vrs, boolean=type_ == "Boolean")
        sl = slice(offset, offset + len(vrs))

        def read():
            out[sl] = rd()
        return read

    def typed_writer(self, type_, vrs, buf: np.ndarray):
        """Like real_writer for any non-String type: buf holds the values as float64."""
        if type_ == "Real":
            return self.real_writer(vrs, buf)
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        ibuf = (c_int * n)()
        boolean = type_ == "Boolean"
        f = self._setBoolean if boolean else self._setInteger
        what = "fmi2SetBoolean" if boolean else "fmi2SetInteger"
        c = self.c

        def write():
            for i in range(n):
                ibuf[i] = int(buf[i] != 0) if boolean else int(round(buf[i]))
            self.check(f(c, vra, n, ibuf), what)
        return write

    def string_reader(self, vrs):
        """A function returning the Strings `vrs` (fmi2GetString) as a list of str."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        buf = (ctypes.c_char_p * n)()
        f, c = self.fmu.dll.fmi2GetString, self.c

        def read():
            self.check(f(c, vra, n, buf), "fmi2GetString")
            return [(b or b"").decode("utf-8", "replace") for b in buf]
        return read

    def string_writer(self, vrs):
        """A function setting the Strings `vrs` from a list of str (fmi2SetString)."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        f, c = self.fmu.dll.fmi2SetString, self.c

        def write(values):
            buf = (ctypes.c_char_p * n)(*[str(x).encode("utf-8") for x in values])
            self.check(f(c, vra, n, buf), "fmi2SetString")
        return write

    # -- model exchange --------------------------------------------------------------------
    def enter_event_mode(self):
        self.check(self._enterEvent(self.c), "fmi2EnterEventMode")

    def enter_continuous_mode(self):
        self.check(self._enterCont(self.c), "fmi2EnterContinuousTimeMode")

    def new_discrete_states(self):
        """(more iterations needed, terminate, states changed, next event time or inf)."""
        ei = self._event_info
        self.check(self._newDiscrete(self.c, byref(ei)), "fmi2NewDiscreteStates")
        nxt = ei.nextEventTime if ei.nextEventTimeDefined else float("inf")
        return (bool(ei.newDiscreteStatesNeeded), bool(ei.terminateSimulation),
                bool(ei.valuesOfContinuousStatesChanged), nxt)

    def completed_step(self):
        ev, term = c_int(0), c_int(0)
        self.check(self._completed(self.c, 1, byref(ev), byref(term)),
                   "fmi2CompletedIntegratorStep")
        return bool(ev.value), bool(term.value)

    # -- co-simulation ---------------------------------------------------------------------
    def do_step(self, t, h):
        s = self._doStep(self.c, t, h, 1)
        if s > 1:
            self._fail(f"fmi2DoStep(t={t:g}, h={h:g})", s)

    def cs_terminated(self):
        """After fmi2DoStep returned fmi2Discard: the time the FMU reached if it asks to end
        the simulation (fmi2GetBooleanStatus(fmi2Terminated)), else None."""
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
        flag, t = ctypes.c_int(0), ctypes.c_double(math.nan)
        dll = self.fmu.dll
        if dll.fmi2GetBooleanStatus(self.c, fmi2Terminated, byref(flag)) > 1 or not flag.value:
            return None
        if dll.fmi2GetRealStatus(self.c, fmi2LastSuccessfulTime, byref(t)) > 1:
            t.value = math.nan
        return t.value
