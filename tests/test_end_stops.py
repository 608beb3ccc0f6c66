"""End stops that hold: the URDF limits of the Panda under gravity with zero effort, and a
joint of components resting on its stop and leaving it when pulled away.

The stops are an impact (restitution) followed by a one-sided penalty contact (components
end_stop, URDF --end-stops): documented penetration bounds are checked, and the energy,
computed by pinocchio (an independent library) plus the contact springs' own, never grows.
"""
import numpy as np
import pytest

from cosim.fmi import build_fmu
from cosim.modeling.multibody import Assembly, body, effort, end_stop, revolute
from cosim.modeling.multibody.robot_data import PANDA_LOCKED, missing_reason, urdf_path
from cosim.modeling.multibody.urdf import STOP_PENETRATION, from_urdf
from tests.conftest import TEST_FMU_DIR

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def panda():
    path = urdf_path("panda")
    if path is None:
        pytest.skip(missing_reason())
    sys_ = from_urdf(path, locked=PANDA_LOCKED, end_stops=True, name="panda_end_stops")
    return path, sys_, build_fmu(sys_, TEST_FMU_DIR)


def pinocchio_energy(path, names):
    model = pin.buildModelFromUrdf(str(path))
    ids = [model.getJointId(n) for n in model.names[1:] if n.startswith("panda_finger")]
    model = pin.buildReducedModel(model, ids, pin.neutral(model))
    data = model.createData()
    assert list(model.names[1:]) == names

    def energy(q, v):
        return pin.computeKineticEnergy(model, data, q, v) + \
            pin.computePotentialEnergy(model, data, q)
    return energy


@pytest.mark.parametrize("kind", ["ModelExchange", "CoSimulation"])
def test_panda_under_gravity_stays_within_its_limits_and_loses_energy(panda, kind):
    from fmpy import simulate_fmu
    path, sys_, fmu = panda
    names = [v.name for v in sys_.states[:7]]
    par = {p.name: p.value for p in sys_.parameters}
    # no joint damping: whatever energy goes, the stops took it
    start = {f"{n}_damping": 0.0 for n in names}
    r = simulate_fmu(fmu, fmi_type=kind, stop_time=10.0, output_interval=2e-3,
                     relative_tolerance=1e-8, start_values=start,
                     output=[v.name for v in sys_.states] +
                     [f"{e.name}_count" for e in sys_.events])
    assert r["time"][-1] == pytest.approx(10.0)
    hits = sum(int(r[f"{e.name}_count"][-1]) for e in sys_.events)
    assert hits >= 2        # it falls onto its stops (else nothing here would be tested)
    q = np.column_stack([r[n] for n in names])
    v = np.column_stack([r[f"{n}_dot"] for n in names])
    lo = np.array([par[f"{n}_stop_lower"] for n in names])
    hi = np.array([par[f"{n}_stop_upper"] for n in names])
    k = np.array([par[f"{n}_stop_stiffness"] for n in names])
    # the documented bound: a load up to the effort limit penetrates at most 5 mrad
    pen = np.maximum(q - hi, lo - q)
    assert np.all(pen <= STOP_PENETRATION["revolute"]), pen.max(axis=0)
    assert pen.max() > 1e-4                # the stops are pressed, not just touched
    energy = pinocchio_energy(path, names)
    E = np.array([energy(qi, vi) for qi, vi in zip(q, v)]) + \
        0.5 * np.sum(k * np.maximum(pen, 0.0) ** 2, axis=1)
    scale = np.max(np.abs(E - E[0])) + 1.0
    assert np.max(E - E[0]) <= 1e-5 * scale, np.max(E - E[0])
    assert E[-1] < E[0] - 0.1              # the stops dissipated (impacts, contact damping)


def lever(restitution):
    a = Assembly("lever_on_stops")
    f = revolute(a.world, "hinge", axis="y")
    body(f, "bar", mass=1.0, com=(0.3, 0.0, 0.0), inertia=(0.01, 0.01, 0.01))
    effort(f.joint)
    end_stop(f.joint, lower=-0.5, upper=0.5, restitution=restitution)
    return a.build("recursive")


@pytest.mark.parametrize("kind", ["ModelExchange", "CoSimulation"])
@pytest.mark.parametrize("e", [0.0, 0.6])
def test_a_joint_rests_on_its_stop_while_pushed_and_leaves_when_pulled(kind, e):
    """Gravity (2.58 N.m at the stop) presses the lever onto its upper stop: it comes to rest there,
    penetrating the static load over the stiffness, with a few impacts and no chatter; a
    torque of -6 N.m from t = 3 s pulls it off the stop, onto the lower one."""
    from fmpy import simulate_fmu
    sys_ = lever(e)
    par = {p.name: p.value for p in sys_.parameters}
    k = par["hinge_stop_stiffness"]
    M = float(sys_.extras["mass_matrix"]([0.0], sys_.p0))
    assert M == pytest.approx(0.1, rel=1e-12)
    assert k == pytest.approx((2 * np.pi * 50) ** 2 * M, rel=1e-12)     # the documented rule
    assert par["hinge_stop_damping"] == pytest.approx(2 * np.sqrt(k * M), rel=1e-12)
    fmu = build_fmu(sys_, TEST_FMU_DIR)
    u = np.array([(0.0, 0.0), (3.0, 0.0), (3.0, -6.0), (4.0, -6.0)],
                 dtype=[("time", float), ("u[1]", float)])
    r = simulate_fmu(fmu, fmi_type=kind, stop_time=4.0, output_interval=1e-3, input=u,
                     relative_tolerance=1e-8,
                     output=["hinge", "hinge_dot", "hinge_stop_upper_count"])
    t, q, v = r["time"], r["hinge"], r["hinge_dot"]
    static = 9.81 * 0.3 * np.cos(0.5) / k      # the gravity torque on the stop, over k
    rest = (t > 2.0) & (t < 3.0)
    assert np.all(np.abs(q[rest] - (0.5 + static)) < 0.05 * static)       # held, pressed
    assert np.max(np.abs(v[rest])) < 1e-3
    assert np.max(q) < 0.5 + 2 * static                                    # penetration bound
    assert r["hinge_stop_upper_count"][-1] <= (1 if e == 0 else 20)        # no Zeno series
    leaving = (t > 3.0) & (t < 3.2)
    assert np.all(np.diff(q[leaving]) <= 0) and q[leaving][-1] < 0.4       # released at once
    # and held by the lower stop under the net 6 - 2.58 N.m
    net = 6.0 - 9.81 * 0.3 * np.cos(0.5)
    assert q[-1] == pytest.approx(-0.5 - net / k, rel=1e-3 * 0.5)


def test_panda_starts_inside_its_limits_and_refuses_a_start_outside(panda):
    """Joint 4's limits [-3.0718, -0.0698] exclude the URDF's 0: it starts at their
    mid-point; a start of 0 is refused when the FMU is loaded, naming joint, value, limits."""
    from fmpy import simulate_fmu
    path, sys_, fmu = panda
    starts = {v.name: v.start for v in sys_.states}
    assert starts["panda_joint4"] == pytest.approx((-3.0718 - 0.0698) / 2, rel=1e-15)
    assert all(starts[f"panda_joint{k}"] == 0.0 for k in (1, 2, 3, 5, 6, 7))
    log = []
    with pytest.raises(Exception):
        simulate_fmu(fmu, stop_time=0.1, start_values={"panda_joint4": 0.0},
                     logger=lambda *a: log.append(str(a[-1])))
    assert any("panda_joint4 = 0 rad is outside its limits [-3.0718, -0.0698]" in m
               for m in log), log
