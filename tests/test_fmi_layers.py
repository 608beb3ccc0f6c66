"""The exporter's layers (cosim/fmi/README.md, Layers): one variable list written by the
FMI 2.0 and 3.0 writers, one version-free C core under the fmi2 and fmi3 API layers.

Checked from outside: fmpy reads both model descriptions and finds the same variables;
messages raised deep inside the core (the integrator's work budget, the sample cap, a
refused tolerance) name the function the importer called, in each version; the core
compiles with no FMI header in reach."""
from __future__ import annotations

import itertools
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from tests.fmi_models.harness import CS, ERROR, RawFMU


def _elements3(path):
    """Each scalar of a 3.0 description: 2.0 name -> (variable, its attributes)."""
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    out = {}
    for v in root.find("ModelVariables"):
        if v.get("causality") == "independent":
            continue
        dims = [int(d.get("start")) for d in v.findall("Dimension")]
        names = v.find("Annotations/Annotation/Elements")
        n = 1
        for d in dims:
            n *= d
        if names is not None:
            elems = names.get("names").split()
        elif dims:
            elems = [f"{v.get('name')}[{','.join(map(str, ix))}]" for ix in
                     itertools.product(*[range(1, d + 1) for d in dims])]
        else:
            elems = [v.get("name")]
        starts = (v.get("start") or "").split() or [None] * n
        assert len(elems) == n == len(starts), v.get("name")
        for e, s in zip(elems, starts):
            out[e] = (v.get("causality"), v.get("variability"), v.get("unit"),
                      None if s is None else float(s), v.get("min"), v.get("max"))
    return out


@pytest.mark.parametrize("name", ["trlm", "trlm_pid", "dip_payload_lqr", "coaxial_arm_lqi",
                                  "bouncing_ball", "kicked_oscillator"])
def test_the_2_0_and_3_0_descriptions_are_one_variable_list(fmu, fmu3, name):
    """Every 2.0 scalar is one element of the 3.0 description with the same causality,
    variability, unit, start and bounds (fmpy reads the 2.0 one; the 3.0 arrays are
    flattened by their element names), and nothing else is there."""
    md2 = read_model_description(str(fmu(name)))
    two = {v.name: (v.causality, v.variability, v.unit if v.type == "Real" else None,
                    None if v.start is None else float(v.start), v.min, v.max)
           for v in md2.modelVariables}
    three = _elements3(fmu3(name))
    assert set(two) == set(three)
    for n, attrs in two.items():
        c, var, unit, start, lo, hi = three[n]
        want = attrs[:4] + (None if attrs[4] is None else float(attrs[4]),
                            None if attrs[5] is None else float(attrs[5]))
        # 3.0 has no initial for parameters and writes units on Float64 only, as 2.0 on Real
        assert (c, var, unit, start, None if lo is None else float(lo),
                None if hi is None else float(hi)) == want, n
    assert md2.numberOfEventIndicators == sum(n.endswith("_indicator") for n in three)


def _fmu3_messages(path, **instantiate):
    md = read_model_description(str(path))
    messages = []
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    f.instantiate(logMessage=lambda env, st, cat, msg: messages.append((st, msg.decode())),
                  **instantiate)
    return md, f, messages


def test_the_step_budget_message_names_each_version_s_do_step(fmu, fmu3):
    """The integrator's budget message comes from deep inside the core; it names fmi2DoStep
    in the 2.0 FMU and fmi3DoStep in the 3.0 one (twice: the call and the budget)."""
    from fmpy.fmi1 import FMICallException
    f = RawFMU(fmu("dip_payload"), CS)
    f.init(values={"theta": 0.3})
    assert f.do_step(0.0, 1e297) == ERROR
    assert f.last_error().startswith("fmi2DoStep: 100000 internal integrator steps (the "
                                     "declared budget per fmi2DoStep) reached"), f.last_error()
    f.free()
    md, g, messages = _fmu3_messages(fmu3("dip_payload"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    g.enterInitializationMode()
    g.setFloat64([vr["theta"]], [0.3])
    g.exitInitializationMode()
    with pytest.raises(FMICallException):
        g.doStep(0.0, 1e297)
    assert messages[-1][0] == 3 and messages[-1][1].startswith(
        "fmi3DoStep: 100000 internal integrator steps (the declared budget per fmi3DoStep) "
        "reached"), messages[-1]
    assert not [m for _, m in messages if "fmi2" in m], messages
    g.freeInstance()


def test_the_sample_cap_and_tolerance_messages_name_the_3_0_functions(fmu3):
    from fmpy.fmi1 import FMICallException
    md, g, messages = _fmu3_messages(fmu3("sampled_pi"), loggingOn=True)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    g.enterInitializationMode(tolerance=-1.0)     # refused with a warning, not an error
    assert messages[-1] == (1, "fmi3EnterInitializationMode: tolerance -1 ignored (must be "
                               "> 0); the embedded integrator keeps rtol 1e-10"), messages
    g.setFloat64([vr["Ts"]], [1e-12])
    g.exitInitializationMode()
    with pytest.raises(FMICallException):
        g.doStep(0.0, 1e-3)
    assert messages[-1][0] == 3 and messages[-1][1].startswith("fmi3DoStep: ") and \
        "samples of sample_period" in messages[-1][1], messages[-1]
    assert not [m for _, m in messages if "fmi2" in m], messages
    g.freeInstance()


def test_the_core_compiles_without_any_fmi_header(fmu, tmp_path):
    """fmu_core.c is version-free: it compiles with only the model part beside it (no FMI
    header on the include path), and both layers compile against it with their own."""
    from cosim.fmi.build import fmi_headers_dir
    with zipfile.ZipFile(fmu("pendulum")) as z:
        z.extractall(tmp_path)
    src = tmp_path / "sources"
    assert "fmi3_functions.c" not in {p.name for p in src.iterdir()}
    res = subprocess.run(["gcc", "-std=gnu99", "-Wall", "-Werror", "-c", "-I.", "fmu_core.c",
                          "-o", str(tmp_path / "core.o")], cwd=src, capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr
    res = subprocess.run(["gcc", "-std=gnu99", "-Wall", "-Werror", "-c", "-I.",
                          f"-I{fmi_headers_dir(2)}", "fmi2_functions.c", "-o",
                          str(tmp_path / "api.o")], cwd=src, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
