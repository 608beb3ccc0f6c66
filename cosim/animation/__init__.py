"""Animations of recorded motion: results/<name>/<name>.html beside the CSV, one
self-contained page (meshcat's three.js viewer inlined) that replays the run in real time.

A scenario gets one when a component's model draws itself: an FMU built from a URDF
(`python -m cosim.fmi --urdf`: its <visual> meshes, STL or Collada, and primitives), or a
model declared from
cosim.modeling.multibody components (its frames' poses: `system.extras["frame_poses"]`)
whose file in the workspace's models/ has `geometry(p) -> [Shape]` (cosim.animation.shapes; `p`: the
parameter values by name), and the record holds that component's state (`plant.x`).

    from cosim.animation import animate
    animate("dip_lqr_ic1")    # -> <workspace>/results/dip_lqr_ic1/dip_lqr_ic1.html (written if missing)

`animate` is what the CLI verb `cosim animate NAME` calls.
"""
from __future__ import annotations

import functools
import importlib
import json
import re
import sys
from pathlib import Path

import numpy as np

from .scene import Animation, AnimationError, animation, states_from_signals

__all__ = ["Animation", "AnimationError", "animate", "animation", "write_for_run"]



@functools.lru_cache(maxsize=32)
def _model_in(root: str, name: str):
    from ..workspace import find
    ws = find(root)
    if name not in ws.plant_names():
        return None
    mod = ws.module(name)
    if not hasattr(mod, "geometry") or not hasattr(mod, "model"):
        return None
    system = mod.model()
    if "frame_poses" not in system.extras:
        return None
    return system, mod.geometry


def _model(name: str):
    """(System, geometry function) of the workspace's plant `name` (models/<name>.py), or
    None when there is none or it does not draw itself."""
    from ..workspace import WorkspaceError, current
    try:
        root = str(current().root)
    except WorkspaceError:
        return None
    return _model_in(root, name)


def _urdf_of(comp, near: Path) -> Path | None:
    """The URDF an FMU was built from (cosim.fmi --urdf says "URDF robot 'ur5'
    (ur5_robot.urdf): ..." in its description), found in the scenario's folder (or below) or
    in the example-robot-data folder; None for any other FMU."""
    m = re.match(r"URDF robot .*? \(([^()/]+\.urdf)\)", comp.md.description or "")
    if m is None:
        return None
    from ..modeling.multibody.robot_data import cache_dir
    for folder in (near, cache_dir()):
        hits = sorted(Path(folder).rglob(m.group(1))) if Path(folder).is_dir() else []
        if hits:
            return hits[0]
    raise AnimationError(f"{comp.name}: its URDF {m.group(1)} is neither in the scenario's "
                         "folder nor in example-robot-data")


def _urdf_animation(plan, cname, comp, urdf: Path, time, signals) -> Animation:
    """A URDF FMU's motion: its states are `<joint>` then `<joint>_dot` (x[k] the k-th);
    joints the FMU does not move (built with --lock) are drawn at 0."""
    import yourdfpy
    from ..modeling.multibody.assembly import ident
    from ..modeling.multibody.urdf import MOVABLE
    from . import urdf as robot
    states = [d.variable.derivative.name for d in comp.md.derivatives]
    model = yourdfpy.URDF.load(str(urdf), build_scene_graph=False, load_meshes=False).robot
    movable = [j for j in model.joints if j.type in MOVABLE and j.mimic is None]
    locked = {j.name: 0.0 for j in movable if ident(j.name) not in states}
    cols = []
    for j in movable:
        if j.name in locked:
            continue
        k = states.index(ident(j.name)) + 1
        for label in (f"{cname}.x[{k}]", f"{cname}.{ident(j.name)}"):
            if label in signals:
                cols.append(np.asarray(signals[label], float))
                break
        else:
            raise AnimationError(f"{cname}: the record holds neither {cname}.x[{k}] nor "
                                 f"{cname}.{ident(j.name)} (record {cname}.x to animate)")
    q = np.column_stack(cols)
    ok = np.all(np.isfinite(q), axis=1)
    return robot.animation(urdf, np.asarray(time, float)[ok], q[ok],
                           f"{plan.scenario.name}: {cname} ({urdf.name})", locked=locked)


def for_run(plan, time, signals) -> Animation | None:
    """The animation of a run's first component whose model draws itself, or None."""
    near = Path(plan.scenario.file).parent if plan.scenario.file else Path.cwd()
    for cname, comp in plan.components.items():
        urdf = _urdf_of(comp, near)
        if urdf is not None:
            return _urdf_animation(plan, cname, comp, urdf, time, signals)
        found = _model(comp.md.modelName)
        if found is None:
            continue
        system, geometry = found
        values = {q.name: float(q.value) for q in system.parameters}
        for var, value in comp.start_values:      # the scenario's parameter values
            if var.name in values:
                values[var.name] = float(value)
        p = [values[q.name] for q in system.parameters]
        x = states_from_signals(system, cname, signals)
        title = f"{plan.scenario.name}: {cname} ({system.name})"
        return animation(system, geometry(values), time, x, title, p)
    return None


def write_for_run(plan, res, folder: Path) -> Path | None:
    """<folder>/<name>.html for a run, when one of its models draws itself. Never fails the
    run: what cannot be drawn is said in one line on stderr."""
    from .html import write
    name = plan.scenario.name
    try:
        anim = for_run(plan, res.time, res.signals)
        return None if anim is None else write(anim, Path(folder) / f"{name}.html")
    except AnimationError as e:
        print(f"warning: {name}: no animation: {e}", file=sys.stderr)
        return None
    except Exception as e:      # a geometry that raises: the run's results are written all the same
        print(f"warning: {name}: no animation: {type(e).__name__}: {e}", file=sys.stderr)
        return None


def animate(name_or_results_dir, out_root=None) -> Path:
    """The animation page of a scenario's results (a name, or the results/<name>/ folder),
    written from its CSV when it is missing or older than the CSV. AnimationError (one line)
    when the results are missing or nothing in the run draws itself."""
    from ..analysis.results_dir import ResultsError, read_checked
    from ..master import load_plan
    from .html import write
    arg = Path(str(name_or_results_dir))
    if out_root is None:
        from ..workspace import current
        out_root = current().results
    folder = arg if arg.is_dir() else Path(out_root) / str(name_or_results_dir)
    name = folder.name
    page, csv_path, meta = folder / f"{name}.html", folder / f"{name}.csv", folder / f"{name}.json"
    if not csv_path.is_file() or not meta.is_file():
        raise AnimationError(f"{folder}: no results of a run named {name!r} (run it first: "
                             f"cosim run {name})")
    if page.is_file() and page.stat().st_mtime_ns >= csv_path.stat().st_mtime_ns:
        return page
    try:
        header, data = read_checked(folder.parent, name)
    except ResultsError as e:
        raise AnimationError(str(e)) from None
    scenario = json.loads(meta.read_text()).get("file")
    if not scenario or not Path(scenario).is_file():
        raise AnimationError(f"{meta}: the scenario file {scenario!r} of this run is gone")
    plan = load_plan(Path(scenario))
    from ..analysis.results_dir import split_header
    labels = [split_header(h)[0] for h in header]       # "plant.x[1] [m]" -> "plant.x[1]"
    signals = {lab: data[:, i] for i, lab in enumerate(labels)}
    anim = for_run(plan, data[:, 0], signals)
    if anim is None:
        raise AnimationError(f"{name}: none of its components draws itself (a model from "
                             "cosim.modeling.multibody components with geometry(p))")
    return write(anim, page)
