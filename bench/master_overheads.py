"""Benchmark (not a test): the master's own costs of this round, as ratios measured in one
run. Run: `make bench` (or `python bench/master_overheads.py`).

1. Per co-simulation step on a trivial FMU (tests/fmi_models/c/decay.c, hand-written: one
   state, one Euler step of a few flops), 10^6 steps, the output recorded every step: the
   kernel on a reused Session against the bare C fmi2DoStep loop (bench/dostep_loop.c) on
   the same binary, reading the output after every step. Target: <= 3x.
2. Session.advance(1 ms) on CS fmus/trlm.fmu (10 s), per call, against the kernel's whole
   run per step. Target: <= 3 us per call.
3. An algebraic loop of two CS FMUs (tests/master_models affine blocks, y = a u + b v + c)
   against the same pair wired without the loop, per communication step. Target: the loop
   adds <= 2 us per step.

The machine is shared: every number is the best of REPEAT interleaved rounds.

Measured 2026-12-16 21:12 UTC on the 2-core machine, quiet, best of 5 (with the kernel's
co-simulation-only loop, kernel.c cs_only):
  trivial CS FMU: master 0.022 us/step, bare C loop reading the output 0.008 us -> 2.8x
      (3.2x before cs_only; 12x before this round)
  CS trlm: whole run 1.50 us/step; Session.advance(1 ms) 2.11 us/call (1.40x)
  two affine CS FMUs: 0.32 us/step without the loop, the loop adds 0.42 us/step
The same commit at 21:25 on a slower moment of the host: trivial 4.2x (0.040 / 0.010 us),
advance 4.12 us (whole run 2.73 us/step, 1.51x), the loop adds 0.62 us/step.

Measured 2026-12-23 15:23 UTC, a fresh 2-core machine, quiet (nothing else running), best
of 5, with the loop Jacobian from directional derivatives:
  trivial CS FMU: master 0.016 us/step, bare C loop reading the output 0.007 us -> 2.41x
  CS trlm: whole run 1.02 us/step; Session.advance(1 ms) 1.44 us/call (1.41x)
  two affine CS FMUs: 0.19 us/step without the loop, the loop adds 0.15 us/step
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

from fmpy import extract, read_model_description  # noqa: E402

from cosim.master import Session, load_plan  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from kernel_speed import timed  # noqa: E402  (the same timing helpers as the other bench)
from kernel_speed import rounds as _rounds  # noqa: E402

REPEAT = 5


def rounds(contenders: dict, n=REPEAT) -> dict:
    return _rounds(contenders, n)


def scenario(tmp: Path, name: str, body: str) -> Path:
    p = tmp / f"{name}.yaml"
    p.write_text(f"name: {name}\n" + textwrap.dedent(body))
    return p


def trivial(tmp: Path):
    from tests.fmi_models.c_fmu import build_c_fmu
    fmu = build_c_fmu("decay")
    n, h = 1_000_000, 1e-5
    plan = load_plan(scenario(tmp, "trivial_cs", f"""
        stop_time: {n * h:.1f}
        step: {h:.1e}
        components:
          p: {{fmu: {fmu}, interface: co-simulation}}
        record: [p.y]
        """))
    ses = Session(plan)
    ses.run()
    md = read_model_description(str(fmu))
    unz = Path(extract(str(fmu), unzipdir=str(tmp / "decay")))
    lib = unz / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    exe = tmp / "dostep_loop"
    subprocess.run(["gcc", "-O2", "-o", str(exe), str(ROOT / "bench" / "dostep_loop.c"),
                    "-ldl"], check=True)
    args = [str(exe), str(lib), md.guid, (unz / "resources").as_uri(), str(n), repr(h), "",
            "0"]
    read = {}

    def bare():
        out = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
        read["t"] = min(read.get("t", 1e9), float(out[1]))
        return float(out[0])

    b = rounds({"ours": lambda: timed(ses.run), "bare": bare})
    ses.close()
    us = {k: 1e6 * v / n for k, v in b.items()}
    r_us = 1e6 * read["t"] / n
    print(f"trivial CS FMU (tests/fmi_models/c/decay.c), {n} steps, y recorded every step:")
    print(f"  master, kernel Session : {us['ours']:.3f} us/step")
    print(f"  bare C loop            : {us['bare']:.3f} us/step; reading y too {r_us:.3f} us "
          f"-> ratio {us['ours'] / r_us:.2f} (target <= 3)")
    return us["ours"] / r_us


def advance(tmp: Path):
    plan = load_plan(scenario(tmp, "trlm_adv", f"""
        stop_time: 10
        step: 1.0e-3
        components:
          plant: {{fmu: {ROOT / "fmus" / "trlm.fmu"}, interface: co-simulation,
                   start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        record: [plant.x]
        """))
    ses = Session(plan)
    ses.run()

    def stepped():
        ses.start()
        adv = ses.advance
        t0 = time.perf_counter()
        while not ses.done:
            adv(1e-3)
        return time.perf_counter() - t0

    b = rounds({"run": lambda: timed(ses.run), "advance": stepped})
    ses.close()
    n = 10_000
    print("CS trlm, 10 s at 1 ms:")
    print(f"  whole run (kernel)     : {1e6 * b['run'] / n:.2f} us/step")
    print(f"  Session.advance(1 ms)  : {1e6 * b['advance'] / n:.2f} us/call (target <= 3) -> "
          f"{b['advance'] / b['run']:.2f}x the whole run")
    return 1e6 * b["advance"] / n


def loop(tmp: Path):
    from tests.master_models import build
    aff = build("affine")
    body = """
        stop_time: 10
        step: 1.0e-3
        components:
          a: {{fmu: {aff}, interface: co-simulation, start: {{a: 0.5, c: 1.0}}}}
          b: {{fmu: {aff}, interface: co-simulation, start: {{a: 0.8, b: 1.0}}}}
        signals:
          r: {{sine: {{amplitude: 1, frequency: 1}}}}
        connections: [{cons}]
        record: [a.y, b.y]
        """
    with_loop = load_plan(scenario(tmp, "aff_loop", body.format(
        aff=aff, cons="b.y -> a.u, a.y -> b.u, r -> b.v")))
    no_loop = load_plan(scenario(tmp, "aff_chain", body.format(
        aff=aff, cons="a.y -> b.u, r -> b.v")))
    s1, s0 = Session(with_loop), Session(no_loop)
    r1 = s1.run()
    s0.run()
    assert r1.stats["engine"] == "c", r1.stats["engine_note"]
    b = rounds({"loop": lambda: timed(s1.run), "chain": lambda: timed(s0.run)})
    s1.close(), s0.close()
    n = 10_000
    add = 1e6 * (b["loop"] - b["chain"]) / n
    print("two affine CS FMUs, 10 s at 1 ms:")
    print(f"  without a loop         : {1e6 * b['chain'] / n:.2f} us/step")
    print(f"  with the algebraic loop: {1e6 * b['loop'] / n:.2f} us/step -> the loop adds "
          f"{add:.2f} us/step (target <= 2; {r1.stats['loops']['evaluations'] / n:.1f} "
          "evaluations per step)")
    return add


def main():
    if not (ROOT / "fmus" / "trlm.fmu").exists():
        sys.exit("fmus/trlm.fmu missing: run `make fmus` (or `make bench`, which builds it)")
    tmp = Path(tempfile.mkdtemp(prefix="cosim_bench_"))
    try:
        print(f"best of {REPEAT} interleaved rounds each\n")
        trivial(tmp)
        advance(tmp)
        loop(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
