"""SSP archives as other tools write them: the archive's own step (OSP baseStepSize) capped
at the stop time, component names that are not identifiers, LinearTransformation factor and
offset applied exactly (with unit conversions of the connectors on top, and never dropped
between dimensionless FMU variables), duplicate components, damaged archives (bad CRC, an
encrypted entry, a number that is not one), and extraction of only what the SSD references.
The FMU is `affine` (y = a u + b v + c, every variable of unit 1), so every value is known."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.master import load_plan
from cosim.runner import run_scenario
from cosim.scenario.errors import ScenarioError
from tests.master_models import build

ROOT = Path(__file__).resolve().parents[1]

HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="foreign" version="1.0"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
 <ssd:System name="s"><ssd:Elements>
  <ssd:Component name="{a}" source="affine.fmu">
   <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real{ua}/></ssd:Connector>
   </ssd:Connectors>
   <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
    <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
     <ssv:Parameter name="c"><ssv:Real value="0.75"/></ssv:Parameter>
    </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
   </ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="{b}" source="affine.fmu">
   <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real{ub}/></ssd:Connector>
   </ssd:Connectors>
   <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
    <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
     <ssv:Parameter name="a"><ssv:Real value="1"/></ssv:Parameter>
    </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>
   </ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:Component>
 </ssd:Elements>
 <ssd:Connections>
  <ssd:Connection startElement="{a}" startConnector="y" endElement="{b}" endConnector="u">{lt}
  </ssd:Connection>
 </ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="{stop}">{ann}</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""

OSP_STEP = """<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
  <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{h}"/></osp:Algorithm>
 </ssc:Annotation></ssd:Annotations>"""


def archive(tmp_path, name="foreign.ssp", a="a", b="b", ua="", ub="", lt="", stop="0.5",
            ann="", extra=None, ssd=None):
    text = ssd or HEAD.format(a=a, b=b, ua=f' unit="{ua}"' if ua else "",
                              ub=f' unit="{ub}"' if ub else "", lt=lt, stop=stop, ann=ann)
    p = tmp_path / name
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", text)
        z.write(build("affine"), "affine.fmu")
        for n, data in (extra or {}).items():
            z.writestr(n, data)
    return p


def b_u(path):
    res = run_scenario(path, progress=False, analyse=False)
    b = next(k for k in res.signals if k.endswith(".u") and not k.startswith("a."))
    return res, res.signals[b]


@pytest.mark.parametrize("lt, ua, ub, want", [
    # the worst bug: a factor equal to m -> mm between unit-1 FMU variables was dropped
    ('<ssc:LinearTransformation factor="1000"/>', "m", "mm", 750.0),
    ('<ssc:LinearTransformation factor="1.3" offset="50"/>', "", "", 1.3 * 0.75 + 50),
    ("", "m", "mm", 750.0),                   # connector units alone imply the conversion
    ('<ssc:LinearTransformation factor="2" offset="-1"/>', "m", "m", 2 * 0.75 - 1),
    ("", "", "", 0.75),
])
def test_linear_transformation_and_connector_units_exactly(tmp_path, lt, ua, ub, want):
    res, u = b_u(archive(tmp_path, lt=lt, ua=ua, ub=ub))
    assert np.all(u == want), (u[:3], want)
    np.testing.assert_array_equal(res.signals["b.y"], u)          # b: y = 1 u + 0


def test_offset_is_the_same_in_both_engines(tmp_path):
    p = archive(tmp_path, lt='<ssc:LinearTransformation factor="1.3" offset="50"/>')
    py = run_scenario(p, progress=False, analyse=False, engine="python")
    c = run_scenario(p, progress=False, analyse=False, engine="c")
    assert c.stats["engine"] == "c", c.stats["engine_note"]
    for k in py.signals:
        assert np.array_equal(py.signals[k], c.signals[k]), k


def test_the_archives_step_capped_at_its_stop_time(tmp_path):
    """demo.ssp's case: stopTime 2e-4 under baseStepSize 1e-4 (the FMU's 1e-3 is too long)."""
    p = archive(tmp_path, stop="2e-4", ann=OSP_STEP.format(h="1e-4"))
    plan = load_plan(p)
    assert plan.scenario.step == 1e-4 and plan.scenario.stop_time == 2e-4
    res = run_scenario(p, progress=False, analyse=False)
    np.testing.assert_allclose(res.time, [0.0, 1e-4, 2e-4], rtol=1e-12)
    # no step of its own and a stop below the FMUs' stepSize (1e-3): one step to the stop
    assert load_plan(archive(tmp_path, name="short.ssp", stop="5e-4")).scenario.step == 5e-4


def test_component_names_that_are_not_identifiers_are_mapped_and_said(tmp_path, capsys):
    from cosim.cli import main
    p = archive(tmp_path, a="DP Controller", b="3-axis.crane")
    plan = load_plan(p)
    assert sorted(plan.components) == ["DP_Controller", "_3_axis_crane"]
    assert plan.notes == [
        "foreign.ssp: SSP component 'DP Controller' is 'DP_Controller' in the scenario "
        "(component names are identifiers)",
        "foreign.ssp: SSP component '3-axis.crane' is '_3_axis_crane' in the scenario "
        "(component names are identifiers)"]
    res = run_scenario(p, progress=False, analyse=False)
    assert np.all(res.signals["_3_axis_crane.u"] == 0.75)
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("note: foreign.ssp: SSP component") for e in err)


def _one_line(path, words):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "cosim", "check", str(path)], env=env,
                       capture_output=True, text=True, timeout=120)
    err = r.stderr.strip()
    assert r.returncode == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(str(path)) and words in err, err


def _flip_crc(p: Path, member: str):
    """One byte of `member`'s compressed data changed: its CRC-32 no longer matches."""
    data = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo(member)
    at = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.compress_size // 2
    data[at] ^= 0x55
    p.write_bytes(bytes(data))


