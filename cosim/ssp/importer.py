"""SSP archives (SSP 1.0 and 2.0) made by any tool, read as the parts of a scenario.

    system = read_ssp("system.ssp")      # SspSystem: components, connections, experiment

What is read: the top-level System's Components (FMUs; their files are unpacked once into a
cache folder keyed by the archive's bytes), Connections (with a LinearTransformation's factor
and offset), ParameterBindings of Components and of the System (inline ssv:ParameterValues
or an .ssv file in the archive; values with units, a `prefix`), and the DefaultExperiment.
What SSP cannot express (signals, timed events, expectations) stays in a scenario that names
the archive as its `system:`. What this reader does not take is refused in one line naming
the element and its line: nested Systems, SignalDictionaries, non-FMU components, parameter
mappings, a connection to the System's own connectors, a value of an unknown type.

The SSD is parsed with lxml (line numbers for messages); an SSP 1.0 file is first validated
against the standard's schema with fmpy's validator.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from .. import atomic
from ..scenario.errors import ScenarioError


@dataclass
class SspComponent:
    name: str
    fmu: Path
    line: int
    values: dict = field(default_factory=dict)   # variable -> (value, unit or None)
    units: dict = field(default_factory=dict)    # connector -> its declared unit


@dataclass
class SspConnection:
    src: str            # "comp.connector"
    dst: str
    factor: float
    offset: float
    line: int


@dataclass
class SspSystem:
    file: str
    name: str
    version: str
    components: dict
    connections: list
    start_time: float | None
    stop_time: float | None


def _cache_root() -> Path:
    base = os.environ.get("COSIM_CACHE") or os.environ.get("XDG_CACHE_HOME")
    return Path(base) / ("ssp" if os.environ.get("COSIM_CACHE") else "cosim/ssp") if base \
        else Path.home() / ".cache" / "cosim" / "ssp"


def _unpack(path: Path, file: str) -> Path:
    """The archive unpacked once (by content hash): FMUs get stable paths."""
    data = path.read_bytes()
    root = _cache_root() / hashlib.sha256(data).hexdigest()[:16]
    if (root / ".complete").is_file():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=root.parent, prefix=".unpack-"))
    try:
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                target = (tmp / info.filename).resolve()
                if not str(target).startswith(str(tmp.resolve()) + os.sep):
                    raise ScenarioError(file, 0, f"archive entry {info.filename!r} points "
                                        "outside the archive; refused")
            z.extractall(tmp)
        (tmp / ".complete").write_text("")
        atomic.place_folder(tmp, root)      # False: another process unpacked it first
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return root


def _local(el) -> str:
    return etree.QName(el).localname


def _kids(el, name):
    return [c for c in el if isinstance(c.tag, str) and _local(c) == name]


def _kid(el, name):
    k = _kids(el, name)
    return k[0] if k else None


def read_ssp(path) -> SspSystem:
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise ScenarioError(file, 0, "no such SSP file")
    if not zipfile.is_zipfile(path):
        raise ScenarioError(file, 0, "not an SSP archive (an SSP file is a zip holding "
                            "SystemStructure.ssd)")
    with zipfile.ZipFile(path) as z:
        if "SystemStructure.ssd" not in z.namelist():
            raise ScenarioError(file, 0, "the archive has no SystemStructure.ssd at its top")
        raw = z.read("SystemStructure.ssd")
    ssd = f"{file}:SystemStructure.ssd"
    try:
        root = etree.fromstring(raw, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as e:
        raise ScenarioError(ssd, e.lineno or 0, f"malformed XML: {e.msg}") from None
    if _local(root) != "SystemStructureDescription":
        raise ScenarioError(ssd, root.sourceline, f"the root element is <{_local(root)}>, "
                            "not <SystemStructureDescription>")
    version = root.get("version", "")
    if version not in ("1.0", "2.0"):
        raise ScenarioError(ssd, root.sourceline, f"SSP version {version!r}: 1.0 and 2.0 are "
                            "read")
    if version == "1.0":
        _validate_1_0(root, ssd)
    unpacked = _unpack(path, file)
    system = _kid(root, "System")
    if system is None:
        raise ScenarioError(ssd, root.sourceline, "no <System> element")
    if _kids(system, "SignalDictionaries") and len(_kid(system, "SignalDictionaries")):
        raise ScenarioError(ssd, system.sourceline, "SignalDictionaries are not supported: "
                            "connect the components directly")
    comps = {}
    elements = _kid(system, "Elements")
    for el in (list(elements) if elements is not None else []):
        if not isinstance(el.tag, str):
            continue
        kind = _local(el)
        if kind == "System":
            raise ScenarioError(ssd, el.sourceline, f"nested System {el.get('name')!r} is "
                                "not supported: flatten it into one System")
        if kind != "Component":
            raise ScenarioError(ssd, el.sourceline, f"<{kind}> is not supported (Components "
                                "only)")
        name = el.get("name", "")
        typ = el.get("type", "application/x-fmu-sharedlibrary")
        if typ != "application/x-fmu-sharedlibrary":
            raise ScenarioError(ssd, el.sourceline, f"component {name!r} is of type {typ!r}; "
                                "only FMUs (application/x-fmu-sharedlibrary) are run")
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise ScenarioError(ssd, el.sourceline, f"component name {name!r}: the scenario "
                                "needs identifiers (letters, digits, _)")
        src = el.get("source", "")
        fmu = (unpacked / src).resolve()
        if not src or not str(fmu).startswith(str(unpacked.resolve())) or not fmu.is_file():
            raise ScenarioError(ssd, el.sourceline, f"component {name!r}: source {src!r} is "
                                "not a file in the archive")
        comp = SspComponent(name, fmu, el.sourceline)
        cons = _kid(el, "Connectors")
        for cn in (_kids(cons, "Connector") if cons is not None else []):
            typ_el = next((x for x in cn if isinstance(x.tag, str)), None)
            if typ_el is not None and typ_el.get("unit"):
                comp.units[cn.get("name")] = typ_el.get("unit")
        for pb in _kids(_kid(el, "ParameterBindings") if _kid(el, "ParameterBindings")
                        is not None else el, "ParameterBinding"):
            for k, v in _binding(pb, z_path=path, unpacked=unpacked, file=ssd).items():
                comp.values[k] = v
        comps[name] = comp
    if not comps:
        raise ScenarioError(ssd, system.sourceline, "the System has no Components")
    # System-level bindings: names "component.variable"
    spb = _kid(system, "ParameterBindings")
    for pb in (_kids(spb, "ParameterBinding") if spb is not None else []):
        for k, v in _binding(pb, z_path=path, unpacked=unpacked, file=ssd).items():
            cname, _, var = k.partition(".")
            if cname not in comps or not var:
                raise ScenarioError(ssd, pb.sourceline, f"system parameter {k!r} names no "
                                    "component (write component.variable)")
            comps[cname].values[var] = v
    conns = []
    cs = _kid(system, "Connections")
    for c in (_kids(cs, "Connection") if cs is not None else []):
        a, b = c.get("startElement"), c.get("endElement")
        if not a or not b:
            raise ScenarioError(ssd, c.sourceline, "a connection to the System's own "
                                "connectors is not supported (connect component to component)")
        for e in (a, b):
            if e not in comps:
                raise ScenarioError(ssd, c.sourceline, f"connection names no component "
                                    f"{e!r}")
        factor, offset = 1.0, 0.0
        lt = _kid(c, "LinearTransformation")
        if lt is not None:
            factor, offset = float(lt.get("factor", 1)), float(lt.get("offset", 0))
        conns.append(SspConnection(f"{a}.{c.get('startConnector')}",
                                   f"{b}.{c.get('endConnector')}", factor, offset,
                                   c.sourceline))
    de = _kid(root, "DefaultExperiment")
    t0 = float(de.get("startTime")) if de is not None and de.get("startTime") else None
    t1 = float(de.get("stopTime")) if de is not None and de.get("stopTime") else None
    return SspSystem(file, root.get("name") or path.stem, version, comps, conns, t0, t1)


def _validate_1_0(root, ssd):
    """The SSP 1.0 schema, through fmpy's validator (an independent check of the file)."""
    try:
        from fmpy.ssp.ssd import validate_tree
    except ImportError:            # pragma: no cover - fmpy is pinned
        return
    try:
        validate_tree(root, "SystemStructureDescription.xsd")
    except Exception as e:         # fmpy raises a plain Exception with the schema's message
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        line = re.search(r"line (\d+)", msg)
        raise ScenarioError(ssd, int(line.group(1)) if line else 0,
                            f"not valid SSP 1.0: {msg[:300]}") from None


