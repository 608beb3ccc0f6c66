"""Small test declarations for the master (events with analytic times, simple linear loops).

`build(name)` builds one of them into build/master-test-fmus/ (skipped when up to date).
"""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "build" / "master-test-fmus"


def systems():
    from . import bouncing_ball, first_order, loops, timed_kick, two_mass
    return {"bouncing_ball": bouncing_ball.model, "timed_kick": timed_kick.model,
            "lag": first_order.plant, "gain": first_order.gain,
            "passthrough": first_order.gain_loop, "affine": loops.affine,
            "sine_block": loops.sine_block, "lag_d": loops.lag_d,
            "mass_a": two_mass.mass_a, "mass_b": two_mass.mass_b}


_built: dict[str, Path] = {}


def build(name: str) -> Path:
    if name not in _built:
        from cosim.fmi import build_fmu
        _built[name] = build_fmu(systems()[name](), OUT)
    return _built[name]
