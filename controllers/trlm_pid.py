"""The "modified PID" of the three-link manipulator (seed 001, eq. 18-21), tuned by DE.

Per joint i, eq. (21) as printed (one degree of freedom, no set-point prefilter): with the
error e_i = r_i - th_i, v_i = Kp_i e_i + Ki_i int e_i - Kd_i th_i'_f (the measured rate through
a first-order filter Tf; a step set-point has zero rate, so the D term acts on the rate alone
and does not kick), an output limit v_max with back-calculation anti-windup, and the paper's
modification: v is an acceleration command added to the free dynamics,
q'' = M^-1(-V - G) + v, i.e. the torque tau = M(q) v (no gravity compensation: the integral
action removes the steady-state error). References r[1..3] are the joint set-points.

Tuning: the paper gives neither the gains nor the DE cost. We use a standard one, fixed
before any claim was looked at: scipy's differential_evolution over (Kp_i, Ki_i, Kd_i) of the
three joints minimising the ITAE of the joint errors plus a torque penalty,
J = sum_i int t |e_i| dt + RHO int |tau|^2 dt, on the paper's step (45, 90, -90) deg ->
(90, 30, 30) deg. The cost names no rise time, overshoot or settling target. The first 5 s of
the multi-step experiment (Figs. 8-10) repeat this run exactly, so the claims judged there are
fits; the later steps start from states the DE never ran and are tested out of sample. `trlm_pid_2dof` is the 2-DOF variant (prefilter, cost on the 0.6 s rise).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import differential_evolution

from cosim.control.designs import require, seen_run
from cosim.control.laws import Reference
from cosim.control.loop import Loop
from cosim.control.pid import Channel, pid_law, step_metrics
from models.trlm import model

NAME = "trlm_pid"
START_DEG = [45.0, 90.0, -90.0]
TARGET_DEG = [90.0, 30.0, 30.0]
HORIZON, SAMPLE = 5.0, 0.005
TF, TT, V_MAX = 0.01, 0.1, 200.0   # s, s, rad/s^2
RHO = 1.0e-4                       # torque penalty, rad.s / (N.m)^2 (ITAE in rad.s^2)
BOUNDS = [(1.0, 400.0), (0.0, 1500.0), (0.5, 60.0)] * 3   # (Kp, Ki, Kd) per joint
PER_JOINT = 3
DE = {"seed": 0, "popsize": 5, "maxiter": 18, "tol": 1e-8, "mutation": (0.5, 1.0),
      "recombination": 0.7, "polish": False, "init": "latinhypercube"}
REFS = [Reference(0, "set-point of joint 1 angle th1"), Reference(2, "set-point of th2"),
        Reference(4, "set-point of th3")]


def build(gains, v_max=(V_MAX,) * 3, name: str = NAME):
    """The law for gains [Kp1, Ki1, Kd1, Kp2, ...] and acceleration limits v_max."""
    g = np.asarray(gains, dtype=float).reshape(3, PER_JOINT)
    plant = model()
    channels = [Channel(pos=2 * i, rate=2 * i + 1, ref=i, kp=g[i, 0], ki=g[i, 1], kd=g[i, 2],
                        tf=TF, tt=TT, v_max=float(v_max[i])) for i in range(3)]
    return pid_law(name, "Modified PID (eq. 21) of the three-link manipulator (seed 001)",
                   plant, channels, REFS, acceleration_through=plant.extras["mass_matrix"],
                   coordinates=[0, 2, 4])


class StepResponse:
    """The paper's step with given gains: metrics per joint, and the tuning cost.

    The arguments let a variant law (trlm_pid_2dof: one more gain per joint, a longer horizon)
    reuse the same step; by default it is this module's eq. (21) PID."""

    def __init__(self, ctrl=None, gain_keys=("Kp", "Ki", "Kd"), horizon=HORIZON,
                 rtol=1e-6, atol=1e-8):
        self.plant = model()
        self.ctrl = build(np.ones(3 * PER_JOINT)) if ctrl is None else ctrl
        self.loop = Loop(self.plant, self.ctrl)
        self.t = np.arange(0.0, horizon + SAMPLE / 2, SAMPLE)
        self.F = self.loop.integrator(self.t, rtol=rtol, atol=atol)
        names = [q.name for q in self.ctrl.parameters]
        self.idx = [names.index(f"{k}[{i}]") for i in (1, 2, 3) for k in gain_keys]
        self.idx_vmax = [names.index(f"v_max[{i}]") for i in (1, 2, 3)]
        self.x0 = np.zeros(6)
        self.x0[[0, 2, 4]] = np.radians(START_DEG)
        self.r = np.radians(TARGET_DEG)

    def run(self, gains, v_max=(V_MAX,) * 3):
        pc = self.ctrl.p0.copy()
        pc[self.idx] = gains
        pc[self.idx_vmax] = v_max
        return self.loop.simulate(self.t, self.x0, r=self.r, pc=pc, integrator=self.F)

    def metrics(self, gains, v_max=(V_MAX,) * 3) -> list[dict]:
        X, _ = self.run(gains, v_max)
        return [step_metrics(self.t, X[:, 2 * i], self.x0[2 * i], self.r[i]) for i in range(3)]

    def cost(self, gains) -> float:
        """ITAE of the three joint errors (rad.s^2) + RHO * integral of |tau|^2."""
        try:
            X, U = self.run(gains)
        except RuntimeError:
            return 1e6
        if not np.all(np.isfinite(X)):
            return 1e6
        err = np.abs(X[:, [0, 2, 4]] - self.r)
        itae = float(np.sum(np.trapezoid(self.t[:, None] * err, self.t, axis=0)))
        return itae + RHO * float(np.trapezoid(np.sum(U ** 2, axis=1), self.t))


