"""The FMUs' own DefaultExperiment, for a scenario that does not give `stop_time` or
`start_time`.

Read from each component's modelDescription.xml (a zip member; no FMU is loaded). The FMUs
that declare a stopTime must agree, else the scenario has to say which it wants: there is
no right choice among several (fmpy runs one FMU to its own stopTime; libcosim asks).
"""
from __future__ import annotations

import zipfile
from pathlib import Path


_TIMES: dict = {}       # by file identity (path, inode, size, mtime): read once


def declared_times(fmu: Path) -> tuple[float | None, float | None]:
    """(startTime, stopTime) of the FMU's DefaultExperiment; None where it gives none or
    cannot be read (stage 2 then says what is wrong with the FMU)."""
    try:
        st = Path(fmu).stat()
        key = (str(Path(fmu).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    except OSError:
        return None, None
    if key not in _TIMES:
        if len(_TIMES) >= 256:
            _TIMES.pop(next(iter(_TIMES)))
        _TIMES[key] = _read_times(fmu)
    return _TIMES[key]


def _read_times(fmu: Path) -> tuple[float | None, float | None]:
    from lxml import etree
    try:
        with zipfile.ZipFile(fmu) as z:
            root = etree.fromstring(z.read("modelDescription.xml"),
                                    etree.XMLParser(resolve_entities=False, no_network=True))
    except (OSError, KeyError, zipfile.BadZipFile, etree.XMLSyntaxError, ValueError):
        return None, None
    de = next((e for e in root if isinstance(e.tag, str) and
               etree.QName(e).localname == "DefaultExperiment"), None)

    def num(key):
        try:
            return float(de.get(key)) if de is not None and de.get(key) is not None else None
        except ValueError:
            return None
    return num("startTime"), num("stopTime")


def default_stop(fmus: dict[str, Path]) -> tuple[float | None, str]:
    """(stop time, why not) from the components' FMUs ({name: path})."""
    stops = {}
    for name, p in fmus.items():
        t1 = declared_times(p)[1]
        if t1 is not None:
            stops[name] = t1
    if not stops:
        return None, "no FMU declares a DefaultExperiment stopTime"
    if len(set(stops.values())) > 1:
        shown = ", ".join(f"{n} {t:g} s" for n, t in sorted(stops.items()))
        return None, f"the FMUs' DefaultExperiment stopTimes differ ({shown})"
    return next(iter(stops.values())), ""


def default_start(fmus: dict[str, Path]) -> float:
    """The FMUs' common DefaultExperiment startTime (0 when they declare none, differ, or
    declare a negative one: a run starts at t >= 0)."""
    starts = {t for t in (declared_times(p)[0] for p in fmus.values()) if t is not None}
    return starts.pop() if len(starts) == 1 and min(starts) > 0 else 0.0
