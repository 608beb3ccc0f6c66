"""The speed-ups of issue 25/27 give the same numbers as the code they replace.

- summary metrics (max |y|, final, IAE, ISE) computed once per signal equal, bit for bit,
  cosim.analysis.metrics' own functions (numpy's trapezoid) on a real closed loop, on a
  signal that is not finite and on a record step coarser than the grid;
- a sweep point judged without variants has each verdict's value and holds of the full
  judgement;
- the vectorised record flags record the same instants as the definition (every
  rec_every-th point and the last).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.analysis import metrics as M
from cosim.analysis.expect import evaluate, summary_metrics
from cosim.master import Session, load_plan
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def dip_run():
    plan = load_plan(ROOT / "scenarios" / "dip_anfis_tuned_ic1.yaml")
    with Session(plan) as s:
        res = s.run()
    return plan, res


def _reference(res):
    out = {}
    for lab, y in res.signals.items():
        out[lab] = {"max_abs": M.max_abs(res.time, y), "final": M.final_value(res.time, y),
                    "iae": M.iae(res.time, y), "ise": M.ise(res.time, y)}
    return out


def test_summary_metrics_equal_the_metric_functions_bit_for_bit(dip_run):
    _, res = dip_run
    got, want = summary_metrics(None, res), _reference(res)
    assert set(got) == set(want) and len(got) >= 4
    for lab in want:
        for k, v in want[lab].items():
            assert got[lab][k] == v or (math.isnan(v) and math.isnan(got[lab][k])), (lab, k)
    # a signal that moved: the integrals are not trivially 0
    assert any(w["iae"] > 0 and w["ise"] > 0 for w in want.values())


def test_summary_metrics_of_a_signal_that_is_not_finite(dip_run):
    _, res = dip_run
    lab = next(iter(res.signals))
    y = np.array(res.signals[lab], dtype=float)
    y[len(y) // 2] = np.nan
    res2 = type(res)(res.name, res.time, {lab: y}, res.units, res.events,
                     res.diverged_at, res.failure, res.stats)
    got, want = summary_metrics(None, res2)[lab], _reference(res2)[lab]
    assert got["max_abs"] == want["max_abs"] == math.inf
    assert got["iae"] == want["iae"] == math.inf and got["ise"] == want["ise"] == math.inf
    assert got["final"] == want["final"]


@pytest.mark.parametrize("n", [2, 3, 100, 6001, 8193, 20001])
def test_summary_metrics_equal_bit_for_bit_on_random_signals(n):
    """numpy's pairwise sums: each signal summed as a row of a stack gives the bits of the
    1-D sum, at lengths below, across and above numpy's blocks (8, 128, 8192)."""
    from cosim.master.engine import Result
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(1e-4, 1e-2, n))
    sig = {f"s{i}": rng.normal(0, 10 ** rng.uniform(-3, 3), n) for i in range(5)}
    res = Result("r", t, sig, {k: "m" for k in sig})
    got, want = summary_metrics(None, res), _reference(res)
    assert all(got[k][m] == want[k][m] for k in sig for m in want[k])
    assert all(got[k]["unit"] == "m" for k in sig)


def test_a_sweep_point_without_variants_keeps_values_and_verdicts(dip_run):
    plan, res = dip_run
    full = [dict(v) for v in evaluate(plan, res)]
    quick = evaluate(plan, res, variants=False)
    assert len(full) == len(quick) == len(plan.scenario.expect) >= 2
    for a, b in zip(full, quick):
        assert a["value"] == b["value"] and a["holds"] == b["holds"]
        assert "variants" not in b


@pytest.mark.parametrize("step,stop,every", [(1e-3, 1.0, 1), (1e-3, 1.0, 7), (1e-3, 0.9995, 10)])
def test_record_flags_follow_their_definition(step, stop, every):
    from cosim.master.engine import Master
    m = Master.__new__(Master)
    grid, rec_k, gl, is_rec = m._grid(step, stop, every)
    n = len(grid)
    want = [k for k in range(n) if k % every == 0 or k == n - 1]
    assert list(rec_k) == want
    assert [k for k in range(n) if is_rec[k]] == want
    assert gl.list() == grid.tolist() and gl[n - 1] == float(grid[-1]) and len(gl) == n
    assert np.array_equal(m._rec_times, grid[want])


def test_a_rewritten_fmu_is_read_again(tmp_path):
    """The model-description cache is keyed by the file's identity: an FMU replaced at the
    same path (as a rebuild does) gives its own variables, never the old ones."""
    import shutil
    import textwrap
    from tests.fmi_models.c_fmu import build_c_fmu
    fmu = tmp_path / "m.fmu"
    shutil.copy(build_c_fmu("decay"), fmu)
    sc = tmp_path / "s.yaml"
    sc.write_text(textwrap.dedent(f"""\
        name: s
        stop_time: 0.1
        step: 1.0e-2
        components:
          p: {{fmu: {fmu}, interface: co-simulation}}
        record: [p.y]
        """))
    first = load_plan(sc)
    assert "work" not in first.components["p"].vars
    tmp = tmp_path / "m.tmp"
    shutil.copy(build_c_fmu("burn"), tmp)
    tmp.replace(fmu)                    # a new file at the same path
    second = load_plan(sc)
    assert "work" in second.components["p"].vars
    assert second.components["p"].md.guid != first.components["p"].md.guid
