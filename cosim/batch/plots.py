"""Pictures of a sweep: a heat map per scenario for 2-D grids, line plots for 1-D ones.

Colour (or the line) is `plot.color` (default: the first numeric expectation value);
`plot.mark` names a true/false column (e.g. a `balanced` verdict): cells where it is false,
and points that diverged or failed, are drawn grey with a cross. PNGs carry no software
version or date, so the same table gives the same bytes.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .spec import Sweep

_META = {"Software": None}


def _numeric(rows, col):
    return any(isinstance(r.get(col), float) and not isinstance(r.get(col), bool) for r in rows)


def _default_color(rows, inputs):
    skip = set(inputs) | {"point", "diverged_at"}
    for r in rows:
        for k, v in r.items():
            if k in skip or k.startswith("_") or k.endswith(" holds"):
                continue
            if isinstance(v, float) and "(" in k:       # an expectation's value
                return k
    return None


_TIME_METRICS = ("settling_time", "rise_time", "reach_time")


def _unit_of(sweep, col):
    """The unit of a named extra expectation's value column (time metrics are in s)."""
    for e in sweep.expect:
        if e.get("name") == col:
            if e.get("metric") in _TIME_METRICS:
                return "s"
            if e.get("metric") == "overshoot":
                return "%"
            return e.get("unit")
    return None


def _label(sweep, col):
    u = _unit_of(sweep, col)
    return _short(col) + (f" [{u}]" if u else "")


def _ok(r, mark):
    if r.get("status") != "ok":
        return False
    return bool(r.get(mark, True)) if mark else True


def draw(sweep: Sweep, rows: list[dict], out_dir: Path) -> list[Path]:
    grid = [a for a, _ in sweep.axes if not a.random]
    if sweep.samples or len(grid) not in (1, 2) or not rows:
        return []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .sweep import input_columns
    inputs = input_columns(sweep)
    color = sweep.plot.get("color") or _default_color(rows, inputs)
    mark = sweep.plot.get("mark")
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    n = len(scen)
    out = out_dir / f"{sweep.name}.png"
    title = sweep.plot.get("title") or sweep.description or sweep.name
    if len(grid) == 2:
        xa, ya = grid[1], grid[0]          # first axis slowest: rows of the map
        fig, axs = plt.subplots(1, n, figsize=(4.2 * n + 0.8, 3.8), squeeze=False,
                                sharey=True, layout="constrained")
        vals = [r.get(color, math.nan) for r in rows if _ok(r, mark)] if color else []
        vals = [v for v in vals if isinstance(v, float) and math.isfinite(v)]
        vmin, vmax = (min(vals), max(vals)) if vals else (0.0, 1.0)
        mesh = None
        for k, s in enumerate(scen):
            axp = axs[0][k]
            Z = np.full((len(ya.values), len(xa.values)), np.nan)
            bad = np.zeros_like(Z, dtype=bool)
            for r in rows:
                if r["scenario"] != s:
                    continue
                i, j = divmod(r["point"], len(xa.values))
                v = r.get(color, math.nan) if color else math.nan
                if _ok(r, mark):
                    Z[i, j] = v if isinstance(v, float) else math.nan
                else:
                    bad[i, j] = True
            mesh = axp.pcolormesh(_edges(xa.values), _edges(ya.values), Z, vmin=vmin,
                                  vmax=vmax, cmap="viridis", shading="flat")
            bi, bj = np.nonzero(bad)
            if len(bi):
                axp.pcolormesh(_edges(xa.values), _edges(ya.values),
                               np.where(bad, 1.0, np.nan), cmap="Greys", vmin=0, vmax=2.5,
                               shading="flat")
                axp.plot(np.asarray(xa.values)[bj], np.asarray(ya.values)[bi], "x",
                         color="0.25", ms=4)
            axp.set_title(s, fontsize=9)
            axp.set_xlabel(inputs[1])
            if k == 0:
                axp.set_ylabel(inputs[0])
        if mesh is not None and color:
            cb = fig.colorbar(mesh, ax=axs[0].tolist(), shrink=0.9)
            cb.set_label(_label(sweep, color), fontsize=8)
        fig.suptitle(title + ("  (grey x: " + (f"not {_short(mark)}" if mark else "failed")
                              + " or diverged)"), fontsize=9)
    else:
        a = grid[0]
        cols = sweep.plot.get("lines") or ([color] if color else [])
        cols = [c for c in cols if _numeric(rows, c)] or cols[:1]
        if not cols:
            return []
        fig, axs = plt.subplots(max(1, len(cols)), 1, figsize=(6.4, 2.6 * max(1, len(cols))),
                                squeeze=False, sharex=True, layout="constrained")
        for k, c in enumerate(cols):
            axp = axs[k][0]
            for s in scen:
                rs = [r for r in rows if r["scenario"] == s]
                x = np.array([r[inputs[0]] for r in rs], float)
                y = np.array([r.get(c, math.nan) if isinstance(r.get(c), float) else math.nan
                              for r in rs], float)
                ok = np.array([_ok(r, mark) for r in rs])
                line, = axp.plot(x, np.where(ok, y, np.nan), ".-", label=s)
                if (~ok).any():     # at the bottom edge: a fallen run's numbers are no scale
                    axp.plot(x[~ok], np.full((~ok).sum(), 0.03), "x", color=line.get_color(),
                             transform=axp.get_xaxis_transform(), clip_on=False)
            axp.set_ylabel(_label(sweep, c), fontsize=8)
            axp.grid(True, alpha=0.3)
        axs[-1][0].set_xlabel(inputs[0])
        axs[0][0].legend(fontsize=7)
        fig.suptitle(title + ("  (x: " + (f"not {_short(mark)}" if mark else "failed")
                              + " or diverged)"), fontsize=9)
    fig.savefig(out, dpi=110, metadata=_META)
    plt.close(fig)
    return [out]


def _edges(v):
    v = np.asarray(v, float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _short(c: str) -> str:
    return c if len(c) <= 48 else c[:45] + "..."
