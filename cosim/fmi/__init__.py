"""FMI 2.0 and 3.0 export: a `cosim.modeling.System` -> an FMU with Model Exchange and
Co-Simulation (see README.md for the layers).

    from cosim.fmi import build_fmu
    path = build_fmu(system, out_dir="fmus")      # fmus/<system.name>.fmu

`python -m cosim.fmi [name ...]` builds plants from models/<name>.py and controllers from
controllers/<name>.py (+ controllers/designs/<name>.yaml); see cosim/fmi/__main__.py.
"""
from .build import BuildError, build_fmu, existing_guid, generate

__all__ = ["BuildError", "build_fmu", "existing_guid", "generate"]
