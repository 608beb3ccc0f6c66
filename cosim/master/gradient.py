"""The gradient of a scenario measure w.r.t. named parameters, from one sensitivity run.

A measure is the spec of cosim.batch.measures ({metric, signals, window, scale, reference}),
evaluated on the recorded grid with the same formulas; its gradient is the chain rule over
the recorded sensitivities (sensitivity.py):

    sum_sq   k sum y^2           -> 2 k sum y dy
    ise      k trapz(y^2)        -> 2 k trapz(y dy)
    iae      k trapz(|y|)        -> k trapz(sign(y) dy)        (0 where y = 0)
    itae     k trapz(t |y|)      -> k trapz(t sign(y) dy)
    final    k y(t_end)          -> k dy(t_end)
    final_abs, max_abs           -> at the sample that gives the value (differentiable
                                    where that sample is unique: said in the notes)

with y = signal - reference. Settling, rise and overshoot times and event counts jump as a
parameter moves (a sample enters or leaves a band): they have no gradient, and asking for
one is a GradientError that names a smooth measure to use instead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario import units
from .sensitivity import GradientError, SensitivityResult

SMOOTH = ("sum_sq", "ise", "iae", "itae", "final", "final_abs", "max_abs")
NOT_SMOOTH = {
    "settling_time": "itae (the time-weighted error: small when the response settles early)",
    "rise_time": "ise or itae of the error to the set-point",
    "overshoot": "max_abs of the error past the set-point, or ise",
    "event_count": "a smooth measure of the signal that triggers the events",
    "steady_state_error": "final (the error's last sample) or ise over a late window",
    "balanced": "final_abs of the angles",
}


@dataclass
class Gradient:
    measure: str
    value: float
    grad: dict                  # wrt label -> d(measure)/d(wrt)
    unit: str
    wrt_units: dict
    how: dict                   # wrt label -> "exact" | "initial condition" | "differences..."
    notes: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    result: object = None       # the SensitivityResult (every record's sensitivities), if any
    at: dict = field(default_factory=dict)   # wrt label -> the value it was taken at

    def as_dict(self):
        return {"measure": self.measure, "value": self.value, "unit": self.unit,
                "gradient": [{"wrt": k, "value": v, "unit": _per(self.unit, self.wrt_units[k]),
                              "how": self.how[k]} for k, v in self.grad.items()],
                "notes": self.notes, "stats": self.stats}


def check_measure(name: str, spec: dict) -> dict:
    """The spec with defaults (cosim.batch.measures' form); GradientError for one without a
    gradient or a malformed one."""
    if not isinstance(spec, dict):
        raise GradientError(f"measure {name!r} must be a mapping {{metric, signals, window}}")
    m = spec.get("metric")
    if m in NOT_SMOOTH:
        raise GradientError(f"measure {name!r}: {m} is not differentiable (it jumps as a "
                            f"parameter moves); use a smooth one: {NOT_SMOOTH[m]}")
    if m not in SMOOTH:
        raise GradientError(f"measure {name!r}: metric {m!r} unknown (differentiable: "
                            + ", ".join(SMOOTH) + ")")
    sig = spec.get("signals")
    if isinstance(sig, str):
        sig = [sig]
    if not isinstance(sig, list) or not sig or not all(isinstance(s, str) for s in sig):
        raise GradientError(f"measure {name!r}: signals must be a list of recorded names")
    w = spec.get("window")
    if w is not None and (not isinstance(w, (list, tuple)) or len(w) != 2 or w[1] <= w[0]):
        raise GradientError(f"measure {name!r}: window must be [t_start, t_end], start < end")
    ref = spec.get("reference", 0.0)
    refs = ref if isinstance(ref, list) else [ref] * len(sig)
    if len(refs) != len(sig) or not all(isinstance(r, (int, float, str)) and
                                        not isinstance(r, bool) for r in refs):
        raise GradientError(f"measure {name!r}: reference must be a number, a recorded name "
                            "or a list of them, one per signal")
    scale = spec.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)):
        raise GradientError(f"measure {name!r}: scale must be a number")
    return {"metric": m, "signals": list(sig), "window": None if w is None else
            (float(w[0]), float(w[1])), "scale": float(scale), "reference": refs}


def value_and_gradient(spec: dict, r: SensitivityResult):
    """(value, gradient (n_wrt,), notes) of a checked measure on a sensitivity result."""
    t = r.time
    mask = np.ones(len(t), bool)
    if spec["window"]:
        a, b = spec["window"]
        mask = (t >= a - 1e-9) & (t <= b + 1e-9)
    tt = t[mask]
    P = len(r.wrt)
    sens = r.sens if r.sens is not None else {k: np.zeros((len(t), 0)) for k in r.signals}
    ys, dys = [], []
    for lab, ref in zip(spec["signals"], spec.get("reference") or [0.0] * len(spec["signals"])):
        if lab not in r.signals:
            raise GradientError(f"measure signal {lab!r} is not recorded (recorded: "
                                + ", ".join(sorted(r.signals)) + ")")
        y = np.asarray(r.signals[lab], float)[mask]
        dy = sens[lab][mask]
        if isinstance(ref, str):
            if ref not in r.signals:
                raise GradientError(f"measure reference {ref!r} is not recorded")
            try:        # a reference recorded in another unit (a signal in deg, x in rad)
                f = units.factor(r.units.get(ref) or None, r.units.get(lab) or None)
            except units.UnitError as e:
                raise GradientError(f"measure reference {ref!r} for {lab!r}: {e}") from None
            y = y - f * np.asarray(r.signals[ref], float)[mask]
            dy = dy - f * sens[ref][mask]
        else:
            y = y - float(ref)
        ys.append(y)
        dys.append(dy)
    notes = []
    if not len(tt) or any(not np.all(np.isfinite(y)) for y in ys):
        return math.nan, np.full(P, math.nan), ["the run diverged or the window is empty"]
    m, k = spec["metric"], spec["scale"]
    g = np.zeros(P)
    if m == "sum_sq":
        v = sum(float(np.sum(y * y)) for y in ys)
        for y, dy in zip(ys, dys):
            g += 2 * (y[:, None] * dy).sum(axis=0)
    elif m == "ise":
        v = sum(float(np.trapezoid(y * y, tt)) for y in ys)
        for y, dy in zip(ys, dys):
            g += np.trapezoid(2 * y[:, None] * dy, tt, axis=0)
    elif m in ("iae", "itae"):
        w = tt if m == "itae" else np.ones_like(tt)
        v = sum(float(np.trapezoid(w * np.abs(y), tt)) for y in ys)
        for y, dy in zip(ys, dys):
            g += np.trapezoid((w * np.sign(y))[:, None] * dy, tt, axis=0)
    elif m == "final":
        v = sum(float(y[-1]) for y in ys)
        for dy in dys:
            g += dy[-1]
    else:
        if m == "final_abs":
            vals = [(abs(y[-1]), i, len(y) - 1) for i, y in enumerate(ys)]
        else:
            vals = [(float(np.max(np.abs(y))), i, int(np.argmax(np.abs(y)))) for i, y in enumerate(ys)]
        best = max(vals)
        v, i, n = best
        g = np.sign(ys[i][n]) * dys[i][n]
        ties = sum(1 for x in vals if x[0] == v) > 1 or (
            m == "max_abs" and np.count_nonzero(np.abs(ys[i]) == v) > 1)
        notes.append(f"{m}: the gradient of the sample that gives the value (t = "
                     f"{tt[n]:.6g} s)" + ("; it is not unique there: a subgradient" if ties else ""))
    return k * v, k * g, notes


def value_of(spec: dict, result) -> float:
    """The measure's value on a plain run's Result (the same formula, no gradient)."""
    shim = SensitivityResult(result.time, result.signals, None, result.units, [], [], {})
    return value_and_gradient(spec, shim)[0]


def measure_unit(spec: dict, units: dict) -> str:
    """The measure's unit from its first signal's: a compound unit in parentheses where a
    power or a product would otherwise read wrongly ("(rad/s)^2.s", not "rad/s^2.s")."""
    u = units.get(spec["signals"][0], "") or "1"
    m = spec["metric"]
    pw = f"({u})" if any(c in u for c in "./^") else u       # raised to a power
    pr = f"({u})" if "/" in u else u                          # times s
    return {"sum_sq": f"{pw}^2", "ise": f"{pw}^2.s", "iae": f"{pr}.s",
            "itae": f"{pr}.s^2"}.get(m, u)


def _per(a: str, b: str) -> str:
    if not b or b == "1":
        return a
    return f"{a}/({b})" if any(c in b for c in "./^") else f"{a}/{b}"


def gradient(run, spec: dict, name: str = "measure", overrides=None) -> Gradient:
    """One sensitivity run (a sensitivity.SensitivityRun) and the measure's gradient."""
    return gradients(run, {name: spec}, overrides)[name]


def gradients(run, specs: dict, overrides=None) -> dict:
    """Several measures' gradients from one sensitivity run: {name: Gradient}."""
    r = run.run(overrides)
    if r.stats.get("failure") or r.stats.get("diverged_at") is not None:
        why = r.stats.get("failure") or f"diverged at t = {r.stats['diverged_at']:.6g} s"
        raise GradientError(f"{', '.join(specs)}: the run did not finish ({why}): no gradient")
    out = {}
    for name, spec in specs.items():
        v, g, notes = value_and_gradient(spec, r)
        out[name] = Gradient(name, float(v), {w.label: float(x) for w, x in zip(r.wrt, g)},
                             measure_unit(spec, r.units), {w.label: w.unit for w in r.wrt},
                             {w.label: w.how for w in r.wrt}, r.notes + notes, r.stats, r,
                             {w.label: float(x) for w, x in zip(r.wrt, run.values)})
    return out


def write_sensitivities(path, r: SensitivityResult) -> None:
    """The recorded sensitivities as a CSV beside a run's: `time` and one column
    d(label)/d(wrt) per recorded Real label and parameter; a second header line gives each
    column's unit. Written atomically; numbers as repr (they round-trip)."""
    from pathlib import Path

    from ..atomic import write_bytes as write_atomic
    cols, units_ = ["time"], ["s"]
    data = [r.time]
    for lab, S in r.sens.items():
        for j, w in enumerate(r.wrt):
            cols.append(f"d({lab})/d({w.label})")
            units_.append(_per(r.units.get(lab, "") or "1", w.unit))
            data.append(S[:, j])
    lines = [",".join(cols), "# units: " + ",".join(units_)]
    for i in range(len(r.time)):
        lines.append(",".join(repr(float(c[i])) for c in data))
    write_atomic(Path(path), ("\n".join(lines) + "\n").encode())


def nominal(plan, w) -> float:
    """The plan's value of a wrt variable: its start value in the scenario, else the FMU's."""
    cp = plan.components[w.comp]
    for v, x in cp.start_values:
        if v.vr == w.var.vr and v.type == w.var.type:
            return float(x)
    for sv in cp.md.modelVariables:
        if sv.valueReference == w.var.vr and sv.type == "Real" and sv.start is not None:
            return float(sv.start)
    raise GradientError(f"wrt {w.label!r}: no start value to difference around")


def whole_run_differences(session, spec, ws, name="measure", overrides=None, why=""):
    """The gradient by central differences of whole runs on `session` (2 runs a column,
    h = sqrt(rtol) max(|p|, 1e-2), the scenario's tolerances): for FMUs without
    derivatives, and as the independent check of the sensitivities."""
    plan = session.plan
    rtol = plan.scenario.solver.rtol
    base = dict(overrides or {})
    res0 = session.run(base or None)
    v0 = value_of(spec, res0)
    grad, hs, at = {}, {}, {}
    for w in ws:
        p0 = at[w.label] = float(base.get(w.label, nominal(plan, w)))
        h = math.sqrt(rtol) * max(abs(p0), 1e-2)
        vals = []
        for sgn in (1, -1):
            ov = dict(base)
            ov[w.label] = p0 + sgn * h
            vals.append(value_of(spec, session.run(ov)))
        grad[w.label] = (vals[0] - vals[1]) / (2 * h)
        hs[w.label] = h
    how = {w.label: f"central differences of whole runs (h = {hs[w.label]:.3g})" for w in ws}
    notes = ([why] if why else []) + [
        f"central differences of whole runs: {2 * len(ws) + 1} runs, h = sqrt(rtol) "
        f"max(|p|, 1e-2) with rtol = {rtol:g} (error about sqrt(rtol) relative)"]
    return Gradient(name, float(v0), grad, measure_unit(spec, res0.units),
                    {w.label: w.unit for w in ws}, how, notes, {"runs": 2 * len(ws) + 1},
                    at=at)
