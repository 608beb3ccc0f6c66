"""A URDF robot (UR5 from example-robot-data) holding a pose under PD + gravity compensation,
the controller generated from the same model: its gravity torques against pinocchio, and the
closed loop of the two FMUs run by the master."""
import numpy as np
import pytest

from cosim.control.laws import pd_gravity_compensation
from cosim.fmi import build_fmu
from cosim.modeling.multibody.robot_data import missing_reason, urdf_path
from cosim.modeling.multibody.urdf import from_urdf

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def ur5():
    path = urdf_path("ur5")
    if path is None:
        pytest.skip(missing_reason())
    plant = from_urdf(path)
    ctrl = pd_gravity_compensation("ur5_pd_gravity", "PD + gravity compensation of the UR5",
                                   plant, Kp=200.0, Kd=40.0)
    return path, plant, ctrl


def test_gravity_compensation_equals_pinocchio(ur5):
    """At rest on the set-point the command is exactly the gravity torque g(q)."""
    path, plant, ctrl = ur5
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert list(model.names[1:]) == [v.name for v in plant.states[:6]]
    rng = np.random.default_rng(8)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        u = ctrl.output([], np.r_[q, np.zeros(6), q])    # inputs x[1..12], r[1..6]
        g = pin.computeGeneralizedGravity(model, data, q)
        assert np.max(np.abs(u - g)) <= 1e-9 * np.max(np.abs(g))


def test_ur5_holds_a_pose_in_co_simulation(ur5, tmp_path):
    from cosim.runner import run
    _, plant, ctrl = ur5
    from tests.conftest import TEST_FMU_DIR   # rebuilt only when their content changes
    pf, cf = build_fmu(plant, TEST_FMU_DIR), build_fmu(ctrl, TEST_FMU_DIR)
    pose = [0.3, -1.2, 1.0, -0.5, 0.4, 0.2]
    start = [0.0, -1.0, 0.8, -0.3, 0.2, 0.0]
    names = [v.name for v in plant.states[:6]]
    refs = "\n".join(f"  r{i}: {{constant: {v}, unit: rad}}" for i, v in enumerate(pose, 1))
    conns = "\n".join(f"  - r{i} -> ctrl.r[{i}]" for i in range(1, 7))
    starts = ", ".join(f"{n}: {{value: {v}, unit: rad}}" for n, v in zip(names, start))
    scenario = tmp_path / "ur5_hold.yaml"
    scenario.write_text(f"""name: ur5_hold
description: UR5 from URDF, PD + gravity compensation, moves to and holds a pose.
stop_time: 3
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {{fmu: {pf}, interface: model-exchange, start: {{{starts}}}}}
  ctrl: {{fmu: {cf}, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}}
signals:
{refs}
connections:
  - plant.x -> ctrl.x
{conns}
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u]
""")
    res = run(scenario, analyse=False)
    assert res.failure is None and res.diverged_at is None
    final = np.array([res.signals[f"plant.x[{i}]"][-1] for i in range(1, 7)])
    assert np.max(np.abs(final - pose)) < 1e-4          # PD + exact g: no steady-state error
    first = np.array([res.signals[f"plant.x[{i}]"][0] for i in range(1, 7)])
    np.testing.assert_allclose(first, start)
