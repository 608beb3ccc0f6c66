"""Gradients of scenario measures (cosim/master/sensitivity.py, gradient.py) against
independent answers: central differences of whole runs (the compiled kernel, another
engine than the sensitivities' Python one) and the bouncing ball's analytic derivative.

Step sizes: the runs on both sides use rtol 1e-12 (atol 1e-14), the differences
h = 1e-4 max(|p|, 0.01) (1e-3 max(|p|, 0.01) for the stiff coaxial loop, whose
run-to-run noise is larger), so
that their truncation (h^2) and noise (rtol / h) stay below 1e-7 relative.
"""
from __future__ import annotations

import dataclasses
import io
import math
import re
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.master import Session, load_plan
from cosim.master.gradient import check_measure, value_of
from cosim.master.sensitivity import GradientError, SensitivityRun, resolve_wrt
from tests.master_models import bouncing_ball, build

ROOT = Path(__file__).resolve().parents[1]
TIGHT = dict(rtol=1e-12, atol=1e-14)


def _tight(plan, rtol=1e-12, atol=1e-14):
    plan.scenario.solver = dataclasses.replace(plan.scenario.solver, rtol=rtol, atol=atol)
    return plan


def _central(session, spec, names, values, hrel):
    spec = check_measure("m", spec)
    out = {}
    for w, p0 in zip(names, values):
        h = hrel * max(abs(p0), 1e-2)
        a = value_of(spec, session.run({w: p0 + h}))
        b = value_of(spec, session.run({w: p0 - h}))
        out[w] = (a - b) / (2 * h)
    return out


def _check_against_differences(plan, spec, names, hrel=1e-4, floor=0.0, engine="python"):
    """The gradient and central differences agree to 1e-5 relative per column (columns
    smaller than `floor` times the largest: relative to that floor). engine "python": the
    sensitivities on the Python loop and pass; "c": on kernel.c's loop with senslin.c."""
    with Session(plan, engine=engine) as s:
        G = s.gradient(spec, names)
        values = [G.at[w] for w in names]
    if engine == "c":
        assert G.stats["loop"] == "kernel" and G.stats["newton"] == "block", G.stats
    with Session(plan) as s:              # the compiled kernel: an independent engine
        fd = _central(s, spec, names, values, hrel)
    big = max(abs(v) for v in fd.values())
    for w in names:
        ref = max(abs(fd[w]), floor * big)
        assert abs(G.grad[w] - fd[w]) <= 1e-5 * ref, (w, G.grad[w], fd[w])
    assert all(G.grad[w] != 0 for w in names)
    return G


DIP_F = {"metric": "sum_sq", "signals": ["plant.x[1]", "plant.x[2]", "plant.x[3]"],
         "window": [0, 5], "scale": 1000}


ENGINES = pytest.mark.parametrize("engine", ["python", "c"])


@ENGINES
def test_dip_lqr_ic1_F_against_the_six_gains_and_m3(engine):
    plan = _tight(load_plan(ROOT / "scenarios/dip_lqr_ic1.yaml"))
    names = [f"ctrl.K[1,{i}]" for i in range(1, 7)] + ["plant.m3"]
    G = _check_against_differences(plan, DIP_F, names, engine=engine)
    assert G.how["plant.m3"] == "exact" and G.unit == "m^2"
    # seed 000's F of this run (an independent formula: numpy on the plain run)
    with Session(plan) as s:
        r = s.run()
    t = r.time
    F = 1000 * sum(np.sum(r.signals[f"plant.x[{i}]"][t <= 5 + 1e-9] ** 2) for i in (1, 2, 3))
    assert G.value == pytest.approx(F, rel=1e-8)


@ENGINES
def test_trlm_pid_step_itae_against_the_nine_gains(engine):
    plan = _tight(load_plan(ROOT / "scenarios/trlm_pid_step.yaml"))
    names = [f"ctrl.{k}[{i}]" for i in (1, 2, 3) for k in ("Kp", "Ki", "Kd")]
    spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
            "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
    G = _check_against_differences(plan, spec, names, engine=engine)
    assert G.unit == "rad.s^2"


