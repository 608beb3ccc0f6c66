"""libcosim (pip libcosimpy) over an SSP archive: `from_ssp_file`, which applies the
archive's bindings to parameters and inputs itself, and a time-series observer per label.

libcosim exchanges Jacobi and observes a value after the step to t_k: our Jacobi sample at
t_k. The observer's first sample is t_1 (nothing is observed at t_0).
"""
from __future__ import annotations

import numpy as np

from . import Refused

_KIND = {"Real": "REAL", "Integer": "INTEGER", "Boolean": "BOOLEAN", "Enumeration": "INTEGER"}


def run(path, labels: dict, stop: float, step: float) -> dict:
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimObserver import CosimObserver
    except (ImportError, OSError) as e:
        raise Refused(f"libcosimpy cannot be imported ({e})") from None
    try:        # its FMI Library logs every call at debug level: warnings and errors only
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        log_output_level(CosimLogLevel.WARNING)
    except ImportError:
        pass
    n = int(round(stop / step))
    try:
        ex = CosimExecution.from_ssp_file(str(path), step_size=round(step * 1e9))
    except Exception as e:
        raise Refused(f"libcosim cannot load the archive: {e}") from None
    if ex is None:
        raise Refused("libcosim cannot load the archive (from_ssp_file returned nothing)")
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = {}
    for lab, (comp, var, type_, _) in labels.items():
        if comp not in slaves or type_ not in _KIND:
            continue
        vrs = {v.name.decode(): v.reference for v in ex.slave_variables(slaves[comp])}
        if var not in vrs:
            continue
        kind = getattr(CosimVariableType, _KIND[type_])
        refs[lab] = (slaves[comp], vrs[var], kind)
        obs.start_time_series(slaves[comp], vrs[var], kind)
    if not ex.simulate_until(round(stop * 1e9)):
        raise Refused("libcosim: simulate_until failed (an FMU's step returned an error)")
    read = {"REAL": obs.time_series_real_samples, "INTEGER": obs.time_series_integer_samples,
            "BOOLEAN": getattr(obs, "time_series_boolean_samples", None)}
    out = {}
    for lab, (idx, vr, kind) in refs.items():
        fn = read.get(kind.name)
        if fn is None:
            continue
        t, _, v = fn(idx, vr, from_step=1, sample_count=n)
        k = np.rint(np.asarray(t, dtype=float) * 1e-9 / step).astype(int)
        out[lab] = (k, np.asarray(v, dtype=float))
    return out
