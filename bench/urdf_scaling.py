"""How the cost of a URDF robot grows with its joints: from_urdf and the FMU build (C
generation and compilation) for a serial chain of n revolute joints, n = 10..200, time and
peak memory (each n in a fresh process, so peaks do not mix).

    .venv/bin/python bench/urdf_scaling.py [--n 10 20 40 80 120 200] [--no-fmu]
                                           [--platforms linux64,win64,...]

The recursive algorithms are O(n); the generated expressions should be too, so both columns
should grow about linearly (issue 28's bound: 200 joints within 60 s and 1 GB, with every
platform's binary, the default). `--platforms win64` builds that platform's alone (FMI 2.0:
one macOS brings the other, they share one universal library).

Measured 2026-12-24 on the 2 shared cores (load 1.5-2.5), every platform:

    n           10    20    40    80   120   200
    FMU build s 5.9   2.9   3.8   5.3  10.1  12.7    (n = 80: 26.1 s before, n = 200: 79.6 s)
    peak MB     172   142   202   304   321   462    (n = 200: 504 before)

"peak MB" is the largest single process; "all MB" the largest sum over this process and
the compilers running at once, which is what the bound is about. Two compiles at a time
took the 200-joint build to 12.3 s but 1.05 GB all told; build.py now runs as many as
BUILD_MEMORY allows (its source's size tells), so large robots' compile one after the other:
at load 2.9, n = 10 / 80 / 200: 8.5 / 9.9 / 25.4 s, all MB 506 / 695 / 689 (19.9 s at
load 1.7).

n = 200, one compile of each platform's library by hand (s / MB): linux64 (gcc) 4.3 / 474,
win64 4.1 / 379, darwin64 4.0 / 380, darwin-aarch64 4.7 / 467; before, when zig's clang
ignored gcc's optimize("O0") on the wiring functions and optimised them at -O2: 4.6, 30.6,
29.2 and 48.6 s. Below 16 joints (assembly.CALLS_FROM) the C is one fused expression per
function, compiled at -O2 throughout: hence the 10-joint column.
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def chain_urdf(n: int) -> str:
    """n links in series, joints alternating about y and z (a spatial chain)."""
    links = ['<link name="base"/>'] + [
        f'<link name="l{k}"><inertial><origin xyz="0 0 -0.05"/><mass value="0.5"/>'
        '<inertia ixx="2e-3" ixy="0" ixz="0" iyy="2e-3" iyz="0" izz="1e-4"/></inertial></link>'
        for k in range(n)]
    joints = [f'<joint name="j{k}" type="revolute"><parent link="{"base" if k == 0 else f"l{k - 1}"}"/>'
              f'<child link="l{k}"/><origin xyz="0 0 {0 if k == 0 else -0.1}"/>'
              f'<axis xyz="0 {1 - k % 2} {k % 2}"/>'
              '<limit lower="-3" upper="3" effort="50" velocity="3"/></joint>' for k in range(n)]
    return '<?xml version="1.0"?>\n<robot name="chain">\n' + "\n".join(links + joints) + "\n</robot>\n"


def one(n: int, fmu: bool, platforms: str | None = None) -> dict:
    sys.path.insert(0, str(ROOT))
    from cosim.fmi import build_fmu
    from cosim.modeling.multibody.urdf import from_urdf
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"chain{n}.urdf"
        p.write_text(chain_urdf(n))
        t = time.perf_counter()
        s = from_urdf(p, name=f"chain{n}")
        t_model = time.perf_counter() - t
        t_fmu = None
        tree = _TreePeak()
        if fmu:
            t = time.perf_counter()
            with tree:
                build_fmu(s, Path(d) / "fmus", force=True, platforms=platforms)
            t_fmu = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024     # MB (Linux: kB)
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"n": n, "from_urdf_s": t_model, "fmu_s": t_fmu, "peak_MB": max(peak, child),
            "tree_MB": tree.peak / 2 ** 20}


class _TreePeak:
    """The largest sum of resident sets of this process and its children (the compilers
    running at once), sampled every 20 ms: what the machine must hold, where ru_maxrss
    gives the largest single process."""

    def __init__(self):
        self.peak, self._stop = 0, None

    def __enter__(self):
        import threading
        import psutil
        me = psutil.Process()

        def sample():
            while not self._stop.is_set():
                total = 0
                for p in [me] + me.children(recursive=True):
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                self.peak = max(self.peak, total)
                self._stop.wait(0.02)
        self._stop = threading.Event()
        self._th = threading.Thread(target=sample, daemon=True)
        self._th.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._th.join()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10, 20, 40, 80, 120, 200])
    ap.add_argument("--no-fmu", action="store_true", help="time from_urdf only")
    ap.add_argument("--platforms", help="comma-separated platforms to build (default: "
                    "every platform, or COSIM_PLATFORMS)")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.platforms:
        sys.path.insert(0, str(ROOT))
        from cosim.fmi.platforms import parse_platforms
        try:
            parse_platforms(args.platforms)
        except ValueError as e:
            ap.error(str(e))
    if args.one:
        print(json.dumps(one(args.one, not args.no_fmu, args.platforms)))
        return 0
    print(f"{'n':>5} {'from_urdf s':>12} {'FMU build s':>12} {'peak MB':>9} {'all MB':>7}")
    for n in args.n:
        cmd = [sys.executable, __file__, "--one", str(n)] + (["--no-fmu"] if args.no_fmu else []) \
            + (["--platforms", args.platforms] if args.platforms else [])
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"{n:>5} failed: {r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode}")
            continue
        d = json.loads(r.stdout.strip().splitlines()[-1])
        fmu = f"{d['fmu_s']:.2f}" if d["fmu_s"] is not None else "-"
        print(f"{n:>5} {d['from_urdf_s']:>12.2f} {fmu:>12} {d['peak_MB']:>9.0f} "
              f"{d['tree_MB']:>7.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
