"""Benchmark (not a test): the master's cost of an FMI 1.0 step against an FMI 2.0 one.
Run: `python bench/fmi1_step_cost.py`.

The same trivial model in both versions (tests/fmi_models/c/decay.c, FMI 2.0, and its FMI
1.0 twin decay1.c: one Euler step of a few flops), co-simulation, N steps with the output
recorded every step, on a reused Session: the compiled kernel and the Python engine. The
issue's target: FMI 1.0 steps cost the same as 2.0 ones. Best of REPEAT interleaved rounds.
"""
from __future__ import annotations

import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from cosim.master import Session, load_plan  # noqa: E402
from kernel_speed import rounds, timed  # noqa: E402
from tests.fmi_models.c_fmu import build_c_fmu  # noqa: E402

N, H, N_PY = 200_000, 1e-5, 20_000


def plan(tmp: Path, fmu: Path, n: int):
    p = tmp / f"{fmu.stem}_{n}.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: {fmu.stem}_{n}
        stop_time: {n * H:.2f}
        step: {H:.1e}
        components:
          p: {{fmu: {fmu}, interface: co-simulation}}
        record: [p.y]
        """))
    return load_plan(p)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ses = {}
        for name in ("decay", "decay1"):
            fmu = build_c_fmu(name)
            ses[(name, "c")] = Session(plan(tmp, fmu, N))
            ses[(name, "python")] = Session(plan(tmp, fmu, N_PY), engine="python")
        for s in ses.values():
            s.run()
        best = rounds({k: (lambda s=s: timed(s.run)) for k, s in ses.items()})
        for s in ses.values():
            s.close()
    us = {k: 1e6 * v / (N if k[1] == "c" else N_PY) for k, v in best.items()}
    for engine in ("c", "python"):
        a, b = us[("decay", engine)], us[("decay1", engine)]
        print(f"{engine:>6} engine: FMI 2.0 {a:.3f} us/step, FMI 1.0 {b:.3f} us/step "
              f"(1.0 / 2.0 = {b / a:.2f})")


if __name__ == "__main__":
    main()
