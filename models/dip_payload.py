"""Cart double inverted pendulum with a payload at the tip of link 2 (seed paper 000).

Mehrez & Ramadan, "A Control Strategy for Designing an Intelligent Controller for Highly
Dynamic/Perturbed Systems". Values: the paper's Table 1, except that link 1 is 0.37 m and
link 2 0.36 m long (Table 1's L and L0 swapped): with that reading the Lagrangian of a payload
at the tip of link 2 reproduces every printed entry of A and B (section 2.2) to the printed
digits (A[4,6] = 0.022 excepted, a misprint) and the LQR gain of eq. (10) to 0.6 %; with the
values as labelled the large entries miss by up to 5 % (docs/reproduction.md, seed 000). Both link angles are
absolute, from the upward vertical (the paper's equations use cos(theta - phi)).

The equations come from the energies, not from the printed eqs. (2)-(4).

End stops: the cart runs on a rail |y| <= rail_half_length. Leaving it fires the state event
`end_stop` (FMU output `end_stop_count`). Its reset is the impulse of a rigid stop on the cart:
the cart velocity becomes -restitution * y_dot and, because the links are pinned to the cart,
the same impulse changes the link rates through the mass matrix (dq' = M^-1 e_y * impulse).
Inside the rail the dynamics are untouched. An impulse alone cannot hold a cart that is
pressed against the stop (it arrives with vanishing speed, or a controller keeps pushing):
it would slip through and run off along an endless rail. So beyond the rail end a stiff
spring-damper (`stop_stiffness`, `stop_damping`) pushes it back: a fallen pendulum leaves
the cart resting at the stop, f/k into it (0.5 mm for a 50 N push). An unsaturated
controller chasing a pendulum that spins over can command tens of kN, and then the cart
presses centimetres into the stop: the run has failed long before (see the verdicts).
"""
from __future__ import annotations

import casadi as ca

from cosim.modeling import MechanicalModel, System


def model() -> System:
    mm = MechanicalModel("dip_payload", "Cart double inverted pendulum with payload (seed 000)",
                         state_order="blocks")
    # Table 1 of the paper.
    M = mm.parameter("M", 1.67, "kg", "mass of the cart assembly", positive=True)
    m1 = mm.parameter("m1", 0.205, "kg", "mass of the first link assembly", positive=True)
    m2 = mm.parameter("m2", 0.178, "kg", "mass of the second link assembly", positive=True)
    m3 = mm.parameter("m3", 0.432, "kg", "payload mass at the tip of link 2 (Table 2: R(3))",
                      tunable=True, min=0.0)
    l1 = mm.parameter("l1", 0.178, "m", "cart joint to centre of mass of link 1", positive=True)
    l2 = mm.parameter("l2", 0.115, "m", "elbow to centre of mass of link 2", positive=True)
    # Table 1 prints L = 0.36 and L0 = 0.37: swapped (the printed A and B need this reading).
    L = mm.parameter("L", 0.37, "m", "length of link 1", positive=True)
    L0 = mm.parameter("L0", 0.36, "m", "length of link 2 (payload sits at its tip)",
                      positive=True)
    J1 = mm.parameter("J1", 0.0041, "kg.m2", "inertia of link 1 about its centre", min=0.0)
    J2 = mm.parameter("J2", 0.0024, "kg.m2", "inertia of link 2 about its centre", min=0.0)
    J3 = mm.parameter("J3", 0.00014, "kg.m2", "inertia of the payload about its centre",
                      min=0.0)
    c1 = mm.parameter("c1", 0.21, "N.s/m", "viscous friction cart - rail", min=0.0)
    c2 = mm.parameter("c2", 0.002, "N.m.s/rad", "viscous friction cart - link 1", min=0.0)
    c3 = mm.parameter("c3", 0.002, "N.m.s/rad", "viscous friction link 1 - link 2", min=0.0)
    rail = mm.parameter("rail_half_length", 0.5, "m",
                        "the cart can travel +-rail_half_length from the rail centre",
                        positive=True)
    e = mm.parameter("restitution", 0.5, "1",
                     "end-stop restitution: cart velocity after impact = -restitution * before",
                     min=0.0, max=1.0)

    k_stop = mm.parameter("stop_stiffness", 1e5, "N/m",
                          "stiffness of the end stop beyond the rail end", positive=True)
    c_stop = mm.parameter("stop_damping", 1e3, "N.s/m",
                          "damping of the end stop beyond the rail end", min=0.0)

    y, yd = mm.coordinate("y", "m", "cart position")
    th, thd = mm.coordinate("theta", "rad", "link 1 angle from the upward vertical")
    ph, phd = mm.coordinate("phi", "rad", "link 2 angle from the upward vertical")

    mm.body(M, (y, 0))
    mm.body(m1, (y + l1 * ca.sin(th), l1 * ca.cos(th)), angle=th, inertia=J1)
    mm.body(m2, (y + L * ca.sin(th) + l2 * ca.sin(ph), L * ca.cos(th) + l2 * ca.cos(ph)),
            angle=ph, inertia=J2)
    tip = (y + L * ca.sin(th) + L0 * ca.sin(ph), L * ca.cos(th) + L0 * ca.cos(ph))
    mm.body(m3, tip, angle=ph, inertia=J3)

    mm.damper(c1, y)
    mm.damper(c2, th)
    mm.damper(c3, ph - th)

    f = mm.input("u[1]", "N", "force f on the cart")
    mm.force(f, y)
    # Backstop beyond the rail end (zero inside the rail, so the free dynamics are exact there).
    beyond = ca.fabs(y) > rail
    mm.force(ca.if_else(beyond, -ca.sign(y) * k_stop * (ca.fabs(y) - rail) - c_stop * yd, 0), y)

    mm.output("cart_position", y, "m", "cart position y")
    mm.output("cart_velocity", yd, "m/s", "cart velocity")
    mm.output("payload_x", tip[0], "m", "horizontal position of the payload")
    mm.output("payload_height", tip[1], "m", "height of the payload above the cart joint")

    # Rigid end stop: impulse on the cart coordinate (the rail pushes only on the cart).
    mass = ca.hessian(mm.T, mm.qd)[0]
    col = ca.solve(mass, ca.DM([1.0, 0.0, 0.0]))  # M^-1 e_y
    qd = mm.qd
    qd_after = qd - (1 + e) * yd * col / col[0]
    # Reset only when moving outward, so a master that ignores `direction` cannot bounce the
    # cart back out when it re-enters the rail.
    outward = y * yd > 0
    reset = {s: ca.if_else(outward, new, s) for s, new in
             ((yd, qd_after[0]), (thd, qd_after[1]), (phd, qd_after[2]))}
    mm.state_event("end_stop", (y * y - rail * rail) / (2 * rail), reset, direction=+1,
                   description="cart reaches either end of the rail (|y| = rail_half_length)")
    return mm.build()
