"""Hostile cases generated here, many per class of issue 28 (the corpora of the hostile rounds
live outside the repository; their classes do not): every numeric URDF attribute with every
kind of bad number, negatives, zero axes, duplicates, --lock values, robot names, the link
and size limits; FMI 3.0 model descriptions with bad start strings, dimensions, value
references and names; adaptive-step settings; the step API and the gym environment with
wrong arguments or after close; damaged or inconsistent SSP archives; starts outside a
joint's end stops.

Each case asserts what the README promises for bad input: exit 2 (1 for a failed run) or a
one-line exception naming the file and line (or the element, field or argument); exactly
one line on stderr; no traceback; a time bound; nothing left behind (the --out folder not
created, no /tmp/cosim_<pid>_* folder). Cases run in-process: the whole module takes a few
seconds."""
from __future__ import annotations

import glob
import os
import re
import time
from pathlib import Path

import pytest
from lxml import etree

from cosim.cli import main as cli
from tests.test_urdf import JOINTS, urdf

TIME_LIMIT = 10.0           # seconds per case: a refusal never waits for a build


def _cli_refuses(argv, tmp_path, capsys, names, code=2):
    """Run `cosim argv` in-process: exit `code`, one line on stderr holding every string of
    `names`, no traceback, nothing new in tmp_path/out or /tmp/cosim_<pid>_*."""
    ours = f"/tmp/cosim_{os.getpid()}_*"
    tmp_before = set(glob.glob(ours))
    capsys.readouterr()
    t0 = time.perf_counter()
    rc = cli(argv)
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert rc == code, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in names:
        assert n in lines[0], (n, lines[0])
    assert took < TIME_LIMIT, took
    assert not (tmp_path / "out").exists()
    # the process's own unpacked FMUs (removed at exit: tests/test_hostile_corpus.py) aside
    from cosim.master.component import _extract_cache
    kept = {str(Path(d)) for d in _extract_cache.values()}
    assert {d for d in set(glob.glob(ours)) - tmp_before if d not in kept} == set()
    return lines[0]


# ---- URDF: every numeric attribute, every kind of bad number ------------------------------
# the base robot carries every element with numbers (mimic, safety_controller, calibration)
BASE_URDF = urdf(JOINTS[:2] + [JOINTS[2].replace(
    "</joint>", '<mimic joint="elbow" multiplier="1" offset="0"/>'
    '<safety_controller soft_lower_limit="-0.1" soft_upper_limit="0.1" k_position="1" '
    'k_velocity="1"/><calibration rising="0" falling="0"/></joint>')])
BAD_SCALARS = ["nan", "inf", "-inf", "1e400", "", "text", "1 2", "0x1p3"]
BAD_VECTORS = ["nan 0 0", "0 inf 0", "0 0 -inf", "1e400 0 0", "", "a b c", "0 1", "0 1 2 3"]


def _numeric_attributes():
    """(tag, attr, index of the element among the elements of its tag, owner) for every
    numeric attribute of BASE_URDF, one element per (tag, attr, owner kind)."""
    from cosim.modeling.multibody.urdf import NUMERIC
    root = etree.fromstring(BASE_URDF.encode())
    seen, out = set(), []
    for tag, attrs in NUMERIC.items():
        for k, el in enumerate(root.iter(tag)):
            owner = el.getparent()
            while owner.tag not in ("link", "joint"):
                owner = owner.getparent()
            for a in attrs:
                if el.get(a) is not None and (tag, a, owner.tag) not in seen:
                    seen.add((tag, a, owner.tag))
                    out.append((tag, a, k, owner.tag, owner.get("name")))
    return out


URDF_NUMBERS = [(tag, a, k, kind, name, v) for tag, a, k, kind, name in _numeric_attributes()
                for v in (BAD_VECTORS if a in ("xyz", "rpy") else BAD_SCALARS)]


def _mutated(tag, attr, k, value) -> tuple[str, int]:
    root = etree.fromstring(BASE_URDF.encode())
    el = list(root.iter(tag))[k]
    el.set(attr, value)
    text = etree.tostring(root, pretty_print=True).decode()
    root2 = etree.fromstring(text.encode())
    return text, list(root2.iter(tag))[k].sourceline


def test_the_generated_urdf_cases_cover_every_numeric_attribute():
    from cosim.modeling.multibody.urdf import NUMERIC
    covered = {(t, a) for t, a, *_ in URDF_NUMBERS}
    assert covered == {(t, a) for t, attrs in NUMERIC.items() for a in attrs}
    assert len(URDF_NUMBERS) >= 200


