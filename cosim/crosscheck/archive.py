"""The co-simulation form of a scenario, exported as an SSP, and the archive's bindings.

The CS form is the experiment the archive can carry: every component through its
Co-Simulation interface (a controller's CS interface is its sampled law), coupled Jacobi
(`communication: {order: jacobi}`: every output is sampled before any input is set, as the
other engines exchange), recorded at every communication step (no `record_step`) so that
each engine's samples meet ours point for point. Plots are dropped (nothing is drawn).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from . import Refused

# exporter warnings that mean the archive does not run the scenario's experiment
_NOT_CARRIED = ("is not carried", "are not carried")


@dataclass
class Archive:
    name: str
    plan: object            # the resolved plan of the CS form (our master runs this)
    path: Path              # the .ssp
    warnings: list


def cs_form_doc(doc: dict) -> dict:
    """A scenario document in its co-simulation form (a copy; the input is unchanged)."""
    doc = dict(doc)
    doc["components"] = {n: dict(c, interface="co-simulation")
                         for n, c in doc["components"].items()}
    comm = dict(doc.get("communication") or {})
    comm.pop("adaptive", None)          # a fixed grid: the other engines step on one
    comm["order"] = "jacobi"
    doc["communication"] = comm
    for k in ("record_step", "plots"):
        doc.pop(k, None)
    return doc


def cs_plan(scenario_file: Path):
    """The resolved plan of a scenario file's CS form (ScenarioError on a bad file)."""
    from ..master.limits import check_size
    from ..master.plan import resolve
    from ..scenario.schema import parse, read_text
    from ..scenario.yamlnodes import load_yaml
    text = read_text(scenario_file, str(scenario_file))
    doc = yaml.safe_load(text)
    load_yaml(text, str(scenario_file))          # its own file:line errors first
    sc = parse(yaml.safe_dump(cs_form_doc(doc), sort_keys=False),
               f"{scenario_file} (CS form)", base=scenario_file.parent)
    plan = resolve(sc)
    check_size(plan)
    return plan


def export(scenario_file: Path, out_root: Path) -> Archive:
    """Export the CS form into out_root/<name>/<name>.ssp; Refused(why) when the scenario's
    experiment cannot be carried (the exporter's own words)."""
    from ..scenario import ScenarioError
    from ..ssp.export import export_ssp
    try:
        plan = cs_plan(scenario_file)
        path, warnings = export_ssp(plan, out_root)
    except ScenarioError as e:
        raise Refused(f"export refused: {e}") from None
    lost = [w for w in warnings if any(s in w for s in _NOT_CARRIED)]
    if lost:
        more = f" (and {len(lost) - 1} more)" if len(lost) > 1 else ""
        raise Refused(f"the archive cannot carry the experiment: {lost[0]}{more}")
    return Archive(plan.scenario.name, plan, Path(path), warnings)


def bindings(path: Path) -> list[tuple[str, str, str, object]]:
    """The archive's parameter bindings: (component, variable, type, value), as fmpy's SSD
    reader reads them (fmpy ignores them when it runs; Ecos applies only a named set)."""
    from fmpy.ssp.ssd import read_ssd
    out = []
    for comp in read_ssd(str(path)).system.elements:
        for pb in getattr(comp, "parameterBindings", None) or []:
            for ps in pb.parameterValues:
                out += [(comp.name, p.name, p.type, _typed(p.type, p.value))
                        for p in ps.parameters]
    return out


def _typed(type_, text):
    """A binding's value as its type (the reader gives text; fmpy's Boolean setter would
    take the text "false" as true)."""
    if type_ == "Real":
        return float(text)
    if type_ in ("Integer", "Enumeration"):
        return int(text)
    if type_ == "Boolean":
        return str(text).strip().lower() in ("true", "1")
    return str(text)


def components(path: Path) -> set[str]:
    from fmpy.ssp.ssd import read_ssd
    return {c.name for c in read_ssd(str(path)).system.elements}