def test_lqi_120deg_wheel_speed_ise_against_the_lqi_gains(engine="c"):
    """All 30 gains; the pulse's edges are time events (breakpoints) on the way (on
    kernel.c's loop: handed back to Python, as in a plain run; the Python engine's pass,
    30 columns at rtol 1e-12, takes half a minute: dip and trlm check it)."""
    plan = _tight(load_plan(ROOT / "scenarios/lqi_120deg.yaml"))
    names = [f"ctrl.K[{i},{j}]" for i in (1, 2, 3) for j in range(1, 11)]
    spec = {"metric": "ise", "signals": ["plant.phi_dot"], "reference": "wheel_speed_ref"}
    G = _check_against_differences(plan, spec, names, hrel=1e-3, floor=1e-3, engine=engine)
    assert G.stats["events"] > 0


def _trlm_cs(tmp_path):
    p = tmp_path / "trlm_cs.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: trlm_cs
        stop_time: 1.0
        step: 1.0e-3
        record_step: 1.0e-2
        components:
          plant: {{fmu: {ROOT / 'fmus/trlm.fmu'}, interface: model-exchange,
                  start: {{th1: {{value: 45, unit: deg}}, th2: {{value: 90, unit: deg}},
                          th3: {{value: -90, unit: deg}}}}}}
          ctrl: {{fmu: {ROOT / 'fmus/trlm_pid.fmu'}, interface: co-simulation, step: 1.0e-3,
                 start: {{sample_period: 1.0e-3}}}}
        solver: {{method: cvode-bdf, rtol: 1.0e-12, atol: 1.0e-14}}
        signals:
          setpoint: {{constant: [90, 30, 30], unit: deg}}
        connections:
          - plant.x -> ctrl.x
          - setpoint -> ctrl.r
          - ctrl.u -> plant.u
        record: [plant.x, ctrl.u, setpoint]
        """))
    return load_plan(p)


def test_a_sampled_cs_controller_beside_an_me_plant(tmp_path):
    plan = _trlm_cs(tmp_path)
    spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
            "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
    G = _check_against_differences(plan, spec, ["ctrl.Kp[1]", "ctrl.Kd[2]", "plant.m3",
                                                "plant.th1"])
    assert G.how["ctrl.Kp[1]"].startswith("discrete chain rule")
    assert G.how["plant.th1"] == "initial condition"


@ENGINES
def test_bouncing_ball_against_the_analytic_derivatives(tmp_path, engine):
    """h(t) after k bounces: flights of 2 e^k v1 / g from t1 = sqrt(2 h0 / g); the
    derivatives in e, g and h0 by hand (below), through four state events (on kernel.c's
    loop, each handed back to Python: the saltation there)."""
    p = tmp_path / "ball.yaml"
    p.write_text(f"name: ball\nstop_time: 2.1\nstep: 0.01\ncomponents:\n"
                 f"  ball: {{fmu: {build('bouncing_ball')}}}\n"
                 "solver: {rtol: 1.0e-12, atol: 1.0e-12}\nrecord: [\"ball.x[1]\"]\n")
    r = SensitivityRun(load_plan(p), ["ball.e", "ball.g", "ball.h"], engine=engine).run()
    assert r.stats["loop"] == ("kernel" if engine == "c" else "python")
    hits = [t for t, what in r.events if what.startswith("state event")]
    assert len(hits) >= 4
    E, G, H0 = bouncing_ball.E, bouncing_ball.G, bouncing_ball.H0
    for i, t in enumerate(r.time):
        if min(abs(t - x) for x in bouncing_ball.impact_times(6)) < 1e-6:
            continue
        h, de, dg, dh0 = _ball(t, E, G, H0)
        assert r.signals["ball.x[1]"][i] == pytest.approx(h, abs=1e-9)
        assert r.d("ball.x[1]", "ball.e")[i] == pytest.approx(de, abs=1e-7)
        assert r.d("ball.x[1]", "ball.g")[i] == pytest.approx(dg, abs=1e-7)
        assert r.d("ball.x[1]", "ball.h")[i] == pytest.approx(dh0, abs=1e-6)
    assert np.ptp(r.d("ball.x[1]", "ball.e")) > 1.0       # the derivatives move


def _ball(t, e, g, h0):
    """h and dh/de, dh/dg, dh/dh0 of the bouncing ball at t (by hand)."""
    v1 = math.sqrt(2 * g * h0)
    t1 = v1 / g
    if t < t1:
        return h0 - g * t * t / 2, 0.0, -t * t / 2, 1.0
    tk, dt_e, dt_g, dt_h = t1, 0.0, -v1 / (2 * g * g), 1 / math.sqrt(2 * g * h0)
    k = 1
    while True:
        V = e ** k * v1
        dV_e, dV_g, dV_h = k * e ** (k - 1) * v1, V / (2 * g), V / (2 * h0)
        if t < tk + 2 * V / g:
            break
        dt_e += 2 * dV_e / g
        dt_g += 2 * dV_g / g - 2 * V / g ** 2
        dt_h += 2 * dV_h / g
        tk += 2 * V / g
        k += 1
    tau = t - tk
    h = V * tau - g * tau * tau / 2
    w = V - g * tau                       # dh/dtau
    return h, dV_e * tau - w * dt_e, dV_g * tau - tau * tau / 2 - w * dt_g, dV_h * tau - w * dt_h


def test_a_parameter_nothing_depends_on_gets_exactly_zero():
    """The LQR's sample period enters only its sampled (CS) law, not the continuous one."""
    plan = load_plan(ROOT / "scenarios/dip_lqr_ic1.yaml")
    r = SensitivityRun(plan, ["ctrl.sample_period", "ctrl.K[1,1]"]).run()
    for lab in r.sens:
        assert np.all(r.d(lab, "ctrl.sample_period") == 0.0), lab
    assert np.any(r.d("plant.x[1]", "ctrl.K[1,1]") != 0.0)
    with Session(plan) as s:
        G = s.gradient(DIP_F, "ctrl.sample_period,ctrl.K[1,1]")
    assert G.grad["ctrl.sample_period"] == 0.0 and G.grad["ctrl.K[1,1]"] != 0.0


