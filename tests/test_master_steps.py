"""A coupled run step by step: Session.start/advance/set/get/state/restore/result/reset."""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from cosim.master import MasterError, Session, load_plan

ROOT = Path(__file__).resolve().parents[1]
ENGINES = pytest.mark.parametrize("engine", ["c", "python"])


def _equal(a, b):
    assert np.array_equal(a.time, b.time)
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k], equal_nan=True), k
    assert a.events == b.events


@ENGINES
@pytest.mark.parametrize("name", ["dip_lqr_ic1", "lq_120deg_d1ms", "dip_lqr_payload_change"])
def test_advance_in_pieces_equals_one_run(fmu, name, engine):
    """Random piece sizes (1 to 40 steps), events and signals on the way: bit for bit."""
    for f in ("dip_payload", "dip_payload_lqr", "coaxial_arm", "coaxial_arm_lq_d1ms"):
        fmu(f)
    plan = load_plan(ROOT / "scenarios" / f"{name}.yaml")
    with Session(plan, engine=engine) as s:
        whole = s.run()
        assert s.start() == 0.0
        h = float(s._master.grid[1])
        rng = np.random.default_rng(7)
        times = []
        while not s.done:
            times.append(s.advance(h * int(rng.integers(1, 40))))
        assert times == sorted(times) and times[-1] == pytest.approx(plan.scenario.stop_time)
        _equal(s.result(), whole)
        assert s.result().stats["engine"] == engine
        s.reset()                              # and again, after a reset
        while not s.done:
            s.advance(h * 17)
        _equal(s.result(), whole)


@ENGINES
def test_python_lqr_policy_equals_the_lqr_fmu_loop(tmp_path, fmu, engine):
    """u_k = -K x_k written in Python (set + advance every 10 ms) against the LQR FMU run
    as a sampled (co-simulation) controller at 10 ms on the same plant."""
    plant, ctrl = fmu("dip_payload"), fmu("dip_payload_lqr")
    K = np.array(yaml.safe_load((ROOT / "controllers" / "designs" /
                                 "dip_payload_lqr.yaml").read_text())["K"][0])
    def scenario(name, ctrl_line, connections):
        f = tmp_path / f"{name}.yaml"
        f.write_text(textwrap.dedent(f"""\
            name: {name}
            stop_time: 3
            step: 1.0e-2
            components:
              plant: {{fmu: {plant}, interface: model-exchange,
                       start: {{y: 0.1, theta: 0.1, phi: -0.1}}}}
            {ctrl_line}
            solver: {{method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}}
            connections: {connections}
            record: [plant.x, plant.u]
            """))
        return f
    fsc = scenario("fmu_loop", f"  ctrl: {{fmu: {ctrl}, interface: co-simulation}}",
                   "[plant.x -> ctrl.x, ctrl.u -> plant.u]")
    psc = scenario("py_loop", "", "[]")
    ref = Session(load_plan(fsc), engine=engine).run()
    xs = [f"plant.x[{i}]" for i in range(1, 7)]
    with Session(load_plan(psc), engine=engine) as s:
        s.start()
        while not s.done:
            x = np.array([s.get(n) for n in xs])
            s.set("plant.u[1]", float(-K @ x))
            s.advance(0.01)
        res = s.result()
    assert res.stats["engine"] == engine
    # equal to the solver's tolerance: the FMU loop stops CVODE exactly at each sample (a
    # CS output feeds the plant), the Python loop's ME-only run reaches t_k by CVODE's
    # interpolation before its set restarts the solver there
    # (the policy acts before each advance: its last action is the one of t = 2.99 s, while
    # the sampled FMU also samples at the end, so the input's final record differs)
    for n in xs + ["plant.u[1]"]:
        cut = -1 if n == "plant.u[1]" else None
        np.testing.assert_allclose(res.signals[n][:cut], ref.signals[n][:cut], rtol=1e-6,
                                   atol=1e-7, err_msg=n)
    assert abs(res.signals["plant.x[2]"][-1]) < 0.01         # it balances


