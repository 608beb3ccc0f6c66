"""`communication: {order: jacobi}`: every co-simulation output is sampled before any input
of the instant is set, as fmpy and libcosim step a system. dip_lqr_ic1 with both FMUs as
co-simulation components, against an independent Jacobi loop over fmpy's FMU2Slave (read
every output, set every input, step every FMU); both engines, bit-identical to each other.
Without the option the master keeps its Gauss-Seidel (dependency) order, which differs from
the Jacobi loop by one step of coupling through the controller's feedthrough."""
from __future__ import annotations

import shutil
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.master import load_plan, run_plan

STOP, STEP = 2.0, 1.0e-3

SCENARIO = """
name: {name}
stop_time: {stop}
step: {step}
record_step: 1.0e-2
components:
  plant:
    fmu: {plant}
    interface: co-simulation
    parameters: {{m3: 0.432}}
    start: {{y: 0.1, theta: 0.1, phi: -0.1}}
  ctrl: {{fmu: {ctrl}, interface: co-simulation}}
signals:
  cart_ref: {{constant: 0, unit: m}}
connections:
  - plant.x -> ctrl.x
  - cart_ref -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u]
{extra}
"""


def _plan(tmp_path, fmu, name, extra=""):
    p = tmp_path / f"{name}.yaml"
    p.write_text(textwrap.dedent(SCENARIO.format(
        name=name, stop=STOP, step=STEP, plant=fmu("dip_payload"), ctrl=fmu("dip_payload_lqr"),
        extra=extra)))
    return load_plan(p)


def _slave(path, name, tmp_path):
    md = read_model_description(str(path))
    d = extract(str(path), unzipdir=str(tmp_path / name))
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def jacobi_reference(fmu, tmp_path):
    """The plain Jacobi loop, written against fmpy only: at each communication point read
    every output, then set every input from those values, then step both FMUs."""
    (p, pv), (c, cv) = _slave(fmu("dip_payload"), "plant", tmp_path), \
        _slave(fmu("dip_payload_lqr"), "ctrl", tmp_path)
    xs = [pv[f"x[{i}]"] for i in range(1, 7)]
    cx = [cv[f"x[{i}]"] for i in range(1, 7)]
    for s in (p, c):
        s.setupExperiment(startTime=0.0, stopTime=STOP)
    p.setReal([pv["m3"], pv["y"], pv["theta"], pv["phi"]], [0.432, 0.1, 0.1, -0.1])

    def exchange():
        x, u = p.getReal(xs), c.getReal([cv["u[1]"]])
        c.setReal(cx + [cv["r[1]"]], list(x) + [0.0])
        p.setReal([pv["u[1]"]], u)
        return x, u

    for s in (p, c):
        s.enterInitializationMode()
    exchange()
    exchange()
    for s in (p, c):
        s.exitInitializationMode()
    exchange()
    n = int(round(STOP / STEP))
    grid = np.arange(n + 1) * STEP
    rows = []
    for k in range(n + 1):
        x, u = exchange()
        rows.append(list(x) + list(u))
        if k < n:
            h = grid[k + 1] - grid[k]
            for s in (p, c):
                s.doStep(currentCommunicationPoint=grid[k], communicationStepSize=h)   # raises on error
    for s in (p, c):
        s.terminate()
        s.freeInstance()
    return grid[::10], np.array(rows)[::10]


