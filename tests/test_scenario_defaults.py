"""A scenario without stop_time runs to its FMUs' DefaultExperiment stopTime (as fmpy runs
one FMU); FMUs that disagree, or give none, are one line asking for stop_time."""
from __future__ import annotations

import zipfile

import pytest

from cosim.master import load_plan, run_plan
from cosim.scenario.errors import ScenarioError
from tests.fmi_models.c_fmu import build_c_fmu


def _with_stop(tmp_path, stop):
    """modelica_names (DefaultExperiment stopTime 1) with another stopTime."""
    src = build_c_fmu("modelica_names")
    dst = tmp_path / f"names_stop_{stop}.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            data = z.read(n)
            if n == "modelDescription.xml":
                data = data.replace(b'stopTime="1"', f'stopTime="{stop}"'.encode())
            out.writestr(n, data)
    return dst


def _write(tmp_path, comps):
    p = tmp_path / "dflt.yaml"
    p.write_text("name: dflt\nstep: 0.05\ncomponents:\n" + "".join(
        f"  {n}: {{fmu: {f}, interface: co-simulation}}\n" for n, f in comps.items()))
    return p


def test_the_fmus_stop_time_is_the_default(tmp_path):
    f = _with_stop(tmp_path, "0.35")
    plan = load_plan(_write(tmp_path, {"a": f, "b": f}))
    assert plan.scenario.stop_time == 0.35
    res = run_plan(plan, progress=False)
    assert res.time[-1] == pytest.approx(0.35, abs=1e-15) and len(res.time) == 8


@pytest.mark.parametrize("stops, words", [
    (("0.35", "2"), "the FMUs' DefaultExperiment stopTimes differ (a 0.35 s, b 2 s)"),
])
def test_disagreeing_fmus_ask_for_stop_time(tmp_path, stops, words):
    p = _write(tmp_path, {"a": _with_stop(tmp_path, stops[0]), "b": _with_stop(tmp_path, stops[1])})
    with pytest.raises(ScenarioError) as e:
        load_plan(p)
    assert str(e.value) == f"{p}:3: give stop_time: {words} (stop_time: end of the run, s)"


def test_no_declared_stop_time_asks_for_it(tmp_path):
    src = build_c_fmu("modelica_names")
    dst = tmp_path / "nostop.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            data = z.read(n)
            if n == "modelDescription.xml":
                data = data.replace(b' stopTime="1"', b"")
            out.writestr(n, data)
    with pytest.raises(ScenarioError, match="give stop_time: no FMU declares a "
                                            "DefaultExperiment stopTime"):
        load_plan(_write(tmp_path, {"a": dst}))
