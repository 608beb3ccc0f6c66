"""LQR for the cart double inverted pendulum with payload (seed 000, section 3.1).

Designed on our own linearisation at the upright equilibrium with the payload of Table 2's
R(3) (m3 = 0.432 kg, the model's default) and the paper's weights Q = diag(7200, 36, 900, 252,
18, 36), R = 5.5. K is held fixed when the payload changes (the paper's robustness test).
Law: u = -K (x - x_ref), r[1] the cart position set-point.
"""
from __future__ import annotations

import numpy as np

from cosim.control.designs import require
from cosim.control.laws import Reference, state_feedback
from cosim.control.linear import lqr
from models.dip_payload import model

NAME = "dip_payload_lqr"
Q = [7200.0, 36.0, 900.0, 252.0, 18.0, 36.0]
R = 5.5
M3_R3 = 0.432  # kg, Table 2 R(3) = m3/m2 = 2.42
PRINTED_K = [36.18, -498.75, 661.54, 37.55, -5.30, 69.36]  # eq. (10)
REFS = [Reference(0, "cart position set-point")]


def design() -> dict:
    plant = model()
    p = plant.params(m3=M3_R3)
    x0 = np.zeros(plant.nx)
    A, B, _, _ = plant.linearize(x0, np.zeros(plant.nu), p)
    K, S, E = lqr(A, B, Q, R)
    return {
        "controller": NAME,
        "law": "u = -K (x - x_ref), x_ref = [r[1], 0, 0, 0, 0, 0]",
        "model": "models/dip_payload.py",
        "operating_point": {"x": x0, "u": [0.0], "m3": M3_R3, "note": "upright, payload R(3)"},
        "weights": {"Q": Q, "R": R},
        "method": "continuous LQR (python-control lqr) on the model's linearisation",
        "K": K,
        "closed_loop_eigenvalues": {"real": np.real(E), "imag": np.imag(E)},
        "paper_K": PRINTED_K,
        "relative_deviation_from_paper": (K.ravel() - PRINTED_K) / np.abs(PRINTED_K),
        "saw": [],      # no closed-loop run: the weights alone decide the gains
    }


def system(design: dict):
    K = require(design, "K", (1, 6))
    return state_feedback(NAME, "LQR of the cart double inverted pendulum (seed 000)", model(),
                          K, REFS)
