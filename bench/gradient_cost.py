"""Benchmark (not a test): what a gradient costs against one run, in the same process.

1. dip_lqr_ic1 (6 s DIP closed loop): F = 1000 sum(y^2 + theta^2 + phi^2) w.r.t. the 6 LQR
   gains. Target (issue 27): <= 3x one run; central differences need 12 runs.
2. trlm_pid_step: ITAE w.r.t. the 9 PID gains. Target <= 4x one run.

Contenders, best of REPEAT interleaved rounds (the machine is shared; wall time and this
thread's CPU time, which leaves a loaded machine's waiting out): one run on a reused
Session with the compiled kernel, one on the Python engine, the gradient from the
sensitivities (Session.gradient, on kernel.c's loop with senslin.c: cosim/master/README.md,
"where it runs"), and central differences of whole kernel runs (2 per parameter).

Before this round's compiled loop (2026-12-24 02:37 UTC, load 0.2, best of 5, wall):
  dip_lqr_ic1 gradient 24.5 ms = 36.6x the kernel run (0.67 ms); trlm_pid_step 56.7 ms =
  50.6x (1.12 ms). Python's per-record loop dominated dip, the dense LU of the
  n (1 + P) augmented Newton matrix and the directional calls trlm.
After (03:18 UTC, load 7, best of 9, wall / this thread's CPU time):
  dip_lqr_ic1 (6 gains, 684 augmented right-hand sides): gradient 3.35 ms against a
  0.62 ms kernel run, 5.4x / 5.3x; trlm_pid_step (9 gains, 1289): 16.8 ms against 0.97 ms,
  17.4x / 13.2x (13-20x from run to run of this script; 12.6x as process CPU time of 40
  gradients against 400 runs). Central differences on the kernel: 16x / 13.5x, 29x / 20x.
  Both targets are still missed. Each column costs a directional FMU sweep per right-hand
  side (the plant's derivatives at least; the plant's state outputs are one compressed
  sweep for all columns), so forward sensitivities cost about P sweeps per step whatever
  the loop. Meeting 3x takes a cost independent of P: adjoint sensitivities (our FMI 3.0
  FMUs have fmi3GetAdjointDerivative) or several directions per FMU call (casadi's forward
  mode has them, FMI does not).
With the FMUs' Jacobians (cosimGetJacobian, one call per operation and pass, a sparse
product per column; exact J_x; a step's Newton iterations on its predictor's Jacobians; all
Newton blocks solved at once), 03:42 UTC, load 3.6, best of 9 (wall = thread CPU):
  dip_lqr_ic1 (684 right-hand sides) 2.39-2.67 ms against 0.56-0.62 ms, 4.2-4.3x (5.1x
  at 03:21 UTC before, load 4-6, this script); trlm_pid_step (1236) 6.71-7.33 ms against
  0.91-0.99 ms, 7.4-7.6x (13.3x). Still missed: cosim/master/README.md ("Cost") says what
  is left.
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
            values = dict(G.at)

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
