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
    step_note: str | None = None    # why the archive's step is not the scenario's
    source_step: float | None = None    # the scenario's own step

    def judging_plan(self):
        """The archive's plan with the scenario's own signals (which the archive carries as
        source FMUs): the claims' judge sees where an input changes, and does not move a
        window's end past it (cosim.analysis.expect.steady_until), as on the scenario."""
        import dataclasses
        if self.source_plan is None:
            return self.plan
        sc = dataclasses.replace(self.plan.scenario, signals=self.source_plan.scenario.signals)
        return dataclasses.replace(self.plan, scenario=sc)


def stable_step(h: float, limit: float) -> float:
    """The largest h/n (n whole) at most half of `limit` that is a whole number of
    nanoseconds (libcosim's clock counts them: any other step drifts from our grid)."""
    import math
    ns = round(h * 1e9)
    n = max(1, math.ceil(h / (limit / 2)))
    while ns % n and n < ns:
        n += 1
    return h / n


def own_step(doc: dict) -> set:
    """The components that set their own `step:` (a sampled law's period as the experiment)."""
    return {n for n, c in (doc.get("components") or {}).items() if "step" in c}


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


def _bind_periods(cs_doc: dict, plan, h: float) -> None:
    """Bind each sampled law's period parameter to the step h (as the exporter binds it),
    so that our master's run of the CS form samples where the archive does (an unbound
    period is the FMU's own default, the scenario's step when it was built)."""
    from ..margin import period_parameter
    for name, cp in plan.components.items():
        pname, _ = period_parameter(cp.path)
        spec = cs_doc["components"][name]
        if pname and "step" not in spec and pname not in (spec.get("parameters") or {}):
            cs_doc["components"][name] = dict(spec, parameters=dict(
                spec.get("parameters") or {}, **{pname: h}))


def export(scenario_file: Path, out_root: Path, stable: bool = False) -> Archive:
    """Export the CS form into out_root/<name>/<name>.ssp; Refused(why) when the scenario's
    experiment cannot be carried (the exporter's own words). `stable`: when a sampled loop
    whose period follows the step is unstable at the scenario's step under Jacobi exchange
    (cosim.ssp.step_checks), the CS form runs at stable_step instead and `step_note` says why
    (None when the scenario's step is kept)."""
    from ..scenario import ScenarioError
    from ..ssp.export import export_ssp
    from ..ssp.step_checks import jacobi_step_limit
    cs_doc = cs_form_doc(_doc(scenario_file))
    note = None
    try:
        source = _plan(cs_doc, f"{scenario_file} (CS form)", scenario_file.parent)
        h0 = source.scenario.step
        limit = jacobi_step_limit(source, own_step(cs_doc)) if stable else None
        if limit is not None:
            cs_doc["step"] = stable_step(h0, limit[0])
            note = (f"run at step {cs_doc['step'] * 1e6:.4g} us instead of the scenario's "
                    f"{h0 * 1e6:.4g} us: {limit[1]}; this step is the largest whole-nanosecond "
                    f"fraction of the scenario's step at most half that bound (the claims "
                    f"are about the continuous design, which a small stable step approaches)")
            _bind_periods(cs_doc, source, cs_doc["step"])
            source = _plan(cs_doc, f"{scenario_file} (CS form)", scenario_file.parent)
        elif stable and own_step(cs_doc) and jacobi_step_limit(source) is not None:
            note = (f"kept at the scenario's step {h0 * 1e6:.4g} us although its sampled loop "
                    "is unstable there under Jacobi exchange: a component sets its own step "
                    f"({', '.join(sorted(own_step(cs_doc)))}), the sampled period is the "
                    "experiment")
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
    return Archive(source.scenario.name, plan, Path(path), warnings, source, left, note, h0)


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
