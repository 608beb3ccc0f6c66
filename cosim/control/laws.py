"""Control laws as casadi `System`s, so the FMI exporter generates their C like a plant's.

Every law here follows the naming of DESIGN.md: inputs ``x[1..n]`` (the measured plant state,
in the plant's state order and units) then ``r[1..k]`` (references), outputs ``u[1..m]``; gains
are tunable parameters ``K[i,j]``; integrator/filter states are continuous states (Model
Exchange runs the continuous law); ``sample_period`` marks the law as sampled with a zero-order
hold for the Co-Simulation interface.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cosim.modeling import ModelError, System, SystemBuilder


@dataclass(frozen=True)
class Reference:
    """A reference input r[j]: which plant state (0-based index) it is the set-point of.

    `integral_of` names the state whose set-point is the time integral of this one: a
    wheel-speed set-point implies a wheel-angle set-point that advances with it. Without it,
    u = K (x_ref - x) would pull the wheel angle back to 0 and the speed could never settle
    at the reference (seed 002's law (25) uses the whole reference state vector).
    """

    state: int
    description: str
    integral_of: int | None = None


# The shortest sample period a controller FMU accepts (modelDescription min, enforced by
# fmi2SetReal): below it a communication step would hold more samples than one fmi2DoStep
# runs (CS_MAX_SAMPLES in the wrapper), and 1 us is far below any sampled law here.
SAMPLE_PERIOD_MIN = 1e-6


def controller_builder(name: str, description: str, plant: System, refs: list[Reference],
                       sample_period: float = 1e-3):
    """A builder with the measured-state and reference inputs declared; returns (b, x, r)."""
    b = SystemBuilder(name, description)
    xs = []
    for i, s in enumerate(plant.states, start=1):
        xs.append(b.input(f"x[{i}]", s.unit, f"measured {s.name} ({s.description})"))
    rs = []
    for j, ref in enumerate(refs, start=1):
        if not 0 <= ref.state < plant.nx:
            raise ModelError(f"{name}: reference r[{j}] points at state {ref.state + 1}, "
                             f"the plant has states 1..{plant.nx}")
        unit = plant.states[ref.state].unit
        rs.append(b.input(f"r[{j}]", unit, ref.description))
    b.parameter("sample_period", sample_period, "s",
                "sample period of the Co-Simulation (zero-order hold) law",
                min=SAMPLE_PERIOD_MIN)
    b.sample_period_parameter = "sample_period"
    return b, ca.vertcat(*xs), (ca.vertcat(*rs) if rs else ca.SX(0, 1))


def gain_matrix(b: SystemBuilder, name: str, K: np.ndarray, unit: str = "",
                what: str = "gain") -> ca.SX:
    """Declare every entry of K as a tunable parameter name[i,j]; returns the symbolic matrix."""
    K = np.atleast_2d(np.asarray(K, dtype=float))
    rows = []
    for i in range(K.shape[0]):
        rows.append(ca.horzcat(*[b.parameter(f"{name}[{i + 1},{j + 1}]", K[i, j], unit,
                                             f"{what} from input {j + 1} to output {i + 1}",
                                             tunable=True)
                                 for j in range(K.shape[1])]))
    return ca.vertcat(*rows)


def saturate(b: SystemBuilder, u: ca.SX, u_max, units: list[str]) -> ca.SX:
    """Clip u to +-u_max[i] (tunable parameters); no-op where u_max is None."""
    if u_max is None:
        return u
    out = []
    for i in range(u.shape[0]):
        lim = b.parameter(f"u_max[{i + 1}]", float(u_max[i]), units[i],
                          f"saturation of output u[{i + 1}] (+-)", tunable=True, positive=True)
        out.append(ca.fmin(ca.fmax(u[i], -lim), lim))
    return ca.vertcat(*out)


def reference_state(plant: System, x: ca.SX, r: ca.SX, refs: list[Reference]) -> ca.SX:
    """The state set-point: zero except where a reference r[j] sets state refs[j].state."""
    xr = [ca.SX(0)] * plant.nx
    for j, ref in enumerate(refs):
        xr[ref.state] = r[j]
    return ca.vertcat(*xr)


def reference_trajectory(b: SystemBuilder, plant: System, r: ca.SX,
                         refs: list[Reference]) -> ca.SX:
    """Like `reference_state`, plus a controller state ``r_int[j]`` (r_int' = r[j]) giving the
    set-point of the state `refs[j].integral_of`."""
    xr = [ca.SX(0)] * plant.nx
    for j, ref in enumerate(refs):
        xr[ref.state] = r[j]
    for j, ref in enumerate(refs, start=1):
        if ref.integral_of is None:
            continue
        if not 0 <= ref.integral_of < plant.nx:
            raise ModelError(f"{b.name}: reference r[{j}] integrates into state "
                             f"{ref.integral_of + 1}, the plant has states 1..{plant.nx}")
        s = plant.states[ref.integral_of]
        ri = b.state(f"r_int[{j}]", s.unit, f"set-point of {s.name}: integral of r[{j}]")
        b.derivative(ri, r[j - 1])
        xr[ref.integral_of] = ri
    return ca.vertcat(*xr)


def declare_outputs(b: SystemBuilder, u: ca.SX, units: list[str], descriptions: list[str]):
    for i in range(u.shape[0]):
        b.output(f"u[{i + 1}]", u[i], units[i], descriptions[i])


def finish_law(b: SystemBuilder, plant: System, u: ca.SX, u_max, sample_period: float) -> System:
    """Saturate the command, declare it as the outputs u[i] (the plant's inputs) and build."""
    units = [v.unit for v in plant.inputs]
    u = saturate(b, u, u_max, units)
    declare_outputs(b, u, units, [f"command for plant input {v.name}: {v.description}"
                                  for v in plant.inputs])
    b.default_step = sample_period
    return b.build()


def state_feedback(name: str, description: str, plant: System, K, refs: list[Reference],
                   u_max=None, sample_period: float = 1e-3) -> System:
    """u = -K (x - x_ref): LQ/LQR (x_ref set by the references), optionally saturated."""
    K = np.atleast_2d(np.asarray(K, dtype=float))
    if K.shape != (plant.nu, plant.nx):
        raise ModelError(f"{name}: K is {K.shape}, the plant needs {(plant.nu, plant.nx)}")
    b, x, r = controller_builder(name, description, plant, refs, sample_period)
    Ks = gain_matrix(b, "K", K, what="state-feedback gain")
    u = -Ks @ (x - reference_trajectory(b, plant, r, refs))
    return finish_law(b, plant, u, u_max, sample_period)


def integral_unit(unit: str) -> str:
    """Unit of the time integral of a quantity in `unit`: "rad/s" -> "rad", "rad" -> "rad.s".

    In a unit expression '/' divides by the one factor after it, so "rad/s.s" would also read
    as rad; the simplified form is what readers expect to see."""
    if unit.endswith("/s") and "(" not in unit:
        return unit[:-2]
    return f"{unit}.s" if unit and unit != "1" else "s"


def integral_state_feedback(name: str, description: str, plant: System, K, refs: list[Reference],
                            u_max=None, sample_period: float = 1e-3) -> System:
    """LQI (seed 002, eq. 20-27): e_j' = r_j - x[refs[j].state], u = -K [x - x_ref; e].

    K is m x (n + k): the state part then the integrator part, as `linear.lqi` returns it.
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    k = len(refs)
    if K.shape != (plant.nu, plant.nx + k):
        raise ModelError(f"{name}: K is {K.shape}, expected {(plant.nu, plant.nx + k)} "
                         "(state gains then integrator gains)")
    b, x, r = controller_builder(name, description, plant, refs, sample_period)
    es = []
    for j, ref in enumerate(refs, start=1):
        s = plant.states[ref.state]
        e = b.state(f"e[{j}]", integral_unit(s.unit), f"integral of r[{j}] - {s.name}")
        b.derivative(e, r[j - 1] - x[ref.state])
        es.append(e)
    xr = reference_trajectory(b, plant, r, refs)
    Ks = gain_matrix(b, "K", K, what="LQI gain (state then integrator)")
    u = -Ks @ ca.vertcat(x - xr, *es)
    return finish_law(b, plant, u, u_max, sample_period)


def pd_gravity_compensation(name: str, description: str, plant: System, Kp, Kd,
                            u_max=None, sample_period: float = 1e-3) -> System:
    """Joint-space PD with gravity compensation for a robot plant x = [q; q']:
    u = Kp (r - q) - Kd q' + g(q), r[1..n] the joint set-points, g(q) the plant's own gravity
    torques (its inverse dynamics at q' = q'' = 0, parameters at their defaults). Kp, Kd are
    tunable diagonal gains Kp[i], Kd[i]."""
    n = plant.nu
    if plant.nx != 2 * n:
        raise ModelError(f"{name}: needs a plant with states [q; q'] and one effort per joint "
                         f"(nx = 2 nu), got nx = {plant.nx}, nu = {plant.nu}")
    ID = plant.extras.get("inverse_dynamics_recursive", plant.extras.get("inverse_dynamics"))
    if ID is None:
        raise ModelError(f"{name}: the plant exposes no inverse dynamics (a MechanicalModel)")
    refs = [Reference(i, f"set-point of {plant.states[i].name}") for i in range(n)]
    b, x, r = controller_builder(name, description, plant, refs, sample_period)
    kp, kd = (np.broadcast_to(np.asarray(K, dtype=float), (n,)) for K in (Kp, Kd))
    units = [v.unit for v in plant.inputs]
    Kps = ca.vertcat(*[b.parameter(f"Kp[{i + 1}]", kp[i], f"{units[i]}/{plant.states[i].unit}",
                                   f"stiffness gain of joint {i + 1}", tunable=True, min=0.0)
                       for i in range(n)])
    Kds = ca.vertcat(*[b.parameter(f"Kd[{i + 1}]", kd[i],
                                   f"{units[i]}.s/{plant.states[i].unit}",
                                   f"damping gain of joint {i + 1}", tunable=True, min=0.0)
                       for i in range(n)])
    q, qd = x[:n], x[n:]
    g = ID(q, ca.DM.zeros(n), ca.DM.zeros(n), plant.p0)
    u = Kps * (r - q) - Kds * qd + g
    return finish_law(b, plant, u, u_max, sample_period)


def task_space_pd_gravity_compensation(name: str, description: str, plant: System, frame: str,
                                       Kp, Kd, Ko, Dw, R_ref=None, Dq=0.0, u_max=None,
                                       sample_period: float = 1e-3) -> System:
    """Cartesian PD of one frame with gravity compensation, for a robot plant x = [q; q']
    built with that frame's outputs and Jacobian (from_urdf(frames=[frame], jacobians=True)):

        F = [Kp (r - p) - Kd v ;  Ko e_R - Dw w],   e_R = 1/2 sum_i R[:, i] x R_ref[:, i]
        u = J(q)^T F + g(q) - Dq q'

    p, v, w: the frame's position, origin velocity and angular velocity (world); J its 6 x n
    Jacobian; r[1..3] the position set-point (m, inputs); R_ref the orientation set-point
    (tunable parameters R_ref[i,j], default `R_ref` or the identity); e_R the small-angle
    orientation error (world axes); g(q) the plant's own gravity torques; Dq a joint damping
    for the motions the task does not see (a robot with more than 6 joints). Kp, Kd, Ko,
    Dw, Dq: tunable scalars (N/m, N.s/m, N.m/rad, N.m.s/rad, N.m.s/rad). At rest on the
    set-point u = g(q): no steady-state error."""
    n = plant.nu
    if plant.nx != 2 * n:
        raise ModelError(f"{name}: needs a plant with states [q; q'] and one effort per joint "
                         f"(nx = 2 nu), got nx = {plant.nx}, nu = {plant.nu}")
    ID = plant.extras.get("inverse_dynamics_recursive", plant.extras.get("inverse_dynamics"))
    out = {v.name: k for k, v in enumerate(plant.outputs)}
    need = [f"{frame}_{c}" for c in "xyz"] + [f"{frame}_J[6,{n}]"]
    if ID is None or any(m not in out for m in need):
        raise ModelError(f"{name}: the plant needs inverse dynamics and the outputs of frame "
                         f"{frame!r} with its Jacobian (from_urdf(frames=[{frame!r}], "
                         "jacobians=True))")
    b, x, _ = controller_builder(name, description, plant, [], sample_period)
    r = ca.vertcat(*[b.input(f"r[{i + 1}]", "m", f"{c} position set-point of {frame}")
                     for i, c in enumerate("xyz")])
    R0 = np.eye(3) if R_ref is None else np.asarray(R_ref, dtype=float)
    if R0.shape != (3, 3) or not np.allclose(R0.T @ R0, np.eye(3), atol=1e-9):
        raise ModelError(f"{name}: R_ref must be a 3x3 rotation matrix")
    Rr = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            Rr[i, j] = b.parameter(f"R_ref[{i + 1},{j + 1}]", R0[i, j], "1",
                                   f"orientation set-point of {frame}, entry ({i + 1},{j + 1})",
                                   tunable=True)
    gains = {}
    for key, val, unit, what in (("Kp", Kp, "N/m", "position stiffness"),
                                 ("Kd", Kd, "N.s/m", "linear damping"),
                                 ("Ko", Ko, "N.m/rad", "orientation stiffness"),
                                 ("Dw", Dw, "N.m.s/rad", "angular damping"),
                                 ("Dq", Dq, "N.m.s/rad", "joint damping")):
        gains[key] = b.parameter(key, float(val), unit, f"{what} of the task-space PD",
                                 tunable=True, min=0.0)
    y = plant.g(x, ca.DM.zeros(plant.nu), plant.p0)
    pick = (lambda nm: y[out[nm]])
    p = ca.vertcat(*[pick(f"{frame}_{c}") for c in "xyz"])
    R = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            R[i, j] = pick(f"{frame}_R[{i + 1},{j + 1}]")
    J = ca.SX(6, n)
    for i in range(6):
        for k in range(n):
            J[i, k] = pick(f"{frame}_J[{i + 1},{k + 1}]")
    q, qd = x[:n], x[n:]
    tw = J @ qd
    e_R = 0.5 * sum((ca.cross(R[:, i], Rr[:, i]) for i in range(3)), ca.SX.zeros(3, 1))
    F = ca.vertcat(gains["Kp"] * (r - p) - gains["Kd"] * tw[:3],
                   gains["Ko"] * e_R - gains["Dw"] * tw[3:])
    g = ID(q, ca.DM.zeros(n), ca.DM.zeros(n), plant.p0)
    u = J.T @ F + g - gains["Dq"] * qd
    return finish_law(b, plant, u, u_max, sample_period)
