"""results/<name>/<name>.png: one scenario's signals in stacked panels over time.

Each declared panel (`plots:` in the scenario, else one per component) gets its own scale; a
signal far smaller than the others of its panel (the arm-tip angle beside the body angles)
moves to a panel of its own. Set-points (scenario signals) are dashed, in the colour of the
signal they are paired with; legends carry the full text, wrapped, beside the panel; a run
that fails is drawn up to its failure, which is marked; settling claims show their band and
time. Overlays of several runs: plot_compare (and cosim.report for the papers' figures).
"""
from __future__ import annotations

import numpy as np

from . import figstyle as S
from .marks import claim_note, draw_rise, draw_settling, rise_interval, settling_geometry

SPLIT_RATIO = 25.0     # a signal whose range is this much smaller than its panel's gets its own


def _legend(rec):
    """`plant.x[2]: body 2 absolute angle theta1 + theta2`: a state output is labelled with
    its coordinate's full description (wrapped when drawn, never cut)."""
    desc = rec.var.description if rec.var is not None else ""
    if desc.startswith("state ") and ": " in desc:
        return f"{rec.label}: {desc.split(': ', 1)[1]}"
    return rec.label


def _lookup(plan, ref):
    return [r for r in plan.record if r.label == ref.text or r.label.startswith(ref.text + "[")
            or (r.signal == ref.comp and ref.var is None)]


def _declared(plan):
    """[(title, [records], unit)]: the scenario's plots, or one panel per component."""
    sc = plan.scenario
    if sc.plots:
        out = []
        for p in sc.plots:
            recs = []
            for r in p.signals:
                for rec in plan.expect_signals.get(r.text) or _lookup(plan, r):
                    if rec not in recs:
                        recs.append(rec)
            out.append((p.title, recs, p.unit))
        return out
    groups: dict[str, list] = {}
    for rec in plan.record:
        if rec.var is not None and rec.var.type != "Real":
            continue
        groups.setdefault(rec.comp or "signals", []).append(rec)
    return [(k, v, None) for k, v in groups.items()]


def _span(y):
    y = y[np.isfinite(y)]
    return float(y.max() - y.min()) if len(y) else 0.0


def _split(panels, res, t_fail=None):
    """Give a signal that would be a flat line at its panel's scale a panel of its own."""
    out = []
    for title, recs, unit in panels:
        spans = {r.label: _span(S.scale_part(res.time, res.signals[r.label], t_fail)
                                * S.display(r.unit, unit)[0]) for r in recs}
        big = max(spans.values(), default=0.0)
        small = [r for r in recs if not r.signal and 0 < spans[r.label] * SPLIT_RATIO < big]
        keep = [r for r in recs if r not in small]
        out.append((title, keep, unit))
        for r in small:
            out.append((f"{title}: {r.label} at its own scale", [r], unit))
    return [p for p in out if p[1]]


def _pairs(recs):
    """Colour index per record: a set-point (scenario signal) takes the colour of the plant
    signal in the same position (setpoint[2] with the 2nd response), else its own."""
    resp = [r for r in recs if not r.signal]
    refs = [r for r in recs if r.signal]
    colour = {r.label: i for i, r in enumerate(resp)}
    for j, r in enumerate(refs):
        colour[r.label] = colour[resp[j].label] if len(refs) == len(resp) else len(resp) + j
    return colour


def _doc(res):
    return {"diverged_at": res.diverged_at, "failure": res.failure, "expectations": res.verdicts}


def plot_result(plan, res, path):
    t_fail, how = S.failure_time(_doc(res), res.time, res.signals)
    panels = _split(_declared(plan), res, t_fail)
    specs = {e.line: e for e in plan.scenario.expect}
    with S.style():
        import matplotlib.pyplot as plt
        n = max(len(panels), 1)
        heights = [S.panel_height(_legend_lines(res, recs)) for _, recs, _ in panels] or [2.0]
        fig, axes = plt.subplots(n, 1, figsize=(7.2, sum(heights) + 0.8), sharex=True,
                                 squeeze=False, gridspec_kw={"height_ratios": heights})
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for ax, (title, recs, unit) in zip(axes[:, 0], panels):
            colour = _pairs(recs)
            shown, drawn = None, []
            for rec in recs:
                f, shown = S.display(rec.unit, unit)
                # a set-point is an input: drawn whole; a response ends at the failure
                t, y = S.cut(res.time, res.signals[rec.label], None if rec.signal else t_fail)
                c = cycle[colour[rec.label] % len(cycle)]
                ax.plot(t, y * f, color=c, lw=1.0 if rec.signal else 1.3,
                        ls="--" if rec.signal else "-", label=S.wrap(_legend(rec)))
                drawn.append(S.scale_part(res.time, res.signals[rec.label] * f, t_fail))
                _claims(ax, res, specs, rec, f, c, unit)
            S.readable_limits(ax, drawn)
            ax.set_ylabel(S.axis_label(None, shown))
            ax.set_title(S.wrap(title, 70), loc="left")
            ax.grid(True, lw=0.4, alpha=0.6)
            if t_fail is not None:
                S.mark_failure(ax, t_fail, how)
            for t_ev, what in res.events[:50]:
                if what == "scenario event":
                    ax.axvline(t_ev, color="k", lw=0.6, ls=":")
            S.legend(ax)
        axes[-1, 0].set_xlabel("time [s]")
        axes[-1, 0].set_xlim(*S.time_span(res.time, t_fail))
        from .outcome import failed, summary_line
        status = ("FAIL" if failed(res.verdicts) else "PASS") + ": " + summary_line(res.verdicts)
        fig.tight_layout()
        fig.suptitle(S.wrap(f"{plan.scenario.name}: {plan.scenario.description} [{status}]", 95),
                     x=0.02, y=1.0, ha="left", va="bottom")
        S.save_png(fig, path)


