"""The recursive back-end: articulated-body forward dynamics (and Newton-Euler inverse
dynamics) generated in casadi from an assembly's tree, for robots with many joints.

Lagrange on the energies costs O(n^3) and more in expression size (M by second derivatives,
then a symbolic solve); the articulated-body algorithm forms q'' in O(n) from the same tree and
inertias. Spatial vectors are [angular; linear] in each link's own frame (Featherstone's
convention). The generalised forces other than gravity (efforts, motors, springs, dampers,
friction) are taken from the same declarations the energy route uses, so both routes model the
same thing; tests hold them against each other and against an independent library.

Restricted to trees of relative joints without mimic couplings: an absolute angle or a mimic
joint needs the energy route (a clear error says so).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..system import ModelError
from .frames import rotation, skew


def _X(R, p):
    """Motion transform from a parent frame to a child frame at (R, p) in parent coordinates."""
    E = R.T
    Z = ca.SX.zeros(3, 3)
    return ca.vertcat(ca.horzcat(E, Z), ca.horzcat(-E @ skew(p), E))


def _crm(v):
    w, v0 = skew(v[:3]), skew(v[3:])
    return ca.vertcat(ca.horzcat(w, ca.SX.zeros(3, 3)), ca.horzcat(v0, w))


def _crf(v):
    return -_crm(v).T


def _spatial_inertia(m, c, Ic):
    C = skew(c)
    return ca.vertcat(ca.horzcat(Ic + m * (C @ C.T), m * C), ca.horzcat(m * C.T, m * ca.SX.eye(3)))


class _BaseLink:
    """The free-flying root of a floating-base tree: it carries the bodies of the root link;
    its velocity is the base twist, not a joint's."""
    joint = None
    parent = None

    def __init__(self):
        self.I = ca.SX.zeros(6, 6)


class _Link:
    def __init__(self, joint, parent, RT, pT):
        self.joint, self.parent, self.RT, self.pT = joint, parent, RT, pT
        a = ca.DM(joint.axis)
        z = ca.DM.zeros(3, 1)
        self.S = ca.vertcat(a, z) if joint.kind == "revolute" else ca.vertcat(z, a)
        self.I = ca.SX.zeros(6, 6)

    def transform(self):
        j = self.joint
        if j.kind == "revolute":
            return _X(self.RT @ rotation(j.axis, j.q), self.pT)
        return _X(self.RT, self.pT + self.RT @ ca.DM(j.axis) * j.q)


def links(assembly):
    """The movable links in tree order, each with its parent link, the constant placement of
    its joint on the parent link's frame, and the spatial inertia of every body it carries."""
    out, where = [], {}

    def visit(frame, link, R, p, joint=None):
        """Record `frame` at pose (R, p) in the frame of `link` (None: the world/ground), or,
        for a joint's frame, the new link it starts; the children to visit next."""
        if joint is not None and joint != "base":   # appended when visited (recursion order)
            link = _Link(joint, link, R, p)
            out.append(link)
            R, p = ca.SX.eye(3), ca.SX.zeros(3, 1)
        where[id(frame)] = (link, R, p)
        nxt = []
        for child in frame.children:
            if getattr(child, "floating", None) is not None:
                base = _BaseLink()          # the floating root (its frame visited next)
                out.append(base)
                nxt.append((child, base, ca.SX.eye(3), ca.SX.zeros(3, 1), "base"))
                continue
            R0, p0 = child.placement
            Rc, pc = R @ R0, p + R @ p0
            j = child.joint
            if j is None:
                nxt.append((child, link, Rc, pc))
                continue
            if j.mimic is not None and j.mimic[0] == "expression":
                raise ModelError(f"{assembly.name}: driven joint {j.name} needs the energy "
                                 "back-end (backend='energy')")
            if j.absolute:
                raise ModelError(f"{assembly.name}: joint {j.name} has an absolute angle; the "
                                 "recursive back-end needs relative joints (backend='energy')")
            nxt.append((child, link, Rc, pc, j))
        return nxt

    # depth first in the tree's order, as a recursion would, without its depth limit
    pending = [iter([(assembly.world, None, ca.SX.eye(3), ca.SX.zeros(3, 1))])]
    while pending:
        step = next(pending[-1], None)
        if step is None:
            pending.pop()
            continue
        pending.append(iter(visit(*step)))
    for frame, m, c, Ic in assembly.bodies:
        link, R, p = where[id(frame)]
        if link is not None:
            link.I = link.I + _spatial_inertia(m, p + R @ c, R @ Ic @ R.T)
    return out  # parents before children; coordinates by joint.index (any order)


