"""The seed plants rebuilt from multibody components equal their hand-written declarations
(tests/fixtures/*_hand.py): same interface, and M(q), f(x, u), the outputs, the
linearisation, event indicators and resets agree at random states and parameters — bit for
bit, which is what keeps the FMUs' results equal to the committed references (scenarios with
repeated impacts amplify any round-off)."""
import importlib

import numpy as np
import pytest

PLANTS = ["dip_payload", "trlm", "coaxial_arm"]


def pair(name):
    new = importlib.import_module(f"models.{name}").model()
    old = importlib.import_module(f"tests.fixtures.{name}_hand").model()
    return new, old


def names(vs):
    return [(v.name, v.unit, v.description) for v in vs]


@pytest.mark.parametrize("name", PLANTS)
def test_same_interface(name):
    new, old = pair(name)
    assert names(new.states) == names(old.states)
    assert names(new.inputs) == names(old.inputs)
    assert names(new.outputs) == names(old.outputs)
    assert new.parameters == old.parameters
    assert [(e.name, e.direction) for e in new.events] == [(e.name, e.direction)
                                                           for e in old.events]


def _states(sys_, rng, n=50):
    for _ in range(n):
        x = rng.uniform(-2.0, 2.0, sys_.nx)
        yield x, rng.uniform(-5, 5, sys_.nu)


@pytest.mark.parametrize("name", PLANTS)
def test_same_equations_to_round_off(name):
    new, old = pair(name)
    rng = np.random.default_rng(2017)
    nq = new.extras["mass_matrix"].size1_in(0)
    for x, u in _states(new, rng):
        # random parameters within their bounds, tunable or not (stress every term)
        p = old.p0 * rng.uniform(0.5, 1.5, old.np)
        same = np.testing.assert_array_equal
        same(np.asarray(new.extras["mass_matrix"](x[:nq], p)),
             np.asarray(old.extras["mass_matrix"](x[:nq], p)))
        same(new.rhs(x, u, p), old.rhs(x, u, p))
        same(new.output(x, u, p), old.output(x, u, p))
        for a, b in zip(new.linearize(x, u, p), old.linearize(x, u, p)):
            same(a, b)
        if new.z is not None:
            same(np.asarray(new.z(x, u, p)), np.asarray(old.z(x, u, p)))
            for rn, ro in zip(new.reset, old.reset):
                same(np.asarray(rn(x, u, p)), np.asarray(ro(x, u, p)))
