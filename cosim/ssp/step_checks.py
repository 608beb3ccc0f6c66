"""Is the exported communication step one at which the experiment still is what it claims?

Two checks, each a one-line warning of the export:

- a sampled loop's stability bound: for each sampled controller with a stored design, the
  linearised loop sampled at its exported period (cosim.control.sampling), both as the tools
  that run an SSP exchange (Jacobi: fmpy, libcosim, Ecos; the law's output acts on the states
  of one exchange before) and as our master does (Gauss-Seidel, the bound `cosim margin`
  reports). Warned when Jacobi is unstable, with both bounds;
- a claim's coupling margin: the largest step at which each claim and fit still held in
  `cosim margin`'s runs (results/margins/<name>.json, used while the scenario is unchanged),
  warned when the exported step is beyond it. Without a stored margin, one line says the
  step is not checked against the claims (computing one takes 10-20 runs).
"""
from __future__ import annotations

from pathlib import Path


def _s(h: float) -> str:
    from ..margin import _s as fmt
    return fmt(h)


def _bound(stable, h):
    """(largest stable period, smallest unstable one) near h (stable(h) may be False)."""
    from ..margin import _double_then_bisect
    h0 = h
    while not stable(h0) and h0 > h * 1e-4:
        h0 /= 4
    if not stable(h0):
        return None, h0
    return _double_then_bisect(stable, h0, 1024 * h / h0, 8)


_RADII: dict = {}


def _radius(name, design):
    """radius_function of a design, kept per process (its plant is linearised once)."""
    import json
    from ..control.sampling import radius_function
    key = (name, json.dumps(design, sort_keys=True, default=str))
    if key not in _RADII:
        _RADII[key] = radius_function(name, design)
    return _RADII[key]


def sampled_warnings(plan, sampled: dict) -> list[str]:
    """One line per sampled controller whose loop is unstable at its exported period under
    Jacobi exchange. `sampled`: {component: (period parameter, period)}."""
    import numpy as np
    from ..control.designs import DesignFileError, design_path, load_design
    from ..control.linear import DesignError
    out = []
    for comp, (pname, period) in sampled.items():
        name = Path(plan.components[comp].path).stem
        try:
            if not design_path(name).is_file():
                continue
            radius = _radius(name, load_design(name))

            def stable(h, exchange):
                return radius(h, exchange) < 1.0
            if stable(period, "jacobi"):
                continue
            _, jac = _bound(lambda h: stable(h, "jacobi"), period)
            _, gs = _bound(lambda h: stable(h, "gauss-seidel"), period)
        except (DesignFileError, DesignError, ValueError, np.linalg.LinAlgError):
            continue               # a design this check cannot linearise: nothing to say
        out.append(f"component {comp!r} ({name}) runs sampled every {_s(period)} ({pname}): "
                   f"its linearised loop is unstable from {_s(jac)} under the Jacobi exchange "
                   "of fmpy, libcosim and Ecos"
                   + (f" (from {_s(gs)} under our master's Gauss-Seidel order)" if gs else "")
                   + "; export with --step below it")
    return out


def margin_warnings(plan, h: float, margins_root) -> list[str]:
    """One line per claim or fit whose stored coupling margin the step exceeds."""
    from ..margin import KINDS, load_stored
    sc = plan.scenario
    if not any(e.kind in KINDS for e in sc.expect):
        return []
    root = "results" if margins_root is None else margins_root
    try:
        doc, why = load_stored(sc.file, root)
    except Exception as e:           # an unreadable stored margin is said, never fatal
        doc, why = None, f"unreadable ({e})"
    if doc is None:
        return [f"the exported step {_s(h)} is not checked against the claims' coupling "
                f"margins: none stored for this scenario ({why}; `cosim margin {sc.name}` "
                "computes them)"]
    out = []
    for c in doc.get("claims", []):
        ok, bad = c.get("holds_up_to"), c.get("fails_at")
        if bad is not None and (ok is None or h > ok):
            out.append(f"{c.get('kind', 'claim')} (line {c.get('line')}) "
                       f"{c.get('text', '')!r} held up to h = {_s(ok) if ok else '?'} and "
                       f"failed at {_s(bad)} in `cosim margin` (our master's order); the "
                       f"exported step is {_s(h)}")
    return out


def step_warnings(plan, h: float, sampled: dict, margins_root=None) -> list[str]:
    return sampled_warnings(plan, sampled) + margin_warnings(plan, h, margins_root)


def jacobi_step_limit(plan, own_step=()) -> tuple[float, str] | None:
    """(the largest communication step at which every sampled controller whose period
    follows the step is stable under Jacobi exchange, the controller that sets it and its
    bound in words), or None when none is unstable at the scenario's step. A controller
    with its own period (a bound `sample_period`, or its own `step:` in the scenario: the
    names in `own_step`) is left out: its period is the experiment, which a shorter
    exchange does not change."""
    import numpy as np
    from ..control.designs import DesignFileError, design_path, load_design
    from ..control.linear import DesignError
    from ..margin import period_parameter
    sc = plan.scenario
    worst = None
    for cp in plan.components.values():
        pname, _ = period_parameter(cp.path)
        if not pname or cp.name in own_step or any(v.name == pname
                                                    for v, _ in cp.start_values):
            continue
        name = Path(cp.path).stem
        try:
            if not design_path(name).is_file():
                continue
            radius = _radius(name, load_design(name))
            if radius(sc.step, "jacobi") < 1.0:
                continue
            ok, bad = _bound(lambda h: radius(h, "jacobi") < 1.0, sc.step)
        except (DesignFileError, DesignError, ValueError, np.linalg.LinAlgError):
            continue
        if ok is None:
            continue
        if worst is None or ok < worst[0]:
            worst = (ok, f"component {cp.name!r} ({name}) sampled at the communication step "
                         f"is unstable under Jacobi exchange from {_s(bad)} (stable up to "
                         f"{_s(ok)})")
    return worst