@pytest.mark.parametrize("tag, attr, k, kind, name, value", URDF_NUMBERS,
                         ids=[f"{t}.{a}.{kd}={v!r}" for t, a, _, kd, _, v in URDF_NUMBERS])
def test_every_bad_urdf_number_is_one_line_at_its_element(tmp_path, capsys, tag, attr, k,
                                                          kind, name, value):
    text, line = _mutated(tag, attr, k, value)
    p = tmp_path / "bad.urdf"
    p.write_text(text)
    _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}:{line}:", f"{kind} {name!r}", f"<{tag} {attr}={value!r}>"])


NON_NEGATIVE = [("dynamics", "damping", 0), ("dynamics", "friction", 0), ("limit", "effort", 0),
                ("limit", "velocity", 0), ("limit", "effort", 1), ("limit", "velocity", 1)]


@pytest.mark.parametrize("tag, attr, k", NON_NEGATIVE)
@pytest.mark.parametrize("value", ["-1", "-1e-300", "-0.5e3"])
def test_negative_damping_friction_and_limits_are_refused(tmp_path, capsys, tag, attr, k,
                                                           value):
    text, line = _mutated(tag, attr, k, value)
    p = tmp_path / "neg.urdf"
    p.write_text(text)
    _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}:{line}:", f"<{tag} {attr}={value!r}>", "must be >= 0"])


AXES = ["0 0 0", "0 0 1e-300", "-0 0 0"]


@pytest.mark.parametrize("k", range(3))
@pytest.mark.parametrize("axis", AXES)
def test_a_zero_axis_names_the_file_line_and_joint(tmp_path, capsys, k, axis):
    text, line = _mutated("axis", "xyz", k, axis)
    p = tmp_path / "axis.urdf"
    p.write_text(text)
    joint = ["shoulder", "elbow", "slide"][k]
    _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}:{line}:", f"joint {joint!r}", "zero length"])


DUPLICATES = [("link", "base"), ("link", "upper"), ("link", "slider"), ("joint", "shoulder"),
              ("joint", "slide")]


@pytest.mark.parametrize("where", ["after", "end"])
@pytest.mark.parametrize("tag, name", DUPLICATES)
def test_a_duplicate_element_is_refused_at_its_second_line(tmp_path, capsys, tag, name, where):
    root = etree.fromstring(BASE_URDF.encode())
    el = next(e for e in root.iter(tag) if e.get("name") == name)
    copy = etree.fromstring(etree.tostring(el))
    if where == "after":
        el.addnext(copy)
    else:
        root.append(copy)
    text = etree.tostring(root, pretty_print=True).decode()
    r2 = etree.fromstring(text.encode())
    first, second = [e.sourceline for e in r2.iter(tag) if e.get("name") == name]
    p = tmp_path / "dup.urdf"
    p.write_text(text)
    _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}:{second}:", f"{tag} {name!r} is declared twice",
                  f"first at line {first}"])


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e400", "", "text", "0x1p3"])
@pytest.mark.parametrize("joint", ["elbow", "shoulder"])
def test_a_bad_lock_value_names_the_flag(tmp_path, capsys, joint, value):
    p = tmp_path / "arm.urdf"
    p.write_text(BASE_URDF)
    _cli_refuses(["fmu", "--urdf", str(p), "--lock", f"{joint}={value}", "--out",
                  str(tmp_path / "out")], tmp_path, capsys, [f"{joint}"])


@pytest.mark.parametrize("lock, line_of", [("elbow=5", "elbow"), ("elbow=-1.6", "elbow"),
                                           ("slide=1", "slide"), ("slide=-0.11", "slide"),
                                           ("elbow=0.5", "slide")])
def test_a_joint_locked_outside_its_limits_is_refused(tmp_path, capsys, lock, line_of):
    """slide mimics elbow (BASE_URDF): elbow locked at 0.5 locks slide at 0.5, beyond its
    0.1 limit."""
    p = tmp_path / "arm.urdf"
    p.write_text(BASE_URDF)
    root = etree.fromstring(BASE_URDF.encode())
    line = next(e.sourceline for e in root.iter("joint") if e.get("name") == line_of)
    _cli_refuses(["fmu", "--urdf", str(p), "--lock", lock, "--out", str(tmp_path / "out")],
                 tmp_path, capsys, [f"{p}:{line}:", f"locked joint {line_of!r}",
                                    "outside its <limit>"])


