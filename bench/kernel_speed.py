"""Benchmark (not a test): the compiled kernel and instance reuse, as ratios to peers measured
in the same process. Run: `make bench`.

1. dip_anfis_tuned_ic3 (6 s, two ME FMUs, CVODE BDF) run after run on one reused instance
   (cosim.master.Session, kernel) against the Python path (a fresh `run_plan(engine=
   "python")`, as every run cost before, and a Python-engine Session). Target >= 10x,
   <= 2 ms per run.
2. CS fmus/trlm.fmu, 10 s at 1 ms, every step recorded (6 outputs): the master on a reused
   instance against a bare C loop of fmi2DoStep (bench/dostep_loop.c, compiled here) and
   against fmpy.simulate_fmu (fresh as usually called, and with fmpy's own instance reuse:
   unzipped once, `fmu_instance`, reset). Targets: <= 2x the C loop, <= 0.3x fmpy.
3. lqi_120deg (10 s) against real time, on a reused instance and fresh (run_plan with the
   plan loaded; instantiation included). Target >= 1000x.

The machine is shared: every number is the best of REPEAT interleaved rounds (each round
runs every contender once in turn), so load spikes hit all contenders alike.

Measured 2026-12-14 19:02 UTC on the 2-core machine (other engineers' jobs running, a
quieter moment), best of 7 interleaved rounds:
  DIP: kernel Session 1.56 ms/run; Python fresh run 42.9 ms (27x), Python Session 42.4 ms
       (27x). Under heavy load earlier: 1.56-1.65 ms against 84-110 ms (52-69x).
  CS trlm: kernel Session 1.03 us/step; bare C doStep loop 0.86 us/step (ratio 1.19), with
           the outputs read 0.92 us (1.12); fmpy fresh 8.26 us/step (0.12), fmpy reusing its
           instance 7.71 us/step (0.13); our fresh run_plan 1.22 us/step. Under heavy load
           the ratio to the C loop spread 1.06-2.15 (timed inside a Session run, the
           kernel's C loop took the bare loop's time and Python 3 % on top).
  lqi_120deg: Session 1.50 ms -> 6700x real time; fresh run_plan 2.36 ms -> 4200x
           (under heavy load: 5300-6100x reused, 1160-4300x fresh)
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu  # noqa: E402

from cosim.master import Session, load_plan, run_plan  # noqa: E402

REPEAT = 7
STOP, STEP = 10.0, 1e-3
X0 = {"th1": 0.175, "th2": 0.25, "th3": 0.275}


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def rounds(contenders: dict, n=REPEAT) -> dict:
    """Best time of each contender over n interleaved rounds."""
    best = {k: float("inf") for k in contenders}
    for _ in range(n):
        for k, fn in contenders.items():
            best[k] = min(best[k], fn())
    return best


def dip():
    plan = load_plan(ROOT / "scenarios" / "dip_anfis_tuned_ic3.yaml")
    fast, slow = Session(plan), Session(plan, engine="python")
    fast.run(), slow.run()
    b = rounds({"c": lambda: min(timed(fast.run) for _ in range(5)),
                "py_fresh": lambda: timed(lambda: run_plan(plan, progress=False,
                                                            engine="python")),
                "py_session": lambda: timed(slow.run)})
    print("dip_anfis_tuned_ic3 (6 s) run after run:")
    print(f"  kernel, reused instances : {1e3 * b['c']:.2f} ms/run (target <= 2 ms)")
    print(f"  Python path, fresh run   : {1e3 * b['py_fresh']:.1f} ms -> "
          f"{b['py_fresh'] / b['c']:.0f}x faster (target >= 10x)")
    print(f"  Python engine, reused    : {1e3 * b['py_session']:.1f} ms -> "
          f"{b['py_session'] / b['c']:.0f}x")
    fast.close(), slow.close()


def driver(tmp: Path) -> Path:
    exe = tmp / "dostep_loop"
    subprocess.run(["gcc", "-O2", "-o", str(exe), str(ROOT / "bench" / "dostep_loop.c"),
                    "-ldl"], check=True)
    return exe


def trlm_cs(tmp: Path):
    fmu = ROOT / "fmus" / "trlm.fmu"
    sc = tmp / "trlm_cs_bench.yaml"
    sc.write_text(textwrap.dedent(f"""
        name: trlm_cs_bench
        stop_time: {STOP}
        step: {STEP}
        components:
          plant: {{fmu: {fmu}, interface: co-simulation, start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        record: [plant.x]
        """))
    plan = load_plan(sc)
    ses = Session(plan)
    ses.run()
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [f"x[{i}]" for i in range(1, 7)]
    unz = Path(extract(str(fmu), unzipdir=str(tmp / "trlm")))
    lib = unz / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    exe = driver(tmp)
    args = [str(exe), str(lib), md.guid, (unz / "resources").as_uri(), str(round(STOP / STEP)),
            repr(STEP), ",".join(f"{vr[k]}={x!r}" for k, x in X0.items()),
            ",".join(str(vr[o]) for o in outputs)]
    c_loop = {}

    def bare():
        out = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
        c_loop["read"] = min(c_loop.get("read", 1e9), float(out[1]))
        return float(out[0])

    inst = instantiate_fmu(str(unz), md, "CoSimulation")

    def fmpy_reused():
        inst.reset()
        return timed(lambda: simulate_fmu(str(unz), fmi_type="CoSimulation", stop_time=STOP,
                                          output_interval=STEP, start_values=X0,
                                          output=outputs, model_description=md,
                                          fmu_instance=inst, terminate=False))

    # the C driver takes the best of 3 loops per call: ours too (same number of samples)
    b = rounds({"ours": lambda: min(timed(ses.run) for _ in range(3)), "bare": bare,
                "ours_fresh": lambda: timed(lambda: run_plan(plan, progress=False)),
                "fmpy": lambda: timed(lambda: simulate_fmu(
                    str(fmu), fmi_type="CoSimulation", stop_time=STOP, output_interval=STEP,
                    start_values=X0, output=outputs)),
                "fmpy_reused": fmpy_reused})
    inst.freeInstance()
    ses.close()
    n = round(STOP / STEP)
    us = {k: 1e6 * v / n for k, v in b.items()}
    print(f"CS trlm, {STOP:g} s at {STEP:g} s ({n} steps, 6 outputs recorded per step):")
    print(f"  master, reused instance  : {us['ours']:.2f} us/step")
    print(f"  bare C fmi2DoStep loop   : {us['bare']:.2f} us/step -> ratio "
          f"{b['ours'] / b['bare']:.2f} (target <= 2); with outputs read "
          f"{1e6 * c_loop['read'] / n:.2f} us -> {b['ours'] / c_loop['read']:.2f}")
    print(f"  fmpy.simulate_fmu        : {us['fmpy']:.2f} us/step -> ratio "
          f"{b['ours'] / b['fmpy']:.2f} (target <= 0.3)")
    print(f"  fmpy reusing its instance: {us['fmpy_reused']:.2f} us/step -> ratio "
          f"{b['ours'] / b['fmpy_reused']:.2f}")
    print(f"  master, fresh run_plan   : {us['ours_fresh']:.2f} us/step")


def lqi():
    plan = load_plan(ROOT / "scenarios" / "lqi_120deg.yaml")
    ses = Session(plan)
    ses.run()
    b = rounds({"session": lambda: timed(ses.run),
                "fresh": lambda: timed(lambda: run_plan(plan, progress=False))})
    ses.close()
    stop = plan.scenario.stop_time
    print(f"lqi_120deg ({stop:g} s, coaxial plant + LQI, CVODE BDF):")
    print(f"  reused instances : {1e3 * b['session']:.2f} ms -> {stop / b['session']:.0f}x "
          "real time (target >= 1000x)")
    print(f"  fresh run_plan   : {1e3 * b['fresh']:.2f} ms -> {stop / b['fresh']:.0f}x")


def main():
    for f in ("trlm", "dip_payload", "dip_payload_anfis_tuned", "coaxial_arm",
              "coaxial_arm_lqi"):
        if not (ROOT / "fmus" / f"{f}.fmu").exists():
            sys.exit(f"fmus/{f}.fmu missing: run `make fmus` (or `make bench`, which builds it)")
    if shutil.which("gcc") is None:
        sys.exit("gcc is needed for the bare C driver")
    tmp = Path(tempfile.mkdtemp(prefix="cosim_bench_"))
    try:
        print(f"best of {REPEAT} interleaved rounds each\n")
        dip()
        trlm_cs(tmp)
        lqi()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
