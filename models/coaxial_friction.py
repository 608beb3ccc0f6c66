"""The friction-identification rig of seed paper 002 (Section 4, eqs. (14)-(17)).

Yasui et al. (JNTE 2023) identify the viscous friction coefficients of the coaxial robot
(models/coaxial_arm.py) by four experiments, each moving one coordinate with the other motors
fixed, and simulate each with a one-degree-of-freedom linear equation:

    (14) body 1 released from 35 deg:  J1 theta1'' + Cp1 theta1' + K1 theta1 = 0
    (15) body 2 driven (robot upside down): J2 theta2'' + Cp2 theta2' + K2 theta2 = a_p2 u_p2
    (16) body 3 driven:                J3 theta3'' + Cp3 theta3' + K3 theta3 = a_p3 u_p3
    (17) the wheel driven:             Jw phi''    + Cc phi'              = a_c u_c

with the inertias and gravity terms of the paper's equations written from the parameters of
models/coaxial_arm.py (the same values). This rig holds the four as one FMU of four
uncoupled coordinates; a scenario runs one experiment and records its coordinate.

Where the printed equations were changed (the paper's figures are not digitised, so the
identification runs on synthetic data; these choices only shape that data):
- (14) prints no theta1'' and no Cp1 term (both lost in typesetting): added as above; J1 and
  K1 are the printed coefficients (rotation about the wheel's ground contact, wheel locked).
- (15) prints K2 = -(Mp2 l2 + Mp3 l2 + Mp3 l3) g: negative, i.e. an inverted body 2, although
  the robot was turned upside down so that body 2 hangs. We use the hanging body's
  K2 = (Mp2 l2 + Mp3 L2 + Mp3 l3) g (the printed Mp3 l2 read as Mp3 L2, as in J2).
- (16) prints K3 = -Mp3 g l3: likewise K3 = Mp3 g l3 (hanging).
The friction values are the paper's: Cp1 = 0.045, Cp2 = Cp3 = 0.004 (the value its text gives
for these experiments), Cc = 0.430 N.m.s/rad.
"""
from __future__ import annotations

from cosim.modeling import SystemBuilder

G = 9.81
# models/coaxial_arm.py's identified set (seed 002 Table 2 is missing from the paper)
R, D, L2, L1, LL2, L3 = 0.15, 0.05, 0.07, 0.1000, 0.03298, 0.03
MC, MP1, MP2, MP3 = 0.8448, 1.09, 0.25, 0.15006
JC, JP1, JP2, JP3 = 9.504e-3, 9.183e-3, 7.116e-4, 1.481e-4
AP2, AP3, AC = 1.5, 1.5, 6.0
TRUE = {"Cp1": 0.045, "Cp2": 0.004, "Cp3": 0.004, "Cc": 0.430}


def coefficients():
    """(J1, K1, J2, K2, J3, K3, Jw): the rig's inertias (kg.m2) and stiffnesses (N.m/rad)."""
    m = MP1 + MP2 + MP3 + MC
    J1 = (m * R ** 2 + MP1 * L1 ** 2 - 2 * MP1 * R * L1 + MP2 * D ** 2 + 2 * MP2 * R * LL2
          + 2 * MP2 * R * D + 2 * MP2 * D * LL2 + MP3 * D ** 2 + 2 * MP3 * R * LL2
          + 2 * MP3 * R * L3 + 2 * MP3 * R * D + 2 * MP3 * D * LL2 + 2 * MP3 * D * L3 + JP1
          + JC + MP2 * LL2 ** 2 + MP3 * L2 ** 2 + 2 * MP3 * L2 * L3 + JP2 + MP3 * L3 ** 2)
    K1 = (MP1 * L1 - MP2 * LL2 - MP2 * D - MP3 * LL2 - MP3 * L3 - MP3 * D) * G
    J2 = MP2 * LL2 ** 2 + MP3 * L2 ** 2 + 2 * MP3 * L2 * L3 + JP2 + MP3 * L3 ** 2 + JP3
    K2 = (MP2 * LL2 + MP3 * L2 + MP3 * L3) * G
    J3 = MP3 * L3 ** 2 + JP3
    K3 = MP3 * G * L3
    Jw = m * R ** 2 + JC
    return J1, K1, J2, K2, J3, K3, Jw


