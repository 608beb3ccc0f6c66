"""Property: the scenario loader, fed any YAML tree, returns a plan or raises ScenarioError
(one line, file:line) — never another exception, never a hang (issue 13).

Two kinds of input: random trees under the scenario's own keys (deep, odd scalars, NaN,
huge numbers, unicode), and a valid scenario with one subtree replaced by a random one, which
reaches the checks after the first mistake (resolution against real FMUs included)."""
from __future__ import annotations

import math

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.master import load_plan
from cosim.scenario import ScenarioError
from cosim.scenario.schema import TOP_KEYS, parse
from tests.master_models import build

KEYS = sorted(TOP_KEYS) + ["fmu", "interface", "parameters", "start", "step", "at", "set",
                           "metric", "signal", "signals", "below", "above", "between", "is",
                           "window", "reference", "square", "period", "table", "points",
                           "file", "unit", "value", "rtol", "method", "max_step", "plant",
                           "ctrl", "x", "u[1]", "K[1,2]"]
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(KEYS),
    st.text(max_size=30), st.sampled_from(["plant.x -> ctrl.x", "ctrl.u[1]", "..", "deg",
                                           "model-exchange", "co-simulation", "1e-300"]))
TREES = st.recursive(SCALARS, lambda kids: st.one_of(
    st.lists(kids, max_size=5),
    st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=10)), kids, max_size=6)),
    max_leaves=40)
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


def _loads_or_refuses(text, path=None):
    try:
        if path is None:
            parse(text, "h.yaml", stem="h")
        else:
            path.write_text(text)
            load_plan(path)
    except ScenarioError as e:
        msg = str(e)
        assert "\n" not in msg and msg.startswith(("h.yaml:", str(path))), msg


@SETTINGS
@given(st.dictionaries(st.sampled_from(sorted(TOP_KEYS)), TREES, max_size=8))
def test_random_trees_under_scenario_keys(doc):
    _loads_or_refuses(yaml.safe_dump(doc, allow_unicode=True))


@SETTINGS
@given(TREES)
def test_any_yaml_document(doc):
    _loads_or_refuses(yaml.safe_dump(doc, allow_unicode=True))


def _valid():
    return {"name": "h", "stop_time": 1, "step": 0.01,
            "components": {"plant": {"fmu": str(build("lag"))}, "ctrl": {"fmu": str(build("gain"))}},
            "signals": {"ref": {"step": {"at": 0.5, "after": 10}, "unit": "deg"}},
            "connections": ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"],
            "events": [{"at": 0.5, "set": {"plant.k": 3.0}}],
            "record": ["plant.x", "ctrl.u"],
            "expect": [{"metric": "max_abs", "signal": "ctrl.u", "below": 5, "claim": "bounded"}]}


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


@SETTINGS
@given(st.data())
def test_valid_scenario_with_one_subtree_replaced(tmp_path_factory, data):
    doc = _valid()
    paths = [p for p in _paths(doc) if p]
    where = data.draw(st.sampled_from(paths))
    new = data.draw(TREES)
    node = doc
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = new
    text = yaml.safe_dump(doc, allow_unicode=True)
    _loads_or_refuses(text, tmp_path_factory.mktemp("h") / "h.yaml")


def test_the_valid_scenario_loads(tmp_path):
    p = tmp_path / "h.yaml"
    p.write_text(yaml.safe_dump(_valid()))
    plan = load_plan(p)
    assert math.isclose(plan.scenario.stop_time, 1.0) and set(plan.components) == {"plant", "ctrl"}
