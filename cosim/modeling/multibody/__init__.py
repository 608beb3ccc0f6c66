"""Multibody components on top of `MechanicalModel`: frames, joints, bodies, forces, motors,
sensors and end stops, joined into an `Assembly` that builds a `System`.

See cosim/modeling/README.md for the concepts and how to write a component of your own.
"""
from .assembly import Assembly, Const, Joint, Param, ident
from .components import (angle_sensor, body, connect, coulomb_friction, dc_motor, driven, effort,
                         frame_sensor, rotor_inertia,
                         end_stop, fixed, joint_sensor, mimic, orientation_sensor, point_mass,
                         position_sensor, prismatic, revolute, spring_damper, velocity_sensor)
from .frames import Frame, rotation, rpy_matrix

__all__ = ["Assembly", "Const", "Frame", "Joint", "Param", "angle_sensor", "body", "connect",
           "coulomb_friction", "dc_motor", "driven", "effort", "frame_sensor", "rotor_inertia", "end_stop", "fixed", "ident",
           "joint_sensor", "mimic", "orientation_sensor", "point_mass", "position_sensor",
           "prismatic", "revolute", "rotation", "rpy_matrix", "spring_damper",
           "velocity_sensor"]
