"""`cosim design NAME ...|--all`: compute controller designs into controllers/designs/.

A controller is designable when its module controllers/<name>.py defines `design()`; with
--all every such controller is designed, in dependency order (one that imports another is
designed after it). Each design is deterministic (fixed seeds): running twice gives
identical files.
"""
from __future__ import annotations

import sys
import time


def add_arguments(ap) -> None:
    ap.add_argument("names", nargs="*", help="controllers/<name>.py that define design()")
    ap.add_argument("--all", action="store_true", help="every controller that defines design()")


def run(args) -> int:
    from ..control.designs import suggest_name
    from ..workspace import current
    ws = current()
    designable = ws.designable()
    names = [n for a in args.names for n in a.split()]
    if args.all and names:
        print("cosim design: give names or --all, not both", file=sys.stderr)
        return 2
    if not names and not args.all:
        print("cosim design: give controller names or --all (designable: "
              f"{', '.join(designable) or 'none'})", file=sys.stderr)
        return 2
    names = designable if args.all else names
    unknown = [n for n in names if n not in designable]
    if unknown:
        n = unknown[0]
        why = ("its module defines no design()" if n in ws.controller_names()
               else "no controllers/" + n + ".py")
        print(f"cosim design: {n!r}: {why}{suggest_name(n, designable)}; designable: "
              f"{', '.join(designable) or 'none'}", file=sys.stderr)
        return 2
    design_all(ws, names)
    return 0


def design_all(ws, names) -> None:
    from ..control.designs import write_design
    start = time.perf_counter()
    for name in names:
        t0 = time.perf_counter()
        mod = ws.module(name)
        design = mod.design()
        # what the design ran (cosim.control.designs.seen_run); none for a pure LQR/LQI
        design.setdefault("saw", [])
        path = write_design(design)
        after = getattr(mod, "after_design", None)     # e.g. a picture of the design
        if after is not None:
            after(design, ws.designs)
        print(f"{name:28s} {time.perf_counter() - t0:7.1f} s  -> {ws.rel(path)}", flush=True)
    print(f"all designs: {time.perf_counter() - start:.1f} s")
