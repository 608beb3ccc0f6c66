"""The component library: functions that take frames (or joints) and return frames.

    a = Assembly("furuta")
    arm = revolute(a.world, "arm", axis="z")           # a joint: returns the frame it moves
    body(arm, "arm", mass=0.3, com=(0.1, 0, 0), inertia=(1e-4, 1e-3, 1e-3))
    tip = arm.at((0.2, 0, 0))                           # a rigid offset
    pend = revolute(tip, "pendulum", axis="x")
    effort(arm.joint)                                   # input u[1]: torque on the arm joint

Numbers become parameters named `<component>_<key>` (unit, bounds and description kept); pass
`Param(v, tunable=True)` to make one tunable, an SX to use a parameter of your own, or
`Const(v)` to fold a value into the equations.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..system import ModelError
from .assembly import Assembly, Const, Joint, Param, ident
from .frames import Frame, as_rotation, rpy_matrix, vec3

__all__ = ["revolute", "prismatic", "fixed", "mimic", "driven", "rotor_inertia", "body", "point_mass", "spring_damper",
           "effort", "dc_motor", "coulomb_friction", "end_stop", "position_sensor",
           "velocity_sensor", "orientation_sensor", "angle_sensor", "joint_sensor",
           "frame_sensor",
           "connect"]


def _placement(frame, origin, rpy, R, name):
    if not isinstance(frame, Frame):
        raise ModelError(f"{name}: the parent needs a Frame (assembly.world or one a component "
                         f"returned), got {type(frame).__name__}")
    if rpy is not None and R is not None:
        raise ModelError(f"{name}: give either rpy or R, not both")
    R0 = rpy_matrix(rpy) if rpy is not None else as_rotation(R)
    a = frame.assembly
    o = a.vector_param(name, "origin", origin, "m", "joint position on its parent frame") \
        if not isinstance(origin, ca.SX) else vec3(origin)
    return R0, o


def revolute(parent: Frame, name: str, axis="z", origin=(0.0, 0.0, 0.0), rpy=None, R=None,
             absolute=False, start=0.0, description="", coordinate=None) -> Frame:
    """A revolute joint at `origin` of `parent` (then rotated by rpy/R), turning about `axis`
    (in the joint's frame). Its coordinate is the angle relative to the parent, or with
    ``absolute=True`` from the world's reference (planar chains, as the cart pendulum uses)."""
    R0, o = _placement(parent, origin, rpy, R, name)
    return parent.assembly.add_joint(parent, name, "revolute", axis, o, R0, absolute, start,
                                     "rad", description or f"angle of joint {name}",
                                     coordinate=coordinate)


def prismatic(parent: Frame, name: str, axis="x", origin=(0.0, 0.0, 0.0), rpy=None, R=None,
              start=0.0, description="", coordinate=None) -> Frame:
    """A prismatic (sliding) joint along `axis`; its coordinate is the displacement, m."""
    R0, o = _placement(parent, origin, rpy, R, name)
    return parent.assembly.add_joint(parent, name, "prismatic", axis, o, R0, False, start,
                                     "m", description or f"displacement of joint {name}",
                                     coordinate=coordinate)


def fixed(parent: Frame, name: str, origin=(0.0, 0.0, 0.0), rpy=None, R=None) -> Frame:
    """A rigid connection (no coordinate): the frame at `origin`, rotated by rpy/R."""
    R0, o = _placement(parent, origin, rpy, R, name)
    return parent.assembly._child_frame(parent, ident(name), R0, o, joint=None)


def mimic(parent: Frame, name: str, master: Joint, multiplier=1.0, offset=0.0, axis="z",
          origin=(0.0, 0.0, 0.0), rpy=None, R=None, kind="revolute") -> Frame:
    """A joint driven by another: q = multiplier * q_master + offset (no coordinate of its own;
    the coupling is ideal, so it does no work)."""
    R0, o = _placement(parent, origin, rpy, R, name)
    unit = "rad" if kind == "revolute" else "m"
    return parent.assembly.add_joint(parent, name, kind, axis, o, R0, False, 0.0, unit, "",
                                     mimic=(master, float(multiplier), float(offset)))


def driven(parent: Frame, name: str, position, kind="prismatic", axis="x",
           origin=(0.0, 0.0, 0.0), rpy=None, R=None) -> Frame:
    """A joint whose displacement is a given expression of coordinates declared elsewhere
    (`Assembly.coordinate`): a holonomic relation solved explicitly, e.g. a wheel's axle
    rolling without slip, x = r (phi + theta). The relation is ideal: it does no work."""
    R0, o = _placement(parent, origin, rpy, R, name)
    unit = "rad" if kind == "revolute" else "m"
    return parent.assembly.add_joint(parent, name, kind, axis, o, R0, False, 0.0, unit, "",
                                     mimic=("expression", position))


def rotor_inertia(joint, inertia, name=None):
    """Rotational inertia J spinning with the joint's child frame about the joint axis,
    1/2 J w^2 with w the frame's absolute rate (planar chains): a wheel or a rotor."""
    j = _joint(joint, "rotor_inertia")
    a = j.frame.assembly
    pl = j.frame.planar
    if pl is None or pl[0] is None:
        raise ModelError(f"rotor_inertia on {j.name}: needs a planar chain (use body() in 3-D)")
    J = a.param(name or j.name, "J", inertia, "kg.m2", "rotor inertia about the axis", min=0.0)
    if j.absolute:
        w = pl[2]
    else:   # its own rate on the carrier's: phi' + theta1'
        carrier = j.frame.parent.planar
        w = j.qd * (1.0 if np.dot(carrier[0] if carrier[0] is not None else pl[0], pl[0]) > 0
                    else -1.0) + carrier[2]
    a.mm.kinetic_energy(0.5 * J * w ** 2)


def connect(a: Frame, b: Frame, name="loop"):
    """Joining two frames that are both already in the tree would close a kinematic loop."""
    raise ModelError(f"{name}: connecting {a.name!r} to {b.name!r} would close a kinematic loop;"
                     " only trees are supported (each frame has one parent)")


def _inertia(a: Assembly, name, inertia):
    """A 3x3 inertia about the centre of mass: a scalar (same about every axis), 3 principal
    values, 6 values (ixx, ixy, ixz, iyy, iyz, izz) or a 3x3 matrix; must be PSD."""
    if isinstance(inertia, ca.SX) and inertia.shape == (3, 3):
        return inertia
    if inertia is None:
        return ca.SX.zeros(3, 3)
    arr = inertia
    if np.isscalar(arr) or isinstance(arr, (Param, Const)):
        arr = (arr, arr, arr)
    arr = list(np.asarray(arr, dtype=object).ravel())
    if len(arr) == 3:
        vals = {"ixx": arr[0], "iyy": arr[1], "izz": arr[2], "ixy": 0, "ixz": 0, "iyz": 0}
    elif len(arr) == 6:
        vals = dict(zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), arr))
    elif len(arr) == 9:
        vals = {"ixx": arr[0], "ixy": arr[1], "ixz": arr[2], "iyy": arr[4], "iyz": arr[5],
                "izz": arr[8]}
        if any(not isinstance(arr[i], (ca.SX, Param, Const)) and float(arr[i]) != float(arr[j])
               for i, j in ((1, 3), (2, 6), (5, 7))):
            raise ModelError(f"body {name}: inertia matrix is not symmetric")
    else:
        raise ModelError(f"body {name}: inertia must be a scalar, 3, 6 or 9 values")
    num = {}
    for k, v in vals.items():
        raw = v.value if isinstance(v, (Param, Const)) else v
        if not isinstance(raw, ca.SX):
            num[k] = float(raw)
    if len(num) == 6:
        I = np.array([[num["ixx"], num["ixy"], num["ixz"]], [num["ixy"], num["iyy"], num["iyz"]],
                      [num["ixz"], num["iyz"], num["izz"]]])
        if not np.all(np.isfinite(I)) or np.linalg.eigvalsh(I)[0] < -1e-12 * max(1.0, abs(I).max()):
            raise ModelError(f"body {name}: inertia {I.tolist()} is not positive semi-definite")
    s = {}
    for k, v in vals.items():
        diag = k in ("ixx", "iyy", "izz")
        if not isinstance(v, (ca.SX, Param, Const)) and float(v) == 0.0:  # zeros stay zeros
            s[k] = ca.SX(0.0)
        else:
            s[k] = a.param(name, k, v, "kg.m2", f"inertia {k} about the centre of mass",
                           min=0.0 if diag else None)
    return ca.vertcat(ca.horzcat(s["ixx"], s["ixy"], s["ixz"]),
                      ca.horzcat(s["ixy"], s["iyy"], s["iyz"]),
                      ca.horzcat(s["ixz"], s["iyz"], s["izz"]))


