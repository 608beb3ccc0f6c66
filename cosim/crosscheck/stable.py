"""Scenarios whose CS form is unstable at their own step under Jacobi exchange (a sampled
law whose period follows the step, e.g. seed 002's LQ/LQI/PD at 1 ms): what every engine
does at that step, measured once (its run stops with the FMU's error, or carries on), and
how far the run at the stable step the cross-check uses instead is from the scenario's own
run (model exchange: the continuous design its claims are about)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import Refused
from .archive import components, export
from .compare import labels_of


def at_scenario_step(scenario_file: Path, engines, archives: Path, isolated) -> dict:
    """{"step", "ours": its failure or None, "engines": {engine: what it did}} for the
    archive at the scenario's own step (kept apart from the compared archive)."""
    from ..master import MasterError
    from ..runner import run
    a = export(scenario_file, Path(archives) / "at_scenario_step")
    sc = a.plan.scenario
    try:
        run(a.plan, progress=False, analyse=False)
        ours = None
    except MasterError as e:
        ours = str(e)
    labels = labels_of(a.plan, [r.label for r in a.plan.record], components(a.path))
    out = {}
    for engine in engines:
        try:
            samples, said = isolated(engine, a.path, labels, sc.stop_time, sc.step)
            reached = max((max(k) for k, _ in samples.values()), default=0) * sc.step
            bad = [lab for lab, (_, v) in samples.items()
                   if not np.all(np.isfinite(np.asarray(v, dtype=float)))]
            out[engine] = {"status": "ran", "reached": float(reached),
                           "said": said or None, "not_finite": sorted(bad),
                           "largest": _largest(samples), "frozen_from": _frozen(samples,
                                                                                  sc.step)}
        except Refused as e:
            out[engine] = {"status": "stopped", "why": str(e)}
    return {"step": sc.step, "ours": ours, "engines": out}


def _largest(samples) -> float:
    vals = [np.abs(np.asarray(v, dtype=float)) for _, v in samples.values()]
    return float(max((np.nanmax(v) for v in vals if v.size), default=0.0))


def _frozen(samples, step) -> list | None:
    """[component, time] from which none of that component's recorded signals changes any
    more (the FMU whose step failed, in an engine that carries on: its values stay as they
    were), the earliest such; None if every component's signals change to the end."""
    last, end = {}, 0
    for lab, (k, v) in samples.items():
        order = np.argsort(k)
        k, v = np.asarray(k)[order], np.asarray(v, dtype=float)[order]
        moved = np.nonzero(np.diff(v) != 0)[0]
        comp = lab.split(".", 1)[0]
        last[comp] = max(last.get(comp, 0), int(k[moved[-1] + 1]) if moved.size else 0)
        end = max(end, int(k[-1]))
    stopped = sorted((k, c) for c, k in last.items() if k < end)
    return [stopped[0][1], stopped[0][0] * step] if stopped else None


def scenario_step_fact(doc: dict) -> str:
    """The measured fact in one sentence (what each engine did at the scenario's step)."""
    parts = [f"our master stops with the FMU's error ({doc['ours'][:160]})" if doc["ours"]
             else "our master runs to the end"]
    for e, r in doc["engines"].items():
        if r["status"] == "stopped":
            parts.append(f"{e} stops ({r['why'][:120]})")
        else:
            frozen = r.get("frozen_from")
            parts.append(f"{e} carries on to t = {r['reached']:g} s"
                         + (f" (printing: {r['said'][:120]})" if r.get("said") else
                            " without a word")
                         + (f", {frozen[0]}'s values frozen from t = {frozen[1]:g} s, at up "
                            f"to {r['largest']:.2g} in magnitude" if frozen else ""))
    return f"at the scenario's own step {doc['step'] * 1e3:g} ms: " + "; ".join(parts)


def me_run(scenario_file: Path):
    """The scenario file itself, judged (its own interfaces and solver)."""
    from ..runner import run
    return run(Path(scenario_file), progress=False)


def from_me(me, res, step: float) -> dict:
    """How far a run on the CS grid (ours or an engine's, as a Result) is from the ME run, at
    the ME run's recorded times over the signals both hold, relative to the range of the ME
    signal (the worst named): `deviation` allows one communication step of time (the CS law
    acts on the states of one exchange before, so a jump of the reference shows one step
    late: at the same instant that is the jump's whole size), `same_time` does not."""
    t_me, t = np.asarray(me.time, dtype=float), np.asarray(res.time, dtype=float)
    inside = (t_me >= t[0]) & (t_me <= t[-1])
    tt = t_me[inside]
    devs, same = {}, {}
    for lab, y in me.signals.items():
        if lab not in res.signals:
            continue
        y = np.asarray(y, dtype=float)[inside]
        cs = np.asarray(res.signals[lab], dtype=float)
        d = [np.abs(np.interp(np.clip(tt + dt, t[0], t[-1]), t, cs) - y)
             for dt in (0.0, -step, step)]
        span = float(np.ptp(y)) or max(float(np.max(np.abs(y))), 1.0)
        ok = all(np.all(np.isfinite(x)) for x in d)
        devs[lab] = float(np.max(np.min(d, axis=0))) / span if ok else float("inf")
        same[lab] = float(np.max(d[0])) / span if ok else float("inf")
    worst = max(devs, key=devs.get) if devs else None
    at_once = max(same, key=same.get) if same else None
    return {"deviation": devs[worst] if worst else None, "worst": worst,
            "same_time": same[at_once] if at_once else None, "same_time_worst": at_once}


def on_grid(res, t):
    """A Result on the times t (each signal interpolated there): the CS run judged where the
    ME run was recorded, so that a verdict differs by the runs, not by the judging grid."""
    from ..master.engine import Result
    tr = np.asarray(res.time, dtype=float)
    return Result(name=res.name, time=np.asarray(t, dtype=float),
                  signals={lab: np.interp(t, tr, np.asarray(y, dtype=float))
                           for lab, y in res.signals.items()},
                  units=dict(res.units), diverged_at=res.diverged_at,
                  stats={"time_reached": float(tr[-1])})


def me_verdicts(plan, me, res) -> dict:
    """How many of the CS run's statuses, judged on the ME run's recorded times, are the ME
    run's (by position, as verdict_pairs), with the values of those that differ."""
    from .compare import _num, rejudge
    pairs = list(zip(me.verdicts, rejudge(plan, on_grid(res, me.time))))
    me_verdicts = me.verdicts
    return {"equal": sum(1 for a, b in pairs if a["status"] == b["status"]),
            "of": len(me_verdicts), "me": [v["status"] for v in me_verdicts],
            "differ": [{"expect": a["expect"], "me": a["status"], "value_me": _num(a.get("value")),
                        "cs": b["status"], "value_cs": _num(b.get("value"))}
                       for a, b in pairs if a["status"] != b["status"]]}


def me_note(d: dict) -> str:
    """A row's distance from the scenario's ME run, in words."""
    v = d["verdicts"]
    return (f"vs the scenario's own (model-exchange) run, which its claims are about: "
            f"{d['deviation']:.2g} of range ({d['worst']}) within one communication step of "
            f"time, {d['same_time']:.2g} ({d['same_time_worst']}) at the same instant (a "
            f"reference jump shows one exchange late); judged at the ME run's recorded times, "
            f"{v['equal']} of {v['of']} verdicts as the ME run's" + "".join(
                f"; {x['expect']}: ME {x['me']} ({x['value_me']}), here {x['cs']} "
                f"({x['value_cs']})" for x in v.get("differ", [])))
