"""Apply a sweep point to a scenario: edit its YAML document, then check it as a file.

The point is written into the document the scenario file was read into (a component's
`parameters:` or `start:`, a signal's setting), so every value goes through the same checks,
unit conversions and bounds as a value typed into the file. Which of `parameters:` and
`start:` a `comp.var` belongs to is decided once, on the host, from the FMU's
modelDescription (`classify`); workers only apply the result.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..scenario import units
from ..scenario.errors import did_you_mean
from ..scenario.signal_kinds import KINDS
from ..scenario.yamlnodes import MDict, MList, load_yaml

# the settings of each signal kind a sweep may set (cosim.scenario.signal_kinds)
SIGNAL_SETTINGS = {k.name: k.sweep for k in KINDS.values() if k.sweep}


@dataclass(frozen=True)
class Assignment:
    """Where one axis value goes: section is 'parameters', 'start' or 'signal'."""
    section: str
    owner: str          # component or signal name
    key: str            # variable or signal setting
    unit: str | None    # the unit the value is written in (None: the target's own)
    factor: float = 1.0  # for signals: axis unit -> the signal's unit


class OverrideError(ValueError):
    pass


def _mdict(**kw) -> MDict:
    d = MDict(**kw)
    d.line, d.lines = 0, {}
    return d


def classify(doc, plan, target: str, unit: str | None) -> Assignment:
    """Decide where `target` goes, against the scenario document and its resolved plan."""
    owner, key = target.split(".", 1)
    if owner in plan.components:
        cp = plan.components[owner]
        if key not in cp.vars:
            raise OverrideError(f"{target}: {owner} ({cp.path.name}) has no variable {key!r}"
                                + did_you_mean(key, cp.vars))
        v = cp.vars[key]
        if unit is not None:        # the axis's unit must convert to the variable's
            try:
                if v.type != "Real":
                    raise units.UnitError(f"{v.type} variables take no unit")
                units.factor(unit, v.unit or "")
            except units.UnitError as e:
                raise OverrideError(f"{target}: values in {unit!r} do not fit "
                                    f"{target} [{v.unit or '1'}]: {e}") from None
        if v.causality == "parameter":
            return Assignment("parameters", owner, key, unit)
        fed = [ln for ln in plan.links if ln.dst_comp == owner and ln.dst_vr == v.vr]
        if v.causality == "input" and fed:
            raise OverrideError(f"{target} cannot be swept: it is fed by the connection "
                                f"{fed[0].text!r} (line {fed[0].line}), which overwrites any "
                                "start value; sweep its source or an unconnected input")
        if v.variability == "constant" or v.initial == "calculated":
            raise OverrideError(f"{target} cannot be swept: the FMU "
                                + ("declares it constant" if v.variability == "constant" else
                                   "calculates it (initial=calculated)")
                                + "; a sweep sets parameters and start values")
        return Assignment("start", owner, key, unit)
    signals = doc.get("signals") or {}
    if owner in signals:
        spec = signals[owner]
        kind = "constant" if not isinstance(spec, dict) else next(
            (k for k in spec if k in KINDS), None)
        allowed = SIGNAL_SETTINGS.get(kind, ())
        if key not in allowed:
            raise OverrideError(f"{target}: a {kind} signal has no setting {key!r}"
                                + (did_you_mean(key, allowed) if allowed else
                                   f"; a {kind} signal cannot be swept by setting"))
        sig_unit = spec.get("unit") if isinstance(spec, dict) else None
        f = 1.0
        if unit is not None and key not in KINDS[kind].seconds:
            try:
                f = units.factor(unit, sig_unit or "")
            except units.UnitError as e:
                raise OverrideError(f"{target}: {e}") from None
        return Assignment("signal", owner, key, unit, f)
    names = list(plan.components) + list(signals)
    raise OverrideError(f"{target}: no component or signal {owner!r} in the scenario"
                        + did_you_mean(owner, names))


def apply(doc, assignments: list[Assignment], values: list[float]) -> None:
    """Write the point's values into the document (in place)."""
    comps = doc.get("components")
    for a, x in zip(assignments, values):
        if a.section == "signal":
            _set_signal(doc["signals"], a, float(x) * a.factor)
            continue
        spec = comps[a.owner]
        if not isinstance(spec, dict):
            spec = comps[a.owner] = _mdict(fmu=spec)
        other = "start" if a.section == "parameters" else "parameters"
        if isinstance(spec.get(other), dict):
            spec[other].pop(a.key, None)
        sect = spec.get(a.section)
        if not isinstance(sect, dict):
            sect = spec[a.section] = _mdict()
        sect[a.key] = _mdict(value=float(x), unit=a.unit) if a.unit else float(x)


def _set_signal(signals, a: Assignment, x: float) -> None:
    spec = signals[a.owner]
    if not isinstance(spec, dict):          # `name: 3.0` is a constant
        signals[a.owner] = x
        return
    if "constant" in spec:
        spec["constant"] = x
        return
    kind = next(k for k in spec if k in SIGNAL_SETTINGS)
    args = spec[kind]
    if not isinstance(args, dict):
        args = spec[kind] = _mdict()
    args[a.key] = x


def _table_args(spec):
    if isinstance(spec, dict) and isinstance(spec.get("table"), dict) and \
            isinstance(spec["table"].get("file"), str):
        return spec["table"]
    return None


def table_files(doc, base) -> list:
    """[(signal, Path)] of the table files the document's signals read (found as the
    scenario loader finds them: beside the scenario file first)."""
    from pathlib import Path
    out = []
    for name, spec in (doc.get("signals") or {}).items():
        args = _table_args(spec)
        if args is not None:
            f = Path(args["file"])
            if not f.is_absolute() and base is not None and (Path(base) / f).exists():
                f = Path(base) / f
            out.append((name, f))
    return out


def set_tables(doc, paths: dict[str, str]) -> None:
    """Point each table signal at a (worker-local) copy of its file."""
    for name, path in paths.items():
        _table_args(doc["signals"][name])["file"] = path


def set_fmus(doc, paths: dict[str, str]) -> None:
    """Point each component at a (worker-local) FMU file."""
    comps = doc["components"]
    for name, path in paths.items():
        spec = comps[name]
        if isinstance(spec, dict):
            spec["fmu"] = path
        else:
            comps[name] = _mdict(fmu=path)


def add_expectations(doc, extra: list) -> None:
    """Append the sweep's own expectations (plain dicts) to the scenario's."""
    if not extra:
        return
    exp = doc.get("expect")
    if not isinstance(exp, list):
        exp = MList()
        exp.line, exp.lines = 0, []
        doc["expect"] = exp
    for e in extra:
        exp.append(marked(e))
        exp.lines.append(getattr(e, "line", 0))


def marked(obj):
    """Plain dicts/lists as the line-keeping nodes the schema expects (lines kept if known)."""
    if isinstance(obj, dict):
        d = MDict((k, marked(v)) for k, v in obj.items())
        d.line, d.lines = getattr(obj, "line", 0), dict(getattr(obj, "lines", {}))
        return d
    if isinstance(obj, list):
        out = MList(marked(v) for v in obj)
        out.line = getattr(obj, "line", 0)
        out.lines = list(getattr(obj, "lines", [out.line] * len(obj)))
        return out
    return obj


def read(text: str, file: str):
    return load_yaml(text, file)
