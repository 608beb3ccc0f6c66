"""FMI 3.0 export (python -m cosim.fmi --fmi 3): the same wrapper and model as the 2.0 FMU
behind the 3.0 API. fmpy validates every 3.0 FMU with no finding and runs it ME and CS with
the 2.0 twin's results; casadi's DaeBuilder (FMI 3 import) reproduces each plant; adjoint
derivatives are the transpose of the directional ones; a CS step returns early at a state
event; a state serialised in one instance resumes in a fresh one."""
from __future__ import annotations

import math
import re
import zipfile

import casadi as ca
import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

from cosim.fmi import build_fmu
from cosim.workspace import controller_names, plant_names
from cosim.master.fmi3vars import element_aliases
from tests.conftest import load_any_system

PLANTS = plant_names()
ALL = PLANTS + controller_names() + ["bouncing_ball", "sampled_pi"]


@pytest.mark.parametrize("name", ALL)
def test_fmpy_validates_every_3_0_fmu_with_no_finding(fmu3, name):
    path = str(fmu3(name))
    assert validate_fmu(path) == []
    md = read_model_description(path)
    assert md.fmiVersion == "3.0"
    assert md.modelExchange.providesAdjointDerivatives and md.coSimulation is not None


def _recorded(md):
    """Outputs and the states (locals that are not derivatives or indicators)."""
    return [v.name for v in md.modelVariables if v.causality == "output" or (
        v.causality == "local" and v.derivative is None and v.variability == "continuous"
        and not v.name.endswith("_indicator"))]


def _elements3(path):
    """{FMI 2.0 name: (3.0 variable, flat index or None for a scalar)}: an array's elements
    by their structured names (u[2], K[1,3]) and by the 2.0 names its annotation gives
    (trlm's q[1] is th1)."""
    md = read_model_description(str(path))
    aliases = element_aliases(str(path))
    out = {}
    for v in md.modelVariables:
        if not v.dimensions:
            out[v.name] = (v, None)
            continue
        dims = [int(d.start) for d in v.dimensions]
        idx = [",".join(map(str, ix)) for ix in np.ndindex(*dims)]
        names = aliases.get(v.valueReference) or [
            f"{v.name}[{','.join(str(int(i) + 1) for i in k.split(','))}]" for k in idx]
        for flat, n in enumerate(names):
            out[n] = (v, flat)
    return out


@pytest.mark.parametrize("name", ["dip_payload", "trlm", "coaxial_arm", "bouncing_ball",
                                  "dip_payload_lqr", "coaxial_arm_lqi", "trlm_pid",
                                  "sampled_pi"])
@pytest.mark.parametrize("kind", ["ModelExchange", "CoSimulation"])
def test_fmpy_runs_the_3_0_fmu_like_its_2_0_twin(fmu, fmu3, name, kind):
    """Every 2.0 scalar is found in the 3.0 FMU (itself, or an array's element): the same
    start values give the same results, bit for bit in co-simulation; in model exchange
    fmpy's CVODE integrates the 3.0 state vector (arrays q, dq: th1, th2, th3, th1_dot, ...
    instead of the 2.0 pairs), so its norms sum in another order (6.8e-10 measured, trlm)."""
    p2, p3 = str(fmu(name)), str(fmu3(name))
    md2 = read_model_description(p2)
    names = _recorded(md2)
    states = [v.name for v in md2.modelVariables if v.causality == "local"
              and v.derivative is None and not v.name.endswith("_indicator")]
    inputs = [v.name for v in md2.modelVariables if v.causality == "input"]
    start = {states[min(1, len(states) - 1)]: 0.05} if states else {}
    if inputs:
        start[inputs[min(1, len(inputs) - 1)]] = 0.05          # a controller sees an error
    kw = dict(fmi_type=kind, stop_time=1.5, output_interval=0.01, output=names,
              start_values=start)
    where = _elements3(p3)
    names3, start3 = [], {}
    for n in names:
        v3 = where[n][0].name
        if v3 not in names3:
            names3.append(v3)
    for k, x in start.items():
        v3, flat = where[k]
        if flat is None:
            start3[v3.name] = x
        else:
            vals = start3.get(v3.name) or [float(t) for t in v3.start.split()]
            vals[flat] = x
            start3[v3.name] = vals
    a = simulate_fmu(p2, **kw)
    b = simulate_fmu(p3, **{**kw, "output": names3, "start_values": start3})
    assert len(a) == len(b) and np.array_equal(a["time"], b["time"])
    moved = 0.0
    for n in names:
        v3, flat = where[n]
        bn = b[v3.name] if flat is None else b[v3.name][:, flat]
        diff = np.max(np.abs(np.asarray(a[n], float) - np.asarray(bn, float)))
        assert diff <= (1e-9 if kind == "ModelExchange" else 0.0), n
        moved = max(moved, np.ptp(np.asarray(a[n], float)), abs(float(a[n][-1])))
    assert moved > 1e-3


