"""Benchmark (not a test): a 200-point sweep on a LocalCluster of 2 workers against 1 worker.

    .venv/bin/python bench/sweep_workers.py [--points 200] [--scenario dip_anfis_tuned_ic1]

The sweep is dip_anfis_tuned_ic1 over 200 payload masses inside the balanced range (every
point a full 6 s closed loop). Each cluster is started and warmed up (modules imported,
kernel compiled, FMUs cached on the workers) before the clock starts; then the same 200
points run on it, as the sweep command sends them (chunks of points, as completed). Best
of `--rounds`, alternating 1 and 2 workers. Also checks that both give the same rows.

Measured 19:08 UTC on the 2-core machine (load about 2 from other work), best of 3:
1 worker 0.49 s (2.4 ms per point), 2 workers 0.29 s (1.4-1.5 ms per point): 1.65-1.70x in
two runs. With 2-3 ms per point the fixed cost per Dask task is what is left between 1.7x
and 2x; heavier points (falling runs in dip_working_range) scale better. 2026-12-24 06:30
UTC (load 1.1-1.7, best of 4), points now about 1 ms: 4 tasks per worker gave 1.61-1.66x,
2 tasks per worker (sweep.chunks now) 1.71-1.77x, 8 gave 1.55x.

Issue 27 (a point <= 1.3x a reused run of the same scenario at the same points), measured
2026-12-24 03:15 UTC, load 5.6, best of 3: 1 worker 1.3 ms per point against 1.05 ms for
reused Session runs: 1.22x (the issue's 6.0 ms against 1.9 ms was 3.2x); in this process
(cosim.batch.worker.run_jobs, no Dask) 1.16x (bench/contenders.py).

Issue 27 again, 2026-12-24 05:35-05:50 UTC, `nice ... --rounds 5`, the reused runs now timed
in every round right after the 1-worker sweep (so that a change of load hits both; uptime
loads as printed): at load 1.0-1.3, 1 worker 1.07-1.13 ms per point against 0.89-0.94 ms
reused: 1.16-1.22x, at 05:50 1.16x, 1.18x, 1.19x (the round's first commit 444fdb0, timed the
same way: 1.34-1.36x; with its own bench, 1.37x); at load 3.1-3.8: 1.25-1.29x (444fdb0:
1.37-1.48x). Where the rest went: judging the row (its
expectations and summary metrics on one contiguous copy of the run, |y| and finiteness
computed once: cosim/analysis/whole_run.py; in this process 1.18x -> 1.145x), Dask sizing
and serialising every row on the worker's event loop (the rows now travel as one pickle),
the workers' statistical profiler (off: no dashboard), the first task held back 10 ms by the
client's batched release of the previous stream's futures (now released after the next
graph), and one submission per chunk (one graph). Left: about 4 ms before the first task
starts, 2-3 ms after the last ends and 1 ms between tasks (Dask's own hops), and the row's
judging (about 12 % of a run).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.chdir(ROOT)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--scenario", default="dip_anfis_tuned_ic1")
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    from cosim.batch import cluster, spec, sweep
    sw = spec.from_args(a.scenario, [f"plant.m3=0.25:0.6:{a.points}"])
    jobs, blobs = sweep.plan_jobs(sw)
    # issue 27: a point against a reused run of the same scenario at the same points (a
    # Session in this process, each point's values; no row, no judging, no Dask), measured
    # in every round right after the 1-worker sweep, so a change of the machine's load
    # between rounds hits both alike
    from cosim.batch import worker
    from cosim.master import Session
    base = worker._base(jobs[0], blobs)
    overs = [base.overrides(j) for j in jobs]
    best, rows, reused = {}, {}, math.inf
    with Session(base.plan) as ses:
        ses.run()
        for _ in range(a.rounds):
            for n in (1, 2):
                with cluster.backend(workers=n) as b:
                    b.map(jobs[: 4 * n], blobs)                        # warm-up
                    t0 = time.perf_counter()
                    got = []
                    for _, r in b.stream(sweep.chunks(jobs, b.workers), blobs):
                        got += r
                    dt = time.perf_counter() - t0
                best[n] = min(best.get(n, float("inf")), dt)
                rows[n] = sorted((r["point"], r.get("plant.x[2] max_abs")) for r in got)
                if n == 1:
                    t0 = time.perf_counter()
                    for o in overs:
                        ses.run(o)
                    reused = min(reused, (time.perf_counter() - t0) / len(overs))
    same = rows[1] == rows[2]
    print(f"{a.points}-point sweep of {a.scenario} (best of {a.rounds}, load "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):")
    for n in (1, 2):
        print(f"  {n} worker{'s' if n > 1 else ' '}: {best[n]:6.2f} s  "
              f"({best[n] / a.points * 1e3:.2f} ms per point)")
    print(f"  speed-up 2 vs 1 workers: {best[1] / best[2]:.2f}x (target >= 1.7x); "
          f"same rows: {same}")
    one = best[1] / a.points
    print(f"  reused Session run at the same points: {reused * 1e3:.2f} ms -> a point on 1 "
          f"worker costs {one / reused:.2f}x (target <= 1.3x)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
