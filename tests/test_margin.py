"""`cosim margin` and the margins `make report` shows: each claim's step bracket is checked by
running again at both ends through the public runner, on a scenario file written with that
step (not through the search's own document editing); the sampled-loop bound by linearising
again; the stored file by content key, damage and interruption."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

from cosim.control.sampling import check_sampled
from cosim.margin import (FORMAT, load_stored, margin, margin_path, sampled_margins, store,
                          stored_summary)
from cosim.report import margins as margin_cache
from cosim.runner import run
from tests.master_models import build as build_test_fmu

# a first-order lag under a static gain that runs as co-simulation: the gain's output is held
# over each communication step h, so the closed loop is x+ = (4a - 3) x + ..., a = exp(-h/tau)
# (tau 0.5 s, k K = 3): it overshoots from h = tau ln(4/3) = 0.144 s and is unstable from
# h = tau ln 2 = 0.347 s; the settling claim fails at some step between
LOOP = """
name: {name}
paper: "seed 002 (fixture), Fig. 11"
stop_time: 4
step: {step}
components:
  plant: {{fmu: {lag}, parameters: {{k: 2}}}}
  ctrl: {{fmu: {gain}, interface: co-simulation}}
solver: {{rtol: 1.0e-10, atol: 1.0e-12}}
signals:
  ref: {{step: {{at: 0.5, after: 10}}}}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "ref -> ctrl.r[1]"]
record: [plant.x]
expect:
  - {{metric: settling_time, signal: "plant.x[1]", window: [0.5, 4], below: 0.6, claim: "settles fast"}}
  - {{metric: overshoot, signal: "plant.x[1]", window: [0.5, 4], below: 1, claim: "no overshoot"}}
  - {{metric: overshoot, signal: "plant.x[1]", window: [0.5, 4], above: 5, claim: "overshoots",
     known_disagreement: "a first-order loop cannot overshoot"}}
  - {{metric: max_abs, signal: "plant.x[1]", window: [0.5, 4], below: 100, check: "bounded"}}
