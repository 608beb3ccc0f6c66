"""An FMI 1.0 instance (Model Exchange or Co-Simulation) behind the methods of
`component.Component`, loaded with fmpy's FMI 1.0 wrapper (FMU1Model / FMU1Slave).

What differs from 2.0, and is handled here, so that the engine and the kernel run it with
the 2.0 algorithm:
- the functions carry the model identifier: `<modelIdentifier>_fmiGetReal`; they are
  fetched once with argument types of their own (fmiBoolean is a char);
- no initialisation mode: start values are set after instantiation, the start time with
  fmiSetTime (ME), then fmiInitialize / fmiInitializeSlave is the whole initialisation.
  `enter_init` makes that call, so the master's initial propagation (outputs read, inputs
  set) happens on an initialised FMU, which FMI 1.0 allows (inputs may be set at any time);
  `exit_init` has nothing left to do;
- no event or continuous-time mode (those calls are nothing); fmiEventUpdate (with
  intermediateResults false it iterates to convergence itself) is the event iteration,
  fmiCompletedIntegratorStep is called after every accepted step (1.0 always needs it);
- no directional derivatives, no FMU state, no terminate flag of a co-simulation step
  (fmiDiscard is an error);
- a reset: fmiResetSlave (CS); a model-exchange FMU has none, so it is freed and
  instantiated again (the instance pointer is kept in one c_void_p, updated in place, so
  the master's readers and writers stay valid).
"""
from __future__ import annotations

from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_char, c_char_p, c_double, c_int,
                    c_int8, c_size_t, c_uint, c_void_p)

from fmpy import calloc, free

from .component import Component, FMUCallError

_VR, _DP = POINTER(c_uint), POINTER(c_double)
_LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_ALLOC = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
_FREE = CFUNCTYPE(None, c_void_p)


class _Callbacks(Structure):
    _fields_ = [("logger", _LOGGER), ("allocateMemory", _ALLOC), ("freeMemory", _FREE),
                ("stepFinished", c_void_p)]


class _EventInfo(Structure):
    _fields_ = [("iterationConverged", c_char), ("stateValueReferencesChanged", c_char),
                ("stateValuesChanged", c_char), ("terminateSimulation", c_char),
                ("upcomingTimeEvent", c_char), ("nextEventTime", c_double)]


# the functions this master calls: (name without the prefix, argument types)
_COMMON = {
    "GetReal": [c_void_p, _VR, c_size_t, _DP], "SetReal": [c_void_p, _VR, c_size_t, _DP],
    "GetInteger": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "SetInteger": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "GetBoolean": [c_void_p, _VR, c_size_t, POINTER(c_int8)],
    "SetBoolean": [c_void_p, _VR, c_size_t, POINTER(c_int8)],
    "GetString": [c_void_p, _VR, c_size_t, POINTER(c_char_p)],
    "SetString": [c_void_p, _VR, c_size_t, POINTER(c_char_p)],
}
_ME = {
    "InstantiateModel": [c_char_p, c_char_p, _Callbacks, c_int8],
    "FreeModelInstance": [c_void_p], "SetTime": [c_void_p, c_double],
    "SetContinuousStates": [c_void_p, _DP, c_size_t],
    "GetContinuousStates": [c_void_p, _DP, c_size_t],
    "GetDerivatives": [c_void_p, _DP, c_size_t],
    "GetEventIndicators": [c_void_p, _DP, c_size_t],
    "GetNominalContinuousStates": [c_void_p, _DP, c_size_t],
    "CompletedIntegratorStep": [c_void_p, POINTER(c_int8)],
    "Initialize": [c_void_p, c_int8, c_double, POINTER(_EventInfo)],
    "EventUpdate": [c_void_p, c_int8, POINTER(_EventInfo)], "Terminate": [c_void_p],
}
_CS = {
    "InstantiateSlave": [c_char_p, c_char_p, c_char_p, c_char_p, c_double, c_int8, c_int8,
                         _Callbacks, c_int8],
    "FreeSlaveInstance": [c_void_p], "ResetSlave": [c_void_p], "TerminateSlave": [c_void_p],
    "InitializeSlave": [c_void_p, c_double, c_int8, c_double],
    "DoStep": [c_void_p, c_double, c_double, c_int8],
}
_VOID = {"FreeModelInstance", "FreeSlaveInstance"}
_POINTER = {"InstantiateModel", "InstantiateSlave"}
# kernel.c's fields: the function behind each
_KERNEL = {"getReal": "GetReal", "setReal": "SetReal", "getInteger": "GetInteger",
           "getBoolean": "GetBoolean"}
