"""Shapes to draw on a model's frames: what a model's `geometry(p)` returns.

Each shape is fixed in one frame of the model (a frame name of
`system.extras["frame_poses"]`, as cosim.modeling.multibody names them: the joint's name,
`world` for the ground) at coordinates of that frame. The shapes are a drawing, not the
dynamics: a rod of the right length where the model has a massless bar and a point mass.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Shape:
    frame: str
    kind: str                       # box, cylinder, sphere, mesh
    size: tuple = ()                # box (x, y, z); cylinder (radius, length); sphere (radius,)
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))   # in the frame
    color: str = "#8899aa"
    mesh: bytes = b""               # mesh: the file's bytes
    mesh_format: str = ""           # stl or dae
    scale: tuple = (1.0, 1.0, 1.0)
    opacity: float = 1.0            # below 1: see through (a wheel in front of the body)


def _pose(at=(0.0, 0.0, 0.0), R=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = at
    if R is not None:
        T[:3, :3] = R
    return T


def box(frame, size, at=(0.0, 0.0, 0.0), color="#3b6ea5") -> Shape:
    return Shape(frame, "box", tuple(float(s) for s in size), _pose(at), color)


def sphere(frame, radius, at=(0.0, 0.0, 0.0), color="#c0392b") -> Shape:
    return Shape(frame, "sphere", (float(radius),), _pose(at), color)


def cylinder(frame, radius, length, at=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0),
             color="#7f8c8d", opacity=1.0) -> Shape:
    """A cylinder centred at `at` along `axis` (in the frame)."""
    return Shape(frame, "cylinder", (float(radius), float(length)),
                 _pose(at, _z_to(np.asarray(axis, float))), color, opacity=float(opacity))


def rod(frame, start, end, radius=0.01, color="#7f8c8d") -> Shape:
    """A cylinder from point `start` to point `end` of the frame."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    return cylinder(frame, radius, float(np.linalg.norm(b - a)), (a + b) / 2, b - a, color)


def mesh(frame, data: bytes, fmt: str, pose=None, scale=(1.0, 1.0, 1.0),
         color="#b0b8c0") -> Shape:
    return Shape(frame, "mesh", (), np.eye(4) if pose is None else np.asarray(pose, float),
                 color, data, fmt, tuple(float(s) for s in scale))


def _z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the direction d (shapes are made along z)."""
    n = np.linalg.norm(d)
    if n == 0:
        return np.eye(3)
    d = d / n
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, d), float(np.dot(z, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)
