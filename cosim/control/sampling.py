"""Is a controller still stable when it runs sampled, through a zero-order hold?

A continuous-time design says nothing about the sampled loop: the coaxial robot's LQ gains
put a closed-loop pole near -23 000 rad/s and are unstable when held for 1 ms or 0.1 ms
(docs/reproduction.md, seed 002). `check_sampled` gives the spectral radius of the sampled loop of a stored
design at a period, and warns (`SampledLoopWarning`) when it is 1 or more.

Command line: ``python -m cosim.control.sampling <design> <period_s> [<period_s> ...]``.
"""
from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .designs import DesignFileError, load_design
from .linear import DesignError, sampled_spectral_radius, zoh


class SampledLoopWarning(UserWarning):
    """The sampled loop is unstable (spectral radius >= 1)."""


@dataclass(frozen=True)
class SampledCheck:
    controller: str
    period: float
    spectral_radius: float

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def __str__(self):
        verdict = "stable" if self.stable else "UNSTABLE"
        return (f"{self.controller} sampled at {self.period:g} s: spectral radius "
                f"{self.spectral_radius:.6g} ({verdict})")


def plant_of(design: dict):
    """The plant System named by the design's `model` field (models/<name>.py)."""
    path = design.get("model", "")
    if not (isinstance(path, str) and path.startswith("models/") and path.endswith(".py")):
        raise DesignFileError(f"controllers/designs/{design.get('controller')}.yaml: field 'model' "
                          f"must be 'models/<plant>.py', got {path!r}")
    return _workspace_module(path[len("models/"):-3]).model()


def linear_plant(design: dict):
    """(A, B) of the plant at the design's operating point (default: the plant's start)."""
    plant = plant_of(design)
    op = design.get("operating_point", {}) or {}
    x0 = np.asarray(op.get("x", plant.x0), dtype=float)
    u0 = np.asarray(op.get("u", plant.u0), dtype=float)
    overrides = {k: v for k, v in op.items() if k not in ("x", "u", "note")}
    A, B, _, _ = plant.linearize(x0, u0, plant.params(**overrides))
    return plant, A, B


def loop_spectral_radius(plant, ctrl, period: float, plant_x0=None, pp=None,
                         delay=False) -> float:
    """Generic check for any controller System (PID, ANFIS, ...): the plant and the
    controller's own linearisation, both with the controller inputs held over the period.
    The plant is discretised exactly (zero-order hold); the controller's states as its
    Co-Simulation FMU advances them: a sampled law (a sample-period parameter) by one
    forward-Euler step x += T f per sample (cosim/fmi/c/fmu_core.c run_samples), else
    exactly. (Exact for a sampled PID overstated its instability: trlm_pid's loop, unstable
    from 22.8 ms that way, holds its claims to 26.9 ms in the co-simulation.)"""
    from .loop import Loop, exogenous_states

    loop = Loop(plant, ctrl)
    x0 = plant.x0 if plant_x0 is None else np.asarray(plant_x0, float)
    pp = plant.p0 if pp is None else pp
    n, m = plant.nx, plant.nu
    A, B, _, _ = plant.linearize(x0, np.zeros(m), pp)
    uc0 = np.concatenate([x0, np.zeros(loop.nr)])
    Ac, Bc, Cc, Dc = ctrl.linearize(ctrl.x0, uc0)
    keep = [i for i in range(ctrl.nx) if i not in exogenous_states(ctrl, n)]
    Ac, Bc, Dc = Ac[np.ix_(keep, keep)], Bc[keep, :n], Dc[:m, :n]
    Cc = Cc[:m, keep]
    Ad, Bd = zoh(A, B, period)
    if delay:           # states (x[k], xc[k], x[k-1]): the law reads the plant's x[k-1]
        k = len(keep)
        Acd, Bcd = (np.eye(k) + period * Ac, period * Bc) if getattr(
            ctrl, "sample_period_parameter", None) else zoh(Ac, Bc, period) if k else (Ac, Bc)
        Phi = np.block([[Ad, Bd @ Cc, Bd @ Dc], [Bcd, Acd, np.zeros((k, n))],
                        [np.eye(n), np.zeros((n, k)), np.zeros((n, n))]])
        return float(max(abs(sla.eigvals(Phi))))
    if keep:
        if getattr(ctrl, "sample_period_parameter", None):
            Acd, Bcd = np.eye(len(keep)) + period * Ac, period * Bc
        else:
            Acd, Bcd = zoh(Ac, Bc, period)
        top = np.hstack([Ad + Bd @ Dc, Bd @ Cc])
        bottom = np.hstack([Bcd, Acd])
        Phi = np.vstack([top, bottom])
    else:
        Phi = Ad + Bd @ Dc
    return float(max(abs(sla.eigvals(Phi))))


def radius_function(name: str, design: dict):
    """radius(period, exchange="gauss-seidel") of the design's sampled loop, the plant
    linearised once (a search over periods calls it many times)."""
    plant, A, B = linear_plant(design)
    if "K" in design:
        K = np.atleast_2d(np.asarray(design["K"], dtype=float))
        C_int = design.get("C_int")
        return lambda T, exchange="gauss-seidel": sampled_spectral_radius(
            A, B, K, T, C_int=C_int, delay=exchange == "jacobi")
    ctrl = _workspace_module(name).system(design)
    return lambda T, exchange="gauss-seidel": loop_spectral_radius(
        plant, ctrl, T, delay=exchange == "jacobi")


def check_sampled(name: str, period: float, design: dict | None = None,
                  warn: bool = True, exchange: str = "gauss-seidel") -> SampledCheck:
    """Spectral radius of the stored design `name` used at `period` seconds; `exchange`
    "jacobi": as a Jacobi master runs the loop (one exchange later, see
    linear.sampled_spectral_radius)."""
    design = load_design(name) if design is None else design
    rho = radius_function(name, design)(period, exchange)
    result = SampledCheck(name, float(period), rho)
    if warn and not result.stable:
        warnings.warn(f"{result}: do not run this controller sampled at this period "
                      "(use the Model Exchange interface, or a design for the period)",
                      SampledLoopWarning, stacklevel=2)
    return result


def add_arguments(ap) -> None:
    ap.add_argument("design", help="a designed controller, e.g. coaxial_arm_lq")
    ap.add_argument("periods", nargs="+", metavar="PERIOD_S", help="sample periods in seconds")


def run(args) -> int:
    """`cosim sampled NAME PERIOD ...`: exit 0 when stable at every period, 1 when not."""
    try:
        periods = [float(a) for a in args.periods]
    except ValueError:
        print(f"periods must be numbers of seconds, got {args.periods}", file=sys.stderr)
        return 2
    try:
        results = [check_sampled(args.design, T, warn=False) for T in periods]
    except (DesignFileError, DesignError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for res in results:
        print(res)
    return 0 if all(r.stable for r in results) else 1


def _workspace_module(name: str):
    """controllers/<name>.py of the current workspace (cosim/workspace.py)."""
    from ..workspace import current
    return current().module(name)


if __name__ == "__main__":       # `python -m cosim.control.sampling ...` is `cosim sampled ...`
    from cosim.cli import entry
    entry(["sampled", *sys.argv[1:]])
