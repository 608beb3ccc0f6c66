"""SSP import (cosim.ssp.importer): archives made by other tools run as scenarios.

Round trip (our export, imported: the same run as the scenario it came from), an SSP 2.0
archive written here by hand with a parameter file written by pyssp-standard (another
library's SSV), a scenario naming an archive as its `system:` and adding a signal and a
claim, and the refusals, each one line with the file and line."""
from __future__ import annotations

import textwrap
import zipfile

import numpy as np
import pytest

from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from cosim.ssp import export_ssp
from tests.master_models import build

SSD2 = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="2.0" name="chain">
  <ssd:System name="chain">
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/affine.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="1"/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="1"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/a.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" type="application/x-fmu-sharedlibrary" source="resources/affine.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="2.0" name="b">
                <ssv:Parameters>
                  <ssv:Parameter name="a"><ssv:Real value="0.8"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
    </ssd:Connections>
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="2.0" name="system">
            <ssv:Parameters>
              <ssv:Parameter name="b.c"><ssv:Real value="-0.25"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.5"/>
</ssd:SystemStructureDescription>
"""


def _archive(tmp_path, ssd_text, name="chain.ssp"):
    from pyssp_standard.ssv import SSV
    ssv = tmp_path / "a.ssv"
    with SSV(ssv, mode="w") as s:           # another library's parameter file
        s.add_parameter("a", "Real", value=0.0, unit="1")   # (it needs a unit)
        s.add_parameter("c", "Real", value=1.5, unit="1")
    p = tmp_path / name
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("SystemStructure.ssd", ssd_text)
        z.write(build("affine"), "resources/affine.fmu")
        z.write(ssv, "resources/a.ssv")
    return p


def test_an_ssp_2_archive_with_ssv_files_runs(tmp_path):
    """a.y = 1.5 (from a.ssv), b.y = 0.8 a.y - 0.25 = 0.95 (inline and system bindings)."""
    res = run_scenario(_archive(tmp_path, SSD2), progress=False, analyse=False)
    assert res.time[-1] == pytest.approx(0.5)
    np.testing.assert_allclose(res.signals["a.y"], 1.5)
    np.testing.assert_allclose(res.signals["b.y"], 0.8 * 1.5 - 0.25)


def test_round_trip_of_our_export_is_the_same_run(tmp_path, fmu):
    plant, ctrl = fmu("dip_payload"), fmu("dip_payload_lqr")
    sc = tmp_path / "dip_rt.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: dip_rt
        stop_time: 2
        step: 1.0e-3
        components:
          plant: {{fmu: {plant}, interface: co-simulation,
                   start: {{y: 0.1, theta: 0.1, phi: -0.1}}}}
          ctrl: {{fmu: {ctrl}, interface: co-simulation}}
        signals:
          cart_ref: {{constant: 0.0, unit: m}}
        connections:
          - plant.x -> ctrl.x
          - cart_ref -> ctrl.r[1]
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u]
        """))
    ours = run_scenario(sc, progress=False, analyse=False)
    path, _ = export_ssp(sc, tmp_path / "out")
    back = run_scenario(path, progress=False, analyse=False)
    assert back.stats["solver"]["step"] == 1e-3
    for k in ("plant.x[1]", "plant.x[2]", "plant.x[3]", "ctrl.u[1]"):
        np.testing.assert_array_equal(back.signals[k], ours.signals[k], err_msg=k)
    assert abs(ours.signals["plant.x[2]"][0] - 0.1) < 1e-12


def test_a_scenario_runs_an_archive_as_its_system_and_adds_to_it(tmp_path):
    """system: chain.ssp, plus a signal into a.u (a ramp), a step override and a claim."""
    arch = _archive(tmp_path, SSD2.replace('value="0.0"', 'value="0.0"'))
    sc = tmp_path / "chain_ramp.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: chain_ramp
        system: {arch.name}
        stop_time: 1
        step: 1.0e-2
        components:
          a: {{start: {{a: 2.0}}}}
        signals:
          r: {{ramp: {{start: 0, stop: 1, from: 0, to: 1}}}}
        connections: [r -> a.u]
        record: [a.y, b.y, r]
        expect:
          - {{metric: final_value, signal: b.y, about: 2.55, tol: 1.0e-9, check: "0.8 (2 r + 1.5) - 0.25"}}
        """))
    res = run_scenario(sc, progress=False)
    r = res.signals["r"]
    np.testing.assert_allclose(res.signals["a.y"], 2.0 * r + 1.5, atol=1e-12)
    np.testing.assert_allclose(res.signals["b.y"], 0.8 * (2.0 * r + 1.5) - 0.25, atol=1e-12)
    assert all(v["holds"] for v in res.verdicts)


@pytest.mark.parametrize("edit, words", [
    (('<ssd:Component name="b"', '<ssd:System name="inner"/><ssd:Component name="b"'),
     "nested System 'inner' is not supported"),
    (('endElement="b"', 'endElement="c"'), "connection names no component 'c'"),
    (('startConnector="y" endElement', 'startConnector="y" endElement'),
     None),
    (('<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>',
      '<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u">'
      '<ssc:LinearTransformation factor="two"/></ssd:Connection>'),
     "LinearTransformation factor 'two' is not a finite number"),
    (('source="resources/affine.fmu">\n        <ssd:Connectors>', 'source="resources/none.fmu">\n        <ssd:Connectors>'),
     "source 'resources/none.fmu' is not a file in the archive"),
    (('version="2.0" name="chain"', 'version="3.1" name="chain"'), "SSP version '3.1'"),
    (("<ssd:System ", "<ssd:System><"), "malformed XML"),
])
def test_bad_archives_are_refused_in_one_line(tmp_path, edit, words):
    old, new = edit
    assert old in SSD2
    path = _archive(tmp_path, SSD2.replace(old, new, 1))
    if words is None:
        run_scenario(path, progress=False, analyse=False)
        return
    with pytest.raises(ScenarioError) as e:
        run_scenario(path, progress=False, analyse=False)
    msg = str(e.value)
    assert words in msg and "\n" not in msg, msg
    assert msg.startswith(f"{path}:SystemStructure.ssd:"), msg


def test_not_an_archive(tmp_path):
    p = tmp_path / "x.ssp"
    p.write_text("hello")
    with pytest.raises(ScenarioError, match="not an SSP archive"):
        run_scenario(p, progress=False, analyse=False)