_TYPES = {"Real": float, "Float64": float, "Float32": float, "Integer": int, "Int32": int,
          "Int64": int, "Boolean": lambda s: s.strip().lower() in ("true", "1"),
          "String": str, "Enumeration": str}


def _binding(pb, z_path, unpacked, file) -> dict:
    """{variable: (value, unit)} of one ParameterBinding (inline or an .ssv file)."""
    if _kid(pb, "ParameterMapping") is not None:
        raise ScenarioError(file, pb.sourceline, "ParameterMappings are not supported: bind "
                            "the variables by their names")
    prefix = pb.get("prefix", "")
    src = pb.get("source")
    if src:
        ssv_path = (unpacked / src).resolve()
        if not str(ssv_path).startswith(str(unpacked.resolve())) or not ssv_path.is_file():
            raise ScenarioError(file, pb.sourceline, f"ParameterBinding source {src!r} is not "
                                "a file in the archive")
        where = f"{z_path}:{src}"
        try:
            values_root = etree.parse(str(ssv_path)).getroot()
        except etree.XMLSyntaxError as e:
            raise ScenarioError(where, e.lineno or 0, f"malformed XML: {e.msg}") from None
        sets = [values_root]
    else:
        pv = _kid(pb, "ParameterValues")
        where = file
        sets = [_kid(pv, "ParameterSet")] if pv is not None else []
    out = {}
    for ps in sets:
        if ps is None:
            continue
        params = _kid(ps, "Parameters")
        for p in (_kids(params, "Parameter") if params is not None else []):
            name = p.get("name", "")
            vals = [c for c in p if isinstance(c.tag, str)]
            if not vals or _local(vals[0]) not in _TYPES:
                raise ScenarioError(where, p.sourceline, f"parameter {name!r}: a value of type "
                                    + (f"<{_local(vals[0])}>" if vals else "(none)")
                                    + " is not read (Real, Integer, Boolean, String, Enumeration)")
            v = vals[0]
            try:
                value = _TYPES[_local(v)](v.get("value"))
            except (TypeError, ValueError):
                raise ScenarioError(where, v.sourceline, f"parameter {name!r}: value "
                                    f"{v.get('value')!r} is not a {_local(v)}") from None
            out[prefix + name] = (value, v.get("unit"))
    return out