def body(frame: Frame, name: str, mass, com=(0.0, 0.0, 0.0), inertia=None) -> Frame:
    """A rigid body fixed in `frame`: mass (kg), centre of mass `com` (frame coordinates),
    inertia about the centre of mass in the frame's axes. Returns the frame."""
    a = frame.assembly
    m = a.param(name, "m", mass, "kg", "mass", positive=True) if not _zero(mass) else ca.SX(0)
    c = a.vector_param(name, "com", com, "m", "centre of mass in the body frame")
    a.add_body(frame, name, m, c, _inertia(a, name, inertia))
    return frame


def point_mass(frame: Frame, name: str, mass, at=(0.0, 0.0, 0.0)) -> Frame:
    """A point mass fixed in `frame` at `at`. Zero mass is allowed (a payload slot)."""
    a = frame.assembly
    if isinstance(mass, Param) and mass.min is None:
        mass = Param(mass.value, mass.tunable, 0.0, mass.max, mass.unit, mass.description)
    m = a.param(name, "m", mass, "kg", "point mass", min=0.0)
    c = a.vector_param(name, "pos", at, "m", "position in the frame")
    a.add_body(frame, name, m, c, ca.SX.zeros(3, 3))
    return frame


def _zero(v):
    return not isinstance(v, (ca.SX, Param, Const)) and float(v) == 0.0


