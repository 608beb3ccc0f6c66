"""URDF import on small files written here: conventions of the FMU interface, dissipation,
mimic and locked joints, and one-line errors (exit 2, no traceback) for bad files."""
import subprocess
import sys

import numpy as np
import pytest

from cosim.fmi.__main__ import main
from cosim.modeling.checks import energy_drift
from cosim.modeling.multibody import Assembly, body, revolute
from cosim.modeling.multibody.urdf import URDFError, from_urdf

LINK = ('<link name="{n}"><inertial><origin xyz="{c}"/><mass value="{m}"/>'
        '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{iz}"/></inertial></link>')


def urdf(joints, links=None, name="arm"):
    links = links if links is not None else [
        '<link name="base"/>',
        LINK.format(n="upper", c="0 0 -0.25", m=1.0, i=0.02, iz=0.001),
        LINK.format(n="lower", c="0 0 -0.2", m=0.5, i=0.01, iz=0.001),
        LINK.format(n="slider", c="0 0 0", m=0.2, i=1e-4, iz=1e-4)]
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(links + joints) + \
        "\n</robot>\n"


JOINTS = [
    '<joint name="shoulder" type="continuous"><parent link="base"/><child link="upper"/>'
    '<axis xyz="0 1 0"/><dynamics damping="0.1" friction="0.0"/></joint>',
    '<joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>'
    '<origin xyz="0 0 -0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>'
    '<limit lower="-1.5" upper="1.5" effort="5" velocity="3"/></joint>',
    '<joint name="slide" type="prismatic"><parent link="lower"/><child link="slider"/>'
    '<origin xyz="0 0 -0.4"/><axis xyz="0 0 1"/>'
    '<limit lower="-0.1" upper="0.1" effort="50" velocity="1"/></joint>',
]


@pytest.fixture
def arm(tmp_path):
    p = tmp_path / "arm.urdf"
    p.write_text(urdf(JOINTS))
    return p


def test_interface_follows_the_plant_conventions(arm):
    sys_ = from_urdf(arm, end_stops=True)
    assert sys_.name == "arm"
    assert [v.name for v in sys_.states] == ["shoulder", "elbow", "slide", "shoulder_dot",
                                             "elbow_dot", "slide_dot"]
    assert [v.unit for v in sys_.states] == ["rad", "rad", "m", "rad/s", "rad/s", "m/s"]
    assert [v.name for v in sys_.inputs] == ["u[1]", "u[2]", "u[3]"]
    assert [v.unit for v in sys_.inputs] == ["N.m", "N.m", "N"]
    assert [v.name for v in sys_.outputs] == [f"x[{i}]" for i in range(1, 7)]
    assert "effort limit 5" in sys_.inputs[1].description
    names = {p.name: p for p in sys_.parameters}
    assert names["shoulder_damping"].value == 0.1 and names["shoulder_damping"].unit == "N.m.s/rad"
    assert names["elbow_stop_upper"].value == 1.5
    assert [e.name for e in sys_.events] == ["elbow_stop_upper", "elbow_stop_lower",
                                             "slide_stop_upper", "slide_stop_lower"]


def test_same_dynamics_as_the_components_by_hand(arm):
    """The first two joints of the file, built from components, give the same equations."""
    p = arm.parent / "two.urdf"
    p.write_text(urdf(JOINTS[:2], links=None).replace(
        LINK.format(n="slider", c="0 0 0", m=0.2, i=1e-4, iz=1e-4), ""))
    imported = from_urdf(p)
    a = Assembly("hand")
    f1 = revolute(a.world, "shoulder", axis="y")
    body(f1, "upper", mass=1.0, com=(0, 0, -0.25), inertia=(0.02, 0.02, 0.001))
    f2 = revolute(f1, "elbow", axis="y", origin=(0, 0, -0.5))
    body(f2, "lower", mass=0.5, com=(0, 0, -0.2), inertia=(0.01, 0.01, 0.001))
    hand = a.build()
    rng = np.random.default_rng(3)
    p0 = imported.params(shoulder_damping=0.0)
    for _ in range(10):
        x = rng.uniform(-2, 2, 4)
        u = rng.uniform(-1, 1, 2)
        ref = hand.rhs(x)
        M = np.asarray(hand.extras["mass_matrix"](x[:2], hand.p0))
        np.testing.assert_allclose(imported.rhs(x, u, p0)[2:], ref[2:] + np.linalg.solve(M, u),
                                   rtol=1e-10, atol=1e-12)