@pytest.mark.parametrize("name", PLANTS)
def test_casadi_fmi3_import_integrates_like_the_model(fmu3_scalars, name, tmp_path):
    """casadi's DaeBuilder on the unpacked all-scalar 3.0 FMU (`--fmi 3 --scalars`: casadi
    3.8 passes one value per value reference as nValues, so it cannot read arrays): f and its
    Jacobian equal the System's, and a CVODES integrator over it matches one over the casadi
    model to 1e-8 over 5 s."""
    system = load_any_system(name)
    with zipfile.ZipFile(fmu3_scalars(name)) as z:
        z.extractall(tmp_path / "u")
    dae = ca.DaeBuilder(system.name, str(tmp_path / "u"))
    assert dae.x() == [s.name for s in system.states]
    assert dae.u() == [v.name for v in system.inputs]
    f_fmu = dae.create("f", ["x", "u"], ["ode"])
    jac = dae.create("J", ["x", "u"], ["jac_ode_x", "jac_ode_u"])
    rng = np.random.default_rng(5)
    for _ in range(10):
        x, u = rng.uniform(-1, 1, system.nx), rng.uniform(-1, 1, system.nu)
        A, B, _, _ = system.linearize(x, u)
        Jx, Ju = (np.asarray(m) for m in jac(x, u))
        assert np.allclose(np.asarray(f_fmu(x, u)).ravel(), system.rhs(x, u), rtol=1e-10,
                           atol=1e-10)
        assert np.allclose(Jx, A, rtol=1e-10, atol=1e-10)
        assert np.allclose(Ju, B, rtol=1e-10, atol=1e-10)
    x, u = ca.MX.sym("x", system.nx), ca.MX.sym("u", system.nu)
    opts = {"abstol": 1e-12, "reltol": 1e-12, "max_num_steps": 200000}
    tgrid = np.linspace(0.0, 5.0, 11)
    I_fmu = ca.integrator("I_fmu", "cvodes", {"x": x, "p": u, "ode": f_fmu(x, u)}, 0.0, tgrid,
                          opts)
    I_ref = ca.integrator("I_ref", "cvodes", {"x": x, "p": u, "ode": system.f(x, u, system.p0)},
                          0.0, tgrid, opts)
    x0 = system.x0.copy()
    x0[: max(1, system.nx // 2)] += 0.05
    a = np.asarray(I_fmu(x0=x0, p=np.zeros(system.nu))["xf"])
    b = np.asarray(I_ref(x0=x0, p=np.zeros(system.nu))["xf"])
    assert np.max(np.abs(b - x0[:, None])) > 1e-3
    assert np.max(np.abs(a - b)) < 1e-8


def _model(path, cls=FMU3Model, **inst):
    md = read_model_description(str(path))
    f = cls(guid=md.guid, unzipDirectory=extract(str(path)),
            modelIdentifier=md.modelExchange.modelIdentifier, instanceName="t")
    f.instantiate(**inst)
    return md, f


@pytest.mark.parametrize("name", ["dip_payload", "coaxial_arm_lqi", "trlm", "trlm_pid"])
def test_adjoint_derivatives_are_the_transpose_of_the_directional_ones(fmu3, name):
    """Directional derivatives over whole arrays (trlm: knowns q, dq, u; unknowns der(q),
    der(dq)) equal casadi's Jacobian of the System, and the adjoint ones their transpose."""
    system = load_any_system(name)
    path = fmu3(name)
    md, f = _model(path)
    where = _elements3(path)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.enterContinuousTimeMode()
    rng = np.random.default_rng(2)
    import ctypes
    x0 = rng.uniform(-0.5, 0.5, system.nx)
    order = _state_order3(md, where, system)
    f.setContinuousStates((ctypes.c_double * system.nx)(*x0[order]), system.nx)
    size = {v.valueReference: int(np.prod([d.start for d in v.dimensions])) if v.dimensions
            else 1 for v in md.modelVariables}

    def refs(names):
        """3.0 value references of 2.0 names (an array once) and, per 2.0 name, its position
        in the values of those references."""
        out, pos = [], {}
        for n in names:
            v, _ = where[n]
            if v.valueReference not in out:
                out.append(v.valueReference)
        offset = {r: sum(size[q] for q in out[:i]) for i, r in enumerate(out)}
        for n in names:
            v, flat = where[n]
            pos[n] = offset[v.valueReference] + (flat or 0)
        return out, sum(size[r] for r in out), pos

    un2 = [f"der({s.name})" for s in system.states] + [v.name for v in system.outputs]
    kn2 = [s.name for s in system.states] + [v.name for v in system.inputs]
    unknown, n_unknown, upos = refs(un2)
    known, n_known, kpos = refs(kn2)
    J = np.array([f.getDirectionalDerivative(unknown, known, list(np.eye(n_known)[j]),
                                             nSensitivity=n_unknown)
                  for j in range(n_known)]).T
    # nSensitivity = the knowns' values (fmpy defaults it to len(unknowns))
    JT = np.array([f.getAdjointDerivative(unknown, known, list(np.eye(n_unknown)[i]),
                                          nSensitivity=n_known)
                   for i in range(n_unknown)])
    assert np.abs(J).max() > 0.1
    assert np.allclose(J, JT, rtol=1e-12, atol=1e-12)
    A, B, C, D = system.linearize(x0, system.u0)
    ref = np.block([[A, B], [C, D]])
    mine = J[np.ix_([upos[n] for n in un2], [kpos[n] for n in kn2])]
    assert np.allclose(mine, ref, rtol=1e-12, atol=1e-12)
    f.terminate()
    f.freeInstance()


def _state_order3(md, where, system):
    """The 3.0 continuous state vector as 2.0 state indices (ContinuousStateDerivative
    order, arrays flattened)."""
    index2 = {s.name: i for i, s in enumerate(system.states)}
    by_vr = {v.valueReference: v for v in md.modelVariables}
    flat = {(v.valueReference, k): n for n, (v, k) in where.items()}
    order = []
    for d in md.derivatives:
        state = by_vr[d.variable.derivative.valueReference]
        n = int(np.prod([x.start for x in state.dimensions])) if state.dimensions else 1
        for k in range(n):
            order.append(index2[flat[(state.valueReference, k if state.dimensions else None)]])
    return order


def test_co_simulation_step_returns_early_at_a_bounce(fmu3):
    """Ball from 1 m: the bounce at sqrt(2/g) s lies inside a 1 s step; with early return
    allowed the step ends there (reset applied), else it runs to the end."""
    path = fmu3("bouncing_ball")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    t_hit = math.sqrt(2 / 9.81)
    for allowed in (True, False):
        f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
        f.instantiate(earlyReturnAllowed=allowed)
        f.enterInitializationMode()
        f.exitInitializationMode()
        _, _, early, t_last = f.doStep(0.0, 1.0)
        if allowed:
            assert early and abs(t_last - t_hit) < 1e-9
            h, v = f.getFloat64([vr["h"], vr["v"]])
            assert abs(h) < 1e-9 and abs(v - 0.8 * 9.81 * t_hit) < 1e-8
            assert f.getInt32([vr["bounce_count"]]) == [1]
            _, _, early2, t2 = f.doStep(t_last, 1.0 - t_last)
            assert not early2 and t2 == 1.0
        else:
            assert not early and t_last == 1.0
        f.terminate()
        f.freeInstance()


@pytest.mark.parametrize("name, start", [("dip_payload", {"theta": 0.05}),
                                         ("trlm", {"q": [0.0, 0.4, -0.2], "dq": [0.1, 0, 0]})])
def test_a_3_0_state_resumes_in_a_fresh_instance(fmu3, name, start):
    path = str(fmu3(name))
    md = read_model_description(path)
    whole = simulate_fmu(path, fmi_type="CoSimulation", stop_time=1.0, output_interval=0.01,
                         start_values=start)
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    f.instantiate()
    simulate_fmu(path, fmi_type="CoSimulation", stop_time=0.5, output_interval=0.01,
                 start_values=start, fmu_instance=f, terminate=False)
    blob = f.serializeFMUState(f.getFMUState())
    f.terminate()
    f.freeInstance()
    cont = simulate_fmu(path, fmi_type="CoSimulation", start_time=0.5, stop_time=1.0,
                        output_interval=0.01, fmu_state=bytes(blob))
    sel = whole["time"] >= 0.5 - 1e-12
    assert np.ptp(whole["x[2]"]) > 1e-3         # it moves
    for n in whole.dtype.names[1:]:
        assert np.allclose(whole[n][sel], cont[n], rtol=1e-12, atol=1e-12), n


def test_vectors_of_one_unit_are_arrays_and_mixed_ones_scalars(fmu3):
    """trlm: q[3] (rad), dq[3] (rad/s), der(q), der(dq), q_start, dq_start, u[3] (N.m) are
    arrays; x[1..6] (rad and rad/s), tip_x stay scalars. Each derivative names its state
    array; ContinuousStateDerivative lists der(q), der(dq); their dependencies are the union
    of their elements' (casadi's Jacobian at a random point is nonzero only there)."""
    path = fmu3("trlm")
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    dims = {n: [int(d.start) for d in x.dimensions] for n, x in v.items() if x.dimensions}
    assert dims == {"q": [3], "dq": [3], "der(q)": [3], "der(dq)": [3], "u": [3],
                    "q_start": [3], "dq_start": [3]}
    assert (v["q"].unit, v["dq"].unit, v["der(dq)"].unit, v["u"].unit) == (
        "rad", "rad/s", "rad/s2", "N.m")
    assert v["der(q)"].derivative is v["q"] and v["der(dq)"].derivative is v["dq"]
    assert element_aliases(str(path))[v["q"].valueReference] == ["th1", "th2", "th3"]
    assert all(f"x[{i}]" in v and not v[f"x[{i}]"].dimensions for i in range(1, 7))
    assert [d.variable.name for d in md.derivatives] == ["der(q)", "der(dq)"]
    system = load_any_system("trlm")
    A, B, _, _ = system.linearize(np.random.default_rng(1).uniform(-1, 1, 6), [0.3, -0.2, 0.1])
    known = {n: v[n].valueReference for n in ("q", "dq", "u")}
    cols = [known["q"], known["dq"]] * 3
    for d, rows in zip(md.derivatives, ([0, 2, 4], [1, 3, 5])):
        deps = {x.valueReference for x in d.dependencies}
        seen = {cols[c] for r in rows for c in np.flatnonzero(A[r])}
        seen |= {known["u"] for r in rows if np.any(B[r])}
        assert seen == deps, d.variable.name


def test_gain_matrices_are_row_major_float64_matrices(fmu, fmu3):
    """An LQR gain K[i,j] is one Float64 matrix parameter [rows, cols] whose start values are
    the 2.0 scalars row by row; PID gains Kp[k] are 1-D arrays."""
    for name, shape in (("dip_payload_lqr", [1, 6]), ("coaxial_arm_lq", [3, 8])):
        md2 = read_model_description(str(fmu(name)))
        K2 = [float(x.start) for x in md2.modelVariables if x.name.startswith("K[")]
        v = {x.name: x for x in read_model_description(str(fmu3(name))).modelVariables}
        assert [int(d.start) for d in v["K"].dimensions] == shape
        assert [float(t) for t in v["K"].start.split()] == K2
        assert v["K"].causality == "parameter" and v["K"].variability == "tunable"
    v = {x.name: x for x in read_model_description(str(fmu3("trlm_pid"))).modelVariables}
    assert [int(d.start) for d in v["Kp"].dimensions] == [3] and v["Ki"].unit == "1/s"


def test_me_state_vector_is_in_the_3_0_order(fmu3):
    """trlm's fmi3GetContinuousStates gives q then dq (the ContinuousStateDerivative order),
    fmi3SetContinuousStates takes them so, and the derivatives follow: der(q) = dq."""
    import ctypes
    md, f = _model(fmu3("trlm"))
    v = {x.name: x.valueReference for x in md.modelVariables}
    f.enterInitializationMode()
    f.setFloat64([v["q"], v["dq"]], [0.1, 0.2, 0.3, -1.0, -2.0, -3.0])
    f.exitInitializationMode()
    f.enterContinuousTimeMode()
    x = (ctypes.c_double * 6)()
    f.getContinuousStates(x, 6)
    assert list(x) == [0.1, 0.2, 0.3, -1.0, -2.0, -3.0]
    f.setContinuousStates((ctypes.c_double * 6)(0.4, 0.5, 0.6, 1.5, 2.5, 3.5), 6)
    assert f.getFloat64([v["q"]], nValues=3) == [0.4, 0.5, 0.6]
    assert f.getFloat64([v["dq"]], nValues=3) == [1.5, 2.5, 3.5]
    dx = (ctypes.c_double * 6)()
    f.getContinuousStateDerivatives(dx, 6)
    system = load_any_system("trlm")
    ref = system.rhs([0.4, 1.5, 0.5, 2.5, 0.6, 3.5], [0.0, 0.0, 0.0])
    assert list(dx)[:3] == [1.5, 2.5, 3.5]
    assert np.allclose(list(dx)[3:], ref[[1, 3, 5]], rtol=1e-13, atol=0)
    f.terminate()
    f.freeInstance()


def test_a_declared_vector_of_mixed_units_is_refused():
    from cosim.fmi.variables import model_variables
    from cosim.modeling import ModelError
    system = load_any_system("trlm")
    system.vectors = {"q": ("th1", "th1_dot")}
    with pytest.raises(ModelError, match=r"trlm: vector 'q' cannot be one FMI 3.0 array: "
                                         r"their units differ \(rad, rad/s\)"):
        model_variables(system, arrays=True)
    system.vectors = {"q": ("th1", "th9")}
    with pytest.raises(ModelError, match=r"vector 'q': \['th9'\] are not states"):
        model_variables(system, arrays=True)


def test_what_the_3_0_fmu_does_not_have_is_refused_with_a_message(fmu3):
    from fmpy.fmi1 import FMICallException
    messages = []

    def log(env, status, category, message):
        messages.append((status, message.decode()))

    md, f = _model(fmu3("dip_payload"), logMessage=log)
    for call, words in ((f.enterConfigurationMode, "no structural parameters"),
                        (lambda: f.getClock([0]), "no clocks"),
                        (lambda: f.getBoolean([0]), "no Boolean variables")):
        with pytest.raises(FMICallException):
            call()
        assert messages and messages[-1][0] == 3 and words in messages[-1][1], messages[-1:]
    f.freeInstance()


def test_3_0_builds_are_byte_identical(tmp_path):
    system = load_any_system("pendulum")
    a = build_fmu(system, tmp_path / "a", force=True, fmi=3).read_bytes()
    b = build_fmu(load_any_system("pendulum"), tmp_path / "b", force=True, fmi=3).read_bytes()
    assert a == b
    with zipfile.ZipFile(tmp_path / "a" / "pendulum.fmu") as z:
        names = z.namelist()
    assert "binaries/x86_64-linux/pendulum.so" in names
    assert "sources/buildDescription.xml" in names and "sources/fmi3_functions.c" in names


def test_controller_references_and_commands_are_arrays(fmu3):
    """trlm_pid: r and u are 1-D Float64 arrays of 3 (the 2.0 scalars r[k], u[k]); reading u
    gives its 3 values, an element's own value reference or a wrong nValues is refused."""
    from fmpy.fmi1 import FMICallException
    md, f = _model(fmu3("trlm_pid"))
    v = {x.name: x for x in md.modelVariables}
    assert [d.start for d in v["u"].dimensions] == [3] and v["u"].unit == "N.m"
    assert [d.start for d in v["r"].dimensions] == [3] and v["r"].causality == "input"
    f.enterInitializationMode()
    f.setFloat64([v["r"].valueReference], [0.1, 0.2, 0.3])
    f.exitInitializationMode()
    u = f.getFloat64([v["u"].valueReference], nValues=3)
    assert len(u) == 3 and all(abs(x) > 0 for x in u)
    with pytest.raises(FMICallException):
        f.getFloat64([v["u"].valueReference + 1], nValues=1)     # an element, no variable
    with pytest.raises(FMICallException):
        f.getFloat64([v["u"].valueReference], nValues=1)         # 3 values, not 1
    f.terminate()
    f.freeInstance()


def test_wrong_3_0_calls_return_an_error_and_never_crash(fmu3, tmp_path):
    """A NULL instance, a call of the other interface, a call in the wrong mode, NULL output
    pointers: fmi3Error (3), the instance still usable."""
    import ctypes as C
    path = fmu3("bouncing_ball")
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    md = read_model_description(str(path))
    lib = C.CDLL(str(tmp_path / "binaries" / "x86_64-linux" / "bouncing_ball.so"))
    P, D, S, B = C.c_void_p, C.c_double, C.c_size_t, C.c_bool
    for name, args in {"fmi3DoStep": [P, D, D, B, P, P, P, P],
                       "fmi3GetFloat64": [P, P, S, P, S], "fmi3SetFloat64": [P, P, S, P, S],
                       "fmi3UpdateDiscreteStates": [P, P, P, P, P, P, P],
                       "fmi3EnterInitializationMode": [P, B, D, D, B, D],
                       "fmi3ExitInitializationMode": [P], "fmi3EnterStepMode": [P],
                       "fmi3GetContinuousStateDerivatives": [P, P, S],
                       "fmi3GetNumberOfContinuousStates": [P, P], "fmi3FreeInstance": [P],
                       "fmi3InstantiateCoSimulation": [C.c_char_p, C.c_char_p, C.c_char_p, B, B,
                                                       B, B, P, S, P, P, P]}.items():
        getattr(lib, name).argtypes = args
    lib.fmi3InstantiateCoSimulation.restype = P
    ERR = 3
    assert lib.fmi3DoStep(None, 0.0, 0.1, True, None, None, None, None) == ERR
    assert lib.fmi3GetFloat64(None, None, 0, None, 0) == ERR
    assert lib.fmi3GetNumberOfContinuousStates(None, None) == ERR
    assert lib.fmi3EnterStepMode(None) == ERR
    messages = []
    LOG = C.CFUNCTYPE(None, P, C.c_int, C.c_char_p, C.c_char_p)
    log = LOG(lambda env, st, cat, msg: messages.append(msg.decode()))
    inst = lib.fmi3InstantiateCoSimulation(b"b", md.guid.encode(), None, False, False, False,
                                           False, None, 0, None, C.cast(log, P), None)
    assert inst
    b = (C.c_bool * 3)()
    t = C.c_double()
    # a step before initialisation, a Model Exchange call, NULL outputs
    assert lib.fmi3DoStep(inst, 0.0, 0.1, True, C.byref(b, 0), C.byref(b, 1), C.byref(b, 2),
                          C.byref(t)) == ERR
    assert "not allowed in Instantiated" in messages[-1]
    dx = (C.c_double * 2)()
    assert lib.fmi3GetContinuousStateDerivatives(inst, dx, 2) == ERR
    assert "not part of the Co-Simulation interface" in messages[-1]
    assert lib.fmi3EnterInitializationMode(inst, False, 0.0, 0.0, False, 0.0) == 0
    assert lib.fmi3ExitInitializationMode(inst) == 0
    assert lib.fmi3DoStep(inst, 0.0, 0.1, True, None, None, None, None) == ERR
    assert "NULL output argument" in messages[-1]
    assert lib.fmi3UpdateDiscreteStates(inst, None, None, None, None, None, None) == ERR
    vr = (C.c_uint * 1)(10 ** 6)
    assert lib.fmi3GetFloat64(inst, vr, 1, (C.c_double * 1)(), 1) == ERR
    assert "no Float64 variable" in messages[-1]
    assert lib.fmi3DoStep(inst, 0.0, 0.1, True, C.byref(b, 0), C.byref(b, 1), C.byref(b, 2),
                          C.byref(t)) == 0 and abs(t.value - 0.1) < 1e-15
    lib.fmi3FreeInstance(inst)
    lib.fmi3FreeInstance(None)


def test_3_0_messages_name_the_3_0_functions(fmu3, tmp_path):
    """The shared core words its messages with its 2.0 names; a 3.0 importer reads the 3.0
    function it called (fmusim showed 'fmi2SetReal: parameter m1 ...' from the 3.0 trlm)
    and the 3.0 name of an array element (q[2], not th2)."""
    import ctypes as C
    path = fmu3("trlm")
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    md = read_model_description(str(path))
    v = {x.name: x.valueReference for x in md.modelVariables}
    lib = C.CDLL(str(tmp_path / "binaries" / "x86_64-linux" / "trlm.so"))
    P, D, S, B = C.c_void_p, C.c_double, C.c_size_t, C.c_bool
    for name, args in {"fmi3DoStep": [P, D, D, B, P, P, P, P],
                       "fmi3SetFloat64": [P, P, S, P, S],
                       "fmi3EnterInitializationMode": [P, B, D, D, B, D],
                       "fmi3ExitInitializationMode": [P], "fmi3GetFMUState": [P, P],
                       "fmi3SetFMUState": [P, P], "fmi3FreeFMUState": [P, P],
                       "fmi3FreeInstance": [P],
                       "fmi3InstantiateCoSimulation": [C.c_char_p, C.c_char_p, C.c_char_p, B, B,
                                                       B, B, P, S, P, P, P]}.items():
        getattr(lib, name).argtypes = args
    lib.fmi3InstantiateCoSimulation.restype = P
    messages = []
    LOG = C.CFUNCTYPE(None, P, C.c_int, C.c_char_p, C.c_char_p)
    log = LOG(lambda env, st, cat, msg: messages.append((st, msg.decode())))
    inst = lib.fmi3InstantiateCoSimulation(b"t", md.guid.encode(), None, False, True, False,
                                           False, None, 0, None, C.cast(log, P), None)
    assert inst
    b = (C.c_bool * 3)()
    t = C.c_double()
    assert lib.fmi3DoStep(inst, 0.0, 0.1, True, C.byref(b, 0), C.byref(b, 1), C.byref(b, 2),
                          C.byref(t)) == 3
    assert messages[-1] == (3, "fmi3DoStep: not allowed in Instantiated (Co-Simulation)")
    vr = (C.c_uint * 1)(v["m1"])
    assert lib.fmi3SetFloat64(inst, vr, 1, (C.c_double * 1)(-1.0), 1) == 3
    assert messages[-1] == (3, "fmi3SetFloat64: parameter m1 must be > 0 kg, got -1")
    # an element of an array is named as the model description names it, not th2
    qs = (C.c_uint * 1)(v["q_start"])
    assert lib.fmi3SetFloat64(inst, qs, 1, (C.c_double * 3)(0.0, float("inf"), 0.0), 3) == 3
    assert messages[-1] == (3, "fmi3SetFloat64: start parameter of state q[2] must be "
                               "finite, got inf")
    assert lib.fmi3EnterInitializationMode(inst, False, 0.0, 1.0, True, 0.5) == 3
    assert messages[-1] == (3, "fmi3EnterInitializationMode: stopTime 0.5 is before "
                               "startTime 1")
    assert lib.fmi3EnterInitializationMode(inst, False, 0.0, 0.0, False, 0.0) == 0
    assert lib.fmi3ExitInitializationMode(inst) == 0
    assert lib.fmi3SetFMUState(inst, C.cast(C.pointer(C.c_double(1.0)), P)) == 3
    assert messages[-1][1].startswith("fmi3SetFMUState: not a state made by this instance's "
                                      "fmi3GetFMUState or fmi3DeserializeFMUState"), messages[-1]
    state = P()
    assert lib.fmi3GetFMUState(inst, C.byref(state)) == 0
    # the state itself instead of its address, as fmusim passes it: freed, with a warning
    assert lib.fmi3FreeFMUState(inst, state) == 0
    assert messages[-1][0] == 1 and messages[-1][1].startswith(
        "fmi3FreeFMUState: given the FMU state itself"), messages[-1]
    assert not [m for _, m in messages if "fmi2" in m], messages
    lib.fmi3FreeInstance(inst)
