"""SSP 1.0 export of a scenario: `python -m cosim export-ssp SCENARIO [--step H]` writes
results/<name>/<name>.ssp (SystemStructure.ssd + resources/*.fmu): the components, the
experiment (start, stop, the communication step in libcosim's annotation, sample periods
bound) and every time-varying signal as a signal-source FMU (signal_fmu.py).

    from cosim.ssp import export_ssp
    path, warnings = export_ssp("scenarios/dip_lqr_ic1.yaml", out_root="results", step=None)

See export.py for what the SSD carries and what a scenario has that SSP cannot carry, and
step_checks.py for the warnings about the exported step.
"""
from .export import export_ssp, ssd_text

__all__ = ["export_ssp", "ssd_text"]