def test_damping_dissipates_and_no_damping_conserves_energy(arm):
    sys_ = from_urdf(arm)
    x0 = [0.5, -0.3, 0.05, 0.0, 1.0, 0.0]
    drift, _ = energy_drift(sys_, x0, 2.0, p=sys_.params(shoulder_damping=0.0))
    assert drift < 1e-8
    res = sys_.simulate(2.0, x0=x0)
    E = [float(sys_.extras["energy"](x, sys_.p0)) for x in res.sol(np.linspace(0, 2, 50)).T]
    assert E[-1] < E[0] - 1e-3


def test_mimic_joint_follows_its_master_and_a_locked_joint_is_welded(tmp_path):
    mimic = JOINTS[:2] + [JOINTS[2].replace('</joint>', '<mimic joint="elbow" multiplier="0.05"'
                                            ' offset="0.01"/></joint>')]
    p = tmp_path / "mimic.urdf"
    p.write_text(urdf(mimic))
    m = from_urdf(p)
    assert [v.name for v in m.states] == ["shoulder", "elbow", "shoulder_dot", "elbow_dot"]
    drift, _ = energy_drift(m, [0.4, 0.3, 0.0, 1.0], 2.0, p=m.params(shoulder_damping=0.0))
    assert drift < 1e-8
    # locking the master at 0.2 is the same as locking the slide at 0.05 * 0.2 + 0.01 too
    a = from_urdf(p, locked={"elbow": 0.2})
    b = from_urdf(_write(tmp_path, JOINTS), locked={"elbow": 0.2, "slide": 0.02})
    x = [0.7, -0.4]
    np.testing.assert_allclose(a.rhs(x, [0.3]), b.rhs(x, [0.3]), rtol=1e-13)


def _write(tmp_path, joints):
    p = tmp_path / "plain.urdf"
    p.write_text(urdf(joints))
    return p


