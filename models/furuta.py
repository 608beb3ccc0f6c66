"""Furuta (rotary inverted) pendulum, declared from multibody components.

A horizontal arm turns about the vertical axis, driven by a DC motor; a pendulum hinged at its
tip swings about the arm's axis. Values of a laboratory rotary pendulum (arm 8.5 cm, pendulum
12.9 cm, direct-drive motor 8.4 Ohm, 0.042 N.m/A). Angles: arm from its start, pendulum from
the upward vertical (upright = 0). Input u[1]: motor voltage, V.
"""
from cosim.modeling.multibody import (Assembly, body, dc_motor, position_sensor, revolute,
                                      spring_damper)


def model():
    a = Assembly("furuta", "Furuta (rotary inverted) pendulum, from components")
    Lr, mr, Lp, mp = 0.085, 0.095, 0.129, 0.024
    arm = revolute(a.world, "arm", axis="z", description="arm angle about the vertical")
    body(arm, "arm_rod", mass=mr, com=(Lr / 2, 0, 0),
         inertia=(0.0, mr * Lr**2 / 12, mr * Lr**2 / 12))
    dc_motor(arm, "motor", resistance=8.4, torque_constant=0.042, armature_inertia=4e-6)
    spring_damper(arm, damping=5e-4)
    pend = revolute(arm, "pendulum", axis="x", origin=(Lr, 0, 0),
                    description="pendulum angle from the upward vertical")
    body(pend, "pendulum_rod", mass=mp, com=(0, 0, Lp / 2),
         inertia=(mp * Lp**2 / 12, mp * Lp**2 / 12, 0.0))
    spring_damper(pend, damping=3e-5)
    position_sensor(pend, "tip", at=(0, 0, Lp))
    return a.build()
