"""Parameter identification: fit named parameters of scenarios to measured responses.

Weighted least squares over every experiment's measured samples,

    min_p  sum_e sum_s sum_i ((y_e,s(t_i; p) - m_e,s,i) / sigma_e,s)^2,   lo <= p <= hi,

by scipy's trust-region reflective least_squares with the exact Jacobian dy/dp from the
master's sensitivities (one sensitivity run per experiment and iterate; the simulated
signal and its sensitivities are linearly interpolated from the record grid to the data's
times, exact where they coincide). Parameters shared by several experiments (a name
present in several scenarios) are one unknown. After the fit:

    cov = s^2 (J^T J)^-1,  s^2 = SSR / (m - n)     (the residuals' own scale)
    95 % interval = p +- t_{0.975, m - n} sqrt(diag(cov))

Data: a CSV per experiment with a `time` column (s) and one column per recorded label, in
that label's unit (read_csv).
"""
from __future__ import annotations

import csv
import math
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class IdentifyError(ValueError):
    pass


@dataclass
class Experiment:
    scenario: object                 # a scenario path (or a loaded Plan)
    data: dict                       # label -> (t, y) measured
    sigma: dict = field(default_factory=dict)    # label -> noise std (default 1)
    name: str = ""


@dataclass
class IdentResult:
    names: list
    x: np.ndarray
    x0: np.ndarray
    cov: np.ndarray
    ci95: np.ndarray                 # (n, 2)
    stderr: np.ndarray
    ssr: float
    dof: int
    runs: int
    wall_time_s: float
    message: str
    fits: list                       # per experiment: {name, label: (t, measured, fitted)}
    history: list

    def as_dict(self):
        return {"parameters": [{"name": n, "value": float(v), "start": float(s),
                                "stderr": float(e), "ci95": [float(a), float(b)]}
                               for n, v, s, e, (a, b) in zip(self.names, self.x, self.x0,
                                                             self.stderr, self.ci95)],
                "ssr": self.ssr, "dof": self.dof, "runs": self.runs,
                "wall_time_s": self.wall_time_s, "message": self.message,
                "history": self.history}


def read_csv(path) -> dict:
    """{label: (t, y)} from a CSV with a `time` column; IdentifyError names the line."""
    path = Path(path)
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except OSError as e:
        raise IdentifyError(f"{path}: cannot read ({e.strerror})") from None
    rows = [r for r in rows if r and not r[0].startswith("#")]
    if not rows or rows[0][0].strip() != "time":
        raise IdentifyError(f"{path}:1: the first column must be `time` (s)")
    head = [h.strip() for h in rows[0]]
    vals = []
    for i, r in enumerate(rows[1:], start=2):
        try:
            vals.append([float(x) for x in r])
        except ValueError:
            raise IdentifyError(f"{path}:{i}: not a number in {r!r}") from None
        if len(r) != len(head):
            raise IdentifyError(f"{path}:{i}: {len(r)} values for {len(head)} columns")
    a = np.array(vals)
    if len(a) < 2 or np.any(np.diff(a[:, 0]) <= 0):
        raise IdentifyError(f"{path}: times must increase (two samples at least)")
    return {h: (a[:, 0], a[:, j]) for j, h in enumerate(head) if j}


def write_csv(path, t, columns: dict, comment: str = "") -> None:
    """The CSV read_csv reads, written atomically (repr: round-trips)."""
    from ..atomic import write_bytes as write_atomic
    lines = [f"# {c}" for c in comment.splitlines()] if comment else []
    lines.append(",".join(["time"] + list(columns)))
    for i, ti in enumerate(t):
        lines.append(",".join([repr(float(ti))] + [repr(float(c[i])) for c in columns.values()]))
    write_atomic(Path(path), ("\n".join(lines) + "\n").encode())


def fit_curves_path(folder, experiment: str) -> Path:
    return Path(folder) / f"fit_{experiment}.csv"


def write_fit_curves(result: IdentResult, folder, synthetic: bool) -> None:
    """One CSV per experiment: time, then `<label> measured [unit]` and `<label> fitted
    [unit]` for each fitted signal (what the report draws)."""
    for f in result.fits:
        cols, t = {}, None
        for lab, v in f.items():
            if lab == "name":
                continue
            t, ym, yf, unit = v
            u = f" [{unit}]" if unit else ""
            cols[f"{lab} measured{u}"] = ym
            cols[f"{lab} fitted{u}"] = yf
        if t is not None:
            write_csv(fit_curves_path(folder, f["name"]), t, cols,
                      comment=("SYNTHETIC data (not measured) against the fitted model"
                               if synthetic else "measured data against the fitted model"))