def _foreign(tmp_path, src: Path, directional: bool) -> Path:
    """A copy of one of our FMUs as a foreign tool would ship it: no parameter derivatives
    (the VendorAnnotations entry removed) and, unless `directional`, no
    fmi2GetDirectionalDerivative."""
    out = tmp_path / (src.stem + ("_foreign" if directional else "_nodd") + ".fmu")
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(out, "w") as zo:
        for item in zi.infolist():
            data = zi.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = re.sub(r'\s*<Tool name="cosim.sensitivity">.*?</Tool>', "",
                              data.decode(), flags=re.S)
                if not directional:
                    text = text.replace('providesDirectionalDerivative="true"',
                                        'providesDirectionalDerivative="false"')
                data = text.encode()
            zo.writestr(item, data)
    return out


def _dip_with(tmp_path, ctrl: Path):
    text = (ROOT / "scenarios/dip_lqr_ic1.yaml").read_text()
    text = text.replace("ctrl: {fmu: dip_payload_lqr,", f"ctrl: {{fmu: {ctrl},")
    text = text.replace("plant:\n    fmu: dip_payload", f"plant:\n    fmu: {ROOT / 'fmus/dip_payload.fmu'}")
    p = tmp_path / "dip_lqr_ic1.yaml"
    p.write_text(text)
    return load_plan(p)


def test_a_foreign_fmu_parameter_is_differenced_at_fixed_state(tmp_path):
    plan = _tight(_dip_with(tmp_path, _foreign(tmp_path, ROOT / "fmus/dip_payload_lqr.fmu", True)))
    G = _check_against_differences(plan, DIP_F, ["ctrl.K[1,1]", "ctrl.K[1,4]", "plant.m3"])
    assert G.how["ctrl.K[1,1]"] == "differences at fixed state"
    assert G.how["plant.m3"] == "exact"
    assert any("central differences at fixed state" in n for n in G.notes)


def test_a_foreign_fmu_without_directional_derivatives_falls_back_to_whole_runs(tmp_path):
    plan = _dip_with(tmp_path, _foreign(tmp_path, ROOT / "fmus/dip_payload_lqr.fmu", False))
    with Session(plan) as s:
        G = s.gradient(DIP_F, ["ctrl.K[1,1]"])
        assert "central differences of whole runs" in G.how["ctrl.K[1,1]"]
        assert any("no fmi2GetDirectionalDerivative" in n for n in G.notes)
        with pytest.raises(GradientError, match="no fmi2GetDirectionalDerivative"):
            s.gradient(DIP_F, ["ctrl.K[1,1]"], differences="never")
    # the fallback's answer is the derivative (to its own step's accuracy, sqrt(rtol))
    with Session(_tight(load_plan(ROOT / "scenarios/dip_lqr_ic1.yaml"))) as s:
        exact = s.gradient(DIP_F, ["ctrl.K[1,1]"]).grad["ctrl.K[1,1]"]
    assert G.grad["ctrl.K[1,1]"] == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("names, match", [
    (["plant.x[1]"], "is an output"),
    (["plant.nope"], "has no variable"),
    (["ctrl.K[1,1]", "ctrl.K[1,1]"], "named twice"),
    (["m3"], "not component.variable"),
])
def test_bad_wrt_is_one_line(names, match):
    plan = load_plan(ROOT / "scenarios/dip_lqr_ic1.yaml")
    with pytest.raises(GradientError, match=match) as e:
        resolve_wrt(plan, names)
    assert "\n" not in str(e.value)


