"""An assembly: the world frame, the kinematic tree grown from it, and the `System` it becomes.

Components (joints, bodies, forces, sensors, end stops: see components.py) add to the tree and
to the energies of one `MechanicalModel`, which forms the equations (Lagrange, the default) —
or, for tree robots with relative joints, the recursive articulated-body back-end
(recursive.py) forms q'' while the energies still give the mass matrix and the energy checks.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..mechanics import GRAVITY, MechanicalModel
from ..system import ModelError, System
from .frames import Frame, rotation, unit_axis, vec3


@dataclass(frozen=True)
class Param:
    """A parameter value with its declaration options (a plain number takes the defaults)."""
    value: float
    tunable: bool = False
    min: float | None = None
    max: float | None = None
    unit: str | None = None
    description: str | None = None


@dataclass(frozen=True)
class Const:
    """A value that is not a parameter: it is folded into the equations (URDF geometry)."""
    value: float


def ident(name: str) -> str:
    """An FMI-friendly identifier from any component name (URDF names may hold '-', '.')."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(name))     # ASCII: \W keeps 'ü', C does not
    return s if re.match(r"^[A-Za-z_]", s) else "_" + s


class Joint:
    """A joint owns its generalised coordinate (or, for a mimic joint, follows another's).

    `relative` is the joint's displacement between the frames it connects (an expression of
    q): springs, dampers, motors and end stops act on it. With ``absolute=True`` the coordinate
    is the angle of the child frame from the world's reference instead of from its parent's.
    """

    def __init__(self, name, kind, axis, q, qd, relative, frame=None, absolute=False,
                 unit="rad", index=None, mimic=None):
        self.name, self.kind, self.axis = name, kind, axis
        self.q, self.qd = q, qd
        self.relative = relative
        self.frame = frame
        self.absolute = absolute
        self.unit = unit
        self.index = index          # coordinate index, None for a mimic joint
        self.mimic = mimic          # (master joint, multiplier, offset) or None
        self.armature = ca.SX(0)    # rotor inertia reflected to the joint (motors add to it)

    def __repr__(self):
        return f"Joint({self.name!r}, {self.kind})"


class FloatingBase:
    """The states and frame of a free-flying root (Assembly.floating_base)."""

    def __init__(self, a, name):
        mm = a.mm
        st = lambda key, unit, what, start=0.0: mm.state(f"{name}_{key}", unit, what, start)
        self.p = ca.vertcat(*[st(c, "m", f"{c} position of the base, world") for c in "xyz"])
        self.quat = ca.vertcat(*[st(f"q{c}", "1", f"base orientation quaternion, {c} "
                                    "(w first)", 1.0 if c == "w" else 0.0) for c in "wxyz"])
        self.v = ca.vertcat(*[st(f"v{c}", "m/s", f"linear velocity of the base along its own "
                                 f"{c}") for c in "xyz"])
        self.w = ca.vertcat(*[st(f"w{c}", "rad/s", f"angular velocity of the base about its "
                                 f"own {c}") for c in "xyz"])
        qn = self.quat / ca.norm_2(self.quat)
        w_, x_, y_, z_ = qn[0], qn[1], qn[2], qn[3]
        self.R = ca.vertcat(
            ca.horzcat(1 - 2 * (y_ * y_ + z_ * z_), 2 * (x_ * y_ - w_ * z_), 2 * (x_ * z_ + w_ * y_)),
            ca.horzcat(2 * (x_ * y_ + w_ * z_), 1 - 2 * (x_ * x_ + z_ * z_), 2 * (y_ * z_ - w_ * x_)),
            ca.horzcat(2 * (x_ * z_ - w_ * y_), 2 * (y_ * z_ + w_ * x_), 1 - 2 * (x_ * x_ + y_ * y_)))
        a._claim_frame(name)
        self.frame = Frame(a, name, self.R, self.p, self.R @ self.w, self.R @ self.v, a.world,
                           (ca.SX.eye(3), ca.SX.zeros(3, 1)), None, None)
        self.frame.floating = self
        self.frame._pose = lambda Rpar, ppar: (self.R, self.p)

    def derivatives(self, a_base):
        """(state, derivative) pairs given the base's spatial acceleration [w'; v'] in its
        own axes: p' = R v, quat' = 1/2 quat (x) (0, w) + (1 - |quat|^2) quat."""
        q = self.quat
        w = self.w
        qd = 0.5 * ca.vertcat(-q[1] * w[0] - q[2] * w[1] - q[3] * w[2],
                              q[0] * w[0] + q[2] * w[2] - q[3] * w[1],
                              q[0] * w[1] + q[3] * w[0] - q[1] * w[2],
                              q[0] * w[2] + q[1] * w[1] - q[2] * w[0])
        qd = qd + (1 - ca.dot(q, q)) * q
        pd = self.R @ self.v
        out = [(self.p[i], pd[i]) for i in range(3)] + [(q[i], qd[i]) for i in range(4)]
        out += [(self.v[i], a_base[3 + i]) for i in range(3)]
        out += [(self.w[i], a_base[i]) for i in range(3)]
        return out


