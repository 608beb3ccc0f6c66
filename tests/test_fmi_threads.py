"""Our FMU binaries instantiated from 8 threads at once (what a multi-threaded master, such as
fmucontainer's container, does): tests/fmi_models/fmu_threads.c starts 8 threads at a
barrier, each instantiates, initialises, steps and reads every Real; 6 rounds. Each of the
48 runs must give, to the bit, what one thread alone gives: an instance shares no mutable
state with another (a static buffer, strtok, setlocale, a shared casadi work array would
show here). helgrind (valgrind's race detector) and drd must find no race either.

Why: fmucontainer's container segfaulted in fmi2Instantiate in 2 of 7 CI runs. This test,
the binaries' sections (.data and .bss hold only the C runtime's 8 bytes each) and helgrind
on the container itself (by hand, issue 28) found no shared state in our instantiate."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from fmpy import read_model_description

from cosim.fmi.build import fmi_headers_dir
from tests.fmi_models.harness import unpack

SOURCE = Path(__file__).parent / "fmi_models" / "fmu_threads.c"
THREADS, ROUNDS, STEPS = 8, 6, 200


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    exe = tmp_path_factory.mktemp("threads") / "fmu_threads"
    subprocess.run(["gcc", "-g", "-O1", f"-I{fmi_headers_dir()}", "-o", str(exe), str(SOURCE),
                    "-ldl", "-lpthread"], check=True)
    return exe


def _args(fmu_path: Path, threads: int, rounds: int, steps: int = STEPS):
    """The driver's command line: every Real read, every Real input set to 0.5 (so that
    the plant moves), the FMU's own step size."""
    folder = unpack(fmu_path)
    md = read_model_description(str(folder))
    reals = [v for v in md.modelVariables if v.type == "Real"]
    so = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    sets = [f"{v.valueReference}=0.5" for v in reals if v.causality == "input"][:16]
    return [str(so), md.guid, "-", str(max(v.valueReference for v in reals) + 1),
            str(md.defaultExperiment.stepSize), str(steps), str(threads), str(rounds), *sets]


def _values(out: str) -> list[tuple[str, ...]]:
    return [tuple(line.split()[2:]) for line in out.splitlines()]


@pytest.mark.parametrize("name", ["dip_payload", "coaxial_arm", "bouncing_ball", "sampled_pi"])
def test_eight_threads_at_once_give_the_one_thread_results(fmu, driver, name):
    one = subprocess.run([str(driver), *_args(fmu(name), 1, 1)], capture_output=True,
                         text=True, timeout=60)
    assert one.returncode == 0, one.stderr
    [alone] = _values(one.stdout)
    assert len({float(x) for x in alone}) > 2          # the run moved: values differ
    many = subprocess.run([str(driver), *_args(fmu(name), THREADS, ROUNDS)],
                          capture_output=True, text=True, timeout=120)
    assert many.returncode == 0, many.stderr
    got = _values(many.stdout)
    assert len(got) == THREADS * ROUNDS
    assert all(v == alone for v in got)                 # to the last bit (%.17g)


@pytest.mark.parametrize("tool", ["helgrind", "drd"])
def test_race_detectors_find_no_race_in_instantiate(fmu, driver, tool):
    res = subprocess.run(["valgrind", f"--tool={tool}", "--error-exitcode=42", str(driver),
                          *_args(fmu("dip_payload"), THREADS, 1, steps=20)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in res.stderr