def _taus(assembly):
    """Generalised forces other than gravity, from the shared declarations."""
    mm = assembly.mm
    q, qd = mm.q, mm.qd
    return (-ca.gradient(mm.V - assembly.gravity_V, q) - ca.gradient(mm.D, qd)
            + mm.generalised_forces())


def _gravity_acceleration(assembly):
    # The base accelerates upward at g: gravity acts on every body without a force term.
    return ca.vertcat(ca.SX.zeros(3, 1), -ca.DM(assembly.g))


def _check_kinetic_energy(assembly):
    """The recursive route knows bodies and joint armatures only: any other kinetic energy a
    component declared (a rotor on a moving carrier, a hand-written term) needs Lagrange."""
    mm = assembly.mm
    known = assembly.body_T
    for j in assembly.coordinates:
        known = known + 0.5 * j.armature * j.qd * j.qd
    syms = ca.symvar(ca.vertcat(mm.T, known))
    f = ca.Function("dT", syms, [mm.T - known, mm.T])
    rng = np.random.default_rng(7)
    for _ in range(2):
        diff, T = (float(v) for v in f(*[rng.uniform(0.5, 1.5) for _ in syms]))
        if abs(diff) > 1e-9 * max(1.0, abs(T)):
            raise ModelError(f"{assembly.name}: a component added kinetic energy that is not a "
                             "body or a joint armature (e.g. rotor_inertia); use "
                             "backend='energy'")


def forward_dynamics(assembly):
    """q'' by the articulated-body algorithm (Featherstone 2008, table 7.1)."""
    if any(j.mimic is not None for j in assembly.joints):
        return forward_dynamics_coupled(assembly)
    _check_kinetic_energy(assembly)
    L = links(assembly)
    tau = _taus(assembly)
    idx = {id(l): i for i, l in enumerate(L)}
    X, v, c, IA, pA = [], [], [], [], []
    for l in L:
        Xi = l.transform()
        vJ = l.S * l.joint.qd
        if l.parent is None:
            vi, ci = vJ, ca.SX.zeros(6, 1)
        else:
            vi = Xi @ v[idx[id(l.parent)]] + vJ
            ci = _crm(vi) @ vJ
        X.append(Xi), v.append(vi), c.append(ci)
        IA.append(l.I)
        pA.append(_crf(vi) @ (l.I @ vi))
    U, d, u = [None] * len(L), [None] * len(L), [None] * len(L)
    for i in reversed(range(len(L))):
        l = L[i]
        U[i] = IA[i] @ l.S
        d[i] = ca.dot(l.S, U[i]) + l.joint.armature
        u[i] = tau[l.joint.index] - ca.dot(l.S, pA[i])
        if l.parent is not None:
            k = idx[id(l.parent)]
            Ia = IA[i] - (U[i] @ U[i].T) / d[i]
            pa = pA[i] + Ia @ c[i] + U[i] * (u[i] / d[i])
            IA[k] = IA[k] + X[i].T @ Ia @ X[i]
            pA[k] = pA[k] + X[i].T @ pa
    a0 = _gravity_acceleration(assembly)
    acc, qdd = [None] * len(L), [None] * len(L)
    for i, l in enumerate(L):
        ap = a0 if l.parent is None else acc[idx[id(l.parent)]]
        ai = X[i] @ ap + c[i]
        qdd[l.joint.index] = (u[i] - ca.dot(U[i], ai)) / d[i]
        acc[i] = ai + l.S * qdd[l.joint.index]
    return ca.vertcat(*qdd)


