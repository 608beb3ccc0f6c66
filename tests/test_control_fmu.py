"""Controller FMUs: the checks plant FMUs pass, and plant + controller loops run by two
independent masters (a small fmpy harness here, and libcosim) from the committed designs."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from tests.conftest import load_any_system
from tests.fmi_models.harness import ME, RawFMU

CONTROLLERS = ["dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper",
               "dip_payload_anfis_tuned", "trlm_pid", "trlm_pid_2dof",
               "coaxial_arm_lq", "coaxial_arm_lqi", "coaxial_arm_pd", "coaxial_arm_lq_d1ms"]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_fmu_passes_fmpy_validator(fmu, name):
    assert validate_fmu(str(fmu(name))) == []


@pytest.mark.parametrize("name", CONTROLLERS)
def test_directional_derivatives_equal_casadi_jacobian(fmu, name):
    system = load_any_system(name)
    f = RawFMU(fmu(name), ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == 0
    rng = np.random.default_rng(7)
    vr = f.vr
    unknown = [vr[f"der({s.name})"] for s in system.states] + [vr[v.name] for v in
                                                                system.outputs]
    known = [vr[s.name] for s in system.states] + [vr[v.name] for v in system.inputs]
    worst = 0.0
    for _ in range(20):
        x = rng.uniform(-0.3, 0.3, system.nx)
        u = rng.uniform(-0.3, 0.3, system.nu)
        if system.nx:
            assert f.set_states(x) == 0
        assert f.set({v.name: ui for v, ui in zip(system.inputs, u)}) == 0
        J = np.array([f.directional(unknown, known, np.eye(len(known))[j])
                      for j in range(len(known))]).T
        A, B, C, D = system.linearize(x, u)
        ref = np.block([[A, B], [C, D]]) if system.nx else np.hstack([C, D])
        worst = max(worst, np.max(np.abs(J - ref) / np.maximum(1.0, np.abs(ref))))
    f.free()
    assert worst < 1e-10


# -- an fmpy harness: plant and controller co-simulation FMUs stepped together ---------------
class Slave:
    def __init__(self, path, name, start=None, params=None):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        values = {**(start or {}), **(params or {})}
        if values:
            self.set(values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, values: dict):
        self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def run_loop(plant_fmu, ctrl_fmu, x0, t_end, h, ctrl_params=None):
    """Jacobi-free sequential loop: read the plant, step the controller, feed u, step the
    plant; returns times and plant states."""
    plant_sys = load_any_system("dip_payload")
    names = [s.name for s in plant_sys.states]
    plant = Slave(plant_fmu, "plant", start=dict(zip(names, x0)))
    ctrl = Slave(ctrl_fmu, "ctrl", params={"sample_period": h, **(ctrl_params or {})})
    xs = [f"x[{i}]" for i in range(1, len(names) + 1)]
    t, T, X = 0.0, [0.0], [plant.get(xs)]
    for k in range(int(round(t_end / h))):
        x = plant.get(xs)
        ctrl.set(dict(zip(xs, x)))
        u = ctrl.get(["u[1]"])          # the held output for this step (ZOH)
        plant.set({"u[1]": u[0]})
        ctrl.fmu.doStep(t, h)
        plant.fmu.doStep(t, h)
        t = (k + 1) * h
        T.append(t)
        X.append(plant.get(xs))
    plant.close()
    ctrl.close()
    return np.array(T), np.array(X)


@pytest.mark.parametrize("ctrl", ["dip_payload_lqr", "dip_payload_anfis"])
def test_fmpy_loop_balances_the_dip(fmu, ctrl):
    t, X = run_loop(fmu("dip_payload"), fmu(ctrl), [0.1, 0.1, -0.1, 0, 0, 0], 3.0, 1e-3)
    after = t >= 2.5
    assert np.abs(X[:, 1]).max() > 0.09                    # it started tilted
    assert np.abs(X[after, 1]).max() < 0.01 and np.abs(X[after, 2]).max() < 0.01


def test_fmpy_loop_matches_the_casadi_closed_loop(fmu):
    """The co-simulated sampled loop at 1 ms stays within a few mrad of the continuous
    closed loop integrated by casadi (the ZOH at 1 ms barely changes this loop)."""
    from controllers import dip_payload_lqr as decl
    from cosim.control.designs import load_design
    from cosim.control.loop import Loop

    t, X = run_loop(fmu("dip_payload"), fmu("dip_payload_lqr"), [0.1, 0.1, -0.1, 0, 0, 0],
                    3.0, 1e-3)
    plant = load_any_system("dip_payload")
    ref, _ = Loop(plant, decl.system(load_design(decl.NAME))).simulate(
        t[::100], [0.1, 0.1, -0.1, 0, 0, 0])
    assert np.abs(X[::100, :3] - ref[:, :3]).max() < 5e-3


# -- libcosim: a C++ master over the FMI Library ---------------------------------------------
def test_libcosim_runs_plant_and_controller_connected(fmu):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)   # a parse error would still show
    h = 1e-3
    ex = CosimExecution.from_step_size(step_size=int(h * 1e9))
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu("dip_payload")),
                                           instance_name="plant"))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu("dip_payload_lqr")),
                                           instance_name="ctrl"))
    vr = {}
    for idx in (p, c):
        for v in ex.slave_variables(idx):
            vr[(idx, v.name.decode())] = v.reference
    for i, x0 in enumerate([0.1, 0.1, -0.1]):
        name = ["y", "theta", "phi"][i]
        assert ex.real_initial_value(p, vr[(p, name)], x0)
    assert ex.real_initial_value(c, vr[(c, "sample_period")], h)
    for i in range(1, 7):
        # The C API's status code: 0 is success.
        assert ex.connect_real_variables(p, vr[(p, f"x[{i}]")], c, vr[(c, f"x[{i}]")]) == 0
    assert ex.connect_real_variables(c, vr[(c, "u[1]")], p, vr[(p, "u[1]")]) == 0
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(target_time=int(3.0 * 1e9))
    theta, phi = obs.last_real_values(p, [vr[(p, "theta")], vr[(p, "phi")]])
    assert abs(theta) < 0.01 and abs(phi) < 0.01
    assert ex.status().current_time == int(3.0 * 1e9)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_libcosim_loads_and_runs_each_controller(fmu, name):
    """libcosim (FMI Library's XML parser) loads every controller FMU and steps it; a static
    law's held output is exactly the casadi law at the measured state."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    system = load_any_system(name)
    ex = CosimExecution.from_step_size(step_size=int(1e-3 * 1e9))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu(name)), instance_name="ctrl"))
    assert c >= 0
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    x = np.linspace(0.01, 0.05, system.nu)    # measured state and references
    for v, xi in zip(system.inputs, x):
        assert ex.real_initial_value(c, vr[v.name], float(xi))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(target_time=int(0.01 * 1e9))
    u = np.array(obs.last_real_values(c, [vr[v.name] for v in system.outputs]))
    assert np.all(np.isfinite(u))
    if system.nx == 0:
        assert np.allclose(u, system.output(np.zeros(0), x), rtol=1e-12, atol=1e-12)


def test_fmpy_loop_tuned_anfis_balances_the_range_extension_point(fmu):
    """(0.1, 0.15, -0.19), seed 000 section 4.2: the GA-tuned ANFIS FMU balances it."""
    t, X = run_loop(fmu("dip_payload"), fmu("dip_payload_anfis_tuned"),
                    [0.1, 0.15, -0.19, 0, 0, 0], 5.0, 1e-3)
    # balanced as the GA's cost counts it: upright throughout, both angles within 0.01 rad
    # at 5 s (the retuned gains settle slower there: about 0.014 rad left at 4 s)
    assert np.abs(X[:, 1:3]).max() < np.radians(45.0)
    assert np.abs(X[-1, 1:3]).max() < 0.01
