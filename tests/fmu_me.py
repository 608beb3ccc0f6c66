"""fmpy's Model Exchange interface of an FMU, reduced to what the dynamics checks need."""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model


class MEDerivatives:
    """x' = f(x, u) through fmi2SetContinuousStates / fmi2SetReal / fmi2GetDerivatives."""

    def __init__(self, fmu):
        md = read_model_description(fmu)
        self.nx = md.numberOfContinuousStates
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.u_vr = [self.vr[n] for n in sorted((n for n in self.vr if n.startswith("u[")),
                                                key=lambda n: int(n[2:-1]))]
        self.m = FMU2Model(guid=md.guid, unzipDirectory=extract(fmu),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
        self.m.instantiate()
        self.m.setupExperiment(startTime=0.0)
        self.m.enterInitializationMode()
        self.m.exitInitializationMode()
        self.m.enterContinuousTimeMode()
        self._dx = np.zeros(self.nx)

    def set_parameters(self, values: dict):
        raise NotImplementedError

    def __call__(self, x, u):
        x = np.ascontiguousarray(x, dtype=float)
        P = ctypes.POINTER(ctypes.c_double)
        self.m.setContinuousStates(x.ctypes.data_as(P), self.nx)
        if self.u_vr:
            self.m.setReal(self.u_vr, [float(v) for v in u])
        self.m.getDerivatives(self._dx.ctypes.data_as(P), self.nx)
        return self._dx.copy()

    def close(self):
        self.m.terminate()
        self.m.freeInstance()