def _joint(j, what):
    if isinstance(j, Frame):
        j = j.joint
    if not isinstance(j, Joint):
        raise ModelError(f"{what} needs a joint (or the frame a joint returned)")
    return j


def spring_damper(joint, name=None, stiffness=0.0, damping=0.0, rest=0.0):
    """A linear spring (N/m or N.m/rad) and viscous damper on the joint's relative motion."""
    j = _joint(joint, "spring_damper")
    a = j.frame.assembly
    name = name or j.name
    lin = j.kind == "prismatic"
    if not _zero(stiffness):
        k = a.param(name, "k", stiffness, "N/m" if lin else "N.m/rad", "spring stiffness",
                    min=0.0)
        r0 = a.param(name, "rest", rest, j.unit, "spring rest position")
        a.mm.potential_energy(0.5 * k * (j.relative - r0) ** 2)
    if not _zero(damping):
        c = a.param(name, "c", damping, "N.s/m" if lin else "N.m.s/rad", "viscous damping",
                    min=0.0)
        a.mm.damper(c, j.relative)


def coulomb_friction(joint, name=None, friction=0.0, smoothing=1e-3):
    """Dry friction -F tanh(v / v_s) on the joint's relative rate (smooth, so the ODE stays
    one; `smoothing` v_s in rad/s or m/s)."""
    j = _joint(joint, "coulomb_friction")
    a = j.frame.assembly
    name = name or j.name
    if _zero(friction):
        return
    F = a.param(name, "friction", friction, "N" if j.kind == "prismatic" else "N.m",
                "Coulomb friction", min=0.0)
    vs = a.param(name, "friction_smoothing", smoothing, "m/s" if j.kind == "prismatic"
                 else "rad/s", "velocity scale of the smoothed friction", positive=True)
    a.mm.force(-F * ca.tanh(a.mm.rate(j.relative) / vs), j.relative)


