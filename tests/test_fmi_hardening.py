"""The FMU binary against hostile use (issue 13): forged or foreign FMU states, one very long
communication step, a sample period that would never return."""
from __future__ import annotations

import ctypes as C
import math
import struct

import numpy as np
import pytest

from tests.fmi_models.harness import CS, ERROR, OK, RawFMU


def _blob(f):
    state = C.c_void_p()
    assert f.call("fmi2GetFMUstate", C.byref(state)) == OK
    size = C.c_size_t()
    assert f.call("fmi2SerializedFMUstateSize", state, C.byref(size)) == OK
    buf = (C.c_char * size.value)()
    assert f.call("fmi2SerializeFMUstate", state, buf, size.value) == OK
    assert f.call("fmi2FreeFMUstate", C.byref(state)) == OK
    return bytearray(buf.raw)


def _header(f):
    return 8 + len(f.md.guid) + 1       # magic, GUID with its NUL


def _deserialize(f, blob):
    buf = (C.c_char * len(blob)).from_buffer_copy(bytes(blob))
    s = C.c_void_p()
    return f.call("fmi2DeSerializeFMUstate", buf, len(blob), C.byref(s)), s


def test_forged_state_contents_are_refused(fmu):
    f = RawFMU(fmu("dip_payload"), CS)
    f.init()
    good = _blob(f)
    h = _header(f)
    st, s = _deserialize(f, good)
    assert st == OK
    assert f.call("fmi2FreeFMUstate", C.byref(s)) == OK
    # Snapshot layout: time, x[NX], u[NU], p[NP], ...
    nx, nu = f.nx, len([v for v in f.md.modelVariables if v.causality == "input"])
    params = [v.name for v in f.md.modelVariables if v.causality == "parameter"]
    i_m1 = params.index("m1")
    cases = {
        "time 6e277": (0, 6e277, "time"),
        "NaN state": (8, math.nan, "state"),
        "m1 = -1": (8 * (1 + nx + nu + i_m1), -1.0, "parameter m1"),
        "inf input": (8 * (1 + nx), math.inf, "input"),
    }
    for what, (off, value, words) in cases.items():
        bad = bytearray(good)
        struct.pack_into("d", bad, h + off, value)
        st, _ = _deserialize(f, bad)
        assert st == ERROR, what
        assert "invalid state" in f.last_error() and words in f.last_error(), (what, f.last_error())
    bad = bytearray(good)
    bad[8] ^= 1                                            # another model's GUID
    assert _deserialize(f, bad)[0] == ERROR and "GUID" in f.last_error()
    assert _deserialize(f, good[:-1])[0] == ERROR and "bytes" in f.last_error()
    f.free()


def test_set_state_takes_only_this_instances_states(fmu):
    f, g = RawFMU(fmu("pendulum"), CS, "f"), RawFMU(fmu("pendulum"), CS, "g")
    f.init(), g.init()
    mine = C.c_void_p()
    assert g.call("fmi2GetFMUstate", C.byref(mine)) == OK
    assert f.call("fmi2SetFMUstate", mine) == ERROR              # g's state
    assert "not a state made by this instance" in f.last_error()
    forged = (C.c_char * 4096)()                                  # any memory
    assert f.call("fmi2SetFMUstate", C.cast(forged, C.c_void_p)) == ERROR
    assert f.call("fmi2FreeFMUstate", C.byref(mine)) == ERROR      # f cannot free g's
    assert g.call("fmi2SetFMUstate", mine) == OK
    assert g.call("fmi2FreeFMUstate", C.byref(mine)) == OK
    assert mine.value is None
    f.free(), g.free()


def test_free_state_given_the_state_itself_frees_it_and_says_so(fmu):
    """Some importers (the Reference FMUs' fmusim) pass the state, not its address, to
    fmi2/fmi3FreeFMUstate: it is one of our allocations, so it is freed with a warning; a
    second call with the same pointer is refused (it is no state of this instance any more)."""
    f = RawFMU(fmu("pendulum"), CS)
    f.init()
    st = C.c_void_p()
    assert f.call("fmi2GetFMUstate", C.byref(st)) == OK
    f.lib.fmi2SetDebugLogging.argtypes = [C.c_void_p, C.c_int, C.c_size_t, C.c_void_p]
    assert f.call("fmi2SetDebugLogging", 1, 0, None) == OK
    f.lib.fmi2FreeFMUstate.argtypes = [C.c_void_p, C.c_void_p]
    assert f.call("fmi2FreeFMUstate", st) == OK
    assert any("the FMU state itself" in m for _, m in f.messages)
    assert f.call("fmi2SetFMUstate", st) == ERROR
    f.free()


def test_long_step_from_a_large_angle_is_subdivided(fmu):
    """One fmi2DoStep of 1000 s from near the top ends where physics says: the damped
    pendulum at rest, hanging down (the integrator first tries the whole step at once; a
    failed trial point now shortens the step instead of ending in Error)."""
    path = fmu("pendulum")
    f = RawFMU(path, CS)
    f.init(values={"theta": 3.0, "theta_dot": 0.0})
    assert f.do_step(0.0, 1000.0) == OK, f.last_error()
    theta, theta_dot = f.get(["theta", "theta_dot"])
    assert abs(math.remainder(theta, 2 * math.pi)) < 1e-6 and abs(theta_dot) < 1e-6
    f.free()


def test_long_dip_step_from_large_angle(fmu):
    f = RawFMU(fmu("dip_payload"), CS)
    f.init(values={"theta": 2.5, "phi": -2.0})
    st = f.do_step(0.0, 1000.0)
    assert st == OK, f.last_error()
    assert all(np.isfinite(f.get([f"x[{i}]" for i in range(1, 7)])))
    f.free()


def test_samples_per_step_are_capped(fmu):
    for ts in (1e-12, 1e-300):
        f = RawFMU(fmu("sampled_pi"), CS)
        f.init(values={"Ts": ts})
        assert f.do_step(0.0, 1e-3) == ERROR
        assert "samples of sample_period" in f.last_error(), f.last_error()
        f.free()


def test_controller_sample_period_has_a_minimum(fmu):
    from fmpy import read_model_description
    md = read_model_description(str(fmu("trlm_pid")))
    ts = next(v for v in md.modelVariables if v.name == "sample_period")
    assert float(ts.min) == 1e-6                 # declared in the modelDescription ...
    f = RawFMU(fmu("trlm_pid"), CS)              # ... and enforced by the binary
    assert f.set({"sample_period": 1e-12}) == ERROR
    assert "sample_period" in f.last_error()
    assert f.set({"sample_period": 1e-6}) == OK
    f.free()


@pytest.mark.parametrize("name", ["dip_payload", "trlm", "coaxial_arm"])
def test_a_step_beyond_the_internal_step_budget_returns_an_error_quickly(fmu, name):
    """fmi2DoStep of 1e297 s would take forever: past the declared budget of internal steps
    it returns fmi2Error, says so, and the call ends within seconds."""
    import time
    import xml.etree.ElementTree as ET
    import zipfile
    path = fmu(name)
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    budget = int(root.find("VendorAnnotations/Tool/DoStepBudget").get(
        "maxInternalStepsPerDoStep"))
    f = RawFMU(path, CS)
    f.init(values={f.md.modelVariables[1].name: 0.3})   # a second state off equilibrium
    t0 = time.perf_counter()
    assert f.do_step(0.0, 1e297) == ERROR
    assert time.perf_counter() - t0 < 20.0
    assert f"{budget} internal integrator steps" in f.last_error(), f.last_error()
    f.free()
