"""Three-link rigid manipulator hanging in a vertical plane (seed paper 001).

Ahmad, Elbanna, Elksas & Areed, "Dynamic Modelling with a Modified PID Controller of a Three
Link Rigid Manipulator". Three point masses m1, m2, m3 at the ends of massless bars d1, d2, d3
(eqs. 1-3): th1 is bar 1 from the downward vertical, th2 and th3 are relative joint angles.
Joint torques tau1..tau3 act on the relative joint angles. The paper's printed expanded torques
(eqs. 10-12) are inconsistent; the full coupled dynamics come from the energies here.

The paper has no friction; viscous joint dampers b1..b3 (default 0) are available for
experiments. State order is the paper's pairs [th1, th1_dot, th2, th2_dot, th3, th3_dot].

Declared from multibody components: three relative revolute joints, each bar's end a frame
that carries its point mass and the next joint.
"""
from __future__ import annotations

from cosim.modeling import System
from cosim.modeling.multibody import Assembly, effort, point_mass, revolute, spring_damper


def model() -> System:
    # The vertical plane is the world's y-z plane, z up: a joint turning about +x takes a bar
    # hanging along -z towards +y, so "horizontal" below is the world y coordinate.
    a = Assembly("trlm", "Three-link rigid manipulator, point masses (seed 001)",
                 state_order="pairs", shared_heights=True)
    mm = a.mm
    # m3, the end-effector mass, may change during a run (a grasped object): tunable.
    m = [mm.parameter(f"m{i}", v, "kg", f"point mass at the end of bar {i}", positive=True,
                      tunable=(i == 3))
         for i, v in ((1, 1.0), (2, 0.8), (3, 3.0))]
    d = [mm.parameter(f"d{i}", v, "m", f"length of bar {i}", positive=True)
         for i, v in ((1, 1.0), (2, 0.8), (3, 0.6))]
    b = [mm.parameter(f"b{i}", 0.0, "N.m.s/rad", f"viscous friction of joint {i}", min=0.0)
         for i in (1, 2, 3)]

    end, joints = a.world, []
    for i, desc in enumerate(("bar 1 angle from the downward vertical",
                              "joint 2 angle, bar 2 relative to bar 1",
                              "joint 3 angle, bar 3 relative to bar 2")):
        bar = revolute(end, f"th{i + 1}", axis="x", description=desc)
        end = bar.at((0, 0, -d[i]), name=f"bar{i + 1}_end")    # mass i and joint i + 1 sit here
        point_mass(end, f"mass{i + 1}", m[i])
        joints.append(bar)

    for i, j in enumerate(joints):
        effort(j, f"torque tau{i + 1} at joint {i + 1}")
        spring_damper(j, damping=b[i])

    for i, j in enumerate(joints):
        mm.output(f"joint{i + 1}_angle", j.joint.q, "rad", f"joint angle th{i + 1}")
    tip = end.p
    mm.output("tip_x", tip[1], "m", "end-effector (mass 3) horizontal position")
    mm.output("tip_z", tip[2], "m", "end-effector (mass 3) height below the base")
    system = a.build()
    # FMI 3.0 arrays (one unit each): the joint angles and the joint rates. The 2.0 FMU keeps
    # the scalars th1, th1_dot, ... in the paper's pair order.
    system.vectors = {"q": ("th1", "th2", "th3"), "dq": ("th1_dot", "th2_dot", "th3_dot")}
    return system


def geometry(p):
    """What the animation draws (cosim.animation): the base, the three bars (frames th1..th3,
    each hanging along its -z) and the point masses at their ends (sized by mass)."""
    from cosim.animation.shapes import box, rod, sphere
    shapes = [box("world", (0.12, 0.3, 0.12), at=(0, 0, 0.07), color="#555555")]
    for i in (1, 2, 3):
        shapes += [rod(f"th{i}", (0, 0, 0), (0, 0, -p[f"d{i}"]), 0.02, color="#3b6ea5"),
                   sphere(f"th{i}", 0.03, color="#333333"),
                   sphere(f"bar{i}_end", 0.05 * max(p[f"m{i}"], 0.05) ** (1 / 3),
                          color="#c0392b")]
    return shapes
