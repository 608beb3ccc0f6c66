"""An FMI 2.0 instance behind the methods of `component.Component`.

The scalar accessors are the base's (FMI 2.0's calling convention); here are the rest of the
2.0 calls: setupExperiment and the initialisation mode, event and continuous-time modes,
fmi2NewDiscreteStates, fmi2DoStep with fmi2Discard + fmi2Terminated read as a clean end,
FMU states, fmi2Reset and directional derivatives.
"""
from __future__ import annotations

import ctypes
import math
from ctypes import byref, c_int

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2EventInfo)

from .component import Component

_KERNEL2 = {"getReal": "fmi2GetReal", "setReal": "fmi2SetReal",
            "getInteger": "fmi2GetInteger", "getBoolean": "fmi2GetBoolean"}
_KERNEL2_ME = {"setTime": "fmi2SetTime", "setX": "fmi2SetContinuousStates",
               "getX": "fmi2GetContinuousStates", "getDx": "fmi2GetDerivatives",
               "getZ": "fmi2GetEventIndicators", "completed": "fmi2CompletedIntegratorStep",
               "enterEvent": "fmi2EnterEventMode", "enterCont": "fmi2EnterContinuousTimeMode",
               "newDiscrete": "fmi2NewDiscreteStates"}


class Component2(Component):
    """An instantiated FMI 2.0 FMU (model exchange or co-simulation)."""
    version = "2.0"
    API = "fmi2"
    DO_STEP, ENDED = "fmi2DoStep", "fmi2Discard, fmi2Terminated"
    NEW_DISCRETE, COMPLETED = "fmi2NewDiscreteStates", "fmi2CompletedIntegratorStep"
    DIRECTIONAL = "fmi2GetDirectionalDerivative"
    KERNEL_FMI = 2
    KERNEL_NAMES = dict(_KERNEL2, **_KERNEL2_ME, doStep="fmi2DoStep",
                        getDD="fmi2GetDirectionalDerivative")

    def __init__(self, name, path, md, interface):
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
        self._getString, self._setString = dll.fmi2GetString, dll.fmi2SetString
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

    # -- set-up ----------------------------------------------------------------------------
    def setup(self, start, stop, tol=None):
        self._call("fmi2SetupExperiment",
                   lambda: self.fmu.setupExperiment(tolerance=tol, startTime=start, stopTime=stop))

    def enter_init(self):
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_init(self):
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def get_state(self):
        """fmi2GetFMUstate: an opaque handle (free it with free_state)."""
        part = self.md.modelExchange if self.interface == "me" else self.md.coSimulation
        if not getattr(part, "canGetAndSetFMUstate", False):
            self.no_state()
        st = ctypes.c_void_p()
        self.check(self.fmu.dll.fmi2GetFMUstate(self.c, ctypes.byref(st)), "fmi2GetFMUstate")
        return st

    def get_state_into(self, st):
        """fmi2GetFMUstate into the handle `st` (overwritten: no new allocation)."""
        self.check(self.fmu.dll.fmi2GetFMUstate(self.c, ctypes.byref(st)), "fmi2GetFMUstate")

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
        instance of this FMU."""
        self._release(lambda: self.fmu.fmi2FreeInstance(self.fmu.component))

    # -- directional derivatives -----------------------------------------------------------
    def provides_directional(self) -> bool:
        """Whether the model description offers fmi2GetDirectionalDerivative for this
        interface."""
        part = self.md.modelExchange if self.interface == "me" else self.md.coSimulation
        return bool(part is not None and part.providesDirectionalDerivative)

    def _directional_call(self):
        """The FMU's directional derivative with the FMI 2.0 arguments."""
        return self.fmu.dll.fmi2GetDirectionalDerivative

    # -- model exchange --------------------------------------------------------------------
    def nominals(self, out):
        self.fmu.getNominalsOfContinuousStates(out, self.nx)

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

    def cs_terminated(self, *_kernel):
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

    # -- the compiled kernel ---------------------------------------------------------------
    def kernel_functions(self):
        dll = self.fmu.dll
        names = dict(_KERNEL2, **(_KERNEL2_ME if self.interface == "me"
                                  else {"doStep": "fmi2DoStep"}))
        out = {k: getattr(dll, n) for k, n in names.items()}
        if self.provides_directional():
            out["getDD"] = dll.fmi2GetDirectionalDerivative
        return out


