"""Benchmark (not a test): what a gradient costs against one run, in the same process.

1. dip_lqr_ic1 (6 s DIP closed loop): F = 1000 sum(y^2 + theta^2 + phi^2) w.r.t. the 6 LQR
   gains. Target (issue 27): <= 3x one run; central differences need 12 runs.
2. trlm_pid_step: ITAE w.r.t. the 9 PID gains. Target <= 4x one run.

Contenders, best of REPEAT interleaved rounds (the machine is shared): one run on a reused
Session with the compiled kernel, one on the Python engine (the sensitivities run on the
Python engine's building blocks), the gradient from the sensitivities (Session.gradient),
and central differences of whole kernel runs (2 per parameter).

Measured 2026-12-24 00:46 UTC on the shared 2-core machine (load average ~7), best of 5:
  dip_lqr_ic1 (6 gains, 684 RHS): kernel run 0.59 ms, Python run 21.8 ms, gradient 29.8 ms
      (50x the kernel run, 1.4x the Python run), central differences on the kernel 12.2 ms.
  trlm_pid_step (9 gains, 1313 RHS): kernel 0.96 ms, Python 17.8 ms, gradient 76 ms (79x,
      4.3x), differences 28 ms.
  (Before the compiled pass, the kernel's right-hand side and the block-diagonal Newton
  Jacobian: 209 ms and 1.8 s.) Both targets are missed. CVODE calls the kernel's compiled
  right-hand side, the C linear pass (senslin.c) and a block-diagonal Jacobian, but each
  column costs one fmi2GetDirectionalDerivative per action, each a whole casadi forward
  sweep (trlm's mass-matrix solve included), and records, events and the stepping loop are
  Python (600 record points). Meeting 3x needs the augmented system stepped inside
  kernel.c and a multi-direction derivative call in the FMU (casadi's forward mode with all
  columns in one sweep), which FMI 2.0 does not offer.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.master import Session, load_plan  # noqa: E402
from cosim.master.gradient import check_measure, value_of  # noqa: E402

REPEAT = 9
CASES = {
    "dip_lqr_ic1": ([f"ctrl.K[1,{i}]" for i in range(1, 7)],
                    {"metric": "sum_sq", "signals": ["plant.x[1]", "plant.x[2]", "plant.x[3]"],
                     "window": [0, 5], "scale": 1000}, 3.0),
    "trlm_pid_step": ([f"ctrl.{k}[{i}]" for i in (1, 2, 3) for k in ("Kp", "Ki", "Kd")],
                      {"metric": "itae", "signals": ["plant.x[1]", "plant.x[3]", "plant.x[5]"],
                       "reference": ["setpoint[1]", "setpoint[2]", "setpoint[3]"]}, 4.0),
}


def main():
    for name, (wrt, spec, target) in CASES.items():
        plan = load_plan(ROOT / f"scenarios/{name}.yaml")
        cs = check_measure("m", spec)
        with Session(plan) as k, Session(plan, engine="python") as p:
            G = k.gradient(spec, wrt)
            values = dict(zip(wrt, k._sens[1].values))

            def differences():
                for w in wrt:
                    h = 1e-4 * max(abs(values[w]), 1e-2)
                    value_of(cs, k.run({w: values[w] + h}))
                    value_of(cs, k.run({w: values[w] - h}))
            best = {"kernel run": [], "python run": [], "gradient": [], "differences": []}
            cpu = {key: [] for key in best}
            fns = {"kernel run": k.run, "python run": p.run,
                   "gradient": lambda: k.gradient(spec, wrt), "differences": differences}
            p.run()
            for _ in range(REPEAT):
                for key, fn in fns.items():
                    t0, c0 = time.perf_counter(), time.thread_time()
                    fn()
                    best[key].append(time.perf_counter() - t0)
                    cpu[key].append(time.thread_time() - c0)
        b = {key: min(v) for key, v in best.items()}
        c = {key: min(v) for key, v in cpu.items()}
        print(f"{name}: {len(wrt)} parameters, {G.stats['rhs_evals']} right-hand sides, "
              f"loop {G.stats['loop']}, Newton {G.stats['newton']}")
        for key, v in b.items():
            print(f"  {key:12s} {v * 1e3:9.2f} ms  {v / b['kernel run']:8.1f}x kernel run  "
                  f"{v / b['python run']:6.2f}x python run   (thread CPU: "
                  f"{c[key] / c['kernel run']:.1f}x)")
        verdict = "meets" if b["gradient"] <= target * b["kernel run"] else "misses"
        print(f"  target <= {target:g}x one (kernel) run: {verdict}")


if __name__ == "__main__":
    main()