class Assembly:
    """The root of a multibody model. ``gravity``: the acceleration of free fall, m/s^2,
    along ``-up`` (z up by default; the seed papers' planar models use the x-z plane)."""

    def __init__(self, name, description="", gravity=GRAVITY, up=(0.0, 0.0, 1.0),
                 state_order="blocks", parametrise=True, shared_heights=False):
        self.mm = MechanicalModel(name, description, state_order=state_order)
        # Rounding only: the potential energy takes each body's height as a fresh expression
        # (as positions written out one by one), or, shared_heights=True, from the origin its
        # frame already holds (as joint positions kept in variables and reused). dV/dq is the
        # same function; its last bit follows the expression graph.
        self.shared_heights = shared_heights
        self.name = name
        self.parametrise = parametrise
        self.up = unit_axis(up)
        self.g_magnitude = float(gravity)
        self.g = -self.g_magnitude * self.up
        z = ca.SX.zeros(3, 1)
        # planar bookkeeping: (axis, angle, rate, the angle's terms)
        self.world = Frame(self, "world", ca.SX.eye(3), z, z, z,
                           planar=(None, ca.SX(0), ca.SX(0), []))
        self.joints: list[Joint] = []
        self.bodies: list[tuple] = []      # (frame, mass, com (3,), inertia about com (3x3))
        self.gravity_V = ca.SX(0)          # the gravity part of V (the recursive route's base)
        self.body_T = ca.SX(0)             # the bodies' part of T (what the recursive route sees)
        self.end_stops: list[tuple] = []
        # scalable=True (URDF robots): expressions O(n) in the joints. Body velocities are the
        # propagated frame velocities (not differentiated positions), and the recursive build
        # takes its mass matrix from Newton-Euler instead of the energies' Hessian.
        self.scalable = False
        self.base = None          # a FloatingBase (free flyer) once floating_base() is called
        self._frames = {"world"}
        self._input_count = 0

    # -- parameters -------------------------------------------------------------------------
    def param(self, owner, key, value, unit="", description="", positive=False, min=None,
              max=None):
        """A component's parameter `<owner>_<key>` (a number or Param), or a given expression
        (an SX: the user's own parameter), or a folded constant (Const)."""
        if isinstance(value, ca.SX):
            return value
        if isinstance(value, Const):
            return ca.SX(float(value.value))
        if not isinstance(value, Param):
            if not np.isfinite(float(value)):
                raise ModelError(f"{owner}: {key} must be finite, got {value}")
            if not self.parametrise:
                return ca.SX(float(value))
            value = Param(float(value))
        lo = value.min if value.min is not None else min
        return self.mm.parameter(f"{ident(owner)}_{key}", value.value,
                                 value.unit or unit, value.description or f"{owner}: {description}",
                                 tunable=value.tunable,
                                 min=None if positive else lo, max=value.max if value.max
                                 is not None else max, positive=positive and value.min is None)

    def vector_param(self, owner, key, values, unit="", description=""):
        """Nonzero entries of a numeric 3-vector become parameters <owner>_<key>_x/_y/_z; zeros
        stay zeros (a frame offset along one axis has one parameter, not three)."""
        if isinstance(values, ca.SX):
            return vec3(values)
        out = []
        for c, v in zip("xyz", values):
            if isinstance(v, ca.SX) or isinstance(v, (Param, Const)) or float(v) != 0.0:
                out.append(self.param(owner, f"{key}_{c}", v, unit, f"{description} ({c})"))
            else:
                out.append(ca.SX(0.0))
        return ca.vertcat(*out)

    def next_input(self, description, unit, start=0.0, min=None, max=None):
        self._input_count += 1
        return self.mm.input(f"u[{self._input_count}]", unit, description, start, min, max)

    # -- the tree ---------------------------------------------------------------------------
    def _claim_frame(self, name):
        if name in self._frames:
            raise ModelError(f"{self.name}: two frames named {name!r}")
        self._frames.add(name)

    def _check_own(self, frame, what):
        if not isinstance(frame, Frame):
            raise ModelError(f"{self.name}: {what} needs a Frame, got {type(frame).__name__}")
        if frame.assembly is not self:
            raise ModelError(f"{self.name}: {what}: frame {frame.name!r} belongs to another "
                             "assembly (kinematic loops and cross-model links are not supported)")

    def _child_frame(self, parent, name, R0, p0, joint):
        """The frame placed at (R0, p0) on `parent`, then moved by `joint` (or rigid)."""
        self._check_own(parent, name)
        self._claim_frame(name)
        Rp = parent.R @ R0
        p = parent.p + parent.R @ p0
        v = parent.v + ca.cross(parent.w, parent.R @ p0)
        w = parent.w
        planar = parent.planar
        def at_origin(Rpar, ppar):
            return ppar + Rpar @ p0
        if joint is None:
            f = Frame(self, name, Rp, p, w, v, parent, (R0, p0), None, planar)
            f._pose = lambda Rpar, ppar: (Rpar @ R0, at_origin(Rpar, ppar))
            return f
        a = ca.DM(joint.axis)
        if joint.kind == "prismatic":
            d = Rp @ a
            p = p + d * joint.q
            v = v + ca.cross(w, d * joint.q) + d * _rate(joint)
            f = Frame(self, name, Rp, p, w, v, parent, (R0, p0), joint, planar)
            f._pose = lambda Rpar, ppar: (Rpar @ R0, at_origin(Rpar, ppar)
                                          + (Rpar @ R0 @ a) * joint.q)
            return f
        # revolute: planar chains keep angles additive (sin(th1 + th2), as one writes by hand)
        n = _constant_vector(Rp @ a)
        if planar is not None and n is not None and (planar[0] is None or
                                                     abs(abs(float(np.dot(planar[0], n))) - 1)
                                                     < 1e-12):
            sign = 1.0 if planar[0] is None or np.dot(planar[0], n) > 0 else -1.0
            n_ref = n if planar[0] is None else planar[0]
            if joint.absolute:
                terms = [joint.q * sign]
                rate = joint.qd * sign
                joint.relative = joint.q - sign * planar[1]
            else:
                terms = planar[3] + [sign * joint.q]
                rate = planar[2] + sign * _rate(joint)
            # th1 + th2 + th3 summed afresh (not (th1 + th2) reused), as written by hand
            ang = terms[0]
            for t in terms[1:]:
                ang = ang + t
            # R = Rot(n, ang) C with C constant: C = Rot(n, -ang) (R_parent R0 Rot(a, q_rel))
            generic = Rp @ rotation(joint.axis, sign * (ang - planar[1]))
            C = _constant_matrix(rotation(n_ref, -ang) @ generic)
            q_rel = sign * (ang - planar[1])

            def planar_R(Rpar):
                if C is None:  # should not happen for a planar chain: the generic form
                    return Rpar @ R0 @ rotation(joint.axis, q_rel)
                if np.array_equal(C, np.eye(3)):
                    return rotation(n_ref, ang)
                return rotation(n_ref, ang) @ ca.SX(ca.DM(C))
            R = planar_R(parent.R)
            w = ca.DM(n_ref) * rate
            f = Frame(self, name, R, p, w, v, parent, (R0, p0), joint, (n_ref, ang, rate, terms))
            f._pose = lambda Rpar, ppar: (planar_R(Rpar), at_origin(Rpar, ppar))
            return f
        if joint.absolute:
            raise ModelError(f"{self.name}: joint {joint.name}: an absolute angle needs a "
                             "parent that turns only about the same axis (a planar chain)")
        R = Rp @ rotation(joint.axis, joint.q)
        w = w + (Rp @ a) * _rate(joint)
        f = Frame(self, name, R, p, w, v, parent, (R0, p0), joint, None)
        f._pose = lambda Rpar, ppar: (Rpar @ R0 @ rotation(joint.axis, joint.q),
                                      at_origin(Rpar, ppar))
        return f

    def add_joint(self, parent, name, kind, axis, origin, R0, absolute, start, unit,
                  description, mimic=None, coordinate=None):
        """`coordinate`: (q, q', index) declared beforehand (URDF: states in file order while
        the tree is grown parents first)."""
        self._check_own(parent, f"joint {name}")
        if name in {j.name for j in self.joints}:
            raise ModelError(f"{self.name}: two joints named {name!r}")
        axis = unit_axis(axis) if kind != "fixed" else None
        if mimic is not None and mimic[0] == "expression":
            # driven by a kinematic relation of other coordinates (rolling without slip)
            q = ca.SX(mimic[1])
            joint = Joint(name, kind, axis, q, self.mm.rate(q), q, absolute=False, unit=unit,
                          mimic=mimic)
        elif mimic is not None:
            master, mult, off = mimic
            q = mult * master.q + off
            qd = mult * master.qd
            joint = Joint(name, kind, axis, q, qd, q, absolute=False, unit=unit, mimic=mimic)
        elif coordinate is not None:
            q, qd, index = coordinate
            joint = Joint(name, kind, axis, q, qd, q, absolute=absolute, unit=unit, index=index)
        else:
            q, qd = self.mm.coordinate(ident(name), unit, description, start=start)
            joint = Joint(name, kind, axis, q, qd, q, absolute=absolute, unit=unit,
                          index=self.mm.q.shape[0] - 1)
        frame = self._child_frame(parent, ident(name), R0, vec3(origin), joint)
        joint.frame = frame
        self.joints.append(joint)
        return frame

    def floating_base(self, name="base") -> Frame:
        """A free-flying root (6 DOF): states <name>_x/_y/_z (m, world), a unit quaternion
        <name>_qw/_qx/_qy/_qz (w first; renormalised where used, and pulled back to unit
        length), linear velocity <name>_vx/_vy/_vz (m/s) and angular velocity
        <name>_wx/_wy/_wz (rad/s) of the base in its own axes (pinocchio's free-flyer
        velocity). Returns the base frame, on which the tree is grown. Recursive back-end."""
        if self.base is not None:
            raise ModelError(f"{self.name}: one floating base only")
        self.base = FloatingBase(self, ident(name))
        return self.base.frame

    def coordinate(self, name, unit="rad", description="", start=0.0):
        """Declare a coordinate ahead of the joint that will own it (pass it to the joint as
        `coordinate=`): fixes the state order when the tree is not grown in that order, and
        lets a driven joint (a rolling wheel) use coordinates of joints further down."""
        q, qd = self.mm.coordinate(ident(name), unit, description, start=start)
        return (q, qd, self.mm.q.shape[0] - 1)

    @property
    def coordinates(self) -> list[Joint]:
        return sorted((j for j in self.joints if j.index is not None), key=lambda j: j.index)

    def add_body(self, frame, name, mass, com, inertia):
        """Kinetic and potential energy of a rigid body fixed in `frame`."""
        self._check_own(frame, f"body {name}")
        mm = self.mm
        pc = frame.p + frame.R @ com
        # Velocities by differentiating the position, as a hand-written declaration does
        # (MechanicalModel.body), so that a plant rebuilt from components forms the same
        # expressions; the propagated frame velocity serves the sensors (and, scalable, the
        # energy: the derivative costs O(depth) per body).
        vc = frame.point_velocity(com) if self.scalable else mm.rate(pc)
        mm.kinetic_energy(0.5 * mass * ca.dot(vc, vc))
        self.body_T += 0.5 * mass * ca.dot(vc, vc)
        # (a fresh copy of the height: no nodes shared between bodies, as when each body's
        # position is written out by hand; shared nodes change the rounding of dV/dq)
        if self.shared_heights:   # the frame's origin as it is, its rotation written afresh
            R_own = frame._pose(frame.parent.R, frame.parent.p)[0] if frame.parent else frame.R
            height = frame.p + R_own @ com
        else:
            height = frame.fresh_point(com)
        Vg = mass * self.g_magnitude * ca.dot(ca.DM(self.up), height)
        mm.potential_energy(Vg)
        self.gravity_V += Vg
        if not (isinstance(inertia, ca.SX) and inertia.nnz() == 0):
            pl = frame.planar
            # the chain's axis in the body's own axes (constant in a planar chain)
            nb = _constant_vector(frame.R.T @ ca.DM(pl[0])) if pl is not None and \
                pl[0] is not None else None
            if nb is not None:
                nb = np.where(np.abs(nb) < 1e-12, 0.0, np.where(np.abs(np.abs(nb) - 1) < 1e-12,
                                                                  np.sign(nb), nb))
            if nb is not None and _about_axis_only(inertia, nb):
                # planar motion: 1/2 I_nn w^2 about the chain's axis
                Inn = ca.dot(ca.DM(nb), inertia @ ca.DM(nb))
                Tr = 0.5 * Inn * pl[2] * pl[2]
            else:
                wb = frame.R.T @ frame.w
                Tr = 0.5 * ca.dot(wb, inertia @ wb)
            mm.kinetic_energy(Tr)
            self.body_T += Tr
        self.bodies.append((frame, mass, com, inertia))

    # -- build ------------------------------------------------------------------------------
    def build(self, backend: str = "energy") -> System:
        """The System of this assembly. backend: "energy" (Lagrange on the energies) or
        "recursive" (articulated-body algorithm; tree of relative joints only)."""
        if not self.coordinates:
            raise ModelError(f"{self.name}: no movable joint declared")
        if self.base is not None and backend != "recursive":
            raise ModelError(f"{self.name}: a floating base needs backend='recursive'")
        from .components import declare_end_stops
        declare_end_stops(self)
        if backend == "energy":
            return self._with_frames(self.mm.build())
        if backend == "recursive" and self.base is not None:
            from .recursive import forward_dynamics_floating
            qdd, a_base = forward_dynamics_floating(self)
            for s, d in self.base.derivatives(a_base):
                self.mm.derivative(s, d)
            return self._with_frames(self.mm.build(qdd=qdd, lagrange=False))
        if backend == "recursive":
            from .recursive import forward_dynamics, inverse_dynamics, mass_matrix_function
            sys = self._with_frames(self.mm.build(qdd=forward_dynamics(self),
                                                  lagrange=not self.scalable))
            qdd = ca.SX.sym("qdd", len(self.coordinates))
            q, qd = self.mm.q, self.mm.qd
            sys.extras["inverse_dynamics_recursive"] = ca.Function(
                # springs count as in the energy route's extra (conservative part of the forces)
                "RNEA", [q, qd, qdd, sys.p],
                [inverse_dynamics(self, qdd) + ca.gradient(self.mm.V - self.gravity_V, q)],
                ["q", "qd", "qdd", "p"], ["tau"])
            if self.scalable:    # the energies' M and ID are O(n^2): Newton-Euler's instead
                sys.extras["mass_matrix"] = mass_matrix_function(self, sys.p)
                sys.extras["inverse_dynamics"] = sys.extras["inverse_dynamics_recursive"]
                calls = _codegen_xdot(self, sys)
                if calls is not None:
                    sys.extras["codegen_xdot"] = calls
            return sys
        raise ModelError(f"{self.name}: backend must be 'energy' or 'recursive', got {backend!r}")

    def frames(self) -> list[Frame]:
        """Every frame of the tree, parents before children (the world first)."""
        out, todo = [], [self.world]
        while todo:
            f = todo.pop(0)
            out.append(f)
            todo[:0] = f.children
        return out

    def _with_frames(self, system: System) -> System:
        """`system.extras["frame_poses"]`: (x, p) -> each frame's world pose [R | p] (3 x 4),
        outputs named as the frames; what cosim.animation draws the recorded motion with."""
        frames = self.frames()
        try:
            system.extras["frame_poses"] = ca.Function(
                "frame_poses", [system.x, system.p], [ca.horzcat(f.R, f.p) for f in frames],
                ["x", "p"], [f.name for f in frames])
        except RuntimeError:   # a pose depending on more than the state and parameters
            pass
        return system


