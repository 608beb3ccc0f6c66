"""An identification's fit (`cosim identify`, results/identify/<fit>/) drawn as a paper lays
out its identification figures: one experiment and signal per figure, the measured response
(marked synthetic where it is) against the fitted model, and a caption that puts each
identified value, its 95 % interval and the paper's value side by side."""
from __future__ import annotations

import json
from pathlib import Path

from ..analysis import figstyle as S
from .figspec import FigureSpec


def fit_folder(out_root, fit: str) -> Path:
    return Path(out_root) / "identify" / fit


def _load_fit(folder: Path) -> dict:
    j = folder / "fit.json"
    if not j.is_file():
        raise LookupError(f"no identification {folder.name!r} in {folder.parent}/ "
                          "(make identify writes it)")
    try:
        doc = json.loads(j.read_text())
        params = doc["parameters"]
        assert isinstance(params, list) and all(isinstance(p, dict) for p in params)
        for p in params:
            float(p["value"]), float(p["stderr"]), [float(x) for x in p["ci95"]]
    except (ValueError, KeyError, TypeError, AssertionError, OSError):
        raise LookupError(f"{j}: damaged (not the JSON cosim identify writes)") from None
    return doc


def caption(doc: dict, paper_values: dict) -> str:
    """Each parameter the figure names (all, when it names none): identified value with its
    95 % interval, the paper's value, and whether the interval holds it."""
    parts = []
    for p in doc["parameters"]:
        name = p["name"]
        if paper_values and name not in paper_values:
            continue
        lo, hi = p["ci95"]
        s = f"{name.split('.', 1)[-1]} = {p['value']:.5g} (95 %: [{lo:.5g}, {hi:.5g}])"
        if name in paper_values:
            ref = paper_values[name]
            inside = "inside" if lo <= ref <= hi else "OUTSIDE"
            off = abs(p["value"] - ref) / abs(ref) * 100 if ref else float("nan")
            s += f", the paper: {ref:g} ({inside} the interval, {off:.2g} % off)"
        parts.append(s)
    data = ("SYNTHETIC data (the paper's measured curves are not available: the model run "
            "with the paper's values plus seeded noise)" if doc.get("synthetic_data")
            else "measured data")
    runs = doc.get("runs")
    return (f"Identified from {runs} runs on {data}: " if runs else f"Identified on {data}: ") \
        + "; ".join(parts) + "."


def draw(fig: FigureSpec, out_root, path: Path) -> str:
    """Draw `fig` (an identification figure) into `path`; returns the caption text.
    LookupError says why it cannot be drawn (no fit yet, a damaged file, no such curve)."""
    from ..batch.identify import IdentifyError, read_fit_curves
    spec = fig.identification
    folder = fit_folder(out_root, spec.fit)
    doc = _load_fit(folder)
    if spec.experiment not in (doc.get("scenarios") or []):
        raise LookupError(f"{folder / 'fit.json'}: no experiment {spec.experiment!r} (it has "
                          f"{', '.join(map(str, doc.get('scenarios') or [])) or 'none'})")
    try:
        t, ym, yf, unit = read_fit_curves(folder, spec.experiment, spec.signal)
    except IdentifyError as e:
        raise LookupError(str(e)) from None
    f, shown = S.display(unit, spec.unit)
    synthetic = bool(doc.get("synthetic_data"))
    with S.style():
        import matplotlib.pyplot as plt
        mpl_fig, ax = plt.subplots(1, 1, figsize=(7.4, 2.8))
        ax.plot(t, ym * f, ".", ms=2.2, color="0.55",
                label="experiment (SYNTHETIC)" if synthetic else "experiment")
        ax.plot(t, yf * f, "-", lw=1.3, color="C0", label="simulation, identified values")
        S.readable_limits(ax, [ym * f, yf * f])
        ax.set_ylabel(S.wrap(S.axis_label(spec.signal.split(".", 1)[-1], shown), 24))
        ax.set_xlabel("time [s]")
        ax.set_xlim(float(t[0]), float(t[-1]))
        ax.grid(True, lw=0.4, alpha=0.6)
        S.legend(ax)
        mpl_fig.tight_layout()
        mpl_fig.suptitle(S.wrap(fig.title, 90), x=0.02, y=1.0, ha="left", va="bottom")
        S.save_png(mpl_fig, path)
    return caption(doc, spec.paper_values)
