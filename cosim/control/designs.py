"""Stored controller designs: `controllers/designs/<name>.yaml`, written by `make design`.

A design file holds the numbers a controller declaration builds its law from, plus their
provenance (model, operating point, weights, optimiser settings, final cost). The writer is
deterministic (same dict -> same bytes) so that a review shows when a number changes.
"""
from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import yaml

from ..scenario.errors import ScenarioError
from ..scenario.yamlnodes import load_yaml


def design_dir() -> Path:
    """controllers/designs/ of the current workspace (cosim/workspace.py)."""
    from ..workspace import current
    return current().designs


class DesignFileError(ValueError):
    """A design file is missing or malformed (message names the file and what is valid)."""


def design_path(name: str) -> Path:
    return design_dir() / f"{name}.yaml"


def available_designs() -> list[str]:
    return sorted(p.stem for p in design_dir().glob("*.yaml"))


def load_design(name: str) -> dict:
    """The stored design `name` as a dict (matrices as nested lists of floats)."""
    path = design_path(name)
    if not path.exists():
        names = available_designs()
        raise DesignFileError(f"{path}: no such design" + suggest_name(name, names) + f"; available: {', '.join(names) or 'none'} "
                          "(run `make design` to compute them)")
    try:        # the scenarios' loader: a mistake is `file:line: message`
        data = load_yaml(path.read_text(), str(path), empty=True)
    except ScenarioError as err:
        raise DesignFileError(str(err)) from None
    if not isinstance(data, dict) or "controller" not in data:
        raise DesignFileError(f"{path}:{getattr(data, 'line', 1)}: expected a mapping with a "
                              "'controller' field")
    return data


def seen_run(what: str, plant: str, window, start=None, inputs=None, parameters=None) -> dict:
    """One closed-loop run a design computed (a cost term, a training run, a fitted target),
    as the design file's `saw:` list records it: the plant FMU's name, its start values and
    parameters and the controller inputs held over the run (all in SI units; start values not
    listed are 0), and the window [0, T] s of the run's own time the design looked at. A
    scenario claim judged on the same run is refused unless labelled fit
    (cosim/scenario/in_sample.py). A design that ran no closed loop has `saw: []`."""
    def plain(d):
        return {k: float(v) for k, v in (d or {}).items()}
    return {"what": what, "plant": plant, "start": plain(start), "parameters": plain(parameters),
            "inputs": plain(inputs), "window": [float(window[0]), float(window[1])]}


def with_provenance(system, name: str):
    """`system`, the controller built from design `name`, carrying that design's provenance
    (cosim.provenance): its `saw:` runs, the law's parameters as built (the gains a tool may
    retune) and the sha256 of the design file. Its FMU then tells a claim from a fit in any
    folder (cosim/scenario/in_sample.py). A design file without `saw:` ran no closed loop
    (design_all writes `saw: []` for those)."""
    from cosim import provenance
    path = design_path(name)
    data = path.read_bytes()
    try:
        design = yaml.safe_load(data)
    except yaml.YAMLError as err:
        raise DesignFileError(f"{path}: not valid YAML ({err})") from None
    saw = design.get("saw") if isinstance(design, dict) else None
    if saw is not None and not (isinstance(saw, list) and all(isinstance(e, dict) for e in saw)):
        raise DesignFileError(f"{path}: saw: must be a list of runs (cosim.control.designs."
                              "seen_run), or [] for a design that ran no closed loop")
    system.provenance = provenance.record(name, data, saw)   # gains: when the FMU is made
    return system


def require(design: dict, field: str, shape: tuple | None = None) -> np.ndarray | object:
    """A field of a design, as an array of `shape` if given; clear error naming the field."""
    name = design.get("controller", "?")
    if field not in design:
        raise DesignFileError(f"{design_path(name)}{_at(design)}: missing field {field!r}; "
                              "fields present: "
                          f"{', '.join(sorted(design))}")
    value = design[field]
    if shape is None:
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape != tuple(shape):
        raise DesignFileError(f"{design_path(name)}{_at(design, field)}: field {field!r} has "
                              f"shape {arr.shape}, "
                          f"expected {tuple(shape)}")
    return arr


def _at(design, field=None) -> str:
    """':<line>' of the field (or the mapping) when the design was read from its file."""
    if not hasattr(design, "line_of"):
        return ""
    return f":{design.line_of(field) if field is not None else design.line}"


def to_plain(obj):
    """numpy scalars/arrays -> Python floats/lists so YAML stays readable and exact."""
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_plain(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        # 12 significant digits: exact enough for any gain, and free of the last-bit noise
        # that differs between BLAS builds, so a review diff shows only real changes.
        # Below 1e-9 a stored number is round-off of a true zero (a symmetric centre, the
        # imaginary part of a real eigenvalue): store 0.
        v = float(obj)
        return 0.0 if abs(v) < 1e-9 else float(f"{v:.12g}")
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


class _Dumper(yaml.SafeDumper):
    pass


def _list_repr(dumper, data):
    # Rows of numbers on one line: a matrix reads as a matrix in review.
    flow = all(isinstance(v, (int, float, bool)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _list_repr)


HEADER = ("# Generated by `make design` (python -m cosim.control.design_all) from the declaration\n"
          "# controllers/{name}.py. Do not edit by hand: change the declaration and rerun.\n")


def suggest_name(name: str, names) -> str:
    hint = difflib.get_close_matches(name, list(names), n=1)
    return f" (did you mean {hint[0]!r}?)" if hint else ""


def dump_design(design: dict) -> str:
    return HEADER.format(name=design["controller"]) + yaml.dump(to_plain(design), Dumper=_Dumper, sort_keys=False, width=100,
                     default_flow_style=False)


def write_design(design: dict) -> Path:
    path = design_path(design["controller"])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dump_design(design))
    return path
