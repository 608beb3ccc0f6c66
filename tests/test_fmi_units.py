"""Units of every FMU read as SI expressions: each derivative's unit is its state's unit per
second, the Jacobian's parameter-free entries relate quantities of one dimension, angles and
angular rates offer deg and deg/s for display, and each variable type has its own value
references."""
from __future__ import annotations

import math

import casadi as ca
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.workspace import controller_names, plant_names
from cosim.fmi.units import base_units
from tests.conftest import load_any_system

ALL = plant_names() + controller_names() + ["bouncing_ball", "kicked_oscillator", "sampled_pi"]


def dim(unit: str) -> dict[str, int]:
    b = base_units(unit or "1")
    assert b is not None, f"unit {unit!r} is not a unit expression we can read"
    return b[1]


def no_rad(d: dict[str, int]) -> dict[str, int]:
    """Radians are a ratio of lengths: a pure number times an angle may be a pure number."""
    return {k: v for k, v in d.items() if k != "rad"}


def test_unit_expressions_follow_the_si_grammar():
    assert base_units("rad/s.s") == (1.0, {"rad": 1})          # '/' binds one factor
    assert base_units("N.m/s2") == (1.0, {"kg": 1, "m": 2, "s": -4})
    assert base_units("V/(rad/s)") == base_units("V.s/rad")
    assert base_units("m/s/s") == base_units("m/s2")
    f, e = base_units("deg/s")
    assert math.isclose(f, math.pi / 180) and e == {"rad": 1, "s": -1}
    assert base_units("rad/(s") is None and base_units("m.") is None


@pytest.mark.parametrize("name", ALL)
def test_derivative_units_are_state_units_per_second(fmu, name):
    md = read_model_description(str(fmu(name)))
    by_index = md.modelVariables
    ders = [v for v in by_index if v.derivative is not None]
    assert len(ders) == md.numberOfContinuousStates
    for d in ders:
        s = d.derivative
        want = dim(s.unit or "1")
        want = {**want, "s": want.get("s", 0) - 1}
        assert dim(d.unit) == {k: v for k, v in want.items() if v}, (d.name, d.unit, s.unit)


@pytest.mark.parametrize("name", ALL)
def test_parameter_free_jacobian_entries_relate_one_dimension(fmu, name):
    """A derivative or output that depends on a state or input through a pure number (e.g.
    der(q) = qdot, der(e) = r - x) must have that quantity's dimension: the entry has no unit.
    This is what caught the LQI integral state declared rad/s.s and read as rad/s^2."""
    system = load_any_system(name)
    md = read_model_description(str(fmu(name)))
    unit = {v.name: v.unit or "1" for v in md.modelVariables}
    rows = [unit[f"der({s.name})"] for s in system.states] + [unit[v.name] for v in system.outputs]
    z = ca.vertcat(system.x, system.u)
    cols = [unit[s.name] for s in system.states] + [unit[v.name] for v in system.inputs]
    J = ca.jacobian(ca.vertcat(system.xdot, system.y), z)
    everything = ca.vertcat(system.x, system.u, system.p)
    checked = 0
    for i in range(J.shape[0]):
        for j in range(J.shape[1]):
            e = J[i, j]
            if e.nnz() == 0 or ca.depends_on(e, everything):
                continue
            if float(ca.DM(ca.evalf(e))) == 0.0:
                continue
            assert no_rad(dim(rows[i])) == no_rad(dim(cols[j])), (name, i, j, rows[i], cols[j])
            checked += 1
    if name in plant_names() or name == "coaxial_arm_lqi":
        assert checked > 0                 # der(q) = qdot; the LQI's der(e) = r - x


@pytest.mark.parametrize("name", ["coaxial_arm_lqi", "dip_payload", "trlm_pid"])
def test_angles_and_rates_display_in_degrees(fmu, name):
    path = str(fmu(name))
    md = read_model_description(path)
    units = {u.name: u for u in md.unitDefinitions}
    for base, disp in (("rad", "deg"), ("rad/s", "deg/s")):
        if base in units:
            d = {x.name: x for x in units[base].displayUnits}
            assert math.isclose(float(d[disp].factor), 180 / math.pi)
    angles = [v for v in md.modelVariables if v.unit == "rad"]
    assert angles and all(v.displayUnit == "deg" for v in angles)
    assert validate_fmu(path) == []


def test_lqi_integral_of_a_rate_is_an_angle(fmu):
    md = read_model_description(str(fmu("coaxial_arm_lqi")))
    v = {v.name: v for v in md.modelVariables}
    assert dim(v["e[2]"].unit) == {"rad": 1} and dim(v["der(e[2])"].unit) == {"rad": 1, "s": -1}
    assert dim(v["e[1]"].unit) == {"rad": 1, "s": 1}


@pytest.mark.parametrize("name", ALL)
def test_each_type_has_its_own_value_references(fmu, name):
    md = read_model_description(str(fmu(name)))
    by_type: dict[str, set[int]] = {}
    for v in md.modelVariables:
        by_type.setdefault(v.type, set()).add(v.valueReference)
    assert sum(len(s) for s in by_type.values()) == len(md.modelVariables)  # no alias
    types = list(by_type)
    for a in range(len(types)):
        for b in range(a + 1, len(types)):
            assert not by_type[types[a]] & by_type[types[b]], (types[a], types[b])
