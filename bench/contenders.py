"""Benchmark (not a test): the master against other co-simulation engines on the same FMUs,
in one process, best of REPEAT interleaved rounds (each round runs every contender once in
turn, so a load spike hits all alike). Run: `make bench` or `python bench/contenders.py`.

Contenders: ours (the compiled kernel on a reused Session, and fresh), a bare C loop of the
same schedule (bench/net_loop.c, compiled here: the master's own get/set operations in its
order, every recorded output read each step, fmi2DoStep), Ecos (pip ecospy, stepping without
its CSV writer), libcosim (pip libcosimpy, simulate_until) and fmpy (simulate_fmu /
simulate_ssp). Cases (issue 25's table):
- trivial CS FMU (tests/fmi_models/c/decay.c, y recorded every step), us per step; its FMI
  1.0 twin decay1.c on our kernel (FMI 1.0 steps must cost what 2.0 ones do);
- CS fmus/trlm.fmu, 10 s at 1 ms, its 6 states recorded, us per step;
- dip_lqr_ic1 exported as SSP (CS form), run from the archive, ms per simulated second;
- a chain of 32 trivial FMUs (p_i.y -> p_i+1.u, every y recorded), us per step;
- a fresh run's fixed set-up: load_plan + a fresh run_plan of the trivial FMU's scenario
  minus a reused run of it;
- a sweep point (issue 27): the worker's cost per point of a 200-point sweep of
  dip_anfis_tuned_ic1 over plant.m3 (cosim.batch.worker.run_jobs in this process: one
  worker without Dask's scheduler) against reused Session runs of the same scenario at the
  same 200 points.
Slow contenders run fewer steps (per-step numbers; their cost per step does not depend on
the run's length once it is long).

Goals (issue 25, 27): trivial <= 2x bare C; 32-chain <= 2x bare C per FMU-step; FMU-bound
(trlm, DIP SSP) <= 1.2x bare C; fixed set-up <= 5 ms; FMI 1.0 step / 2.0 step <= 1.05;
sweep point <= 1.3x a reused run.

Measured 2026-12-24 03:05 UTC on the shared 2-core machine (load 7, six engineers' jobs),
best of 5, this script on the round's first commit (before) and after this round's changes:

| case | ours before | ours after | bare C | Ecos | libcosim | fmpy |
|---|---|---|---|---|---|---|
| trivial CS FMU, us/step | 0.0140 | 0.0073 | 0.0058 | 0.36 | 11.1 | 8.5 |
| CS trlm, us/step | 0.70 | 0.58 | 1.00 * | 1.11 | 9.9 | 11.1 |
| dip_lqr_ic1 SSP, ms per simulated s | 0.64 | 0.59 | 0.55 | 2.83 | 21.1 | 89 |
| chain of 32 trivial FMUs, us/step | 0.59 | 0.45 | 0.35 | 9.5 | 41.5 | - |
| fresh run's fixed set-up, ms | 54 ** | 1.3 | | | | |
| sweep point / reused run | 1.52 | 1.16 | | | | |

 * the bare loop of trlm read 0.6-1.0 us/step from run to run at this load (ratio 0.6-1.0).
** at load 2.6 the same code measured 22.9 ms (the 200 000-point grid built in Python).
Ratios after: trivial 1.27, chain 1.29, trlm 0.59, DIP SSP 1.08, FMI 1.0 / 2.0 1.04.
Threads (a Jacobi ring of 4 burn.c FMUs, 2 threads against 1) at load 7-9: 0.72-0.76x at
0.05 us a step (the rounds run serially after probing; the remaining cost is the clock and
the probes), 0.93-1.2x from 2 us to 3 ms a step: no free core to gain from.
Again at 03:17 UTC (load 6-7, after the model-description cache): trivial 1.23x, chain of 32
1.08x, trlm 0.95x, DIP SSP 1.05x, fixed set-up 0.73 ms, FMI 1.0 / 2.0 0.97, sweep point
1.20x; threads 0.75x at 0.04 us a step, 1.07-1.18x at 0.16-1.2 ms a step.
The sweep point alone (sweep_point) at 05:47 UTC, load 2.1-2.2: 1.144-1.148x after the row's
judging on whole-run rows (cosim/analysis/whole_run.py), 1.176-1.183x on 444fdb0.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from kernel_speed import timed  # noqa: E402

from cosim.master import Session, load_plan, run_plan  # noqa: E402

REPEAT = int(os.environ.get("BENCH_REPEAT", "5"))
QUICK = os.environ.get("BENCH_QUICK") == "1"     # fewer steps: a smoke run of the script
SCALE = 0.1 if QUICK else 1.0


def best3(fn):
    """The best of 3 calls: as many samples per round as the bare C driver takes. Each
    after a short sleep: the bare driver is a process just started, which the scheduler
    lets run a whole time slice; on a loaded machine a busy process is preempted every few
    ms (runs of 3-4 ms came out as 3.4, 7.5 or 11.5 ms), so ours wakes from a sleep too."""
    best = float("inf")
    for _ in range(3):
        time.sleep(0.005)
        best = min(best, timed(fn))
    return best


def woken(fn):
    """One call after a short sleep (see best3)."""
    time.sleep(0.005)
    return timed(fn)


def rounds(contenders: dict, n=REPEAT) -> dict:
    best = {k: float("inf") for k in contenders}
    for _ in range(n):
        for k, fn in contenders.items():
            best[k] = min(best[k], fn())
    return best


# -- the bare C loop of our master's own schedule ----------------------------------------------
def _driver(tmp: Path) -> Path:
    exe = tmp / "net_loop"
    if not exe.exists():
        subprocess.run(["gcc", "-O2", "-o", str(exe), str(ROOT / "bench" / "net_loop.c"),
                        "-ldl"], check=True)
    return exe


def net_plan(ses: Session, tmp: Path, name: str, n: int, h: float) -> Path:
    """net_loop.c's plan file from the master a Session ran: components, start values, the
    get/set operations in order, the recorded outputs."""
    m = ses._master
    names = list(m.comps)
    idx = {c: i for i, c in enumerate(names)}
    lines = [str(len(names))]
    for c in names:
        comp = m.comps[c]
        unzip, mi = comp._key[0], comp._key[1]
        lib = Path(unzip) / "binaries" / "linux64" / f"{mi}.so"
        starts = [(v.vr, float(x)) for v, x in ses.plan.components[c].start_values
                  if getattr(v, "type", "Real") == "Real"]
        lines.append(f"{lib} {comp.md.guid} {(Path(unzip) / 'resources').as_uri()} "
                     f"{len(starts)} " + " ".join(f"{vr} {x!r}" for vr, x in starts))
    ops, nv = [], 0
    for sp in m._op_specs:
        if sp[0] == "loop":
            raise ValueError("net_loop has no algebraic loops")
        kind, comp, vrs = sp[0], idx[sp[1]], list(sp[2])
        if kind == "get":
            ops.append(f"G {comp} {len(vrs)} {' '.join(map(str, vrs))} {sp[3]}")
            nv = max(nv, sp[3] + len(vrs))
        else:
            ops.append(f"S {comp} {len(vrs)} {' '.join(map(str, vrs))} "
                       f"{' '.join(map(str, sp[3]))} {' '.join(repr(float(g)) for g in sp[4])}")
    lines += [str(len(ops))] + ops
    groups = {}
    for r in ses.plan.record:       # Real outputs (an Integer record costs one more call)
        if r.var is not None and r.var.type == "Real":
            groups.setdefault(r.comp, []).append(r.var.vr)
    lines.append(str(len(groups)))
    lines += [f"{idx[c]} {len(v)} {' '.join(map(str, v))}" for c, v in groups.items()]
    every = max(1, round(ses.plan.scenario.record_step / h)) if getattr(
        ses.plan.scenario, "record_step", None) else 1
    lines.append(f"{max(nv, 1)} {n} {h!r} {every}")
    p = tmp / f"{name}.netplan"
    p.write_text("\n".join(lines) + "\n")
    return p


def bare(exe: Path, plan_file: Path):
    def go():
        out = subprocess.run([str(exe), str(plan_file)], check=True, capture_output=True,
                             text=True).stdout.split()
        return float(out[0])
    return go


# -- peers ----------------------------------------------------------------------------------------
def ecos_structure(models: dict, connections: list, starts: dict, h: float):
    from ecospy import EcosSimulation, EcosSimulationStructure
    ss = EcosSimulationStructure()
    for name, fmu in models.items():
        ss.add_model(name, str(fmu))
    for a, b in connections:
        ss.make_real_connection(a.replace(".", "::", 1), b.replace(".", "::", 1))
    if starts:
        ss.add_parameter_set("init", {k.replace(".", "::", 1): v for k, v in starts.items()})
    sim = EcosSimulation(structure=ss, step_size=h)
    return sim, "init" if starts else None


def ecos_steps(make, n: int):
    """Ecos: the time of n steps after init (no CSV writer)."""
    def go():
        sim, pset = make()
        sim.init(parameter_set=pset)
        time.sleep(0.005)           # woken like the others (best3)
        t0 = time.perf_counter()
        sim.step(n)
        dt = time.perf_counter() - t0
        sim.terminate()
        sim.free()
        return dt
    return go


def libcosim_run(make, n: int, h: float):
    def go():
        ex = make()
        time.sleep(0.005)
        t0 = time.perf_counter()
        assert ex.simulate_until(round(n * h * 1e9))
        return time.perf_counter() - t0
    return go


def libcosim_network(models: dict, connections: list, starts: dict, h: float):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(round(h * 1e9))
    idx, vrs = {}, {}
    for name, fmu in models.items():
        idx[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=name))
        vrs[name] = {v.name.decode(): v.reference for v in ex.slave_variables(idx[name])}

    def ref(lab):
        c, v = lab.split(".", 1)
        return idx[c], vrs[c][v]
    for a, b in connections:
        ex.connect_real_variables(*ref(a), *ref(b))
    for lab, x in starts.items():
        ex.real_initial_value(*ref(lab), float(x))
    return ex


# -- cases ----------------------------------------------------------------------------------------
def scenario(tmp: Path, name: str, body: str) -> Path:
    p = tmp / f"{name}.yaml"
    p.write_text(f"name: {name}\n" + textwrap.dedent(body))
    return p


def trivial(tmp: Path, exe: Path, row: dict):
    from fmpy import simulate_fmu
    from tests.fmi_models.c_fmu import build_c_fmu
    fmu, fmu1 = build_c_fmu("decay"), build_c_fmu("decay1")
    n, n_slow, h = int(200_000 * SCALE), int(20_000 * SCALE), 1e-5

    def sc(f, name, steps):
        return load_plan(scenario(tmp, name, f"""
            stop_time: {steps * h:.6e}
            step: {h:.6e}
            components:
              p: {{fmu: {f}, interface: co-simulation}}
            record: [p.y]
            """))
    plan, plan1 = sc(fmu, "trivial", n), sc(fmu1, "trivial1", n)
    ses, ses1 = Session(plan), Session(plan1)
    ses.run(), ses1.run()
    pf = net_plan(ses, tmp, "trivial", n, h)
    fresh_file = tmp / "trivial.yaml"
    mk_ecos = lambda: ecos_structure({"p": fmu}, [], {}, h)  # noqa: E731
    mk_cosim = lambda: libcosim_network({"p": fmu}, [], {}, h)  # noqa: E731
    b = rounds({
        "ours": lambda: best3(ses.run),
        "fmi1": lambda: best3(ses1.run),
        "fresh": lambda: best3(lambda: run_plan(load_plan(fresh_file), progress=False)),
        "bare": bare(exe, pf),
        "ecos": ecos_steps(mk_ecos, n),
        "libcosim": libcosim_run(mk_cosim, n_slow, h),
        "fmpy": lambda: woken(lambda: simulate_fmu(str(fmu), fmi_type="CoSimulation",
                                                   stop_time=n_slow * h, output_interval=h,
                                                   output=["y"])),
    })
    ses.close(), ses1.close()
    per = {k: v / (n_slow if k in ("libcosim", "fmpy") else n) for k, v in b.items()}
    row["trivial"] = per
    row["fmi1_ratio"] = b["fmi1"] / b["ours"]
    row["setup_ms"] = 1e3 * (b["fresh"] - b["ours"])


def trlm(tmp: Path, exe: Path, row: dict):
    from fmpy import simulate_fmu
    fmu = ROOT / "fmus" / "trlm.fmu"
    stop, h = 10.0 * SCALE, 1e-3
    n = round(stop / h)
    x0 = {"th1": 0.175, "th2": 0.25, "th3": 0.275}
    plan = load_plan(scenario(tmp, "trlm_cs", f"""
        stop_time: {stop:.6e}
        step: {h:.6e}
        components:
          plant: {{fmu: {fmu}, interface: co-simulation, start: {{th1: 0.175, th2: 0.25, th3: 0.275}}}}
        record: [plant.x]
        """))
    ses = Session(plan)
    ses.run()
    pf = net_plan(ses, tmp, "trlm", n, h)
    starts = {f"plant.{k}": v for k, v in x0.items()}
    b = rounds({
        "ours": lambda: best3(ses.run),
        "bare": bare(exe, pf),
        "ecos": ecos_steps(lambda: ecos_structure({"plant": fmu}, [], starts, h), n),
        "libcosim": libcosim_run(lambda: libcosim_network({"plant": fmu}, [], starts, h), n, h),
        "fmpy": lambda: woken(lambda: simulate_fmu(
            str(fmu), fmi_type="CoSimulation", stop_time=stop, output_interval=h,
            start_values=x0, output=[f"x[{i}]" for i in range(1, 7)])),
    })
    ses.close()
    row["trlm"] = {k: v / n for k, v in b.items()}


def chain(tmp: Path, exe: Path, row: dict, size=32):
    from tests.fmi_models.c_fmu import build_c_fmu
    fmu = build_c_fmu("decay")
    n, n_slow, h = int(20_000 * SCALE), int(2_000 * SCALE), 1e-4
    names = [f"p{i}" for i in range(size)]
    cons = [(f"p{i}.y", f"p{i + 1}.u") for i in range(size - 1)]
    comps = "\n".join(f"  {c}: {{fmu: {fmu}, interface: co-simulation}}" for c in names)
    plan = load_plan(scenario(tmp, f"chain{size}", f"""\
