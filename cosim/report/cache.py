"""Run what is out of date: a run's results are current while the content they came from is
unchanged (the scenario file's bytes, the tables it reads, each FMU's GUID and bytes, and
the code that decides results: cosim.codehash).

The key is written beside the results (results/<name>/<name>.key) after they are written;
a run is redone when the key differs or any result file is missing. Runs go through
cosim.runner.run (the one whole judged run) and the results writer of `cosim run`.
"""
from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

KEY_VERSION = b"cosim-results-key 2\n"


def fmu_guid(path: Path) -> str:
    """The guid attribute of an FMU's modelDescription.xml ('' if unreadable)."""
    import xml.etree.ElementTree as ET
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        return root.get("guid", "")
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return ""


def _sha(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def content_key(scenario_file: Path) -> str:
    """sha256 over what a run's results depend on; raises ScenarioError for a bad file."""
    from ..scenario import load
    sc = load(scenario_file)
    from ..codehash import code_hash
    h = hashlib.sha256(KEY_VERSION)
    h.update(code_hash().encode() + b"\0")
    h.update(Path(scenario_file).read_bytes())
    tables = Path(scenario_file).parent / "tables"
    if tables.is_dir() and b"table:" in Path(scenario_file).read_bytes():
        for t in sorted(tables.rglob("*")):
            if t.is_file():
                h.update(t.name.encode() + b"\0" + t.read_bytes())
    for name in sorted(sc.components):
        fmu = Path(sc.components[name].fmu)
        h.update(f"{name}\0{fmu.name}\0".encode())
        if fmu.is_file():
            h.update(f"{fmu_guid(fmu)}\0{_sha(fmu)}\0".encode())
        else:
            h.update(b"missing\0")
    return h.hexdigest()


def key_path(name: str, out_root) -> Path:
    return Path(out_root) / name / f"{name}.key"


def key_or_none(scenario_file) -> str | None:
    """content_key, or None where it cannot be computed (the results are then written
    without a key: the report runs them again rather than trust them)."""
    try:
        return content_key(Path(scenario_file))
    except Exception:  # noqa: BLE001 - no key is the safe answer
        return None


def is_current(scenario_file: Path, name: str, out_root) -> bool:
    d = Path(out_root) / name
    files = [d / f"{name}.csv", d / f"{name}.json", key_path(name, out_root)]
    if not all(f.is_file() for f in files):
        return False
    from ..analysis.results_dir import damage
    if damage(out_root, name):          # cut short, edited, not ours: run again
        return False
    try:
        return files[2].read_text().strip() == content_key(scenario_file)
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
            key = content_key(f)
            plan = load_plan(f)
            name = plan.scenario.name
            res = run(plan, progress=False)
            write_results(plan, res, out_root, key=key)
            status[name] = "ran"
            log(f"  ran {name}")
        except ScenarioError as e:
            status[name] = f"invalid: {e}"
            log(f"  {e}")
        except MasterError as e:
            status[name] = f"run failed: {e}"
            log(f"  {f}: run failed: {e}")
    return status
