"""A URDF's <limit>s on the FMU's interface: effort limits as the inputs' min/max (the joint
gets the input clamped to them), velocity limits as the rate outputs' min/max, and joint
limits as the range a start value must lie in (the FMU refuses one outside, naming the
joint, the value and the limits), FMI 2.0 and 3.0, Model Exchange and Co-Simulation."""
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from cosim.fmi import build_fmu
from cosim.modeling.multibody.urdf import from_urdf
from tests.test_urdf import JOINTS, urdf
from tests.fmu_me import MEDerivatives


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    d = tmp_path_factory.mktemp("limits")
    p = d / "arm.urdf"
    p.write_text(urdf(JOINTS))
    sys_ = from_urdf(p, name="arm_limits")
    return sys_, {2: build_fmu(sys_, d), 3: build_fmu(sys_, d / "fmi3", fmi=3)}


def test_effort_and_velocity_limits_are_the_bounds_of_inputs_and_rate_outputs(arm):
    sys_, fmus = arm
    md = {v.name: v for v in read_model_description(fmus[2]).modelVariables}
    # shoulder: continuous, no <limit>; elbow: effort 5, velocity 3; slide: 50 N, 1 m/s
    assert md["u[1]"].min is None and md["u[1]"].max is None
    assert (float(md["u[2]"].min), float(md["u[2]"].max)) == (-5.0, 5.0)
    assert (float(md["u[3]"].min), float(md["u[3]"].max)) == (-50.0, 50.0)
    assert (float(md["x[5]"].min), float(md["x[5]"].max)) == (-3.0, 3.0)     # elbow_dot
    assert (float(md["x[6]"].min), float(md["x[6]"].max)) == (-1.0, 1.0)     # slide_dot
    # positions carry no min/max: a penalty end stop lets them pass by its penetration
    assert md["elbow"].min is None and md["x[2]"].min is None
    md3 = {v.name: v for v in read_model_description(fmus[3]).modelVariables}
    assert (float(md3["u[2]"].min), float(md3["u[2]"].max)) == (-5.0, 5.0)


def test_an_effort_beyond_its_limit_acts_as_the_limit(arm):
    sys_, fmus = arm
    f = MEDerivatives(fmus[2])
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = rng.uniform(-1, 1, 6) * [1, 1, 0.1, 1, 1, 1]
        u = np.array([3.0, 40.0, -400.0])          # elbow and slide far beyond 5 N.m, 50 N
        at_limit = np.array([3.0, 5.0, -50.0])
        np.testing.assert_allclose(f(x, u), sys_.rhs(x, at_limit), rtol=1e-13, atol=1e-14)
        assert not np.allclose(sys_.rhs(x, at_limit), sys_.rhs(x, [3.0, 4.0, -40.0]))
    f.close()


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("kind", ["ModelExchange", "CoSimulation"])
@pytest.mark.parametrize("name", ["elbow", "elbow_start"])
def test_a_start_outside_the_joint_limits_is_refused(arm, fmi, kind, name):
    sys_, fmus = arm
    log = []
    with pytest.raises(Exception):
        simulate_fmu(fmus[fmi], fmi_type=kind, stop_time=0.1, start_values={name: 1.7},
                     logger=lambda *a: log.append(a[-1].decode() if isinstance(a[-1], bytes)
                                                  else str(a[-1])))
    text = " ".join(log)
    assert "elbow" in text and "1.7 rad is outside its limits [-1.5, 1.5]" in text, log
    # inside the limits the same start runs
    r = simulate_fmu(fmus[fmi], fmi_type=kind, stop_time=0.1, start_values={name: 1.4},
                     output=["elbow"])
    assert r["elbow"][0] == pytest.approx(1.4)


def test_a_scenario_check_reads_the_velocity_limits_the_fmu_declares(arm, tmp_path):
    """`metric: bound_excess` judges the recorded joint rates against the velocity limits the
    URDF gave (the rate outputs' max): the arm falls from rest at zero effort, so its slide
    and elbow rates pass 1 m/s and 3 rad/s; the excess equals the one found from the CSV and
    the limits read back from the FMU's model description by fmpy."""
    import csv
    from cosim.runner import run
    sys_, fmus = arm
    md = {v.name: v for v in read_model_description(fmus[2]).modelVariables}
    f = tmp_path / "fall.yaml"
    f.write_text(f"""name: fall
stop_time: 2
step: 1.0e-3
record_step: 1.0e-3
components:
  plant: {{fmu: {fmus[2]}, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}}
record: ["plant.x[5]", "plant.x[6]", "plant.x[4]"]
expect:
  - {{metric: bound_excess, signals: ["plant.x[5]", "plant.x[6]"], below: 1.0e-9,
     check: "the elbow and slide rates stay within the URDF's velocity limits"}}
  - {{metric: bound_excess, signals: ["plant.x[4]"], below: 1.0e-9,
     check: "the shoulder has no velocity limit: nothing to judge"}}
""")
    res = run(f)
    y5, y6 = (np.asarray(res.signals[k]) for k in ("plant.x[5]", "plant.x[6]"))
    want = max(max(np.max(np.abs(y5)) - float(md["x[5]"].max), 0.0),
               max(np.max(np.abs(y6)) - float(md["x[6]"].max), 0.0))
    rates, none = res.verdicts
    assert want > 0.1                       # it does fall past its limits
    assert rates["value"] == pytest.approx(want, rel=1e-12) and rates["holds"] is False
    assert math.isnan(none["value"]) and none["holds"] is False     # said, never a silent 0