BAD = {
    "malformed": (lambda: urdf(JOINTS).replace("</robot>", ""), "malformed XML"),
    "loop": (lambda: urdf(JOINTS + [
        '<joint name="back" type="fixed"><parent link="slider"/><child link="upper"/></joint>']),
        "joint 'back': link 'upper' already has parent joint 'shoulder': a kinematic loop"),
    "no_inertia": (lambda: urdf(JOINTS).replace(
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>', ""),
        "link 'lower': <inertial> has no <inertia>"),
    "not_pd": (lambda: urdf(JOINTS).replace('ixx="0.02"', 'ixx="-0.02"'),
               "link 'upper': <inertia> is not positive semi-definite"),
    "zero_mass": (lambda: urdf(JOINTS).replace('<mass value="0.2"/>', '<mass value="0"/>'),
                  "joint 'slide' moves link 'slider', which has zero mass"),
    "floating": (lambda: urdf(JOINTS).replace('type="continuous"', 'type="floating"'),
                 "joint 'shoulder': type 'floating' is not supported (a free-flying base"),
    "planar": (lambda: urdf(JOINTS).replace('type="continuous"', 'type="planar"'),
               "joint 'shoulder': type 'planar' is not supported (a planar joint needs 3"),
    "unknown_type": (lambda: urdf(JOINTS).replace('type="continuous"', 'type="ball"'),
                     "joint 'shoulder': type 'ball' is not supported (unknown type)"),
    "lower_above_upper": (lambda: urdf(JOINTS).replace('lower="-1.5" upper="1.5"',
                                                       'lower="1.5" upper="-1.5"'),
                          "joint 'elbow': <limit> lower 1.5 > upper -1.5"),
    "missing_link": (lambda: urdf(JOINTS).replace('<child link="slider"/>',
                                                  '<child link="slidr"/>'),
                     "joint 'slide': child link 'slidr' is not declared"),
    # non-finite or malformed numbers, wherever they are
    "nan_inertia": (lambda: urdf(JOINTS).replace('ixx="0.02"', 'ixx="nan"'),
                    "link 'upper': <inertia ixx='nan'>: expected a finite number"),
    "inf_origin": (lambda: urdf(JOINTS).replace('<origin xyz="0 0 -0.5" rpy="0 0 0"/>',
                                                '<origin xyz="0 inf -0.5" rpy="0 0 0"/>'),
                   "joint 'elbow': <origin xyz='0 inf -0.5'>: expected 3 finite numbers"),
    "nan_rpy": (lambda: urdf(JOINTS).replace('rpy="0 0 0"', 'rpy="0 NaN 0"'),
                "joint 'elbow': <origin rpy='0 NaN 0'>: expected 3 finite numbers"),
    "nan_com": (lambda: urdf(JOINTS).replace('<origin xyz="0 0 -0.25"/>',
                                             '<origin xyz="0 0 nan"/>'),
                "link 'upper': <origin xyz='0 0 nan'>: expected 3 finite numbers"),
    "nan_mimic": (lambda: urdf(JOINTS[:2] + [JOINTS[2].replace(
        '</joint>', '<mimic joint="elbow" multiplier="nan"/></joint>')]),
        "joint 'slide': <mimic multiplier='nan'>: expected a finite number"),
    "word_mass": (lambda: urdf(JOINTS).replace('<mass value="0.5"/>', '<mass value="heavy"/>'),
                  "link 'lower': <mass value='heavy'>: expected a finite number"),
    "two_values": (lambda: urdf(JOINTS).replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1"/>'),
                   "joint 'slide': <axis xyz='0 1'>: expected 3 finite numbers"),
    "nan_friction": (lambda: urdf(JOINTS).replace('friction="0.0"', 'friction="nan"'),
                     "joint 'shoulder': <dynamics friction='nan'>: expected a finite number"),
    "negative_friction": (lambda: urdf(JOINTS).replace('friction="0.0"', 'friction="-1"'),
                          "joint 'shoulder': <dynamics friction='-1'>: must be >= 0"),
    "negative_damping": (lambda: urdf(JOINTS).replace('damping="0.1"', 'damping="-0.1"'),
                         "joint 'shoulder': <dynamics damping='-0.1'>: must be >= 0"),
    "negative_effort": (lambda: urdf(JOINTS).replace('effort="5"', 'effort="-5"'),
                        "joint 'elbow': <limit effort='-5'>: must be >= 0"),
    "zero_axis": (lambda: urdf(JOINTS).replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'),
                  "joint 'slide': <axis xyz> (0.0, 0.0, 0.0) has zero length"),
    "duplicate_link": (lambda: urdf(JOINTS, links=[
        '<link name="base"/>',
        LINK.format(n="upper", c="0 0 -0.25", m=1.0, i=0.02, iz=0.001),
        LINK.format(n="lower", c="0 0 -0.2", m=0.5, i=0.01, iz=0.001),
        LINK.format(n="slider", c="0 0 0", m=0.2, i=1e-4, iz=1e-4),
        LINK.format(n="lower", c="0 0 -0.1", m=0.7, i=0.01, iz=0.001)]),
        "link 'lower' is declared twice (first at line"),
    "duplicate_joint": (lambda: urdf(JOINTS + [JOINTS[1]]),
                        "joint 'elbow' is declared twice (first at line"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_is_one_line_naming_the_element_exit_2(case, tmp_path, capsys):
    text, expected = BAD[case]
    p = tmp_path / "bad.urdf"
    p.write_text(text())
    assert main(["--urdf", str(p), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {p}:"), err
    assert expected in err
    assert "Traceback" not in err
    with pytest.raises(URDFError):
        from_urdf(p)


def test_a_locked_joint_at_a_non_finite_position_is_refused(arm, tmp_path, capsys):
    for value in ("nan", "inf", "-inf"):
        assert main(["--urdf", str(arm), "--lock", f"elbow={value}",
                     "--out", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "locked joint 'elbow'" in err and "finite" in err
    assert not list(tmp_path.glob("*.fmu"))


def test_a_deep_chain_builds_without_recursion_limits(tmp_path):
    """1500 links welded in a chain, then one revolute joint (Python's recursion limit is
    1000): the model builds and its one coordinate swings as a pendulum of the whole mass."""
    n = 1500
    links = ['<link name="base"/>'] + [
        LINK.format(n=f"l{k}", c="0 0 0", m=0.001, i=1e-6, iz=1e-6) for k in range(n + 1)]
    joints = [f'<joint name="w{k}" type="fixed"><parent link="{"base" if k == 0 else f"l{k - 1}"}"/>'
              f'<child link="l{k}"/><origin xyz="0 0 -0.001"/></joint>' for k in range(n)]
    joints.append(f'<joint name="hinge" type="continuous"><parent link="l{n - 1}"/>'
                  f'<child link="l{n}"/><axis xyz="0 1 0"/></joint>')
    p = tmp_path / "deep.urdf"
    p.write_text(urdf(joints, links=links))
    sys_ = from_urdf(p)
    assert sys_.nx == 2
    # a point-like bob (1 g, 1e-6 kg.m2 at the hinge): q'' = -(m g x_c) / I = 0 at rest
    np.testing.assert_allclose(sys_.rhs([0.3, 0.0], [1e-6]), [0.0, 1.0], rtol=1e-12)


def test_a_robot_name_never_replaces_another_models_fmu(arm, tmp_path, capsys):
    """The FMU's name comes from <robot name>: an FMU of that name built from something
    else stays, and the build is refused (exit 2) until --name or --force says otherwise."""
    other = tmp_path / "other.urdf"
    other.write_text(urdf(JOINTS[:2], links=None).replace(
        LINK.format(n="slider", c="0 0 0", m=0.2, i=1e-4, iz=1e-4), ""))
    assert main(["--urdf", str(other), "--out", str(tmp_path)]) == 0    # robot "arm"
    before = (tmp_path / "arm.fmu").read_bytes()
    capsys.readouterr()
    assert main(["--urdf", str(arm), "--out", str(tmp_path)]) == 2      # also robot "arm"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds another model" in err and "--name" in err
    assert (tmp_path / "arm.fmu").read_bytes() == before
    # the same file again is a rebuild, not another model; --name builds beside it
    assert main(["--urdf", str(other), "--out", str(tmp_path), "--force"]) == 0
    assert main(["--urdf", str(arm), "--name", "arm3", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "arm.fmu").read_bytes() == before
    assert main(["--urdf", str(arm), "--out", str(tmp_path), "--force"]) == 0
    assert (tmp_path / "arm.fmu").read_bytes() != before


def test_bad_urdf_from_the_shell_has_no_traceback(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text(BAD["floating"][0]())
    r = subprocess.run([sys.executable, "-m", "cosim.fmi", "--urdf", str(p), "--out",
                        str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr and r.stdout == ""


def test_urdf_fmu_derivatives_through_fmpy(arm, tmp_path):
    """The FMU built by `--urdf` gives the System's derivatives (fmpy's Model Exchange)."""
    from fmpy import read_model_description

    from tests.fmu_me import MEDerivatives
    assert main(["--urdf", str(arm), "--name", "arm_fmu", "--end-stops",
                 "--out", str(tmp_path)]) == 0
    fmu = tmp_path / "arm_fmu.fmu"
    again = tmp_path / "again"
    assert main(["--urdf", str(arm), "--name", "arm_fmu", "--end-stops", "--force",
                 "--out", str(again)]) == 0
    assert (again / "arm_fmu.fmu").read_bytes() == fmu.read_bytes()     # deterministic
    md = read_model_description(fmu)
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.numberOfEventIndicators == 4
    sys_ = from_urdf(arm, end_stops=True)
    f = MEDerivatives(fmu)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = rng.uniform(-1, 1, 6) * [1, 1, 0.1, 1, 1, 1]
        u = rng.uniform(-1, 1, 3)
        np.testing.assert_allclose(f(x, u), sys_.rhs(x, u), rtol=1e-13, atol=1e-14)
    f.close()


def test_urdf_limits_as_end_stops_bounce_in_the_fmu(arm, tmp_path):
    """--end-stops: the elbow thrown at its upper <limit> (1.5 rad) bounces off it (fmpy,
    Co-Simulation, whose integrator locates the state event)."""
    from fmpy import simulate_fmu
    assert main(["--urdf", str(arm), "--name", "arm_stops", "--end-stops",
                 "--out", str(tmp_path)]) == 0
    res = simulate_fmu(tmp_path / "arm_stops.fmu", fmi_type="CoSimulation", stop_time=0.3,
                       output_interval=1e-3,
                       start_values={"elbow": 1.4, "elbow_dot": 3.0,
                                     "elbow_stop_restitution": 0.5},
                       output=["elbow", "elbow_dot", "elbow_stop_upper_count"])
    assert res["elbow_stop_upper_count"][-1] >= 1
    assert np.max(res["elbow"]) <= 1.5 + 1e-9
    hit = np.argmax(res["elbow_stop_upper_count"] > 0)
    assert res["elbow_dot"][hit] < 0            # moving away from the stop after the impact
