"""Co-simulation master: run FMI 2.0 FMUs wired by a resolved scenario plan.

    from cosim.master import load_plan, run_plan
    plan = load_plan("scenarios/lqi_120deg.yaml")   # stage 1 (YAML) + stage 2 (names vs FMUs)
    res = run_plan(plan)                             # no files written, nothing judged
    res.time, res.signals["plant.phi_dot"]

Many runs of one plan on the same instances (sweeps, optimisers): `Session(plan).run(
overrides={"plant.m3": 0.8})` (see session.py). `engine="python"` (run_plan, Session)
selects the reference Python loop instead of the compiled kernel (kernel.c).

The master returns results and never judges them: verdicts are `cosim.analysis`, applied by
whoever runs it (`cosim.runner.run` is the one entry for a whole run).
`load_plan` raises cosim.scenario.ScenarioError for a bad file or a name the FMUs lack.
"""
from __future__ import annotations

from pathlib import Path

from .engine import Master, MasterError, Result, run_plan
from .session import Session

__all__ = ["load_plan", "run_plan", "Session", "Master", "MasterError", "Result"]


def load_plan(path):
    from ..scenario.schema import load
    from .limits import check_size
    from .plan import resolve
    plan = resolve(load(Path(path)))
    check_size(plan)        # before anything is allocated
    return plan