"""


def _write(d: Path, name="loop", step="0.01"):
    f = d / f"{name}.yaml"
    f.write_text(LOOP.format(name=name, step=step, lag=build_test_fmu("lag"),
                             gain=build_test_fmu("gain")))
    return f


def _holds_at(f: Path, h: float) -> dict:
    """{claim: status} of the scenario rewritten with `step: h`, run by cosim.runner.run."""
    g = f.with_name(f"{f.stem}_at.yaml")
    g.write_text(f.read_text().replace("step: 0.01", f"step: {h!r}")
                 .replace(f"name: {f.stem}", f"name: {g.stem}"))
    return {v["claim"]: v["status"] for v in run(g, progress=False).verdicts if v["claim"]}


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    f = _write(tmp_path_factory.mktemp("margin"))
    return f, margin(f, max_factor=64, sampled=False)


def test_each_claim_gets_its_own_bracket_checked_by_running_again_at_both_ends(loop):
    f, m = loop
    assert m.varied == "h = the communication step (ctrl every h)"
    by = {c.text: c for c in m.claims}
    assert set(by) == {"settles fast", "no overshoot"}       # the known disagreement is not kept
    assert m.not_kept == ["overshoots"]
    for c in m.claims:
        assert c.holds_up_to and c.fails_at and 1 < c.fails_at / c.holds_up_to <= 2 ** (1 / 16)
        assert _holds_at(f, c.holds_up_to)[c.text] == "holds", c
        # fragile (flips with the band or the window) is not holding, as the report counts it
        assert _holds_at(f, c.fails_at)[c.text] in ("fails", "fragile"), c
    # the overshoot starts where the held loop's eigenvalue 4 exp(-h/tau) - 3 turns negative
    ov = by["no overshoot"]
    assert ov.holds_up_to < 0.5 * math.log(4 / 3) * 1.35 and ov.fails_at > 0.5 * math.log(4 / 3)
    assert by["settles fast"].fails_at != ov.fails_at                     # two brackets
    assert m.fails_at == min(c.fails_at for c in m.claims)
    assert m.holds_up_to == min(c.holds_up_to for c in m.claims)
    assert re.fullmatch(r"holds up to h = [\d.]+ ms; fails at [\d.]+ ms \([\d.]+( %)?\)",
                        ov.phrase()), ov.phrase()
    assert m.runs <= 24                       # runs are shared between the claims


def test_a_sampled_controller_margin_meets_the_linear_stability_bound():
    """dip_lqr_ic1 integrates its LQR with the plant; the margin samples it (co-simulation,
    zero-order hold, period h): the balance claim fails where the linearised sampled loop goes
    unstable (within 5 %), checked again by a run of the scenario file rewritten by hand."""
    f = Path("scenarios/dip_lqr_ic1.yaml")
    m = margin(f, max_runs=14)
    assert m.varied.startswith("h = ctrl's sample period")
    bal = next(c for c in m.claims if "balances" in c.text)
    ok, bad = m.sampled["dip_payload_lqr"]
    assert bal.holds_up_to < bad * 1.05 and bal.fails_at > ok * 0.95
    tmp = Path("build/test-margin")
    tmp.mkdir(parents=True, exist_ok=True)
    for h, want in ((bal.holds_up_to, True), (bal.fails_at, False)):
        g = tmp / "dip_lqr_sampled.yaml"
        text = f.read_text().replace("name: dip_lqr_ic1", "name: dip_lqr_sampled")
        text = text.replace("step: 1.0e-3", f"step: {h!r}").replace(
            "record_step: 1.0e-2", f"record_step: {h * max(1, round(1e-2 / h))!r}").replace(
            "ctrl: {fmu: dip_payload_lqr, interface: model-exchange}",
            f"ctrl: {{fmu: dip_payload_lqr, interface: co-simulation, step: {h!r}, "
            f"parameters: {{sample_period: {h!r}}}}}")
        g.write_text(text)
        v = next(v for v in run(g, progress=False).verdicts if v["metric"] == "balanced")
        assert v["holds"] is want, (h, v["value"])


def test_stored_margins_are_kept_by_content_and_recomputed_when_it_changes(tmp_path):
    a, b = _write(tmp_path, "loop_a"), _write(tmp_path, "loop_b")
    out = tmp_path / "results"
    logs = []
    st = margin_cache.ensure([a, b], out, logs.append, jobs=2)     # in two processes
    assert all(re.fullmatch(r"\d+ runs?", s) for s in st.values()), st
    assert any(re.match(r"  margin loop_[ab]: \d+ runs, \d+ s \(1 of 2; about \d+ s left\)$",
                        line) for line in logs), logs
    doc, why = load_stored(a, out)
    assert why == "current" and {c["text"] for c in doc["claims"]} == {"settles fast",
                                                                         "no overshoot"}
    assert stored_summary(a, out).startswith("h = the communication step")
    before = margin_path("loop_b", out).read_bytes()
    assert margin_cache.ensure([a, b], out, logs.append) == {"loop_a": "cached",
                                                              "loop_b": "cached"}
    a.write_text(a.read_text().replace("below: 0.6", "below: 0.7"))     # a changed claim
    assert load_stored(a, out) == (None, "stale")
    st = margin_cache.ensure([a, b], out, logs.append, jobs=1)
    assert st["loop_b"] == "cached" and st["loop_a"].endswith(("run", "runs"))
    assert margin_path("loop_b", out).read_bytes() == before


def test_a_damaged_margin_file_is_named_in_one_line_and_computed_again(tmp_path, loop):
    f = _write(tmp_path)
    out = tmp_path / "results"
    store(loop[1], f, out)
    p = margin_path("loop", out)
    p.write_text(p.read_text()[:200])                 # cut short, as by a full disk
    assert load_stored(f, out)[1].startswith("damaged: ")
    logs = []
    st = margin_cache.ensure([f], out, logs.append, jobs=1)
    damaged = [line for line in logs if "damaged" in line]
    assert len(damaged) == 1 and str(p) in damaged[0] and damaged[0].endswith("computed again")
    assert "\n" not in damaged[0] and st["loop"].endswith(("run", "runs"))
    assert load_stored(f, out)[1] == "current"
    p.write_text(json.dumps({"format": FORMAT, "key": 1}))
    assert load_stored(f, out) == (None, "damaged: field 'key' missing or not a str")


def test_an_interrupted_write_leaves_the_previous_margin_file(tmp_path, loop, monkeypatch):
    f = _write(tmp_path)
    out = tmp_path / "results"
    p = store(loop[1], f, out)
    before = p.read_bytes()

    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(json, "dump", interrupted)
    with pytest.raises(KeyboardInterrupt):
        store(loop[1], f, out)
    assert p.read_bytes() == before
    assert [x.name for x in p.parent.iterdir()] == ["loop.json"]      # no temp file left


def test_the_report_shows_each_claims_margin_beside_it(tmp_path):
    from cosim.report.__main__ import build
    sc = tmp_path / "scenarios"
    sc.mkdir()
    _write(sc, "loop_a")
    logs = []
    page = build(tmp_path / "results", tmp_path / "report", sc, log=logs.append, jobs=1)
    text = page.read_text()
    row = next(r for r in text.split("<tr") if "settles fast" in r)
    assert re.search(r"holds up to h = [\d.]+ ms; fails at [\d.]+ ms \(", row), row
    assert "not searched: does not hold as run" in next(r for r in text.split("<tr")
                                                        if ">overshoots<" in r)
    assert "h = the communication step (ctrl every h); every claim holds up to h =" in text
    md = (tmp_path / "report" / "claims.md").read_text()
    assert re.search(r"\| settles fast \|.*\| holds up to h = [\d.]+ ms; fails at", md)
    assert any(re.match(r"  margin loop_a: \d+ runs?", line) for line in logs), logs
    logs.clear()
    build(tmp_path / "results", tmp_path / "report", sc, log=logs.append)   # nothing again
    assert not any("margin" in line for line in logs), logs


def test_the_sampled_margin_of_the_coaxial_lq_is_between_50_and_100_us():
    """docs/reproduction.md: the LQ gains through a ZOH are unstable at 0.1 ms (1.31)."""
    sc = SimpleNamespace(step=1e-3, components={"ctrl": SimpleNamespace(
        fmu=Path("fmus/coaxial_arm_lq.fmu"))})
    ok, bad = sampled_margins(sc, iterations=6)["coaxial_arm_lq"]
    assert 50e-6 < ok < bad <= 100e-6 and bad / ok <= 2 ** (1 / 64) * (1 + 1e-9)
    assert check_sampled("coaxial_arm_lq", ok, warn=False).stable
    assert not check_sampled("coaxial_arm_lq", bad, warn=False).stable
