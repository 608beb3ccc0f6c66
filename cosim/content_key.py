"""The one content key of a cached result (a run's results, a coupling margin, a sweep point):
a sha256 over what the result depends on, so that a cache serves it only while none of that
has changed.

Every key covers the kind of result (with its format version), the code that decides
results (cosim.codehash) and the parts the caller names. A part is bytes, or anything JSON
can say (floats by their exact bits, mappings with sorted keys); each is length-prefixed, so
two different lists of parts never give one byte stream. What a scenario's results depend
on (its bytes, the table files it reads, each FMU's GUID and bytes) is `scenario_parts`,
shared by the run and margin keys.
"""
from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path


def _plain(o):
    """A JSON-able copy: floats as their exact hex, bytes by their sha256, mapping keys as
    strings."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, float):
        return o.hex()
    if isinstance(o, (bytes, bytearray, memoryview)):
        return {"sha256": hashlib.sha256(o).hexdigest()}
    return o


def _encode(part) -> bytes:
    if isinstance(part, (bytes, bytearray, memoryview)):
        return b"b" + bytes(part)
    return b"j" + json.dumps(_plain(part), sort_keys=True).encode()


def content_key(kind: str, *parts) -> str:
    """sha256 (hex) over `kind`, the code hash and `parts`."""
    from .codehash import code_hash
    h = hashlib.sha256(b"cosim content key 1\0")
    for p in (kind, code_hash(), *parts):
        data = _encode(p)
        h.update(b"%d:" % len(data))
        h.update(data)
    return h.hexdigest()


def file_sha(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def fmu_guid(path: Path) -> str:
    """The guid attribute of an FMU's modelDescription.xml ('' if unreadable)."""
    import xml.etree.ElementTree as ET
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        return root.get("guid", "")
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return ""


def scenario_parts(scenario_file) -> list:
    """What a scenario's results depend on besides the code: its bytes, the rows of every
    table it reads (as loaded, wherever the file is), and per component its FMU's file name,
    GUID and bytes (or that it is missing). Raises ScenarioError for a bad file."""
    import numpy as np

    from .scenario import load
    from .scenario.signals import Table
    scenario_file = Path(scenario_file)
    sc = load(scenario_file)
    text = scenario_file.read_bytes()
    tables = [[name, bool(s.hold), np.ascontiguousarray(s.t, dtype=float).tobytes(),
               np.ascontiguousarray(s.v, dtype=float).tobytes()]
              for name, s in sorted(sc.signals.items()) if isinstance(s, Table)]
    fmus = []
    for name in sorted(sc.components):
        fmu = Path(sc.components[name].fmu)
        fmus.append([name, fmu.name, *((fmu_guid(fmu), file_sha(fmu)) if fmu.is_file()
                                       else ("missing",))])
    return [text, tables, fmus]


def run_key(scenario_file) -> str:
    """The key of a run's results (results/<name>/<name>.key)."""
    return content_key("run results 3", *scenario_parts(scenario_file))


def margin_key(scenario_file, fmt: str) -> str:
    """The key of a stored coupling margin computed in format `fmt`."""
    return content_key(f"coupling margin {fmt}", *scenario_parts(scenario_file))