def read_fit_curves(folder, experiment: str, label: str):
    """(t, measured, fitted, unit) of `label` in an experiment's fit CSV; IdentifyError
    names the file when it is missing or lacks the label."""
    from ..analysis.results_dir import split_header
    path = fit_curves_path(folder, experiment)
    if not path.is_file():
        raise IdentifyError(f"{path}: missing (make identify writes it)")
    data = read_csv(path)
    got = {}
    for head, (t, y) in data.items():
        name, unit = split_header(head)
        lab, _, kind = name.rpartition(" ")
        if lab == label and kind in ("measured", "fitted"):
            got[kind] = (t, y, unit)
    if set(got) != {"measured", "fitted"}:
        labels = sorted({split_header(h)[0].rpartition(" ")[0] for h in data})
        raise IdentifyError(f"{path}: no measured and fitted columns of {label!r} "
                            f"(it has {', '.join(labels) or 'none'})")
    return got["measured"][0], got["measured"][1], got["fitted"][1], got["measured"][2]


def _interp(t_grid, y, dy, t):
    """y and dy (samples x n) of the record grid at the data's times (linear)."""
    yi = np.interp(t, t_grid, y)
    dyi = np.stack([np.interp(t, t_grid, dy[:, j]) for j in range(dy.shape[1])], axis=1) \
        if dy.shape[1] else np.zeros((len(t), 0))
    return yi, dyi


def identify(experiments, parameters, x0=None, rtol=None, progress=True,
             max_nfev=50) -> IdentResult:
    """Fit `parameters` [(name, lo, hi), ...] (values in the FMU's units) from `x0` (default
    the middle of each box) to the experiments' data. Deterministic."""
    from scipy import stats
    from scipy.optimize import least_squares

    from ..master import Session, load_plan
    from ..master.sensitivity import GradientError, resolve_wrt
    from ..master.stepping import select
    t0 = _time.perf_counter()
    names = [p[0] for p in parameters]
    lo = np.array([float(p[1]) for p in parameters])
    hi = np.array([float(p[2]) for p in parameters])
    x0 = (lo + hi) / 2 if x0 is None else np.asarray(x0, float)
    if np.any(x0 < lo) or np.any(x0 > hi):
        raise IdentifyError("a start value lies outside its bounds")
    setups = []
    used = set()
    for k, e in enumerate(experiments):
        plan = e.scenario if hasattr(e.scenario, "scenario") else load_plan(Path(e.scenario))
        mine = [n for n in names if n.partition(".")[0] in plan.components and
                n.partition(".")[2] in plan.components[n.partition(".")[0]].vars]
        if not mine:
            missing = ", ".join(names)
            raise IdentifyError(f"experiment {e.name or k + 1}: none of {missing} is a "
                                "variable of its scenario (write component.variable)")
        used.update(mine)
        ws = resolve_wrt(plan, mine)
        for lab in e.data:
            if lab not in [r.label for r in plan.record]:
                raise IdentifyError(f"experiment {e.name or plan.scenario.name}: measured "
                                    f"{lab!r} is not recorded by the scenario")
        setups.append((e, plan, Session(plan), select(plan, wrt=ws, rtol=rtol), mine))
    missing = [n for n in names if n not in used]
    if missing:
        for _, _, s, sr, _ in setups:
            s.close()
        raise IdentifyError(f"parameter {missing[0]!r} is a variable of none of the scenarios "
                            "(write component.variable, e.g. plant.Cp1)")
    runs = 0
    history = []
    shown = [""]                 # progress lines printed (an unchanged one is not repeated)
    cache = {}

    def evaluate(x):
        nonlocal runs
        key = x.tobytes()
        if key in cache:
            return cache[key]
        res, jac = [], []
        for e, plan, s, sr, mine in setups:
            ov = s._overrides({n: float(v) for n, v in zip(names, x) if n in mine})
            r = sr.run(ov)
            runs += 1
            if r.stats.get("failure") or r.stats.get("diverged_at") is not None:
                raise IdentifyError(f"experiment {e.name or plan.scenario.name}: the run did "
                                    f"not finish at {dict(zip(names, x))}")
            cols = [mine.index(n) if n in mine else None for n in names]
            for lab, (tm, ym) in e.data.items():
                sig = float(e.sigma.get(lab, 1.0))
                yi, dyi = _interp(r.time, r.signals[lab], r.sens[lab], tm)
                res.append((yi - ym) / sig)
                J = np.zeros((len(tm), len(names)))
                for j, c in enumerate(cols):
                    if c is not None:
                        J[:, j] = dyi[:, c] / sig
                jac.append(J)
        out = (np.concatenate(res), np.vstack(jac))
        cache.clear()
        cache[key] = out
        history.append({"x": x.tolist(), "ssr": float(out[0] @ out[0])})
        line = (f"  identify: SSR {out[0] @ out[0]:.6g} at "
                + ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, x)))
        if progress and line != shown[-1]:      # the last steps refine beyond 6 digits
            print(line, file=sys.stderr, flush=True)
            shown.append(line)
        return out

    try:
        fit = least_squares(lambda x: evaluate(x)[0], x0, jac=lambda x: evaluate(x)[1],
                            bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_nfev,
                            xtol=1e-12, ftol=1e-12, gtol=1e-12)
        r, J = evaluate(fit.x)
        fits = []
        for e, plan, s, sr, mine in setups:
            res = s.run({n: float(v) for n, v in zip(names, fit.x) if n in mine})
            f = {"name": e.name or plan.scenario.name}
            for lab, (tm, ym) in e.data.items():
                f[lab] = (tm, ym, np.interp(tm, res.time, res.signals[lab]),
                          res.units.get(lab, ""))
            fits.append(f)
    except GradientError as err:
        raise IdentifyError(str(err)) from None
    finally:
        for _, _, s, sr, _ in setups:
            s.close()
            sr.close()
    m, n = J.shape
    ssr = float(r @ r)
    dof = max(m - n, 1)
    s2 = ssr / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((n, n), math.inf)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    q = stats.t.ppf(0.975, dof)
    ci = np.stack([fit.x - q * se, fit.x + q * se], axis=1)
    return IdentResult(names, fit.x, x0, cov, ci, se, ssr, dof, runs,
                       _time.perf_counter() - t0, str(fit.message), fits, history)


