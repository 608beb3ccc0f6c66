"""PD control of the coaxial robot, for comparison with LQ (seed 002, Fig. 10).

The paper gives no PD gains. Here three decoupled PD channels, derivative on the measured
rates (no filter: the rates are measured states):
  u_p2: body 2 absolute angle theta12 -> 0,
  u_p3: arm tip (body 3) absolute angle theta123 -> r[1],
  u_c : wheel angle -> integral of r[2] (the wheel-speed set-point), D on (r[2] - phi_dot).
Gains in two stages, both scipy differential_evolution on the linearised closed loop (exact
matrix-exponential step response of a 3 deg/s wheel-speed step; unstable candidates 1e6):
  1. all six gains, cost = integral of the squared wheel-speed error (relative to the step)
     + 100 x squared arm-tip angle (same scale) + 1e-3 x squared inputs. This drives the
     wheel channel to its bounds: a near-instant wheel speed, unlike the paper's PD;
  2. the two wheel gains (Kp, Kd of u_c) refitted, the body and arm gains held, to the
     paper's description of its PD response (Fig. 10): the wheel speed first reaches the
     set-point 1 s after the step and stays within 2 % of it from 2.5 s on (it overshoots
     on the way). Those two numbers are fits; the sway of bodies 1 and 2 and the level arm
     tip, which no cost here contains, are the claims tested against LQ.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import differential_evolution

from controllers import coaxial_arm_lq as lq
from cosim.control.designs import require, seen_run
from cosim.control.loop import Loop
from cosim.control.pid import Channel, pid_law
from models.coaxial_arm import model

NAME = "coaxial_arm_pd"
STEP = np.radians(3.0)          # rad/s wheel-speed step (the paper's 3 deg/s experiment)
HORIZON, SAMPLE = 5.0, 0.005
BOUNDS = [(0.0, 20.0), (0.0, 2.0)] * 3   # (Kp, Kd): fastest pole comparable to the LQ loop
DE = {"seed": 0, "popsize": 10, "maxiter": 40, "tol": 1e-9, "polish": False,
      "init": "latinhypercube"}
REACH_S, STEADY_S, BAND = 1.0, 2.5, 0.02    # the paper's PD wheel speed (Fig. 10); 2 % band
FIT_SCALE = 0.05                            # s: cost scale of the two fitted times
REFS = lq.REFS


def build(gains, name: str = NAME):
    g = np.asarray(gains, dtype=float).reshape(3, 2)
    channels = [Channel(pos=1, rate=5, kp=g[0, 0], kd=g[0, 1]),
                Channel(pos=2, rate=6, ref=0, kp=g[1, 0], kd=g[1, 1]),
                Channel(pos=3, rate=7, ref=1, ref_is_rate=True, kp=g[2, 0], kd=g[2, 1])]
    return pid_law(name, "PD control of the coaxial robot with arm (seed 002)", model(),
                   channels, REFS)


class LinearStep:
    """Closed-loop linearisation as a function of the gains; step response by expm."""

    def __init__(self):
        self.plant = model()
        self.ctrl = build(np.ones(6))
        self.loop = Loop(self.plant, self.ctrl)
        names = [q.name for q in self.ctrl.parameters]
        self.idx = [names.index(f"{k}[{i}]") for i in (1, 2, 3) for k in ("Kp", "Kd")]
        import casadi as ca
        X = ca.SX.sym("X", self.loop.nxp + self.loop.nxc)
        r = ca.SX.sym("r", self.loop.nr)
        pc = ca.SX.sym("pc", self.ctrl.np)
        f, u = self.loop.rhs_fn(X, r, self.plant.p0, pc)
        jac = ca.Function("pd_loop_lin", [X, r, pc], [ca.jacobian(f, X), ca.jacobian(f, r),
                                              ca.jacobian(u, X), ca.jacobian(u, r)])
        zero_x, zero_r = np.zeros(X.shape[0]), np.zeros(r.shape[0])
        self.lin = lambda p: jac(zero_x, zero_r, p)   # at the standing equilibrium
        self.n_steps = int(round(HORIZON / SAMPLE))

    def response(self, gains):
        pc = self.ctrl.p0.copy()
        pc[self.idx] = gains
        A, Br, Cu, Du = (np.asarray(M) for M in self.lin(pc))
        if not stable(np.linalg.eigvals(A)):
            return None
        n = A.shape[0]
        E = sla.expm(np.block([[A, Br], [np.zeros((Br.shape[1], n + Br.shape[1]))]]) * SAMPLE)
        Phi, Gam = E[:n, :n], E[:n, n:]
        r = np.array([0.0, STEP])
        x = np.zeros(n)
        X, U = [x], [Cu @ x + Du @ r]
        for _ in range(self.n_steps):
            x = Phi @ x + Gam @ r
            X.append(x)
            U.append(Cu @ x + Du @ r)
        return np.array(X), np.array(U)

    def wheel_times(self, gains):
        """(first time the wheel speed reaches the set-point, 2 % settling time, overshoot %)
        after the step, or None for an unstable loop."""
        out = self.response(gains)
        if out is None:
            return None
        y = out[0][:, 7] / STEP
        t = np.arange(len(y)) * SAMPLE
        reached = np.flatnonzero(y >= 1.0)
        outside = np.flatnonzero(np.abs(y - 1.0) > BAND)
        settle = 0.0 if not outside.size else (t[outside[-1] + 1] if outside[-1] + 1 < len(t)
                                               else np.inf)
        return (t[reached[0]] if reached.size else np.inf, settle,
                100.0 * max(0.0, float(y.max()) - 1.0))

    def fit_cost(self, wheel_gains, others) -> float:
        """Stage 2: squared misfit of the reach and settling times to the paper's 1 s, 2.5 s."""
        m = self.wheel_times(np.concatenate([others, wheel_gains]))
        if m is None:
            return 1e6
        reach, settle = min(m[0], HORIZON), min(m[1], HORIZON)
        return float(((reach - REACH_S) / FIT_SCALE) ** 2 + ((settle - STEADY_S) / FIT_SCALE) ** 2)

    def cost(self, gains) -> float:
        out = self.response(gains)
        if out is None:
            return 1e6
        X, U = out
        speed_err = (X[:, 7] - STEP) / STEP
        tip = X[:, 2] / STEP
        return float(SAMPLE * np.sum(speed_err ** 2 + 100 * tip ** 2 + 1e-3 * np.sum(U ** 2, 1)))


