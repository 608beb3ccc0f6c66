"""SSP archives (SSP 1.0 and 2.0) made by any tool, read as the parts of a scenario.

    system = read_ssp("system.ssp")      # SspSystem: components, connections, experiment

What is read: the top-level System's Components (FMUs; only the files the SSD references
are unpacked, once, into a cache folder keyed by the archive's bytes, each checked: not
encrypted, CRC-32 whole, at most 1 GB and 1000x its compressed size), Connections (a
LinearTransformation's factor and offset applied exactly, see _connection), ParameterBindings
of Components and of the System (inline ssv:ParameterValues or an .ssv file in the archive;
values with units, a `prefix`), and the DefaultExperiment (start, stop, and the step of an
annotation: OSP's baseStepSize or a stepSize; the run's step is that, else the FMUs'
smallest stepSize, never longer than the run). Component names that are not identifiers
('DP Controller') become identifiers ('DP_Controller'), each said in one note.
What SSP cannot express (signals, timed events, expectations) stays in a scenario that names
the archive as its `system:`. What this reader does not take is refused in one line naming
the element and its line: nested Systems, SignalDictionaries, non-FMU components, parameter
mappings, a connection to the System's own connectors, a value of an unknown type, a
mapping transformation on a connection, a number that is not a finite one, a component
name given twice, a damaged archive. Nothing is read with a changed number.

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
from ..scenario.varnames import NameSyntaxError, split_name


@dataclass
class SspComponent:
    name: str           # as the scenario names it (an identifier; see _legal_names)
    fmu: Path
    line: int
    values: dict = field(default_factory=dict)   # variable -> (value, unit or None)
    units: dict = field(default_factory=dict)    # connector -> its declared unit
    ssd_name: str = ""  # as the archive names it ('DP Controller')
    step: float | None = None       # its own communication step (an OSP simulator's)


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
    step: float | None = None       # OSP baseStepSize or an SSP 2.0 annotation's stepSize
    notes: list = field(default_factory=list)    # what was changed to read it, one line each
    experiment_line: int = 0        # the SSD line of the DefaultExperiment (0: none)


def _cache_root() -> Path:
    base = os.environ.get("COSIM_CACHE") or os.environ.get("XDG_CACHE_HOME")
    return Path(base) / ("ssp" if os.environ.get("COSIM_CACHE") else "cosim/ssp") if base \
        else Path.home() / ".cache" / "cosim" / "ssp"


# Caps on what an archive may unpack: an FMU is at most a few hundred MB; a member that
# inflates more than MAX_RATIO times (over 1 MB) is a zip bomb, not an FMU.
MAX_MEMBER = 1 << 30
MAX_TOTAL = 2 << 30
MAX_RATIO = 1000


def _members(z: zipfile.ZipFile, file: str, names) -> list:
    """The ZipInfo of each referenced member, checked: present, not encrypted, inside the
    archive, within the size caps."""
    infos, total = [], 0
    for n in sorted(set(names)):
        try:
            info = z.getinfo(n)
        except KeyError:
            continue                # reported where it is referenced (with its line)
        if info.flag_bits & 0x1:
            raise ScenarioError(file, 0, f"archive entry {n!r} is encrypted; an SSP archive "
                                "is read without a password")
        target = os.path.normpath(n)
        if target.startswith(("..", "/")) or os.path.isabs(target):
            raise ScenarioError(file, 0, f"archive entry {n!r} points outside the archive; "
                                "refused")
        if info.file_size > MAX_MEMBER or (info.file_size > 1 << 20 and info.file_size >
                                           MAX_RATIO * max(info.compress_size, 1)):
            raise ScenarioError(file, 0, f"archive entry {n!r} inflates to "
                                f"{info.file_size / 2**20:.0f} MB from "
                                f"{info.compress_size / 2**20:.1f} MB; refused (at most "
                                f"{MAX_MEMBER >> 20} MB, {MAX_RATIO}x)")
        total += info.file_size
        infos.append(info)
    if total > MAX_TOTAL:
        raise ScenarioError(file, 0, f"the referenced files inflate to {total / 2**30:.1f} GB; "
                            f"refused (at most {MAX_TOTAL >> 30} GB)")
    return infos


def _entry(path: Path, names) -> Path:
    """The cache folder of this archive's referenced files (by content hash)."""
    h = hashlib.sha256(path.read_bytes())
    h.update("\0".join(sorted(set(names))).encode())
    return _cache_root() / h.hexdigest()[:16]