def _encrypted(p: Path, member: str):
    """The general-purpose flag of `member` says encrypted (central directory and local)."""
    data = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo(member)
    data[info.header_offset + 6] |= 1
    i = data.find(b"PK\x01\x02")
    while i >= 0:
        n = int.from_bytes(data[i + 28:i + 30], "little")
        if data[i + 46:i + 46 + n].decode() == member:
            data[i + 8] |= 1
        i = data.find(b"PK\x01\x02", i + 4)
    p.write_bytes(bytes(data))


def test_damaged_archives_are_one_line(tmp_path):
    p = archive(tmp_path, name="crc.ssp")
    _flip_crc(p, "affine.fmu")
    _one_line(p, "damaged")
    p = archive(tmp_path, name="enc.ssp")
    _encrypted(p, "affine.fmu")
    _one_line(p, "'affine.fmu' is encrypted")
    # SSP 1.0's schema refuses a non-numeric stopTime itself (also one line); SSP 2.0 here
    v2 = dict(a="a", b="b", ua="", ub="", lt="", stop="0.5", ann="")
    _one_line(archive(tmp_path, name="stop.ssp", ssd=HEAD.format(**dict(v2, stop="soon"))
                      .replace('name="foreign" version="1.0"', 'name="foreign" version="2.0"')),
              "DefaultExperiment stopTime 'soon' is not a finite number")
    _one_line(archive(tmp_path, name="fac.ssp", ssd=HEAD.format(**dict(
        v2, lt='<ssc:LinearTransformation factor="1e999"/>')).replace(
            'name="foreign" version="1.0"', 'name="foreign" version="2.0"')),
              "LinearTransformation factor '1e999' is not a finite number")
    _one_line(archive(tmp_path, name="dup.ssp", a="a", b="a"),
              "component name 'a' appears twice in the System")


def test_only_what_the_ssd_references_is_extracted(tmp_path, monkeypatch):
    """An unreferenced 300 MB member of zeros (a bomb: 300 kB compressed) is left alone;
    referenced, it is refused in one line."""
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    bomb = {"docs/bomb.bin": b"\0" * (300 << 20)}
    p = archive(tmp_path, extra=bomb)
    res, u = b_u(p)
    assert np.all(u == 0.75)
    files = [f.relative_to(tmp_path / "cache") for f in (tmp_path / "cache").rglob("*")
             if f.is_file()]
    assert sorted(f.name for f in files) == [".complete", "affine.fmu"], files
    ssd = HEAD.format(a="a", b="b", ua="", ub="", lt="", stop="0.5", ann="").replace(
        'name="b" source="affine.fmu"', 'name="b" source="docs/bomb.bin"')
    with pytest.raises(ScenarioError, match=r"'docs/bomb.bin' inflates to 300 MB .*refused"):
        load_plan(archive(tmp_path, name="bomb.ssp", extra=bomb, ssd=ssd))


def test_a_scenarios_factor_and_offset_round_trip_through_our_export(tmp_path):
    from cosim.ssp import export_ssp
    f = build("affine")
    sc = tmp_path / "lt.yaml"
    sc.write_text(f"""
name: lt
stop_time: 0.1
step: 0.01
components:
  a: {{fmu: {f}, interface: co-simulation, parameters: {{c: 0.75}}}}
  b: {{fmu: {f}, interface: co-simulation, parameters: {{a: 1}}}}
connections:
  - {{connect: a.y -> b.u, factor: 1.3, offset: 50}}
record: [b.u]
""")
    ours = run_scenario(sc, progress=False, analyse=False)
    assert np.all(ours.signals["b.u"] == 1.3 * 0.75 + 50)
    path, _ = export_ssp(sc, tmp_path / "out")
    back = run_scenario(path, progress=False, analyse=False)
    assert np.all(back.signals["b.u"] == 1.3 * 0.75 + 50)     # (at the archive's step)


def test_the_ssp_cache_keeps_the_recently_used_archives_only(tmp_path, monkeypatch):
    """Beyond CACHE_ENTRIES unpacked archives (or CACHE_BYTES) the least recently used go,
    never the one just used nor one used within the grace period."""
    import os
    from cosim.ssp import importer
    cache = tmp_path / "ssp"
    monkeypatch.setattr(importer, "CACHE_ENTRIES", 3)
    now = 1.0e9
    for i in range(6):              # entry i last used i hours ago (0 is the newest)
        d = cache / f"e{i}"
        d.mkdir(parents=True)
        (d / "a.fmu").write_bytes(b"x" * 1000)
        (d / ".complete").write_text("")
        os.utime(d / ".complete", (now - 3600 * i, now - 3600 * i))
    (cache / ".unpack-half").mkdir()                   # another process unpacking: not an entry
    gone = importer.evict(cache, keep=cache / "e5", now=now)
    assert [d.name for d in gone] == ["e4", "e3"]      # oldest first; e5 is kept (just used)
    assert sorted(p.name for p in cache.iterdir()) == [".unpack-half", "e0", "e1", "e2", "e5"]
    monkeypatch.setattr(importer, "CACHE_BYTES", 1500)  # 1000 bytes each: one fits
    os.utime(cache / "e2" / ".complete", (now - 60, now - 60))    # used a minute ago
    gone = importer.evict(cache, now=now)
    assert [d.name for d in gone] == ["e5", "e1"]      # e2 is over the cap but within the
    assert sorted(p.name for p in cache.iterdir()) == [".unpack-half", "e0", "e2"]  # grace