def design() -> dict:
    resp = StepResponse()
    res = differential_evolution(resp.cost, BOUNDS, **DE)
    gains, v_max = res.x, np.full(3, V_MAX)
    return {
        "controller": NAME,
        "law": "e = r - th, v = Kp e + I - Kd rate_f (limited, anti-windup), tau = M(q) v "
               "(seed 001 eq. 21, no set-point prefilter)",
        "model": "models/trlm.py",
        "channels": [{"joint": i + 1, "Kp": gains[3 * i], "Ki": gains[3 * i + 1],
                      "Kd": gains[3 * i + 2], "v_max": v_max[i]} for i in range(3)],
        "filter_and_antiwindup": {"Tf_s": TF, "Tt_s": TT, "v_max_unit": "rad/s2"},
        "tuning": {
            "step_deg": {"from": START_DEG, "to": TARGET_DEG}, "horizon_s": HORIZON,
            "sample_s": SAMPLE,
            "cost": f"sum over joints of int t |e| dt (rad.s^2) + {RHO:g} int |tau|^2 dt "
                    "(ITAE with a torque penalty; no rise, overshoot or settling target)",
            "bounds_Kp_Ki_Kd": BOUNDS[:PER_JOINT],
            "optimiser": {"method": "scipy.optimize.differential_evolution",
                          **{k: (list(v) if isinstance(v, tuple) else v) for k, v in DE.items()}},
            "evaluations": int(res.nfev), "iterations": int(res.nit), "final_cost": res.fun,
            "step_metrics": resp.metrics(gains, v_max),
        },
        "saw": seen_step(HORIZON, "DE cost run: the paper's step"),
    }


def seen_step(horizon, what) -> list[dict]:
    """The one run the DE computed: the step from START_DEG to TARGET_DEG over `horizon`."""
    start = dict(zip(("th1", "th2", "th3"), np.radians(START_DEG)))
    inputs = {f"r[{i + 1}]": v for i, v in enumerate(np.radians(TARGET_DEG))}
    return [seen_run(f"{what} ({START_DEG} -> {TARGET_DEG} deg)", "trlm", [0.0, horizon],
                     start=start, inputs=inputs)]


def gains_of(design: dict):
    ch = require(design, "channels")
    try:
        return (np.array([[c["Kp"], c["Ki"], c["Kd"]] for c in ch], dtype=float).ravel(),
                np.array([c["v_max"] for c in ch], dtype=float))
    except (KeyError, TypeError):
        raise ValueError(f"controllers/designs/{NAME}.yaml: 'channels' must list three "
                         "mappings with Kp, Ki, Kd, v_max") from None


def system(design: dict):
    return build(*gains_of(design))
