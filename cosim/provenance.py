"""A controller FMU's design provenance: what its design saw, its gains, the design's hash.

The exporter writes it into the FMU as `resources/provenance.json` (sorted keys, fixed
layout: the same design gives the same bytes) and names that file in modelDescription.xml,
with the file's sha256, in a tool entry of its own (FMI 2.0 `VendorAnnotations/Tool`, FMI 3.0
`Annotations/Annotation`, both named TOOL). The in-sample check (cosim/scenario/in_sample.py)
reads it back from the FMU a scenario uses, wherever that FMU or the scenario file lies.

Standard library only: loading a scenario reads provenance without casadi or fmpy.
"""
from __future__ import annotations

import hashlib
import html
import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

FORMAT = "cosim.provenance/1"
TOOL = "cosim.provenance"
RESOURCE = "resources/provenance.json"
GENERATION_TOOL = "cosim.fmi"        # what our exporter writes as generationTool
_MAX_MEMBER = 64 << 20               # a modelDescription or provenance larger is not read


def record(controller: str, design_bytes: bytes, saw) -> dict:
    """The provenance of a controller built from a design file whose bytes are
    `design_bytes`, with its `saw:` runs (cosim.control.designs.seen_run)."""
    return {"format": FORMAT, "controller": controller,
            "design": {"file": f"{controller}.yaml",
                       "sha256": hashlib.sha256(design_bytes).hexdigest()},
            "saw": list(saw or [])}


def of_system(system) -> dict | None:
    """What the FMU of `system` carries: its provenance (None for a plant) with `gains`, the
    law's parameters as the FMU starts them (name -> SI value), taken when the FMU is made so
    that they are the FMU's own even if a parameter was changed after the design."""
    prov = getattr(system, "provenance", None)
    if not prov:
        return None
    return dict(prov, gains={q.name: float(q.value) for q in system.parameters})


def to_json(prov: dict) -> str:
    """Deterministic text: sorted keys, one layout, floats that round-trip."""
    return json.dumps(prov, sort_keys=True, indent=1, ensure_ascii=True, allow_nan=False) + "\n"


def annotation(prov: dict) -> str:
    """The one child element of the tool entry: which design, and the JSON's sha256 (so a
    resources file that does not belong to this modelDescription is not believed)."""
    text = to_json(prov)
    attrs = {"controller": prov["controller"], "designSha256": prov["design"]["sha256"],
             "file": RESOURCE, "sha256": hashlib.sha256(text.encode()).hexdigest(),
             "sawRuns": len(prov["saw"])}
    return "<Design" + "".join(f' {k}="{html.escape(str(v), quote=True)}"'
                               for k, v in attrs.items()) + "/>"


class Unreadable(Exception):
    """An FMU whose design provenance cannot be read (the message says why, for one line)."""


def read(fmu) -> dict | None:
    """The provenance of the FMU file `fmu`, or None for an FMU of ours that has no design
    (a plant: nothing a design saw). Raises Unreadable for any other FMU without readable
    provenance (a foreign FMU, one of ours built before FMUs carried it, a damaged one)."""
    try:
        with zipfile.ZipFile(Path(fmu)) as z:
            root = ET.fromstring(_member(z, "modelDescription.xml"))
            entry = _tool_entry(root)
            if entry is None:
                if root.get("generationTool") != GENERATION_TOOL:
                    raise Unreadable("a foreign FMU (no design provenance in its "
                                     "modelDescription)")
                if _is_sampled_law(root):
                    raise Unreadable("a controller FMU without its design's provenance "
                                     "(built from no design file, or before FMUs carried it)")
                return None
            name = entry.get("file", "")
            text = _member(z, name)
    except Unreadable:
        raise
    except KeyError as e:
        raise Unreadable(f"no member {e.args[0] if e.args else '?'}") from None
    except (OSError, ValueError, EOFError, RuntimeError, zipfile.BadZipFile, ET.ParseError) as e:
        raise Unreadable(f"not a readable FMU ({type(e).__name__})") from None
    if hashlib.sha256(text).hexdigest() != entry.get("sha256"):
        raise Unreadable(f"{name} does not match the sha256 its modelDescription gives")
    try:
        prov = json.loads(text)
    except ValueError:
        raise Unreadable(f"{name} is not valid JSON") from None
    if not isinstance(prov, dict) or prov.get("format") != FORMAT or \
            not isinstance(prov.get("saw"), list) or not isinstance(prov.get("controller"), str):
        raise Unreadable(f"{name} is not {FORMAT} provenance")
    return prov


def model_name(fmu) -> str | None:
    """modelName of an FMU, or None when unreadable."""
    try:
        with zipfile.ZipFile(Path(fmu)) as z:
            return ET.fromstring(_member(z, "modelDescription.xml")).get("modelName")
    except (KeyError, OSError, ValueError, EOFError, RuntimeError, zipfile.BadZipFile,
            ET.ParseError):
        return None


def _member(z: zipfile.ZipFile, name: str) -> bytes:
    info = z.getinfo(name)
    if info.file_size > _MAX_MEMBER:
        raise ValueError(f"{name} is larger than {_MAX_MEMBER} bytes")
    return z.read(info)


def _tool_entry(root):
    """The <Design> element of our tool entry (FMI 2.0 or 3.0), or None."""
    for path in ("VendorAnnotations/Tool", "Annotations/Annotation"):
        for tool in root.findall(path):
            if TOOL in (tool.get("name"), tool.get("type")):
                design = tool.find("Design")
                if design is not None:
                    return design
    return None


def _is_sampled_law(root) -> bool:
    """Our exporter marks a controller's sampled Co-Simulation law in its own tool entry."""
    return any(t.find("SampledCoSimulation") is not None
               for path in ("VendorAnnotations/Tool", "Annotations/Annotation")
               for t in root.findall(path)
               if GENERATION_TOOL in (t.get("name"), t.get("type")))