def test_a_fixed_parameter_of_a_foreign_fmu_is_not_tunable(tmp_path):
    plan = _dip_with(tmp_path, _foreign(tmp_path, ROOT / "fmus/dip_payload_lqr.fmu", True))
    with pytest.raises(GradientError, match="not tunable"):
        resolve_wrt(plan, ["ctrl.sample_period"])


def test_settling_time_is_not_differentiable_and_a_smooth_measure_is_named():
    with pytest.raises(GradientError, match="settling_time is not differentiable.*itae"):
        check_measure("ts", {"metric": "settling_time", "signals": ["plant.x[1]"]})


def test_an_algebraic_loop_by_the_implicit_function_theorem(tmp_path):
    """lag_d under a feedthrough affine controller (the loop of test_master_loops): y = x +
    d u, u = a y + b r, x' = (-x + u)/tau, so x(t) = xs + (x0 - xs) exp(-lam t) with
    lam = (1 - a d - a) / (tau (1 - a d)), xs = b r / (tau (1 - a d) lam). Its derivatives
    in a, d, b and x0: central differences of that closed form (h = 1e-6)."""
    p = tmp_path / "me_loop.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: me_loop
        stop_time: 2
        step: 0.01
        components:
          plant: {{fmu: {build("lag_d")}, interface: model-exchange, start: {{d: 0.4}}}}
          ctrl: {{fmu: {build("affine")}, interface: model-exchange, start: {{a: -1.5, b: 1.0}}}}
        signals:
          r: {{constant: 0.3}}
        connections: [plant.y -> ctrl.u, r -> ctrl.v, ctrl.y -> plant.u]
        solver: {{rtol: 1.0e-12, atol: 1.0e-14}}
        record: [plant.x, plant.y, ctrl.y]
        """))
    r = SensitivityRun(load_plan(p), ["ctrl.a", "plant.d", "ctrl.b", "plant.x"]).run()

    def x_of(t, a=-1.5, d=0.4, b=1.0, x0=1.0, tau=0.5, ref=0.3):
        lam = (1 - a * d - a) / (tau * (1 - a * d))
        xs = b * ref / (tau * (1 - a * d)) / lam
        return xs + (x0 - xs) * np.exp(-lam * t)
    assert np.max(np.abs(r.signals["plant.x"] - x_of(r.time))) < 1e-9
    for name, kw in [("ctrl.a", "a"), ("plant.d", "d"), ("ctrl.b", "b"), ("plant.x", "x0")]:
        h = 1e-6
        ana = (x_of(r.time, **{kw: x_of.__defaults__[["a", "d", "b", "x0"].index(kw)] + h})
               - x_of(r.time, **{kw: x_of.__defaults__[["a", "d", "b", "x0"].index(kw)] - h})) / (2 * h)
        assert np.max(np.abs(r.d("plant.x", name) - ana)) < 1e-8 * max(1.0, np.max(np.abs(ana))), name
        assert np.max(np.abs(ana)) > 0.05


def test_seed000_F_against_the_anfis_scaling_gains():
    """The GA's cost term (untuned ANFIS FMU, gains overridden) from (0.1, 0.1, -0.1)."""
    from controllers import dip_payload_anfis_tuned as tuned
    from cosim.batch.optimise import _plan_from_text
    plan = _tight(_plan_from_text(str(ROOT / "controllers/dip_payload_anfis_tuned.py"),
                                  tuned.tuning_scenario(tuned.COST_POINTS[0])))
    spec = tuned.problem().measures["F"]
    G = _check_against_differences(plan, spec, ["ctrl.Ke", "ctrl.Kec", "ctrl.Ku"])
    assert G.value == pytest.approx(4783.42041467, rel=1e-6)   # the design's F, untuned


