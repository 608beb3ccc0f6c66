"""A 2-DOF variant of the manipulator's modified PID (seed 001): eq. (21) plus a set-point prefilter.

Not the paper's controller (that is `trlm_pid`, eq. (21) as printed, without a prefilter): the
prefilter and a DE cost that targets the 0.6 s rise time are ours, so the rise time this
variant shows is a fit, not a reproduced claim.

Per joint i: v_i = Kp_i e_i + Ki_i int e_i + Kd_i (r_ref_i' - th_i'_f) (measured rate through
a first-order filter Tf, output limit v_max with back-calculation anti-windup), and the
paper's modification: v is an acceleration command added to the free dynamics,
q'' = M^-1(-V - G) + v, i.e. the torque tau = M(q) v (no gravity compensation: the integral
action removes the steady-state error). References r[1..3] are the joint set-points.

Two degrees of freedom (cosim/control/pid.py): the set-point r_i passes a critically damped
second-order prefilter of natural frequency wr_i, r_ref'' = wr^2 (r - r_ref) - 2 wr r_ref',
and the PID acts on e = r_ref - th. With one degree of freedom (the error r - th alone) a
PID on this loop cannot have all the claims at once: strong feedback is needed against the
Coriolis and centrifugal torques of the step (~30 rad/s^2 at 5 rad/s, which the paper's
simplified model drops) and a prompt integral against the gravity torque that changes with
the pose, but then the integrator's zero -Ki/Kp makes the step overshoot and rise faster than
0.6 s; a slow, nearly cancelled integral (the previous design) left 0.3-0.5 deg 5 s after a
set-point change. The prefilter sets the rise time, the feedback the disturbance rejection.
The prefilter states x_ref[1..3] must start where the arm starts (bumpless start): their
default start is the hanging rest (0, the plant's default state), and a master starting the
arm elsewhere sets their start values to the arm's start angles, as the trlm_pid scenarios
do for (45, 90, -90) deg; the tuning runs with them started there.

Tuning: scipy's differential_evolution over (Kp_i, Ki_i, Kd_i, wr_i) of the three joints
(fixed acceleration limit v_max) for the paper's step (45, 90, -90) deg -> (90, 30, 30) deg,
against the claims: rise time (10-90 %) 0.6 s on every joint (targeted), overshoot <= 0.2 %,
settling (2 % band) < 4 s, no steady-state error (the largest error 2 s after the step).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import differential_evolution

from controllers import trlm_pid
from cosim.control.designs import require
from cosim.control.laws import Reference
from cosim.control.pid import Channel, pid_law, step_metrics
from models.trlm import model

NAME = "trlm_pid_2dof"
START_DEG, TARGET_DEG = trlm_pid.START_DEG, trlm_pid.TARGET_DEG   # the paper's step
HORIZON, SAMPLE = 6.0, 0.005
TF, TT, V_MAX = trlm_pid.TF, trlm_pid.TT, trlm_pid.V_MAX   # s, s, rad/s^2 (the same channels)
RISE_TARGET, OVERSHOOT_MAX, SETTLING_MAX = 0.6, 0.2, 4.0
RISE_SCALE, ERROR_SCALE, SETTLED_BY = 0.02, 0.01, 2.0   # s, deg, s (cost scales)
BOUNDS = [(10.0, 1000.0), (0.0, 3000.0), (1.0, 60.0), (3.0, 15.0)] * 3  # (Kp, Ki, Kd, wr)
PER_JOINT = 4
DE = {"seed": 0, "popsize": 6, "maxiter": 30, "tol": 1e-8, "mutation": (0.5, 1.0),
      "recombination": 0.7, "polish": False, "init": "latinhypercube"}
REFS = [Reference(0, "set-point of joint 1 angle th1"), Reference(2, "set-point of th2"),
        Reference(4, "set-point of th3")]


def build(gains, v_max=(V_MAX,) * 3, name: str = NAME, start_deg=(0.0, 0.0, 0.0)):
    """The law for gains [Kp1, Ki1, Kd1, wr1, Kp2, ...] and acceleration limits v_max; the
    prefilter states start at `start_deg` (default: the hanging rest, the plant's default
    state, so that the default controller state is an equilibrium of the loop there)."""
    g = np.asarray(gains, dtype=float).reshape(3, PER_JOINT)
    plant = model()
    channels = [Channel(pos=2 * i, rate=2 * i + 1, ref=i, kp=g[i, 0], ki=g[i, 1], kd=g[i, 2],
                        wr=g[i, 3], r0=float(np.radians(start_deg[i])), tf=TF, tt=TT,
                        v_max=float(v_max[i])) for i in range(3)]
    return pid_law(name, "Modified PID with a set-point prefilter (2-DOF, not eq. 21) of the three-link "
                   "manipulator (seed 001)", plant,
                   channels, REFS, acceleration_through=plant.extras["mass_matrix"],
                   coordinates=[0, 2, 4])


class StepResponse(trlm_pid.StepResponse):
    """The paper's step (trlm_pid's) with the prefilter starting where the arm starts, and
    this design's cost on the claims."""

    def __init__(self):
        super().__init__(build(np.ones(3 * PER_JOINT), start_deg=START_DEG),
                         ("Kp", "Ki", "Kd", "wr"), HORIZON, rtol=1e-7, atol=1e-9)

    def cost(self, gains) -> float:
        """Penalties on the claims; a response that never rises or settles gets the horizon
        for those times, so the cost stays graded (DE needs a slope, not a plateau).

        The rise time is targeted (0.6 s on each joint); "no steady-state error" is the
        largest error once the step is over (t >= SETTLED_BY), which the gravity and
        coupling torques leave unless the integral action removes them promptly."""
        try:
            X, _ = self.run(gains)
        except RuntimeError:
            return 1e6
        if not np.all(np.isfinite(X)):
            return 1e6
        c = 0.0
        after = self.t >= SETTLED_BY
        for i in range(3):
            m = step_metrics(self.t, X[:, 2 * i], self.x0[2 * i], self.r[i])
            rise = min(m["rise_time"], HORIZON)
            settle = min(m["settling_time"], HORIZON)
            c += ((rise - RISE_TARGET) / RISE_SCALE) ** 2
            c += (max(0.0, min(m["overshoot_pct"], 1e3) - 0.5 * OVERSHOOT_MAX) / 0.05) ** 2
            c += (max(0.0, settle - 0.5 * SETTLING_MAX) / 0.2) ** 2
            c += (np.degrees(np.max(np.abs(X[after, 2 * i] - self.r[i]))) / ERROR_SCALE) ** 2
        return float(c)


