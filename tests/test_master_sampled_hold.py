"""The sampled hold against an independent sampled-data loop.

A stateful controller FMU run as Co-Simulation beside a Model Exchange plant is a sampled
law with a zero-order hold: at t_k it reads y_k, outputs u_k = g(xc_k, y_k) and advances
xc_{k+1} = xc_k + Ts f(xc_k, y_k) (our wrapper's documented discretisation); the plant sees
u_k over [t_k, t_k+1) and the CSV records u_k at t_k. The reference loop here uses none of
the master: the plant is integrated by scipy (DOP853) on the plant's Model Exchange
interface through fmpy, the law is stepped through its discrete equations using the
controller's own Model Exchange f and g. Reading the controller's output right after
fmi2DoStep(t_k) instead (g(xc_k+1, y_k), the old rule) drifts by 0.059 rad on trlm within
0.3 s, far outside these tolerances.
"""
import ctypes
import math
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from scipy.integrate import solve_ivp

from cosim.runner import run_scenario

class _ME:
    """One Model Exchange instance driven by hand (fmpy's thin FMI 2.0 wrapper)."""

    def __init__(self, path, name, starts=None):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.modelExchange.modelIdentifier,
                             instanceName=name)
        self.nx = len(md.derivatives)
        self.x = np.zeros(max(self.nx, 1))
        self.dx = np.zeros(max(self.nx, 1))
        self._px = self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        f = self.fmu
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        if starts:
            f.setReal([self.vr[k] for k in starts], list(starts.values()))
        f.enterInitializationMode()
        f.exitInitializationMode()
        while f.newDiscreteStates()[0]:
            pass
        f.enterContinuousTimeMode()
        if self.nx:
            f.getContinuousStates(self._px, self.nx)

    def set(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], list(values))

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def f(self, t, x):
        self.fmu.setTime(t)
        self.x[: self.nx] = x
        self.fmu.setContinuousStates(self._px, self.nx)
        self.fmu.getDerivatives(self._pdx, self.nx)
        return self.dx[: self.nx].copy()


def _sampled_loop(fmu, plant, ctrl, nx, nu, nr, plant_starts, ref, ts, t_end):
    """Plant (ME, DOP853) and the controller's discrete equations, u held over each period."""
    p = _ME(fmu(plant), "plant", plant_starts)
    c = _ME(fmu(ctrl), "ctrl")
    xs = [f"x[{i + 1}]" for i in range(nx)]
    us = [f"u[{i + 1}]" for i in range(nu)]
    rs = [f"r[{i + 1}]" for i in range(nr)]
    xp = p.x[: p.nx].copy()
    xc = c.x[: c.nx].copy()
    n = int(round(t_end / ts))
    out_x, out_u = [], []
    for k in range(n + 1):
        t = k * ts
        p.f(t, xp)                       # outputs of the plant at (t, xp)
        y = p.get(xs)
        c.fmu.setTime(t)
        if c.nx:
            c.x[: c.nx] = xc
            c.fmu.setContinuousStates(c._px, c.nx)
        c.set(xs + rs, list(y) + list(ref))
        u = c.get(us)                    # u_k = g(xc_k, y_k)
        dxc = c.f(t, xc) if c.nx else None
        out_x.append(y)
        out_u.append(u)
        if k == n:
            break
        if c.nx:
            xc = xc + ts * dxc           # xc_{k+1} = xc_k + Ts f(xc_k, y_k)
        p.set(us, u)
        sol = solve_ivp(p.f, (t, t + ts), xp, method="DOP853", rtol=1e-12, atol=1e-12)
        xp = sol.y[:, -1]
    for m in (p, c):
        m.fmu.terminate()
        m.fmu.freeInstance()
    return np.array(out_x), np.array(out_u)


def _scenario(tmp_path, name, plant, ctrl, starts, refs, t_end):
    """refs: [(value, unit)] per element of ctrl.r, each its own constant signal."""
    sigs = "\n".join(f"  r{i + 1}: {{constant: {v}, unit: {u}}}" for i, (v, u) in enumerate(refs))
    cons = "\n".join(f"  - r{i + 1} -> ctrl.r[{i + 1}]" for i in range(len(refs)))
    starts = "{" + ", ".join(f"{k}: {v!r}" for k, v in starts.items()) + "}"
    f = tmp_path / f"{name}.yaml"
    f.write_text(textwrap.dedent(f"""\
        name: {name}
        stop_time: {t_end}
        step: 1.0e-3
        components:
          plant: {{fmu: {plant}, interface: model-exchange, start: {starts}}}
          ctrl: {{fmu: {ctrl}, interface: co-simulation, step: 1.0e-3,
                  start: {{sample_period: 1.0e-3}}}}
        solver: {{method: cvode-bdf, rtol: 1.0e-12, atol: 1.0e-12}}
        record: [plant.x, plant.u, ctrl.u]
        connections:
          - plant.x -> ctrl.x
          - ctrl.u -> plant.u
        """) + cons + "\nsignals:\n" + sigs + "\n")
    return f


CASES = {
    # trlm + the modified PID (filter and integral states): the step of trlm_pid_step
    "trlm": dict(plant="trlm", ctrl="trlm_pid", nx=6, nu=3, t_end=0.3,
                 starts={"th1": math.radians(45), "th2": math.radians(90),
                         "th3": math.radians(-90)},
                 refs=[(90, "deg"), (30, "deg"), (30, "deg")]),
    # coaxial robot + the discrete LQ for 1 ms (wheel-angle set-point state), a tilt and
    # the 120 deg/s wheel-speed set-point
    "coaxial": dict(plant="coaxial_arm", ctrl="coaxial_arm_lq_d1ms", nx=8, nu=3, t_end=0.3,
                    starts={"theta1": math.radians(3)},
                    refs=[(0, "deg"), (120, "deg/s")]),
}


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_sampled_cs_controller_equals_the_sampled_data_loop(tmp_path, fmu, case, engine):
    cs = CASES[case]
    sc = _scenario(tmp_path, f"hold_{case}", fmu(cs["plant"]), fmu(cs["ctrl"]), cs["starts"],
                   cs["refs"], cs["t_end"])
    res = run_scenario(sc, progress=False, analyse=False, engine=engine)
    assert res.stats["engine"] == engine, res.stats["engine_note"]
    ref_si = [math.radians(v) for v, _ in cs["refs"]]      # deg and deg/s into rad, rad/s
    x_ref, u_ref = _sampled_loop(fmu, cs["plant"], cs["ctrl"], cs["nx"], cs["nu"],
                                 len(cs["refs"]), cs["starts"], ref_si, 1e-3, cs["t_end"])
    x = np.column_stack([res.signals[f"plant.x[{i + 1}]"] for i in range(cs["nx"])])
    u = np.column_stack([res.signals[f"ctrl.u[{i + 1}]"] for i in range(cs["nu"])])
    u_in = np.column_stack([res.signals[f"plant.u[{i + 1}]"] for i in range(cs["nu"])])
    assert x.shape == x_ref.shape
    assert np.max(np.abs(x - x_ref)) < 1e-8
    scale = max(1.0, np.max(np.abs(u_ref)))
    assert np.max(np.abs(u - u_ref)) < 1e-8 * scale
    # what the plant receives at t_k is what the CSV records as the controller's output
    np.testing.assert_array_equal(u_in, u)
