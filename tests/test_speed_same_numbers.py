"""The speed-ups of issue 25/27 give the same numbers as the code they replace.

- summary metrics (max |y|, final, IAE, ISE) computed once per signal equal, bit for bit,
  cosim.analysis.metrics' own functions (numpy's trapezoid) on a real closed loop, on a
  signal that is not finite and on a record step coarser than the grid;
- a sweep point judged without variants has each verdict's value and holds of the full
  judgement;
- expectations judged on a run's whole-run rows (cosim.analysis.whole_run: |y| and
  finiteness known once) give the values of the same expectations on masked copies, and
  settling time / balanced follow their definitions written as plain loops;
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


def _settling_by_definition(t, y, target, frac):
    """metrics' settling time, sample by sample: inf if not finite; the band is frac of the
    step |target - y0| (of |target| if no step); settled from the sample after the last one
    outside it, unless that is the last sample or lies after the window's last 10 %."""
    y = [float(v) for v in y]
    if not all(math.isfinite(v) for v in y):
        return math.inf
    d = abs(target - y[0])
    tol = frac * (d if d > 0 else max(abs(target), 1e-12))
    out = [i for i, v in enumerate(y) if abs(v - target) > tol]
    if not out:
        return 0.0
    last = out[-1]
    tail_t = float(t[-1]) - 0.1 * (float(t[-1]) - float(t[0]))
    tail = min(len(t) - 1, next(i for i, x in enumerate(t) if x >= tail_t))
    if last == len(y) - 1 or last + 1 > tail:
        return math.inf
    return float(t[last + 1]) - float(t[0])


def _balanced_by_definition(t, ys, limit, tol):
    tail_t = float(t[-1]) - 0.1 * (float(t[-1]) - float(t[0]))
    tail = min(len(t) - 1, next(i for i, x in enumerate(t) if x >= tail_t))
    return all(all(math.isfinite(v) for v in y) and max(abs(v) for v in y) <= limit and
               max(abs(v) for v in y[tail:]) <= tol for y in ys)


def _variants_of(res):
    """The run, the run with a sample of link 2 not finite, with link 1 beyond 3 deg at
    the first sample of the last 10 % only, and with the links 20 times larger (they then
    leave the 3 deg tail band)."""
    from cosim.analysis import metrics as M
    from cosim.master.engine import Result
    out = [res]
    for change in ("nan", "spike", "larger"):
        sig = {k: np.array(v, dtype=float) for k, v in res.signals.items()}
        if change == "nan":
            sig["plant.x[3]"][len(res.time) // 3] = np.nan
        elif change == "spike":
            sig["plant.x[2]"][M._tail(res.time)] = 0.06
        else:
            sig["plant.x[2]"] *= 20.0
            sig["plant.x[3]"] *= 20.0
        out.append(Result(res.name, res.time, sig, res.units, res.events, res.diverged_at,
                          res.failure, res.stats))
    return out


def test_whole_run_values_equal_those_on_masked_copies_and_the_definitions(dip_run):
    import dataclasses
    from cosim.analysis import expect as X
    from cosim.analysis.whole_run import WholeRun
    plan, res0 = dip_run
    specs = list(plan.scenario.expect)
    by = {e.metric: e for e in specs}
    settle, bal = by["settling_time"], by["balanced"]
    # the same expectations with the step's own end as target (no reference), in degrees
    # (converted series: nothing known) and over a window (masked: the plain path)
    specs += [dataclasses.replace(settle, options={"band": "5%"}),
              dataclasses.replace(settle, unit="deg", signals=bal.signals),
              dataclasses.replace(bal, unit="deg"),
              dataclasses.replace(settle, window=(0.5, 5.5))]
    seen = set()
    for res in _variants_of(res0):
        whole = WholeRun(res)
        assert whole.usable
        for e in specs:
            fast, labels = X.value_of(plan, res, e, whole=whole)
            plain, labels2 = X.value_of(plan, res, e)
            assert labels == labels2
            assert fast == plain or (math.isnan(fast) and math.isnan(plain)), \
                (e.describe(), fast, plain)
            seen.add((e.metric, fast if isinstance(fast, bool) else math.isinf(fast)))
            if e.window is None and e.unit is None:
                ys = [res.signals[lab] for lab in labels]
                if e.metric == "settling_time":
                    tgt = e.options.get("reference")
                    want = max(_settling_by_definition(
                        res.time, y, float(y[-1]) if tgt is None else float(tgt),
                        float(e.options["band"][:-1]) / 100) for y in ys)
                    assert fast == want, (e.describe(), fast, want)
                elif e.metric == "balanced":
                    assert fast == _balanced_by_definition(res.time, ys, X.BALANCE_LIMIT,
                                                           X.BALANCE_TOL)
    # the cases the known values feed: balanced and not, settled and not (finite or not)
    assert {("balanced", True), ("balanced", False), ("settling_time", True),
            ("settling_time", False)} <= seen
