"""The classic split two-mass oscillator for co-simulation step control.

Mass 1 on a wall spring (FMU a: states x1, v1; input the coupling force F; outputs x1, v1)
and mass 2 on its own spring, joined to mass 1 by the coupling spring kc (FMU b: states x2,
v2; inputs x1, v1; output F = kc (x2 - x1), the force on mass 1). Frictionless: the total
energy 1/2 (m1 v1^2 + k1 x1^2 + m2 v2^2 + k2 x2^2 + kc (x2 - x1)^2) is conserved by the
coupled equations; fixed-step Jacobi exchange makes it drift."""
from cosim.modeling.system import SystemBuilder


def mass_a():
    b = SystemBuilder("mass_a", "mass 1 on a wall spring, pushed by the coupling force")
    m1 = b.parameter("m1", 1.0, "kg", "mass 1", positive=True)
    k1 = b.parameter("k1", 10.0, "N/m", "wall spring", positive=True)
    x1 = b.state("x1", "m", "position of mass 1", start=0.1)
    v1 = b.state("v1", "m/s", "velocity of mass 1", start=0.0)
    F = b.input("F", "N", "coupling force on mass 1")
    b.derivative(x1, v1)
    b.derivative(v1, (-k1 * x1 + F) / m1)
    b.output("x1_out", x1, "m", "position of mass 1")
    b.output("v1_out", v1, "m/s", "velocity of mass 1")
    return b.build()


def mass_b():
    b = SystemBuilder("mass_b", "mass 2 on its spring, joined to mass 1 by the coupling spring")
    m2 = b.parameter("m2", 1.0, "kg", "mass 2", positive=True)
    k2 = b.parameter("k2", 10.0, "N/m", "spring of mass 2", positive=True)
    kc = b.parameter("kc", 100.0, "N/m", "coupling spring", positive=True)
    x2 = b.state("x2", "m", "position of mass 2", start=0.0)
    v2 = b.state("v2", "m/s", "velocity of mass 2", start=0.0)
    x1 = b.input("x1", "m", "position of mass 1")
    b.input("v1", "m/s", "velocity of mass 1")
    b.derivative(x2, v2)
    b.derivative(v2, (-k2 * x2 - kc * (x2 - x1)) / m2)
    b.output("F", kc * (x2 - x1), "N", "coupling force on mass 1")
    return b.build()