# ---- FMI 3.0 import: start strings, dimensions, value references, names ------------------
BAD_STARTS = {"Float64": ["x", "", "1e400", "nan", "-inf", "1,5", "0x10", "1 2"],
              "Float32": ["x", "1e39", "-1e39", "inf", "1 2"],
              "Int8": ["128", "-129", "1.5", "x", "", "1e2", "0x10"],
              "UInt8": ["-1", "256", "x"], "Int16": ["32768", "-32769"],
              "UInt16": ["65536", "-1"], "Int32": ["2147483648", "1.0"],
              "UInt32": ["4294967296", "-1"], "Int64": ["9223372036854775808"],
              "UInt64": ["18446744073709551616", "-1"],
              "Boolean": ["yes", "2", "", "True", "1 0"], "Enumeration": ["x", "1.5"]}
GOOD_STARTS = {"Float64": ["1e308", "-0"], "Float32": ["3.4e38"], "Int8": ["127", "-128"],
               "UInt8": ["255", "0"], "Int32": ["-2147483648"], "UInt32": ["4294967295"],
               "Int64": ["-9223372036854775808"], "UInt64": ["18446744073709551615"],
               "Boolean": ["true", "0"]}
STARTS = [(t, v) for t, vs in BAD_STARTS.items() for v in vs]
DIMENSIONS = [["-1"], ["1.5"], ["x"], [""], ["1e3"], ["1e9"], ["2", "-2"], ["1000", "1000"],
              ["2147483648"], ["100000", "2"], ["1000", "1000", "1000"]]
STRUCTURAL = ["-1", "1e9", "x", "2.5", "", "4294967296000"]
IDENTITY = {
    "vr twice across types": ('<Float64 name="a" valueReference="1" causality="output"/>\n'
                              '<Int32 name="b" valueReference="1" causality="output"/>', "unique"),
    "vr of time": ('<Float64 name="a" valueReference="0" causality="output"/>', "unique"),
    "name of time": ('<Float64 name="time" valueReference="1" causality="output"/>', "twice"),
    "name twice across types": ('<Float64 name="a" valueReference="1" causality="output"/>\n'
                                '<Boolean name="a" valueReference="2" causality="output"/>',
                                "twice"),
    "vr of an array": ('<Float64 name="a" valueReference="1" causality="output">'
                       '<Dimension start="3"/></Float64>\n'
                       '<Float64 name="b" valueReference="1" causality="output"/>', "unique"),
    "negative vr": ('<Float64 name="a" valueReference="-1" causality="output"/>', "0 to 4294967295"),
    "vr over 32 bits": ('<Float64 name="a" valueReference="4294967296" causality="output"/>',
                        "0 to 4294967295"),
    "vr not a number": ('<Float64 name="a" valueReference="x" causality="output"/>',
                        "0 to 4294967295"),
    "empty name": ('<Float64 name="" valueReference="1" causality="output"/>', "empty name"),
    "blank name": ('<Float64 name="  " valueReference="1" causality="output"/>', "empty name"),
    "dimension of no variable": ('<Float64 name="A" valueReference="1" causality="output">'
                                 '<Dimension valueReference="99"/></Float64>', "names no variable"),
}


def _fmi3(tmp_path, variables, name="g"):
    from tests.test_fmi3_import_hardening import md_fmu, scenario
    f = md_fmu(tmp_path / f"{name}.fmu", variables)
    return scenario(tmp_path, f"components:\n  c: {{fmu: {f}, interface: co-simulation}}\n",
                    name)


def _fmi3_refused(p, *words):
    from cosim.master import load_plan
    from cosim.scenario.errors import ScenarioError
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as e:
        load_plan(p)
    msg = str(e.value)
    assert time.perf_counter() - t0 < 5, msg        # nothing expanded
    assert msg.startswith(f"{p}:5: component 'c': ") and "\n" not in msg, msg
    assert re.search(r"\(modelDescription\.xml line \d+\)", msg), msg
    for w in words:
        assert w in msg, (w, msg)
    assert "Error" not in msg and "int()" not in msg, msg   # said, not an exception's words


@pytest.mark.parametrize("ftype, start", STARTS, ids=[f"{t}={v!r}" for t, v in STARTS])
def test_a_start_string_that_is_no_value_of_its_type_is_refused(tmp_path, ftype, start):
    _fmi3_refused(_fmi3(tmp_path, f'<{ftype} name="p" valueReference="1" causality="parameter" '
                        f'variability="fixed" start="{start}"/>'), "'p'", "start value")


@pytest.mark.parametrize("ftype, start", [(t, v) for t, vs in GOOD_STARTS.items() for v in vs])
def test_the_ends_of_each_types_range_still_load(tmp_path, ftype, start):
    from cosim.master import load_plan
    plan = load_plan(_fmi3(tmp_path, f'<{ftype} name="p" valueReference="1" '
                           f'causality="parameter" variability="fixed" start="{start}"/>'))
    assert "p" in plan.components["c"].vars


