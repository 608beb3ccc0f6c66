"""One FMU instance behind fast, vectorised get/set calls: the version-free core.

`Component(name, path, md, interface)` gives the sibling of the FMU's FMI version
(component1.Component1, component2.Component2, component3.Component3), each with the
methods the engine, the session and the kernel call; nothing above this layer asks which
version it holds. This module has what every version shares: extraction, the reuse of
loaded libraries, the FMU's log, errors, and the scalar accessors of the FMI 1.0 and 2.0
calling convention (value-reference array, count, values; 3.0 overrides them).

fmpy's wrappers build ctypes arrays on every call; a master calls get/set thousands of times
per simulated second, so here the value-reference arrays and value buffers are built once
and the raw C functions are called with fixed pointers.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import tempfile
from ctypes import POINTER, c_double, c_int, c_uint
from pathlib import Path

import numpy as np
from fmpy import extract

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
    """An instantiated FMU (model exchange or co-simulation). Constructing one gives the
    sibling class of its model description's FMI version; each sets the accessors (the
    raw C functions) and the names its messages give them."""
    version = ""
    API = "fmi2"                      # the prefix of the calls named in messages
    # the calls named in messages, per version
    DO_STEP = ENDED = NEW_DISCRETE = COMPLETED = DIRECTIONAL = ""
    _BOOL = c_int                     # the C type of a Boolean value (FMI 1.0: char)

    def __new__(cls, name=None, path=None, md=None, interface=None):
        if cls is Component:
            v = str(getattr(md, "fmiVersion", ""))
            if v.startswith("3"):
                from .component3 import Component3 as cls
            elif v == "1.0":
                from .component1 import Component1 as cls
            else:
                from .component2 import Component2 as cls
        return super().__new__(cls)

    @property
    def address(self) -> int:
        """The instance pointer as a number (for the compiled kernel)."""
        c = self.c
        return c if isinstance(c, int) else (c.value or 0)

    def _load(self, path: Path, cls):
        """self.fmu: a spare fmpy wrapper of this FMU (its library already loaded), or a new
        one of class `cls` (FMU1Model/FMU1Slave, FMU2Model/FMU2Slave, FMU3Model/FMU3Slave)."""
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

    def _release(self, free_instance, terminate=None):
        """Terminate (`terminate()`, else fmpy's) and free the instance (`free_instance()`);
        the loaded library is kept for the next instance of this FMU (see _spare)."""
        if self._released:
            return
        self._released = True
        try:
            (terminate or self.fmu.terminate)()
        except Exception:
            pass
        try:
            free_instance()
        except Exception:
            return      # an instance that failed to free: its wrapper is not reused
        self.fmu.component = None
        _spare.setdefault(self._key, []).append(self.fmu)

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

    def no_state(self):
        raise FMUCallError(f"{self.name}: the FMU cannot get and set its state "
                           "(canGetAndSetFMUstate is false)")

    # -- values ----------------------------------------------------------------------------
    def set_values(self, pairs, what=None):
        """Set (Var, value) pairs, one call per type, each with its type's accessor
        (an Enumeration is set with the Integer accessor)."""
        what = what or f"{self.API}Set"
        reals = [(v.vr, x) for v, x in pairs if v.type == "Real"]
        ints = [(v.vr, int(round(x))) for v, x in pairs if v.type in ("Integer", "Enumeration")]
        bools = [(v.vr, int(bool(x))) for v, x in pairs if v.type == "Boolean"]
        strs = [(v.vr, str(x)) for v, x in pairs if v.type == "String"]
        if reals:
            vr = (c_uint * len(reals))(*[r[0] for r in reals])
            val = (c_double * len(reals))(*[r[1] for r in reals])
            self.check(self._setReal(self.c, vr, len(reals), val), what + "Real")
        for kind, items, fn, ct in (("Integer", ints, self._setInteger, c_int),
                                    ("Boolean", bools, self._setBoolean, self._BOOL)):
            if items:
                vr = (c_uint * len(items))(*[r[0] for r in items])
                val = (ct * len(items))(*[r[1] for r in items])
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

    # -- fast vectorised access ------------------------------------------------------------
    def real_reader(self, vrs, out: np.ndarray, offset: int = 0):
        """A no-argument function reading the Reals `vrs` into out[offset:offset+n]."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        p = ptr(out, offset)
        f, c, check, what = self._getReal, self.c, self.check, f"{self.API}GetReal"

        def read():
            s = f(c, vra, n, p)
            if s > 1:
                check(s, what)
        return read

    def real_writer(self, vrs, buf: np.ndarray):
        """A no-argument function writing buf (len(vrs) values) to the Reals `vrs`."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        p = ptr(buf)
        f, c, check, what = self._setReal, self.c, self.check, f"{self.API}SetReal"

        def write():
            s = f(c, vra, n, p)
            if s > 1:
                check(s, what)
        return write

    def int_reader(self, vrs, boolean=False):
        """Reads Integer (or, with `boolean`, Boolean) variables; returns a list of ints."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        buf = ((self._BOOL if boolean else c_int) * n)()
        f, c = (self._getBoolean if boolean else self._getInteger), self.c
        what = f"{self.API}Get{'Boolean' if boolean else 'Integer'}"

        def read():
            self.check(f(c, vra, n, buf), what)
            return list(buf)
        return read

    def typed_reader(self, type_, vrs, out: np.ndarray, offset: int = 0):
        """Like real_reader for any non-String type: reads `vrs` with the accessor of
        `type_` (Integer and Enumeration: the Integer accessor, Boolean: the Boolean one)
        and stores them as float64 (exact) in out[offset:offset+n]."""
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
        boolean = type_ == "Boolean"
        ibuf = ((self._BOOL if boolean else c_int) * n)()
        f = self._setBoolean if boolean else self._setInteger
        what = f"{self.API}Set{'Boolean' if boolean else 'Integer'}"
        c = self.c

        def write():
            for i in range(n):
                ibuf[i] = int(buf[i] != 0) if boolean else int(round(buf[i]))
            self.check(f(c, vra, n, ibuf), what)
        return write

    def string_reader(self, vrs):
        """A function returning the Strings `vrs` as a list of str."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        buf = (ctypes.c_char_p * n)()
        f, c, what = self._getString, self.c, f"{self.API}GetString"

        def read():
            self.check(f(c, vra, n, buf), what)
            return [(b or b"").decode("utf-8", "replace") for b in buf]
        return read

    def string_writer(self, vrs):
        """A function setting the Strings `vrs` from a list of str."""
        n = len(vrs)
        vra = (c_uint * n)(*vrs)
        f, c, what = self._setString, self.c, f"{self.API}SetString"

        def write(values):
            buf = (ctypes.c_char_p * n)(*[str(x).encode("utf-8") for x in values])
            self.check(f(c, vra, n, buf), what)
        return write

    def get_state_into(self, st):
        """Get the FMU state into the existing handle `st` (FMI 2.0/3.0 override)."""
        self.no_state()

    # -- directional derivatives (the Jacobian of an algebraic loop) -------------------------
    def provides_directional(self) -> bool:
        return False

    def directional_vrs(self, vrs):
        """The value references a directional-derivative call names for the variables
        `vrs` (FMI 2.0: themselves), or None where it cannot name them."""
        return list(vrs)

    def directional_column(self, unknowns, known):
        """A no-argument function returning d(unknowns)/d(known) at the current values (a
        list, one entry per unknown), from one directional-derivative call with seed 1."""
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

    # -- model exchange --------------------------------------------------------------------
    def nominals(self, out) -> None:
        """The nominal values of the continuous states into the ctypes array `out`
        (raises where the FMU has none)."""
        raise NotImplementedError

    # -- the compiled kernel ---------------------------------------------------------------
    # which calling convention kernel.c uses (KComp.fmi), and the raw C function of each of
    # its fields (kernel.py takes their addresses); a field missing here is NULL there
    KERNEL_FMI = 2
    KERNEL_NAMES: dict = {}

    def call_name(self, field) -> str:
        """The FMI function behind a kernel field (setTime, doStep, ...), for messages."""
        return self.KERNEL_NAMES.get(field, field)

    def kernel_functions(self) -> dict:
        raise NotImplementedError

    def kernel_refusal(self, vrs, ftype) -> str | None:
        """Why the kernel cannot move the values `vrs` of this component as `ftype`
        (Float64 for Reals, Int32 for Integers, Boolean), or None."""
        return None

    def kernel_vrs(self, vrs):
        """The FMU's value references of one get/set call the kernel makes."""
        return list(vrs)

    def kernel_array_call(self, vrs, setter=False):
        """None: no value of this component lives in an array (FMI 3.0 overrides)."""
        return None
