"""What every figure of the tool shares: fixed fonts, wrapped text, unit conversion for display,
where a failed run ends, and a PNG writer whose bytes depend only on the data.

Deterministic output: matplotlib's own DejaVu Sans (shipped with matplotlib, so no system font
is picked up), no 'Software' PNG metadata (it names the matplotlib version), a fixed SVG hash
salt, and atomic writes (temp file + rename).
"""
from __future__ import annotations

import math
import re
import textwrap
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import atomic  # noqa: E402
from ..scenario import units  # noqa: E402

DISPLAY = {"rad": "deg", "rad/s": "deg/s"}   # angles are shown in degrees, as in the papers
DPI = 110
LEGEND_WIDTH = 30                            # characters per legend line before it wraps
FAIL_COLOUR = "#c00000"

RC = {
    "font.family": "DejaVu Sans", "font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5,
    "legend.fontsize": 7.5, "xtick.labelsize": 7.5, "ytick.labelsize": 7.5,
    "svg.hashsalt": "cosim", "svg.fonttype": "path", "pdf.fonttype": 42,
    "path.simplify": False, "axes.formatter.useoffset": False,
    "axes.prop_cycle": matplotlib.cycler(color=["#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                                "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f"]),
}


@contextmanager
def style():
    """Fixed fonts and sizes for the figures drawn inside (independent of a user's matplotlibrc)."""
    with matplotlib.rc_context(RC):
        yield


def wrap(text: str, width: int = LEGEND_WIDTH) -> str:
    """Wrap a label onto several lines; never cut it."""
    return "\n".join(textwrap.wrap(str(text), width, break_on_hyphens=False)) or str(text)


def display(unit: str | None, wanted: str | None = None) -> tuple[float, str]:
    """(factor, unit) that turns values recorded in `unit` into the displayed unit."""
    unit = unit or ""
    shown = wanted or DISPLAY.get(unit, unit)
    if not unit or shown == unit:
        return 1.0, shown or unit
    try:
        return units.factor(unit, shown), shown
    except units.UnitError:
        return 1.0, unit


def axis_label(quantity: str | None, unit: str | None) -> str:
    """'wheel speed [deg/s]' (a dimensionless signal reads [-])."""
    u = unit if unit and unit != "1" else "-"
    return f"{quantity} [{u}]" if quantity else f"[{u}]"


def failure_time(doc: dict, time: np.ndarray, signals: dict | None = None) -> tuple[float | None, str]:
    """When a run failed, and how: the divergence time, the solver's stop, or the first instant
    an angle of a `balanced` expectation that does not hold leaves its limit (the fall).

    doc: the run's JSON (or a dict with the same keys: diverged_at, failure, expectations)."""
    if doc.get("diverged_at") is not None:
        return float(doc["diverged_at"]), "diverged"
    signals = signals or {}
    if doc.get("failure"):
        m = re.search(r"at t = ([-+0-9.eE]+)", str(doc["failure"]))
        if m:
            return float(m.group(1)), "solver stopped"
        bad = [int(np.nonzero(~np.isfinite(y))[0][0]) for y in signals.values()
               if len(y) and not np.isfinite(y).all()]
        return (float(time[min(bad)]) if bad else float(time[-1])), "run failed"
    first = None
    for v in doc.get("expectations") or []:
        # a fall, expected (`is: false`) or not, ends the readable part of the run
        if v.get("metric") != "balanced" or v.get("value") is not False:
            continue
        limit = math.radians(45.0)
        for lab in v.get("signals") or []:
            y = signals.get(lab)
            if y is None:
                continue
            out = np.nonzero(~(np.abs(y) <= limit))[0]
            if len(out):
                t = float(time[out[0]])
                first = t if first is None else min(first, t)
    return (first, "fell") if first is not None else (None, "")


def cut(time: np.ndarray, y: np.ndarray, t_fail: float | None):
    """The part of a signal up to its failure (the first sample past it included), finite only."""
    keep = np.isfinite(y)
    if t_fail is not None:
        idx = np.searchsorted(time, t_fail, side="right")
        keep[idx + 1:] = False
    return time[keep], y[keep]


def scale_part(time, y, t_fail):
    """The samples a panel's scale is taken from: a failed run without its last 2 % before the
    failure, so that the blow-up leaves the axes instead of flattening every other curve."""
    if t_fail is None:
        return y
    t0 = float(time[0])
    keep = (time <= t_fail - 0.02 * (t_fail - t0)) & np.isfinite(y)
    return y[keep] if keep.any() else y[np.isfinite(y)][:1]


def readable_limits(ax, ys):
    """Own scale per panel; a flat signal still gets a visible span (not +-1e-16)."""
    vals = np.concatenate([np.asarray(y, float) for y in ys if len(y)]) if ys else np.array([])
    if not len(vals):
        return
    lo, hi = float(vals.min()), float(vals.max())
    span = hi - lo
    floor = max(abs(lo), abs(hi)) * 1e-3 + 1e-9
    if max(abs(lo), abs(hi)) < 1e-12:
        ax.set_ylim(-1.0, 1.0)          # identically zero: a unit span, not +-1e-9
    elif span < floor:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - floor, mid + floor)
    else:
        ax.set_ylim(lo - 0.06 * span, hi + 0.06 * span)


def panel_height(entries, base: float = 1.9) -> float:
    """Inches for a panel whose legend has these entries (text lines of each): the legend
    must fit beside the panel (line height of 7.5 pt text plus the spacing between entries)."""
    return max(base, 0.13 * sum(entries) + 0.075 * len(entries) + 0.45)


def time_span(time, t_fail):
    """The x range: the whole run, or up to a little after its failure (so the fall is readable)."""
    t0, t1 = float(time[0]), float(time[-1])
    if t_fail is None:
        return t0, t1
    return t0, min(t1, max(t0 + 1.0, t0 + 1.4 * (t_fail - t0)))


def mark_failure(ax, t_fail, how, colour=FAIL_COLOUR, who=""):
    ax.axvline(t_fail, color=colour, lw=1.0, ls="-.",
               label=wrap(f"{who + ' ' if who else ''}{how} at {t_fail:.3g} s"))


def legend(ax, **kw):
    """The full legend beside the panel (right), so it neither hides the curves nor gets cut."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
                  frameon=False, handlelength=2.2, **kw)


def save_png(fig, path: Path):
    """Write `fig` to `path` atomically, with no date or version in the file."""
    try:
        with atomic.replacing(path) as tmp:
            fig.savefig(tmp, dpi=DPI, format="png", metadata={"Software": None},
                        bbox_inches="tight", pad_inches=0.08)
    finally:
        plt.close(fig)