@pytest.fixture(scope="module")
def reference(fmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("jacobi")
    try:
        return jacobi_reference(fmu, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _table(res):
    return np.column_stack([res.signals[f"plant.x[{i}]"] for i in range(1, 7)]
                           + [res.signals["ctrl.u"] if "ctrl.u" in res.signals
                              else res.signals["ctrl.u[1]"]])


def test_jacobi_equals_an_fmpy_jacobi_loop_in_both_engines(tmp_path, fmu, reference):
    t_ref, ref = reference
    plan = _plan(tmp_path, fmu, "dip_cs_jacobi", "communication: {order: jacobi}")
    py = run_plan(plan, progress=False, engine="python")
    c = run_plan(plan, progress=False, engine="c")
    assert c.stats["engine"] == "c", c.stats["engine_note"]
    for k in py.signals:                                   # the engines: bit for bit
        assert np.array_equal(py.signals[k], c.signals[k]), k
    np.testing.assert_array_equal(py.time, t_ref)
    rng = np.ptp(ref, axis=0)
    dev = np.max(np.abs(_table(py) - ref), axis=0) / rng
    assert dev.max() <= 1e-12, dev


def test_gauss_seidel_stays_the_default_and_differs_by_the_coupling_step(tmp_path, fmu,
                                                                          reference):
    _, ref = reference
    gs = run_plan(_plan(tmp_path, fmu, "dip_cs_gs"), progress=False)
    dev = np.max(np.abs(_table(gs) - ref), axis=0) / np.ptp(ref, axis=0)
    assert dev.max() > 1e-4, dev      # one step of delay through u = -K x shows


def test_an_unknown_order_is_one_line(tmp_path, fmu):
    from cosim.scenario.errors import ScenarioError
    with pytest.raises(ScenarioError, match="communication.order must be one of "
                                            "gauss-seidel, jacobi, got 'parallel'"):
        _plan(tmp_path, fmu, "dip_bad", "communication: {order: parallel}")


FEEDBACK = """
name: {name}
stop_time: 0.2
step: 0.01
components:
  a: {{fmu: {fmu}, interface: co-simulation, start: {{"p_Crane.f[1]": 1.0}}}}
  b: {{fmu: {fmu}, interface: co-simulation, parameters: {{Spring_Joint.k: 0.25}}}}
connections:
  - a.p_Crane.e[1] -> b.p_Crane.f[1]
  - b.p_Crane.e[1] -> a.p_Crane.f[1]
record: ["a.p_Crane.f[1]", "b.p_Crane.f[1]"]
{extra}
"""


@pytest.fixture(scope="module")
def nodeps():
    """modelica_names (e = k f, k 2 in a, 0.25 in b) declaring no output dependencies."""
    from tests.fmi_models.c_fmu import build_c_fmu
    return build_c_fmu("modelica_names", "modelica_names_nodeps")


@pytest.mark.parametrize("engine", ["c", "python"])
def test_cs_feedthrough_assume_none_exchanges_an_undeclared_pair_as_jacobi(tmp_path, nodeps,
                                                                          engine, capsys):
    """Two CS FMUs feeding each other through outputs that declare no dependencies: by the
    standard's reading they form an algebraic loop (solved: f = 0.5 f, so 0); with
    `cs_feedthrough: assume_none` each output is sampled before the inputs of the instant are
    set, so each input takes the other's value of the previous exchange (b.f = 2 a.f of the
    step before, a.f = 0.25 b.f of the step before), and the run says so in one note."""
    from cosim.cli import main
    p = tmp_path / "pair.yaml"
    p.write_text(textwrap.dedent(FEEDBACK.format(name="pair", fmu=nodeps,
                                                 extra="solver: {cs_feedthrough: assume_none}")))
    plan = load_plan(p)
    assert plan.notes and "a.p_Crane.e[1], b.p_Crane.e[1] declare no dependencies" in \
        plan.notes[0] and "as Jacobi" in plan.notes[0]
    res = run_plan(plan, progress=False, engine=engine)
    af, bf = res.signals["a.p_Crane.f[1]"], res.signals["b.p_Crane.f[1]"]
    assert np.array_equal(bf[1:], 2.0 * af[:-1]) and np.array_equal(af[1:], 0.25 * bf[:-1])
    assert np.abs(af).max() > 0.01
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("note: ") and "assume_none" in err[0]
    p2 = tmp_path / "pair_declared.yaml"
    p2.write_text(textwrap.dedent(FEEDBACK.format(name="pair_declared", fmu=nodeps, extra="")))
    loop = run_plan(load_plan(p2), progress=False, engine=engine)
    assert np.abs(loop.signals["a.p_Crane.f[1]"]).max() < 1e-9     # the loop's solution: 0
