"""ANFIS of the loaded double inverted pendulum with the paper's published scaling gains.

The same trained ANFIS as `dip_payload_anfis` (stored design, so the two cannot drift
apart), with the input/output scaling gains the paper's genetic algorithm found (seed 000,
eq. 15): Ke = 1.0228, Kec = 1.1048, Ku = 1.1066. No design of ours saw any experiment run
with these gains, so every claim tested with this controller is out of sample.
"""
from __future__ import annotations

from controllers import dip_payload_anfis as anfis_decl
from cosim.control.designs import load_design, require

NAME = "dip_payload_anfis_paper"
PAPER = {"Ke": 1.0228, "Kec": 1.1048, "Ku": 1.1066}


def design() -> dict:
    out = dict(load_design(anfis_decl.NAME))
    out.pop("held_out", None)
    out.update({
        "controller": NAME,
        "scaling": dict(PAPER),
        "source": {"anfis": f"controllers/designs/{anfis_decl.NAME}.yaml",
                   "scaling": "the paper's GA result, eq. (15)"},
    })
    out.pop("saw", None)
    out["saw"] = anfis_decl.seen_grid()     # the same trained ANFIS saw the same runs
    return out


def system(design: dict):
    require(design, "scaling")
    return anfis_decl.system(design, name=NAME)
