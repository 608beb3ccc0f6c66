"""An FMI 3.0 instance behind the same methods as an FMI 2.0 `Component`.

The engine calls typed readers/writers keyed by (engine type, vr), event mode, steps and
states without knowing the version. What differs in 3.0, and is handled here:
- one accessor per declared type (Float32, Int8..UInt64, Boolean as C bool, Enumeration as
  Int64, String; Binary read as its byte count) with an nValues argument;
- arrays behind one value reference: the plan's element references (fmi3vars) are mapped
  to (real vr, flat index); a write sets the whole array from a shadow copy that keeps
  the elements this master did not write (start values, or what was written last);
- no setupExperiment: start, stop and tolerance go to fmi3EnterInitializationMode;
- fmi3UpdateDiscreteStates in place of fmi2NewDiscreteStates;
- fmi3DoStep's outputs: terminateSimulation is reported as fmi2Discard + terminated (the
  engine's clean end), lastSuccessfulTime as the time reached. The instance is made
  without event mode and without early return, so eventHandlingNeeded and earlyReturn are
  the FMU's own business (an early return nevertheless is an error).
"""
from __future__ import annotations

import ctypes
import math
from ctypes import (byref, c_bool, c_double, c_float, c_int8, c_int16, c_int32, c_int64,
                    c_size_t, c_uint, c_uint8, c_uint16, c_uint32, c_uint64)

import numpy as np
from fmpy.fmi3 import FMU3Model, FMU3Slave

from . import fmi3vars
from .component import _STATUS, Component, FMUCallError, ptr

_CT = {"Float64": c_double, "Float32": c_float, "Int8": c_int8, "UInt8": c_uint8,
       "Int16": c_int16, "UInt16": c_uint16, "Int32": c_int32, "UInt32": c_uint32,
       "Int64": c_int64, "UInt64": c_uint64, "Boolean": c_bool, "Enumeration": c_int64}
_FN = {"Enumeration": "Int64"}


def _start_num(ftype, s):
    if s is None:
        return 0.0
    if ftype == "Boolean":
        return float(str(s).strip().lower() in ("true", "1"))
    try:
        return float(s)
    except (TypeError, ValueError):
        return 0.0


