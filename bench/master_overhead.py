"""Benchmark (not a test): the master's cost per communication step against fmpy's.

1. The same co-simulation FMU (fmus/trlm.fmu, free response) over 10 s at 1 ms, every step
   recorded: fmpy.simulate_fmu vs cosim.master. Target: our time per step <= fmpy's.
2. scenarios/lqi_120deg.yaml as a whole (two ME FMUs, one stiff coupled ODE, CVODE BDF)
   against real time, as committed (10 ms samples) and with every 1 ms step recorded.
   Target: at least 50x faster than real time.

Best of N runs, each timed from the FMU file to the recorded arrays (extraction,
instantiation and initialisation included on both sides). Run: `make bench`.

Measured on the 2-core CI machine, 2026-12-12, with other jobs running (load ~2.5-3.8):
  CS trlm 10 s at 1 ms: fmpy 8-15 us/step, ours 4.7-8 us/step, ratio 0.40-0.99 (mostly ~0.6)
  lqi_120deg as committed (10 ms samples): 96x-300x real time; with 1 ms samples 21x-62x
"""
from __future__ import annotations

import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmpy import simulate_fmu  # noqa: E402

from cosim.runner import run_scenario  # noqa: E402
from cosim.master.component import cleanup_extracted  # noqa: E402


def ours(path):
    """One run, with the FMU extracted afresh (as fmpy does on every call)."""
    cleanup_extracted()
    return run_scenario(path, progress=False, analyse=False)

REPEAT = 5
STOP, STEP = 10.0, 1e-3
X0 = {"th1": 0.175, "th2": 0.25, "th3": 0.275}


def best(fn, n=REPEAT):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    fmu = ROOT / "fmus" / "trlm.fmu"
    lqi = ROOT / "scenarios" / "lqi_120deg.yaml"
    for f in (fmu, lqi):
        if not f.exists():
            sys.exit(f"{f} missing: run `make fmus` (or `make bench`, which builds it)")
    tmp = Path(tempfile.mkdtemp(prefix="cosim_bench_"))
    sc = tmp / "trlm_cs_bench.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: trlm_cs_bench
        stop_time: {STOP}
        step: {STEP}
        components:
          plant: {{fmu: {fmu}, interface: co-simulation, start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        record: [plant.x]
        """))
    outputs = [f"x[{i}]" for i in range(1, 7)]
    # interleaved, best of REPEAT each: the machine's load varies during a run
    t_fmpy = t_ours = float("inf")
    for _ in range(REPEAT):
        t_fmpy = min(t_fmpy, best(lambda: simulate_fmu(
            str(fmu), fmi_type="CoSimulation", stop_time=STOP, output_interval=STEP,
            start_values=X0, output=outputs), 1))
        t_ours = min(t_ours, best(lambda: ours(sc), 1))
    n = round(STOP / STEP)
    print(f"CS FMU trlm, {STOP:g} s at {STEP:g} s ({n} steps, 6 outputs recorded):")
    print(f"  fmpy.simulate_fmu : {t_fmpy:.3f} s  ({1e6 * t_fmpy / n:.1f} us/step)")
    print(f"  cosim.master      : {t_ours:.3f} s  ({1e6 * t_ours / n:.1f} us/step)")
    print(f"  ratio ours/fmpy   : {t_ours / t_fmpy:.2f}  (target <= 1)")

    t_lqi = best(lambda: ours(lqi))
    fine = tmp / "lqi_120deg_1ms.yaml"
    fine.write_text(lqi.read_text().replace("record_step: 1.0e-2", "record_step: 1.0e-3")
                    .replace("name: lqi_120deg", "name: lqi_120deg_1ms"))
    t_fine = best(lambda: ours(fine))
    print("lqi_120deg (coaxial plant + continuous LQI, CVODE BDF), 10 s:")
    print(f"  10 ms samples (as committed): {t_lqi:.3f} s  -> {10 / t_lqi:.0f}x real time "
          "(target >= 50x)")
    print(f"  1 ms samples                : {t_fine:.3f} s  -> {10 / t_fine:.0f}x real time")


if __name__ == "__main__":
    main()
