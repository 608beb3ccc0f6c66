"""The FMI 2.0 state machine (spec. sections 3.2.3 and 4.2.4), call by call: in each mode a
function is accepted (fmi2OK) or refused (fmi2Error) as the standard's tables say."""
from __future__ import annotations

import ctypes as C

import pytest
from fmpy.fmi2 import fmi2EventInfo

from tests.fmi_models.harness import CS, ERROR, ME, OK, RawFMU


def probe(f: RawFMU, call: str) -> int:
    """Status of one representative call (arguments valid, so only the mode decides)."""
    x = (C.c_double * 2)(0.6, -0.3)
    vr_theta, vr_m, vr_u = f.vr["theta"], f.vr["m"], f.vr["u[1]"]
    one = (C.c_double * 1)(0.7)
    info = fmi2EventInfo()
    flags = (C.c_int * 2)()
    return {
        "GetReal": lambda: f.call("fmi2GetReal", (C.c_uint * 1)(vr_theta), 1, (C.c_double * 1)()),
        "SetState": lambda: f.call("fmi2SetReal", (C.c_uint * 1)(vr_theta), 1, one),
        "SetInput": lambda: f.call("fmi2SetReal", (C.c_uint * 1)(vr_u), 1, one),
        "SetTunable": lambda: f.call("fmi2SetReal", (C.c_uint * 1)(vr_m), 1, one),
        "SetFixed": lambda: f.call("fmi2SetReal", (C.c_uint * 1)(f.vr["l"]), 1, one),
        "GetDerivatives": lambda: f.call("fmi2GetDerivatives", (C.c_double * 2)(), 2),
        "SetContinuousStates": lambda: f.call("fmi2SetContinuousStates", x, 2),
        "SetTime": lambda: f.call("fmi2SetTime", 0.0),
        "NewDiscreteStates": lambda: f.call("fmi2NewDiscreteStates", C.byref(info)),
        "CompletedIntegratorStep": lambda: f.call("fmi2CompletedIntegratorStep", 1,
                                                  C.byref(flags, 0), C.byref(flags, 4)),
        "DoStep": lambda: f.call("fmi2DoStep", 0.0, 0.0, 1),
        "SetupExperiment": lambda: f.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
    }[call]()


ME_TABLE = {  # call -> modes in which FMI 2.0 allows it (for this kind of variable)
    "GetReal": {"init", "event", "ct", "terminated"},
    # a state in continuous-time mode: accepted as fmi2SetContinuousStates would (FMI 2.0
    # is ambiguous there; casadi's DaeBuilder import relies on it)
    "SetState": {"instantiated", "init", "ct"},
    "SetInput": {"instantiated", "init", "event", "ct"},
    "SetTunable": {"instantiated", "init", "event"},
    "SetFixed": {"instantiated", "init"},
    "GetDerivatives": {"init", "event", "ct", "terminated"},
    "SetContinuousStates": {"ct"},
    "SetTime": {"event", "ct"},
    "NewDiscreteStates": {"event"},
    "CompletedIntegratorStep": {"ct"},
    "DoStep": set(),
    "SetupExperiment": {"instantiated"},
}
CS_TABLE = {
    "GetReal": {"init", "step", "terminated"},
    "SetState": {"instantiated", "init"},
    "SetInput": {"instantiated", "init", "step"},
    "SetTunable": {"instantiated", "init", "step"},
    "SetFixed": {"instantiated", "init"},
    "DoStep": {"step"},
    "NewDiscreteStates": set(),
    "SetupExperiment": {"instantiated"},
}


def enter(f: RawFMU, kind: int, mode: str) -> None:
    steps = {"instantiated": [], "init": ["setup", "fmi2EnterInitializationMode"]}
    steps["event"] = steps["init"] + ["fmi2ExitInitializationMode"]
    steps["step"] = steps["event"]
    steps["ct"] = steps["event"] + ["fmi2EnterContinuousTimeMode"]
    steps["terminated"] = steps["event"] + ["fmi2Terminate"]
    for s in steps[mode]:
        st = (f.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) if s == "setup"
              else f.call(s))
        assert st == OK, (mode, s, f.last_error())


@pytest.mark.parametrize("kind,table,modes", [
    (ME, ME_TABLE, ["instantiated", "init", "event", "ct", "terminated"]),
    (CS, CS_TABLE, ["instantiated", "init", "step", "terminated"]),
])
def test_each_call_is_accepted_exactly_in_the_modes_the_standard_allows(fmu, kind, table,
                                                                         modes):
    wrong = []
    for call, allowed in table.items():
        for mode in modes:
            f = RawFMU(fmu("pendulum"), kind)
            enter(f, kind, mode)
            st = probe(f, call)
            expected = OK if mode in allowed else ERROR
            if st != expected:
                wrong.append((call, mode, st, f.last_error()))
            if st == ERROR:
                assert f.last_error(), (call, mode)  # every refusal says why
            f.free()
    assert wrong == []
