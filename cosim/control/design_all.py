"""`make design`: compute every controller design and store it in controllers/designs/.

    python -m cosim.control.design_all            # all, in dependency order
    python -m cosim.control.design_all trlm_pid   # some

Each design is deterministic (fixed seeds), so running this twice gives identical files.
"""
from __future__ import annotations

import importlib
import sys
import time

from .designs import DESIGN_DIR, suggest_name, write_design

DESIGNS = ["dip_payload_lqr", "dip_payload_anfis", "dip_payload_anfis_paper",
           "dip_payload_anfis_tuned", "trlm_pid", "trlm_pid_2dof", "coaxial_arm_lq",
           "coaxial_arm_lqi", "coaxial_arm_pd", "coaxial_arm_lq_d1ms", "furuta_lqr"]
SURFACES = {"dip_payload_anfis": "dip_payload_anfis_surface.png"}


def run(names) -> None:
    from .anfis import Anfis
    from .surface import plot_rule_surface

    start = time.perf_counter()
    for name in names:
        t0 = time.perf_counter()
        design = importlib.import_module(f"controllers.{name}").design()
        # what the design ran (cosim.control.designs.seen_run); none for a pure LQR/LQI
        design.setdefault("saw", [])
        path = write_design(design)
        if name in SURFACES:
            plot_rule_surface(Anfis.from_dict(design["anfis"]), DESIGN_DIR / SURFACES[name],
                              "ANFIS control surface (dip_payload_anfis)")
        print(f"{name:28s} {time.perf_counter() - t0:7.1f} s  -> {path.relative_to(DESIGN_DIR.parents[1])}",
              flush=True)
    print(f"all designs: {time.perf_counter() - start:.1f} s")


def main(argv=None) -> int:
    names = (sys.argv[1:] if argv is None else argv) or DESIGNS
    unknown = [n for n in names if n not in DESIGNS]
    if unknown:
        print(f"unknown design(s) {unknown}{suggest_name(unknown[0], DESIGNS)}; "
              f"valid: {', '.join(DESIGNS)}")
        return 2
    run(names)
    return 0


if __name__ == "__main__":
    sys.exit(main())
