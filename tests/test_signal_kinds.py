"""cosim.scenario.signal_kinds, the one registry of signal kinds: its kernel codes are the C
enum of cosim/master/kernel.c (read from the C source), every kind reads into a class it
declares, a kind declared discrete takes only its levels (sampled), a continuous one takes
more values than levels, and the settings a sweep may set are settings of the kind."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from cosim.batch import overrides
from cosim.scenario import signal_kinds as K
from cosim.scenario.schema import parse_doc
from cosim.scenario.yamlnodes import load_yaml

ROOT = Path(__file__).resolve().parents[1]
KERNEL_C = ROOT / "cosim" / "master" / "kernel.c"

# one signal of each kind, as a scenario file writes it
EXAMPLES = {
    "constant": "2.5",
    "step": "{at: 1, before: 0, after: 2}",
    "pulse": "{low: 0, high: 3, start: 1, stop: 2}",
    "square": "{low: -1, high: 1, period: 0.5, duty: 0.3, start: 0.2}",
    "ramp": "{start: 0.5, stop: 2.5, from: 1, to: 4}",
    "sine": "{amplitude: 2, frequency: 1.5, phase: 0.1, offset: 1}",
    "steps": "[[0, 1], [1, 2], [2.5, -1]]",
    "table": "{points: [[0, 0], [1, 2], [3, 1]]}",
    "table_hold": "{points: [[0, 0], [1, 2], [3, 1]], interpolation: hold}",
}


def _c_enum(text: str, first: str) -> dict[str, int]:
    """The enum whose first item is `first`, with C's implicit values."""
    body = re.search(r"enum\s*\{([^}]*\b" + first + r"\b[^}]*)\}", text).group(1)
    out, value = {}, -1
    for item in re.sub(r"/\*.*?\*/", "", body, flags=re.S).split(","):
        name, _, given = item.strip().partition("=")
        if name.strip():
            value = int(given) if given.strip() else value + 1
            out[name.strip()] = value
    return out


def test_the_kernel_codes_are_the_c_enum_and_each_has_its_case():
    src = KERNEL_C.read_text()
    assert _c_enum(src, "S_PWC") == K.KERNEL_CODES
    for name in K.KERNEL_CODES:
        assert re.search(rf"case\s+{name}\s*:", src), f"kernel.c evaluates no {name}"


def _signal(kind: str):
    yaml_kind = kind.removesuffix("_hold")
    spec = EXAMPLES[kind] if kind == "constant" else f"{{{yaml_kind}: {EXAMPLES[kind]}}}"
    text = (f"name: s\nstop_time: 4\nstep: 0.01\ncomponents: {{p: {{fmu: p.fmu}}}}\n"
            f"signals:\n  r: {spec}\n")
    return parse_doc(load_yaml(text, "s.yaml"), "s.yaml", None).signals["r"]


def test_every_kind_is_in_the_examples():
    assert {k.removesuffix("_hold") for k in EXAMPLES} == set(K.KINDS)


@pytest.mark.parametrize("kind", sorted(EXAMPLES))
def test_each_kind_reads_into_a_class_it_declares_with_its_discreteness_and_encoding(kind):
    s = _signal(kind)
    assert type(s) in K.KINDS[kind.removesuffix("_hold")].makes
    times = np.linspace(0, 4, 4001)
    values = np.array([np.atleast_1d(s(t)) for t in times])
    distinct = {tuple(v) for v in values}
    if K.discrete(s):
        levels = {tuple(v) for v in s.levels()}
        assert distinct <= levels                  # only its levels, sampled densely
    else:
        assert s.levels() is None and len(distinct) > 100     # a continuum
    code, fields = K.kernel_encoding(s)
    assert code in K.KERNEL_CODES.values() and set(fields) <= {"n", "t", "v", "a", "b", "p",
                                                               "bp", "nbp"}


def test_discrete_is_what_a_discrete_input_accepts():
    """The sampled check above, stated per kind as a user reads it."""
    assert {k for k in EXAMPLES if K.discrete(_signal(k))} == {
        "constant", "step", "pulse", "square", "steps", "table_hold"}


def test_a_sweep_sets_only_settings_the_kind_has():
    assert set(overrides.SIGNAL_SETTINGS) == {"constant", "step", "pulse", "square", "ramp",
                                              "sine"}
    for name, settings in overrides.SIGNAL_SETTINGS.items():
        k = K.KINDS[name]
        assert set(settings) <= set(k.args or ("value",)) and set(k.seconds) <= set(settings)


def test_a_class_the_kernel_does_not_know_has_no_encoding():
    class Mine(K.sig.Ramp):          # a subclass may evaluate otherwise: not the kernel's
        pass
    s = Mine("m", "", 0.0, 1.0, 0.0, 1.0)
    assert K.kernel_encoding(s) is None and K.discrete(s) is False
