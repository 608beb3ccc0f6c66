"""The scenario as a Gymnasium environment (cosim.gym) over Session's step API."""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from cosim.scenario.errors import ScenarioError

gymnasium = pytest.importorskip("gymnasium", reason="gymnasium is in requirements.lock")
from cosim.gym import ScenarioEnv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "gym" / "dip_balance.yaml"
K = np.array(yaml.safe_load((ROOT / "controllers" / "designs" /
                             "dip_payload_lqr.yaml").read_text())["K"][0])


@pytest.fixture
def env(fmu):
    fmu("dip_payload")
    e = ScenarioEnv(SCENARIO)
    yield e
    e.close()


def test_gymnasium_accepts_the_environment(env):
    from gymnasium.utils.env_checker import check_env
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # advice on unbounded/unnormalised boxes
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (6,) and env.action_space.shape == (1,)


def test_lqr_policy_balances_and_the_reward_is_the_quadratic_measure(env):
    obs, info = env.reset(seed=0)
    total, steps, w = 0.0, 0, np.array([1, 10, 10, 0, 0, 0])
    while True:
        u = float(np.clip(-K @ obs, -100, 100))
        obs, r, term, trunc, info = env.step([u])
        # the measure, recomputed from what the agent sees (and the force it applied)
        want = -0.01 * (float(w @ obs ** 2) + 1e-4 * env.session.get("plant.u[1]") ** 2)
        assert r == pytest.approx(want, rel=1e-12, abs=1e-15)
        total, steps = total + r, steps + 1
        assert not term
        if trunc:
            break
    assert steps == 500 and info["time"] == pytest.approx(5.0)
    assert np.all(np.abs(obs[:3]) < 1e-3)               # balanced at the end
    # the same episode through the session directly: the environment adds nothing
    s = env.session
    s.start()
    while not s.done:
        x = np.array([s.get(f"plant.x[{i}]") for i in range(1, 7)])
        s.set("plant.u[1]", float(np.clip(-K @ x, -100, 100)))
        s.advance(0.01)
    assert s.get("plant.x[2]") == obs[1]


def test_without_control_the_pendulum_falls_and_the_episode_ends(env):
    env.reset()
    for n in range(1, 500):
        obs, r, term, trunc, info = env.step([0.0])
        if term:
            break
    assert term and not trunc and 0.2 < info["time"] < 5
    assert max(abs(obs[1]), abs(obs[2])) > 0.5


def test_bad_gym_sections_name_the_line(tmp_path, fmu):
    fmu("dip_payload")
    text = SCENARIO.read_text()
    cases = [
        ('low: -100, high: 100', 'low: 100, high: -100', "must be above low"),
        ("step: 1.0e-2                          #", "step: 1.5e-2  #", "whole multiple of step"),
        ('name: "plant.u[1]"', 'name: "plant.m3"', "an action sets an unconnected input"),
        ("observations: [plant.x]", "observations: [plant.nothing]", "no variable"),
    ]
    for old, new, msg in cases:
        assert old in text, old
        f = tmp_path / "dip_balance.yaml"
        f.write_text(text.replace(old, new, 1))
        with pytest.raises(ScenarioError, match=re.escape(msg)) as e:
            ScenarioEnv(f)
        assert re.search(r"dip_balance\.yaml:\d+: ", str(e.value)), str(e.value)


@pytest.mark.parametrize("action, words", [
    ([], r"got shape \(0,\)"),                   # empty: no input was set, and it ran on
    ([1.0, 2.0], r"got shape \(2,\)"),            # the second value was dropped by zip()
    ([[1.0]], r"got shape \(1, 1\)"),
    (["push"], r"got \['push'\]"),
    ([float("nan")], r"finite; got \[nan\]"),
])
def test_a_wrong_action_is_refused_and_the_episode_is_unharmed(env, action, words):
    env.reset()
    t0 = env.session.time
    with pytest.raises(ValueError, match=r"step\(action\): an action is 1 number \(plant\.u\[1\]\)"
                       r", shape \(1,\).*" + words):
        env.step(action)
    assert env.session.time == t0                 # nothing was advanced
    obs, *_ = env.step(np.array([0.0]))           # the right shape still works
    assert env.session.time == pytest.approx(t0 + 0.01)
    env.step(0.0)                                 # a scalar for a one-input action space
    # the action is set as given (clipped to its bounds), read back from the FMU
    env.step([250.0])
    assert env.session.get("plant.u[1]") == 100.0


def test_unknown_reset_options_are_refused(env):
    with pytest.raises(ValueError, match=r"unknown option 'overides' \(the options are: overrides\)"):
        env.reset(options={"overides": {"plant.theta": 0.1}})
    with pytest.raises(ValueError, match=r"a dict with the key 'overrides', got list"):
        env.reset(options=[("plant.theta", 0.1)])
    obs, _ = env.reset(options={"overrides": {"plant.theta": 0.1}})
    assert obs[1] == pytest.approx(0.1)           # a known option still applies


def test_step_before_reset_after_the_end_and_after_close_say_what_to_do(fmu):
    fmu("dip_payload")
    e = ScenarioEnv(SCENARIO)
    with pytest.raises(RuntimeError, match=r"no episode started: call reset\(\) first"):
        e.step([0.0])
    e.reset()
    e.session.advance(5.0)                        # to stop_time
    with pytest.raises(RuntimeError, match=r"the episode is over .*call reset\(\)"):
        e.step([0.0])
    e.close()
    for call in (lambda: e.step([0.0]), e.reset):
        with pytest.raises(RuntimeError, match=r"the environment is closed .*new ScenarioEnv"):
            call()
    e.close()                                     # twice is harmless


@pytest.mark.parametrize("overrides, words", [
    ("plant.theta=0.1", r"overrides: give \{'comp.var': value\} or \[\(var, value\), \.\.\.\], not str"),
    ([("plant.theta",)], r"overrides: each item is a pair \(variable, value\)"),
    ({"plant.theta": float("nan")}, r"override plant\.theta: nan is not a finite number"),
    ({"plant.nothing": 0.1}, r"'plant\.nothing': no such variable"),
])
def test_bad_reset_overrides_are_one_value_error(env, overrides, words):
    with pytest.raises(ValueError, match=words):
        env.reset(options={"overrides": overrides})
    obs, _ = env.reset()                          # the environment is unharmed
    assert obs[1] == pytest.approx(0.05)
