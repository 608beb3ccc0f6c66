"""LQR for the Furuta pendulum (models/furuta.py), designed as the DIP's: continuous LQR on the
model's own linearisation at the upright equilibrium. Weights: arm angle and pendulum angle
(rad), their rates (rad/s), voltage (V); chosen here (no paper), so that a 10 deg tilt is
caught within the motor's +-10 V. Law: u = -K (x - x_ref), r[1] the arm angle set-point.
"""
from __future__ import annotations

import numpy as np

from cosim.control.designs import require
from cosim.control.laws import Reference, state_feedback
from cosim.control.linear import lqr
from models.furuta import model

NAME = "furuta_lqr"
Q = [5.0, 10.0, 0.1, 0.1]
R = 1.0
REFS = [Reference(0, "arm angle set-point")]


def design() -> dict:
    plant = model()
    x0 = np.zeros(plant.nx)
    A, B, _, _ = plant.linearize(x0, np.zeros(plant.nu))
    K, S, E = lqr(A, B, Q, R)
    return {
        "controller": NAME,
        "law": "u = -K (x - x_ref), x_ref = [r[1], 0, 0, 0]",
        "model": "models/furuta.py",
        "operating_point": {"x": x0, "u": [0.0], "note": "pendulum upright"},
        "weights": {"Q": Q, "R": R},
        "method": "continuous LQR (python-control lqr) on the model's linearisation",
        "K": K,
        "closed_loop_eigenvalues": {"real": np.real(E), "imag": np.imag(E)},
    }


def system(design: dict):
    K = require(design, "K", (1, 4))
    return state_feedback(NAME, "LQR of the Furuta pendulum", model(), K, REFS)
