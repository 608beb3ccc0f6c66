"""Benchmark (not a test): the master's cost of an FMI 1.0 step against an FMI 2.0 one.
Run: `python bench/fmi1_step_cost.py`.

The same models in both versions, whose runs give the same bits (tests/test_master_fmi1.py),
on a reused Session, the compiled kernel and the Python engine, best of REPEAT interleaved
rounds. The issue's target: FMI 1.0 steps cost the same as 2.0 ones.
- co-simulation: the trivial decay.c (FMI 2.0) and its 1.0 twin decay1.c (one Euler step
  of a few flops), N steps with the output recorded every step: us per step;
- model exchange: osc2_me.c (2.0) and its 1.0 twin osc1_me.c (a damped oscillator with an
  event indicator, a sine into its input), CVODE: us per right-hand side.

Measured 2026-12-24 on the shared 2-core machine, best of 5 (1.0 / 2.0):
  00:00 UTC, load 6.8: co-simulation kernel 0.009 vs 0.009 us/step (0.99), Python 0.94
  00:35 UTC, load 10: co-simulation kernel 0.013 vs 0.030-0.033 us/step (0.38-0.43),
      Python 1.00-1.22; model exchange kernel 0.66-0.89 vs 0.78-1.03 us/rhs (0.85-0.86),
      Python 25-35 us/rhs (0.97-1.01); 18 284 right-hand sides a run in both versions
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


def me_plan(tmp: Path, fmu: Path):
    p = tmp / f"{fmu.stem}_me.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: {fmu.stem}_me
        stop_time: 200
        step: 0.1
        components:
          m: {{fmu: {fmu}, interface: model-exchange}}
        signals:
          f: {{sine: {{amplitude: 0.5, frequency: 0.3}}}}
        connections: [f -> m.u]
        solver: {{rtol: 1.0e-9}}
        record: [m.y]
        """))
    return load_plan(p)


def model_exchange():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ses, rhs = {}, {}
        for name in ("osc2_me", "osc1_me"):
            for engine in ("c", "python"):
                s = ses[(name, engine)] = Session(me_plan(tmp, build_c_fmu(name)), engine=engine)
                rhs[(name, engine)] = s.run().stats["rhs_evals"]
        best = rounds({k: (lambda s=s: timed(s.run)) for k, s in ses.items()})
        for s in ses.values():
            s.close()
    for engine in ("c", "python"):
        a = 1e6 * best[("osc2_me", engine)] / rhs[("osc2_me", engine)]
        b = 1e6 * best[("osc1_me", engine)] / rhs[("osc1_me", engine)]
        print(f"{engine:>6} engine, model exchange: FMI 2.0 {a:.3f} us/rhs, FMI 1.0 {b:.3f} "
              f"us/rhs (1.0 / 2.0 = {b / a:.2f}; {rhs[('osc1_me', engine)]} rhs a run)")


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
        print(f"{engine:>6} engine, co-simulation: FMI 2.0 {a:.3f} us/step, FMI 1.0 "
              f"{b:.3f} us/step (1.0 / 2.0 = {b / a:.2f})")
    model_exchange()


if __name__ == "__main__":
    main()
