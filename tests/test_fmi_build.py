"""FMU packaging: standard conformance (fmpy validator), determinism, incremental builds,
the archive layout, exported symbols and modelDescription content."""
from __future__ import annotations

import re
import subprocess
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.fmi import build_fmu, existing_guid
from cosim.fmi.units import base_units
from tests.conftest import load_any_system

TEST_MODELS = ["pendulum", "bouncing_ball", "kicked_oscillator", "sampled_pi"]
PLANTS = ["dip_payload", "trlm", "coaxial_arm"]


@pytest.mark.parametrize("name", TEST_MODELS + PLANTS)
def test_fmpy_validator_reports_nothing(fmu, name):
    assert validate_fmu(str(fmu(name))) == []


@pytest.mark.parametrize("name", ["pendulum", "dip_payload"])
def test_two_builds_are_byte_identical(tmp_path, name):
    system = load_any_system(name)
    a = build_fmu(system, tmp_path / "a", force=True).read_bytes()
    b = build_fmu(load_any_system(name), tmp_path / "b", force=True).read_bytes()
    assert a == b


def test_unchanged_model_is_not_rebuilt_and_a_change_is(tmp_path):
    system = load_any_system("pendulum")
    path = build_fmu(system, tmp_path)
    stamp, guid = path.stat().st_mtime_ns, existing_guid(path)
    assert build_fmu(system, tmp_path).stat().st_mtime_ns == stamp
    # A different default (here the rod length) is different content: new GUID, rebuilt.
    import dataclasses
    changed = load_any_system("pendulum")
    changed.parameters = [dataclasses.replace(q, value=0.9) if q.name == "l" else q
                          for q in changed.parameters]
    path2 = build_fmu(changed, tmp_path)
    assert existing_guid(path2) != guid
    md = read_model_description(str(path2))
    assert [v.start for v in md.modelVariables if v.name == "l"] == ["0.9"]


def test_archive_layout_and_sources_rebuild(fmu, tmp_path):
    path = fmu("pendulum")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        z.extractall(tmp_path)
    assert names == sorted(names)
    for required in ("modelDescription.xml", "binaries/linux64/pendulum.so",
                     "documentation/index.html", "sources/fmu_core.c", "sources/fmu_core.h",
                     "sources/fmi2_functions.c", "sources/model.c",
                     "sources/model_casadi.c", "sources/config.h", "sources/model.h",
                     "sources/buildDescription.txt"):
        assert required in names
    with zipfile.ZipFile(path) as z:
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in z.infolist())
    # The sources alone (plus the standard headers) rebuild a working binary.
    from cosim.fmi.build import SOURCE_FILES, fmi_headers_dir
    src = tmp_path / "sources"
    res = subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "-fvisibility=hidden",
                          f"-I{fmi_headers_dir()}", "-I.", "-o", "rebuilt.so", *SOURCE_FILES,
                          "-lm"], cwd=src, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    doc = (tmp_path / "documentation" / "index.html").read_text()
    assert "bob mass" in doc and "&gt; 0" in doc


def test_only_fmi2_symbols_and_the_declared_vendor_function_are_exported(fmu, tmp_path):
    with zipfile.ZipFile(fmu("dip_payload")) as z:
        z.extract("binaries/linux64/dip_payload.so", tmp_path)
    out = subprocess.run(["nm", "-D", "--defined-only",
                          str(tmp_path / "binaries/linux64/dip_payload.so")],
                         capture_output=True, text=True, check=True).stdout
    symbols = [line.split()[-1] for line in out.splitlines() if line.strip()]
    # the whole FMI 2.0 API, both interfaces, and the vendor function the description
    # declares (ParameterDerivatives jacobian="cosimGetJacobian")
    assert len(symbols) == 45 and "cosimGetJacobian" in symbols
    assert all(s.startswith("fmi2") for s in symbols if s != "cosimGetJacobian")


def test_model_description_names_units_and_structure(fmu):
    md = read_model_description(str(fmu("dip_payload")))
    system = load_any_system("dip_payload")
    by_name = {v.name: v for v in md.modelVariables}
    # states local continuous with derivatives, the whole state as outputs x[1]..x[n]
    for i, s in enumerate(system.states, start=1):
        v = by_name[s.name]
        assert (v.causality, v.variability, v.initial) == ("local", "continuous", "exact")
        assert by_name[f"der({s.name})"].derivative is v
        assert by_name[f"x[{i}]"].causality == "output"
        assert by_name[f"x[{i}]"].unit == s.unit
    assert by_name["u[1]"].causality == "input" and by_name["u[1]"].unit == "N"
    assert by_name["m3"].variability == "tunable" and by_name["M"].variability == "fixed"
    assert by_name["y"].unit == "m" and by_name["theta"].unit == "rad"
    assert md.defaultExperiment.stopTime == str(system.default_stop_time)
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.modelExchange.providesDirectionalDerivative
    # dependencies = casadi's structural sparsity: x[1] depends only on y; der(y) on y_dot
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["x[1]"] == ["y"]
    dder = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.derivatives}
    assert dder["der(y)"] == ["y_dot"]
    # The cart force acts on the cart; y enters only through the end-stop backstop.
    assert "u[1]" in dder["der(y_dot)"] and "y" in dder["der(y_dot)"]
    assert "u[1]" not in dder["der(theta)"]


