"""Evaluation order from connections and direct feedthrough (cosim.master.graph)."""
from __future__ import annotations

from dataclasses import dataclass

import pytest

from cosim.master.graph import schedule


@dataclass
class L:
    src_comp: str | None
    src_vr: int | None
    dst_comp: str
    dst_vr: int
    line: int = 0


def order(actions):
    return [(a.kind, a.comp, tuple(sorted(a.vrs))) for a in actions]


def test_plant_controller_loop_is_ordered_by_feedthrough():
    # plant y(vr 10) depends on states only; ctrl u(vr 20) depends on its input x(vr 1)
    links = [L("plant", 10, "ctrl", 1), L("ctrl", 20, "plant", 2), L(None, None, "ctrl", 3)]
    ft = {("plant", 10): set(), ("ctrl", 20): {1, 3}}
    acts = order(schedule(links, ft))
    assert acts.index(("get", "plant", (10,))) < acts.index(("set", "ctrl", (1, 3)))
    assert acts.index(("set", "ctrl", (1, 3))) < acts.index(("get", "ctrl", (20,)))
    assert acts[-1] == ("set", "plant", (2,))


def test_loop_through_feedthrough_is_one_loop_action():
    """a.out depends on a.in, b.out on b.in, and they feed each other: one loop action
    holding both sets and both gets, its nodes in cycle order; a reader outside comes after."""
    links = [L("a", 10, "b", 1, line=7), L("b", 20, "a", 2, line=8), L("a", 10, "c", 5)]
    ft = {("a", 10): {2}, ("b", 20): {1}}
    acts = schedule(links, ft)
    kinds = [a.kind for a in acts]
    assert kinds.count("loop") == 1
    loop = acts[kinds.index("loop")]
    assert order(loop.members) == [("set", "a", (2,)), ("set", "b", (1,)),
                                   ("get", "a", (10,)), ("get", "b", (20,))]
    assert len(loop.nodes) == 4 and set(loop.nodes) == {
        ("in", "a", 2), ("out", "a", 10), ("in", "b", 1), ("out", "b", 20)}
    # the cycle is in dependency order: each node depends on the one before it
    cyc = loop.nodes + loop.nodes[:1]
    deps = {("out", "a", 10): ("in", "a", 2), ("in", "b", 1): ("out", "a", 10),
            ("out", "b", 20): ("in", "b", 1), ("in", "a", 2): ("out", "b", 20)}
    assert all(deps[cyc[i + 1]] == cyc[i] for i in range(4))
    assert order(acts[kinds.index("loop") + 1:]) == [("set", "c", (5,))]


def test_no_loop_at_variable_level_although_components_form_a_cycle():
    # a.y1 -> b.u1 (feeds b.y2), b.y2 -> a.u2, but a.y1 does not depend on a.u2
    links = [L("a", 11, "b", 1), L("b", 22, "a", 2)]
    ft = {("a", 11): set(), ("b", 22): {1}}
    acts = order(schedule(links, ft))
    assert acts == [("get", "a", (11,)), ("set", "b", (1,)), ("get", "b", (22,)),
                    ("set", "a", (2,))]


def test_missing_dependencies_mean_all_inputs():
    links = [L("a", 10, "b", 1), L("b", 20, "a", 2)]
    acts = schedule(links, {("a", 10): None, ("b", 20): None})
    assert [a.kind for a in acts] == ["loop"]
