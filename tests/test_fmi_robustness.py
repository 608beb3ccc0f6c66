"""Driving the binary directly: wrong calls give fmi2Error and a log message, never a crash;
instances are independent; instantiate/free does not leak."""
from __future__ import annotations

import ctypes as C
import math

import numpy as np
import pytest

from tests.fmi_models.harness import CS, ERROR, ME, OK, RawFMU


@pytest.fixture()
def cs(fmu):
    f = RawFMU(fmu("pendulum"), CS)
    yield f
    f.free()


@pytest.fixture()
def me(fmu):
    f = RawFMU(fmu("pendulum"), ME)
    yield f
    f.free()


def test_wrong_value_reference(cs):
    cs.init()
    out = (C.c_double * 1)()
    assert cs.call("fmi2GetReal", (C.c_uint * 1)(9999), 1, out) == ERROR
    assert "unknown value reference 9999" in cs.last_error()
    assert cs.call("fmi2SetReal", (C.c_uint * 1)(9999), 1, (C.c_double * 1)(1.0)) == ERROR
    assert cs.call("fmi2GetInteger", (C.c_uint * 1)(0), 1, (C.c_int * 1)()) == ERROR
    assert "no" in cs.last_error() or "Integer" in cs.last_error()


def test_null_arguments(cs, fmu):
    cs.init()
    assert cs.call("fmi2GetReal", None, 1, None) == ERROR
    assert "NULL" in cs.last_error()
    assert cs.call("fmi2SetReal", None, 2, None) == ERROR
    assert cs.call("fmi2GetFMUstate", None) == ERROR
    # a NULL instance is refused without touching anything
    assert cs.lib.fmi2DoStep(None, 0.0, 0.1, 1) == ERROR
    assert cs.lib.fmi2GetReal(None, None, 0, None) == ERROR
    # instantiation with a wrong GUID fails cleanly, with a message
    bad = RawFMU(fmu("pendulum"), CS, guid="{not-the-guid}")
    assert bad.c is None and "does not match" in bad.last_error()


def test_calls_in_the_wrong_state(cs, me):
    assert cs.do_step(0.0, 0.1) == ERROR
    assert "not allowed in Instantiated" in cs.last_error()
    me.init()
    # Model Exchange: states only through fmi2SetContinuousStates, only in continuous-time mode
    assert me.set_states([0.1, 0.2]) == ERROR
    assert "not allowed in EventMode" in me.last_error()
    assert me.set({"theta": 0.1}) == ERROR
    assert "can only be set before initialization ends or in continuous-time mode" in \
        me.last_error()
    assert me.call("fmi2EnterContinuousTimeMode") == OK
    assert me.call("fmi2NewDiscreteStates", None) == ERROR
    # a tunable parameter cannot change in continuous-time mode, a fixed one not after init
    assert me.set({"m": 1.0}) == ERROR and "in event mode" in me.last_error()
    assert me.call("fmi2EnterEventMode") == OK
    assert me.set({"l": 1.0}) == ERROR and "fixed parameter l" in me.last_error()
    assert me.set({"m": 1.0}) == OK
    assert me.call("fmi2DoStep", 0.0, 0.1, 1) == ERROR  # a CS call on an ME instance
    assert "not part of the Model Exchange interface" in me.last_error()


def test_nan_input_and_invalid_masses_are_refused(cs):
    cs.init()
    assert cs.set({"u[1]": math.nan}) == ERROR
    assert "input u[1] must be finite" in cs.last_error()
    for bad in (0.0, -0.5):
        assert cs.set({"m": bad}) == ERROR
        assert "parameter m must be > 0 kg" in cs.last_error()
    # a refused call changes nothing
    assert cs.get(["m", "u[1]"]) == [0.5, 0.0]
    assert cs.set({"m": math.inf}) == ERROR
    assert cs.set({"m": 0.7}) == OK and cs.get(["m"]) == [0.7]


