"""The papers' figures, declared in scenarios/figures/<paper>.yaml and checked with file:line
messages (the scenario format's checker, so mistakes read the same):

    paper: "seed 002"                  # the prefix of the scenarios' `paper:` field
    title: "Coaxial two-wheel robot with a 2-DOF arm"
    figures:
      - name: fig11_lq_vs_lqi          # report/figures/<name>.png
        title: "Fig. 11: LQ and LQI, 120 deg/s wheel-speed pulse"
        runs: {LQ: lq_120deg, LQI: lqi_120deg}        # legend label: scenario (overlaid)
        panels:                                        # top to bottom
          - {title: "body 3 (arm tip)", signal: plant.theta_tip, unit: deg}
          - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s}
          - {title: "error", signal: "plant.x[1]", setpoint: "setpoint[1]", error: true}

A figure may instead be `image: <png>` (a path from the project root, e.g. the control surface
`make design` draws): it is copied into the report as it is.

Or an identification's fit (`cosim identify`, results/identify/<fit>/), one experiment and
signal, measured against fitted, with the identified values beside the paper's:

      - name: fig04_body1_friction
        title: "Fig. 4: body 1, simulation and experiment"
        identification: {fit: seed002_friction, experiment: coaxial_friction_body1,
                         signal: plant.theta1, unit: deg}
        paper_values: {plant.Cp1: 0.045}           # shown beside the identified value

A panel draws `signal` of every run (unit: the displayed unit, default degrees for angles),
with `setpoint` dashed; `error: true` draws setpoint - signal instead. `quantity` names the
axis (default: the title).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..scenario import Checker, ScenarioError, did_you_mean, kind_of, load_yaml, mappings

_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_SIGNAL = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w.]*)?(\[\d+\])?$")


@dataclass
class PanelSpec:
    title: str
    signal: str
    setpoint: str | None
    unit: str | None
    error: bool
    quantity: str
    line: int


@dataclass
class FigureSpec:
    name: str
    title: str
    runs: dict[str, str]            # legend label -> scenario name, in drawing order
    panels: list[PanelSpec]
    file: str
    line: int
    caption: str = ""
    image: Path | None = None       # a picture made elsewhere (make design), shown as it is
    identification: "IdentFigure | None" = None


@dataclass
class IdentFigure:
    """One experiment of an identification (results/identify/<fit>/), as a paper's figure."""
    fit: str
    experiment: str
    signal: str
    unit: str | None
    paper_values: dict[str, float]


@dataclass
class PaperFigures:
    paper: str
    title: str
    figures: list[FigureSpec] = field(default_factory=list)
    file: str = ""


def _signal(c, v, line, what):
    if not isinstance(v, str) or not _SIGNAL.match(v.strip()):
        c.fail(line, f"{what} must be a recorded signal like plant.phi_dot or \"plant.x[2]\", "
                     f"got {kind_of(v)} {v!r}")
    return v.strip()