def effort(joint, description=None, scale=1.0, limit=None):
    """An input u[k]: force (prismatic) or torque (revolute) on the joint; returns it.
    `limit` (> 0, a URDF effort limit): the input's min/max are -limit/+limit and the joint
    receives the input clamped to them (an actuator saturates; a value outside is not an
    error, FMI leaves the reaction to the FMU)."""
    j = _joint(joint, "effort")
    a = j.frame.assembly
    unit = "N" if j.kind == "prismatic" else "N.m"
    unit_one = isinstance(scale, (int, float)) and float(scale) == 1.0
    bounds = {}
    if limit is not None:
        limit = float(limit)
        if not (np.isfinite(limit) and limit > 0):
            raise ModelError(f"effort at joint {j.name}: limit must be finite and > 0, "
                             f"got {limit}")
        bounds = {"min": -limit, "max": limit}
    u = a.next_input(description or f"{'force' if unit == 'N' else 'torque'} at joint {j.name}",
                     unit if unit_one else "1", **bounds)
    a.mm.force(scale * (ca.fmin(ca.fmax(u, -limit), limit) if bounds else u), j.relative)
    return u


def dc_motor(joint, name=None, resistance=1.0, torque_constant=0.05, back_emf=None, gear=1.0,
             armature_inertia=0.0):
    """A DC motor driving the joint through a gear (joint turns 1/gear per motor turn); input
    u[k] is the armature voltage (V). Inductance is neglected (current settles at once):
    tau_joint = gear k_t (V - k_e gear q_rel') / R; the rotor adds gear^2 J_a to the joint.
    """
    j = _joint(joint, "dc_motor")
    if j.kind != "revolute":
        raise ModelError(f"dc_motor on {j.name}: needs a revolute joint")
    a = j.frame.assembly
    name = name or f"{j.name}_motor"
    Rm = a.param(name, "R", resistance, "Ohm", "armature resistance", positive=True)
    kt = a.param(name, "kt", torque_constant, "N.m/A", "torque constant", positive=True)
    ke = kt if back_emf is None else a.param(name, "ke", back_emf, "V.s/rad", "back-EMF constant",
                                             min=0.0)
    N = a.param(name, "gear", gear, "1", "gear ratio (motor turns per joint turn)", positive=True)
    V = a.next_input(f"armature voltage of {name}", "V")
    w = a.mm.rate(j.relative)
    a.mm.force(N * kt * (V - ke * N * w) / Rm, j.relative)
    if not _zero(armature_inertia):
        Ja = a.param(name, "Ja", armature_inertia, "kg.m2", "rotor (armature) inertia", min=0.0)
        a.mm.kinetic_energy(0.5 * Ja * (N * w) ** 2)
        j.armature = j.armature + Ja * N * N
    return V


CONTACT_HZ = 50.0       # natural frequency of an automatic penalty stop at the start pose
IMPACT_SPEED = 1e-2     # slower entries than this are left to the penalty (no Zeno bouncing)


