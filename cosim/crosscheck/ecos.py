"""Ecos (pip ecospy) over an SSP archive.

Ecos applies only the parameter set named at `init` (the export writes one set per
component), so every binding of the archive is set by identifier (`component::variable`)
before `init`, the way a user of several sets would. Values are read after `init` (t_0) and
after every step (t_k). Ecos exchanges Jacobi, but its step ends with the exchange: an output
that depends on its FMU's inputs (declared feedthrough) is read with the inputs of t_k
already set, which is our sample at t_(k+1) (ours and libcosim's read it before); every other
value read at t_k is our sample at t_k.
Its native library needs the system's libtbb12: a missing one is a refusal, not a crash.
"""
from __future__ import annotations

import numpy as np

from . import Refused
from .archive import bindings

_SET = {"Real": "set_real", "Integer": "set_integer", "Boolean": "set_bool",
        "String": "set_string", "Enumeration": "set_integer"}
_GET = {"Real": "get_real", "Integer": "get_integer", "Boolean": "get_bool",
        "Enumeration": "get_integer"}


def read_after_exchange(labels: dict) -> set:
    """The labels Ecos reads after its exchange (see above): an FMU that computes such an
    output from its current inputs at the get call shows new inputs with the old state there,
    a value our master and libcosim never report (a PID's derivative term; a memoryless law
    such as an LQR's is exactly our next sample)."""
    return {lab for lab, x in labels.items() if x.feedthrough}


def _sim_class():
    try:
        from ecospy import EcosSimulation
    except OSError as e:            # its libecosc.so cannot load (libtbb.so.12 missing)
        raise Refused(f"Ecos cannot load its native library ({e}); install libtbb12 "
                      "(make crosscheck does, with apt-get)") from None
    except ImportError as e:
        raise Refused(f"ecospy is not installed ({e})") from None
    return EcosSimulation


def run(path, labels: dict, stop: float, step: float) -> dict:
    """{label: (k, values)} for labels {label: (component, variable, type)}."""
    Sim = _sim_class()
    try:
        sim = Sim(ssp_path=str(path), step_size=step)
    except Exception as e:          # ecospy raises a bare Exception with Ecos's last error
        raise Refused(f"Ecos cannot load the archive: {e}") from None
    try:
        for comp, var, type_, value in bindings(path):
            if type_ in _SET:
                getattr(sim, _SET[type_])(f"{comp}::{var}", value)
        if not sim.init():
            raise Refused("Ecos: init failed")
        getters = {lab: (getattr(sim, _GET[x.type]), f"{x.comp}::{x.var}")
                   for lab, x in labels.items() if x.type in _GET}
        n = int(round(stop / step))
        out = {lab: np.empty(n + 1) for lab in getters}
        for k in range(n + 1):
            if k:
                sim.step(1)
            for lab, (get, ident) in getters.items():
                out[lab][k] = get(ident)
        sim.terminate()
    except Refused:
        raise
    except Exception as e:
        raise Refused(f"Ecos failed: {e}") from None
    finally:
        sim.free()
    ks = np.arange(n + 1)
    late = read_after_exchange(labels)
    return {lab: (ks + 1, v) if lab in late else (ks, v) for lab, v in out.items()}
