"""FMI 3.0 import under hostile model descriptions and scenarios (issue 28, "FMI 3.0
import"): each case is refused before any FMU is instantiated, in one line naming the
scenario file and line (and the model description's line), exit 2 from the CLI; nothing
is expanded, flattened or set that the input does not say."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import pytest

from cosim.master import Session, load_plan
from cosim.master.fmi3vars import MAX_ELEMENTS
from cosim.scenario.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]


def md_fmu(path, variables, structure=""):
    """An FMI 3.0 FMU of a model description only (loading never needs its binary)."""
    xml = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{{0}}">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
{textwrap.dedent(variables).strip()}
  </ModelVariables>
  <ModelStructure>{structure}</ModelStructure>
</fmiModelDescription>
"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
        # a stub library: the tests stop at the plan, which refuses an FMU without a binary
        # for this platform
        z.writestr("binaries/x86_64-linux/m.so", b"")
    return path


def scenario(tmp_path, body, name="h"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"name: {name}\nstop_time: 1\nstep: 0.01\n" + textwrap.dedent(body))
    return p


def refused(p, *words):
    with pytest.raises(ScenarioError) as e:
        load_plan(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:"), msg
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


@pytest.mark.parametrize("dims, n", [(["1000000000"], "1e+09"),
                                     (["100000", "100000"], "1e+10")])
def test_huge_dimensions_are_refused_before_expansion(tmp_path, dims, n):
    dim = "".join(f'<Dimension start="{d}"/>' for d in dims)
    f = md_fmu(tmp_path / "big.fmu", f"""
        <Float64 name="A" valueReference="1" causality="output">{dim}</Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    t0 = time.perf_counter()
    msg = refused(p, "'A' (modelDescription.xml line 6)", f"({n} elements)",
                  f"at most {MAX_ELEMENTS} array elements")
    assert time.perf_counter() - t0 < 5, msg       # nothing was expanded
    assert ":5: component 'c'" in msg


