"""fmi2GetDirectionalDerivative against casadi's Jacobian, and casadi's own FMI 2.0 import
(DaeBuilder on the unpacked FMU) against the System the FMU came from."""
from __future__ import annotations

import ctypes as C
import zipfile

import casadi as ca
import numpy as np
import pytest

from tests.conftest import load_any_system
from tests.fmi_models.harness import ME, RawFMU

MODELS = ["pendulum", "dip_payload", "trlm", "coaxial_arm"]


def random_points(system, n, seed):
    rng = np.random.default_rng(seed)
    xs = rng.uniform(-1.0, 1.0, (n, system.nx)) * 1.5
    us = rng.uniform(-1.0, 1.0, (n, system.nu)) * 2.0
    return xs, us


def full_jacobian(f: RawFMU, system):
    """[A B; C D] column by column from directional derivatives with unit seeds."""
    vr = f.vr
    unknown = [vr[f"der({s.name})"] for s in system.states] + [vr[v.name] for v in
                                                                system.outputs]
    known = [vr[s.name] for s in system.states] + [vr[v.name] for v in system.inputs]
    cols = []
    for j in range(len(known)):
        seed = np.zeros(len(known))
        seed[j] = 1.0
        cols.append(f.directional(unknown, known, seed))
    return np.array(cols).T


@pytest.mark.parametrize("name", MODELS)
def test_directional_derivatives_equal_casadi_jacobian(fmu, name):
    system = load_any_system(name)
    f = RawFMU(fmu(name), ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == 0
    xs, us = random_points(system, 100, seed=3)
    worst = 0.0
    for x, u in zip(xs, us):
        assert f.set_states(x) == 0
        assert f.set({v.name: ui for v, ui in zip(system.inputs, u)}) == 0
        J = full_jacobian(f, system)
        A, B, Cm, D = system.linearize(x, u)
        ref = np.block([[A, B], [Cm, D]])
        worst = max(worst, np.max(np.abs(J - ref) / np.maximum(1.0, np.abs(ref))))
    f.free()
    assert worst < 1e-10


def _unpacked(path, tmp_path):
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path / "unpacked")
    return tmp_path / "unpacked"


@pytest.mark.parametrize("name", MODELS)
def test_casadi_fmi2_import_reproduces_derivatives_and_jacobian(name, fmu, tmp_path):
    """casadi's FMU import (DaeBuilder on the unpacked FMU) sets the states with fmi2SetReal
    in continuous-time mode, which our FMU accepts as fmi2SetContinuousStates would: f and
    its Jacobians over random states and inputs equal the System's."""
    system = load_any_system(name)
    dae = ca.DaeBuilder(system.name, str(_unpacked(fmu(name), tmp_path)))
    assert dae.x() == [s.name for s in system.states]
    assert dae.u() == [v.name for v in system.inputs]
    f = dae.create("f", ["x", "u"], ["ode"])
    jac = dae.create("J", ["x", "u"], ["jac_ode_x", "jac_ode_u"])
    xs, us = random_points(system, 30, seed=11)
    worst_f = worst_j = 0.0
    for x, u in zip(xs, us):
        ode = np.asarray(f(x, u)).ravel()
        Jx, Ju = (np.asarray(m) for m in jac(x, u))
        ref_f = system.rhs(x, u)
        A, B, _, _ = system.linearize(x, u)
        worst_f = max(worst_f, np.max(np.abs(ode - ref_f) / np.maximum(1, np.abs(ref_f))))
        worst_j = max(worst_j, np.max(np.abs(Jx - A) / np.maximum(1, np.abs(A))),
                      np.max(np.abs(Ju - B) / np.maximum(1, np.abs(B))))
    assert worst_f < 1e-10 and worst_j < 1e-10


PLANTS = ["dip_payload", "trlm", "coaxial_arm"]


