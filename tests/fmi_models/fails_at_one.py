"""Test model: a clock x' = rate and y' = sqrt(1 - x), which has no real value once x > 1,
so the FMU returns fmi2Error ("derivatives are not finite") mid-run, at t = 1/rate."""
import casadi as ca

from cosim.modeling import SystemBuilder


def model():
    b = SystemBuilder("fails_at_one", "derivative undefined after t = 1/rate (master test)")
    rate = b.parameter("rate", 1.0, "1/s", "clock rate", positive=True)
    x = b.state("x", "1", "clock", start=0.0)
    y = b.state("y", "1", "integral of sqrt(1 - x)", start=0.0)
    b.derivative(x, rate)
    b.derivative(y, ca.sqrt(1 - x))
    b.output("x[1]", x, "1", "state 1: clock")
    b.output("x[2]", y, "1", "state 2: integral")
    return b.build()