stop_time: {n * h:.6e}
step: {h:.6e}
components:
{comps}
connections: [{', '.join(f'{a} -> {b}' for a, b in cons)}]
record: [{', '.join(f'{c}.y' for c in names)}]
"""))
    ses = Session(plan)
    ses.run()
    pf = net_plan(ses, tmp, f"chain{size}", n, h)
    models = {c: fmu for c in names}
    b = rounds({
        "ours": lambda: best3(ses.run),
        "bare": bare(exe, pf),
        "ecos": ecos_steps(lambda: ecos_structure(models, cons, {}, h), n_slow),
        "libcosim": libcosim_run(lambda: libcosim_network(models, cons, {}, h), n_slow, h),
    })
    ses.close()
    row["chain"] = {k: v / (n_slow if k in ("ecos", "libcosim") else n) for k, v in b.items()}
    row["chain_size"] = size


def dip_ssp(tmp: Path, exe: Path, row: dict):
    from fmpy.ssp.simulation import simulate_ssp
    from libcosimpy.CosimExecution import CosimExecution
    from ecospy import EcosSimulation
    from cosim.ssp import export_ssp
    path, _ = export_ssp(ROOT / "scenarios" / "dip_lqr_ic1.yaml", tmp / "ssp")
    plan = load_plan(path)
    h = plan.scenario.step
    stop = plan.scenario.stop_time * (0.5 if QUICK else 1.0)
    n = round(stop / h)
    ses = Session(plan)
    ses.run()
    full = round(plan.scenario.stop_time / h)
    pf = net_plan(ses, tmp, "dip_ssp", full, h)

    def ecos():
        sim = EcosSimulation(ssp_path=str(path), step_size=h)
        sim.init()
        time.sleep(0.005)
        t0 = time.perf_counter()
        sim.step(n)
        dt = time.perf_counter() - t0
        sim.terminate()
        sim.free()
        return dt
    b = rounds({
        "ours": lambda: best3(ses.run),
        "bare": bare(exe, pf),
        "ecos": ecos,
        "libcosim": libcosim_run(lambda: CosimExecution.from_ssp_file(
            str(path), step_size=round(h * 1e9)), n, h),
        "fmpy": lambda: woken(lambda: simulate_ssp(str(path), stop_time=stop, step_size=h)),
    })
    ses.close()
    sim_s = {k: (plan.scenario.stop_time if k in ("ours", "bare") else stop) for k in b}
    row["dip"] = {k: v / sim_s[k] for k, v in b.items()}


def threads(tmp: Path, row: dict, n_fmu=4):
    """communication: {order: jacobi, threads: 2} against the same ring stepped one FMU
    after the other, for FMUs of growing work per step (tests/fmi_models/c/burn.c: `work`
    Euler substeps of about 1-2 ns each): where the threads pay."""
    from tests.fmi_models.c_fmu import build_c_fmu
    fmu = build_c_fmu("burn")
    out = {}
    for work, steps in ((1, 20_000), (100, 10_000), (1_000, 4_000), (10_000, 1_000),
                        (100_000, 100)):
        steps = max(10, int(steps * SCALE))
        ses = {}
        for th in (1, 2):
            comps = "\n".join(f"  p{i}: {{fmu: {fmu}, interface: co-simulation, "
                               f"parameters: {{work: {work}}}}}" for i in range(n_fmu))
            cons = ", ".join(f"p{i}.y -> p{(i + 1) % n_fmu}.u" for i in range(n_fmu))
            plan = load_plan(scenario(tmp, f"ring_{work}_{th}", f"""\
