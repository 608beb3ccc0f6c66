"""An FMU state taken after initialisation resumes in a fresh instance, in this process or in
another one, as other tools use it: fmpy's ``simulate_fmu(fmu_state=...)`` deserialises it
into a fresh, never initialised instance and steps on. The continued run must equal the
uninterrupted one (Co-Simulation keeps no step-size memory across steps; to 1e-12 since fmpy
numbers the continued grid from the split time, which moves step ends by an ulp)."""
from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.simulation import instantiate_fmu, simulate_fmu

FMUS = ["dip_payload", "trlm", "coaxial_arm", "bouncing_ball", "dip_payload_lqr",
        "coaxial_arm_lqi", "trlm_pid"]
T_SPLIT, T_END, DT = 0.5, 1.0, 0.01

_CONTINUE = r"""
import pickle, sys
from fmpy.simulation import simulate_fmu
path, blob, t0, t1, dt = pickle.loads(sys.stdin.buffer.read())
res = simulate_fmu(path, fmi_type="CoSimulation", start_time=t0, stop_time=t1,
                   output_interval=dt, fmu_state=blob)
sys.stdout.buffer.write(pickle.dumps({n: res[n].tolist() for n in res.dtype.names}))
"""


def _state_after(path, t_split):
    """Serialised FMU state of a CS run stopped (not terminated) at t_split."""
    md = read_model_description(str(path))
    unzipped = extract(str(path))
    fmu = instantiate_fmu(unzipped, md, "CoSimulation")
    simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=t_split, output_interval=DT,
                 fmu_instance=fmu, terminate=False)
    state = fmu.getFMUState()
    blob = fmu.serializeFMUState(state)
    fmu.freeFMUState(state)
    fmu.terminate()
    fmu.freeInstance()
    return bytes(blob)


@pytest.mark.parametrize("name", FMUS)
def test_state_resumes_in_a_fresh_instance_of_another_process(fmu, name):
    path = str(fmu(name))
    whole = simulate_fmu(path, fmi_type="CoSimulation", stop_time=T_END, output_interval=DT)
    blob = _state_after(path, T_SPLIT)
    out = subprocess.run([sys.executable, "-c", _CONTINUE], capture_output=True,
                         input=pickle.dumps((path, blob, T_SPLIT, T_END, DT)), timeout=120)
    assert out.returncode == 0, out.stderr.decode()[-2000:]
    cont = pickle.loads(out.stdout)
    t = np.asarray(cont["time"])
    sel = whole["time"] >= T_SPLIT - 1e-12
    assert np.allclose(whole["time"][sel], t, rtol=0, atol=1e-12)
    names = [n for n in whole.dtype.names if n != "time"]
    assert names
    for n in names:
        # equal up to the grid: fmpy computes the continued run's times as t0 + k*dt
        assert np.allclose(whole[n][sel], np.asarray(cont[n]), rtol=1e-12, atol=1e-12), n


def test_model_exchange_state_resumes_in_event_mode(fmu):
    """A state taken in event mode after initialisation: a fresh instance that sets it may
    enter continuous-time mode and gives the same derivatives (it was 'Instantiated')."""
    from fmpy.fmi2 import FMU2Model
    path = str(fmu("dip_payload"))
    md = read_model_description(path)
    unzipped = extract(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def new():
        f = FMU2Model(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.modelExchange.modelIdentifier, instanceName="m")
        f.instantiate()
        return f

    a = new()
    a.setupExperiment(startTime=0.0)
    a.enterInitializationMode()
    first_state = md.modelVariables[0].name        # states come first
    a.setReal([vr[first_state]], [0.2])
    a.exitInitializationMode()
    st = a.getFMUState()
    blob = a.serializeFMUState(st)
    a.enterContinuousTimeMode()
    b = new()
    s2 = b.deserializeFMUState(blob)
    b.setFMUState(s2)
    b.enterContinuousTimeMode()            # refused in Instantiated: the mode came back
    nx = md.numberOfContinuousStates
    import ctypes as C
    xa, xb = (C.c_double * nx)(), (C.c_double * nx)()
    a.getContinuousStates(xa, nx)
    b.getContinuousStates(xb, nx)
    assert list(xa) == list(xb) and xa[0] == 0.2
    dxa, dxb = (C.c_double * nx)(), (C.c_double * nx)()
    a.getDerivatives(dxa, nx)
    b.getDerivatives(dxb, nx)
    assert list(dxa) == list(dxb)
    for f in (a, b):
        f.terminate()
        f.freeInstance()