@pytest.mark.parametrize("dims", DIMENSIONS, ids=["x".join(d) or "empty" for d in DIMENSIONS])
def test_a_bad_or_huge_dimension_is_refused_at_its_variable(tmp_path, dims):
    dim = "".join(f'<Dimension start="{d}"/>' for d in dims)
    _fmi3_refused(_fmi3(tmp_path, f'<Float64 name="A" valueReference="1" causality="output">'
                        f'{dim}</Float64>'), "'A'")


@pytest.mark.parametrize("start", STRUCTURAL)
def test_a_dimension_from_a_bad_structural_parameter_is_refused(tmp_path, start):
    _fmi3_refused(_fmi3(tmp_path, f'<UInt64 name="n" valueReference="2" '
                        f'causality="structuralParameter" variability="fixed" start="{start}"/>\n'
                        '<Float64 name="A" valueReference="1" causality="output">'
                        '<Dimension valueReference="2"/></Float64>'),
                  "'A'" if start == "4294967296000" else "'n'")     # too big / not a count


@pytest.mark.parametrize("case", sorted(IDENTITY))
def test_value_references_and_names_are_checked(tmp_path, case):
    decl, words = IDENTITY[case]
    _fmi3_refused(_fmi3(tmp_path, decl), words)


def test_the_limits_of_dimensions_and_references_still_load(tmp_path):
    from cosim.master import load_plan
    plan = load_plan(_fmi3(tmp_path, '<Float64 name="E" valueReference="4294967295" '
                           'causality="output"><Dimension start="0"/></Float64>\n'
                           '<UInt64 name="n" valueReference="2" causality="structuralParameter" '
                           'variability="fixed" start="3"/>\n<Float64 name="A" valueReference="1" '
                           'causality="output"><Dimension valueReference="2"/></Float64>'))
    assert {"A[1]", "A[2]", "A[3]"} <= set(plan.components["c"].vars)


# ---- URDF size: the 100 000-link welded chain gets an answer, the limit itself is read -----
def _welded_chain(n_links: int) -> str:
    """A root link, one revolute joint, then links welded in a chain: n_links in all."""
    from tests.test_urdf import LINK
    links = [LINK.format(n=f"l{k}", c="0 0 0", m=0.001, i=1e-6, iz=1e-6)
             for k in range(n_links)]
    joints = ['<joint name="hinge" type="continuous"><parent link="l0"/><child link="l1"/>'
              '<axis xyz="0 1 0"/></joint>'] + [
        f'<joint name="w{k}" type="fixed"><parent link="l{k - 1}"/><child link="l{k}"/>'
        f'<origin xyz="0 0 -0.001"/></joint>' for k in range(2, n_links)]
    return urdf(joints, links=links, name="welded")


def test_a_100000_link_urdf_is_refused_in_seconds_naming_the_limit(tmp_path, capsys):
    from cosim.modeling.multibody.urdf import MAX_LINKS
    p = tmp_path / "welded.urdf"
    p.write_text(_welded_chain(100_000))
    assert p.stat().st_size > 25e6                     # the hostile round's 25 MB file
    line = _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path,
                        capsys, [f"link {MAX_LINKS + 1} of 100000", f"at most {MAX_LINKS} links"])
    assert re.match(rf"error: {re.escape(str(p))}:\d+: ", line), line


def test_the_link_limit_itself_is_read_and_one_more_is_refused(tmp_path):
    from cosim.modeling.multibody.urdf import MAX_LINKS, URDFError, _lines
    p = tmp_path / "at_limit.urdf"
    p.write_text(_welded_chain(MAX_LINKS))
    _, where = _lines(p)
    assert sum(k == "link" for k, _ in where) == MAX_LINKS
    p.write_text(_welded_chain(MAX_LINKS + 1))
    with pytest.raises(URDFError, match=rf"link {MAX_LINKS + 1} of {MAX_LINKS + 1}: a URDF of "
                                        rf"at most {MAX_LINKS} links"):
        _lines(p)


