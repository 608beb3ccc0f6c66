"""Draw the papers' figures (scenarios/figures/*.yaml) from the runs' results.

One PNG per declared figure: its panels top to bottom, the runs overlaid in fixed colours, each
panel at its own scale with its unit; set-points dashed (in the colour of their signal when one
run is drawn, one grey line when all runs share it); a failed run ends at its failure, marked;
settling claims show band and time, the paper's value where it states one.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import figstyle as S
from ..analysis.marks import claim_note, draw_band, draw_difference, draw_paper_value, \
    draw_rise, draw_settled, paper_seconds, rise_interval, same_band, settling_geometry
from ..scenario import ScenarioError
from ..scenario.errors import did_you_mean
from .figspec import FigureSpec

SHARED_SETPOINT = "#444444"


def _series(run, label, spec_file, line):
    if label not in run.signals:
        hint = did_you_mean(label, run.signals)
        raise ScenarioError(spec_file, line, f"{label!r} is not recorded in {run.csv_path}"
                            + (hint or f" (recorded: {', '.join(run.signals)})"))
    return run.signals[label], run.units.get(label, "")


def _panel_data(fig: FigureSpec, p, runs):
    """[(label, run, t, y displayed, t_fail, how)], the set-points, and the shown unit."""
    lines, sps, shown = [], [], p.unit
    for label, scen in fig.runs.items():
        run = runs[scen]
        y, unit = _series(run, p.signal, fig.file, p.line)
        f, shown = S.display(unit, p.unit)
        y = y * f
        r = None
        if p.setpoint is not None:
            ry, runit = _series(run, p.setpoint, fig.file, p.line)
            fr, _ = S.display(runit, shown)
            r = ry * fr
            if p.error:
                y = r - y
        t_fail, how = S.failure_time(run.doc, run.time, run.signals)
        lines.append((label, run, y, f, t_fail, how))
        if r is not None and not p.error:
            sps.append((label, run, r, t_fail))
    return lines, sps, shown


def _legend_entries(fig, p, runs):
    n = []
    for label, scen in fig.runs.items():
        n.append(S.wrap(label).count("\n") + 1)
        if p.error:
            continue
        for v in runs[scen].doc.get("expectations") or []:
            if p.signal in (v.get("signals") or []):
                n += [1, 2] if v.get("metric") == "settling_time" else []
                n += [1, 1] if v.get("metric") == "rise_time" else []
                note = claim_note(v, label)
                if note:
                    n.append(S.wrap(note).count("\n") + 1)
        n.append(1)
    return n + [1, 1]


def draw(fig: FigureSpec, runs: dict, path: Path):
    """Draw `fig` from `runs` ({scenario: cosim.report.runs.Run}) into `path` (PNG)."""
    with S.style():
        import matplotlib.pyplot as plt
        heights = [S.panel_height(_legend_entries(fig, p, runs), 1.7) for p in fig.panels]
        mpl_fig, axes = plt.subplots(len(fig.panels), 1, figsize=(7.4, sum(heights) + 0.7),
                                     sharex=True, squeeze=False,
                                     gridspec_kw={"height_ratios": heights})
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        colour = {label: cycle[i % len(cycle)] for i, label in enumerate(fig.runs)}
        spans = []
        for ax, p in zip(axes[:, 0], fig.panels):
            lines, sps, shown = _panel_data(fig, p, runs)
            drawn, ends = [], []
            rim = _coincides(lines)
            for label, run, y, f, t_fail, how in lines:
                t, yy = S.cut(run.time, y, t_fail)
                # where the first run coincides with another (LQR and ANFIS in Fig. 6) it is
                # drawn wider, a rim around the other instead of vanishing under it
                wide = rim and label == lines[0][0]
                ax.plot(t, yy, color=colour[label], lw=2.6 if wide else 1.3,
                        alpha=0.75 if wide else 1.0, label=S.wrap(label))
                drawn.append(S.scale_part(run.time, y, t_fail))
                spans.append(S.time_span(run.time, t_fail))
                if t_fail is not None:
                    S.mark_failure(ax, t_fail, how, colour[label], label)
                    ends.append((t[-1], yy[-1], colour[label]))
            drawn += _setpoints(ax, sps, colour)
            if not p.error:
                _claims(ax, fig, p, lines, colour, shown)
            S.readable_limits(ax, drawn)
            lo, hi = ax.get_ylim()
            for te, ye, c in ends:          # where a failed run ends, if inside the axes
                if lo <= ye <= hi:
                    ax.plot([te], [ye], "x", color=c, ms=6)
            ax.set_title(S.wrap(p.title, 75), loc="left")
            ax.set_ylabel(S.wrap(S.axis_label(p.quantity, shown), 24))
            ax.grid(True, lw=0.4, alpha=0.6)
            if p.error:
                ax.axhline(0.0, color="k", lw=0.5)
            S.legend(ax)
        axes[-1, 0].set_xlabel("time [s]")
        axes[-1, 0].set_xlim(min(a for a, _ in spans), max(b for _, b in spans))
        mpl_fig.tight_layout()
        mpl_fig.suptitle(S.wrap(fig.title, 90), x=0.02, y=1.0, ha="left", va="bottom")
        S.save_png(mpl_fig, path)


def _coincides(lines) -> bool:
    """Does another run follow the first within 2 % of the panel's range (same time grid)?"""
    if len(lines) < 2:
        return False
    y0 = lines[0][2]
    ok0 = np.isfinite(y0)
    span = float(np.ptp(y0[ok0])) if ok0.any() else 0.0
    for _, _, y, _, _, _ in lines[1:]:
        if len(y) == len(y0):
            ok = ok0 & np.isfinite(y)
            if ok.sum() > 0.9 * ok0.sum() and np.abs(y[ok] - y0[ok]).max() <= 0.02 * span:
                return True
    return False


