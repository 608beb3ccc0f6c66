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
"""
from __future__ import annotations

import casadi as ca

from cosim.modeling import MechanicalModel, System


def model() -> System:
    mm = MechanicalModel("coaxial_arm", "Coaxial two-wheel robot with a two-link arm (seed 002)",
                         state_order="blocks")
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

    a1, a1d = mm.coordinate("theta1", "rad", "body 1 posture angle (absolute)")
    a2, a2d = mm.coordinate("theta12", "rad", "body 2 absolute angle theta1 + theta2")
    a3, a3d = mm.coordinate("theta123", "rad", "body 3 absolute angle theta1 + theta2 + theta3")
    ph, phd = mm.coordinate("wheel_angle", "rad", "wheel angle phi relative to body 1")

    xw = r * (ph + a1)                      # axle position: rolling without slip
    mm.body(Mc, (xw, r))
    mm.kinetic_energy(0.5 * Jc * (phd + a1d) ** 2)
    mm.body(Mp1, (xw - l1 * ca.sin(a1), r - l1 * ca.cos(a1)), angle=a1, inertia=Jp1)
    j2 = (xw + d * ca.sin(a1), r + d * ca.cos(a1))            # body-2 joint
    mm.body(Mp2, (j2[0] + l2 * ca.sin(a2), j2[1] + l2 * ca.cos(a2)), angle=a2, inertia=Jp2)
    j3 = (j2[0] + L2 * ca.sin(a2), j2[1] + L2 * ca.cos(a2))   # body-3 joint
    mm.body(Mp3, (j3[0] + l3 * ca.sin(a3), j3[1] + l3 * ca.cos(a3)), angle=a3, inertia=Jp3)
    tray = (j3[0] + l_tray * ca.sin(a3), j3[1] + l_tray * ca.cos(a3))
    mm.body(m_tray, tray)

    mm.damper(Cp1, a1)
    mm.damper(Cp2, a2 - a1)
    mm.damper(Cp3, a3 - a2)
    mm.damper(Cc, ph)

    up2 = mm.input("u[1]", "1", "input u_p2 of the body-2 motor")
    up3 = mm.input("u[2]", "1", "input u_p3 of the body-3 motor")
    uc = mm.input("u[3]", "1", "input u_c of the wheel motor")
    mm.force(ap2 * up2, a2 - a1)
    mm.force(ap3 * up3, a3 - a2)
    mm.force(ac * uc, ph)

    mm.output("theta_tip", a3, "rad", "arm tip (body 3) absolute angle theta1+theta2+theta3")
    mm.output("phi", ph, "rad", "wheel angle relative to body 1")
    mm.output("phi_dot", phd, "rad/s", "wheel speed relative to body 1")
    mm.output("theta2", a2 - a1, "rad", "joint angle of body 2 relative to body 1")
    mm.output("theta3", a3 - a2, "rad", "joint angle of body 3 relative to body 2")
    mm.output("travel", xw, "m", "axle position r (phi + theta1)")
    mm.output("speed", mm.rate(xw), "m/s", "axle speed")
    # the paper's "Body 3 sways vertically" (Fig. 9, section 5): the height of what it carries
    mm.output("tip_height", tray[1], "m", "height of the tray on body 3 above the ground")
    return mm.build()