def test_a_file_over_the_size_limit_is_refused_before_it_is_parsed(tmp_path, capsys):
    from cosim.modeling.multibody.urdf import MAX_BYTES
    p = tmp_path / "huge.urdf"
    with open(p, "w") as f:                 # sparse: no disk is used, no parser would end
        f.write("<robot name='huge'>")
        f.truncate(MAX_BYTES + 1)
    _cli_refuses(["fmu", "--urdf", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}: 64 MB", f"at most {MAX_BYTES // 2**20} MB"])


# ---- adaptive steps: every setting with every kind of bad value ---------------------------
ADAPTIVE_BAD = {"tol": ["0", "-1", ".nan", ".inf", "-.inf", "x", "true", "[1]", "{}", "null",
                        "1e400"],
                "min_step": ["0", "-1", ".nan", ".inf", "1.0e-300", "0.5", "3", "x", "null"],
                "max_step": ["0", "-1", ".nan", ".inf", "1.0e-6", "x", "[]"]}
ADAPTIVE = [(k, v) for k, vs in ADAPTIVE_BAD.items() for v in vs]
COMMUNICATION_BAD = ["{adaptive: {tol: 1.0e-3, bogus: 1}}", "{adaptive: 1}", "{adaptive: []}",
                     "{adaptive: {}}", "{adaptive: null}", "{bogus: 1}", "5"]


def _two_mass(tmp_path, communication):
    from tests.master_models import build
    p = tmp_path / "two_mass.yaml"
    p.write_text(f"name: two_mass\nstop_time: 2\nstep: 1.0e-2\ncomponents:\n"
                 f"  a: {{fmu: {build('mass_a')}, interface: co-simulation}}\n"
                 f"  b: {{fmu: {build('mass_b')}, interface: co-simulation}}\n"
                 "connections: [a.x1_out -> b.x1, a.v1_out -> b.v1, b.F -> a.F]\n"
                 f"communication: {communication}\n")
    return p


@pytest.mark.parametrize("key, value", ADAPTIVE, ids=[f"{k}={v}" for k, v in ADAPTIVE])
def test_every_bad_adaptive_setting_is_refused_at_its_line(tmp_path, key, value):
    from cosim.master import load_plan
    from cosim.scenario.errors import ScenarioError
    ad = {"tol": "1.0e-3", "min_step": "1.0e-4", "max_step": "0.01", key: value}
    p = _two_mass(tmp_path, "{adaptive: {" + ", ".join(f"{k}: {v}" for k, v in ad.items())
                  + "}}")
    with pytest.raises(ScenarioError) as e:
        load_plan(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:8: communication.adaptive") and "\n" not in msg, msg


@pytest.mark.parametrize("communication", COMMUNICATION_BAD)
def test_a_bad_communication_section_is_refused_at_its_line(tmp_path, communication):
    from cosim.master import load_plan
    from cosim.scenario.errors import ScenarioError
    p = _two_mass(tmp_path, communication)
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(p))}:8: .*communication"):
        load_plan(p)


# ---- the step API: bad arguments, and every call after close -------------------------------
BAD_DT = [0, -0.1, 1e-400, 0.005, True, float("nan"), float("inf"), float("-inf"), 1j, "0.1",
          None, [0.1], {"dt": 0.1}]
BAD_SET = [("plant.m3", float("nan")), ("plant.m3", float("inf")), ("plant.m3", 1e400),
           ("plant.m3", "x"), ("plant.m3", None), ("plant.m3", [1, 2]), ("", 0.5),
           ("plant", 0.5), ("plant.", 0.5), (".m3", 0.5), ("nosuch.m3", 0.5), (None, 0.5),
           (3, 0.5), ("plant.x[1]", 0.5)]
BAD_STATE = [None, 1, "x", {}, [], {"session": None}, {"session": 1, "fmus": {}}]


@pytest.fixture(scope="module")
def session():
    from cosim.master import Session, load_plan
    from tests.conftest import ROOT, build_fmu_cached
    build_fmu_cached("dip_payload"), build_fmu_cached("dip_payload_lqr")
    with Session(load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")) as s:
        s.start()
        yield s


def _one_line_error(call, kinds=(ValueError,)):
    with pytest.raises(kinds) as e:
        call()
    assert "\n" not in str(e.value) and str(e.value), repr(e.value)
    return str(e.value)


@pytest.mark.parametrize("dt", BAD_DT, ids=[repr(d) for d in BAD_DT])
def test_advance_refuses_every_bad_dt_and_the_run_goes_on(session, dt):
    t = session.time
    msg = _one_line_error(lambda: session.advance(dt))
    assert msg.startswith("advance(") and "dt must be" in msg, msg
    assert session.advance(0.01) == pytest.approx(t + 0.01)


@pytest.mark.parametrize("name, value", BAD_SET, ids=[f"{n!r}={v!r}" for n, v in BAD_SET])
def test_set_and_get_refuse_bad_names_and_values_in_one_line(session, name, value):
    before = session.get("plant.m3")
    _one_line_error(lambda: session.set(name, value))
    if not (isinstance(name, str) and name.startswith("plant.m3")) and name != "plant.x[1]":
        _one_line_error(lambda: session.get(name))
    assert session.get("plant.m3") == before            # nothing was set


@pytest.mark.parametrize("st", BAD_STATE, ids=[repr(s) for s in BAD_STATE])
def test_restore_refuses_what_is_not_a_state_of_this_run(session, st):
    t = session.time
    assert "not a state of this run" in _one_line_error(lambda: session.restore(st))
    assert session.time == t


def test_every_call_of_a_closed_session_is_one_runtime_error(tmp_path):
    from cosim.master import Session, load_plan
    from tests.conftest import ROOT, build_fmu_cached
    build_fmu_cached("dip_payload"), build_fmu_cached("dip_payload_lqr")
    s = Session(load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml"))
    s.start()
    st = s.state()
    s.close()
    measure = {"metric": "itae", "signals": ["plant.x[2]"]}
    calls = {"advance": lambda: s.advance(0.01), "advance_bad": lambda: s.advance([1]),
             "set": lambda: s.set("plant.m3", 0.5), "get": lambda: s.get("plant.m3"),
             "state": s.state, "restore": lambda: s.restore(st), "result": s.result,
             "time": lambda: s.time, "reset": s.reset, "run": s.run, "start": s.start,
             "gradient": lambda: s.gradient(measure, "plant.m3"),
             "gradients": lambda: s.gradients({"m": measure}, "plant.m3")}
    for name, call in calls.items():
        msg = _one_line_error(call, (RuntimeError, ValueError))
        assert "closed" in msg, (name, msg)


# ---- the gym environment: actions of every wrong kind, options, after close ----------------
import numpy as np  # noqa: E402

BAD_ACTIONS = [None, "0", b"0", {"u": 0}, [], np.zeros(0), np.zeros((1, 1)), [[]], [1.0, 2.0],
               [np.inf], [-np.inf], [float("nan")], [1e400], [True], np.array([True]),
               np.array(["a"]), [1j], [None], object(),
               np.ma.masked_array([1.0], mask=[True])]
BAD_OPTIONS = ["x", 5, [("overrides", {})], {"seed": 1}, {"overides": {}},
               {"overrides": "plant.theta=0.1"}, {"overrides": {"plant.theta": "x"}},
               {"overrides": {"plant.theta": float("inf")}}, {"overrides": {"plant.x[1]": 1}},
               {"overrides": {"nosuch.x": 1}}]


@pytest.fixture(scope="module")
def env():
    from cosim.gym import ScenarioEnv
    from tests.conftest import ROOT, build_fmu_cached
    build_fmu_cached("dip_payload")
    e = ScenarioEnv(ROOT / "scenarios" / "gym" / "dip_balance.yaml")
    yield e
    e.close()


@pytest.mark.parametrize("action", BAD_ACTIONS,    # ids the same in every process (xdist)
                         ids=[re.sub(r" at 0x[0-9a-f]+", "", " ".join(repr(a).split()))[:30]
                              for a in BAD_ACTIONS])
def test_a_wrong_action_is_one_value_error_and_nothing_advances(env, action):
    env.reset()
    t0 = env.session.time
    msg = _one_line_error(lambda: env.step(action))
    assert msg.startswith("step(action): an action is 1 number (plant.u[1]), shape (1,)"), msg
    if action is None or isinstance(action, list) and action == [None]:
        assert "got [nan]" not in msg, msg          # says what was given, not its float
    assert env.session.time == t0
    env.step([0.0])
    assert env.session.time == pytest.approx(t0 + 0.01)


@pytest.mark.parametrize("options", BAD_OPTIONS, ids=[repr(o)[:40] for o in BAD_OPTIONS])
def test_bad_reset_options_are_one_value_error_and_the_env_is_unharmed(env, options):
    _one_line_error(lambda: env.reset(options=options))
    obs, _ = env.reset()
    assert obs[1] == pytest.approx(0.05)


def test_every_call_of_a_closed_env_says_it_is_closed():
    from cosim.gym import ScenarioEnv
    from tests.conftest import ROOT, build_fmu_cached
    build_fmu_cached("dip_payload")
    e = ScenarioEnv(ROOT / "scenarios" / "gym" / "dip_balance.yaml")
    e.reset()
    e.close()
    for call in (lambda: e.step([0.0]), e.reset, lambda: e.step("x"),
                 lambda: e.reset(options={"overrides": {}})):
        assert "closed" in _one_line_error(call, RuntimeError)
    e.close()


# ---- SSP import: damaged archives, bad numbers, units, duplicates, references ---------------
def _ssp_v2(**kw):
    from tests.test_ssp_import_foreign import HEAD
    v = dict(a="a", b="b", ua="", ub="", lt="", stop="0.5", ann="")
    v.update(kw)
    return HEAD.format(**v).replace('name="foreign" version="1.0"',
                                    'name="foreign" version="2.0"')


def _ssp_cases():
    from tests.test_ssp_import_foreign import HEAD, _encrypted, _flip_crc, archive
    base = dict(a="a", b="b", ua="", ub="", lt="", stop="0.5", ann="")
    cases = {}

    def truncated(d, frac):
        p = archive(d)
        p.write_bytes(p.read_bytes()[:int(p.stat().st_size * frac)])
        return p

    def no_ssd(d):
        import zipfile
        p = d / "foreign.ssp"
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("readme.txt", "no SSD here")
        return p

    def raw(text):
        def make(d):
            p = d / "foreign.ssp"
            p.write_bytes(text)
            return p
        return make
    for member in ("SystemStructure.ssd", "affine.fmu"):
        cases[f"crc {member}"] = (lambda d, m=member: _flip_crc(archive(d), m) or d /
                                  "foreign.ssp", ["damaged"])
        cases[f"encrypted {member}"] = (lambda d, m=member: _encrypted(archive(d), m) or d /
                                        "foreign.ssp", [f"'{member}' is encrypted"])
    for frac in (0.1, 0.5, 0.9, 0.99):
        cases[f"truncated to {frac}"] = (lambda d, f=frac: truncated(d, f), ["not an SSP archive"])
    cases["empty file"] = (raw(b""), ["not an SSP archive"])
    cases["not a zip"] = (raw(b"hello"), ["not an SSP archive"])
    cases["no SSD"] = (no_ssd, ["no SystemStructure.ssd"])
    cases["SSD not XML"] = (lambda d: archive(d, ssd="not xml <"), ["SystemStructure.ssd:1:",
                                                                    "malformed XML"])
    for v in ("1e999", "nan", "inf", "-inf", "x", ""):
        for what in ("factor", "offset"):
            lt = (f'<ssc:LinearTransformation factor="{v}"/>' if what == "factor" else
                  f'<ssc:LinearTransformation factor="1" offset="{v}"/>')
            cases[f"{what}={v!r}"] = (lambda d, lt=lt: archive(d, ssd=_ssp_v2(lt=lt)),
                                      ["SystemStructure.ssd:28:", f"LinearTransformation {what}"])
    for v in ("soon", "nan", "inf", "-1", "0"):
        cases[f"stopTime={v!r}"] = (lambda d, v=v: archive(d, ssd=_ssp_v2(stop=v)),
                                    ["SystemStructure.ssd:31:"])
    for ua, ub in (("m", "s"), ("furlong", "m"), ("m", "bogus"), ("deg", "m")):
        cases[f"units {ua}->{ub}"] = (lambda d, ua=ua, ub=ub: archive(d, ua=ua, ub=ub),
                                      ["SystemStructure.ssd:28:", "does not convert"])
    cases["duplicate component"] = (lambda d: archive(d, a="a", b="a"),
                                    ["SystemStructure.ssd:17:", "appears twice"])
    for src in ("nosuch.fmu", "../affine.fmu", "/etc/passwd", ""):
        cases[f"source {src!r}"] = (lambda d, s=src: archive(d, ssd=HEAD.format(**base).replace(
            'source="affine.fmu"', f'source="{s}"', 1)), ["SystemStructure.ssd:8:", "source"])
    cases["connection to no element"] = (lambda d: archive(d, ssd=HEAD.format(**base).replace(
        'endElement="b"', 'endElement="zz"')), ["SystemStructure.ssd:28:", "'zz'"])
    cases["connection to no connector"] = (lambda d: archive(d, ssd=HEAD.format(**base).replace(
        'endConnector="u"', 'endConnector="zz"')), ["SystemStructure.ssd:28:", "'zz'"])
    cases["input connected twice"] = (lambda d: archive(d, ssd=HEAD.format(**base).replace(
        "</ssd:Connections>", '<ssd:Connection startElement="a" startConnector="y" '
        'endElement="b" endConnector="u"/></ssd:Connections>')),
        ["SystemStructure.ssd:30:", "already connected on line 28"])
    return cases


SSP_CASES = _ssp_cases()


@pytest.mark.parametrize("case", sorted(SSP_CASES))
def test_a_hostile_ssp_archive_is_one_line_at_its_element(tmp_path, capsys, monkeypatch, case):
    make, names = SSP_CASES[case]
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))
    d = tmp_path / "in"
    d.mkdir()
    p = make(d)
    _cli_refuses(["check", str(p)], tmp_path, capsys, [str(p), *names])
    # nothing of an archive refused for its SSD stays unpacked in the cache; one whose SSD
    # reads but whose scenario is refused later (units, connections, a stop time <= 0)
    # stays as any used archive does, within the cache's bounds (README, Limits)
    later = ("units", "connect", "stopTime='-1'", "stopTime='0'")
    left = [f for f in (tmp_path / "cache").rglob("*") if f.is_file()] \
        if (tmp_path / "cache").exists() else []
    assert left == [] or any(w in case for w in later), left


# ---- end stops: a start outside a joint's limits is bad input, at its scenario line ---------
@pytest.fixture(scope="module")
def stops_fmu(tmp_path_factory):
    from cosim.fmi import build_fmu
    from cosim.modeling.multibody.urdf import from_urdf
    from tests.test_urdf import JOINTS
    d = tmp_path_factory.mktemp("stops")
    (d / "arm.urdf").write_text(urdf(JOINTS))
    return build_fmu(from_urdf(d / "arm.urdf", name="arm_stops", end_stops=True), d)


OUTSIDE = [("elbow", "1.7", "[-1.5, 1.5]"), ("elbow", "-1.6", "[-1.5, 1.5]"),
           ("elbow", "1.5000001", "[-1.5, 1.5]"), ("elbow", "100", "[-1.5, 1.5]"),
           ("elbow_start", "1.7", "[-1.5, 1.5]"), ("slide", "0.2", "[-0.1, 0.1]"),
           ("slide", "-1.0e+9", "[-0.1, 0.1]"), ("slide_start", "-0.11", "[-0.1, 0.1]")]


@pytest.mark.parametrize("name, value, limits", OUTSIDE, ids=[f"{n}={v}" for n, v, _ in OUTSIDE])
def test_a_start_outside_the_stops_is_refused_at_its_line(tmp_path, capsys, stops_fmu, name,
                                                          value, limits):
    p = tmp_path / "s.yaml"
    p.write_text(f"name: s\nstop_time: 0.1\nstep: 0.01\ncomponents:\n  arm: {{fmu: {stops_fmu}, "
                 f"interface: co-simulation, start: {{{name}: {value}}}}}\nrecord: [arm.elbow]\n")
    _cli_refuses(["run", "-q", str(p), "--out", str(tmp_path / "out")], tmp_path, capsys,
                 [f"{p}:5: arm.start.{name} = ", "refuses this start value",
                  f"outside its limits {limits}"])


def test_a_start_on_the_stop_itself_runs(tmp_path, stops_fmu):
    p = tmp_path / "s.yaml"
    p.write_text(f"name: s\nstop_time: 0.1\nstep: 0.01\ncomponents:\n  arm: {{fmu: {stops_fmu}, "
                 "interface: co-simulation, start: {elbow: 1.5, slide: -0.1}}\n"
                 "record: [arm.elbow, arm.slide]\n")
    from cosim.runner import run_scenario
    r = run_scenario(p, progress=False, analyse=False)
    assert r.signals["arm.elbow"][0] == 1.5 and r.signals["arm.slide"][0] == -0.1


# ---- URDF names: the FMU's file name comes from <robot name> -------------------------------
ROBOT_NAMES = ["../escape", "a/b", " ", "ünï", ".", "..", "-rf", "1abc", "a b", "a.b", "a\\b",
               "x" * 100]


@pytest.mark.parametrize("robot", ROBOT_NAMES, ids=[repr(n)[:16] for n in ROBOT_NAMES])
def test_any_robot_name_becomes_an_ascii_identifier_inside_the_folder(tmp_path, robot):
    from cosim.modeling.multibody.urdf import from_urdf
    p = tmp_path / "r.urdf"
    p.write_text(urdf(JOINTS, name=robot))
    name = from_urdf(p).name
    assert re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,99}", name), name
    assert (tmp_path / f"{name}.fmu").parent == tmp_path        # no separator, no '..'


@pytest.mark.parametrize("how", ["robot", "flag"])
def test_a_name_too_long_for_a_file_is_refused_naming_where_it_came_from(tmp_path, capsys, how):
    p = tmp_path / "r.urdf"
    p.write_text(urdf(JOINTS, name="x" * 300 if how == "robot" else "arm"))
    extra = ["--name", "y" * 101] if how == "flag" else []
    _cli_refuses(["fmu", "--urdf", str(p), *extra, "--out", str(tmp_path / "out")], tmp_path,
                 capsys, [f"{p}:", "<robot name>" if how == "robot" else "--name",
                          "at most 100"])