def design() -> dict:
    resp = StepResponse()
    res = differential_evolution(resp.cost, BOUNDS, **DE)
    gains, v_max = res.x, np.full(3, V_MAX)
    ms = resp.metrics(gains, v_max)
    return {
        "controller": NAME,
        "law": "2-DOF: r_ref'' = wr^2 (r - r_ref) - 2 wr r_ref' (prefilter), e = r_ref - th, "
               "v = Kp e + I + Kd (r_ref' - rate_f) (limited, anti-windup), tau = M(q) v "
               "(seed 001 eq. 21)",
        "model": "models/trlm.py",
        "channels": [{"joint": i + 1, "Kp": gains[4 * i], "Ki": gains[4 * i + 1],
                      "Kd": gains[4 * i + 2], "wr": gains[4 * i + 3], "v_max": v_max[i]}
                     for i in range(3)],
        "filter_and_antiwindup": {"Tf_s": TF, "Tt_s": TT, "v_max_unit": "rad/s2",
                                  "wr_unit": "rad/s",
                                  "prefilter_start_in_tuning_deg": START_DEG},
        "tuning": {
            "step_deg": {"from": START_DEG, "to": TARGET_DEG}, "horizon_s": HORIZON,
            "sample_s": SAMPLE,
            "targets": {"rise_time_s": RISE_TARGET, "overshoot_max_pct": OVERSHOOT_MAX,
                        "settling_max_s": SETTLING_MAX},
            "cost": f"sum over joints of ((tr-0.6 s)/{RISE_SCALE} s)^2 + "
                    "(max(0, OS-0.1%)/0.05%)^2 + (max(0, ts-2 s)/0.2 s)^2 + "
                    f"(max |error| for t >= {SETTLED_BY} s/{ERROR_SCALE} deg)^2",
            "bounds_Kp_Ki_Kd_wr": BOUNDS[:PER_JOINT],
            "optimiser": {"method": "scipy.optimize.differential_evolution",
                          **{k: (list(v) if isinstance(v, tuple) else v) for k, v in DE.items()}},
            "evaluations": int(res.nfev), "iterations": int(res.nit), "final_cost": res.fun,
            "achieved": ms,
        },
        "saw": trlm_pid.seen_step(HORIZON, "DE cost run: the paper's step, prefiltered"),
    }


def gains_of(design: dict) -> np.ndarray:
    ch = require(design, "channels")
    try:
        return (np.array([[c["Kp"], c["Ki"], c["Kd"], c["wr"]] for c in ch],
                         dtype=float).ravel(),
                np.array([c["v_max"] for c in ch], dtype=float))
    except (KeyError, TypeError):
        raise ValueError(f"controllers/designs/{NAME}.yaml: 'channels' must list three "
                         "mappings with Kp, Ki, Kd, wr, v_max") from None


def system(design: dict):
    return build(*gains_of(design))
