"""URDF robots: FMU build time, and one fmi2GetDerivatives against pinocchio's aba measured in
the same process (both called from Python on the same states; the ratio is what matters).

    .venv/bin/python bench/urdf_dynamics.py [--robots panda ur5] [--energy]

Needs `make robots` (example-robot-data). --energy also times the Lagrange route's build (slow
for 7 joints: minutes, mostly gcc on the large generated C).
"""
from __future__ import annotations

import argparse
import ctypes
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.fmi import build_fmu  # noqa: E402
from cosim.modeling.multibody.robot_data import PANDA_LOCKED, missing_reason, urdf_path  # noqa: E402
from cosim.modeling.multibody.urdf import from_urdf  # noqa: E402
from tests.fmu_me import MEDerivatives  # noqa: E402


def best_of(fn, n, repeat=5):
    """Seconds per call: the best of `repeat` loops of `n` calls."""
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t) / n)
    return best


def bench(robot: str, backend: str, out: Path):
    import pinocchio as pin
    mimic = robot.endswith("_mimic")     # the file as it is: fingers coupled by <mimic>
    robot = robot.removesuffix("_mimic")
    path = urdf_path(robot)
    locked = PANDA_LOCKED if robot == "panda" and not mimic else None
    t0 = time.perf_counter()
    sys_ = from_urdf(path, locked=locked, backend=backend,
                     name=f"{robot}{'_mimic' if mimic else ''}_{backend}")
    t1 = time.perf_counter()
    fmu = build_fmu(sys_, out, force=True)
    t2 = time.perf_counter()
    n = sys_.nu
    f = MEDerivatives(fmu)
    model = pin.buildModelFromUrdf(str(path), mimic=mimic)
    if locked:
        ids = [model.getJointId(j) for j in model.names[1:] if j.startswith("panda_finger")]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    data = model.createData()
    rng = np.random.default_rng(0)
    q, v, tau = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    # raw FMI call, as a master would make it: states already set, derivatives into a buffer
    x = np.r_[q, v]
    f(x, tau)
    # the binary's own symbol through ctypes (not fmpy's logging wrapper around it)
    raw = f.m.dll.fmi2GetDerivatives
    raw.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
    raw.restype = ctypes.c_int
    comp = ctypes.c_void_p(f.m.component)
    dx = (ctypes.c_double * (2 * n))()
    assert raw(comp, dx, 2 * n) == 0

    def fmu_call():
        raw(comp, dx, 2 * n)

    def noop_call():  # the cost of a ctypes call itself, for scale
        raw(None, None, 0)

    if mimic:   # pinocchio's aba refuses mimic joints: its crba + rnea + solve instead
        qp, vp, tp = (np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv))
        qp[:n], vp[:n], tp[:n] = q, v, tau

        def aba_call():
            M = pin.crba(model, data, qp)
            np.linalg.solve(np.triu(M) + np.triu(M, 1).T, tp - pin.rnea(model, data, qp, vp,
                                                                         np.zeros(model.nv)))
    else:
        def aba_call():
            pin.aba(model, data, q, v, tau)

    calls = 20000
    t_fmu = best_of(fmu_call, calls)
    t_aba = best_of(aba_call, calls)
    t_call = best_of(noop_call, calls)
    f.close()
    return {"robot": robot + ("_mimic" if mimic else ""), "backend": backend, "joints": n, "model_s": t1 - t0,
            "fmu_build_s": t2 - t1, "derivatives_us": t_fmu * 1e6, "aba_us": t_aba * 1e6,
            "ratio": t_fmu / t_aba, "ctypes_us": t_call * 1e6}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", nargs="*", default=["panda", "ur5", "panda_mimic"],
                    help="panda (fingers locked: 7 joints), ur5, panda_mimic (8: fingers coupled)")
    ap.add_argument("--energy", action="store_true", help="also the Lagrange route")
    args = ap.parse_args()
    if any(urdf_path(r.removesuffix("_mimic")) is None for r in args.robots):
        print(f"skipped: {missing_reason()}")
        return 0
    backends = ["recursive"] + (["energy"] if args.energy else [])
    print(f"{'robot':12} {'backend':10} {'n':>2} {'model s':>8} {'FMU build s':>11} "
          f"{'fmi2GetDerivatives us':>21} {'pinocchio aba us':>16} {'ratio':>6} "
          f"{'(ctypes call us)':>16}")
    with tempfile.TemporaryDirectory(prefix="bench_urdf_") as tmp:
        for r in args.robots:
            for b in backends:
                m = bench(r, b, Path(tmp))
                print(f"{m['robot']:12} {m['backend']:10} {m['joints']:2d} {m['model_s']:8.2f} "
                      f"{m['fmu_build_s']:11.2f} {m['derivatives_us']:21.2f} "
                      f"{m['aba_us']:16.2f} {m['ratio']:6.2f} {m['ctypes_us']:16.2f}")
    print("limits (7-joint robot): FMU build <= 120 s, derivatives <= 5x aba "
          "(panda_mimic: against pinocchio's crba + rnea + solve, its aba refuses mimic joints)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
