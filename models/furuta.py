"""Furuta (rotary inverted) pendulum, declared from multibody components.

A horizontal arm turns about the vertical axis, driven by a DC motor; a pendulum hinged at its
tip swings about the arm's axis. Values of a laboratory rotary pendulum (arm 8.5 cm, pendulum
12.9 cm, direct-drive motor 8.4 Ohm, 0.042 N.m/A). Angles: arm from its start, pendulum from
the upward vertical (upright = 0). Input u[1]: motor voltage, V.
"""
from cosim.modeling.multibody import (Assembly, body, dc_motor, position_sensor, revolute,
                                      spring_damper)


ARM, PENDULUM = 0.085, 0.129      # m: arm (axis to pendulum hinge) and pendulum length


def model():
    a = Assembly("furuta", "Furuta (rotary inverted) pendulum, from components")
    Lr, mr, Lp, mp = ARM, 0.095, PENDULUM, 0.024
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


def geometry(p):
    """What the animation draws (cosim.animation): the motor housing, the arm (frame `arm`)
    and the pendulum (frame `pendulum`)."""
    from cosim.animation.shapes import cylinder, rod, sphere
    return [cylinder("world", 0.025, 0.08, at=(0, 0, -0.045), color="#555555"),
            rod("arm", (0, 0, 0), (ARM, 0, 0), 0.006, color="#3b6ea5"),
            sphere("arm", 0.01, at=(ARM, 0, 0), color="#333333"),
            rod("pendulum", (0, 0, 0), (0, 0, PENDULUM), 0.004, color="#e67e22"),
            sphere("pendulum", 0.009, at=(0, 0, PENDULUM), color="#c0392b")]