def end_stop(joint, lower=None, upper=None, restitution=0.5, name=None, stiffness=None,
             damping=None, one_event=False, symmetric=False, hold=True, impact_speed=None):
    """End stops at `lower`/`upper` of the joint's relative position.

    An impact: a state event whose reset is the impulse of the stop, -(1+e) times the joint's
    rate, spread over all coordinates through the mass matrix (dq' = M^-1 J' * impulse),
    applied only when moving into the stop. Then a penalty contact holds the joint there for
    as long as the load pushes into the stop (an impulse alone stops the joint once, and a
    sustained load then slides it through):

    - ``stiffness=None, hold=True`` (the default): a one-sided spring-damper beyond each end,
      force max(0, k d + c d') back out of the stop for a penetration d > 0 (never a pull),
      with k = (2 pi CONTACT_HZ)^2 M_jj(q_start) and c = 2 sqrt(k M_jj(q_start)) (critical
      damping at the start pose; M_jj the joint's diagonal of the mass matrix). Parameters
      `<name>_stiffness`, `<name>_damping`. A static load tau penetrates tau / k. Entries
      slower than `impact_speed` (default IMPACT_SPEED joint units/s) get no impulse: the
      penalty catches them, so a restitution > 0 under a sustained load ends in rest instead
      of an endless series of smaller bounces. `stiffness`/`damping` given together with
      ``hold=True`` and `damping="critical"`: the same one-sided contact with that stiffness.
    - ``stiffness`` given, ``hold`` not asked for: a two-sided spring-damper -k d - c d'
      beyond the ends (as before; the payload cart's rail).
    - ``hold=False``: the impulse only (a joint that must not rest on its stop).

    `one_event`: both ends share one event `<name>` (indicator (q - lo)(q - hi)/(hi - lo),
    positive outside) instead of `<name>_upper` and `<name>_lower`. `symmetric`: stops at
    +-upper (a rail centred on zero; lower not given), one event, indicator
    (q^2 - upper^2)/(2 upper).
    """
    if symmetric:
        if lower is not None or upper is None:
            raise ModelError("end_stop: symmetric stops take upper (the half travel) only")
        one_event = True
    j = _joint(joint, "end_stop")
    a = j.frame.assembly
    name = ident(name or f"{j.name}_stop")
    lo = a.param(name, "lower", lower, j.unit, "lower end stop") if lower is not None else None
    hi = a.param(name, "upper", upper, j.unit, "upper end stop") if upper is not None else None
    if symmetric:
        lo = -hi
    if (lower is not None and upper is not None and not isinstance(lower, ca.SX)
            and not isinstance(upper, ca.SX)):
        lv = lower.value if isinstance(lower, (Param, Const)) else lower
        uv = upper.value if isinstance(upper, (Param, Const)) else upper
        if float(lv) > float(uv):
            raise ModelError(f"end stop {name}: lower {lv} > upper {uv}")
    if one_event and (lo is None or hi is None):
        raise ModelError(f"end stop {name}: one_event needs both lower and upper")
    e = a.param(name, "restitution", restitution, "1", "velocity after impact = -e * before",
                min=0.0, max=1.0)
    lin = j.kind == "prismatic"
    penalty = None
    if stiffness is not None and (damping != "critical"):
        k = a.param(name, "stiffness", stiffness, "N/m" if lin else "N.m/rad",
                    "stiffness beyond the end stops", positive=True)
        c = a.param(name, "damping", 0.0 if damping is None else damping,
                    "N.s/m" if lin else "N.m.s/rad", "damping beyond the end stops", min=0.0)
        q, v = j.relative, a.mm.rate(j.relative)
        push = ca.SX(0)
        if symmetric:
            push = ca.if_else(ca.fabs(q) > hi, -ca.sign(q) * k * (ca.fabs(q) - hi) - c * v, 0)
        elif lo is not None:
            push = ca.if_else(q < lo, -k * (q - lo) - c * v, push)
        if hi is not None and not symmetric:
            push = ca.if_else(q > hi, -k * (q - hi) - c * v, push)
        a.mm.force(push, j.relative)
    elif hold:
        if symmetric or one_event:
            raise ModelError(f"end stop {name}: the automatic penalty contact needs separate "
                             "stops (give stiffness, or one_event=False)")
        # stiffness and damping need the mass matrix: settled at build (declare_end_stops)
        penalty = (stiffness, impact_speed if impact_speed is not None else IMPACT_SPEED)
    a.end_stops.append((name, j, lo, hi, e, "symmetric" if symmetric else one_event, penalty))