def _unpack(path: Path, file: str, names) -> Path:
    """The archive's referenced files (the SSD's component and parameter sources) unpacked
    once, by content hash, so that FMUs get stable paths; nothing else is extracted."""
    root = _entry(path, names)
    if (root / ".complete").is_file():
        os.utime(root / ".complete")        # used now: the last to be evicted
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=root.parent, prefix=".unpack-"))
    try:
        with zipfile.ZipFile(path) as z:
            for info in _members(z, file, names):
                try:
                    z.extract(info, tmp)        # verifies the CRC-32 as it reads
                except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError,
                        NotImplementedError) as e:
                    raise ScenarioError(file, 0, f"archive entry {info.filename!r} is "
                                        f"damaged ({e}); the archive cannot be read") from None
        (tmp / ".complete").write_text("")
        atomic.place_folder(tmp, root)      # False: another process unpacked it first
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    evict(root.parent, keep=root)
    return root


# The SSP cache holds the unpacked archives of the last runs, not every archive ever run:
# beyond CACHE_ENTRIES archives or CACHE_BYTES in all, the least recently used go, except
# those used within CACHE_GRACE_S (another process may be loading them now).
CACHE_ENTRIES = 16
CACHE_BYTES = 2 << 30
CACHE_GRACE_S = 600.0


def _size(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())


def evict(cache: Path, keep: Path | None = None, now: float | None = None) -> list[Path]:
    """Remove the least recently used unpacked archives of `cache` beyond the caps (never
    `keep`, nor one used within the grace period); the folders removed, oldest first."""
    import time
    now = time.time() if now is None else now
    entries = []
    for d in cache.iterdir() if cache.is_dir() else []:
        done = d / ".complete"
        if d.is_dir() and done.is_file():
            entries.append((done.stat().st_mtime, d, _size(d)))
    entries.sort(key=lambda e: e[0], reverse=True)      # most recently used first
    removed, count, total = [], 0, 0
    for used, d, size in entries:
        count, total = count + 1, total + size
        over = count > CACHE_ENTRIES or total > CACHE_BYTES
        if over and d != keep and now - used > CACHE_GRACE_S:
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
            count, total = count - 1, total - size
    return removed[::-1]


def _referenced(root) -> list[str]:
    """The archive members the SSD names: Components' and ParameterBindings' sources."""
    out = []
    for el in root.iter():
        if isinstance(el.tag, str) and _local(el) in ("Component", "ParameterBinding") \
                and el.get("source"):
            out.append(os.path.normpath(el.get("source")).replace(os.sep, "/"))
    return out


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
    try:
        with zipfile.ZipFile(path) as z:
            if "SystemStructure.ssd" not in z.namelist():
                raise ScenarioError(file, 0, "the archive has no SystemStructure.ssd at its top")
            _members(z, file, ["SystemStructure.ssd"])
            raw = z.read("SystemStructure.ssd")
    except (zipfile.BadZipFile, EOFError, NotImplementedError, OSError) as e:
        raise ScenarioError(file, 0, f"the archive is damaged ({e}); it cannot be read") from None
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
    names = _referenced(root)
    existed = (_entry(path, names) / ".complete").is_file()
    unpacked = _unpack(path, file, names)
    try:
        return _system_of(path, file, ssd, root, version, unpacked)
    except ScenarioError:       # a refused archive leaves nothing unpacked in the cache
        if not existed:
            shutil.rmtree(unpacked, ignore_errors=True)
        raise