# From this many joints on, a scalable assembly's C is generated from per-link function calls
# (below, one fused expression compiles faster and runs faster).
CALLS_FROM = 16


def _codegen_xdot(assembly, sys):
    """x' as an MX graph of per-link functions (recursive.forward_dynamics_calls), for the
    FMU's C (cosim.fmi.codegen uses extras["codegen_xdot"] when present); None when the
    model does not fit it (mimic couplings, symbolic geometry, states beyond [q; q'])."""
    from .recursive import _taus, forward_dynamics_calls
    mm = assembly.mm
    n = len(assembly.coordinates)
    if n < CALLS_FROM:
        return None
    names = [v.name for v in sys.states]
    coords = [c[0] for c in mm._coords]
    if names != coords + [c + "_dot" for c in coords]:
        return None
    aba = forward_dynamics_calls(assembly, sys.p)
    if aba is None:
        return None
    tau = ca.Function("tau", [sys.x, sys.u, sys.p], [_taus(assembly)])
    X, U, P = ca.MX.sym("x", sys.nx), ca.MX.sym("u", sys.nu), ca.MX.sym("p", sys.np)
    qdd = aba(X[:n], X[n:], tau(X, U, P), P)
    return ca.Function("xdot_calls", [X, U, P], [ca.vertcat(X[n:], qdd)], ["x", "u", "p"],
                       ["xdot"])


