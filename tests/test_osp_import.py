"""libcosim's OspSystemStructure.xml, run as a system (cosim/ssp/osp.py): simulators with
initial values and their own steps, VariableConnections between Modelica-style names
(written input first, as libcosim's quarter_truck does), a LinearTransformation function
(factor and offset), and a Sum function that is not carried (one warning line, its input
keeps its start value). Against libcosimpy running the same file."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cosim.master import load_plan
from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from tests.fmi_models.c_fmu import build_c_fmu

ROOT = Path(__file__).resolve().parents[1]

OSP = """<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure"
                    version="0.1">
  <BaseStepSize>0.01</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="a" source="names.fmu">
      <InitialValues>
        <InitialValue variable="Spring_Joint.k"><Real value="3"/></InitialValue>
        <InitialValue variable="p_Crane.f[1]"><Real value="1.5"/></InitialValue>
        <InitialValue variable="p_Crane.f[2]"><Real value="2"/></InitialValue>
        <InitialValue variable="p_Crane.f[3]"><Real value="1"/></InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="{b}" source="names.fmu" stepSize="0.02"/>
  </Simulators>
  <Functions>
    <LinearTransformation name="scale" factor="0.1" offset="123.4"/>
    <Sum name="total" inputCount="1"/>
  </Functions>
  <Connections>
    <VariableConnection>
      <Variable simulator="{b}" name="p_Crane.f[1]" causality="input"/>
      <Variable simulator="a" name="p_Crane.e[1]" causality="output"/>
    </VariableConnection>
    <SignalConnection>
      <Variable simulator="a" name="p_Crane.e[2]"/>
      <Signal function="scale" name="in"/>
    </SignalConnection>
    <SignalConnection>
      <Signal function="scale" name="out"/>
      <Variable simulator="{b}" name="p_Crane.f[2]"/>
    </SignalConnection>
    <SignalConnection>
      <Variable simulator="a" name="p_Crane.e[3]"/>
      <Signal function="total" name="in[0]"/>
    </SignalConnection>
    <SignalConnection>
      <Signal function="total" name="out"/>
      <Variable simulator="{b}" name="p_Crane.f[3]"/>
    </SignalConnection>
  </Connections>
</OspSystemStructure>
"""


def _case(tmp_path, b="b"):
    d = tmp_path / "crane_case"
    d.mkdir(exist_ok=True)
    shutil.copy(build_c_fmu("modelica_names"), d / "names.fmu")
    p = d / "OspSystemStructure.xml"
    p.write_text(OSP.format(b=b))
    return p


LIBCOSIM = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
ex = CosimExecution.from_osp_config_file(osp_path=sys.argv[1])
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
idx = {s.name.decode(): s.index for s in ex.slave_infos()}
refs = {(n, v.name.decode()): v.reference for n, i in idx.items() for v in ex.slave_variables(i)}
want = json.loads(sys.argv[2])
rows = []
for k in range(int(sys.argv[3])):
    ex.step()
    rows.append([obs.last_real_values(idx[s], [refs[(s, v)]])[0] for s, v in want])
print("ROWS", json.dumps(rows))
"""


def test_an_osp_system_runs_as_libcosim_runs_it(tmp_path, capsys):
    from cosim.cli import main
    p = _case(tmp_path)
    out = tmp_path / "out"
    assert main(["run", "-q", str(p), "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["warning: OspSystemStructure.xml: not carried: the Sum function 'total' "
                   "(its inputs b.p_Crane.f[3] keep their start values)"], err
    plan = load_plan(p)
    assert plan.scenario.name == "crane_case" and plan.scenario.step == 0.01
    assert plan.scenario.stop_time == 1.0            # no EndTime: the FMUs' stopTime
    assert plan.components["b"].step == 0.02
    res = run_scenario(p, progress=False, analyse=False)
    s = res.signals
    assert np.all(s["b.p_Crane.e[1]"] == 2 * 3 * 1.5)          # VariableConnection
    assert np.all(s["b.p_Crane.e[2]"] == 2 * (0.1 * 3 * 2 + 123.4))   # factor and offset
    assert np.all(s["b.p_Crane.e[3]"] == 0.0)                  # the Sum: not carried
    want = [["b", "p_Crane.e[1]"], ["b", "p_Crane.e[2]"], ["a", "p_Crane.e[3]"]]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", LIBCOSIM, str(p), json.dumps(want), "100"],
                       capture_output=True, text=True, timeout=120, env=env)
    rows = np.array(json.loads(next(x for x in r.stdout.splitlines()
                                    if x.startswith("ROWS "))[5:]))
    ours = np.column_stack([s[f"{c}.{v}"] for c, v in want])[1:]
    np.testing.assert_allclose(ours, rows, rtol=1e-12, atol=0)


def test_non_identifier_simulators_and_bad_sources_are_said_in_one_line(tmp_path):
    p = _case(tmp_path, b="Crane 2")
    plan = load_plan(p)
    assert "Crane_2" in plan.components
    assert any("simulator 'Crane 2' is 'Crane_2'" in n for n in plan.notes), plan.notes
    p.write_text(OSP.format(b="b").replace('source="names.fmu" stepSize',
                                           'source="proxyfmu://localhost?file=x.fmu" stepSize'))
    with pytest.raises(ScenarioError, match="is not a local FMU"):
        load_plan(p)
    p.write_text(OSP.format(b="b").replace("<BaseStepSize>0.01", "<BaseStepSize>fast"))
    with pytest.raises(ScenarioError, match="BaseStepSize 'fast' is not a finite number"):
        load_plan(p)


def test_a_scenario_names_an_osp_file_as_its_system(tmp_path):
    p = _case(tmp_path)
    sc = tmp_path / "crane_run.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: crane_run
        system: {p}
        stop_time: 0.3
        record: ["b.p_Crane.e[2]"]
        expect:
          - {{metric: final_value, signal: "b.p_Crane.e[2]", about: 248, tol: 1.0e-9,
             check: "2 (0.1 * 6 + 123.4)"}}
        """))
    res = run_scenario(sc, progress=False)
    assert res.time[-1] == pytest.approx(0.3) and all(v["holds"] for v in res.verdicts)


def test_without_any_end_time_run_asks_for_a_scenario(tmp_path):
    import zipfile
    p = _case(tmp_path)
    fmu = p.parent / "names.fmu"
    data = {}
    with zipfile.ZipFile(fmu) as z:
        for n in z.namelist():
            data[n] = z.read(n)
    data["modelDescription.xml"] = data["modelDescription.xml"].replace(b' stopTime="1"', b"")
    with zipfile.ZipFile(fmu, "w") as z:
        for n, d in data.items():
            z.writestr(n, d)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(p), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, timeout=120,
                       env=env)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1, r.stderr
    assert err[0] == (f"{p}:0: no EndTime and no FMU declares a DefaultExperiment stopTime: "
                      "write a scenario with `system: OspSystemStructure.xml` and stop_time "
                      "(libcosim asks for the end time too)")