def _trlm3(tmp_path, fmu3, stop=2.0):
    """trlm_pid_step with the FMI 3.0 builds of the plant and the PID (arrays: x, u, Kp ...)."""
    text = (ROOT / "scenarios/trlm_pid_step.yaml").read_text()
    text = text.replace("fmu: trlm_pid\n", f"fmu: {fmu3('trlm_pid')}\n")
    text = text.replace("fmu: trlm\n", f"fmu: {fmu3('trlm')}\n")
    text = text.replace("stop_time: 6\n", f"stop_time: {stop}\n")
    p = tmp_path / "trlm_pid_step.yaml"
    p.write_text(text)
    return p


@ENGINES
def test_fmi3_components_against_central_differences_and_their_2_0_twins(tmp_path, fmu3,
                                                                        engine):
    """FMI 3.0 model exchange through fmi3GetDirectionalDerivative (array elements as seeds
    and sensitivities, parameters as knowns: the cosim.sensitivity Annotation): gains,
    a plant parameter and a start value, against central differences of whole 3.0 runs and
    the gradient of the same scenario on the 2.0 FMUs. engine "c": senslin.c's pass on
    kernel.c's loop; "python": the Python pass."""
    spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
            "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
    names = ["ctrl.Kp[1]", "ctrl.Ki[2]", "ctrl.Kd[3]", "plant.m3", "plant.th2"]
    plan = _tight(load_plan(_trlm3(tmp_path, fmu3)))
    with Session(plan, engine=engine) as s:
        G = s.gradient(spec, names)
        values = [G.at[w] for w in names]
    assert G.stats["loop"] == ("kernel" if engine == "c" else "python")
    with Session(plan) as s:
        fd = _central(s, spec, names, values, 1e-4)
    assert G.how == {**{n: "exact" for n in names[:4]}, "plant.th2": "initial condition"}
    for w in names:
        assert abs(G.grad[w] - fd[w]) <= 1e-5 * abs(fd[w]), (w, G.grad[w], fd[w])
    twin = _tight(load_plan(ROOT / "scenarios/trlm_pid_step.yaml"))
    twin.scenario.stop_time = 2.0
    with Session(twin) as s:
        G2 = s.gradient(spec, names)
    for w in names:
        assert G.grad[w] == pytest.approx(G2.grad[w], rel=1e-8), w


def test_a_sampled_fmi3_cs_controller_beside_an_fmi3_me_plant(tmp_path, fmu3):
    """The discrete chain rule over FMI 3.0 co-simulation (its shadow states through
    fmi3GetFMUState/fmi3DoStep) beside 3.0 model exchange: central differences of whole
    3.0 runs and the same scenario on the 2.0 FMUs."""
    plan2 = _trlm_cs(tmp_path)
    text = (tmp_path / "trlm_cs.yaml").read_text()
    text = text.replace(str(ROOT / "fmus/trlm.fmu"), str(fmu3("trlm")))
    text = text.replace(str(ROOT / "fmus/trlm_pid.fmu"), str(fmu3("trlm_pid")))
    d = tmp_path / "fmi3"
    d.mkdir()
    (d / "trlm_cs.yaml").write_text(text)
    plan = load_plan(d / "trlm_cs.yaml")
    spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
            "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
    names = ["ctrl.Kp[1]", "ctrl.Kd[2]", "plant.m3"]
    G = _check_against_differences(plan, spec, names)
    assert G.how["ctrl.Kp[1]"].startswith("discrete chain rule")
    with Session(plan2) as s:
        G2 = s.gradient(spec, names)
    for w in names:
        assert G.grad[w] == pytest.approx(G2.grad[w], rel=1e-7), w


def test_the_block_newton_solver_gives_the_dense_solvers_gradient(monkeypatch):
    """senslin.c's block-by-block Newton solves against SUNDIALS' dense solver over the
    whole augmented system (the fallback where the solver's tables are not the expected
    ones), both at rtol 1e-12: the same gradient to 1e-8 of its largest entry (the two
    factorisations round differently, which moves the Newton iterates and the steps a
    little; at the scenario's rtol 1e-7 they differ by 3e-7, within that tolerance)."""
    from cosim.master import senslin
    plan = _tight(load_plan(ROOT / "scenarios/trlm_pid_step.yaml"))
    plan.scenario.stop_time = 2.0
    spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
            "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
    names = ["ctrl.Kp[1]", "ctrl.Ki[2]", "ctrl.Kd[3]", "plant.m3"]
    out = {}
    for block in (True, False):
        monkeypatch.setattr(senslin, "BLOCK_SOLVER", block)
        with Session(plan) as s:
            G = s.gradient(spec, names)
        assert G.stats["newton"] == ("block" if block else "dense")
        out[block] = G
    big = max(abs(v) for v in out[False].grad.values())      # Ki[2] is 2000x smaller
    for w in names:
        assert abs(out[True].grad[w] - out[False].grad[w]) <= 1e-8 * big, w
        assert out[True].grad[w] != 0