@ENGINES
def test_state_and_restore_repeat_a_stretch(tmp_path, fmu, engine):
    """CS-only run: a restore repeats the stretch bit for bit (no solver history); with
    ME parts the solver restarts, within its tolerance."""
    trlm = fmu("trlm")
    sc = tmp_path / "trlm_steps.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: trlm_steps
        stop_time: 1
        step: 1.0e-3
        components:
          plant: {{fmu: {trlm}, interface: co-simulation, start: {{th1: 0.2}}}}
        record: [plant.x]
        """))
    with Session(load_plan(sc), engine=engine) as s:
        s.start()
        s.advance(0.3)
        st = s.state()
        s.advance(0.2)
        first = s.result()
        x_first = s.get("plant.x[1]")
        assert s.restore(st) == pytest.approx(0.3)
        assert len(s.result().time) == 300
        s.advance(0.2)
        again = s.result()
        _equal(again, first)
        assert s.get("plant.x[1]") == x_first
        s.set("plant.u[1]", 50.0)              # an unconnected input, set mid-run
        s.advance(0.1)
        assert s.get("plant.x[1]") != pytest.approx(x_first, abs=1e-3)
    plan = load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")
    with Session(plan, engine=engine) as s:
        s.start()
        s.advance(1.0)
        st = s.state()
        s.advance(1.0)
        a = s.result().signals["plant.x[2]"].copy()
        s.restore(st)
        s.advance(1.0)
        b = s.result().signals["plant.x[2]"]
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_refusals_say_what_is_wrong(fmu):
    fmu("dip_payload")
    fmu("dip_payload_lqr")
    plan = load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")
    with Session(plan) as s:
        with pytest.raises(RuntimeError, match="call start"):
            s.advance(0.01)
        s.start()
        with pytest.raises(ValueError, match="multiple of the step 0.01 s"):
            s.advance(0.015)
        with pytest.raises(ValueError, match="driven by a connection"):
            s.set("plant.u[1]", 1.0)
        with pytest.raises(ValueError, match="only inputs and tunable parameters"):
            s.set("plant.x[1]", 1.0)
        with pytest.raises(ValueError, match="no such variable"):
            s.get("plant.nothing")
        s.set("plant.m3", 0.5)                 # a tunable parameter: an event
        assert s.get("plant.m3") == 0.5
        s.advance(6.0)
        assert s.done and s.time == pytest.approx(6.0)
        with pytest.raises(RuntimeError, match="run is over"):
            s.advance(0.01)
        assert any("set by the session" in e for _, e in s.result().events)
    _ = MasterError


def test_a_session_whose_instances_failed_to_open_starts_afresh(fmu, monkeypatch):
    """The first instantiation fails half-way (here: after the instances exist, as a full
    disk while extracting would): the Session keeps no half-opened master, and the next
    run() and start() work and equal a fresh Session's run bit for bit."""
    from cosim.master import engine
    for f in ("dip_payload", "dip_payload_lqr"):
        fmu(f)
    plan = load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")
    real_open, calls = engine.Master.open, []

    def open_then_fail(self):
        real_open(self)
        if not calls:
            calls.append(1)
            raise OSError(28, "No space left on device")
    monkeypatch.setattr(engine.Master, "open", open_then_fail)
    with Session(plan) as s:
        with pytest.raises(OSError):
            s.run()
        assert s._master is None
        again = s.run()
        s.start()
        while not s.done:
            s.advance(0.5)
        stepped = s.result()
    monkeypatch.setattr(engine.Master, "open", real_open)
    with Session(plan) as fresh:
        ref = fresh.run()
    _equal(again, ref)
    _equal(stepped, ref)


