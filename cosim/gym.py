"""A scenario as a Gymnasium environment (`gymnasium.Env`), over Session's step API.

    from cosim.gym import ScenarioEnv
    env = ScenarioEnv("scenarios/gym/dip_balance.yaml")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The scenario's `gym:` section names what the agent observes (component variables, vectors
expanded: `plant.x` is x[1]..x[n]), the unconnected inputs it sets (with bounds: the
action space), the reward (quadratic: -dt * sum(w * value^2), read after the step) and the
limits that end an episode (|value| above the limit: terminated); reaching stop_time
truncates it. One env step is `gym.step` seconds: the action is set at the step's start and
held (a zero-order hold), exactly as Session.set + Session.advance do. Values are in each
FMU's own unit.
"""
from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np
from gymnasium import spaces

from .master import Session, load_plan
from .master.plan import Plan, _expand
from .scenario.errors import ScenarioError
from .scenario.varnames import NameSyntaxError, split_name


class ScenarioEnv(gymnasium.Env):
    metadata = {"render_modes": []}

    def __init__(self, scenario, engine: str = "c"):
        plan = scenario if isinstance(scenario, Plan) else load_plan(Path(scenario))
        sc = plan.scenario
        spec = sc.gym
        if spec is None:
            raise ScenarioError(sc.file, 1, "the scenario has no gym: section (step, "
                                "observations, actions, reward, terminate)")
        self.plan, self.gym_spec = plan, spec

        def names(ref):
            return [f"{v.comp}.{v.name}" for v in _expand(sc.file, plan.components, ref,
                                                         any_causality=True)]
        self.obs_names = [n for r in spec.observations for n in names(r)]
        connected = {(ln.dst_comp, ln.dst_key) for ln in plan.links}
        self.act_names, lows, highs = [], [], []
        for ref, lo, hi in spec.actions:
            for v in _expand(sc.file, plan.components, ref, any_causality=True):
                if v.causality != "input" or (v.comp, v.key) in connected:
                    raise ScenarioError(sc.file, ref.line, f"gym action {v.comp}.{v.name}: an "
                                        "action sets an unconnected input (it is "
                                        f"{'connected' if v.causality == 'input' else 'a ' + v.causality})")
                self.act_names.append(f"{v.comp}.{v.name}")
                lows.append(lo)
                highs.append(hi)
        self.reward_w = self._scalars(spec.reward)
        self.limits = self._scalars(spec.terminate)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(self.obs_names),), np.float64)
        self.action_space = spaces.Box(np.array(lows), np.array(highs), dtype=np.float64)
        self.session = Session(plan, engine=engine)
        self._closed = False

    def _scalars(self, weights):
        out = {}
        sc = self.plan.scenario
        for text, w in weights.items():
            try:
                comp, var = split_name(text)      # the first dot (scenario/varnames.py)
            except NameSyntaxError:
                comp, var = text, None
            if comp not in self.plan.components or not var:
                raise ScenarioError(sc.file, self.gym_spec.line, f"gym: {text!r} must be comp.var")
            from .scenario.schema import Ref
            for v in _expand(sc.file, self.plan.components, Ref(comp, var, self.gym_spec.line, text),
                             any_causality=True):
                out[f"{v.comp}.{v.name}"] = w
        return out

    def _obs(self):
        get = self.session.get
        return np.array([get(n) for n in self.obs_names], dtype=np.float64)

    RESET_OPTIONS = ("overrides",)

    def reset(self, *, seed=None, options=None):
        """A new episode from the scenario's start; options={"overrides": {...}} as
        Session.run takes them (e.g. another initial state). Other options are refused
        (ValueError), not ignored."""
        self._need_open("reset")
        if options is not None:
            if not isinstance(options, dict):
                raise ValueError(f"reset(options=...): a dict with the key 'overrides', got "
                                 f"{type(options).__name__}")
            unknown = [k for k in options if k not in self.RESET_OPTIONS]
            if unknown:
                raise ValueError(f"reset(options=...): unknown option {unknown[0]!r} (the "
                                 f"options are: {', '.join(self.RESET_OPTIONS)})")
        super().reset(seed=seed)
        self.session.start(overrides=(options or {}).get("overrides"))
        return self._obs(), {"time": self.session.time}

    def _action(self, action) -> np.ndarray:
        """The action as len(act_names) finite numbers, clipped to the bounds; one
        ValueError for anything else (an empty, a longer or a 2-D action was taken before:
        zip() dropped or ignored values)."""
        n = len(self.act_names)
        want = (f"{n} number{'s' if n != 1 else ''} ({', '.join(self.act_names)}), shape "
                f"({n},)")
        try:
            raw = np.asarray(action)
            # numbers only: a string ('0'), a bool, None or a masked value would convert
            # to a float without a word (None to nan, True to 1.0)
            if raw.dtype.kind not in "iuf" or (np.ma.isMaskedArray(action)
                                              and np.ma.getmaskarray(action).any()):
                raise TypeError
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            shown = " ".join(repr(action).split())[:60]     # one line, whatever it is
            raise ValueError(f"step(action): an action is {want}; got {shown}") from None
        if not (a.shape == (n,) or (a.shape == () and n == 1)):
            raise ValueError(f"step(action): an action is {want}; got shape {a.shape}")
        a = a.reshape(-1)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"step(action): an action is {want}, finite; got {a.tolist()}")
        return np.clip(a, self.action_space.low, self.action_space.high)

    def _need_open(self, what):
        if self._closed:
            raise RuntimeError(f"{what}(): the environment is closed (close() freed its "
                               "FMUs): make a new ScenarioEnv")

    def step(self, action):
        self._need_open("step")
        s = self.session
        if s.done:
            raise RuntimeError("step(): the episode is over (terminated or truncated): call "
                               "reset()")
        if not s.paused:
            raise RuntimeError("step(): no episode started: call reset() first")
        a = self._action(action)
        for name, x in zip(self.act_names, a):
            s.set(name, float(x))
        s.advance(self.gym_spec.step)
        obs = self._obs()
        get = s.get
        reward = -self.gym_spec.step * sum(w * get(n) ** 2 for n, w in self.reward_w.items())
        terminated = any(abs(get(n)) > lim for n, lim in self.limits.items())
        truncated = s.done and not terminated
        return obs, float(reward), bool(terminated), bool(truncated), {"time": s.time}

    def close(self):
        self.session.close()
        self._closed = True