def _system_of(path, file, ssd, root, version, unpacked) -> SspSystem:
    """The SspSystem of a parsed SSD whose referenced files are unpacked in `unpacked`."""
    system = _kid(root, "System")
    if system is None:
        raise ScenarioError(ssd, root.sourceline, "no <System> element")
    if _kids(system, "SignalDictionaries") and len(_kid(system, "SignalDictionaries")):
        raise ScenarioError(ssd, system.sourceline, "SignalDictionaries are not supported: "
                            "connect the components directly")
    comps = {}
    elements = _kid(system, "Elements")
    els = [el for el in (list(elements) if elements is not None else [])
           if isinstance(el.tag, str)]
    legal, notes = _legal_names([el for el in els if _local(el) == "Component"], ssd)
    for el in els:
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
        src = el.get("source", "")
        fmu = (unpacked / src).resolve()
        if not src or not str(fmu).startswith(str(unpacked.resolve())) or not fmu.is_file():
            raise ScenarioError(ssd, el.sourceline, f"component {name!r}: source {src!r} is "
                                "not a file in the archive")
        comp = SspComponent(legal[name], fmu, el.sourceline, ssd_name=name)
        cons = _kid(el, "Connectors")
        for cn in (_kids(cons, "Connector") if cons is not None else []):
            typ_el = next((x for x in cn if isinstance(x.tag, str)), None)
            if typ_el is not None and typ_el.get("unit"):
                comp.units[cn.get("name")] = typ_el.get("unit")
        for pb in _kids(_kid(el, "ParameterBindings") if _kid(el, "ParameterBindings")
                        is not None else el, "ParameterBinding"):
            for k, v in _binding(pb, z_path=path, unpacked=unpacked, file=ssd).items():
                comp.values[k] = v
        comp.step = _step_hint(el, ssd)
        comps[legal[name]] = comp
    if not comps:
        raise ScenarioError(ssd, system.sourceline, "the System has no Components")
    # System-level bindings: names "component.variable"
    spb = _kid(system, "ParameterBindings")
    for pb in (_kids(spb, "ParameterBinding") if spb is not None else []):
        for k, v in _binding(pb, z_path=path, unpacked=unpacked, file=ssd).items():
            cname, var = _system_binding(k, legal)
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
            if e not in legal:
                raise ScenarioError(ssd, c.sourceline, f"connection names no component "
                                    f"{e!r}")
        factor, offset = None, 0.0
        lt = _kid(c, "LinearTransformation")
        if lt is not None:
            factor = _number(lt.get("factor", "1"), ssd, lt.sourceline, "LinearTransformation factor")
            offset = _number(lt.get("offset", "0"), ssd, lt.sourceline, "LinearTransformation offset")
        for k in _kids(c, "Transformation") + [x for x in c if isinstance(x.tag, str) and
                                                 _local(x) in ("BooleanMappingTransformation",
                                                               "IntegerMappingTransformation",
                                                               "EnumerationMappingTransformation")]:
            raise ScenarioError(ssd, k.sourceline, f"<{_local(k)}> on a connection is not "
                                "supported (LinearTransformation is)")
        conns.append(SspConnection(f"{legal[a]}.{c.get('startConnector')}",
                                   f"{legal[b]}.{c.get('endConnector')}", factor, offset,
                                   c.sourceline))
    de = _kid(root, "DefaultExperiment")
    t0 = t1 = step = None
    if de is not None:
        if de.get("startTime"):
            t0 = _number(de.get("startTime"), ssd, de.sourceline, "DefaultExperiment startTime")
        if de.get("stopTime"):
            t1 = _number(de.get("stopTime"), ssd, de.sourceline, "DefaultExperiment stopTime")
        step = _annotated_step(de, ssd)
    for c in comps.values():     # libcosim's StepSizeHint: a whole multiple of the base step
        if c.step is not None and not (step and c.step / step > 1 - 1e-9 and abs(
                c.step / step - round(c.step / step)) < 1e-9):
            notes.append(f"warning: component {c.name!r}: its StepSizeHint {c.step:g} s is not a whole "
                         "multiple of the archive's step: it steps with the others")
            c.step = None
    return SspSystem(file, root.get("name") or path.stem, version, comps, conns, t0, t1, step,
                     notes, de.sourceline if de is not None else 0)


def _number(text, where, line, what) -> float:
    """A finite number of the archive, or one line naming the element."""
    import math
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        raise ScenarioError(where, line, f"{what} {str(text)[:40]!r} is not a finite number")
    return v


def _annotated_step(de, ssd) -> float | None:
    """The step an archive's DefaultExperiment annotations give: OSP's
    <osp:FixedStepAlgorithm baseStepSize=.../> or any annotation element's stepSize (as SSP
    2.0 tools write the experiment's step)."""
    for el in de.iter():
        if not isinstance(el.tag, str):
            continue
        for key in ("baseStepSize", "stepSize"):
            if el.get(key) is not None and el is not de:
                v = _number(el.get(key), ssd, el.sourceline, f"{_local(el)} {key}")
                if v <= 0:
                    raise ScenarioError(ssd, el.sourceline, f"{_local(el)} {key} must be "
                                        f"positive, got {v:g}")
                return v
    return None