def test_a_closed_session_refuses_every_call_in_one_line(fmu):
    """After close(), advance/set/get/state/restore/result/time/reset/run/start raise one
    RuntimeError that says so (they raised AttributeError from inside before)."""
    fmu("dip_payload")
    fmu("dip_payload_lqr")
    s = Session(load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml"))
    s.start()
    s.advance(0.1)
    st = s.state()
    s.close()
    calls = [lambda: s.advance(0.01), lambda: s.set("plant.m3", 0.5), lambda: s.get("plant.m3"),
             s.state, lambda: s.restore(st), s.result, lambda: s.time, s.reset, s.run,
             s.start]
    for call in calls:
        with pytest.raises(RuntimeError, match=r"^this Session is closed .*make a new Session"):
            call()
    assert "closed" in repr(s)
    s.close()                                   # closing twice is harmless


@pytest.mark.parametrize("dt", [float("inf"), float("-inf"), float("nan"), "0.1", None])
def test_advance_refuses_a_dt_that_is_not_a_finite_number(fmu, dt):
    fmu("dip_payload")
    fmu("dip_payload_lqr")
    with Session(load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")) as s:
        s.start()
        with pytest.raises(ValueError, match=r"dt must be a finite number of seconds"):
            s.advance(dt)
        assert s.advance(0.5) == pytest.approx(0.5)    # the run goes on unharmed


def test_restore_refuses_a_state_of_an_earlier_run_or_of_another_session(fmu):
    """restore() knew a run by id() of its generator, which CPython reuses: a state of the
    previous run (its FMU states freed, here kept alive by a copy of the dict) passed.
    Each run now has a number of its own."""
    import copy
    fmu("dip_payload")
    fmu("dip_payload_lqr")
    plan = load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")
    with Session(plan) as s, Session(plan) as other:
        s.start()
        s.advance(0.5)
        kept = copy.copy(s.state())             # its "fmus" survive the run's cleanup
        for _ in range(3):                      # new runs: generators of the same size
            s.reset()
            with pytest.raises(ValueError, match="not a state of this run"):
                s.restore(kept)
        other.start()
        with pytest.raises(ValueError, match="not a state of this run"):
            other.restore(copy.copy(s.state()))
        with pytest.raises(ValueError, match="not a state of this run"):
            s.restore({"session": 1, "fmus": {}})
        # a state of this run is taken back (t returns to 0.3)
        s.advance(0.3)
        st = s.state()
        s.advance(0.4)
        assert s.restore(st) == pytest.approx(0.3)


def test_the_readme_session_snippet_runs_as_written(fmu, tmp_path, monkeypatch):
    """README.md's step-by-step block, run as written from the checkout (it raised
    'the run is over' at s.state() after its loop): the LQR balances the pendulum and
    the restored stretch is repeated."""
    import re
    fmu("dip_payload")
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(from cosim\.master import Session.*?)```", text, re.S)
    assert block, "the README's Session snippet is gone"
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    exec(compile(block.group(1), "README.md", "exec"), ns)
    s, res = ns["s"], ns["res"]
    assert s.done and res.time[-1] == pytest.approx(s.plan.scenario.stop_time)
    # balanced: the link angles end near upright (an independent sign of a working policy)
    for lab in ("plant.x[2]", "plant.x[3]"):
        assert abs(res.signals[lab][-1]) < 0.01, lab
    s.close()


def test_the_readme_gym_snippet_runs_as_written(fmu, monkeypatch):
    """README.md's Gymnasium block, as written: five random steps of the pendulum."""
    import re
    pytest.importorskip("gymnasium")
    fmu("dip_payload")
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(from cosim\.gym import ScenarioEnv.*?)```", text, re.S)
    assert block, "the README's Gymnasium snippet is gone"
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    exec(compile(block.group(1), "README.md", "exec"), ns)
    env, obs = ns["env"], ns["obs"]
    assert env.observation_space.contains(obs) and ns["info"]["time"] == pytest.approx(0.05)
    env.close()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "heavy", None])
def test_set_and_overrides_refuse_what_is_not_a_finite_number(fmu, value):
    """NaN or inf reached the FMU (which refuses it) and the session lost its run."""
    fmu("dip_payload")
    fmu("dip_payload_lqr")
    with Session(load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")) as s:
        with pytest.raises(ValueError, match=r"override plant\.m3: .*(not a finite number|is "
                           r"not a number)"):
            s.start(overrides={"plant.m3": value})
        s.start()
        s.advance(0.1)
        with pytest.raises(ValueError, match=r"set\('plant\.m3', \.\.\.\): .*not a"):
            s.set("plant.m3", value)
        assert s.advance(0.1) == pytest.approx(0.2)        # the run goes on