stop_time: {steps * 1e-3:.6e}
step: 1.0e-3
communication: {{order: jacobi, threads: {th}}}
components:
{comps}
connections: [{cons}]
record: [{', '.join(f'p{i}.y' for i in range(n_fmu))}]
"""))
            ses[th] = Session(plan)
            ses[th].run()
        a, b = ses[1].run(), ses[2].run()
        assert all(np.array_equal(a.signals[k], b.signals[k]) for k in a.signals)
        best = rounds({th: (lambda s=s: best3(s.run)) for th, s in ses.items()})
        for s in ses.values():
            s.close()
        out[work] = (best[1] / steps, best[2] / steps)
    row["threads"] = out
    row["threads_n"] = n_fmu


def sweep_point(row: dict):
    from cosim.batch import spec, sweep, worker
    points = int(200 * (0.25 if QUICK else 1))
    sw = spec.from_args("dip_anfis_tuned_ic1", [f"plant.m3=0.25:0.6:{points}"])
    jobs, blobs = sweep.plan_jobs(sw)
    worker.run_jobs(jobs[:4], blobs)              # warm: the worker's Session exists
    # the reused run of the same scenario at the same points: a Session of its own, run
    # with each point's values (what the points cost without the sweep's row and judging)
    base = worker._base(jobs[0], blobs)
    overs = [base.overrides(j) for j in jobs]
    ses = Session(base.plan)
    ses.run()

    def reused():
        t0 = time.perf_counter()
        for o in overs:
            ses.run(o)
        return (time.perf_counter() - t0) / len(overs)
    b = rounds({"sweep": lambda: timed(lambda: worker.run_jobs(jobs, blobs)) / len(jobs),
                "reused": reused})
    ses.close()
    row["sweep"] = b


def table(row: dict):
    def us(x):
        return f"{1e6 * x:.4g}"

    def ms(x):
        return f"{1e3 * x:.3g}"
    tr, tl, cb, dp = row["trivial"], row["trlm"], row["chain"], row["dip"]
    print("| case | ours | bare C | Ecos | libcosim | fmpy |")
    print("|---|---|---|---|---|---|")
    print(f"| trivial CS FMU, us/step | {us(tr['ours'])} (FMI 1.0: {us(tr['fmi1'])}) | "
          f"{us(tr['bare'])} | {us(tr['ecos'])} | {us(tr['libcosim'])} | {us(tr['fmpy'])} |")
    print(f"| CS trlm, us/step | {us(tl['ours'])} | {us(tl['bare'])} | {us(tl['ecos'])} | "
          f"{us(tl['libcosim'])} | {us(tl['fmpy'])} |")
    print(f"| dip_lqr_ic1 as SSP, ms per simulated s | {ms(dp['ours'])} | {ms(dp['bare'])} "
          f"(our order) | {ms(dp['ecos'])} | {ms(dp['libcosim'])} | {ms(dp['fmpy'])} |")
    print(f"| chain of {row['chain_size']} trivial FMUs, us/step | {us(cb['ours'])} | "
          f"{us(cb['bare'])} | {us(cb['ecos'])} | {us(cb['libcosim'])} | - |")
    sw = row["sweep"]
    goals = [
        ("trivial CS FMU vs bare C", tr["ours"] / tr["bare"], 2.0),
        (f"chain of {row['chain_size']} vs bare C, per FMU-step", cb["ours"] / cb["bare"], 2.0),
        ("CS trlm vs bare C (FMU-bound)", tl["ours"] / tl["bare"], 1.2),
        ("dip_lqr_ic1 SSP vs bare C (FMU-bound)", dp["ours"] / dp["bare"], 1.2),
        ("fresh run's fixed set-up, ms", row["setup_ms"], 5.0),
        ("FMI 1.0 step / FMI 2.0 step", row["fmi1_ratio"], 1.05),
        ("sweep point / reused run (dip_anfis_tuned_ic1)", sw["sweep"] / sw["reused"], 1.3),
    ]
    print(f"\nsweep point {1e3 * sw['sweep']:.2f} ms, reused run {1e3 * sw['reused']:.2f} ms")
    print(f"\nJacobi ring of {row['threads_n']} burn.c FMUs, threads: 2 against 1 (same bits):")
    print("| work per FMU-step | serial us/step | 2 threads us/step | speed-up |")
    print("|---|---|---|---|")
    for work, (a, b) in row["threads"].items():
        print(f"| {work} substeps | {1e6 * a:.3g} | {1e6 * b:.3g} | {a / b:.2f}x |")
    print()
    print("| goal | measured | target | met |")
    print("|---|---|---|---|")
    for name, got, want in goals:
        print(f"| {name} | {got:.2f} | <= {want:g} | {'yes' if got <= want else 'NO'} |")


def main():
    for f in ("trlm", "dip_payload", "dip_payload_lqr", "dip_payload_anfis_tuned"):
        if not (ROOT / "fmus" / f"{f}.fmu").exists():
            sys.exit(f"fmus/{f}.fmu missing: run `make fmus` (or `make bench`, which builds it)")
    if shutil.which("gcc") is None:
        sys.exit("gcc is needed for the bare C driver")
    try:
        from ecospy import EcosLib
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except (ImportError, OSError) as e:     # OSError: Ecos without the system's libtbb12
        sys.exit(f"bench/contenders.py needs the peers ecospy and libcosimpy (the `test` "
                 f"extra; Ecos also the system library libtbb12): {e}")
    log_output_level(CosimLogLevel.ERROR)
    EcosLib.set_log_level("warn")
    tmp = Path(tempfile.mkdtemp(prefix="cosim_contenders_"))
    row: dict = {}
    try:
        exe = _driver(tmp)
        load0 = os.getloadavg()[0]
        print(f"best of {REPEAT} interleaved rounds; load {load0:.1f} on {os.cpu_count()} "
              "cores at the start", flush=True)
        trivial(tmp, exe, row)
        trlm(tmp, exe, row)
        dip_ssp(tmp, exe, row)
        chain(tmp, exe, row)
        threads(tmp, row)
        sweep_point(row)
        print(f"load {os.getloadavg()[0]:.1f} at the end\n")
        table(row)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