def _about_axis_only(inertia, n):
    """True when the inertia maps the axis n onto itself (n is a principal axis), so a
    rotation about n has energy 1/2 (n.I.n) w^2 exactly."""
    syms = ca.symvar(inertia)
    for seed in (5, 6):
        rng = np.random.default_rng(seed)
        vals = ca.substitute([inertia @ ca.DM(n)], syms, [ca.SX(rng.uniform(0.5, 2))
                                                          for _ in syms])[0] if syms else \
            inertia @ ca.DM(n)
        In = np.array(ca.evalf(vals).full()).ravel()
        if np.linalg.norm(In - np.dot(n, In) * n) > 1e-14 * max(1.0, np.linalg.norm(In)):
            return False
    return True


def _rate(joint):
    return joint.qd


def _random_eval(expr, seed):
    syms = ca.symvar(expr)
    f = ca.Function("f", syms, [expr])
    rng = np.random.default_rng(seed)
    return np.array(f(*[rng.uniform(-2, 2) for _ in syms]).full()) if syms else \
        np.array(ca.DM(expr).full())


def _constant_vector(expr):
    """The value of a 3-vector expression if it does not depend on its symbols, else None."""
    a, b = _random_eval(expr, 1).ravel(), _random_eval(expr, 2).ravel()
    return a if np.allclose(a, b, atol=1e-12, rtol=0) else None


def _constant_matrix(expr):
    """As _constant_vector, for a rotation matrix; entries within 1e-12 of 0 or +-1 are
    snapped there (the sampling leaves round-off that would otherwise enter every equation)."""
    a, b = _random_eval(expr, 3), _random_eval(expr, 4)
    if not np.allclose(a, b, atol=1e-12, rtol=0):
        return None
    for v in (0.0, 1.0, -1.0):
        a = np.where(np.abs(a - v) < 1e-12, v, a)
    return a