def test_the_limit_itself_still_loads(tmp_path):
    f = md_fmu(tmp_path / "ok.fmu", """
        <Float64 name="A" valueReference="1" causality="output"><Dimension start="100"/><Dimension start="1000"/></Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n"
                 "record: [\"c.A[100,1000]\"]\n")
    plan = load_plan(p)
    assert len(plan.components["c"].vars) == MAX_ELEMENTS + 1      # and `time`


def test_negative_dimension_is_refused(tmp_path):
    f = md_fmu(tmp_path / "neg.fmu", """
        <Float64 name="A" valueReference="1" causality="output"><Dimension start="-3"/></Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    refused(p, "'A' (modelDescription.xml line 6) the dimensions -3", "a count >= 0")


@pytest.mark.parametrize("start, words", [
    ("a b c d", ["start value 'a'", "not a Float64"]),
    ("1 2", ["2 start values", "4 elements, so give 1 or 4"]),
    ("1 2 3", ["3 start values", "4 elements"]),
])
def test_array_start_values_that_do_not_fit_are_refused(tmp_path, start, words):
    f = md_fmu(tmp_path / "st.fmu", f"""
        <Float64 name="A" valueReference="1" causality="parameter" variability="fixed" start="{start}"><Dimension start="2"/><Dimension start="2"/></Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    refused(p, "'A' (modelDescription.xml line 6)", *words)


@pytest.mark.parametrize("decl, words", [
    ('<Int32 name="k" valueReference="1" causality="parameter" variability="fixed" start="1.5"/>',
     ["start value '1.5'", "not an Int32"]),
    ('<Boolean name="b" valueReference="1" causality="parameter" variability="fixed" start="yes"/>',
     ["start value 'yes'", "Boolean"]),
    ('<Float64 name="x" valueReference="1" causality="parameter" variability="fixed" start="1 2"/>',
     ["2 start values", "a scalar"]),
])
def test_scalar_start_values_that_do_not_parse_are_refused(tmp_path, decl, words):
    f = md_fmu(tmp_path / "sc.fmu", decl)
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    refused(p, "(modelDescription.xml line 6)", *words)


def test_duplicate_value_reference_and_name_are_refused(tmp_path):
    f = md_fmu(tmp_path / "dvr.fmu", """
        <Float64 name="a" valueReference="1" causality="output"/>
        <Float64 name="b" valueReference="1" causality="output"/>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    refused(p, "'b' (modelDescription.xml line 7) the value reference 1 of 'a' "
               "(modelDescription.xml line 6)", "unique")
    f = md_fmu(tmp_path / "dname.fmu", """
        <Float64 name="a" valueReference="1" causality="output"/>
        <Float64 name="a" valueReference="2" causality="input" start="0"/>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n", "h2")
    refused(p, "the variable name 'a' twice (modelDescription.xml line 6) and "
               "(modelDescription.xml line 7)")


BIN = """
    <Binary name="blob" valueReference="1" causality="output" variability="discrete"/>
    <Binary name="blob_in" valueReference="2" causality="input" variability="discrete"/>
    <Float64 name="u" valueReference="3" causality="input" start="0"/>"""


@pytest.mark.parametrize("con, bad", [("a.blob -> b.u", "a.blob"),
                                      ("a.blob -> b.blob_in", "a.blob")])
def test_binary_is_never_connected(tmp_path, con, bad):
    f = md_fmu(tmp_path / "bin.fmu", BIN)
    p = scenario(tmp_path, f"""
        components:
          a: {{fmu: {f}, interface: co-simulation}}
          b: {{fmu: {f}, interface: co-simulation}}
        connections: [{con}]
        """)
    refused(p, f":8: {bad} is Binary", "never connected")


MAT = """<Float64 name="A" valueReference="1" causality="parameter" variability="fixed" start="0"><Dimension start="2"/><Dimension start="3"/></Float64>"""


@pytest.mark.parametrize("value, got", [("[[1, 2], [3, 4], [5, 6]]", "3 lists of 2"),
                                        ("[1, 2, 3, 4, 5, 6]", "a list of 6"),
                                        ("[[1, 2, 3, 4], [5, 6]]", "lists of different")])
def test_matrix_parameter_in_the_wrong_shape_is_refused(tmp_path, value, got):
    f = md_fmu(tmp_path / "mat.fmu", MAT)
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation, "
                 f"parameters: {{A: {value}}}}}\n")
    refused(p, ":5: c.A is 2 x 3: give 2 lists of 3 (row by row)", f"got {got}")


def test_matrix_parameter_row_by_row_lands_row_major(tmp_path):
    f = md_fmu(tmp_path / "mat.fmu", MAT)
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation, "
                 "parameters: {A: [[1, 2, 3], [4, 5, 6]]}}\n")
    sv = {v.name: x for v, x in load_plan(p).components["c"].start_values}
    assert sv == {"A[1,1]": 1, "A[1,2]": 2, "A[1,3]": 3, "A[2,1]": 4, "A[2,2]": 5,
                  "A[2,3]": 6}


def test_structural_parameter_override_never_reaches_the_fmu(tmp_path):
    f = md_fmu(tmp_path / "sp.fmu", """
        <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2"/>
        <Float64 name="y" valueReference="2" causality="output"><Dimension valueReference="1"/></Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    s = Session(load_plan(p))           # this FMU has no binary: any call would fail
    with pytest.raises(ValueError) as e:
        s.run(overrides={"c.n": 3})
    assert "c.n: it is a structural parameter" in str(e.value) and "\n" not in str(e.value)
    assert s._master is None            # nothing was instantiated


def test_3_0_messages_name_3_0_calls(tmp_path):
    """The engine's and the kernel's call names for a 3.0 component are its own (no fmi2
    name), and each is a function its library exports."""
    import ctypes
    from tests.fmi_models.c_fmu import build_c_fmu
    from cosim.master.component import Component, FMUCallError
    from cosim.master.engine import _checker
    from cosim.master.kernel import WHAT
    from fmpy import read_model_description
    fmu = build_c_fmu("typed_probe3")
    md = read_model_description(str(fmu))
    c = Component("p", fmu, md, "me")
    try:
        names = {c.call_name(f) for f in WHAT.values()}
        assert all(n.startswith("fmi3") for n in names), names
        lib = ctypes.CDLL(c.fmu.dll._name)
        assert all(hasattr(lib, n) for n in names), names
        with pytest.raises(FMUCallError, match="fmi3GetContinuousStateDerivatives returned Error"):
            _checker(c, "getDx")(3, "fmi2GetDerivatives")
    finally:
        c.terminate()


def test_cli_check_exits_2_with_one_line(tmp_path):
    f = md_fmu(tmp_path / "big.fmu", """
        <Float64 name="A" valueReference="1" causality="output"><Dimension start="100000"/><Dimension start="100000"/></Float64>""")
    p = scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "cosim", "check", str(p)], capture_output=True,
                       text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.returncode == 2, (r.stdout, r.stderr)
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and f"at most {MAX_ELEMENTS} array elements" in err[0], r.stderr
    assert "Traceback" not in r.stderr + r.stdout
