"""The co-simulation form of a scenario, exported as an SSP, and the archive's bindings.

The CS form is the experiment the archive can carry: every component through its
Co-Simulation interface (a controller's CS interface is its sampled law), coupled Jacobi
(`communication: {order: jacobi}`: every output is sampled before any input is set, as the
other engines exchange), recorded at every communication step (no `record_step`) so that
each engine's samples meet ours point for point. Plots are dropped (nothing is drawn).
Our master then runs the archive itself (`system: the.ssp`, through cosim.ssp.importer) with
the CS form's step, records and expectations: the same archive as the other engines.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from . import Refused

# exporter warnings that mean the archive does not run the scenario's experiment
_NOT_CARRIED = ("is not carried", "are not carried")


@dataclass
class Archive:
    name: str
    plan: object            # our master's plan of the archive itself (`system: <the .ssp>`)
    path: Path              # the .ssp
    warnings: list
    source_plan: object = None      # the plan of the scenario file's CS form, exported
    not_judged: list = field(default_factory=list)   # expectations on what it cannot hold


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


def _doc(scenario_file: Path) -> dict:
    from ..scenario.schema import read_text
    from ..scenario.yamlnodes import load_yaml
    text = read_text(scenario_file, str(scenario_file))
    load_yaml(text, str(scenario_file))          # its own file:line errors first
    return yaml.safe_load(text)


def _plan(doc: dict, file: str, base: Path):
    from ..master.limits import check_size
    from ..master.plan import resolve
    from ..scenario.schema import parse
    plan = resolve(parse(yaml.safe_dump(doc, sort_keys=False), file, base=base))
    check_size(plan)
    return plan


def cs_plan(scenario_file: Path):
    """The resolved plan of a scenario file's CS form (ScenarioError on a bad file)."""
    return _plan(cs_form_doc(_doc(scenario_file)), f"{scenario_file} (CS form)",
                 scenario_file.parent)


def _component(ref: str) -> str:
    """The component a reference reads; "" for a signal (no dot: not an FMU variable, even
    where the archive carries that signal as a source FMU of the same name)."""
    return ref.split(".", 1)[0] if "." in ref else ""


def _refs(e: dict) -> list[str]:
    refs = e.get("signals", e.get("signal", []))
    return [refs] if isinstance(refs, str) else [str(r) for r in refs]


def archive_doc(cs_doc: dict, path: Path, components: set) -> tuple[dict, list[str]]:
    """The scenario that runs the archive itself (`system: <path>`, Jacobi, the CS form's
    step, stop time, records and expectations), and the expectations left out because they
    read a signal the archive does not hold (a signal source it does not carry)."""
    doc = {k: v for k, v in cs_doc.items()
           if k in ("name", "description", "paper", "stop_time", "start_time", "step",
                    "communication", "ending")}
    doc["system"] = str(path)
    doc["record"] = [r for r in cs_doc.get("record") or [] if _component(str(r)) in components]
    kept, left = [], []
    for e in cs_doc.get("expect") or []:
        missing = [r for r in _refs(e) if _component(r) not in components]
        if missing:
            left.append(f"{e.get('claim') or e.get('fit') or e.get('check') or e.get('metric')}"
                        f": reads {', '.join(missing)}, which the archive does not hold")
        else:
            kept.append(e)
    doc["expect"] = kept
    return doc, left


def export(scenario_file: Path, out_root: Path) -> Archive:
    """Export the CS form into out_root/<name>/<name>.ssp; Refused(why) when the scenario's
    experiment cannot be carried (the exporter's own words)."""
    from ..scenario import ScenarioError
    from ..ssp.export import export_ssp
    cs_doc = cs_form_doc(_doc(scenario_file))
    try:
        source = _plan(cs_doc, f"{scenario_file} (CS form)", scenario_file.parent)
        path, warnings = export_ssp(source, out_root)
    except ScenarioError as e:
        raise Refused(f"export refused: {e}") from None
    lost = [w for w in warnings if any(s in w for s in _NOT_CARRIED)]
    if lost:
        more = f" (and {len(lost) - 1} more)" if len(lost) > 1 else ""
        raise Refused(f"the archive cannot carry the experiment: {lost[0]}{more}")
    doc, left = archive_doc(cs_doc, Path(path).resolve(), components(path))
    try:
        plan = _plan(doc, f"{path} (as a scenario)", Path(path).parent)
    except ScenarioError as e:
        raise Refused(f"our master cannot import the archive: {e}") from None
    return Archive(source.scenario.name, plan, Path(path), warnings, source, left)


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
