"""Seed 000's ANFIS controller from the committed designs: close to its LQR teacher on held-out
trajectories, a rule surface like Fig. 4, and the paper's scaling gains balancing its test points."""
from __future__ import annotations

import numpy as np
import pytest

from controllers import dip_payload_anfis as anfis_decl
from controllers import dip_payload_anfis_tuned as tuned_decl
from cosim.control.designs import load_design
from cosim.control.loop import Loop
from models.dip_payload import model


def test_anfis_reproduces_the_lqr_on_held_out_trajectories():
    d = load_design("dip_payload_anfis")
    K = np.asarray(d["teacher"]["K"]).ravel()
    # Fresh held-out initial states (another seed than the design's), inside the box.
    rng = np.random.default_rng(2024)
    lo, hi = np.array([-0.1, -0.15, -0.15]), np.array([0.1, 0.15, 0.15])
    states = [tuple(lo + (hi - lo) * rng.random(3)) for _ in range(5)]
    runs = anfis_decl.lqr_runs(states, K)
    assert anfis_decl.relative_rms(anfis_decl.fis_from(d), runs) < 0.02


def test_anfis_law_equals_the_trained_fis_on_the_lqr_inputs():
    """The casadi law (what the FMU runs) is E, EC from the state, then the FIS."""
    d = load_design("dip_payload_anfis")
    ctrl = anfis_decl.system(d)
    fis = anfis_decl.fis_from(d)
    Kx, Kxd = np.asarray(d["Kx"]), np.asarray(d["Kxd"])
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = rng.uniform(-0.2, 0.2, 6)
        u = ctrl.output(ctrl.x0, np.concatenate([x, [0.0]]))[0]
        assert u == pytest.approx(fis(-Kx @ x[:3], -Kxd @ x[3:])[0], rel=1e-12, abs=1e-9)


def test_rule_surface_is_monotone_like_the_lqr_plane():
    """Both inputs push the force the way the LQR does (k3, k6 > 0): u grows with E and EC."""
    fis = anfis_decl.fis_from(load_design("dip_payload_anfis"))
    E = np.linspace(fis.centers[0].min(), fis.centers[0].max(), 21)
    EC = np.linspace(fis.centers[1].min(), fis.centers[1].max(), 21)
    U = fis(np.repeat(E, 21), np.tile(EC, 21)).reshape(21, 21)
    assert np.all(np.diff(U, axis=0) > 0) and np.all(np.diff(U, axis=1) > 0)


def test_paper_gains_balance_every_test_point_of_the_papers_objective():
    """The paper's GA result (Ke = 1.0228, Kec = 1.1048, Ku = 1.1066) on our trained ANFIS: all
    three of the paper's test points balance, (0.1, 0.15, -0.19) included, which the untuned
    gains do not (section 4.2). Independent of any GA of ours."""
    from controllers import dip_payload_anfis_paper as paper_decl
    objective = tuned_decl.Objective(load_design("dip_payload_anfis"))
    p = paper_decl.PAPER
    paper = objective.per_point([p["Ke"], p["Kec"], p["Ku"]])
    untuned = objective.per_point([1.0, 1.0, 1.0])
    assert all(f < tuned_decl.DIVERGED for f in paper)
    assert untuned[2] == tuned_decl.DIVERGED


def test_ga_cost_through_the_fmus_equals_casadi_integration():
    """The GA scored its candidates by FMU co-simulation (cosim.batch); CVODES on the casadi
    model of the same loop (an independent integrator and code path) gives the same F, point
    by point, for the tuned gains and for the paper's."""
    d = load_design("dip_payload_anfis_tuned")
    t = d["tuning"]
    # the cost holds only the nominal initial states: the range-extension point and the
    # payloads R(1)-R(5) are claims tested out of sample (issue 10)
    assert [tuple(p) for p in t["test_points"]] == [(0.1, 0.1, -0.1), (0.1, 0.15, -0.15)]
    objective = tuned_decl.Objective(load_design("dip_payload_anfis"), t["test_points"])
    s = d["scaling"]
    assert objective.per_point([s["Ke"], s["Kec"], s["Ku"]]) == \
        pytest.approx(t["F_tuned_per_point"], rel=1e-5)
    paper = tuned_decl.PAPER
    assert objective.per_point([paper["Ke"], paper["Kec"], paper["Ku"]]) == \
        pytest.approx(t["F_with_paper_gains_per_point"], rel=1e-5)


def test_tuned_anfis_extends_the_working_range_lqr_does_not():
    """(0.1, 0.15, -0.19): the paper's range-extension point (section 4.2)."""
    from controllers import dip_payload_lqr as lqr_decl

    plant = model()
    x0 = [0.1, 0.15, -0.19, 0, 0, 0]
    t = np.linspace(0, 5, 501)
    pp = plant.params(m3=lqr_decl.M3_R3)

    def final_angles(ctrl):
        try:
            X, _ = Loop(plant, ctrl).simulate(t, x0, pp=pp)
        except RuntimeError:
            return np.inf
        return np.abs(X[-1, 1:3]).max() if np.all(np.isfinite(X)) else np.inf

    assert final_angles(lqr_decl.system(load_design("dip_payload_lqr"))) > 0.1
    assert final_angles(tuned_decl.system(load_design("dip_payload_anfis_tuned"))) < 1e-2
