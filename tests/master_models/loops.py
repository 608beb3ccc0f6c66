"""Static blocks with direct feedthrough for algebraic loops (analytic solutions), and a
first-order plant whose output has a feedthrough term (D != 0)."""
import casadi as ca

from cosim.modeling.system import SystemBuilder


def affine():
    """y = a u + b v + c."""
    b = SystemBuilder("affine", "static affine block y = a u + b v + c (direct feedthrough)")
    a = b.parameter("a", 0.5, "1", "gain of u", tunable=True)
    bb = b.parameter("b", 0.0, "1", "gain of v", tunable=True)
    c = b.parameter("c", 0.0, "1", "offset", tunable=True)
    u = b.input("u", "1", "first input")
    v = b.input("v", "1", "second input")
    b.output("y", a * u + bb * v + c, "1", "output")
    return b.build()


def sine_block():
    """y = s sin(u) + c."""
    b = SystemBuilder("sine_block", "static nonlinear block y = s sin(u) + c")
    s = b.parameter("s", 0.5, "1", "amplitude", tunable=True)
    c = b.parameter("c", 0.2, "1", "offset", tunable=True)
    u = b.input("u", "1", "input")
    b.output("y", s * ca.sin(u) + c, "1", "output")
    return b.build()


def lag_d():
    """x' = (-x + u)/tau, y = x + d u (a measured output with direct feedthrough)."""
    b = SystemBuilder("lag_d", "first-order lag with a feedthrough output")
    tau = b.parameter("tau", 0.5, "s", "time constant", positive=True)
    d = b.parameter("d", 0.4, "1", "feedthrough", tunable=True)
    x = b.state("x", "1", "state", start=1.0)
    u = b.input("u", "1", "input")
    b.derivative(x, (-x + u) / tau)
    b.output("y", x + d * u, "1", "output")
    return b.build()
