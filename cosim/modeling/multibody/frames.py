"""Frames: a rigid transform of the world, as casadi expressions of the coordinates.

A `Frame` holds its orientation R (3x3, columns = the frame's axes in world coordinates), the
position p of its origin, and their rates: the angular velocity w and the origin's velocity v,
both in world coordinates. Rates are propagated joint by joint (w_child = w_parent + axis q'),
not differentiated afterwards, so expressions stay as small as a hand derivation.

Each frame also remembers how it sits on its parent (a constant placement, then the motion of
the joint that created it, if any): the recursive back-end walks that tree.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..system import ModelError


def vec3(v) -> ca.SX:
    """A 3-vector (tuple, numpy or SX) as a 3x1 SX."""
    if isinstance(v, (ca.SX, ca.MX, ca.DM)):
        s = ca.SX(v)
        if s.shape == (1, 3):
            s = s.T
    else:
        s = ca.vertcat(*[ca.SX(x) if not isinstance(x, ca.SX) else x for x in v])
    if s.shape != (3, 1):
        raise ModelError(f"expected a 3-vector, got shape {s.shape}")
    return s


def skew(a) -> ca.SX:
    a = vec3(a)
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]),
                      ca.horzcat(-a[1], a[0], 0))


def cross(a, b) -> ca.SX:
    return ca.cross(vec3(a), vec3(b))


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def unit_axis(axis) -> np.ndarray:
    """A joint axis: 'x', 'y', 'z' (optionally '-z') or a nonzero numeric 3-vector, normalised."""
    if isinstance(axis, str):
        sign = -1.0 if axis.startswith("-") else 1.0
        key = axis.lstrip("+-").lower()
        if key not in _AXES:
            raise ModelError(f"axis {axis!r}: expected 'x', 'y', 'z' or a 3-vector")
        return sign * np.array(_AXES[key])
    a = np.asarray(axis, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise ModelError(f"axis {tuple(a)}: expected a finite nonzero 3-vector")
    return a / np.linalg.norm(a)


def rotation(axis, angle) -> ca.SX:
    """Rotation by `angle` about the unit `axis` (Rodrigues), as a 3x3 SX."""
    a = unit_axis(axis)
    c, s = ca.cos(angle), ca.sin(angle)
    k = int(np.argmax(np.abs(a)))
    if abs(abs(a[k]) - 1.0) < 1e-15:   # a principal axis: the textbook matrix, entries c, +-s
        s = s if a[k] > 0 else -s
        i, j = (k + 1) % 3, (k + 2) % 3
        R = ca.SX.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R
    K = ca.SX(skew(a.tolist()))
    return ca.SX.eye(3) + s * K + (1 - c) * (K @ K)


def rpy_matrix(rpy) -> ca.SX:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (rpy[0], rpy[1], rpy[2])
    return rotation("z", y) @ rotation("y", p) @ rotation("x", r)


def as_rotation(R) -> ca.SX:
    if R is None:
        return ca.SX.eye(3)
    R = ca.SX(R) if not isinstance(R, ca.SX) else R
    if R.shape != (3, 3):
        raise ModelError(f"expected a 3x3 rotation matrix, got shape {R.shape}")
    if R.is_constant():
        Rn = np.array(ca.DM(R).full())
        if np.linalg.norm(Rn.T @ Rn - np.eye(3)) > 1e-9 or np.linalg.det(Rn) < 0:
            raise ModelError("a frame rotation must be orthonormal with determinant +1")
    return R


class Frame:
    """A frame attached to the kinematic tree of one assembly.

    Make new frames from old ones: ``frame.at(offset, rpy=...)`` (a rigid offset), or a joint
    (``revolute(frame, ...)``), which returns the frame it moves.
    """

    def __init__(self, assembly, name, R, p, w, v, parent=None, placement=None, joint=None,
                 planar=None):
        self.assembly = assembly
        self.name = name
        self.R, self.p, self.w, self.v = R, p, w, v
        self.parent = parent
        # (R0, p0): constant pose of this frame's joint axis on the parent (before the motion)
        self.placement = placement
        self.joint = joint
        # Planar bookkeeping for absolute angles: (axis, angle of this frame about it) or None.
        self.planar = planar
        self.children: list[Frame] = []
        if parent is not None:
            parent.children.append(self)

    def __repr__(self):
        return f"Frame({self.name!r})"

    # -- derived quantities (world coordinates) ----------------------------------------------
    def point(self, r) -> ca.SX:
        """World position of the point with coordinates `r` in this frame."""
        return self.p + self.R @ vec3(r)

    def point_velocity(self, r) -> ca.SX:
        """World velocity of the point fixed in this frame at `r`."""
        return self.v + ca.cross(self.w, self.R @ vec3(r))

    def fresh_pose(self):
        """(R, p) rebuilt from the world down, sharing no nodes with earlier expressions (as
        if written out by hand for this one use)."""
        if self.parent is None:
            return ca.SX.eye(3), ca.SX.zeros(3, 1)
        return self._pose(*self.parent.fresh_pose())

    def fresh_point(self, r) -> ca.SX:
        R, p = self.fresh_pose()
        return p + R @ vec3(r)

    def angular_velocity_body(self) -> ca.SX:
        return self.R.T @ self.w

    # -- making frames ----------------------------------------------------------------------
    def at(self, offset=(0.0, 0.0, 0.0), rpy=None, R=None, name=None) -> "Frame":
        """A frame rigidly attached to this one at `offset` (this frame's coordinates), rotated
        by `R` or by URDF roll-pitch-yaw `rpy` relative to this frame."""
        if rpy is not None and R is not None:
            raise ModelError("give either rpy or R for a frame offset, not both")
        R0 = rpy_matrix(rpy) if rpy is not None else as_rotation(R)
        p0 = vec3(offset)
        return self.assembly._child_frame(self, name or f"{self.name}_offset", R0, p0,
                                          joint=None)