@pytest.mark.parametrize("name", PLANTS)
def test_casadi_integrator_on_the_imported_fmu_matches_the_model(name, fmu, tmp_path):
    """A casadi integrator (CVODES) over the DaeBuilder import of each plant FMU against
    one over the casadi model itself: 5 s from a perturbed state, to 1e-8."""
    system = load_any_system(name)
    dae = ca.DaeBuilder(system.name, str(_unpacked(fmu(name), tmp_path)))
    f_fmu = dae.create("f", ["x", "u"], ["ode"])
    x, u = ca.MX.sym("x", system.nx), ca.MX.sym("u", system.nu)
    p0 = system.p0
    opts = {"abstol": 1e-12, "reltol": 1e-12, "max_num_steps": 200000}
    tgrid = np.linspace(0.0, 5.0, 11)
    I_fmu = ca.integrator("I_fmu", "cvodes", {"x": x, "p": u, "ode": f_fmu(x, u)},
                          0.0, tgrid, opts)
    I_ref = ca.integrator("I_ref", "cvodes", {"x": x, "p": u, "ode": system.f(x, u, p0)},
                          0.0, tgrid, opts)
    x0 = system.x0.copy()
    x0[: max(1, system.nx // 2)] += 0.05          # off the equilibrium: it moves
    u0 = np.zeros(system.nu)
    a = np.asarray(I_fmu(x0=x0, p=u0)["xf"])
    b = np.asarray(I_ref(x0=x0, p=u0)["xf"])
    assert np.max(np.abs(b - x0[:, None])) > 1e-3
    assert np.max(np.abs(a - b)) < 1e-8


def _jacobian_call(f: RawFMU, unknown, known):
    fn = f.lib.cosimGetJacobian
    fn.restype = C.c_int
    fn.argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_uint),
                   C.c_size_t, C.POINTER(C.c_double)]
    out = (C.c_double * max(len(unknown) * len(known), 1))()
    st = fn(f.c, (C.c_uint * max(len(unknown), 1))(*unknown), len(unknown),
            (C.c_uint * max(len(known), 1))(*known), len(known), out)
    return st, np.array(out[: len(unknown) * len(known)]).reshape(len(unknown), len(known))