def test_event_counters_are_integer_outputs(fmu):
    md = read_model_description(str(fmu("bouncing_ball")))
    v = {v.name: v for v in md.modelVariables}["bounce_count"]
    assert (v.type, v.causality, v.variability) == ("Integer", "output", "discrete")
    assert md.numberOfEventIndicators == 1


def test_unit_definitions_have_si_base_units(fmu):
    root = ET.fromstring(zipfile.ZipFile(fmu("coaxial_arm")).read("modelDescription.xml"))
    units = {u.get("name"): u.find("BaseUnit") for u in root.iter("Unit")}
    assert units["N.m"].attrib == {"kg": "1", "m": "2", "s": "-2"}
    assert units["rad/s"].attrib == {"s": "-1", "rad": "1"}
    assert base_units("kg.m2") == (1.0, {"kg": 1, "m": 2})
    factor, exps = base_units("deg/s")
    assert np.isclose(factor, np.pi / 180) and exps == {"rad": 1, "s": -1}


def test_cli_reports_unknown_name_without_traceback():
    import sys
    res = subprocess.run([sys.executable, "-m", "cosim.fmi", "dip_paylod"],
                         capture_output=True, text=True)
    assert res.returncode == 2          # a wrong name is bad input
    assert "did you mean 'dip_payload'" in res.stderr and "Traceback" not in res.stderr


def test_sampled_law_is_announced_in_vendor_annotations(fmu):
    root = ET.fromstring(zipfile.ZipFile(fmu("sampled_pi")).read("modelDescription.xml"))
    tool = root.find("VendorAnnotations/Tool")
    assert tool.get("name") == "cosim.fmi"
    assert tool.find("SampledCoSimulation").get("periodParameter") == "Ts"
    assert int(tool.find("SampledCoSimulation").get("maxSamplesPerDoStep")) > 0
    plant = ET.fromstring(zipfile.ZipFile(fmu("pendulum")).read("modelDescription.xml"))
    tool = plant.find("VendorAnnotations/Tool")
    assert tool.find("SampledCoSimulation") is None
    assert int(tool.find("DoStepBudget").get("maxInternalStepsPerDoStep")) > 0


def test_fmpy_rebuilds_the_binary_from_the_sources_with_its_own_cmake(fmu, tmp_path):
    """The sources/ and SourceFiles of the FMU suffice for another tool's build system."""
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary
    with zipfile.ZipFile(fmu("bouncing_ball")) as z:
        z.extractall(tmp_path / "fmu")
    so = tmp_path / "fmu" / "binaries" / "linux64" / "bouncing_ball.so"
    original = simulate_fmu(str(tmp_path / "fmu"), fmi_type="CoSimulation", stop_time=2.0,
                            output_interval=0.01, output=["h", "v", "bounce_count"])
    so.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(tmp_path / "fmu", build_dir=tmp_path / "cmake")
    assert so.is_file()
    rebuilt = simulate_fmu(str(tmp_path / "fmu"), fmi_type="CoSimulation", stop_time=2.0,
                           output_interval=0.01, output=["h", "v", "bounce_count"])
    assert np.array_equal(rebuilt["bounce_count"], original["bounce_count"])
    assert np.abs(rebuilt["h"] - original["h"]).max() < 1e-12


def test_a_large_models_build_says_each_compile(tmp_path, monkeypatch, capsys):
    """From PROGRESS_FROM_SOURCE_BYTES of generated C on (a 200-joint robot builds for
    20-25 s), the build says how much C, how many compiles at a time, and each compile as it
    ends (on stdout, as the "built in" line); below it, one line at the end as before."""
    from cosim.fmi import build
    system = load_any_system("dip_payload")
    build_fmu(system, tmp_path / "a", force=True, verbose=True, platforms="linux64")
    assert "compile" not in capsys.readouterr().out
    monkeypatch.setattr(build, "PROGRESS_FROM_SOURCE_BYTES", 0)
    out = build_fmu(system, tmp_path / "b", force=True, verbose=True, platforms="linux64")
    err = capsys.readouterr().out.splitlines()
    assert re.fullmatch(rf"{re.escape(str(out))}: \d+\.\d MB of C, 1 compile\(s\), 1 at a time",
                        err[0]), err
    assert re.fullmatch(r"  linux64: compiled in \d+\.\d s \(1 of 1\)", err[1]), err
