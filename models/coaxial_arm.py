"""Statically stable coaxial two-wheel robot carrying a two-link arm (seed paper 002).

Yasui, Sasaki, Matsushita, Muguro, Njeri & Mulembo, "Equilibrium Control of Robot Arm Tip
Mounted on a Transfer Coaxial Two-Wheel Robot" (JNTE 2023). Geometry: eqs. (1)-(4).

Parameters: the paper's Table 2 is missing from the text. The values below are the set
identified (docs/reproduction.md, seed 002) by fitting this Lagrangian model to the paper's printed
LQI gains (Table 3): 29 of the 30 gains to print precision. Only 13 combinations of them are
fixed by the gains (listed there); the split into raw masses and lengths is a choice.
Friction: the paper's identified Cp1 = 0.045, Cp3 = 0.004, Cc = 0.430, and Cp2 = 0.028 (the
text prints 0.004, but the printed gains need 0.028).

Coordinates: the paper's eq. (6) state, declared directly as the absolute angles
theta1 (body 1), theta12 = theta1 + theta2 (body 2), theta123 = theta1 + theta2 + theta3
(body 3, the arm tip), and the wheel angle phi relative to body 1 (the wheel turns at
phi' + theta1' absolutely and rolls without slip: axle at x = r (phi + theta1)). The energies
are coordinate-invariant; dissipation and motor torques are written on the relative joint
rates, exactly the fit's assumptions: D = 1/2 (Cp1 theta1'^2 + Cp2 theta2'^2 + Cp3 theta3'^2
+ Cc phi'^2), motor torques a_p2 u_p2 on theta2, a_p3 u_p3 on theta3, a_c u_c on phi.

The wheel coordinate is named `wheel_angle` (states wheel_angle, wheel_angle_dot) so that the
named outputs `phi` and `phi_dot` (the paper's wheel angle and speed) can keep the paper's names.

Payload: a point mass `m_tray` (tunable, default 0 kg, so the identified model is unchanged)
at `l_tray` from the body-3 joint along body 3 — the tray at the arm tip. Body 3's length is
not in the paper; l_tray = 0.06 m (twice its centre-of-gravity distance l3) is our guess.

Declared from multibody components: the axle a joint driven by the rolling relation, the
three bodies on absolute-angle revolute joints, the wheel a relative joint on body 1.
"""
from __future__ import annotations

from cosim.modeling import System
from cosim.modeling.multibody import (Assembly, body, driven, effort, point_mass, revolute,
                                      rotor_inertia, spring_damper)