def _step_hint(el, ssd) -> float | None:
    """A Component's own step, libcosim's <osp:StepSizeHint value=.../> (in an Annotation of
    type com.opensimulationplatform), as cosim export-ssp writes it; None without one."""
    anns = _kid(el, "Annotations")
    for ann in (_kids(anns, "Annotation") if anns is not None else []):
        if ann.get("type") != "com.opensimulationplatform":
            continue
        for x in ann:
            if isinstance(x.tag, str) and _local(x) == "StepSizeHint":
                v = _number(x.get("value"), ssd, x.sourceline, "StepSizeHint value")
                if v <= 0:
                    raise ScenarioError(ssd, x.sourceline, f"StepSizeHint value must be "
                                        f"positive, got {v:g}")
                return v
    return None


def _legal_names(elements, ssd) -> tuple[dict, list]:
    """{archive name: scenario name} for the Components: an identifier stays, another
    ('DP Controller') becomes one ('DP_Controller'), unique, and a note says so."""
    legal, notes, taken = {}, [], set()
    for el in elements:
        name = el.get("name", "")
        if name in legal:
            raise ScenarioError(ssd, el.sourceline, f"component name {name!r} appears twice "
                                "in the System; names must be unique")
        new = name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) else \
            re.sub(r"[^A-Za-z0-9_]", "_", name) or "component"
        if new[0].isdigit():
            new = "_" + new
        base, i = new, 2
        while new in taken:
            new, i = f"{base}_{i}", i + 1
        taken.add(new)
        legal[name] = new
        if new != name:
            notes.append(f"SSP component {name!r} is {new!r} in the scenario (component "
                         "names are identifiers)")
    return legal, notes


def _system_binding(k: str, legal: dict):
    """(component, variable) of a System-level binding `component.variable`; the archive's
    component name may itself hold dots or spaces, so its own names are tried first."""
    for name in sorted(legal, key=len, reverse=True):
        if k.startswith(name + "."):
            return legal[name], k[len(name) + 1:]
    try:
        return split_name(k)        # the first dot (scenario/varnames.py)
    except NameSyntaxError:
        return k, None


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


def merge_system(doc, file: str, base: Path | None, ssd_lines: bool = False):
    """A scenario document with `system: archive.ssp`: the archive's components, their
    parameter bindings (as start values) and connections, and its DefaultExperiment's stop
    time, under what the scenario itself says (a component entry of the same name adds to
    or replaces the archive's keys; connections add; stop_time and step win)."""
    line = doc.line_of("system")
    text = doc["system"]
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError(file, line, "system must be the path of an .ssp archive or an "
                            "OspSystemStructure.xml")
    p = Path(text)
    if not p.is_absolute() and not p.exists() and base is not None and (base / p).exists():
        p = base / p
    if p.suffix.lower() == ".xml":      # libcosim's OspSystemStructure.xml
        from .osp import read_osp
        system = read_osp(p)
    else:
        system = read_ssp(p)
    # an archive run by itself (ssd_lines): messages name the SSD's own lines (the file
    # is then <archive>:SystemStructure.ssd); else the scenario's `system:` line
    def at(x):
        return (getattr(x, "line", 0) or line) if ssd_lines else line
    comps = {}
    for name, c in system.components.items():
        start = {k: (_m({"value": v, "unit": u}, at(c)) if u else v)
                 for k, (v, u) in c.values.items()}
        comps[name] = _m({"fmu": str(c.fmu), "interface": "co-simulation",
                          **({"start": _m(start, at(c))} if start else {}),
                          **({"step": c.step} if c.step else {})}, at(c))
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
    if ssd_lines:
        doc["components"].lines.update({n: at(c) for n, c in system.components.items()})
    conns, lines = [], []
    var_units = _variable_units(system)
    for c in system.connections:
        conns.append(_connection(system, c, var_units, at(c)))
        lines.append(at(c))
    for i, c in enumerate(doc.get("connections") or []):
        conns.append(c)
        lines.append(doc["connections"].line_of(i))
    doc["connections"] = _l(conns, lines)
    doc.lines.setdefault("connections", line)
    doc.lines.setdefault("components", line)
    if "stop_time" not in doc:
        if system.stop_time is None and system.version != "osp":
            raise ScenarioError(file, line, f"{p.name} has no DefaultExperiment stopTime: "
                                "give stop_time in the scenario")
        if system.stop_time is not None:    # an OSP file without EndTime: the FMUs' stop
            doc["stop_time"] = system.stop_time
            doc.lines["stop_time"] = (system.experiment_line or line) if ssd_lines else line
    if "start_time" not in doc and system.start_time and system.start_time > 0:
        doc["start_time"] = system.start_time     # the archive's experiment, as it says
        doc.lines["start_time"] = line
    if "step" not in doc:
        # the archive's own step, else the FMUs' smallest, never beyond the run's length
        h = system.step or _default_step(system)
        stop, start = doc.get("stop_time"), doc.get("start_time", 0.0)
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (stop, start)) \
                and stop - start > 0:
            h = min(h, stop - start) if h else (stop - start) / 1000.0
        doc["step"] = h if h else 1e-3
        doc.lines["step"] = line
    del doc["system"]
    doc.notes = [f"warning: {p.name}: {n[9:]}" if n.startswith("warning: ") else
                 f"{p.name}: {n}" for n in system.notes]
    return doc


