"""Limits (issue 13): alias expansion, signal breakpoints, memory before the run."""
from __future__ import annotations

import math
import time

import pytest

from cosim.scenario import ScenarioError
from cosim.scenario.signals import Square
from cosim.scenario.yamlnodes import MAX_VALUES, load_yaml


def _bomb(levels):
    text = 'a0: &a0 ["x","x","x","x","x","x","x","x","x"]\n'
    for i in range(1, levels):
        text += f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]\n"
    return text


def test_alias_bomb_fails_fast():
    text = _bomb(9)                                  # 9^9 = 387 million strings, ~300 bytes
    assert len(text) < 450
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match="expands to more than"):
        load_yaml(text, "b.yaml")
    assert time.perf_counter() - t0 < 5.0


def test_modest_aliases_still_work():
    doc = load_yaml(_bomb(3), "b.yaml")              # 729 values: a legitimate reuse
    assert len(doc["a2"]) == 9 and doc["a2"][0][0] == ["x"] * 9
    assert 9 ** 3 < MAX_VALUES


def test_square_breakpoint_lookup_is_logarithmic():
    """left() at every one of 20000 breakpoints: a bisection each, not a set per call."""
    s = Square("s", "", 0.0, 1.0, 1e-4, horizon=1.0)
    assert len(s.breakpoints) == 20001
    t0 = time.perf_counter()
    lefts = [s.left(b)[0] for b in s.breakpoints]
    assert time.perf_counter() - t0 < 2.0            # was ~27 s for 10000 events
    # and right: high first, so the limit from the left is high at a falling edge (k + duty)
    # and low at a rising one (k * period)
    assert lefts[1] == 1.0 and lefts[2] == 0.0
    mid = s.breakpoints[10000]
    assert s.is_breakpoint(mid) and not s.is_breakpoint(mid + 1e-9)


def test_memory_estimate_refuses_before_allocating(tmp_path):
    from cosim.master import load_plan
    from tests.master_models import build
    p = tmp_path / "big.yaml"
    p.write_text(f"name: big\nstop_time: 49000\nstep: 1.0e-3\ncomponents:\n"
                 f"  plant: {{fmu: {build('lag')}, interface: co-simulation}}\n")
    with pytest.raises(ScenarioError, match=r"big.yaml:2: stop_time 49000 s would need about "
                       r"[0-9.]+ GB"):
        load_plan(p)
    p.write_text(p.read_text().replace("49000", "100"))
    assert math.isclose(load_plan(p).scenario.stop_time, 100)
