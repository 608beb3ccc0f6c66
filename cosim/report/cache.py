"""Run what is out of date: a run's results are current while the content they came from is
unchanged (the scenario file's bytes, the tables it reads, each FMU's GUID and bytes, and
the code that decides results: cosim.content_key.run_key).

The key is written beside the results (results/<name>/<name>.key) after they are written;
a run is redone when the key differs or any result file is missing. Runs go through
cosim.runner.run (the one whole judged run) and the results writer of `cosim run`.
"""
from __future__ import annotations

from pathlib import Path

from .. import atomic
# fmu_guid and _sha: also for the page's list of FMUs
from ..content_key import file_sha as _sha, fmu_guid, run_key  # noqa: F401


def key_path(name: str, out_root) -> Path:
    return Path(out_root) / name / f"{name}.key"


def is_current(scenario_file: Path, name: str, out_root) -> bool:
    d = Path(out_root) / name
    files = [d / f"{name}.csv", d / f"{name}.json", key_path(name, out_root)]
    if not all(f.is_file() for f in files):
        return False
    from ..analysis.results_dir import damage
    if damage(out_root, name):          # cut short, edited, not ours: run again
        return False
    try:
        return files[2].read_text().strip() == run_key(scenario_file)
    except Exception:           # an unreadable scenario is never current
        return False


def ensure(scenario_files, out_root="results", log=print) -> dict[str, str]:
    """Run every scenario whose results are out of date; {name: 'cached' | 'ran' | error}."""
    from ..analysis.report import write_results
    from ..master import MasterError, load_plan
    from ..runner import run
    from ..scenario import ScenarioError
    status = {}
    for f in scenario_files:
        f = Path(f)
        name = f.stem
        if is_current(f, name, out_root):
            status[name] = "cached"
            continue
        try:
            key = run_key(f)
            plan = load_plan(f)
            name = plan.scenario.name
            res = run(plan, progress=False)
            write_results(plan, res, out_root)
            atomic.write_text(key_path(name, out_root), key + "\n")
            status[name] = "ran"
            log(f"  ran {name}")
        except ScenarioError as e:
            status[name] = f"invalid: {e}"
            log(f"  {e}")
        except MasterError as e:
            status[name] = f"run failed: {e}"
            log(f"  {f}: run failed: {e}")
    return status
