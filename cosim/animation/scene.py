"""A recorded motion as the poses of a model's frames over time, ready to draw."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .shapes import Shape

MAX_SAMPLES = 6000      # a longer record is thinned (evenly) for the page


class AnimationError(ValueError):
    """This motion cannot be drawn (one line: what is missing)."""


@dataclass
class Animation:
    title: str
    time: np.ndarray                    # (T,)
    poses: dict[str, np.ndarray]        # frame name -> (T, 3, 4) world [R | p]
    shapes: list[Shape]


def frame_poses(system, x: np.ndarray, p: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """World poses of every frame of an assembly-built `system` at the states `x` (T, n):
    frame name -> (T, 3, 4)."""
    f = system.extras.get("frame_poses")
    if f is None:
        raise AnimationError(f"{system.name}: no frame poses (a model declared from "
                             "cosim.modeling.multibody components has them)")
    if p is None:
        p = np.array([q.value for q in system.parameters], float)
    x = np.atleast_2d(np.asarray(x, float))
    out = f.map(x.shape[0])(x.T, np.tile(np.asarray(p, float).reshape(-1, 1), x.shape[0]))
    out = out if isinstance(out, (list, tuple)) else [out]
    return {f.name_out(i): np.asarray(ca.DM(m)).reshape(3, x.shape[0], 4).transpose(1, 0, 2)
            for i, m in enumerate(out)}


def states_from_signals(system, component: str, signals: dict[str, np.ndarray]) -> np.ndarray:
    """The state trajectory (T, n) of `system` from recorded signals: `<component>.x[k]` (a
    plant's state vector) or the states by name; AnimationError naming what is missing."""
    cols = []
    for k, s in enumerate(system.states, start=1):
        for label in (f"{component}.x[{k}]", f"{component}.{s.name}"):
            if label in signals:
                cols.append(np.asarray(signals[label], float))
                break
        else:
            raise AnimationError(f"{component}: the record holds neither {component}.x[{k}] "
                                 f"nor {component}.{s.name} (record {component}.x to animate)")
    return np.column_stack(cols)


def animation(system, shapes: list[Shape], time, x, title: str, p=None) -> Animation:
    time = np.asarray(time, float)
    x = np.asarray(x, float)
    if len(time) > MAX_SAMPLES:
        keep = np.unique(np.linspace(0, len(time) - 1, MAX_SAMPLES).round().astype(int))
        time, x = time[keep], x[keep]
    ok = np.all(np.isfinite(x), axis=1)
    time, x = time[ok], x[ok]          # a diverged tail is not drawn
    if len(time) == 0:
        raise AnimationError(f"{system.name}: no finite state to draw")
    poses = frame_poses(system, x, p)
    unknown = sorted({s.frame for s in shapes} - set(poses))
    if unknown:
        raise AnimationError(f"{system.name}: geometry names frame {unknown[0]!r}; the model's "
                             f"frames are {', '.join(poses)}")
    used = {s.frame for s in shapes}
    return Animation(title, time, {k: v for k, v in poses.items() if k in used}, shapes)