# ---- the archive as (part of) a scenario document ------------------------------------
def _m(d: dict, line: int):
    from ..scenario.yamlnodes import MDict
    m = MDict(d)
    m.line, m.lines = line, {k: line for k in d}
    return m


def _l(items: list, lines: list):
    from ..scenario.yamlnodes import MList
    m = MList(items)
    m.line, m.lines = (lines[0] if lines else 0), list(lines)
    return m


def _default_step(system: SspSystem) -> float | None:
    """The smallest DefaultExperiment stepSize of the FMUs (their modelDescription.xml)."""
    steps = []
    for c in system.components.values():
        try:
            with zipfile.ZipFile(c.fmu) as z:
                md = etree.fromstring(z.read("modelDescription.xml"))
        except (OSError, KeyError, zipfile.BadZipFile, etree.XMLSyntaxError):
            continue
        de = _kid(md, "DefaultExperiment")
        if de is not None and de.get("stepSize"):
            try:
                steps.append(float(de.get("stepSize")))
            except ValueError:
                pass
    return min(steps) if steps else None


def merge_system(doc, file: str, base: Path | None):
    """A scenario document with `system: archive.ssp`: the archive's components, their
    parameter bindings (as start values) and connections, and its DefaultExperiment's stop
    time, under what the scenario itself says (a component entry of the same name adds to
    or replaces the archive's keys; connections add; stop_time and step win)."""
    line = doc.line_of("system")
    text = doc["system"]
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError(file, line, "system must be the path of an .ssp archive")
    p = Path(text)
    if not p.is_absolute() and not p.exists() and base is not None and (base / p).exists():
        p = base / p
    system = read_ssp(p)
    comps = {}
    for name, c in system.components.items():
        start = {k: (_m({"value": v, "unit": u}, line) if u else v)
                 for k, (v, u) in c.values.items()}
        comps[name] = _m({"fmu": str(c.fmu), "interface": "co-simulation",
                          **({"start": _m(start, line)} if start else {})}, line)
    own = doc.get("components")
    if own is not None:
        for name, spec in own.items():
            if name in comps and isinstance(spec, dict):
                merged = dict(comps[name])
                for k, v in spec.items():
                    if k == "start" and isinstance(v, dict) and "start" in merged:
                        s = dict(merged["start"])
                        s.update(v)
                        v = _m(s, v.line)
                    merged[k] = v
                node = _m(merged, own.line_of(name))
                node.lines.update(getattr(spec, "lines", {}))
                comps[name] = node
            else:
                comps[name] = spec
    doc["components"] = _m(comps, line)
    conns, lines = [], []
    for c in system.connections:
        if c.factor != 1.0 or c.offset != 0.0:
            _check_unit_factor(system, c)
        conns.append(f"{c.src} -> {c.dst}")
        lines.append(line)
    for i, c in enumerate(doc.get("connections") or []):
        conns.append(c)
        lines.append(doc["connections"].line_of(i))
    doc["connections"] = _l(conns, lines)
    doc.lines.setdefault("connections", line)
    doc.lines.setdefault("components", line)
    if "stop_time" not in doc:
        if system.stop_time is None:
            raise ScenarioError(file, line, f"{p.name} has no DefaultExperiment stopTime: "
                                "give stop_time in the scenario")
        doc["stop_time"] = system.stop_time - (system.start_time or 0.0)
        doc.lines["stop_time"] = line
    if "step" not in doc:
        h = _default_step(system)
        doc["step"] = h if h else doc["stop_time"] / 1000.0
        doc.lines["step"] = line
    del doc["system"]
    return doc