def _coupling(joint):
    """(coordinate index, factor): a joint's motion is factor * that coordinate's (mimic)."""
    if joint.mimic is None:
        return joint.index, 1.0
    master, mult, _ = joint.mimic
    return master.index, mult


def _rnea(assembly, L, qdd, velocities=True, gravity=True):
    """Reduced joint forces G' tau(q, q', G q'') by Newton-Euler over the links; a mimic
    link moves with (and loads) its master coordinate."""
    n = len(assembly.coordinates)
    idx = {id(l): i for i, l in enumerate(L)}
    X, f, v, a = [], [], [], []
    a0 = _gravity_acceleration(assembly) if gravity else ca.SX.zeros(6, 1)
    for l in L:
        Xi = l.transform()
        k, m = _coupling(l.joint)
        vJ = l.S * l.joint.qd if velocities else ca.SX.zeros(6, 1)
        qi = m * qdd[k]
        if l.parent is None:
            vi, ai = vJ, Xi @ a0 + l.S * qi
        else:
            p = idx[id(l.parent)]
            vi = Xi @ v[p] + vJ
            ai = Xi @ a[p] + l.S * qi + (_crm(vi) @ vJ if velocities else 0)
        X.append(Xi), v.append(vi), a.append(ai)
        f.append(l.I @ ai + (_crf(vi) @ (l.I @ vi) if velocities else 0))
    tau = [ca.SX(0)] * n
    for i in reversed(range(len(L))):
        l = L[i]
        k, m = _coupling(l.joint)
        tau[k] = tau[k] + m * (ca.dot(l.S, f[i]) + l.joint.armature * m * qdd[k])
        if l.parent is not None:
            p = idx[id(l.parent)]
            f[p] = f[p] + X[i].T @ f[i]
    return ca.vertcat(*tau)


def forward_dynamics_coupled(assembly):
    """q'' for a tree with mimic couplings: M = G' M_tree G column by column and the bias
    from Newton-Euler, then one symbolic solve (n Newton-Euler passes; ABA has no place for
    a coupling between branches)."""
    _check_kinetic_energy(assembly)
    L = links(assembly)
    n = len(assembly.coordinates)
    h = _rnea(assembly, L, ca.SX.zeros(n, 1))
    cols = [_rnea(assembly, L, ca.DM.eye(n)[:, k], velocities=False, gravity=False)
            for k in range(n)]
    return ca.solve(ca.horzcat(*cols), _taus(assembly) - h)


def inverse_dynamics(assembly, qdd):
    """tau = M(q) q'' + h(q, q') by recursive Newton-Euler (conservative part, as the energy
    route's `inverse_dynamics` extra)."""
    return _rnea(assembly, links(assembly), qdd)


def mass_matrix_function(assembly, p):
    """M(q, p) as a casadi Function whose graph calls one Newton-Euler function (O(n) in
    size) once per column: M e_k = tau(q, 0, e_k) without gravity. O(n) in expression size,
    where the energies' Hessian is O(n^2)."""
    L = links(assembly)
    mm = assembly.mm
    n = len(assembly.coordinates)
    qdd = ca.SX.sym("qdd", n)
    tau = ca.Function("M_col", [mm.q, qdd, p],
                      [_rnea(assembly, L, qdd, velocities=False, gravity=False)])
    q_mx, p_mx = ca.MX.sym("q", n), ca.MX.sym("p", p.shape[0])
    cols = [tau(q_mx, ca.DM.eye(n)[:, k], p_mx) for k in range(n)]
    return ca.Function("M", [q_mx, p_mx], [ca.horzcat(*cols)], ["q", "p"], ["M"])