_KERNEL_ME = {"setTime": "SetTime", "setX": "SetContinuousStates",
              "getX": "GetContinuousStates", "getDx": "GetDerivatives",
              "getZ": "GetEventIndicators", "completed": "CompletedIntegratorStep",
              "newDiscrete": "EventUpdate"}


class Component1(Component):
    """An instantiated FMI 1.0 FMU (model exchange or co-simulation)."""
    version = "1.0"
    API = "fmi"
    DO_STEP, ENDED = "fmiDoStep", "fmiDiscard"
    NEW_DISCRETE, COMPLETED = "fmiEventUpdate", "fmiCompletedIntegratorStep"
    DIRECTIONAL = ""
    KERNEL_FMI = 1
    KERNEL_NAMES = {k: "fmi" + v for k, v in dict(_KERNEL, **_KERNEL_ME, doStep="DoStep").items()}
    _BOOL = c_int8

    def __init__(self, name, path, md, interface):
        from fmpy.fmi1 import FMU1Model, FMU1Slave
        self.name, self.md, self.interface = name, md, interface
        self.log: list[str] = []
        self._load(path, FMU1Model if interface == "me" else FMU1Slave)
        part = md.modelExchange if interface == "me" else md.coSimulation
        self._prefix = part.modelIdentifier + "_fmi"
        self._f = {}
        for n, args in dict(_COMMON, **(_ME if interface == "me" else _CS)).items():
            try:
                fn = self.fmu.dll[self._prefix + n]     # a function object of our own
            except AttributeError:
                raise FMUCallError(f"{name}: {path.name} has no function {self._prefix}{n}, "
                                   "which FMI 1.0 requires") from None
            fn.argtypes = args
            fn.restype = c_void_p if n in _POINTER else (None if n in _VOID else c_int)
            self._f[n] = fn
        self._callbacks = _Callbacks()
        self._logger = _LOGGER(self._log)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = _ALLOC(calloc)
        self._callbacks.freeMemory = _FREE(free)
        try:    # fmpy's native proxy formats the logger's printf arguments (ctypes cannot)
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(byref(self._callbacks))
        except Exception:
            pass
        self.c = c_void_p(None)          # one holder: a reset re-instantiates in place
        self._instantiate()
        f = self._f
        self._getReal, self._setReal = f["GetReal"], f["SetReal"]
        self._getInteger, self._setInteger = f["GetInteger"], f["SetInteger"]
        self._getBoolean, self._setBoolean = f["GetBoolean"], f["SetBoolean"]
        self._getString, self._setString = f["GetString"], f["SetString"]
        self._exp = (None, 0.0, None)
        self._initialized = False
        self.needs_completed_step = interface == "me"
        self.nx = int(md.numberOfContinuousStates or 0) if interface == "me" else 0
        self.nz = int(md.numberOfEventIndicators or 0) if interface == "me" else 0
        if interface == "me":
            self._setTime = f["SetTime"]
            self._setX, self._getX = f["SetContinuousStates"], f["GetContinuousStates"]
            self._getDx, self._getZ = f["GetDerivatives"], f["GetEventIndicators"]
            self._event_info = _EventInfo()
        else:
            self._doStep = f["DoStep"]

    def _instantiate(self):
        name, guid = self.name.encode("utf-8"), self.md.guid.encode("utf-8")
        if self.interface == "me":
            c = self._f["InstantiateModel"](name, guid, self._callbacks, 0)
        else:
            from pathlib import Path
            loc = Path(self.fmu.unzipDirectory).as_uri().encode("utf-8")
            c = self._f["InstantiateSlave"](name, guid, loc, b"application/x-fmu-sharedlibrary",
                                            0.0, 0, 0, self._callbacks, 0)
        if not c:
            tail = ("; FMU says: " + " | ".join(self.log[-3:])) if self.log else ""
            raise FMUCallError(f"{self.name}: {self._prefix}Instantiate"
                               f"{'Model' if self.interface == 'me' else 'Slave'} returned "
                               f"NULL{tail}")
        self.c.value = c
        self.fmu.component = c

    def _log(self, c, instance, status, category, message):
        super()._log(None, instance, status, category, message)

    # -- set-up ----------------------------------------------------------------------------
    def setup(self, start, stop, tol=None):
        self._exp = (tol, start, stop)
        if self.interface == "me":
            self.check(self._setTime(self.c, start), "fmiSetTime")

    def enter_init(self):
        """fmiInitialize / fmiInitializeSlave: all of FMI 1.0's initialisation."""
        tol, start, stop = self._exp
        if self.interface == "me":
            ei = self._event_info
            s = self._f["Initialize"](self.c, int(tol is not None), tol or 0.0, byref(ei))
            self.check(s, "fmiInitialize")
            if ei.terminateSimulation != b"\x00":
                raise FMUCallError(f"{self.name}: fmiInitialize asked to terminate the "
                                   "simulation (terminateSimulation)")
        else:
            s = self._f["InitializeSlave"](self.c, start, int(stop is not None),
                                           stop if stop is not None else 0.0)
            self.check(s, "fmiInitializeSlave")
        self._initialized = True

    def exit_init(self):
        pass

    def get_state(self):
        self.no_state()

    def set_state(self, st):
        self.no_state()

    def free_state(self, st):
        pass

    def reset(self):
        """CS: fmiResetSlave. ME (FMI 1.0 has no reset): fmiTerminate, fmiFreeModelInstance
        and fmiInstantiateModel again, into the same pointer holder."""
        self.log.clear()
        was, self._initialized = self._initialized, False
        if self.interface == "cs":
            s = self._f["ResetSlave"](self.c)
            if s <= 1:
                return
            self._f["FreeSlaveInstance"](self.c)
        else:
            if was:
                self._f["Terminate"](self.c)
            self._f["FreeModelInstance"](self.c)
        self.c.value = None
        self._instantiate()

    def terminate(self):
        """fmiTerminate(Slave) and the free call; the library is kept for the next instance."""
        if self._released:
            return
        me, f = self.interface == "me", self._f

        def stop():
            if self.c.value and self._initialized:
                f["Terminate" if me else "TerminateSlave"](self.c)

        def free_instance():
            if self.c.value:
                f["FreeModelInstance" if me else "FreeSlaveInstance"](self.c)
            self.c.value = None

        self._release(free_instance, stop)

    # -- model exchange --------------------------------------------------------------------
    def nominals(self, out):
        self.check(self._f["GetNominalContinuousStates"](self.c, out, self.nx),
                   "fmiGetNominalContinuousStates")

    def enter_event_mode(self):
        pass

    def enter_continuous_mode(self):
        pass

    def new_discrete_states(self):
        """fmiEventUpdate: (more iterations needed, terminate, states changed, next event
        time or inf)."""
        ei = self._event_info
        self.check(self._f["EventUpdate"](self.c, 0, byref(ei)), "fmiEventUpdate")
        yes = b"\x00".__ne__
        nxt = ei.nextEventTime if yes(ei.upcomingTimeEvent) else float("inf")
        return (not yes(ei.iterationConverged), yes(ei.terminateSimulation),
                yes(ei.stateValuesChanged), nxt)

    def completed_step(self):
        call = c_int8(0)
        self.check(self._f["CompletedIntegratorStep"](self.c, byref(call)),
                   "fmiCompletedIntegratorStep")
        return bool(call.value), False

    # -- co-simulation ---------------------------------------------------------------------
    def do_step(self, t, h):
        s = self._doStep(self.c, t, h, 1)
        if s > 1:
            self._fail(f"fmiDoStep(t={t:g}, h={h:g})", s)

    def cs_terminated(self, *_kernel):
        """FMI 1.0 has no terminate flag: an fmiDiscard is an error."""
        return None

    # -- the compiled kernel ---------------------------------------------------------------
    def kernel_functions(self):
        names = dict(_KERNEL, **(_KERNEL_ME if self.interface == "me" else {"doStep": "DoStep"}))
        return {k: self._f[n] for k, n in names.items()}