class Component3(Component):
    """An instantiated FMI 3.0 FMU (model exchange or co-simulation)."""
    version = "3.0"
    API = "fmi3"
    KERNEL_FMI = 3
    DO_STEP, ENDED = "fmi3DoStep", "terminateSimulation, lastSuccessfulTime"
    NEW_DISCRETE, COMPLETED = "fmi3UpdateDiscreteStates", "fmi3CompletedIntegratorStep"

    def __init__(self, name, path, md, interface):
        self.name, self.md, self.interface = name, md, interface
        self.log: list[str] = []
        self._load(path, FMU3Model if interface == "me" else FMU3Slave)
        self._call("instantiate", lambda: self.fmu.instantiate(logMessage=self._log3))
        self.c = self.fmu.component
        dll = self.dll = self.fmu.dll
        self._elems = {e.vr: e for e in fmi3vars.elements(md)}
        self._arrays = {e.real_vr: e for e in self._elems.values() if e.vr != e.real_vr}
        self._init_shadow()
        self._reset = dll.fmi3Reset
        self._getString, self._setString = dll.fmi3GetString, dll.fmi3SetString
        self._exp = (None, 0.0, None)
        self.needs_completed_step = bool(interface == "me" and
                                         md.modelExchange.needsCompletedIntegratorStep)
        self.nx = md.numberOfContinuousStates if interface == "me" else 0
        self.nz = md.numberOfEventIndicators if interface == "me" else 0
        if interface == "me":
            self._setTime = dll.fmi3SetTime
            self._setX, self._getX = dll.fmi3SetContinuousStates, dll.fmi3GetContinuousStates
            self._getDx = dll.fmi3GetContinuousStateDerivatives
            self._getZ = dll.fmi3GetEventIndicators
            self._flags = [c_bool() for _ in range(5)]
            self._next = c_double()
        else:
            self._cs_out = [c_bool(), c_bool(), c_bool(), c_double()]
            self._term_at = None
            self._doStep = self._do_step3

    def _init_shadow(self):
        """Per array: its current values as this master knows them (start values). Refilled
        in place on a reset: the compiled kernel writes into the same arrays."""
        old = getattr(self, "_shadow", {})
        self._shadow = {}
        for e in self._elems.values():
            if e.real_vr in self._arrays:
                sh = self._shadow.get(e.real_vr)
                if sh is None:
                    sh = old.get(e.real_vr)
                    if sh is None or isinstance(sh, list):
                        sh = [""] * e.size if e.ftype == "String" else np.zeros(e.size)
                    self._shadow[e.real_vr] = sh
                sh[e.index] = (e.start or "") if e.ftype == "String" else \
                    _start_num(e.ftype, e.start)

    def _log3(self, env, status, category, message):
        msg = (message or b"").decode("utf-8", "replace")
        self.log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] {msg}")
        del self.log[:-20]

    # -- set-up ----------------------------------------------------------------------------
    def setup(self, start, stop, tol=None):
        self._exp = (tol, start, stop)      # FMI 3.0 passes these on entering initialisation

    def enter_init(self):
        tol, start, stop = self._exp
        self._call("fmi3EnterInitializationMode", lambda: self.fmu.enterInitializationMode(
            tolerance=tol, startTime=start, stopTime=stop))

    def exit_init(self):
        self._call("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)

    def set_values(self, pairs, what="fmi3Set"):
        by_type: dict[str, list] = {}
        for v, x in pairs:
            by_type.setdefault(v.type, []).append((v.vr, x))
        for type_, items in by_type.items():
            vrs = [i[0] for i in items]
            if type_ == "String":
                self.string_writer(vrs)([str(i[1]) for i in items])
            else:
                buf = np.array([float(i[1]) for i in items])
                self.typed_writer(type_, vrs, buf)()

    def get_state(self):
        part = self.md.modelExchange if self.interface == "me" else self.md.coSimulation
        if not getattr(part, "canGetAndSetFMUstate", False):
            self.no_state()
        st = ctypes.c_void_p()
        self.check(self.dll.fmi3GetFMUState(self.c, byref(st)), "fmi3GetFMUState")
        return st

    def get_state_into(self, st):
        """fmi3GetFMUState into the handle `st` (overwritten: no new allocation)."""
        self.check(self.dll.fmi3GetFMUState(self.c, byref(st)), "fmi3GetFMUState")

    def set_state(self, st):
        self.check(self.dll.fmi3SetFMUState(self.c, st), "fmi3SetFMUState")

    def free_state(self, st):
        if not self._released and st:
            self.dll.fmi3FreeFMUState(self.c, byref(st))

    def reset(self):
        self.log.clear()
        self.check(self._reset(self.c), "fmi3Reset")
        self._init_shadow()

    def terminate(self):
        self._release(lambda: self.fmu.fmi3FreeInstance(self.fmu.component))

    # -- directional derivatives -------------------------------------------------------------
    DIRECTIONAL = "fmi3GetDirectionalDerivative"

    def provides_directional(self) -> bool:
        # fmpy reads FMI 3.0's providesDirectionalDerivatives (plural) into no field: read it
        if not hasattr(self, "_dd_declared"):
            import xml.etree.ElementTree as ET
            from pathlib import Path
            tag = "ModelExchange" if self.interface == "me" else "CoSimulation"
            try:
                el = ET.parse(Path(self._key[0]) / "modelDescription.xml").getroot().find(tag)
            except (OSError, ET.ParseError):
                el = None
            self._dd_declared = el is not None and \
                el.get("providesDirectionalDerivatives") in ("true", "1")
        return self._dd_declared

    def directional_vrs(self, vrs):
        """Float64 scalars only (a seed or sensitivity of an array covers it whole): None
        where one of `vrs` is part of an array or of another type."""
        out = []
        for vr in vrs:
            e = self._elems.get(vr)
            if e is None or e.size != 1 or e.ftype != "Float64":
                return None
            out.append(e.real_vr)
        return out

    def directional_layout(self, vrs):
        """A directional-derivative call over the Float64 elements `vrs` (seeds or
        sensitivities of array elements): the real value references to name (each array
        once, whole), each element's place in the call's value vector, and its length."""
        rvs, off, pos, n = [], {}, [], 0
        for vr in vrs:
            e = self._elems[vr]
            if e.ftype != "Float64":
                raise ValueError(f"{self.name}.{e.name} is {e.ftype}: directional derivatives "
                                 "are taken of Float64 variables")
            if e.real_vr not in off:
                off[e.real_vr] = n
                rvs.append(e.real_vr)
                n += e.size
            pos.append(off[e.real_vr] + e.index)
        return rvs, pos, n

    def _directional_call(self):
        f = self.fmu.dll.fmi3GetDirectionalDerivative      # + nSeed, nSensitivity
        return lambda c, ua, nu, ka, nk, seed, out: f(c, ua, nu, ka, nk, seed, nk, out, nu)

    # -- vectorised access -----------------------------------------------------------------
    def _groups(self, vrs):
        """Per declared type: the real value references to call (each array once), the
        total number of values, and for each requested position (ftype, pos, flat index in
        the call's buffer, real vr, element index)."""
        groups: dict[str, dict] = {}
        for pos, vr in enumerate(vrs):
            e = self._elems[vr]
            g = groups.setdefault(e.ftype, {"rvs": [], "off": {}, "n": 0, "items": []})
            if e.real_vr not in g["off"]:
                g["off"][e.real_vr] = g["n"]
                g["rvs"].append(e.real_vr)
                g["n"] += e.size
            g["items"].append((pos, g["off"][e.real_vr] + e.index, e.real_vr, e.index))
        return groups

    def real_reader(self, vrs, out, offset=0):
        return self.typed_reader("Real", vrs, out, offset)

    def real_writer(self, vrs, buf):
        return self.typed_writer("Real", vrs, buf)

    def int_reader(self, vrs, boolean=False):
        out = np.zeros(len(vrs))
        rd = self.typed_reader("Boolean" if boolean else "Integer", vrs, out)

        def read():
            rd()
            return [int(x) for x in out]
        return read

    def typed_reader(self, type_, vrs, out, offset=0):
        """Reads `vrs` (element references) into out[offset:offset+n] as float64."""
        n, c, check = len(vrs), self.c, self.check
        groups = self._groups(vrs)
        if set(groups) == {"Float64"} and not any(self._elems[v].real_vr in self._arrays
                                                  for v in vrs):
            vra, p, f = (c_uint * n)(*vrs), ptr(out, offset), self.dll.fmi3GetFloat64

            def read_fast():
                s = f(c, vra, n, p, n)
                if s > 1:
                    check(s, "fmi3GetFloat64")
            return read_fast
        calls = []
        for ftype, g in groups.items():
            vra = (c_uint * len(g["rvs"]))(*g["rvs"])
            pos = np.array([offset + i[0] for i in g["items"]], dtype=np.int64)
            idx = np.array([i[1] for i in g["items"]], dtype=np.int64)
            if ftype == "Binary":
                sizes = (c_size_t * g["n"])()
                vals = (ctypes.POINTER(c_uint8) * g["n"])()
                calls.append((self.dll.fmi3GetBinary, vra, len(g["rvs"]), g["n"], sizes,
                              (sizes, vals), pos, idx, "fmi3GetBinary"))
                continue
            buf = (_CT[ftype] * g["n"])()
            name = "fmi3Get" + _FN.get(ftype, ftype)
            calls.append((getattr(self.dll, name), vra, len(g["rvs"]), g["n"], buf, (buf,),
                          pos, idx, name))

        def read():
            for f, vra, nvr, nval, buf, args, pos, idx, name in calls:
                s = f(c, vra, nvr, *args, nval)
                if s > 1:
                    check(s, name)
                out[pos] = np.ctypeslib.as_array(buf)[idx]
        return read

    def typed_writer(self, type_, vrs, buf):
        """Writes buf (float64, one per element reference) to `vrs`; an array is set whole
        from its shadow copy, updated with the elements written here."""
        n, c, check = len(vrs), self.c, self.check
        groups = self._groups(vrs)
        if set(groups) == {"Float64"} and not any(self._elems[v].real_vr in self._arrays
                                                  for v in vrs):
            vra, p, f = (c_uint * n)(*vrs), ptr(buf), self.dll.fmi3SetFloat64

            def write_fast():
                s = f(c, vra, n, p, n)
                if s > 1:
                    check(s, "fmi3SetFloat64")
            return write_fast
        calls = []
        for ftype, g in groups.items():
            if ftype == "Binary":
                raise FMUCallError(f"{self.name}: Binary variables are not set by this master")
            vra = (c_uint * len(g["rvs"]))(*g["rvs"])
            cbuf = (_CT[ftype] * g["n"])()
            name = "fmi3Set" + _FN.get(ftype, ftype)
            arrays = [(rv, g["off"][rv], self._shadow[rv]) for rv in g["rvs"]
                      if rv in self._shadow]
            calls.append((getattr(self.dll, name), vra, len(g["rvs"]), g["n"], cbuf,
                          g["items"], arrays, ftype, name))

        def conv(ftype, x):
            if ftype == "Boolean":
                return bool(x != 0)
            if ftype in ("Float64", "Float32"):
                return float(x)
            return int(round(x))

        def write():
            for f, vra, nvr, nval, cbuf, items, arrays, ftype, name in calls:
                for pos, flat, rv, ei in items:
                    if rv in self._shadow:
                        self._shadow[rv][ei] = buf[pos]
                    else:
                        cbuf[flat] = conv(ftype, buf[pos])
                for rv, off, sh in arrays:
                    sh = self._shadow[rv]
                    for i in range(len(sh)):
                        cbuf[off + i] = conv(ftype, sh[i])
                s = f(c, vra, nvr, cbuf, nval)
                if s > 1:
                    check(s, name)
        return write

    def string_reader(self, vrs):
        groups = self._groups(vrs).get("String")
        vra = (c_uint * len(groups["rvs"]))(*groups["rvs"])
        buf = (ctypes.c_char_p * groups["n"])()
        f, c, items = self.dll.fmi3GetString, self.c, groups["items"]

        def read():
            self.check(f(c, vra, len(vra), buf, len(buf)), "fmi3GetString")
            return [(buf[flat] or b"").decode("utf-8", "replace") for _, flat, _, _ in items]
        return read

    def string_writer(self, vrs):
        g = self._groups(vrs).get("String")
        vra = (c_uint * len(g["rvs"]))(*g["rvs"])
        f, c = self.dll.fmi3SetString, self.c

        def write(values):
            flat = [b""] * g["n"]
            for rv in g["rvs"]:
                if rv in self._shadow:
                    off = g["off"][rv]
                    for i, x in enumerate(self._shadow[rv]):
                        flat[off + i] = str(x).encode("utf-8")
            for (pos, fl, rv, ei), x in zip(g["items"], values):
                flat[fl] = str(x).encode("utf-8")
                if rv in self._shadow:
                    self._shadow[rv][ei] = str(x)
            buf = (ctypes.c_char_p * g["n"])(*flat)
            self.check(f(c, vra, len(vra), buf, g["n"]), "fmi3SetString")
        return write

    # -- model exchange --------------------------------------------------------------------
    def enter_event_mode(self):
        self.check(self.dll.fmi3EnterEventMode(self.c), "fmi3EnterEventMode")

    def enter_continuous_mode(self):
        self.check(self.dll.fmi3EnterContinuousTimeMode(self.c), "fmi3EnterContinuousTimeMode")

    def new_discrete_states(self):
        """(more iterations needed, terminate, states changed, next event time or inf)."""
        need, term, nom, changed, defined = self._flags
        nxt = self._next
        self.check(self.dll.fmi3UpdateDiscreteStates(
            self.c, byref(need), byref(term), byref(nom), byref(changed), byref(defined),
            byref(nxt)), "fmi3UpdateDiscreteStates")
        return (bool(need.value), bool(term.value), bool(changed.value),
                nxt.value if defined.value else float("inf"))

    def completed_step(self):
        ev, term = c_bool(False), c_bool(False)
        self.check(self.dll.fmi3CompletedIntegratorStep(self.c, True, byref(ev), byref(term)),
                   "fmi3CompletedIntegratorStep")
        return bool(ev.value), bool(term.value)

    # -- co-simulation ---------------------------------------------------------------------
    def _do_step3(self, c, t, h, noset):
        """fmi3DoStep with the 2.0 calling convention the engine uses: an FMU asking to end
        the simulation reads as fmi2Discard (then cs_terminated gives the time reached)."""
        evn, term, early, last = self._cs_out
        s = self.dll.fmi3DoStep(c, t, h, bool(noset), byref(evn), byref(term), byref(early),
                                byref(last))
        self._term_at = None
        if s <= 2 and term.value:
            self._term_at = last.value if math.isfinite(last.value) else t
            return 2
        if s <= 1 and early.value and last.value < t + h:
            self.log.append(f"[Error] returned early at {last.value:.9g} although early "
                            "return was not allowed")
            return 3
        return s

    def do_step(self, t, h):
        s = self._doStep(self.c, t, h, 1)
        if s > 1:
            self._fail(f"fmi3DoStep(t={t:g}, h={h:g})", s)

    def cs_terminated(self, *from_kernel):
        """The time reached by a step that asked to terminate, else None (`from_kernel`:
        the lastSuccessfulTime kernel.c read, None if the step did not ask)."""
        if from_kernel:
            self._term_at = from_kernel[0]
        return self._term_at

    # -- model exchange: nominals ------------------------------------------------------------
    def nominals(self, out):
        self.fmu.getNominalsOfContinuousStates(out, self.nx)

    # -- the compiled kernel -----------------------------------------------------------------
    def kernel_functions(self):
        dll = self.dll
        names = dict(_KERNEL3, **(_KERNEL3_ME if self.interface == "me"
                                  else {"doStep": "fmi3DoStep"}))
        out = {k: getattr(dll, n) for k, n in names.items()}
        if self.provides_directional():
            out["getDD"] = dll.fmi3GetDirectionalDerivative
        return out

    def kernel_refusal(self, vrs, ftype):
        """The kernel moves Float64 values (scalars and arrays) and reads Int32 scalars;
        arrays of other types, the other types and Booleans run on the Python engine."""
        for vr in vrs:
            e = self._elems.get(vr)
            if e is None or e.ftype != ftype or (e.size > 1 and ftype != "Float64"):
                what = "an array element" if e is not None and e.size > 1 else (
                    e.ftype if e is not None else "unknown")
                return (f"{self.name}.{e.name if e else vr} is {what} of an FMI 3.0 FMU (the "
                        "kernel moves its Float64 values and Int32 scalars only)")
        return None

    def kernel_vrs(self, vrs):
        """The FMU's value references of one get/set call: each array once, which needs its
        elements whole and in order (ValueError otherwise)."""
        out, i, vrs = [], 0, list(vrs)
        while i < len(vrs):
            e = self._elems[vrs[i]]
            run = [self._elems[v] for v in vrs[i:i + e.size]]
            if [x.real_vr for x in run] != [e.real_vr] * e.size or \
                    [x.index for x in run] != list(range(e.size)):
                raise ValueError(f"{self.name}.{e.name} is part of an FMI 3.0 array the kernel "
                                 "would not move whole (it moves whole arrays only)")
            out.append(e.real_vr)
            i += e.size
        return out

    def kernel_array_call(self, vrs, setter=False):
        """How the kernel moves some elements of Float64 arrays (and scalars beside them) as
        typed_reader/typed_writer do: None where the plain call does (scalars only, or a get
        of whole arrays in order); else the arrays once each (rvs), the values of the call
        (ntot), each value's place in it (pick) and, for a set, the address of each value's
        shadow element and of each shadowed slot (0: none)."""
        elems = [self._elems[v] for v in vrs]
        arrays = {e.real_vr for e in elems if e.real_vr in self._arrays}
        if not arrays:
            return None
        if not setter:
            try:
                self.kernel_vrs(vrs)
                return None                   # whole arrays in order: read straight into V
            except ValueError:
                pass
        rvs, off, ntot = [], {}, 0
        for e in elems:
            if e.real_vr not in off:
                off[e.real_vr] = ntot
                rvs.append(e.real_vr)
                ntot += e.size
        pick = [off[e.real_vr] + e.index for e in elems]
        out = {"rvs": rvs, "ntot": ntot, "pick": pick}
        if setter:
            sh = self._shadow
            out["shp"] = [sh[e.real_vr].ctypes.data + 8 * e.index if e.real_vr in sh else 0
                          for e in elems]
            flat = [0] * ntot
            for rv in rvs:
                if rv in sh:
                    for i in range(len(sh[rv])):
                        flat[off[rv] + i] = sh[rv].ctypes.data + 8 * i
            out["flat_sh"] = flat
        return out


_KERNEL3 = {"getReal": "fmi3GetFloat64", "setReal": "fmi3SetFloat64",
            "getInteger": "fmi3GetInt32", "getBoolean": "fmi3GetBoolean"}
_KERNEL3_ME = {"setTime": "fmi3SetTime", "setX": "fmi3SetContinuousStates",
               "getX": "fmi3GetContinuousStates",
               "getDx": "fmi3GetContinuousStateDerivatives",
               "getZ": "fmi3GetEventIndicators", "completed": "fmi3CompletedIntegratorStep",
               "enterEvent": "fmi3EnterEventMode", "enterCont": "fmi3EnterContinuousTimeMode",
               "newDiscrete": "fmi3UpdateDiscreteStates"}
Component3.KERNEL_NAMES = dict(_KERNEL3, **_KERNEL3_ME, doStep="fmi3DoStep",
                               getDD="fmi3GetDirectionalDerivative")
