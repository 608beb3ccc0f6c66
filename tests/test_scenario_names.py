"""Variable names as FMI allows and Modelica/20-sim exports write them (dots, array elements,
der(...), quoted names with spaces) work wherever a scenario, a sweep, the Session API or
a gym environment names a variable; the component is split off at the first dot
(cosim/scenario/varnames.py). The names are those of libcosim's demo case FMUs
(CraneController, KnuckleBoomCrane: `p_Crane.e[1]`, `Spring_Joint.k`,
`HydraulicCylinder1.AChamber.p.e`) and of the Modelica Standard Library's MultiBody frames
(`body.frame_a.r_0[1]`, `der(...)`), carried by the hand-written test FMU
tests/fmi_models/c/modelica_names.c, whose values are known in closed form."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from cosim.scenario.varnames import NameSyntaxError, split_connection, split_name
from tests.fmi_models.c_fmu import build_c_fmu

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def names_fmu():
    return build_c_fmu("modelica_names")


@pytest.mark.parametrize("text, comp, var", [
    ("CraneController.p_Crane.e[1]", "CraneController", "p_Crane.e[1]"),
    ("crane.HydraulicCylinder1.AChamber.p.e", "crane", "HydraulicCylinder1.AChamber.p.e"),
    ("m.der(body.frame_a.r_0[1])", "m", "der(body.frame_a.r_0[1])"),
    ("m.der(x,2)", "m", "der(x,2)"),
    ("m.R[1,2]", "m", "R[1,2]"),
    ("m.'my var'", "m", "'my var'"),
    ("m.'a.b -> c'", "m", "'a.b -> c'"),
    ("cart_ref", "cart_ref", None),
])
def test_the_first_dot_splits_component_from_variable(text, comp, var):
    assert split_name(text) == (comp, var)


def test_an_arrow_inside_a_quoted_name_is_not_a_connection_arrow():
    assert split_connection("a.'x -> y' -> b.p_Crane.f[1]") == ("a.'x -> y'", "b.p_Crane.f[1]")
    with pytest.raises(NameSyntaxError, match="one arrow"):
        split_connection("a.x -> b.y -> c.z")


SCENARIO = """
name: names
stop_time: 1
step: 0.01
components:
  a: {{fmu: {fmu}, interface: co-simulation}}
  b: {{fmu: {fmu}, interface: co-simulation, parameters: {{Spring_Joint.k: 5}}}}
signals:
  f: {{constant: [1, 2, 3]}}
  u: {{step: {{at: 0.5, before: 0, after: 4}}, unit: m/s}}
connections:
  - f -> a.p_Crane.f
  - a.p_Crane.e -> b.p_Crane.f
  - u -> a.'my input'
  - a.der(body.frame_a.r_0[1]) -> b.'my input'
events:
  - {{at: 0.3, set: {{a.Spring_Joint.k: 3}}}}
record:
  - b.p_Crane.e
  - a.body.frame_a.r_0[1]
  - b.body.frame_a.r_0[1]
  - a.HydraulicCylinder1.AChamber.p.e
  - a.'my input'
"""


def _write(tmp_path, text, name="names"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(textwrap.dedent(text))
    return p


@pytest.mark.parametrize("engine", ["c", "python"])
def test_two_fmus_wired_by_modelica_names_give_the_closed_form(tmp_path, names_fmu, engine):
    res = run_scenario(_write(tmp_path, SCENARIO.format(fmu=names_fmu)), progress=False,
                       analyse=False, engine=engine)
    s, t = res.signals, res.time
    assert {"b.p_Crane.e[1]", "b.p_Crane.e[3]", "a.body.frame_a.r_0[1]",
            "a.HydraulicCylinder1.AChamber.p.e", "a.'my input'"} <= set(s)
    # the vector prefix p_Crane.e wires e[i] -> f[i]; b.e[i] = k_b k_a f_i, k_a 2 -> 3 at 0.3 s
    before, after = t < 0.29, t > 0.31
    for i, f in enumerate((1.0, 2.0, 3.0), start=1):
        np.testing.assert_allclose(s[f"b.p_Crane.e[{i}]"][before], 5 * 2 * f, rtol=1e-15)
        np.testing.assert_allclose(s[f"b.p_Crane.e[{i}]"][after], 5 * 3 * f, rtol=1e-15)
    np.testing.assert_allclose(s["a.HydraulicCylinder1.AChamber.p.e"][after], 3.0)
    # r_0 integrates the held input exactly: 4 m/s from 0.5 s; b's through der(...)
    want = 4.0 * np.clip(t - 0.5, 0, None)
    np.testing.assert_allclose(s["a.body.frame_a.r_0[1]"], want, atol=1e-12)
    np.testing.assert_allclose(s["b.body.frame_a.r_0[1]"], want, atol=1e-12)


@pytest.mark.parametrize("line, message", [
    ("  - a.p_Crane.e -> b.p_Crane.g", "has no variable or vector 'p_Crane.g' (did you mean "
                                       "'p_Crane.f'?)"),
    ("  - a.p_Crane.e -> 2b.p_Crane.f", "the part before the first dot ('2b') must be"),
    ("  - a.p_Crane.e -> b.", "the variable name after the dot is empty"),
    ("  - a.x -> b.y -> b.z", "with one arrow"),
])
def test_a_wrong_name_is_one_line_naming_the_line(tmp_path, names_fmu, line, message):
    text = SCENARIO.format(fmu=names_fmu).replace("  - a.p_Crane.e -> b.p_Crane.f", line)
    p = _write(tmp_path, text)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "cosim", "check", str(p)], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"{p}:13:") and message in err, err


ONE = """
name: one
stop_time: 1
step: 0.1
components:
  crane: {{fmu: {fmu}, interface: co-simulation}}