def parse(text: str, file: str, scenarios_dir: Path | None = None) -> PaperFigures:
    c = Checker(file)
    doc = c.mapping(load_yaml(text, file), 1, "a figure file")
    c.keys(doc, ("paper", "title", "figures"), "a figure file", required=("paper", "figures"))
    paper = c.string(doc["paper"], doc.line_of("paper"), "paper")
    out = PaperFigures(paper, str(doc.get("title", "")), file=file)
    known = sorted(p.stem for p in scenarios_dir.glob("*.yaml")) if scenarios_dir else None
    names = {}
    for ln, item in mappings(c, doc["figures"], doc.line_of("figures"), "figures",
                              "{name, title, runs, panels}", "a figure"):
        c.keys(item, ("name", "title", "caption", "runs", "panels", "image", "identification",
                      "paper_values"), "a figure", required=("name",))
        kinds = [k for k in ("image", "runs", "identification") if k in item]
        if len(kinds) != 1 or ("panels" in item) != ("runs" in item):
            c.fail(ln, "a figure has either runs: and panels: (drawn from the results), "
                       "image: <png> (a picture made elsewhere, e.g. by make design) or "
                       "identification: {fit, experiment, signal} (a cosim identify fit)")
        if "paper_values" in item and "identification" not in item:
            c.fail(item.line_of("paper_values"), "paper_values: belongs to an identification: "
                                                 "figure")
        name = c.string(item["name"], item.line_of("name"), "figure name")
        if not _NAME.match(name):
            c.fail(item.line_of("name"), f"figure name {name!r} must be a file-name-safe word")
        if name in names:
            c.fail(item.line_of("name"), f"figure {name!r} is declared twice (first on line "
                                         f"{names[name]})")
        names[name] = item.line_of("name")
        if "image" in item:
            img = Path(c.string(item["image"], item.line_of("image"), "image"))
            root = scenarios_dir.parent if scenarios_dir is not None else Path(".")
            if img.suffix != ".png" or not (root / img).is_file():
                c.fail(item.line_of("image"), f"image {str(img)!r}: no such PNG under "
                                              f"{root.resolve()}/")
            out.figures.append(FigureSpec(name, str(item.get("title", name)), {}, [], file, ln,
                                          str(item.get("caption", "")), root / img))
            continue
        if "identification" in item:
            out.figures.append(FigureSpec(name, str(item.get("title", name)), {}, [], file, ln,
                                          str(item.get("caption", "")),
                                          identification=_identification(c, item)))
            continue
        runs_doc = c.mapping(item["runs"], item.line_of("runs"), "runs (label: scenario)")
        if not runs_doc:
            c.fail(item.line_of("runs"), "runs is empty; give label: scenario pairs")
        runs = {}
        for label, scen in runs_doc.items():
            sl = runs_doc.line_of(label)
            scen = c.string(scen, sl, f"scenario of run {label!r}")
            if known is not None and scen not in known:
                c.fail(sl, f"no scenario {scen!r} in {scenarios_dir}/" + did_you_mean(scen, known))
            runs[str(label)] = scen
        panels = []
        for pl, p in mappings(c, item["panels"], item.line_of("panels"), "panels",
                               "{title, signal, setpoint, unit, error}", "a panel"):
            c.keys(p, ("title", "signal", "setpoint", "unit", "error", "quantity"), "a panel",
                   required=("signal",))
            err = p.get("error", False)
            if not isinstance(err, bool):
                c.fail(p.line_of("error"), f"error takes true or false, got {err!r}")
            sp = p.get("setpoint")
            if err and sp is None:
                c.fail(p.line_of("error"), "error: true needs a setpoint: to subtract from")
            title = str(p.get("title", ""))
            panels.append(PanelSpec(
                title, _signal(c, p["signal"], p.line_of("signal"), "signal"),
                _signal(c, sp, p.line_of("setpoint"), "setpoint") if sp is not None else None,
                c.unit(p.get("unit"), p.line_of("unit")), err,
                str(p.get("quantity", title)), pl))
        if not panels:
            c.fail(item.line_of("panels"), "a figure needs at least one panel")
        out.figures.append(FigureSpec(name, str(item.get("title", name)), runs, panels, file, ln,
                                      str(item.get("caption", ""))))
    return out


def _identification(c, item) -> IdentFigure:
    il = item.line_of("identification")
    d = c.mapping(item["identification"], il, "identification {fit, experiment, signal, unit}")
    c.keys(d, ("fit", "experiment", "signal", "unit"), "identification",
           required=("fit", "experiment", "signal"))
    words = {}
    for k in ("fit", "experiment"):
        words[k] = c.string(d[k], d.line_of(k), f"identification {k}")
        if not _NAME.match(words[k]):
            c.fail(d.line_of(k), f"identification {k} {words[k]!r} must be a file-name-safe "
                                 "word (the fit's --name, an experiment's scenario name)")
    values = {}
    if "paper_values" in item:
        pl = item.line_of("paper_values")
        pv = c.mapping(item["paper_values"], pl, "paper_values (parameter: value)")
        for k, v in pv.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                c.fail(pv.line_of(k), f"paper value of {k!r} must be a number, got "
                                      f"{kind_of(v)} {v!r}")
            values[str(k)] = float(v)
    return IdentFigure(words["fit"], words["experiment"],
                       _signal(c, d["signal"], d.line_of("signal"), "signal"),
                       c.unit(d.get("unit"), d.line_of("unit")), values)


def load(path, scenarios_dir: Path | None = None) -> PaperFigures:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(str(path), 0, "no such figure file")
    sd = scenarios_dir if scenarios_dir is not None else path.parent.parent
    return parse(path.read_text(), str(path), sd)


def load_all(figures_dir: Path | None = None) -> list[PaperFigures]:
    """Every scenarios/figures/*.yaml, sorted by file name; a bad one raises ScenarioError."""
    if figures_dir is None:
        from ..workspace import current
        figures_dir = current().figures
    return [load(p) for p in sorted(Path(figures_dir).glob("*.yaml"))]