def design() -> dict:
    step = LinearStep()
    res = differential_evolution(step.cost, BOUNDS, **DE)
    fit = differential_evolution(step.fit_cost, BOUNDS[4:], args=(res.x[:4],), **DE)
    gains = np.concatenate([res.x[:4], fit.x])
    g = gains.reshape(3, 2)
    reach, settle, overshoot = step.wheel_times(gains)
    A = np.asarray(step.lin(_pc(step, gains))[0])
    return {
        "controller": NAME,
        "law": "three PD channels: u_p2 on theta12 -> 0, u_p3 on theta123 -> r[1], "
               "u_c on wheel angle -> int r[2] with D on r[2] - phi_dot",
        "model": "models/coaxial_arm.py",
        "operating_point": lq.operating_point(model()),
        "channels": [{"output": f"u[{i + 1}]", "Kp": g[i, 0], "Kd": g[i, 1]} for i in range(3)],
        "tuning": {
            "response": f"linearised closed loop, wheel-speed step {np.degrees(STEP):g} deg/s, "
                        f"{HORIZON} s, sampled every {SAMPLE} s",
            "cost": "sum dt*[((phi_dot - r)/r)^2 + 100 (theta123/r)^2 + 1e-3 |u|^2]",
            "bounds_Kp_Kd": BOUNDS[:2],
            "optimiser": {"method": "scipy.optimize.differential_evolution", **DE},
            "evaluations": int(res.nfev), "iterations": int(res.nit), "final_cost": res.fun,
            "stage_1_wheel_gains_Kp_Kd": res.x[4:],
        },
        "wheel_fit": {
            "what": "stage 2: Kp, Kd of u_c refitted (others held) to the paper's PD wheel "
                    f"speed: reaches the set-point {REACH_S} s after the step, within "
                    f"{100 * BAND:g} % from {STEADY_S} s on",
            "cost": f"((t_reach - {REACH_S} s)/{FIT_SCALE} s)^2 + ((t_settle - {STEADY_S} s)/"
                    f"{FIT_SCALE} s)^2 on the linearised 3 deg/s step",
            "evaluations": int(fit.nfev), "final_cost": fit.fun,
            "achieved": {"reach_s": reach, "settling_s": settle, "overshoot_pct": overshoot},
        },
        "closed_loop_eigenvalues": lq.eig_dict(np.linalg.eigvals(A)),
        "saw": seen_step(),
    }


def seen_step() -> list[dict]:
    """Both DE stages ran the linearised wheel-speed step from rest (the small-signal copy of
    the 3 deg/s experiment): the tip held at 0, the wheel speed stepped to STEP."""
    return [seen_run(f"DE cost runs (stages 1 and 2): linearised {np.degrees(STEP):g} deg/s "
                     "wheel-speed step from rest", "coaxial_arm", [0.0, HORIZON],
                     inputs={"r[1]": 0.0, "r[2]": STEP})]


def stable(eigs) -> bool:
    """Every eigenvalue in the open left half plane except one at exactly 0: the wheel angle
    is a cyclic coordinate, so shifting it together with its integrated set-point x_ref[3]
    changes nothing (a conserved quantity, not an unstable mode)."""
    eigs = np.asarray(eigs)
    rest = eigs[np.argsort(np.abs(eigs))[1:]] if np.min(np.abs(eigs)) < 1e-9 else eigs
    return bool(np.all(np.real(rest) < 0))


def _pc(step, gains):
    pc = step.ctrl.p0.copy()
    pc[step.idx] = gains
    return pc


def gains_of(design: dict) -> np.ndarray:
    ch = require(design, "channels")
    try:
        return np.array([[c["Kp"], c["Kd"]] for c in ch], dtype=float).ravel()
    except (KeyError, TypeError):
        raise ValueError(f"controllers/designs/{NAME}.yaml: 'channels' must list three "
                         "mappings with Kp, Kd") from None


def system(design: dict):
    return build(gains_of(design))