def _variable_units(system) -> dict:
    """{(component, variable): unit} of every component's FMU (its modelDescription.xml)."""
    from fmpy import read_model_description
    out = {}
    for c in system.components.values():
        try:
            md = read_model_description(str(c.fmu), validate=False)
        except Exception:          # an unreadable FMU: the plan says what is wrong with it
            continue
        for v in md.modelVariables:
            dt = getattr(v, "declaredType", None)
            out[(c.name, v.name)] = v.unit or (getattr(dt, "unit", None) if dt else None) or ""
    return out


def _connection(system, c, var_units, line):
    """The scenario's connection for one SSP Connection. A plain `src -> dst` when the
    archive neither transforms the value nor declares connector units that differ (the
    master converts the FMU variables' units itself); else {connect, factor, offset} with the
    whole transformation in the FMU variables' units, exactly:

        u_dst = k(dst connector -> dst variable) * (F * k(src variable -> src connector) * y_src + O)

    where F, O are the LinearTransformation's (F = k(src connector -> dst connector) and
    O = 0 without one) and k(a -> b) is the unit factor (1 when a side has no unit: a
    dimensionless FMU variable takes its connector's unit). A factor is never dropped."""
    from ..scenario import units
    (a, ac), (b, bc) = (split_name(x) for x in (c.src, c.dst))
    ua, ub = system.components[a].units.get(ac), system.components[b].units.get(bc)
    va, vb = var_units.get((a, ac), ""), var_units.get((b, bc), "")
    ssd = f"{system.file}:SystemStructure.ssd"

    def k(x, y, what):
        if x in (None, "", "1") or y in (None, "", "1") or x == y:
            return 1.0          # a side without a unit takes the other's
        try:
            return units.factor(x, y)
        except units.UnitError as e:
            raise ScenarioError(ssd, c.line, f"connection {c.src} -> {c.dst}: {what} unit "
                                f"{x!r} does not convert to {y!r} ({e})") from None
    if c.factor is None and (not ua or not ub or ua == ub):
        return f"{c.src} -> {c.dst}"
    F = c.factor if c.factor is not None else k(ua, ub, "connector")
    gain = k(ub, vb, f"{b}.{bc} connector") * F * k(va, ua, f"{a}.{ac} variable")
    offset = k(ub, vb, f"{b}.{bc} connector") * c.offset
    return _m({"connect": f"{c.src} -> {c.dst}", "factor": gain, "offset": offset}, line)


def ssp_scenario_doc(path: Path):
    """`cosim run system.ssp`: the archive as a whole scenario (records every output)."""
    from ..scenario.names import name_problem
    name = re.sub(r"[^A-Za-z0-9_]", "_", path.stem)
    if name_problem(name):
        name = "ssp_" + name
    doc = _m({"name": name, "system": str(path)}, 1)
    return merge_system(doc, str(path), path.parent, ssd_lines=True)