@pytest.mark.parametrize("name", ["dip_payload", "trlm", "trlm_pid"])
def test_vendor_jacobian_equals_the_directional_sweep(fmu, name):
    """cosimGetJacobian (the vendor function the description declares): the unit-seeded
    directional derivatives column by column, in states, inputs and parameters, states and
    outputs among the unknowns; casadi's [A B; C D] for (x, u)."""
    system = load_any_system(name)
    path = fmu(name)
    with zipfile.ZipFile(path) as z:
        assert 'jacobian="cosimGetJacobian"' in z.read("modelDescription.xml").decode()
    f = RawFMU(path, ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == 0
    vr = f.vr
    unknown = [vr[f"der({s.name})"] for s in system.states] + \
        [vr[v.name] for v in system.outputs] + [vr[s.name] for s in system.states[:1]]
    known = [vr[s.name] for s in system.states] + [vr[v.name] for v in system.inputs] + \
        [vr[q.name] for q in system.parameters if q.name in vr][:5]
    xs, us = random_points(system, 20, seed=5)
    for x, u in zip(xs, us):
        assert f.set_states(x) == 0
        assert f.set({v.name: ui for v, ui in zip(system.inputs, u)}) == 0
        st, J = _jacobian_call(f, unknown, known)
        assert st == 0, f.last_error()
        cols = [f.directional(unknown, known, np.eye(len(known))[k]) for k in range(len(known))]
        D = np.array(cols).T          # the same derivatives, summed in another order
        assert np.max(np.abs(J - D) / np.maximum(1.0, np.abs(D))) < 1e-10
        A, B, Cm, D = system.linearize(x, u)
        nxu = system.nx + system.nu
        ref = np.block([[A, B], [Cm, D]])
        assert np.max(np.abs(J[: system.nx + system.ny, :nxu] - ref)
                      / np.maximum(1.0, np.abs(ref))) < 1e-10
    # a wrong call: an error status and one logged line, no crash
    st, _ = _jacobian_call(f, [vr[f"der({system.states[0].name})"]], [10 ** 6])
    assert st == 3 and "known value reference 1000000" in f.last_error()
    st, _ = _jacobian_call(f, [10 ** 6], known)
    assert st == 3 and "unknown value reference 1000000" in f.last_error()
    fn = f.lib.cosimGetJacobian
    ua, ka = (C.c_uint * 1)(unknown[0]), (C.c_uint * 1)(known[0])
    assert fn(f.c, ua, 1, ka, 1, None) == 3 and "NULL jacobian" in f.last_error()
    assert fn(f.c, None, 1, ka, 1, (C.c_double * 1)()) == 3 and "NULL" in f.last_error()
    assert fn(None, ua, 1, ka, 1, (C.c_double * 1)()) == 3       # no instance: no crash
    f.free()
    g = RawFMU(path, ME)            # before initialisation: refused
    st, _ = _jacobian_call(g, unknown, known)
    assert st == 3 and "cosimGetJacobian" in g.last_error()
    g.free()


def test_vendor_jacobian_of_the_3_0_fmu_equals_its_directional_sweep(fmu3):
    """The FMI 3.0 layer's cosimGetJacobian (arrays element by element): the unit-seeded
    fmi3GetDirectionalDerivative column by column; a wrong count is an error, not a crash."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Model
    path = fmu3("trlm")
    md = read_model_description(str(path))
    assert 'jacobian="cosimGetJacobian"' in zipfile.ZipFile(path).read(
        "modelDescription.xml").decode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []
    f = FMU3Model(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName="t")
    f.instantiate(logMessage=lambda env, st, cat, msg: messages.append((st, msg.decode())))
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.enterContinuousTimeMode()
    f.setContinuousStates((C.c_double * 6)(0.3, -0.2, 0.5, 0.1, 0.4, -0.6), 6)
    f.setFloat64([vr["u"]], [1.0, -2.0, 0.5])
    unknowns = [vr["der(q)"], vr["der(dq)"], vr["tip_x"]]          # 3 + 3 + 1 values
    knowns = [vr["q"], vr["dq"], vr["u"], vr["m3"]]                  # 3 + 3 + 3 + 1
    fn = f.dll.cosimGetJacobian
    fn.restype = C.c_int
    fn.argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.c_size_t,
                   C.POINTER(C.c_uint), C.c_size_t, C.c_size_t, C.POINTER(C.c_double),
                   C.c_size_t]
    out = (C.c_double * 70)()
    ua, ka = (C.c_uint * 3)(*unknowns), (C.c_uint * 4)(*knowns)
    assert fn(f.component, ua, 3, 7, ka, 4, 10, out, 70) == 0
    J = np.array(out[:]).reshape(7, 10)
    D = np.array([f.getDirectionalDerivative(unknowns, knowns, list(np.eye(10)[k]), 7)
                  for k in range(10)]).T
    assert np.any(J[:, 9] != 0)                     # m3 matters
    assert np.max(np.abs(J - D) / np.maximum(1.0, np.abs(D))) < 1e-10
    assert fn(f.component, ua, 3, 7, ka, 4, 10, out, 69) == 3
    assert "nJacobian is 69" in messages[-1][1]
    f.terminate()
    f.freeInstance()


def test_a_robot_whose_jacobian_outgrows_it_declares_none_and_refuses_the_call(tmp_path):
    """A 6-joint chain's x' Jacobian is 12x its x' (codegen.JACOBIAN_SIZE): its FMU does
    not declare cosimGetJacobian and the exported function returns an error saying so."""
    from bench.urdf_scaling import chain_urdf
    from cosim.fmi import build_fmu
    from cosim.modeling.multibody.urdf import from_urdf
    p = tmp_path / "chain6.urdf"
    p.write_text(chain_urdf(6))
    system = from_urdf(p, name="chain6")
    path = build_fmu(system, tmp_path / "fmus")
    with zipfile.ZipFile(path) as z:
        text = z.read("modelDescription.xml").decode()
    assert "<ParameterDerivatives" in text and "jacobian=" not in text
    f = RawFMU(path, ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == 0
    st, _ = _jacobian_call(f, [f.vr[f"der({system.states[0].name})"]],
                           [f.vr[system.states[0].name]])
    assert st == 3 and "no Jacobian function" in f.last_error()
    f.free()
