"""One run: scenario file -> plan -> master -> verdicts.

The single entry that the CLI, the sweeps, the regression and the report all call, so that a
run means the same thing everywhere:

    from cosim.runner import run
    res = run("scenarios/lqi_120deg.yaml")          # judged: res.verdicts, res.passed
    res = run(plan, analyse=False)                  # an already-loaded plan, unjudged
"""
from __future__ import annotations

from pathlib import Path

from .master import Result, load_plan, run_plan
from .master.plan import Plan


def run(scenario, progress=None, analyse=True, engine="c") -> Result:
    """Run a scenario (a path or a resolved Plan); with `analyse`, fill metrics and verdicts.
    `engine`: "c" (compiled kernel where it applies, the default) or "python".

    Raises cosim.scenario.ScenarioError for a bad file (before any FMU is touched) and
    cosim.master.MasterError when an FMU call fails during the run."""
    plan = scenario if isinstance(scenario, Plan) else load_plan(Path(scenario))
    res = run_plan(plan, progress=progress, engine=engine)
    if analyse:
        from .analysis.expect import evaluate
        evaluate(plan, res)
    return res


def run_scenario(path, progress=None, analyse=True, engine="c") -> Result:
    """Alias of `run` for a scenario path (the name older callers use)."""
    return run(path, progress=progress, analyse=analyse, engine=engine)


def run_and_write(scenario_file, out_root="results") -> Path:
    """One whole judged run written as `cosim run` writes it (results/<name>/): what the
    claims table asks for when a scenario's stored results are missing or stale."""
    from .analysis.report import write_results
    from .content_key import run_key_or_none
    key = run_key_or_none(Path(scenario_file))      # of what the run starts from
    plan = load_plan(Path(scenario_file))
    return write_results(plan, run(plan, progress=False), out_root, key=key)