def _start_mass_matrix(a: Assembly, M):
    """M at the coordinates' start values and the parameters' defaults (numbers)."""
    mm = a.mm
    q0 = [c[3] for c in mm._coords]
    pars = [s for _, s in mm._params]
    f = ca.Function("M0", [mm.q] + pars, [M])
    return np.array(f(q0, *[p.value for p, _ in mm._params]).full())


def _penalty(a: Assembly, name, j, lo, hi, stiffness, Mjj):
    """The one-sided contact force of an automatic stop (see end_stop)."""
    lin = j.kind == "prismatic"
    if Mjj <= 0 or not np.isfinite(Mjj):
        raise ModelError(f"end stop {name}: joint {j.name} has no inertia at its start pose")
    k_val = (2 * np.pi * CONTACT_HZ) ** 2 * Mjj if stiffness is None else None
    k = a.param(name, "stiffness", Param(k_val) if stiffness is None else stiffness,
                "N/m" if lin else "N.m/rad", "stiffness of the stop's penalty contact (a "
                "static load F penetrates F/stiffness)", positive=True)
    k_num = k_val if stiffness is None else float(getattr(stiffness, "value", stiffness))
    c = a.param(name, "damping", Param(2.0 * np.sqrt(k_num * Mjj)),
                "N.s/m" if lin else "N.m.s/rad", "damping of the stop's penalty contact "
                "(critical at the start pose)", min=0.0)
    q, v = j.relative, a.mm.rate(j.relative)
    push = ca.SX(0)
    if lo is not None:       # below the lower stop: pushed up, never pulled down
        push = ca.if_else(q < lo, ca.fmax(0, k * (lo - q) - c * v), push)
    if hi is not None:
        push = ca.if_else(q > hi, -ca.fmax(0, k * (q - hi) + c * v), push)
    a.mm.force(push, j.relative)


def declare_end_stops(a: Assembly):
    """At build: the impulse resets need the complete mass matrix."""
    mm = a.mm
    if not a.end_stops:
        return
    qd = mm.qd
    M = ca.hessian(mm.T, qd)[0]
    M0 = None
    for name, j, lo, hi, e, one_event, penalty in a.end_stops:
        J = ca.gradient(j.relative, mm.q)
        if J.is_constant():
            J = ca.DM(J)
        MiJ = ca.solve(M, J)
        v = ca.dot(J, qd)
        qd_after = qd - (1 + e) * v * MiJ / ca.dot(J, MiJ)
        q = j.relative
        slow = None
        if penalty is not None:
            if M0 is None:
                M0 = _start_mass_matrix(a, M)
            Jn = np.array(ca.DM(ca.evalf(ca.substitute(J, mm.q, ca.DM.zeros(mm.q.shape[0]))))
                          .full()).ravel() if not isinstance(J, ca.DM) else \
                np.array(J.full()).ravel()
            _penalty(a, name, j, lo, hi, penalty[0], float(Jn @ M0 @ Jn))
            slow = a.param(name, "impact_speed", Param(penalty[1]), f"{j.unit}/s",
                           "entries slower than this get no impulse (the penalty stops them)",
                           min=0.0)

        def reset(moving_in):
            if slow is not None:
                moving_in = ca.logic_and(moving_in, ca.fabs(v) > slow)
            return {mm.qd[i]: ca.if_else(moving_in, qd_after[i], mm.qd[i])
                    for i in range(qd.shape[0])}
        if one_event == "symmetric":
            mm.state_event(name, (q * q - hi * hi) / (2 * hi), reset(q * v > 0), direction=+1,
                           description=f"joint {j.name} reaches either end stop (|q| = upper)")
            continue
        if one_event:
            mid = (lo + hi) / 2
            mm.state_event(name, (q - lo) * (q - hi) / (hi - lo), reset((q - mid) * v > 0),
                           direction=+1, description=f"joint {j.name} reaches either end stop")
            continue
        for side, bound in (("upper", hi), ("lower", lo)):
            if bound is None:
                continue
            ind = q - bound if side == "upper" else bound - q
            mm.state_event(f"{name}_{side}", ind, reset(v > 0 if side == "upper" else v < 0),
                           direction=+1, description=f"joint {j.name} reaches its {side} end stop")
    a.end_stops = []


