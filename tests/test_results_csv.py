"""The results CSV header: `time [s]`, then `<label> [<unit>]`; every FMI name (brackets,
commas, dots, quoted names with spaces and brackets) and every unit reads back to the same
label and unit, and the older `label[unit]` header that earlier results carry still reads."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cosim.analysis.report import csv_header, write_csv
from cosim.analysis.results_dir import read_signals, split_header
from cosim.master.engine import Result

LABELS = {"m.y[1]": "m", "m.R[1,2]": "N/(m.s)", "m.'my var'": "", "m.'a [b], c' ": "rad",
          "crane.p_Crane.e[1]": "", "m.der(body.frame_a.r_0[1])": "m/s", "sig": "deg",
          "sig[2]": ""}


def _write(tmp_path, labels):
    t = np.array([0.0, 0.1, 0.2])
    res = Result("x", t, {k: t * (i + 1) + 1 / 3 for i, k in enumerate(labels)}, dict(labels))
    d = tmp_path / "x"
    d.mkdir()
    write_csv(res, d / "x.csv")
    (d / "x.json").write_text(json.dumps({"csv": {"file": "x.csv", "rows": 3,
                                                  "header": csv_header(res)}}))
    return res


def test_every_label_and_unit_round_trips(tmp_path):
    labels = {k.strip(): u for k, u in LABELS.items()}
    res = _write(tmp_path, labels)
    head = next(csv.reader(open(tmp_path / "x" / "x.csv")))
    assert head[:3] == ["time [s]", "m.y[1] [m]", "m.R[1,2] [N/(m.s)]"]
    assert head[3] == "m.'my var' [1]"          # dimensionless: 1, never an empty bracket
    t, sigs, units = read_signals(tmp_path, "x")
    assert list(sigs) == list(labels)
    assert units == {k: u for k, u in labels.items()}
    for k in labels:                              # written as repr: bit for bit
        assert np.array_equal(sigs[k], res.signals[k])


@pytest.mark.parametrize("field, label, unit", [
    ("ctrl.K[1,2][N/(m.s)]", "ctrl.K[1,2]", "N/(m.s)"),      # the older header
    ("plant.y[1][1]", "plant.y[1]", "1"),
    ("plant.theta[rad]", "plant.theta", "rad"),
    ("plant.y[1] [1]", "plant.y[1]", "1"),                   # the header written now
    ("m.'a [b]' [m]", "m.'a [b]'", "m"),
])
def test_old_and_new_header_fields_split_alike(field, label, unit):
    assert split_header(field) == (label, unit)