def _setpoints(ax, sps, colour):
    """One grey set-point when every run has the same, else one per run in its colour."""
    if not sps:
        return []
    _, run0, first, _ = sps[0]
    ok0 = np.isfinite(first)

    def agree(run, r):          # equal where both are finite (a failed run's end in NaN),
        ok = np.isfinite(r)     # compared on the first run's time grid
        if not ok.any() or not ok0.any():
            return False
        t = run0.time[ok0]
        inside = (t >= run.time[ok][0]) & (t <= run.time[ok][-1])
        return bool(np.allclose(np.interp(t[inside], run.time[ok], r[ok]), first[ok0][inside],
                                atol=1e-9 * (1 + np.abs(first[ok0]).max())))
    if len(sps) > 1 and all(agree(run, r) for _, run, r, _ in sps):
        _, run, r, _ = max(sps, key=lambda s: float(s[1].time[np.isfinite(s[2])][-1]))
        ok = np.isfinite(r)
        ax.plot(run.time[ok], r[ok], color=SHARED_SETPOINT, lw=1.0, ls="--", label="set-point")
        return [r[ok]]
    out = []
    for label, run, r, t_fail in sps:
        t, rr = S.cut(run.time, r, t_fail)
        ax.plot(t, rr, color=colour[label], lw=1.0, ls="--",
                label=S.wrap(f"set-point ({label})" if len(sps) > 1 else "set-point"))
        out.append(rr)
    return out


def _claims(ax, fig, p, lines, colour, unit):
    """Settling bands (one grey band when the runs share it), each run's settling time, the
    paper's values (a dash pattern each, a bound hatched), and notes of the size claims about
    this panel's signal. A run with no settling claim of its own on this signal is judged
    with another run's (same window, band and reference), and when two runs settle their
    difference is drawn (Fig. 11: LQ's and LQI's settling and the lead between them)."""
    geoms, notes, paper_done = [], [], set()
    n_paper = 0
    for label, run, _y, f, _tf, _how in lines:
        for v in run.doc.get("expectations") or []:
            if p.signal not in (v.get("signals") or []):
                continue
            who = label if len(lines) > 1 else ""
            spec = run.spec_of(v)
            geom = settling_geometry(v, spec, run.time, run.signals[p.signal],
                                     run.units.get(p.signal, ""), run.signals)
            if geom is not None:
                geoms.append((label, who, geom, f, v))
            rise = rise_interval(v, spec, run.time, run.signals[p.signal],
                                 run.units.get(p.signal, ""), run.signals)
            if rise is not None:
                draw_rise(ax, rise, colour[label], who)
                key = (paper_seconds(v.get("paper_value")), "rise")
                if key not in paper_done and draw_paper_value(ax, v, rise[0], colour[label],
                                                              n_paper, who):
                    paper_done.add(key)
                    n_paper += 1
            note = claim_note(v, who)
            if note:
                notes.append(note)
    judged = {g[0] for g in geoms}
    if geoms and len(lines) > 1:
        first_label, _, _, _, v0 = geoms[0]
        spec0 = next(r for lab, r, *_ in lines if lab == first_label).spec_of(v0)
        for label, run, _y, f, _tf, _how in lines:
            if label not in judged and p.signal in run.signals:
                geom = settling_geometry(v0, spec0, run.time, run.signals[p.signal],
                                         run.units.get(p.signal, ""), run.signals)
                if geom is not None:
                    geoms.append((label, label, geom, f, None))
    shared = len(geoms) > 1 and all(same_band(g[2], geoms[0][2]) for g in geoms)
    if shared:
        draw_band(ax, geoms[0][2], geoms[0][3], "#777777", unit)
    for label, who, geom, f, v in geoms:
        if not shared:
            draw_band(ax, geom, f, colour[label], unit, who)
        draw_settled(ax, geom, colour[label], who)
        if v is None:
            continue
        key = (paper_seconds(v.get("paper_value")), geom[0])     # the paper's line once
        if key not in paper_done and draw_paper_value(ax, v, geom[0], colour[label], n_paper,
                                                      who if len(lines) > 1 else ""):
            paper_done.add(key)
            n_paper += 1
    if shared and len(geoms) == 2:
        (la, _, ga, _, va), (lb, _, gb, _, vb) = geoms
        band = (va or vb or {}).get("band", "")
        draw_difference(ax, ga, gb, "#333333", la, lb, band if isinstance(band, str) else "",
                        geoms[0][3])
    for note in notes:
        ax.plot([], [], " ", label=S.wrap(note))