# -- sensors (outputs) ----------------------------------------------------------------------
def position_sensor(frame: Frame, name: str, at=(0.0, 0.0, 0.0)):
    """Outputs <name>_x/_y/_z: world position of the point `at` of the frame, m."""
    p = frame.point(at)
    for i, c in enumerate("xyz"):
        frame.assembly.mm.output(f"{name}_{c}", p[i], "m", f"{c} position of {frame.name}")


def velocity_sensor(frame: Frame, name: str, at=(0.0, 0.0, 0.0)):
    """Outputs <name>_vx/_vy/_vz (m/s) and <name>_wx/_wy/_wz (rad/s), world coordinates."""
    v = frame.point_velocity(at)
    for i, c in enumerate("xyz"):
        frame.assembly.mm.output(f"{name}_v{c}", v[i], "m/s", f"{c} velocity of {frame.name}")
    for i, c in enumerate("xyz"):
        frame.assembly.mm.output(f"{name}_w{c}", frame.w[i], "rad/s",
                                 f"angular velocity of {frame.name} about world {c}")


def orientation_sensor(frame: Frame, name: str):
    """Outputs <name>_R[i,j]: the frame's rotation matrix (columns: its axes in the world)."""
    for i in range(3):
        for k in range(3):
            frame.assembly.mm.output(f"{name}_R[{i + 1},{k + 1}]", frame.R[i, k], "1",
                                     f"rotation matrix entry ({i + 1},{k + 1}) of {frame.name}")


def frame_sensor(frame: Frame, name: str, jacobian=False):
    """A frame's pose and motion as outputs, all in world coordinates: position <name>_x/_y/_z
    (m), rotation matrix <name>_R[i,j] (columns: the frame's axes), spatial velocity
    <name>_vx/_vy/_vz (its origin's, m/s) and <name>_wx/_wy/_wz (rad/s); with `jacobian`,
    <name>_J[r,k]: d(vx, vy, vz, wx, wy, wz)_r / d(q'_k), the frame Jacobian (pinocchio's
    LOCAL_WORLD_ALIGNED convention), 6 x n."""
    position_sensor(frame, name)
    orientation_sensor(frame, name)
    velocity_sensor(frame, name)
    if not jacobian:
        return
    a = frame.assembly
    mm = a.mm
    J = ca.jacobian(ca.vertcat(frame.v, frame.w), mm.qd)
    for r in range(6):
        for k, j in enumerate(a.coordinates):
            lin, rev = r < 3, j.kind != "prismatic"
            unit = {(True, True): "m", (True, False): "1", (False, True): "1",
                    (False, False): "rad/m"}[(lin, rev)]
            what = ("v" if lin else "w") + "xyz"[r % 3]
            mm.output(f"{name}_J[{r + 1},{k + 1}]", J[r, j.index], unit,
                      f"d {what} of {frame.name} / d rate of {j.name}")


def angle_sensor(frame: Frame, name: str):
    """Output <name>: the frame's angle about the axis of its planar chain, rad."""
    if frame.planar is None or frame.planar[0] is None:
        raise ModelError(f"angle_sensor {name}: frame {frame.name!r} is not in a planar chain")
    frame.assembly.mm.output(name, frame.planar[1], "rad", f"absolute angle of {frame.name}")


def joint_sensor(joint, name=None):
    """Outputs <name> and <name>_dot: the joint's relative position and rate."""
    j = _joint(joint, "joint_sensor")
    mm = j.frame.assembly.mm
    name = name or f"{j.name}_rel"
    mm.output(name, j.relative, j.unit, f"relative position of joint {j.name}")
    mm.output(f"{name}_dot", mm.rate(j.relative), f"{j.unit}/s", f"relative rate of {j.name}")
