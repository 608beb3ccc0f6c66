"""Error-controlled communication steps for co-simulation runs (opt-in per scenario).

    communication: {adaptive: {tol: 1.0e-6, min_step: 1.0e-6, max_step: 0.01}}

Step doubling on the coupling variables (the CS outputs that feed other components): from
a communication point t every FMU's state is saved (fmi2GetFMUstate); one step of h and,
from the restored state, two steps of h/2 (with an exchange at t + h/2) are made; the
estimate of the coupling error is

    err = max_i |y_i(h) - y_i(h/2, h/2)| / (tol h (1 + |y_i(h/2, h/2)|))

(error per unit step: tol is a rate, 1/s, so the accumulated coupling error over a run
stays near tol * stop_time).

err <= 1 accepts the two half steps (the more accurate result) and the next step is
h * min(2, max(0.2, 0.9 / sqrt(err))); err > 1 restores the saved states (fmi2SetFMUstate)
and retries with h * max(0.2, 0.9 / sqrt(err)). The first step is the scenario's `step`;
steps stay within [min_step, max_step] and land exactly on record points and scenario
events. A step at min_step is accepted whatever its error; such steps are counted and
make the run's stats carry a warning (`stats["warnings"]`, shown in the summary and on its
verdict line), since its results are then not within tol. min_step is at least
stop_time x 1e-6 (the scenario check refuses less), and a step that does not move t (float
resolution) stops the run with an error instead of looping. The run's stats
say how many steps were accepted and rejected. Every component must be co-simulation and
able to get and set its state; otherwise the scenario is refused before the run.
"""
from __future__ import annotations

import math

import numpy as np

from . import interrupt
from .stepping import MasterSteps


class AdaptiveSteps(MasterSteps):
    """The stepping algorithm of a scenario with `communication: adaptive` (stepping.py's
    interface): whole runs only, on the Python engine."""

    name = "adaptive"
    not_pausable = ("step-by-step runs use fixed communication steps; this scenario "
                    "chooses its steps (communication.adaptive): use run()")

    def whole(self, wall0):
        return run_adaptive(self.m, wall0)


def check_adaptive(plan):
    """Why this plan cannot run with adaptive steps (a one-line reason), or None."""
    ad = plan.scenario.adaptive
    if ad is None:
        return None
    if plan.scenario.start_time:
        return (f"communication.adaptive runs from t = 0; start_time "
                f"{plan.scenario.start_time:g} s is not supported with it (drop one)")
    if plan.me:
        names = ", ".join(c.name for c in plan.me)
        return (f"communication.adaptive steps co-simulation components only, and "
                f"{names} is model exchange here (make it co-simulation or drop adaptive)")
    for cp in plan.components.values():
        if not getattr(cp.md.coSimulation, "canGetAndSetFMUstate", False):
            return (f"communication.adaptive needs every FMU to get and set its state "
                    f"(rollback of a rejected step); {cp.name} ({cp.path.name}) cannot "
                    "(canGetAndSetFMUstate is false)")
    return None


def tolerance_warning(forced, accepted, worst, ad) -> str:
    """The one line that says a run's steps missed the tolerance it asked for."""
    return (f"communication.adaptive: {forced} of {accepted} steps were accepted at min_step "
            f"({ad.min_step:g} s) with an error above tol ({ad.tol:g}/s), up to {worst:.3g} "
            "times it: the results are not within the tolerance asked for (raise tol or "
            "lower min_step)")


