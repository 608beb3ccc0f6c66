"""Seed 000's working range: the largest initial link-2 angle |phi0| from (0.1 m, 0.15 rad, phi0)
that each controller balances, found by bisection on the nonlinear plant (casadi CVODES, not
the co-simulation master). The paper: the LQR and the ANFIS trained from it work up to the
edge of the training set, 0.15 rad; the optimised gains extend the range by 0.04 rad (26 %,
sections 4.2 and 5)."""
from __future__ import annotations

import numpy as np
import pytest

from controllers import dip_payload_anfis, dip_payload_anfis_paper, dip_payload_lqr
from cosim.control.designs import load_design
from cosim.control.loop import Loop
from models.dip_payload import model

T = np.arange(0.0, 6.0 + 1e-9, 0.01)


def working_range(decl, lo=0.10, hi=0.40, steps=8):
    """Largest balanced |phi0| (to (hi - lo) / 2**steps): upright throughout (< 45 deg) and
    within 3 deg at 6 s, as the scenarios' `balanced`."""
    plant = model()
    pp = plant.params(m3=dip_payload_lqr.M3_R3)
    loop = Loop(plant, decl.system(load_design(decl.NAME)))
    F = loop.integrator(T, rtol=1e-7, atol=1e-9)

    def balanced(phi0):
        try:
            X, _ = loop.simulate(T, [0.1, 0.15, -phi0, 0, 0, 0], pp=pp, integrator=F)
        except RuntimeError:
            return False
        return bool(np.all(np.isfinite(X)) and np.abs(X[:, 1:3]).max() < np.pi / 4
                    and np.abs(X[-1, 1:3]).max() < np.radians(3))
    assert balanced(lo) and not balanced(hi)
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if balanced(mid) else (lo, mid)
    return lo


@pytest.fixture(scope="module")
def ranges():
    return {d.NAME: working_range(d) for d in (dip_payload_lqr, dip_payload_anfis,
                                                 dip_payload_anfis_paper)}


def test_lqr_and_anfis_work_up_to_about_the_training_edge(ranges):
    """0.15 rad is the paper's edge; ours reach 0.169 (LQR) and 0.166 rad (ANFIS)."""
    for name in ("dip_payload_lqr", "dip_payload_anfis"):
        assert 0.15 <= ranges[name] < 0.19, (name, ranges[name])
    assert abs(ranges["dip_payload_anfis"] - ranges["dip_payload_lqr"]) < 0.01


def test_the_papers_gains_extend_the_range_by_about_0_04_rad(ranges):
    """0.207 against the untuned ANFIS's 0.166 rad: +0.041 rad (the paper: +0.04 rad, 26 %)."""
    ext = ranges["dip_payload_anfis_paper"] - ranges["dip_payload_anfis"]
    assert ext == pytest.approx(0.04, abs=0.01), ranges
    assert ranges["dip_payload_anfis_paper"] >= 0.19