gym:
  step: 0.1
  observations:
    - crane.body.frame_a.r_0[1]
    - crane.p_Crane.e
  actions: [{{name: "crane.'my input'", low: -10, high: 10}}]
  reward: {{quadratic: {{"crane.body.frame_a.r_0[1]": 1.0}}}}
"""


def test_session_gets_and_sets_modelica_names(tmp_path, names_fmu):
    from cosim.master import Session, load_plan
    plan = load_plan(_write(tmp_path, ONE.format(fmu=names_fmu), "one"))
    with Session(plan) as s:
        s.start(overrides={"crane.Spring_Joint.k": 4.0})
        s.set("crane.'my input'", 2.5)
        s.set("crane.p_Crane.f[2]", 1.5)
        s.advance(0.4)
        assert s.get("crane.body.frame_a.r_0[1]") == pytest.approx(1.0, abs=1e-12)
        assert s.get("crane.der(body.frame_a.r_0[1])") == 2.5
        assert s.get("crane.p_Crane.e[2]") == 6.0
        with pytest.raises(ValueError, match="no such variable"):
            s.get("crane.p_Crane.e[4]")


def test_gym_observes_and_acts_on_modelica_names(tmp_path, names_fmu):
    from cosim.gym import ScenarioEnv
    env = ScenarioEnv(_write(tmp_path, ONE.format(fmu=names_fmu), "one"), engine="python")
    assert env.obs_names == ["crane.body.frame_a.r_0[1]", "crane.p_Crane.e[1]",
                             "crane.p_Crane.e[2]", "crane.p_Crane.e[3]"]
    assert env.act_names == ["crane.'my input'"]
    env.reset()
    for _ in range(3):
        obs, reward, *_ = env.step(np.array([2.0]))
    assert obs[0] == pytest.approx(0.6, abs=1e-12)          # 3 steps of 0.1 s at 2 m/s
    env.close()


def test_sweep_varies_a_dotted_parameter(tmp_path, names_fmu, monkeypatch):
    from cosim.batch import spec, sweep
    p = _write(tmp_path, SCENARIO.format(fmu=names_fmu))
    monkeypatch.chdir(tmp_path)
    sw = spec.from_args(str(p), ["b.Spring_Joint.k=1,2"])
    out = sweep.run(sw, tmp_path / "res", serial=True, progress=False, log=lambda m: None)
    finals = [r["b.p_Crane.e[3] final"] for r in out.rows]
    assert [r["b.Spring_Joint.k"] for r in out.rows] == [1.0, 2.0]
    assert finals == [pytest.approx(9.0), pytest.approx(18.0)]    # k_b * 3 * 3


def test_ssp_with_modelica_connector_names_runs(tmp_path, names_fmu):
    """An SSD as libcosim's demo.ssp writes it: connectors p_Crane.e[1] ... (SSP 1.0)."""
    conns = "".join(
        f'<ssd:Connection startElement="a" startConnector="p_Crane.e[{i}]" endElement="b" '
        f'endConnector="p_Crane.f[{i}]"/>' for i in (1, 2, 3))
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="names" version="1.0"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
 <ssd:System name="s"><ssd:Elements>
  <ssd:Component name="a" source="m.fmu"><ssd:ParameterBindings><ssd:ParameterBinding>
   <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
    <ssv:Parameter name="p_Crane.f[2]"><ssv:Real value="1.5"/></ssv:Parameter>
   </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
  </ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>
  <ssd:Component name="b" source="m.fmu"/>
 </ssd:Elements><ssd:Connections>{conns}</ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>"""
    arc = tmp_path / "names.ssp"
    with zipfile.ZipFile(arc, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(names_fmu, "m.fmu")
    p = _write(tmp_path, f"""
        name: sys
        system: {arc}
        step: 0.1
        record: [b.p_Crane.e]
        """, "sys")
    res = run_scenario(p, progress=False, analyse=False)
    np.testing.assert_allclose(res.signals["b.p_Crane.e[2]"], 2 * 2 * 1.5)
    np.testing.assert_allclose(res.signals["b.p_Crane.e[1]"], 0.0)