def model():
    b = SystemBuilder("coaxial_friction", "seed 002's friction-identification rig: eqs. "
                      "(14)-(17), four uncoupled one-degree-of-freedom experiments")
    c = coefficients()
    # the equations' coefficients as parameters (with units), from coaxial_arm's set
    J1, J2, J3, Jw = (b.parameter(n, v, "kg.m2", d, positive=True) for n, v, d in [
        ("J1", c[0], "inertia of eq. (14): the robot about the wheel's ground contact"),
        ("J2", c[2], "inertia of eq. (15): bodies 2 and 3 about joint 2"),
        ("J3", c[4], "inertia of eq. (16): body 3 about joint 3"),
        ("Jw", c[6], "inertia of eq. (17): the robot rolling on its wheels")])
    K1, K2, K3 = (b.parameter(n, v, "N.m/rad", d, min=0.0) for n, v, d in [
        ("K1", c[1], "gravity stiffness of eq. (14)"),
        ("K2", c[3], "gravity stiffness of eq. (15), body 2 hanging"),
        ("K3", c[5], "gravity stiffness of eq. (16), body 3 hanging")])
    ap2, ap3, ac = (b.parameter(n, v, "N.m", d) for n, v, d in [
        ("a_p2", AP2, "motor coefficient of body 2"), ("a_p3", AP3, "motor coefficient of body 3"),
        ("a_c", AC, "motor coefficient of the wheels")])
    cp1 = b.parameter("Cp1", TRUE["Cp1"], "N.m.s/rad", "viscous friction of body 1", min=0.0)
    cp2 = b.parameter("Cp2", TRUE["Cp2"], "N.m.s/rad", "viscous friction of joint 2", min=0.0)
    cp3 = b.parameter("Cp3", TRUE["Cp3"], "N.m.s/rad", "viscous friction of joint 3", min=0.0)
    cc = b.parameter("Cc", TRUE["Cc"], "N.m.s/rad", "viscous friction of the wheel axle",
                     min=0.0)
    th1 = b.state("theta1", "rad", "body 1 posture angle (experiment 1, eq. 14)")
    w1 = b.state("theta1_dot", "rad/s", "body 1 rate")
    th2 = b.state("theta2", "rad", "body 2 joint angle (experiment 2, eq. 15)")
    w2 = b.state("theta2_dot", "rad/s", "body 2 joint rate")
    th3 = b.state("theta3", "rad", "body 3 joint angle (experiment 3, eq. 16)")
    w3 = b.state("theta3_dot", "rad/s", "body 3 joint rate")
    ph = b.state("phi", "rad", "wheel angle (experiment 4, eq. 17)")
    wp = b.state("phi_dot", "rad/s", "wheel speed")
    u2 = b.input("u[1]", "1", "input u_p2 of the body-2 motor")
    u3 = b.input("u[2]", "1", "input u_p3 of the body-3 motor")
    uc = b.input("u[3]", "1", "input u_c of the wheel motor")
    b.derivative(th1, w1)
    b.derivative(w1, (-cp1 * w1 - K1 * th1) / J1)
    b.derivative(th2, w2)
    b.derivative(w2, (ap2 * u2 - cp2 * w2 - K2 * th2) / J2)
    b.derivative(th3, w3)
    b.derivative(w3, (ap3 * u3 - cp3 * w3 - K3 * th3) / J3)
    b.derivative(ph, wp)
    b.derivative(wp, (ac * uc - cc * wp) / Jw)
    for i, (s, unit, what) in enumerate([(th1, "rad", "theta1"), (w1, "rad/s", "theta1_dot"),
                                         (th2, "rad", "theta2"), (w2, "rad/s", "theta2_dot"),
                                         (th3, "rad", "theta3"), (w3, "rad/s", "theta3_dot"),
                                         (ph, "rad", "phi"), (wp, "rad/s", "phi_dot")], 1):
        b.output(f"x[{i}]", s, unit, f"state {i}: {what}")
    b.default_stop_time = 5.0
    b.default_step = 1e-3
    return b.build()
