"""A scenario without stop_time runs to its FMUs' DefaultExperiment stopTime (as fmpy runs
one FMU); FMUs that disagree, or give none, are one line asking for stop_time."""
from __future__ import annotations

import zipfile

import numpy as np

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


SINE_LAG = """
name: late
start_time: {t0}
stop_time: {t1}
step: 0.01
components:
  plant: {{fmu: {lag}, interface: model-exchange}}
solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
signals:
  u: {{sine: {{amplitude: 1, frequency: 0.5}}}}
connections: [u -> plant.u]
events:
  - {{at: {t_ev}, set: {{plant.k: 3.0}}}}
record: [plant.x]
"""


@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_run_from_start_time_against_scipy(tmp_path, engine):
    """start_time 10: the recorded time starts there, the FMU and the signals see absolute
    time (a sine of 10.x s), events at absolute times; against scipy's integration of the
    same lag (y' = (k u - y) / tau, y(10) = y_start) from 10 s."""
    from scipy.integrate import solve_ivp
    from fmpy import read_model_description
    from tests.master_models import build
    lag = build("lag")
    p = tmp_path / "late.yaml"
    p.write_text(SINE_LAG.format(t0=10, t1=12, t_ev=11, lag=lag))
    plan = load_plan(p)
    res = run_plan(plan, progress=False, engine=engine)
    assert res.time[0] == 10.0 and res.time[-1] == pytest.approx(12.0, abs=1e-12)
    assert len(res.time) == 201
    md = {v.name: v for v in read_model_description(str(lag)).modelVariables}
    tau, k0, y0 = (float(md[n].start) for n in ("tau", "k", "y_start"))

    def f(t, x, k):
        return [(k * np.sin(np.pi * t) - x[0]) / tau]
    a = solve_ivp(f, (10, 11), [y0], args=(k0,), rtol=1e-12, atol=1e-14, dense_output=True)
    b = solve_ivp(f, (11, 12), a.y[:, -1], args=(3.0,), rtol=1e-12, atol=1e-14,
                  dense_output=True)
    t = res.time
    want = np.where(t <= 11, a.sol(np.minimum(t, 11))[0], b.sol(np.maximum(t, 11))[0])
    np.testing.assert_allclose(res.signals["plant.x[1]"], want, atol=1e-7)


def test_start_time_errors_are_one_line(tmp_path):
    from tests.master_models import build
    p = tmp_path / "late.yaml"
    p.write_text(SINE_LAG.format(t0=10, t1=12, t_ev=9, lag=build("lag")))
    with pytest.raises(ScenarioError, match="event at 9 s is before start_time"):
        load_plan(p)
    p.write_text(SINE_LAG.format(t0=12, t1=12, t_ev=12, lag=build("lag")))
    with pytest.raises(ScenarioError, match=r"start_time \(12 s\) must be below stop_time"):
        load_plan(p)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_co_simulation_from_start_time(tmp_path, engine):
    """A CS FMU stepped from 10 s: r_0 integrates a step of 4 m/s at 10.5 s exactly."""
    p = tmp_path / "late_cs.yaml"
    p.write_text(f"""
name: late_cs
start_time: 10
stop_time: 11
step: 0.01
components:
  m: {{fmu: {build_c_fmu('modelica_names')}, interface: co-simulation}}
signals:
  u: {{step: {{at: 10.5, before: 0, after: 4}}}}
connections: ["u -> m.'my input'"]
events:
  - {{at: 10.25, set: {{m.Spring_Joint.k: 3}}}}
record: ["m.body.frame_a.r_0[1]", m.HydraulicCylinder1.AChamber.p.e]
""")
    res = run_plan(load_plan(p), progress=False, engine=engine)
    t = res.time
    assert t[0] == 10.0 and len(t) == 101
    np.testing.assert_allclose(res.signals["m.body.frame_a.r_0[1]"],
                               4.0 * np.clip(t - 10.5, 0, None), atol=1e-9)
    k = res.signals["m.HydraulicCylinder1.AChamber.p.e"]
    assert np.all(k[t < 10.24] == 2.0) and np.all(k[t > 10.26] == 3.0)


def test_the_fmus_start_time_is_the_default_and_a_session_starts_there(tmp_path):
    """DefaultExperiment startTime 5, stopTime 6 and no times in the scenario: the run is
    5..6 s; a Session pauses first at 5 s."""
    from cosim.master import Session
    src = build_c_fmu("modelica_names")
    dst = tmp_path / "late.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            data = z.read(n)
            if n == "modelDescription.xml":
                data = data.replace(b'startTime="0" stopTime="1"', b'startTime="5" stopTime="6"')
            out.writestr(n, data)
    plan = load_plan(_write(tmp_path, {"a": dst}))
    assert (plan.scenario.start_time, plan.scenario.stop_time) == (5.0, 6.0)
    res = run_plan(plan, progress=False)
    assert res.time[0] == 5.0 and res.time[-1] == pytest.approx(6.0) and len(res.time) == 21
    with Session(plan) as s:
        assert s.start() == 5.0
        s.set("a.'my input'", 1.0)
        assert s.advance(0.5) == pytest.approx(5.5)
        assert s.get("a.body.frame_a.r_0[1]") == pytest.approx(0.5, abs=1e-12)
