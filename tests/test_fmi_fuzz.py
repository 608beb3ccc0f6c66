"""Random call sequences (any function, any order, random value references, NaNs, NULLs)
against both interfaces: every call returns fmi2OK or fmi2Error, and nothing crashes.
Run in a child process so that a crash is reported as a failure, not a dead test session."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

FUZZ = textwrap.dedent("""
    import ctypes as C, math, random, sys
    sys.path.insert(0, ".")
    from tests.fmi_models.harness import RawFMU
    path, kind, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    rnd = random.Random(seed)
    f = RawFMU(path, kind)
    nreal = len([v for v in f.md.modelVariables if v.type == "Real"])
    nx, nz = f.nx, f.nz

    def vrs(n):
        return (C.c_uint * max(n, 1))(*[rnd.choice([rnd.randrange(nreal), rnd.randrange(10**6),
                                                    2**32 - 1]) for _ in range(n)])

    def reals(n):
        return (C.c_double * max(n, 1))(*[rnd.choice([rnd.uniform(-3, 3), math.nan, math.inf,
                                                      0.0, -1.0]) for _ in range(n)])

    def maybe_null(buf):
        return None if rnd.random() < 0.1 else buf

    seen = set()
    for i in range(3000):
        op = rnd.randrange(17)
        n = rnd.randrange(4)
        if op == 0: st = f.call("fmi2SetupExperiment", 0, 0.0, rnd.uniform(-1, 1), 0, 0.0)
        elif op == 1: st = f.call("fmi2EnterInitializationMode")
        elif op == 2: st = f.call("fmi2ExitInitializationMode")
        elif op == 3: st = f.call("fmi2GetReal", maybe_null(vrs(n)), n, maybe_null(reals(n)))
        elif op == 4: st = f.call("fmi2SetReal", maybe_null(vrs(n)), n, maybe_null(reals(n)))
        elif op == 5: st = f.call("fmi2DoStep", rnd.uniform(-1, 2), rnd.choice([0.01, -1.0, math.nan, 0.0]), 1)
        elif op == 6: st = f.call("fmi2EnterEventMode")
        elif op == 7:
            from fmpy.fmi2 import fmi2EventInfo
            info = fmi2EventInfo()
            st = f.call("fmi2NewDiscreteStates", maybe_null(C.byref(info)))
        elif op == 8: st = f.call("fmi2EnterContinuousTimeMode")
        elif op == 9: st = f.call("fmi2SetContinuousStates", maybe_null(reals(nx + n - 1 if n else nx)), nx + (n - 1 if n else 0))
        elif op == 10: st = f.call("fmi2GetDerivatives", maybe_null((C.c_double * (nx + 3))()), rnd.choice([nx, nx + 1, 0]))
        elif op == 11: st = f.call("fmi2GetEventIndicators", maybe_null((C.c_double * (nz + 3))()), rnd.choice([nz, nz + 1]))
        elif op == 12: st = f.call("fmi2Reset")
        elif op == 13: st = f.call("fmi2Terminate")
        elif op == 14: st = f.call("fmi2SetTime", rnd.choice([0.5, math.nan]))
        elif op == 15:
            k = rnd.randrange(1, 3)
            st = f.call("fmi2GetDirectionalDerivative", vrs(k), k, vrs(k), k, reals(k), (C.c_double * k)())
        else:
            s = C.c_void_p()
            st = f.call("fmi2GetFMUstate", C.byref(s))
            if st == 0:
                assert f.call("fmi2SetFMUstate", s) == 0
                assert f.call("fmi2FreeFMUstate", C.byref(s)) == 0
        assert st in (0, 3), (i, op, st)
        seen.add(st)
    f.free()
    assert seen == {0, 3}
    print("fuzz ok")
""")


@pytest.mark.parametrize("name", ["bouncing_ball", "dip_payload", "sampled_pi"])
@pytest.mark.parametrize("kind", [0, 1])
def test_random_call_sequences_never_crash(fmu, name, kind):
    path = fmu(name)
    res = subprocess.run([sys.executable, "-c", FUZZ, str(path), str(kind), "1234"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "fuzz ok" in res.stdout


ASAN = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                      text=True).stdout.strip()


@pytest.mark.parametrize("name", ["bouncing_ball", "dip_payload", "sampled_pi"])
def test_random_call_sequences_under_address_sanitizer(fmu, name, tmp_path):
    """The same fuzz with the binary rebuilt from the FMU's own sources under ASan/UBSan:
    out-of-bounds reads or writes that would not crash are reported and fail the test."""
    import zipfile
    from fmpy import read_model_description
    from cosim.fmi.build import SOURCE_FILES, fmi_headers_dir
    with zipfile.ZipFile(fmu(name)) as z:
        z.extractall(tmp_path)
    ident = read_model_description(str(tmp_path)).coSimulation.modelIdentifier
    so = tmp_path / "binaries" / "linux64" / f"{ident}.so"
    subprocess.run(["gcc", "-g", "-O1", "-fPIC", "-shared", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "-fno-omit-frame-pointer",
                    f"-I{fmi_headers_dir()}", "-I.", "-o", str(so), *SOURCE_FILES, "-lm"],
                   cwd=tmp_path / "sources", check=True)
    env = {"LD_PRELOAD": ASAN, "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1", "PATH": "/usr/bin:/bin"}
    for kind in (0, 1):
        res = subprocess.run([sys.executable, "-c", FUZZ, str(tmp_path), str(kind), "99"],
                             capture_output=True, text=True, timeout=300, env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "fuzz ok" in res.stdout
