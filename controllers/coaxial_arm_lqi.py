"""LQI of the coaxial robot (seed 002, eq. 20-27): integrators on the arm-tip angle and on
the wheel speed.

Augmented state x_e = [x; e1; e2], e1' = r[1] - theta123, e2' = r[2] - phi_dot; the paper's
Q = diag(25, 10, 110, 1, 1, 1, 160, 1, 130, 1), R = diag(20, 55, 80). The wheel-speed
integrator makes e2 + phi constant (an uncontrollable mode at s = 0): `linear.lqi` designs on
the controllable subspace and splits the phi gain equally between phi and e2, which
reproduces the paper's Table 3. Law (25): u = K (r - x_e) = -K [x - x_ref; e], x_ref as for
the LQ (the wheel-angle set-point is the integral of the speed set-point); integrators as
continuous states. With x_ref[4] = 0 instead, the equal phi/e2 split of the gains would hold
the wheel at half the set speed (phi - e2 = 2 phi - integral of r is regulated to 0).
"""
from __future__ import annotations

import numpy as np

from controllers import coaxial_arm_lq as lq
from cosim.control.designs import require
from cosim.control.laws import integral_state_feedback
from cosim.control.linear import lqi
from models.coaxial_arm import model

NAME = "coaxial_arm_lqi"
Q = [25.0, 10.0, 110.0, 1.0, 1.0, 1.0, 160.0, 1.0, 130.0, 1.0]
R = [20.0, 55.0, 80.0]
REFS = lq.REFS   # r[1]: arm-tip angle, r[2]: wheel speed (integrated errors)
# Table 3 of the paper (transposed: rows = inputs u_p2, u_p3, u_c). Entry [1][1] is misprinted
# (repeats the entry above it; the model gives +0.098: docs/reproduction.md, seed 002).
PAPER_K = [[-0.2360, 0.8946, -0.8573, 0.0327, 0.0978, 0.2135, -0.5762, 0.0924, 0.5266, -0.0327],
           [-0.0286, -0.0286, 2.6679, 0.0042, 0.0113, 0.0322, 1.6674, 0.0122, -1.5043, -0.0042],
           [-0.4327, 0.0112, 0.0214, 0.0773, -0.0069, -0.0034, 0.0049, 0.0931, 0.0002, -0.0773]]


def c_int(plant) -> np.ndarray:
    C = np.zeros((len(REFS), plant.nx))
    for j, ref in enumerate(REFS):
        C[j, ref.state] = 1.0
    return C


def design() -> dict:
    plant = model()
    op = lq.operating_point(plant)
    A, B, _, _ = plant.linearize(op["x"], op["u"])
    C = c_int(plant)
    K, S, E = lqi(A, B, C, Q, R)
    return {
        "controller": NAME,
        "law": "e' = r - C_int x, u = -K [x - x_ref; e], x_ref[3] = r[1], x_ref[8] = r[2], "
               "x_ref[4] = integral of r[2]",
        "model": "models/coaxial_arm.py",
        "operating_point": op,
        "C_int": C,
        "weights": {"Q": Q, "R": R},
        "method": "continuous LQI on the controllable subspace (linear.lqi)",
        "K": K,
        "closed_loop_eigenvalues": lq.eig_dict(E),
        "paper_K": PAPER_K,
        "max_abs_deviation_from_paper_except_misprint": _deviation(K),
        "saw": [],      # no closed-loop run: the weights alone decide the gains
    }


def _deviation(K) -> float:
    D = np.abs(np.asarray(K) - np.asarray(PAPER_K))
    D[1, 1] = 0.0
    return float(D.max())


def system(design: dict):
    K = require(design, "K", (3, 10))
    return integral_state_feedback(NAME, "LQI of the coaxial robot with arm (seed 002)",
                                   model(), K, REFS)
