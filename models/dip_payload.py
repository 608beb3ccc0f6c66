"""Cart double inverted pendulum with a payload at the tip of link 2 (seed paper 000).

Mehrez & Ramadan, "A Control Strategy for Designing an Intelligent Controller for Highly
Dynamic/Perturbed Systems". Values: the paper's Table 1, except that link 1 is 0.37 m and
link 2 0.36 m long (Table 1's L and L0 swapped): with that reading the Lagrangian of a payload
at the tip of link 2 reproduces every printed entry of A and B (section 2.2) to the printed
digits (A[4,6] = 0.022 excepted, a misprint) and the LQR gain of eq. (10) to 0.6 %; with the
values as labelled the large entries miss by up to 5 % (docs/reproduction.md, seed 000). Both link angles are
absolute, from the upward vertical (the paper's equations use cos(theta - phi)).

The equations come from the energies of multibody components (a prismatic cart joint, two
absolute-angle revolute joints, rigid bodies), not from the printed eqs. (2)-(4).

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

from cosim.modeling import System
from cosim.modeling.multibody import (Assembly, body, effort, end_stop, prismatic, revolute,
                                      spring_damper)


def model() -> System:
    a = Assembly("dip_payload", "Cart double inverted pendulum with payload (seed 000)",
                 up=(0.0, 0.0, 1.0), state_order="blocks")
    mm = a.mm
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

    # The cart slides along x; both link angles are absolute, from the upward vertical
    # (a rotation about +y takes the upward z axis towards +x).
    cart = prismatic(a.world, "y", axis="x", description="cart position")
    body(cart, "cart", mass=M)
    link1 = revolute(cart, "theta", axis="y", absolute=True,
                     description="link 1 angle from the upward vertical")
    body(link1, "link1", mass=m1, com=(0, 0, l1), inertia=(0, J1, 0))
    link2 = revolute(link1, "phi", axis="y", origin=(0, 0, L), absolute=True,
                     description="link 2 angle from the upward vertical")
    body(link2, "link2", mass=m2, com=(0, 0, l2), inertia=(0, J2, 0))
    body(link2, "payload", mass=m3, com=(0, 0, L0), inertia=(0, J3, 0))

    spring_damper(cart, damping=c1)
    spring_damper(link1, damping=c2)
    spring_damper(link2, damping=c3)            # on phi - theta: the joint's relative angle
    effort(cart, "force f on the cart")
    end_stop(cart, upper=rail, restitution=e, name="end_stop", stiffness=k_stop, damping=c_stop,
             symmetric=True)

    tip = link2.point((0, 0, L0))
    mm.output("cart_position", cart.joint.q, "m", "cart position y")
    mm.output("cart_velocity", cart.joint.qd, "m/s", "cart velocity")
    mm.output("payload_x", tip[0], "m", "horizontal position of the payload")
    mm.output("payload_height", tip[2], "m", "height of the payload above the cart joint")
    return a.build()


def geometry(p):
    """What the animation draws (cosim.animation): the rail, the cart, both links and the
    payload on the model's frames (`y` the cart, `theta` link 1, `phi` link 2)."""
    from cosim.animation.shapes import box, rod, sphere
    rail = p["rail_half_length"]
    return [box("world", (2 * rail + 0.2, 0.04, 0.02), at=(0, 0, -0.06), color="#555555"),
            box("y", (0.2, 0.12, 0.07), at=(0, 0, -0.02), color="#3b6ea5"),
            rod("theta", (0, 0, 0), (0, 0, p["L"]), 0.012, color="#d4a017"),
            sphere("theta", 0.018, color="#333333"),
            rod("phi", (0, 0, 0), (0, 0, p["L0"]), 0.01, color="#e67e22"),
            sphere("phi", 0.016, color="#333333"),
            sphere("phi", 0.03, at=(0, 0, p["L0"]), color="#c0392b")]
