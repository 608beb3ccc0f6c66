"""fmucontainer's own description of an exported SSP: `export-ssp NAME --fmucontainer`.

fmucontainer (fmu-manipulation-toolbox) builds one FMU out of several. Given an .ssp it
reads the SSD's Components and Connections only: the ParameterBindings, which carry the
scenario's parameters and initial states (`<state>_start`), are skipped, so a container
built from the archive starts from rest. Its JSON description has a `start` list that it
does apply, so this module writes that description from the archive we exported:

    results/<name>/fmucontainer/<name>.json   the FMUs, links, start values, outputs
    results/<name>/fmucontainer/*.fmu         the archive's FMUs

and `fmucontainer -container <name>.json -fmu-directory results/<name>/fmucontainer`
then builds `<name>_container.fmu`, whose outputs are the scenario's recorded variables,
named like our CSV columns (plant.theta). Everything is read back from the archive itself
(fmpy's SSD reader), so what the container gets is what the SSP says.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

from .. import atomic


def container_description(ssp: Path, plan, step: float) -> tuple[dict, dict[str, bytes]]:
    """The JSON description of the archive `ssp` (written by export_ssp from `plan`) and
    the FMU files it names ({file name: bytes})."""
    from fmpy.ssp.ssd import read_ssd
    system = read_ssd(str(ssp)).system
    fmus: dict[str, bytes] = {}
    files: dict[str, str] = {}
    with zipfile.ZipFile(ssp) as z:
        for comp in system.elements:
            name = Path(comp.source).name
            files[comp.name] = name
            fmus[name] = z.read(comp.source)
    links = [[files[c.startElement], c.startConnector, files[c.endElement], c.endConnector]
             for c in system.connections]
    starts = [[files[comp.name], p.name, _text(p.value)]
              for comp in system.elements for pb in comp.parameterBindings
              for ps in pb.parameterValues for p in ps.parameters]
    outputs = [[files[r.comp], r.var.name, r.label] for r in plan.record
               if r.var is not None and r.comp in files]
    name = plan.scenario.name
    return ({"name": f"{name}_container.fmu", "step_size": step, "fmu": sorted(fmus),
             "link": links, "output": outputs, "start": starts}, fmus)


def _text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def write_container_description(ssp: Path, plan, step: float | None = None) -> Path:
    """Write results/<name>/fmucontainer/ beside the archive (each file atomically), at
    the archive's step (default: the scenario's); return the JSON's path."""
    desc, fmus = container_description(ssp, plan, plan.scenario.step if step is None else step)
    out = Path(ssp).parent / "fmucontainer"
    out.mkdir(exist_ok=True)
    for fname, data in fmus.items():
        atomic.write_bytes(out / fname, data)
    path = out / f"{plan.scenario.name}.json"
    atomic.write_text(path, json.dumps(desc, indent=1) + "\n")
    return path
