"""fmpy's SSP loop (fmpy.ssp.simulation.simulate_ssp) over an archive.

fmpy reads but does not apply the archive's bindings: they are passed as its parameter set,
by component path. Its loop starts every connector at 0 (the first step runs each FMU with
zero inputs, not the other FMUs' initial outputs), steps every FMU from t_k, then exchanges
(Jacobi) and labels the values after that step with t_k: its row k is our sample at t_(k+1).
It records connectors only (outputs and connected inputs), and it copies values along
connections without their LinearTransformation.
"""
from __future__ import annotations

import contextlib
import io

import numpy as np

from . import Refused
from .archive import bindings


def run(path, labels: dict, stop: float, step: float) -> dict:
    try:
        from fmpy.ssp.simulation import simulate_ssp
        from fmpy.ssp.ssd import Parameter, ParameterSet
    except ImportError as e:
        raise Refused(f"fmpy's SSP support cannot be imported ({e})") from None
    params = [Parameter(name=f"{c}.{v}", type=t, value=x) for c, v, t, x in bindings(path)]
    try:
        with contextlib.redirect_stdout(io.StringIO()):      # it prints on clean-up
            rows = simulate_ssp(str(path), stop_time=stop, step_size=step,
                                parameter_set=ParameterSet(name="bindings", parameters=params))
    except Exception as e:
        raise Refused(f"fmpy failed: {type(e).__name__}: {e}") from None
    n = int(round(stop / step))
    k = np.rint(rows["time"] / step).astype(int) + 1
    keep = k <= n
    return {lab: (k[keep], np.asarray(rows[lab], dtype=float)[keep])
            for lab in labels if lab in rows.dtype.names}