def _check_unit_factor(system, c):
    """A LinearTransformation is taken when it is the unit conversion the master makes
    anyway (an SSP export writes one where units differ); other transformations are refused."""
    from ..scenario import units
    (a, ac), (b, bc) = (x.split(".", 1) for x in (c.src, c.dst))
    ua, ub = system.components[a].units.get(ac), system.components[b].units.get(bc)
    try:
        f = units.factor(ua, ub) if ua and ub else None
    except units.UnitError:
        f = None
    if f is not None and c.offset == 0.0 and abs(f - c.factor) <= 1e-12 * abs(f):
        return
    raise ScenarioError(f"{system.file}:SystemStructure.ssd", c.line,
                        f"connection {c.src} -> {c.dst}: a LinearTransformation (factor "
                        f"{c.factor:g}, offset {c.offset:g}) is not supported; the master "
                        "converts declared units by itself")


def ssp_scenario_doc(path: Path):
    """`cosim run system.ssp`: the archive as a whole scenario (records every output)."""
    from ..scenario.names import name_problem
    name = re.sub(r"[^A-Za-z0-9_]", "_", path.stem)
    if name_problem(name):
        name = "ssp_" + name
    doc = _m({"name": name, "system": str(path)}, 1)
    return merge_system(doc, str(path), path.parent)
