"""What a sweep is: scenarios, axes, draws, extra expectations, the plot; from a file or flags.

A sweep file (scenarios/sweeps/<name>.yaml):

    sweep:
      name: dip_payload_range              # results/sweeps/<name>/
      description: LQR over the payload mass
      scenarios: [dip_lqr_ic1]             # one table row per scenario and point
      vary:
        plant.m3: 0:1.2:25                 # lo:hi:n | a,b,c | normal(mu,sigma) | uniform(lo,hi)
        plant.theta: {values: "0:10:5", unit: deg}
      samples: 200                         # draws of the random axes (Monte Carlo)
      seed: 1
      expect: [...]                        # extra expectations, as in a scenario, at every point;
                                           # `name:` sets their table column (default: the text)
      plot: {color: <column>, mark: <boolean column>, lines: [<column>, ...]}

Every mistake is a ScenarioError (`file:line: message`), so the command exits 2 with one line.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..scenario.errors import ScenarioError, did_you_mean
from ..scenario.yamlnodes import MDict, load_yaml
from . import axes as ax

KEYS = ("name", "description", "scenarios", "scenario", "vary", "samples", "seed", "expect",
        "plot")
PLOT_KEYS = ("color", "mark", "lines", "title")


def _ws():
    from ..workspace import current
    return current()


@dataclass
class Sweep:
    name: str
    file: str                                   # the sweep file, or "command line"
    scenarios: list[tuple[Path, int]]           # (scenario file, line)
    axes: list[tuple[ax.Axis, int]]             # (axis, line)
    samples: int | None = None
    seed: int = 0
    expect: list = field(default_factory=list)  # extra expectations (YAML mappings)
    plot: dict = field(default_factory=dict)
    description: str = ""


def scenario_path(arg: str) -> Path:
    p = Path(arg)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return _ws().scenarios / f"{arg}.yaml"


def sweep_path(arg: str) -> Path | None:
    """A sweep file named by path or by name (scenarios/sweeps/<name>.yaml), else None."""
    p = Path(arg)
    for cand in (p, _ws().sweeps / f"{arg}.yaml"):
        if cand.is_file() and cand.suffix in (".yaml", ".yml"):
            try:
                head = cand.read_text()
            except OSError:
                continue
            if re.search(r"^sweep\s*:", head, re.M):
                return cand
    return None


def from_file(path: Path) -> Sweep:
    file = str(path)
    doc = load_yaml(path.read_text(), file)
    if not isinstance(doc, dict) or "sweep" not in doc:
        raise ScenarioError(file, getattr(doc, "line", 1), "a sweep file is a mapping with one "
                            "key, sweep: {name, scenarios, vary, ...}")
    for k in doc:
        if k != "sweep":
            raise ScenarioError(file, doc.line_of(k), f"unknown key {k!r}; a sweep file has only sweep:")
    s = doc["sweep"]
    if not isinstance(s, dict):
        raise ScenarioError(file, doc.line_of("sweep"), "sweep: must be a mapping {name, scenarios, vary}")
    L = s.line_of
    for k in s:
        if k not in KEYS:
            raise ScenarioError(file, L(k), f"unknown key {k!r} in the sweep" + did_you_mean(k, KEYS))
    for k in ("name", "vary"):
        if k not in s:
            raise ScenarioError(file, s.line, f"the sweep needs {k!r}")
    if ("scenarios" in s) == ("scenario" in s):
        raise ScenarioError(file, s.line, "the sweep needs exactly one of scenario: or scenarios:")
    name = _name(file, L("name"), s["name"])
    key = "scenarios" if "scenarios" in s else "scenario"
    sc = s[key]
    sc_list = sc if isinstance(sc, list) else [sc]
    if not sc_list or not all(isinstance(x, str) for x in sc_list):
        raise ScenarioError(file, L(key), f"{key} must name scenario files or names, e.g. "
                            "[dip_lqr_ic1]")
    lines = sc.lines if isinstance(sc, list) else [L(key)]
    scenarios = [(_scenario(file, ln, x), ln) for x, ln in zip(sc_list, lines)]
    vary = s["vary"]
    if not isinstance(vary, dict) or not vary:
        raise ScenarioError(file, L("vary"), "vary must map targets to values, e.g. "
                            "{plant.m3: \"0:1.2:25\"}")
    axes = []
    for target, v in vary.items():
        ln = vary.line_of(target)
        unit = None
        if isinstance(v, dict):
            for k in v:
                if k not in ("values", "unit"):
                    raise ScenarioError(file, v.line_of(k), f"unknown key {k!r} in axis {target}; "
                                        "valid: values, unit")
            if "values" not in v:
                raise ScenarioError(file, v.line, f"axis {target} needs values:")
            unit, v = v.get("unit"), v["values"]
        try:
            axes.append((ax.parse_values(str(target), v, unit), ln))
        except ax.AxisError as e:
            raise ScenarioError(file, ln, str(e)) from None
    samples = _int(file, L("samples"), s.get("samples"), "samples", 1) if "samples" in s else None
    seed = _int(file, L("seed"), s.get("seed", 0), "seed", 0)
    expect = s.get("expect", [])
    if not isinstance(expect, list) or not all(isinstance(e, dict) for e in expect):
        raise ScenarioError(file, L("expect"), "expect must be a list of expectations, as in a "
                            "scenario file")
    for e in expect:
        if "name" in e and (not isinstance(e["name"], str) or not e["name"].strip()):
            raise ScenarioError(file, e.line_of("name"), "an expectation's name: is the column "
                                "it gets in the table, a non-empty string")
    plot = s.get("plot", MDict())
    if not isinstance(plot, dict):
        raise ScenarioError(file, L("plot"), "plot must be a mapping {color, mark, lines}")
    for k in plot:
        if k not in PLOT_KEYS:
            raise ScenarioError(file, plot.line_of(k), f"unknown key {k!r} in plot"
                                + did_you_mean(k, PLOT_KEYS))
    _check_names(file, expect, axes)
    _check_plot(file, plot)
    sweep = Sweep(name, file, scenarios, axes, samples, seed, list(expect), plot,
                  str(s.get("description", "") or ""))
    _check_points(sweep, L("vary"))
    return sweep


def from_args(scenario: str, vary: list[str], samples=None, seed=0, name=None) -> Sweep:
    file = "command line"
    if not vary:
        if not scenario_path(scenario).is_file():   # neither a sweep file nor a scenario
            raise ScenarioError(file, 0, f"{ax.clip(scenario, 300)}: no such sweep file "
                                f"(scenarios/sweeps/<name>.yaml) or scenario")
        raise ScenarioError(file, 0, "give at least one --vary target=values, e.g. "
                            "--vary plant.m3=0:1.2:25")
    axes = []
    for v in vary:
        try:
            axes.append((ax.parse_cli(v), 0))
        except ax.AxisError as e:
            raise ScenarioError(file, 0, f"--vary {ax.clip(v)}: {e}") from None
    path = _scenario(file, 0, scenario)
    nm = cli_name(name or f"sweep_{path.stem}")
    if samples is not None and samples < 1:
        raise ScenarioError(file, 0, f"--samples must be >= 1, got {samples}")
    sweep = Sweep(nm, file, [(path, 0)], axes, samples, seed)
    try:
        ax.check([a for a, _ in axes], samples)
    except ax.AxisError as e:
        raise ScenarioError(file, 0, f"--vary: {e}") from None
    return sweep


def _check_points(sweep: Sweep, line: int) -> None:
    try:
        ax.check([a for a, _ in sweep.axes], sweep.samples, len(sweep.scenarios))
    except ax.AxisError as e:
        raise ScenarioError(sweep.file, line, str(e)) from None


def _scenario(file, line, arg) -> Path:
    p = scenario_path(arg)
    if not p.is_file():
        near = [q.stem for q in _ws().scenarios.glob("*.yaml")]
        raise ScenarioError(file, line, f"no scenario {arg!r} ({p} not found)"
                            + did_you_mean(Path(arg).stem, near))
    return p


def cli_name(v: str) -> str:
    """--name checked as a sweep name (the message names the flag)."""
    try:
        return _name("command line", 0, v)
    except ScenarioError as e:
        raise ScenarioError("command line", 0, f"--name: {e.message}") from None


MAX_NAME = 100      # results/sweeps/<name>/.<name>.parquet.<pid>.tmp stays within a file name


def _name(file, line, v) -> str:
    if not isinstance(v, str) or not re.match(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", v):
        raise ScenarioError(file, line, f"sweep name {ax.clip(repr(v), 60)} must be a "
                            "file-name-safe word (letters, digits, _ . -; not starting with "
                            ". or -)")
    if len(v) > MAX_NAME:
        raise ScenarioError(file, line, f"sweep name {ax.clip(v, 20)!r} is too long: at most "
                            f"{MAX_NAME} characters")
    return v


def _check_names(file, expect, axes) -> None:
    """An expectation's name is a table column: it must not be one the table already has."""
    from .table import FIRST, STATUS
    taken = {c: "a column of every sweep table" for c in FIRST + STATUS}
    for a, _ in axes:
        for c in (a.target, a.target + (f" [{a.unit}]" if a.unit else "")):
            taken[c] = "an input column"
    for e in expect:
        if "name" not in e:
            continue
        n = e["name"]
        why = taken.get(n) or taken.get(n[:-len(" holds")] if n.endswith(" holds") else None)
        if n.endswith((" max_abs", " final", " iae", " ise")):
            why = "the form of a metric column (<signal> max_abs|final|iae|ise)"
        if why:
            raise ScenarioError(file, e.line_of("name"), f"expectation name {ax.clip(n)!r} is "
                                f"{why}; choose another name")
        taken[n] = taken[n + " holds"] = "the name of another expectation"


def _check_plot(file, plot) -> None:
    for k in ("color", "mark", "title"):
        if k in plot and not isinstance(plot[k], str):
            raise ScenarioError(file, plot.line_of(k), f"plot {k}: must be "
                                + ("a title text" if k == "title" else "a column name of the "
                                   "table") + f", got {ax.clip(repr(plot[k]))}")
    if "lines" in plot and (not isinstance(plot["lines"], list) or not plot["lines"]
                            or not all(isinstance(c, str) for c in plot["lines"])):
        raise ScenarioError(file, plot.line_of("lines"), "plot lines: must be a list of "
                            "column names, e.g. [settling, peak]")


def _int(file, line, v, what, lo) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ScenarioError(file, line, f"{what} must be a whole number >= {lo}, got {v!r}")
    return v
