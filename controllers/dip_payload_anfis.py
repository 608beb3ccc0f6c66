"""ANFIS controller of the loaded double inverted pendulum, trained from the LQR (seed 000).

Training set (section 3.2): LQR closed-loop runs of the nonlinear model from every initial
state of the grid y0 in {-0.1, 0, 0.1} m, theta0, phi0 in {-0.15, 0, 0.15} rad (zero rates),
5 s sampled every 10 ms; inputs E = Kx . (0 - q), EC = Kxd . (0 - q') with the LQR gains
normalised by k3 and k6 (eq. 11-13); target the LQR force. Two inputs, three Gaussian
membership functions each (9 rules), constant Sugeno consequents, Jang's hybrid learning for
10 epochs. Held out for the check: LQR runs from random initial states inside the same box.
Scaling gains Ke = Kec = Ku = 1 (dip_payload_anfis_tuned optimises them).
"""
from __future__ import annotations

import itertools

import numpy as np

from controllers import dip_payload_lqr as lqr_decl
from cosim.control.anfis import Anfis, anfis_controller, train_hybrid
from cosim.control.designs import require, seen_run
from cosim.control.loop import Loop
from models.dip_payload import model

NAME = "dip_payload_anfis"
GRID = {"y0": [-0.1, 0.0, 0.1], "theta0": [-0.15, 0.0, 0.15], "phi0": [-0.15, 0.0, 0.15]}
HORIZON, SAMPLE = 5.0, 0.01
EPOCHS, N_MF = 10, 3
HELD_OUT_SEED, N_HELD_OUT = 1, 6


def lqr_runs(initial_states, K):
    """LQR closed-loop runs of the nonlinear plant at payload R(3): (E, EC, u) per run."""
    plant = model()
    ctrl = lqr_decl.system({"controller": lqr_decl.NAME, "K": np.atleast_2d(K)})
    loop = Loop(plant, ctrl)
    t = np.arange(0.0, HORIZON + SAMPLE / 2, SAMPLE)
    F = loop.integrator(t)
    pp = plant.params(m3=lqr_decl.M3_R3)
    K = np.asarray(K, dtype=float).ravel()
    runs = []
    for y0, th0, ph0 in initial_states:
        X, U = loop.simulate(t, [y0, th0, ph0, 0, 0, 0], pp=pp, integrator=F)
        E = -(X[:, :3] @ (K[:3] / K[2]))
        EC = -(X[:, 3:6] @ (K[3:] / K[5]))
        runs.append((E, EC, U[:, 0], X))
    return runs


def held_out_states():
    rng = np.random.default_rng(HELD_OUT_SEED)
    lo, hi = np.array([-0.1, -0.15, -0.15]), np.array([0.1, 0.15, 0.15])
    return [tuple(lo + (hi - lo) * rng.random(3)) for _ in range(N_HELD_OUT)]


def relative_rms(fis: Anfis, runs) -> float:
    """RMS of (ANFIS - LQR) over the runs, relative to the range of the LQR force."""
    u = np.concatenate([r[2] for r in runs])
    f = np.concatenate([fis(r[0], r[1]) for r in runs])
    return float(np.sqrt(np.mean((f - u) ** 2)) / np.ptp(u))


def train(K):
    states = list(itertools.product(GRID["y0"], GRID["theta0"], GRID["phi0"]))
    runs = lqr_runs(states, K)
    # Keep only runs the LQR balanced (all of the grid, at R(3)): train on good behaviour.
    kept = [r for r in runs if np.all(np.isfinite(r[3])) and np.abs(r[3][-1, :3]).max() < 1e-2]
    E, EC, u = (np.concatenate([r[i] for r in kept]) for i in range(3))
    fis = train_hybrid(E, EC, u, epochs=EPOCHS, n_mf=N_MF, order=0)
    return fis, len(states), len(kept), len(u)


def design() -> dict:
    lqr = lqr_decl.design()
    K = np.asarray(lqr["K"]).ravel()
    fis, n_runs, n_kept, n_samples = train(K)
    held = held_out_states()
    return {
        "controller": NAME,
        "law": "E = Ke*Kx.(q_ref - q), EC = Kec*Kxd.(0 - q'), u = Ku*ANFIS(E, EC)",
        "model": "models/dip_payload.py",
        "teacher": {"design": lqr_decl.NAME, "K": lqr["K"]},
        "Kx": K[:3] / K[2],
        "Kxd": K[3:] / K[5],
        "scaling": {"Ke": 1.0, "Kec": 1.0, "Ku": 1.0},
        "anfis": {"inputs": ["E", "EC"], "membership": "gaussian", "n_mf": N_MF,
                  "consequents": "constant (zero-order Sugeno)", **fis.to_dict()},
        "training": {
            "grid": GRID, "rates0": 0.0, "payload_m3": lqr_decl.M3_R3,
            "horizon_s": HORIZON, "sample_s": SAMPLE, "runs": n_runs,
            "runs_balanced_and_used": n_kept, "samples": n_samples,
            "method": "Jang hybrid learning (least squares consequents, gradient premises)",
            "epochs": EPOCHS, "rms_error_per_epoch_N": fis.history,
        },
        "held_out": {"seed": HELD_OUT_SEED, "initial_states": held,
                     "relative_rms_error": relative_rms(fis, lqr_runs(held, K))},
        "saw": seen_grid(),
    }


def seen_grid() -> list[dict]:
    """The LQR runs the ANFIS was trained on (the grid at R(3), at rest, cart set-point 0):
    the ANFIS was fitted to reproduce the LQR's force along each of them."""
    return [seen_run(f"ANFIS training run (LQR teacher) from ({y0:g}, {th0:g}, {ph0:g})",
                     "dip_payload", [0.0, HORIZON], start={"y": y0, "theta": th0, "phi": ph0},
                     inputs={"r[1]": 0.0}, parameters={"m3": lqr_decl.M3_R3})
            for y0, th0, ph0 in itertools.product(GRID["y0"], GRID["theta0"], GRID["phi0"])]


def fis_from(design: dict) -> Anfis:
    a = require(design, "anfis")
    return Anfis.from_dict(a)


def system(design: dict, name: str = NAME):
    K_lqr = np.concatenate([require(design, "Kx", (3,)), require(design, "Kxd", (3,))])
    s = require(design, "scaling")
    return anfis_controller(name, "ANFIS controller of the loaded double inverted pendulum "
                            "(seed 000)", model(), fis_from(design), K_lqr,
                            lqr_decl.REFS, Ke=s["Ke"], Kec=s["Kec"], Ku=s["Ku"])


def after_design(design: dict, designs_dir) -> None:
    """`cosim design` calls this after writing the design: the rule surface, for review."""
    from cosim.control.anfis import Anfis
    from cosim.control.surface import plot_rule_surface
    plot_rule_surface(Anfis.from_dict(design["anfis"]), designs_dir / f"{NAME}_surface.png",
                      f"ANFIS control surface ({NAME})")
