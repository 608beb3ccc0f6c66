"""SSP 1.0 export of a scenario: `python -m cosim export-ssp SCENARIO` writes
results/<name>/<name>.ssp (SystemStructure.ssd + resources/*.fmu).

    from cosim.ssp import export_ssp
    path, warnings = export_ssp("scenarios/dip_lqr_ic1.yaml", out_root="results")

See export.py for what the SSD carries and what a scenario has that SSP cannot carry.
"""
from .export import export_ssp, ssd_text

__all__ = ["export_ssp", "ssd_text"]