def _link_functions(kind):
    """The three ABA steps of one link as casadi Functions of its joint variables, its
    neighbours' quantities and its constants (placement RT, pT, axis, spatial inertia,
    armature), so that every link of a kind shares one compiled function."""
    q, qd, vp = ca.SX.sym("q"), ca.SX.sym("qd"), ca.SX.sym("vp", 6)
    RT, pT, ax = ca.SX.sym("RT", 3, 3), ca.SX.sym("pT", 3), ca.SX.sym("axis", 3)
    I, arm = ca.SX.sym("I", 6, 6), ca.SX.sym("armature")
    IA, pA, c = ca.SX.sym("IA", 6, 6), ca.SX.sym("pA", 6), ca.SX.sym("c", 6)
    tau, ap = ca.SX.sym("tau"), ca.SX.sym("ap", 6)
    U_, d_, u_ = ca.SX.sym("U", 6), ca.SX.sym("d"), ca.SX.sym("u")
    z3 = ca.SX.zeros(3, 1)
    if kind == "revolute":
        K = skew(ax)
        X = _X(RT @ (ca.SX.eye(3) + ca.sin(q) * K + (1 - ca.cos(q)) * (K @ K)), pT)
        S = ca.vertcat(ax, z3)
    else:
        X = _X(RT, pT + RT @ ax * q)
        S = ca.vertcat(z3, ax)
    geo = [RT, pT, ax]
    vJ = S * qd
    v = X @ vp + vJ
    out = ca.Function(f"aba_out_{kind}", [q, qd, vp] + geo + [I],
                      [v, _crm(v) @ vJ, _crf(v) @ (I @ v)])
    U = IA @ S
    d = ca.dot(S, U) + arm
    u = tau - ca.dot(S, pA)
    Ia = IA - (U @ U.T) / d
    pa = pA + Ia @ c + U * (u / d)
    inward = ca.Function(f"aba_in_{kind}", [q, IA, pA, c, tau, arm] + geo,
                         [U, d, u, X.T @ Ia @ X, X.T @ pa])
    a = X @ ap + c
    qdd = (u_ - ca.dot(U_, a)) / d_
    acc = ca.Function(f"aba_acc_{kind}", [q, ap, c, U_, d_, u_] + geo,
                      [qdd, a + S * qdd])
    return out, inward, acc


def forward_dynamics_calls(assembly, p):
    """q''(q, q', tau, p) by the articulated-body algorithm as an MX graph that calls three
    small casadi Functions per link (outward velocities, inward articulated inertias, outward
    accelerations), shared by all links of a kind, for code generation: the C of one huge SX
    expression makes gcc's register allocation superlinear (a 40-joint chain took 150 s at
    -O2); here the generated functions do not grow with the robot and the one that wires
    them grows linearly. The operations of forward_dynamics; trees without mimic couplings
    whose geometry and inertias are numbers (a URDF's), else None."""
    if any(j.mimic is not None for j in assembly.joints):
        return None
    L = links(assembly)
    if any(ca.symvar(ca.vertcat(ca.vec(l.I), ca.vec(l.RT), l.pT, l.joint.armature))
           for l in L):
        return None
    n = len(assembly.coordinates)
    idx = {id(l): i for i, l in enumerate(L)}
    kinds = {k: _link_functions(k) for k in {l.joint.kind for l in L}}

    def num(e):
        return ca.DM(ca.evalf(ca.SX(e)))

    q, qd, tau, P = ca.MX.sym("q", n), ca.MX.sym("qd", n), ca.MX.sym("tau", n), \
        ca.MX.sym("p", p.shape[0])
    geo = [[num(l.RT), num(l.pT), ca.DM(l.joint.axis)] for l in L]
    v, c, IA, pA = [None] * len(L), [None] * len(L), [None] * len(L), [None] * len(L)
    for i, l in enumerate(L):
        k = l.joint.index
        vp = ca.MX.zeros(6, 1) if l.parent is None else v[idx[id(l.parent)]]
        v[i], c[i], pA[i] = kinds[l.joint.kind][0](q[k], qd[k], vp, *geo[i], num(l.I))
        IA[i] = ca.MX(num(l.I))
    U, d, u = [None] * len(L), [None] * len(L), [None] * len(L)
    for i in reversed(range(len(L))):
        l = L[i]
        k = l.joint.index
        U[i], d[i], u[i], IAc, pAc = kinds[l.joint.kind][1](
            q[k], IA[i], pA[i], c[i], tau[k], num(l.joint.armature), *geo[i])
        if l.parent is not None:
            m = idx[id(l.parent)]
            IA[m] = IA[m] + IAc
            pA[m] = pA[m] + pAc
    a0 = ca.MX(num(_gravity_acceleration(assembly)))
    acc, qdd = [None] * len(L), [None] * n
    for i, l in enumerate(L):
        k = l.joint.index
        ap = a0 if l.parent is None else acc[idx[id(l.parent)]]
        qdd[k], acc[i] = kinds[l.joint.kind][2](q[k], ap, c[i], U[i], d[i], u[i], *geo[i])
    return ca.Function("aba_calls", [q, qd, tau, P], [ca.vertcat(*qdd)],
                       ["q", "qd", "tau", "p"], ["qdd"])