@pytest.mark.parametrize("scenario", ["dip_lqr_ic1", "trlm_pid_step"])
def test_the_fmus_jacobians_give_the_directional_calls_gradient(monkeypatch, scenario):
    """Our FMUs' cosimGetJacobian (one call per operation and pass, the exact J_x in the
    Newton matrix, a step's Newton iterations on its predictor's Jacobians) against the
    directional call per column and the differenced J_x, both at rtol 1e-12: the same
    gradient to 1e-8 of its largest entry."""
    from cosim.master import senslin
    plan = _tight(load_plan(ROOT / f"scenarios/{scenario}.yaml"))
    plan.scenario.stop_time = 2.0
    if scenario == "dip_lqr_ic1":
        spec, names = DIP_F, [f"ctrl.K[1,{i}]" for i in range(1, 7)] + ["plant.m3"]
    else:
        spec = {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
                "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}
        names = [f"ctrl.{k}[{i}]" for i in (1, 2, 3) for k in ("Kp", "Ki", "Kd")]
    out = {}
    for jac in (2, 0):
        monkeypatch.setattr(senslin, "JACOBIAN_FROM", jac)
        with Session(plan) as s:
            G = s.gradient(spec, names)
            run = s._sens[1]
            assert run.clin.jacobians == (2 if jac else 0)
            assert run.crhs.exact == run.crhs.reuse == (1 if jac else 0)
        out[jac] = G
    big = max(abs(v) for v in out[0].grad.values())
    for w in names:
        assert abs(out[2].grad[w] - out[0].grad[w]) <= 1e-8 * big, w
        assert out[2].grad[w] != 0


def test_a_gradient_costs_a_few_runs():
    """bench/gradient_cost.py's ratios, bounded (this thread's CPU time, best of 5
    interleaved rounds, so that a loaded machine's waiting is left out): the 6-gain
    gradient of dip_lqr_ic1 and the 9-gain one of trlm_pid_step against one kernel run
    (bench/gradient_cost.py: 4.2x and 7.4x, 5.1x and 13.3x before the FMUs' Jacobians;
    central differences cost 13.5x and 20x)."""
    import time
    cases = {"dip_lqr_ic1": (DIP_F, [f"ctrl.K[1,{i}]" for i in range(1, 7)], 6.0),
             "trlm_pid_step": ({"metric": "itae",
                                "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
                                "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]},
                               [f"ctrl.{k}[{i}]" for i in (1, 2, 3) for k in ("Kp", "Ki", "Kd")],
                               11.0)}
    for name, (spec, names, bound) in cases.items():
        with Session(load_plan(ROOT / f"scenarios/{name}.yaml")) as s:
            s.gradient(spec, names)
            s.run()
            best = {"run": math.inf, "gradient": math.inf}
            for _ in range(5):
                for key, fn in (("run", s.run), ("gradient", lambda: s.gradient(spec, names))):
                    c0 = time.thread_time()
                    fn()
                    best[key] = min(best[key], time.thread_time() - c0)
        assert best["gradient"] <= bound * best["run"], (name, best)


def test_a_compound_signal_unit_is_bracketed_in_the_measure_unit():
    """rad/s squared is (rad/s)^2, not rad/s^2 (an angular acceleration); a plain unit
    needs no brackets."""
    from cosim.master.gradient import measure_unit
    u = {"w": "rad/s", "m": "N.m", "x": "rad"}
    assert measure_unit({"metric": "ise", "signals": ["w"]}, u) == "(rad/s)^2.s"
    assert measure_unit({"metric": "itae", "signals": ["w"]}, u) == "(rad/s).s^2"
    assert measure_unit({"metric": "sum_sq", "signals": ["m"]}, u) == "(N.m)^2"
    assert measure_unit({"metric": "iae", "signals": ["m"]}, u) == "N.m.s"
    assert measure_unit({"metric": "ise", "signals": ["x"]}, u) == "rad^2.s"
