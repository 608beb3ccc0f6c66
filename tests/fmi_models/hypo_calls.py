"""Hypothesis: random FMI call sequences on one FMU binary, in this (child) process.

    python -m tests.fmi_models.hypo_calls {0|1} EXAMPLES FMU[=SO] [FMU[=SO] ...]

Every call must return OK, Warning, Discard or Error (never Fatal, never a crash or a hang),
and an instance in Error still answers the next calls. Exit 0 when all examples of every FMU
pass. SO: a binary to load instead of the FMU's own (an ASan build in the slow suite)."""
from __future__ import annotations

import ctypes as C
import math
import sys

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fmi_models.harness import RawFMU

VALUES = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf, -math.inf, 0.0,
                                                         1e300, -1e-300, 1e-12]))
STEPS = st.sampled_from([0.0, 1e-3, 0.01, 0.1, 1.0, 10.0, -1.0, math.nan, math.inf, 1e-300])
OPS = st.sampled_from(["setup", "init", "exit_init", "get_real", "set_real", "do_step",
                       "event", "new_discrete", "continuous", "set_time", "set_x", "get_x",
                       "get_dx", "get_z", "completed", "get_state", "set_state", "free_state",
                       "serialize", "deserialize", "reset", "terminate", "directional"])
CALL = st.tuples(OPS, st.lists(st.integers(0, 2**32 - 1) | st.integers(0, 60), max_size=4),
                 st.lists(VALUES, max_size=8), STEPS, st.integers(0, 255), st.integers(0, 400))


def run_sequence(fmu, kind, calls, so=None):
    f = RawFMU(fmu, kind)
    if so is not None:                  # the same FMU through another build of its binary
        f.lib = C.CDLL(so)
        from tests.fmi_models.harness import _PROTOS
        for fn, (res, args) in _PROTOS.items():
            g = getattr(f.lib, fn)
            g.restype, g.argtypes = res, args
        f.c = f.lib.fmi2Instantiate(b"h", kind, f.md.guid.encode(), b"file:///tmp",
                                    C.addressof(f._cb), 0, 0)
    assert f.c, "instantiate failed"
    nx, nz = f.nx, f.nz
    states, blob = [], None
    t = 0.0
    try:
        for op, vrs, vals, h, byte, pos in calls:
            n = len(vrs)
            vr = (C.c_uint * max(n, 1))(*vrs)
            v = (C.c_double * max(n, 1))(*(vals + [0.0] * n)[:n])
            if op == "setup":
                st_ = f.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
            elif op == "init":
                st_ = f.call("fmi2EnterInitializationMode")
            elif op == "exit_init":
                st_ = f.call("fmi2ExitInitializationMode")
            elif op == "get_real":
                st_ = f.call("fmi2GetReal", vr, n, v)
            elif op == "set_real":
                st_ = f.call("fmi2SetReal", vr, n, v)
            elif op == "do_step":
                st_ = f.call("fmi2DoStep", t, h, 1)
                if st_ == 0 and math.isfinite(h) and h > 0:
                    t += h
            elif op == "event":
                st_ = f.call("fmi2EnterEventMode")
            elif op == "new_discrete":
                from fmpy.fmi2 import fmi2EventInfo
                info = fmi2EventInfo()
                st_ = f.call("fmi2NewDiscreteStates", C.byref(info))
            elif op == "continuous":
                st_ = f.call("fmi2EnterContinuousTimeMode")
            elif op == "set_time":
                st_ = f.call("fmi2SetTime", vals[0] if vals else 0.5)
            elif op == "set_x":
                x = (C.c_double * max(nx, 1))(*(vals + [0.0] * nx)[:max(nx, 1)])
                st_ = f.call("fmi2SetContinuousStates", x, nx)
            elif op == "get_x":
                st_ = f.call("fmi2GetContinuousStates", (C.c_double * max(nx, 1))(), nx)
            elif op == "get_dx":
                st_ = f.call("fmi2GetDerivatives", (C.c_double * max(nx, 1))(), nx)
            elif op == "get_z":
                st_ = f.call("fmi2GetEventIndicators", (C.c_double * max(nz, 1))(), nz)
            elif op == "completed":
                a, b = C.c_int(), C.c_int()
                st_ = f.call("fmi2CompletedIntegratorStep", 1, C.byref(a), C.byref(b))
            elif op == "get_state":
                s = C.c_void_p()
                st_ = f.call("fmi2GetFMUstate", C.byref(s))
                if st_ == 0:
                    states.append(s)
            elif op == "set_state":
                s = states[pos % len(states)] if states else C.c_void_p(0x1000 + pos)
                st_ = f.call("fmi2SetFMUstate", s)
            elif op == "free_state":
                if not states:
                    continue
                st_ = f.call("fmi2FreeFMUstate", C.byref(states.pop(pos % len(states))))
            elif op == "serialize":
                if not states:
                    continue
                size = C.c_size_t()
                s = states[pos % len(states)]
                st_ = f.call("fmi2SerializedFMUstateSize", s, C.byref(size))
                if st_ == 0:
                    buf = (C.c_char * size.value)()
                    st_ = f.call("fmi2SerializeFMUstate", s, buf, size.value)
                    blob = bytearray(buf.raw)
            elif op == "deserialize":
                if blob is None:
                    continue
                bad = bytearray(blob)
                bad[pos % len(bad)] = byte          # one byte changed (or the same)
                buf = (C.c_char * len(bad)).from_buffer_copy(bytes(bad))
                s = C.c_void_p()
                st_ = f.call("fmi2DeSerializeFMUstate", buf, len(bad) - (byte == 0), C.byref(s))
                if st_ == 0:
                    states.append(s)
            elif op == "reset":
                st_ = f.call("fmi2Reset")
                t = 0.0
            elif op == "terminate":
                st_ = f.call("fmi2Terminate")
            else:
                k = max(n, 1)
                st_ = f.call("fmi2GetDirectionalDerivative", vr, n, vr, n, v,
                             (C.c_double * k)())
            assert st_ in (0, 1, 2, 3), (op, st_)
    finally:
        for s in states:
            f.call("fmi2FreeFMUstate", C.byref(s))
        f.free()


def main(argv):
    kind, examples = int(argv[0]), int(argv[1])
    for spec in argv[2:]:
        fmu, _, so = spec.partition("=")

        @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(st.lists(CALL, min_size=1, max_size=40))
        def prop(calls):
            run_sequence(fmu, kind, calls, so or None)

        print(f"{fmu}: ", end="", flush=True)
        prop()
        print("ok", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
