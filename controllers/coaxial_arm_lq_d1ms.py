"""Discrete LQ of the coaxial robot for a 1 ms sample period (the sampled scenario).

The paper's continuous LQ gains are unstable when held for 1 ms (docs/reproduction.md, seed 002). This design
minimises the same continuous cost (Q, R of coaxial_arm_lq, integrated over each period) for
the plant discretised through a zero-order hold at T = 1 ms (`linear.dlqr`), so its
Co-Simulation interface (sample_period = 1 ms) is stable. Its Model Exchange interface runs
the same gain continuously (not what it was designed for).
"""
from __future__ import annotations

import numpy as np

from controllers import coaxial_arm_lq as lq
from cosim.control.designs import require
from cosim.control.linear import dlqr
from models.coaxial_arm import model

NAME = "coaxial_arm_lq_d1ms"
PERIOD = 1e-3


def design() -> dict:
    plant = model()
    op = lq.operating_point(plant)
    A, B, _, _ = plant.linearize(op["x"], op["u"])
    K, S, E = dlqr(A, B, lq.Q, lq.R, PERIOD)
    return {
        "controller": NAME,
        "law": "u[k] = K (x_ref - x[k]), held for one period; x_ref as coaxial_arm_lq",
        "model": "models/coaxial_arm.py",
        "operating_point": op,
        "weights": {"Q": lq.Q, "R": lq.R, "note": "continuous weights integrated over the "
                    "period (Van Loan), linear.dlqr"},
        "sample_period": PERIOD,
        "method": "discrete LQR on the zero-order-hold discretisation",
        "K": K,
        "closed_loop_eigenvalues_z": lq.eig_dict(E),
        "saw": [],      # no closed-loop run: the weights alone decide the gains
    }


def system(design: dict):
    K = require(design, "K", (3, 8))
    T = float(require(design, "sample_period"))
    return lq.system({"controller": NAME, "K": K}, name=NAME, sample_period=T)
