"""The report's gradient-tuning tables (cosim/report/tuning.py, results/fits/): each
optimiser's final cost, runs and wall time shown under its paper as `make tuning` wrote them;
a damaged file is named in one line and left out, never a traceback."""
from __future__ import annotations

import json

from cosim.report import page, tuning


def _doc(paper="seed 001"):
    return {"paper": paper, "what": "the 9 PID gains", "note": "fit: ours",
            "rows": [{"optimiser": "differential evolution", "cost": 5.3618464873, "runs": 855,
                      "wall_time_s": 2.1},
                     {"optimiser": "L-BFGS-B, exact gradients", "cost": 4.8608346, "runs": 295,
                      "wall_time_s": None}]}


def test_tables_show_each_optimiser_under_its_paper(tmp_path):
    fits = tmp_path / "fits"
    fits.mkdir()
    (fits / "seed001_gradient_tuning.json").write_text(json.dumps(_doc()))
    (fits / "seed000_gradient_tuning.json").write_text(json.dumps(_doc("seed 000")))
    got = tuning.load(tmp_path, log=lambda m: None)
    assert sorted(got) == ["seed 000", "seed 001"]
    md = page.tuning_md(got["seed 001"])
    assert "| differential evolution | 5.3618465 | 855 | 2.1 s |" in md
    assert "| L-BFGS-B, exact gradients | 4.8608346 | 295 |  |" in md
    html = page.tuning_html(got["seed 001"])
    assert html.count("<tr>") == 3 and "4.8608346" in html


def test_a_damaged_table_is_named_and_left_out(tmp_path):
    fits = tmp_path / "fits"
    fits.mkdir()
    bad = _doc()
    bad["rows"][0]["cost"] = "low"
    (fits / "seed001_gradient_tuning.json").write_text(json.dumps(bad))
    (fits / "seed000_gradient_tuning.json").write_text("{not json")
    said = []
    assert tuning.load(tmp_path, log=said.append) == {}
    assert len(said) == 2 and all("damaged" in s and "gradient_tuning.json" in s for s in said)