def _legend_lines(res, recs):
    """The legend's text lines per entry (the panel's height follows)."""
    out = []
    for rec in recs:
        out.append(S.wrap(_legend(rec)).count("\n") + 1)
        for v in res.verdicts:
            if rec.label in (v.get("signals") or []):
                if v.get("metric") == "settling_time":
                    out += [1, 1]
                if v.get("metric") == "rise_time":
                    out += [1]
                note = claim_note(v)
                if note:
                    out.append(S.wrap(note).count("\n") + 1)
    return out + [1]          # the failure mark, if any


def _claims(ax, res, specs, rec, f, colour, unit=None):
    """Settling band and time, and size notes, of the verdicts about this record."""
    notes = []
    for v in res.verdicts:
        if rec.label not in (v.get("signals") or []):
            continue
        geom = settling_geometry(v, specs.get(v.get("line")), res.time, res.signals[rec.label],
                                 rec.unit, res.signals)
        if geom is not None:
            draw_settling(ax, geom, f, colour, unit=S.display(rec.unit, unit)[1])
        rise = rise_interval(v, specs.get(v.get("line")), res.time, res.signals[rec.label],
                             rec.unit, res.signals)
        if rise is not None:
            draw_rise(ax, rise, colour)
        note = claim_note(v)
        if note:
            notes.append(note)
    for n in notes:       # in the legend, beside the panel: never over the curves
        ax.plot([], [], " ", label=S.wrap(n))


class SignalMismatch(ValueError):
    """Runs asked to be overlaid do not share the signals asked for."""


def common_signals(results, wanted=None):
    """The labels to overlay: `wanted` (each in every run), else every Real signal all runs
    recorded. Raises SignalMismatch naming what is missing where."""
    # the same signal: the same label in the same unit (plant.x[1] of two plants may differ)
    unit0 = dict(results[0][1].units)
    per = [(name, [k for k in r.signals if not k.endswith("_count")
                   and r.units.get(k, "") == unit0.get(k, r.units.get(k, ""))])
           for name, r in results]
    if wanted:
        missing = [(lab, [n for n, keys in per if lab not in keys]) for lab in wanted]
        missing = [(lab, ns) for lab, ns in missing if ns]
        if missing:
            lab, ns = missing[0]
            have = sorted(set.intersection(*(set(k) for _, k in per)))
            raise SignalMismatch(f"{lab} is not recorded in {', '.join(ns)}; signals all runs "
                                 f"share: {', '.join(have) or 'none'}")
        return list(wanted)
    common = [k for k in per[0][1] if all(k in keys for _, keys in per[1:])]
    if not common:
        lists = "; ".join(f"{n}: {', '.join(k)}" for n, k in per)
        raise SignalMismatch(f"the runs share no recorded signal ({lists})")
    return common


def plot_compare(results, path, labels_wanted=None, unit=None, title="", docs=None):
    """Overlay the same signals of several runs (e.g. LQ against LQI, seed 002 Fig. 11), one
    panel per signal, each at its own scale; a failed run ends at its failure (marked).

    results: [(scenario name, Result)]; docs: {name: results JSON} for failure times."""
    labels = common_signals(results, labels_wanted)
    docs = docs or {}
    with S.style():
        import matplotlib.pyplot as plt
        n = len(labels)
        fig, axes = plt.subplots(n, 1, figsize=(7.2, 1.7 * n + 0.8), sharex=True, squeeze=False)
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        fails = {name: S.failure_time(docs.get(name, {}), r.time, r.signals)
                 for name, r in results}
        for ax, lab in zip(axes[:, 0], labels):
            drawn, shown = [], unit
            for i, (name, r) in enumerate(results):
                f, shown = S.display(r.units.get(lab, ""), unit)
                t_fail, how = fails[name]
                t, y = S.cut(r.time, r.signals[lab], t_fail)
                ax.plot(t, y * f, color=cycle[i % len(cycle)], lw=1.2, label=S.wrap(name))
                drawn.append(S.scale_part(r.time, r.signals[lab] * f, t_fail))
                if t_fail is not None:
                    S.mark_failure(ax, t_fail, how, cycle[i % len(cycle)], name)
            S.readable_limits(ax, drawn)
            ax.set_ylabel(S.wrap(S.axis_label(lab, shown), 22))
            ax.grid(True, lw=0.4, alpha=0.6)
            S.legend(ax)
        axes[-1, 0].set_xlabel("time [s]")
        fig.tight_layout()
        fig.suptitle(S.wrap(title or " vs ".join(n for n, _ in results), 95), x=0.02, y=1.0,
                     ha="left", va="bottom")
        S.save_png(fig, path)