def forward_dynamics_floating(assembly):
    """(q'', a_base) of a floating-base tree by the articulated-body algorithm with a free
    root (Featherstone 2008, section 9.3): the base's spatial acceleration solves
    IA_0 a'_0 = -pA_0 in a frame falling with gravity (a' = a - a_gravity, so no body needs a
    gravity force), then a_0 = a'_0 + a_gravity in the base's axes."""
    if any(j.mimic is not None for j in assembly.joints):
        raise ModelError(f"{assembly.name}: mimic joints with a floating base are not supported")
    _check_kinetic_energy(assembly)
    L = links(assembly)
    base = assembly.base
    if not L or not isinstance(L[0], _BaseLink):
        raise ModelError(f"{assembly.name}: the floating base must be the root of the tree")
    tau = _taus(assembly)
    idx = {id(l): i for i, l in enumerate(L)}
    v0 = ca.vertcat(base.w, base.v)
    X, v, c, IA, pA = [None], [v0], [ca.SX.zeros(6, 1)], [L[0].I], [_crf(v0) @ (L[0].I @ v0)]
    for l in L[1:]:
        Xi = l.transform()
        vJ = l.S * l.joint.qd
        vi = Xi @ v[idx[id(l.parent)]] + vJ
        X.append(Xi), v.append(vi), c.append(_crm(vi) @ vJ)
        IA.append(l.I)
        pA.append(_crf(vi) @ (l.I @ vi))
    U, d, u = [None] * len(L), [None] * len(L), [None] * len(L)
    for i in reversed(range(1, len(L))):
        l = L[i]
        U[i] = IA[i] @ l.S
        d[i] = ca.dot(l.S, U[i]) + l.joint.armature
        u[i] = tau[l.joint.index] - ca.dot(l.S, pA[i])
        k = idx[id(l.parent)]
        Ia = IA[i] - (U[i] @ U[i].T) / d[i]
        pa = pA[i] + Ia @ c[i] + U[i] * (u[i] / d[i])
        IA[k] = IA[k] + X[i].T @ Ia @ X[i]
        pA[k] = pA[k] + X[i].T @ pa
    acc = [-ca.solve(IA[0], pA[0])] + [None] * (len(L) - 1)
    qdd = [None] * len(assembly.coordinates)
    for i in range(1, len(L)):
        l = L[i]
        ai = X[i] @ acc[idx[id(l.parent)]] + c[i]
        qdd[l.joint.index] = (u[i] - ca.dot(U[i], ai)) / d[i]
        acc[i] = ai + l.S * qdd[l.joint.index]
    g_base = base.R.T @ ca.DM(assembly.g)            # gravity in the base's axes
    return ca.vertcat(*qdd), acc[0] + ca.vertcat(ca.SX.zeros(3, 1), g_base)