def test_invalid_mass_refused_before_initialization_too(fmu):
    f = RawFMU(fmu("dip_payload"), ME)
    assert f.set({"M": 0.0}) == ERROR and "parameter M must be > 0 kg" in f.last_error()
    assert f.set({"m3": -0.1}) == ERROR and "m3 must be >= 0 kg" in f.last_error()
    f.free()


def test_singular_mass_matrix_gives_error_not_nan(fmu):
    f = RawFMU(fmu("singular_pendulum"), ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == OK
    out = (C.c_double * 2)()
    assert f.set_states([0.0, 0.0]) == OK  # q = 0: the inertia vanishes
    assert f.call("fmi2GetDerivatives", out, 2) == ERROR
    assert "not finite" in f.last_error() and "singular mass matrix" in f.last_error()
    f.free()
    g = RawFMU(fmu("singular_pendulum"), CS)
    g.init()
    status = OK
    t = 0.0
    for _ in range(100):
        status = g.do_step(t, 0.01)
        if status != OK:
            break
        t += 0.01
    assert status == ERROR and g.last_error()
    assert g.do_step(t, 0.01) == ERROR  # the instance is now in the Error state
    assert g.call("fmi2Reset") == OK
    g.free()


def _run_cs(f: RawFMU, n: int, h: float) -> list[list[float]]:
    out, t = [], 0.0
    for _ in range(n):
        assert f.do_step(t, h) == OK, f.last_error()
        t += h
        out.append(f.get(["theta", "theta_dot"]))
    return out


def test_two_instances_interleaved_equal_each_alone(fmu):
    a, b = RawFMU(fmu("pendulum"), CS, "a"), RawFMU(fmu("pendulum"), CS, "b")
    a.init(values={"m": 0.3})
    b.init(values={"m": 2.0, "theta": -1.0})
    ra, rb, t = [], [], 0.0
    for _ in range(300):
        assert a.do_step(t, 0.01) == OK and b.do_step(t, 0.01) == OK
        t += 0.01
        ra.append(a.get(["theta", "theta_dot"]))
        rb.append(b.get(["theta", "theta_dot"]))
    a.free(), b.free()
    alone_a = RawFMU(fmu("pendulum"), CS)
    alone_a.init(values={"m": 0.3})
    alone_b = RawFMU(fmu("pendulum"), CS)
    alone_b.init(values={"m": 2.0, "theta": -1.0})
    assert ra == _run_cs(alone_a, 300, 0.01)
    assert rb == _run_cs(alone_b, 300, 0.01)
    assert ra != rb
    alone_a.free(), alone_b.free()


def _rss_kb() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4


def test_instantiate_free_cycles_do_not_grow_memory(fmu):
    probe = RawFMU(fmu("dip_payload"), CS)
    lib, cb, guid = probe.lib, probe._cb, probe.md.guid.encode()
    probe.free()

    def cycles(n):
        for i in range(n):
            c = lib.fmi2Instantiate(b"cycle", i % 2, guid, b"file:///tmp", C.addressof(cb), 0, 0)
            assert c
            lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
            lib.fmi2EnterInitializationMode(c)
            lib.fmi2ExitInitializationMode(c)
            lib.fmi2FreeInstance(c)

    cycles(200)  # warm up the allocator
    before = _rss_kb()
    cycles(1000)
    assert _rss_kb() - before < 256  # an Instance is ~10 kB: 1000 leaked ones would show


def test_fmu_state_roundtrip_and_serialisation(fmu):
    f = RawFMU(fmu("bouncing_ball"), CS)
    f.init()
    t = 0.0
    for _ in range(40):
        f.do_step(t, 0.01)
        t += 0.01
    state = C.c_void_p()
    assert f.call("fmi2GetFMUstate", C.byref(state)) == OK
    size = C.c_size_t()
    assert f.call("fmi2SerializedFMUstateSize", state, C.byref(size)) == OK
    buf = (C.c_char * size.value)()
    assert f.call("fmi2SerializeFMUstate", state, buf, size.value) == OK
    ahead = _run_cs_ball(f, t, 100)
    # restore from the deserialised copy (in a second instance: the bytes are portable)
    g = RawFMU(fmu("bouncing_ball"), CS)
    g.init()
    restored = C.c_void_p()
    assert g.call("fmi2DeSerializeFMUstate", buf, size.value, C.byref(restored)) == OK
    assert g.call("fmi2SetFMUstate", restored) == OK
    assert _run_cs_ball(g, t, 100) == ahead
    # and in the first instance from the in-memory state
    assert f.call("fmi2SetFMUstate", state) == OK
    assert _run_cs_ball(f, t, 100) == ahead
    assert g.call("fmi2DeSerializeFMUstate", buf, size.value - 1, C.byref(restored)) == ERROR
    for inst, s in ((f, state), (g, restored)):
        assert inst.call("fmi2FreeFMUstate", C.byref(s)) == OK
    f.free(), g.free()


def _run_cs_ball(f, t, n):
    out = []
    for _ in range(n):
        assert f.do_step(t, 0.01) == OK
        t += 0.01
        out.append(f.get(["h", "v"]) + f.get_int(["bounce_count"]))
    return out


def test_reset_returns_to_start_values(cs):
    cs.init(values={"m": 1.5})
    _run_cs(cs, 10, 0.01)
    assert cs.call("fmi2Reset") == OK
    cs.init()
    assert cs.get(["theta", "theta_dot", "m"]) == [0.6, -0.3, 0.5]
    assert np.isfinite(cs.get(["tip_x"])[0])


def test_wrong_sizes_and_log_categories(fmu):
    f = RawFMU(fmu("bouncing_ball"), ME)
    f.init()
    assert f.call("fmi2EnterContinuousTimeMode") == OK
    out = (C.c_double * 5)()
    assert f.call("fmi2GetDerivatives", out, 5) == ERROR
    assert "this model has 2 states" in f.last_error()
    assert f.call("fmi2GetEventIndicators", out, 2) == ERROR
    assert "1 event indicators" in f.last_error()
    f.free()
    g = RawFMU(fmu("bouncing_ball"), CS)
    set_logging = g.lib.fmi2SetDebugLogging
    set_logging.argtypes = [C.c_void_p, C.c_int, C.c_size_t, C.c_void_p]
    cats = (C.c_char_p * 1)(b"logNonsense")
    assert set_logging(g.c, 1, 1, cats) == ERROR
    assert "unknown log category 'logNonsense'" in g.last_error()
    g.init()
    _run_cs_ball(g, 0.0, 60)
    assert not any("event bounce" in m for _, m in g.messages)  # logging is off
    cats = (C.c_char_p * 1)(b"logEvents")
    assert set_logging(g.c, 1, 1, cats) == OK
    _run_cs_ball(g, 0.6, 60)
    assert any("event bounce at t=1.17" in m for _, m in g.messages)
    g.free()


def test_set_real_on_a_state_in_continuous_time_mode_acts_as_set_continuous_states(fmu):
    """FMI 2.0 is ambiguous here; importers such as casadi's DaeBuilder rely on it."""
    from tests.fmi_models.harness import ME, OK, RawFMU
    a, b = RawFMU(fmu("pendulum"), ME, "a"), RawFMU(fmu("pendulum"), ME, "b")
    for f in (a, b):
        f.init()
        assert f.call("fmi2EnterContinuousTimeMode") == OK
    assert a.set_states([0.3, -0.7]) == OK
    names = [v.name for v in a.md.modelVariables if v.causality == "local"
             and v.initial == "exact"][:2]
    assert b.set(dict(zip(names, [0.3, -0.7]))) == OK, b.last_error()
    assert a.derivatives(2) == b.derivatives(2) and b.get(names) == [0.3, -0.7]
    a.free()
    b.free()