def model() -> System:
    a = Assembly("coaxial_arm", "Coaxial two-wheel robot with a two-link arm (seed 002)",
                 state_order="blocks", shared_heights=True)
    mm = a.mm
    # The paper's Simulink step (0.1 ms): closed loops on this plant have poles near -2e4 rad/s.
    mm.default_step = 1e-4
    P = mm.parameter
    r = P("r", 0.15, "m", "wheel radius", positive=True)
    d = P("d", 0.05, "m", "axle to the body-2 joint", positive=True)
    L2 = P("L2", 0.07, "m", "length of body 2 (body-2 joint to body-3 joint)", positive=True)
    l1 = P("l1", 0.1000, "m", "axle to the centre of gravity of body 1 (below)", positive=True)
    l2 = P("l2", 0.03298, "m", "body-2 joint to its centre of gravity", positive=True)
    l3 = P("l3", 0.03, "m", "body-3 joint to its centre of gravity", positive=True)
    Mc = P("Mc", 0.8448, "kg", "mass of the wheels", positive=True)
    Mp1 = P("Mp1", 1.09, "kg", "mass of body 1", positive=True)
    Mp2 = P("Mp2", 0.25, "kg", "mass of body 2", positive=True)
    Mp3 = P("Mp3", 0.15006, "kg", "mass of body 3", positive=True)
    Jc = P("Jc", 9.504e-3, "kg.m2", "inertia of the wheels about the axle", min=0.0)
    Jp1 = P("Jp1", 9.183e-3, "kg.m2", "inertia of body 1 about its centre", min=0.0)
    Jp2 = P("Jp2", 7.116e-4, "kg.m2", "inertia of body 2 about its centre", min=0.0)
    Jp3 = P("Jp3", 1.481e-4, "kg.m2", "inertia of body 3 about its centre", min=0.0)
    ap2 = P("a_p2", 1.5, "N.m", "motor coefficient of body 2 (torque per unit input)")
    ap3 = P("a_p3", 1.5, "N.m", "motor coefficient of body 3 (torque per unit input)")
    ac = P("a_c", 6.0, "N.m", "motor coefficient of the wheels (torque per unit input)")
    Cp1 = P("Cp1", 0.045, "N.m.s/rad", "viscous friction of body 1 (about the axle)", min=0.0)
    Cp2 = P("Cp2", 0.028, "N.m.s/rad", "viscous friction of joint 2 (text: 0.004, gains: 0.028)",
            min=0.0)
    Cp3 = P("Cp3", 0.004, "N.m.s/rad", "viscous friction of joint 3", min=0.0)
    Cc = P("Cc", 0.430, "N.m.s/rad", "viscous friction of the wheel axle", min=0.0)
    m_tray = P("m_tray", 0.0, "kg", "payload (tray) mass at the arm tip", tunable=True, min=0.0)
    l_tray = P("l_tray", 0.06, "m", "body-3 joint to the tray (our guess, see module doc)",
               min=0.0)

    # The paper's state order; the wheel angle is declared before the axle that rolls on it.
    c1 = a.coordinate("theta1", "rad", "body 1 posture angle (absolute)")
    c12 = a.coordinate("theta12", "rad", "body 2 absolute angle theta1 + theta2")
    c123 = a.coordinate("theta123", "rad", "body 3 absolute angle theta1 + theta2 + theta3")
    cw = a.coordinate("wheel_angle", "rad", "wheel angle phi relative to body 1")

    xw = r * (cw[0] + c1[0])                  # axle position: rolling without slip
    axle = driven(a.world.at((0, 0, r), name="axle_height"), "axle", xw, axis="x")
    body(axle, "wheels", mass=Mc)
    # Angles about +y from the upward vertical (a rotation about +y takes z towards +x).
    body1 = revolute(axle, "theta1", axis="y", absolute=True, coordinate=c1)
    wheel = revolute(body1, "wheel_angle", axis="y", coordinate=cw)
    rotor_inertia(wheel, Jc)
    body(body1, "body1", mass=Mp1, com=(0, 0, -l1), inertia=(0, Jp1, 0))
    body2 = revolute(body1, "theta12", axis="y", origin=(0, 0, d), absolute=True,
                     coordinate=c12)
    body(body2, "body2", mass=Mp2, com=(0, 0, l2), inertia=(0, Jp2, 0))
    body3 = revolute(body2, "theta123", axis="y", origin=(0, 0, L2), absolute=True,
                     coordinate=c123)
    body(body3, "body3", mass=Mp3, com=(0, 0, l3), inertia=(0, Jp3, 0))
    point_mass(body3, "tray", m_tray, at=(0, 0, l_tray))

    spring_damper(body1, damping=Cp1)
    spring_damper(body2, damping=Cp2)             # on the relative angles theta2, theta3
    spring_damper(body3, damping=Cp3)
    spring_damper(wheel, damping=Cc)

    effort(body2, "input u_p2 of the body-2 motor", scale=ap2)
    effort(body3, "input u_p3 of the body-3 motor", scale=ap3)
    effort(wheel, "input u_c of the wheel motor", scale=ac)

    a1, a2, a3, ph, phd = c1[0], c12[0], c123[0], cw[0], cw[1]
    tray = body3.point((0, 0, l_tray))
    mm.output("theta_tip", a3, "rad", "arm tip (body 3) absolute angle theta1+theta2+theta3")
    mm.output("phi", ph, "rad", "wheel angle relative to body 1")
    mm.output("phi_dot", phd, "rad/s", "wheel speed relative to body 1")
    mm.output("theta2", a2 - a1, "rad", "joint angle of body 2 relative to body 1")
    mm.output("theta3", a3 - a2, "rad", "joint angle of body 3 relative to body 2")
    mm.output("travel", xw, "m", "axle position r (phi + theta1)")
    mm.output("speed", mm.rate(xw), "m/s", "axle speed")
    # the paper's "Body 3 sways vertically" (Fig. 9, section 5): the height of what it carries
    mm.output("tip_height", tray[2], "m", "height of the tray on body 3 above the ground")
    return a.build()


def geometry(p):
    """What the animation draws (cosim.animation): both wheels turning on the axle (frame
    `wheel_angle`, a spoke shows the turn), body 1 (`theta1`) hanging below the axle with
    body 2 (`theta12`) and body 3 with its tray (`theta123`) above it."""
    from cosim.animation.shapes import box, cylinder, rod, sphere
    r, track = p["r"], 0.14
    shapes = []
    for side in (-1, 1):
        shapes += [cylinder("wheel_angle", r, 0.03, at=(0, side * track, 0), axis=(0, 1, 0),
                            color="#333333", opacity=0.45),
                   box("wheel_angle", (0.8 * r, 0.035, 0.02), at=(0.4 * r, side * track, 0),
                       color="#dddddd")]
    low = p["l1"] + 0.02
    shapes += [rod("axle", (0, -track, 0), (0, track, 0), 0.008, color="#777777"),
               box("theta1", (0.06, 0.2, low + p["d"]), at=(0, 0, (p["d"] - low) / 2),
                   color="#3b6ea5"),
               rod("theta12", (0, 0, 0), (0, 0, p["L2"]), 0.01, color="#d4a017"),
               sphere("theta12", 0.014, color="#333333"),
               rod("theta123", (0, 0, 0), (0, 0, p["l_tray"]), 0.008, color="#e67e22"),
               sphere("theta123", 0.012, color="#333333"),
               box("theta123", (0.05, 0.05, 0.006), at=(0, 0, p["l_tray"]), color="#c0392b")]
    return shapes
