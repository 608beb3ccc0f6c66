"""Our FMUs as other tools see them: declared bounds are the enforced ones (so a scenario
check refuses what the binary would), and fmi2Instantiate's messages arrive formatted."""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

from fmpy import read_model_description

from tests.conftest import load_any_system
from tests.fmi_models.harness import CS, RawFMU

ROOT = Path(__file__).resolve().parents[1]


def test_every_bounded_parameter_declares_min_max_the_binary_enforces(fmu):
    for name in ("dip_payload", "trlm", "coaxial_arm"):
        system = load_any_system(name)
        md = read_model_description(str(fmu(name)))
        by_name = {v.name: v for v in md.modelVariables}
        f = RawFMU(fmu(name), CS)
        for q in system.parameters:
            v = by_name[q.name]
            if q.min is None:
                assert v.min is None, q.name
            else:
                lo = float(v.min)
                # inclusive in FMI 2.0: exactly the smallest value the binary accepts
                assert f.set({q.name: lo}) == 0, (name, q.name, f.last_error())
                below = math.nextafter(lo, -math.inf)
                assert f.set({q.name: below}) == 3, (name, q.name)
            if q.max is not None:
                assert float(v.max) == q.max
                assert f.set({q.name: math.nextafter(q.max, math.inf)}) == 3
        f.free()


def test_cosim_check_refuses_a_negative_mass_before_the_run(fmu, tmp_path):
    plant = fmu("dip_payload")
    p = tmp_path / "neg.yaml"
    p.write_text(textwrap.dedent(f"""
        name: neg
        stop_time: 1
        step: 0.01
        components:
          plant: {{fmu: {plant}, parameters: {{m3: -1}}}}
        """))
    out = subprocess.run([sys.executable, "-m", "cosim", "check", str(p)], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert f"{p}:6: plant.m3 = -1 kg is outside its declared range [0, inf] kg" in out.stderr


def test_instantiate_messages_are_formatted(fmu):
    bad = RawFMU(fmu("pendulum"), CS, guid="{not-the-guid}")
    msg = bad.last_error()
    assert bad.c is None and "GUID {not-the-guid} does not match" in msg and "%" not in msg
    wrong = RawFMU(fmu("pendulum"), 7)
    assert wrong.c is None and "unknown fmuType 7" in wrong.last_error()
