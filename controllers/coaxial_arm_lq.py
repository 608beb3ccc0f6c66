"""LQ state feedback of the coaxial two-wheel robot with arm (seed 002, eq. 9-13).

Designed on the linearisation at the standing equilibrium with the paper's Q = diag(1, 90,
150, 1, 1, 1, 130, 1), R = diag(70, 15, 70). Law u = K (x_ref - x) (eq. 10): r[1] the body-3
(arm tip) absolute-angle set-point, r[2] the wheel-speed set-point, and the wheel-angle
set-point the integral of r[2] (a controller state), so that the wheel can run at the set
speed; other set-points 0.
The loop has a pole near -23 000 rad/s: run it continuously (Model Exchange) or at 20 us or
less; it is unstable sampled at 1 ms and 0.1 ms (see `cosim.control.sampling`).
"""
from __future__ import annotations

import numpy as np

from cosim.control.designs import require
from cosim.control.laws import Reference, state_feedback
from cosim.control.linear import lqr
from models.coaxial_arm import model

NAME = "coaxial_arm_lq"
Q = [1.0, 90.0, 150.0, 1.0, 1.0, 1.0, 130.0, 1.0]
R = [70.0, 15.0, 70.0]
REFS = [Reference(2, "arm tip (body 3) absolute angle set-point"),
        Reference(7, "wheel speed set-point", integral_of=3)]


def operating_point(plant):
    return {"x": np.zeros(plant.nx), "u": np.zeros(plant.nu), "note": "standing, arm upright"}


def eig_dict(E):
    E = np.asarray(E).ravel()
    E = E[np.lexsort((np.imag(E), np.real(E)))]
    return {"real": np.real(E), "imag": np.imag(E)}


def design() -> dict:
    plant = model()
    op = operating_point(plant)
    A, B, _, _ = plant.linearize(op["x"], op["u"])
    K, S, E = lqr(A, B, Q, R)
    return {
        "controller": NAME,
        "law": "u = K (x_ref - x), x_ref[3] = r[1], x_ref[8] = r[2], x_ref[4] = integral of r[2], "
               "others 0",
        "model": "models/coaxial_arm.py",
        "operating_point": op,
        "weights": {"Q": Q, "R": R},
        "method": "continuous LQR (python-control lqr) on the model's linearisation",
        "K": K,
        "closed_loop_eigenvalues": eig_dict(E),
        "saw": [],      # no closed-loop run: the weights alone decide the gains
    }


def system(design: dict, name: str = NAME, sample_period: float = 1e-3):
    K = require(design, "K", (3, 8))
    return state_feedback(name, "LQ state feedback of the coaxial robot with arm (seed 002)",
                          model(), K, REFS, sample_period=sample_period)
