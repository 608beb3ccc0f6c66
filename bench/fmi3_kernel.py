"""Benchmark (not a test): the compiled kernel on an FMI 3.0 FMU against its FMI 2.0 twin.
Run: `make bench` (or `python bench/fmi3_kernel.py` after building fmus/trlm.fmu and
fmus/fmi3/trlm.fmu).

Co-simulation trlm (the three-link manipulator, its own CVODE inside fmi2DoStep /
fmi3DoStep), 5000 steps of 1 ms with a constant torque, run after run on a reused Session:
cost per step, 3.0 against 2.0. Target: <= 1.1x. The results must be equal bit for bit.
The machine is shared: every number is the best of REPEAT interleaved rounds.
"""
from __future__ import annotations

import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.master import Session, load_plan  # noqa: E402

REPEAT, STEPS = 7, 5000


def plan_for(tmp: Path, tag: str, fmu: Path):
    p = tmp / tag / "trlm_cs.yaml"
    p.parent.mkdir()
    p.write_text(textwrap.dedent(f"""\
        name: trlm_cs
        stop_time: {STEPS * 1e-3:g}
        step: 1.0e-3
        components:
          plant: {{fmu: {fmu}, interface: co-simulation, start: {{th2: 0.3}}}}
        signals:
          tau: {{constant: [0.5, -0.2, 0.1]}}
        connections:
          - tau -> plant.u
        record: [plant.x]
        """))
    return load_plan(p)


def main():
    fmus = {"2.0": ROOT / "fmus" / "trlm.fmu", "3.0": ROOT / "fmus" / "fmi3" / "trlm.fmu"}
    with tempfile.TemporaryDirectory() as tmp:
        sessions = {k: Session(plan_for(Path(tmp), k[0], f), engine="c", progress=False)
                    for k, f in fmus.items()}
        try:
            first = {k: s.run() for k, s in sessions.items()}
            for k, r in first.items():
                assert r.stats["engine"] == "c", (k, r.stats["engine_note"])
            same = all(np.array_equal(first["3.0"].signals[n], v)
                       for n, v in first["2.0"].signals.items())
            best = {k: float("inf") for k in sessions}
            for _ in range(REPEAT):
                for k, s in sessions.items():
                    t0 = time.perf_counter()
                    s.run()
                    best[k] = min(best[k], time.perf_counter() - t0)
        finally:
            for s in sessions.values():
                s.close()
    for k, b in best.items():
        print(f"kernel, CS trlm FMI {k}: {b / STEPS * 1e6:.3f} us per step")
    ratio = best["3.0"] / best["2.0"]
    print(f"FMI 3.0 / 2.0 per step: {ratio:.3f} (target <= 1.1); results bit-identical: {same}")


if __name__ == "__main__":
    main()
