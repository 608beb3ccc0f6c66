"""An FMU without a binary for this platform is refused when the plan is made (`cosim check`
and `cosim run`, exit 2, one line naming the platforms it has), not at t = 0."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.fmi_models.c_fmu import build_c_fmu

ROOT = Path(__file__).resolve().parents[1]


def _foreign(tmp_path, plats):
    src = build_c_fmu("modelica_names")
    dst = tmp_path / "windows_only.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            if n.startswith("binaries/"):
                for p in plats:
                    out.writestr(f"binaries/{p}/modelica_names.dll", b"MZ not for linux")
            else:
                out.writestr(n, z.read(n))
    return dst


@pytest.mark.parametrize("verb", ["check", "run"])
@pytest.mark.parametrize("plats, words", [(["win64", "win32"], "it has binaries for win32, win64"),
                                          ([], "it has no binaries")])
def test_no_binary_for_this_platform_is_one_line_at_load(tmp_path, verb, plats, words):
    fmu = _foreign(tmp_path, plats)
    p = tmp_path / "foreign.yaml"
    p.write_text(f"name: foreign\nstop_time: 1\nstep: 0.1\ncomponents:\n"
                 f"  ctrl: {{fmu: {fmu}, interface: co-simulation}}\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "cosim", verb, str(p), "--out",
                        str(tmp_path / "out")] if verb == "run" else
                       [sys.executable, "-m", "cosim", verb, str(p)],
                       env=env, capture_output=True, text=True, timeout=120)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert err[0].startswith(f"{p}:5: component 'ctrl'") and \
        "no binary for this platform (binaries/linux64/modelica_names.so is missing)" in err[0]
    assert words in err[0], err[0]
    assert not (tmp_path / "out" / "foreign").exists()