def run_adaptive(m, wall0):
    """The Master's run with adaptive steps (Python engine). Returns the Result."""
    from .engine import MasterError, Result
    sc, plan = m.sc, m.plan
    ad = sc.adaptive
    stop = sc.stop_time
    rstep = sc.record_step or sc.step
    rec_t, _, _, _ = m.make_grid(rstep, stop, 1)
    m.grid = rec_t
    m.data = np.full((len(rec_t), len(m.rec_labels)), np.nan)
    m.str_data = {i: [] for idx, _ in m.rec_strings for i in idx}
    m.n_rhs = 0
    m.initialise()
    comps = [m.comps[c.name] for c in plan.cs]
    comm = m.comm_ops_for([c.name for c in comps])
    # coupling variables: CS outputs that feed an input (their V slots)
    slots = sorted({m.slot[(ln.src_comp, ln.src_key)] for ln in plan.links
                    if ln.src_comp is not None and ln.src_key[0] != "String"})
    events = sorted(plan.events, key=lambda e: e[0])
    stops = sorted(set(float(x) for x in rec_t) | {float(e[0]) for e in events if e[0] > 0})
    tol_t = 1e-9 * min(sc.step, rstep)

    def exchange(t):
        m.propagate(t, comm)

    def step_all(t, h):
        for c in comps:
            st = c._doStep(c.c, t, h, 1)
            if st > 1:
                c._fail(f"{c.DO_STEP}(t={t:.9g}, h={h:g})", st)

    t, h = 0.0, sc.step
    acc = rej = forced = 0
    worst = 0.0                                     # the largest error accepted at min_step
    rec_i = 0
    ev_i = 0
    while ev_i < len(events) and events[ev_i][0] <= tol_t:
        m.apply_sets(events[ev_i][1])
        m.events.append((0.0, "scenario event"))
        ev_i += 1
    exchange(0.0)
    m.record(rec_i, 0.0)
    rec_i += 1
    diverged = None
    si = 1
    while t < stop - tol_t:
        interrupt.check()
        target = stops[si]
        h_try = min(h, ad.max_step)
        hh = min(h_try, target - t)
        if target - (t + hh) < ad.min_step:        # no sliver before a stop point
            hh = target - t
        clipped = hh < h_try * (1 - 1e-12)
        saved = [c.get_state() for c in comps]
        V0 = m.V.copy()
        try:
            while True:
                step_all(t, hh)                     # one step of hh
                exchange(t + hh)
                y_big = m.V[slots].copy()
                for c, s0 in zip(comps, saved):
                    c.set_state(s0)
                m.V[:] = V0
                exchange(t)
                step_all(t, hh / 2)                 # two steps of hh/2
                exchange(t + hh / 2)
                step_all(t + hh / 2, hh / 2)
                exchange(t + hh)
                y = m.V[slots]
                # per unit step (the error of the accepted half steps over hh, against tol
                # per second): the global error then stays within tol * stop_time
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    err = float(np.max(np.abs(y_big - y) / (ad.tol * hh * (1.0 + np.abs(y))))) \
                        if len(slots) else 0.0
                if math.isnan(err):                 # 0/0 of an underflowed tol * hh
                    err = math.inf
                if err <= 1.0 or hh <= ad.min_step * (1 + 1e-9):
                    if err > 1.0:
                        forced += 1
                        worst = max(worst, err)
                    acc += 1
                    grow = 2.0 if err == 0 else min(2.0, max(0.2, 0.9 / math.sqrt(err)))
                    break
                rej += 1
                for c, s0 in zip(comps, saved):
                    c.set_state(s0)
                m.V[:] = V0
                exchange(t)
                hh = max(ad.min_step, hh * max(0.2, 0.9 / math.sqrt(err)))
        finally:
            for c, s0 in zip(comps, saved):
                c.free_state(s0)
        t_new = t + hh
        if not t_new > t:                           # a step that does not move time
            raise MasterError(f"adaptive steps made no progress at t = {t:.17g} s "
                              f"(step {hh:g} s): raise communication.adaptive.min_step")
        if abs(t_new - target) <= tol_t:
            t_new = target
            si += 1
        if not (clipped and grow >= 1.0):          # a step cut short by a stop point
            h = min(ad.max_step, max(ad.min_step, hh * grow))   # keeps the proposal
        t = t_new
        while ev_i < len(events) and events[ev_i][0] <= t + tol_t:
            m.apply_sets(events[ev_i][1])
            m.events.append((t, "scenario event"))
            exchange(t)
            ev_i += 1
        if rec_i < len(rec_t) and abs(t - rec_t[rec_i]) <= tol_t:
            m.record(rec_i, t)
            rec_i += 1
            if not np.all(np.isfinite(m.row)):
                diverged = t
                break
        m.t_reached = t
    if not math.isfinite(t):
        raise MasterError("adaptive steps left the time axis")
    stats = {"wall_time_s": 0.0, "rhs_evals": 0, "time_reached": t, "events": len(m.events),
             "engine": "python", "engine_note": "adaptive communication steps (Python engine)",
             "solver": {"method": "co-simulation", "rtol": None, "atol": None,
                        "step": sc.step, "record_step": rstep},
             "terminated": None, "terminated_at": None,
             "steps": {"accepted": acc, "rejected": rej, "accepted_at_min_step": forced,
                       "tol": ad.tol}}
    if forced:
        stats["warnings"] = [tolerance_warning(forced, acc, worst, ad)]
    import time as _time
    stats["wall_time_s"] = _time.perf_counter() - wall0
    stats["realtime_factor"] = stop / stats["wall_time_s"] if stats["wall_time_s"] else None
    n = rec_i
    signals = {lab: m.data[:n, i].copy() for i, lab in enumerate(m.rec_labels)}
    for i, vals in m.str_data.items():
        col = np.full(n, "", dtype=object)
        col[: len(vals)] = vals[:n]
        signals[m.rec_labels[i]] = col
    return Result(sc.name, rec_t[:n], signals, m.rec_units, m.events, diverged, None, stats)