def figure(result: IdentResult, path, title="", layout=None, synthetic=True):
    """Measured against fitted responses, one axes per experiment and signal (in a
    `layout` (rows, cols) if given), written atomically as PNG."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import write_bytes as write_atomic
    panels = [(f["name"], lab, v) for f in result.fits for lab, v in f.items() if lab != "name"]
    rows, cols = layout or (len(panels), 1)
    fig, axs = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.0 * rows), squeeze=False)
    for ax, (name, lab, (t, ym, yf, unit)) in zip(axs.ravel(), panels):
        ax.plot(t, ym, ".", ms=2.5, color="0.55",
                label="measured (synthetic)" if synthetic else "measured")
        ax.plot(t, yf, "-", lw=1.4, color="C0", label="fitted model")
        ax.set_title(f"{name}: {lab}", fontsize=9)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axs.ravel()[len(panels):]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(Path(path), buf.getvalue())


def synthesize(scenario, labels, sigma: dict, seed: int = 0, overrides=None) -> dict:
    """Synthetic measurements: one run of `scenario` (with `overrides`, the true values),
    its `labels` on the record grid plus seeded Gaussian noise of std sigma[label] (in the
    label's unit). {label: (t, y)}; deterministic for a seed."""
    from ..master import Session, load_plan
    plan = scenario if hasattr(scenario, "scenario") else load_plan(Path(scenario))
    with Session(plan) as s:
        r = s.run(overrides)
    if r.diverged_at is not None or r.failure:
        raise IdentifyError(f"{plan.scenario.name}: the run for the synthetic data failed")
    rng = np.random.default_rng(seed)
    out = {}
    for lab in labels:
        if lab not in r.signals:
            raise IdentifyError(f"{plan.scenario.name}: {lab!r} is not recorded")
        y = np.asarray(r.signals[lab], float)
        out[lab] = (r.time.copy(), y + rng.normal(0.0, float(sigma.get(lab, 0.0)), y.shape))
    return out
