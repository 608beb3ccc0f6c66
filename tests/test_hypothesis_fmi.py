"""Property: random FMI call sequences (hypothesis) on each FMU, both interfaces, in a child
process so that a crash is a failure and not a dead session: every call returns
OK/Warning/Discard/Error, never Fatal, never crashes or hangs. The slow suite repeats it on
binaries rebuilt from each FMU's sources/ with AddressSanitizer (issue 13)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest
from fmpy import read_model_description

from cosim.fmi.build import SOURCE_FILES, fmi_headers_dir
from tests.fmi_models.harness import CS, ME, unpack
from tests.master_models import ROOT

from cosim.workspace import controller_names, plant_names  # noqa: E402

# every plant and controller of the project, and the exporter's test models
FMUS = plant_names() + controller_names() + ["bouncing_ball", "kicked_oscillator",
                                             "sampled_pi", "singular_pendulum"]


def _run(specs, kind, examples, env=None, timeout=300):
    args = [sys.executable, "-m", "tests.fmi_models.hypo_calls", str(kind), str(examples),
            *specs]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


@pytest.mark.parametrize("kind", [ME, CS], ids=["me", "cs"])
def test_random_call_sequences(fmu, kind):
    """Every FMU in one child process per interface (start-up once), 8 sequences each."""
    p = _run([str(fmu(n)) for n in FMUS], kind, examples=8, timeout=600)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert p.stdout.count(": ok") == len(FMUS), p.stdout


def _asan_build(fmu_path, out_dir):
    """The FMU's binary rebuilt from its own sources/ with AddressSanitizer."""
    folder = unpack(fmu_path)
    md = read_model_description(str(folder))
    so = out_dir / f"{md.coSimulation.modelIdentifier}_asan.so"
    subprocess.run(["gcc", "-O1", "-g", "-fsanitize=address", "-fno-omit-frame-pointer",
                    "-fPIC", "-shared", "-std=gnu99", f"-I{fmi_headers_dir()}", "-I.", "-o",
                    str(so), *SOURCE_FILES, "-lm"], cwd=folder / "sources", check=True)
    return so


@pytest.mark.slow
@pytest.mark.parametrize("kind", [ME, CS], ids=["me", "cs"])
@pytest.mark.parametrize("name", FMUS)
def test_random_call_sequences_under_asan(fmu, name, kind, tmp_path):
    if shutil.which("gcc") is None:
        pytest.fail("gcc is needed for the ASan build")
    so = _asan_build(fmu(name), tmp_path)
    libasan = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                             text=True).stdout.strip()
    p = _run([f"{fmu(name)}={so}"], kind, examples=200, timeout=1800,
             env={"LD_PRELOAD": libasan, "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1"})
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-4000:]
    assert "AddressSanitizer" not in p.stderr
