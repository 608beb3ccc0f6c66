"""Malformed scenarios: each gives exactly one `file:LINE: message` on stderr and exit code 2.

The line is where the mistake is, and the message names what would be valid.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from cosim.cli import main
from tests.master_models import ROOT, build

GOOD = """\
name: ok
stop_time: 1
step: 0.01
components:
  plant: {{fmu: {lag}}}
  ctrl: {{fmu: {gain}}}
signals:
  ref: {{step: {{at: 0.5, after: 10}}, unit: deg}}
connections:
  - plant.x -> ctrl.x
  - ctrl.u -> plant.u
  - ref -> ctrl.r[1]
events:
  - {{at: 0.5, set: {{plant.k: 3.0}}}}
expect:
  - {{metric: max_abs, signal: ctrl.u, below: 5, claim: "bounded"}}
"""


def good():
    return GOOD.format(lag=build("lag"), gain=build("gain"))


# (what, edit of the good file: (old, new), expected line, words the message must contain)
CASES = [
    ("unknown top-level key", ("step: 0.01", "step: 0.01\nstoptime: 3"), 4, ["unknown key 'stoptime'", "stop_time"]),
    ("wrong type", ("stop_time: 1", "stop_time: one"), 2, ["stop_time must be a number"]),
    ("missing FMU file", ("plant: {fmu: ", "plant: {fmu: nowhere/"), 5, ["not found"]),
    ("unknown variable", ("plant.x -> ctrl.x", "plant.x -> ctrl.xx"), 10, ["no variable or vector 'xx'", "did you mean 'x'"]),
    ("output connected to output", ("ref -> ctrl.r[1]", "ref -> ctrl.u[1]"), 12, ["is an output, not an input"]),
    ("unit mismatch", ("unit: deg}", "unit: N}"), 12, ["unit mismatch"]),
    ("non-positive step", ("step: 0.01", "step: 0"), 3, ["step must be > 0"]),
    ("stop_time below step", ("stop_time: 1", "stop_time: 0.001"), 2, ["below the step"]),
    ("event after stop_time", ("{at: 0.5, set", "{at: 5, set"), 14, ["after stop_time"]),
    ("duplicate component", ("  ctrl: {fmu:", "  plant: {fmu:"), 6, ["duplicate key 'plant'"]),
    ("YAML syntax error", ("connections:", "connections: ["), 10, ["YAML syntax error"]),
    ("unknown loop setting", ("step: 0.01", "step: 0.01\nsolver: {loops: {maxiter: 3}}"), 4, ["unknown key 'maxiter' in solver.loops", "max_iter"]),
    ("unknown component", ("ctrl.u -> plant.u", "ctrl.u -> plnt.u"), 11, ["unknown component 'plnt'", "did you mean 'plant'"]),
    ("unknown signal kind", ("{step: {at: 0.5, after: 10}", "{stpe: {at: 0.5, after: 10}"), 8, ["unknown key 'stpe'", "step"]),
    ("unknown metric", ("metric: max_abs", "metric: maxabs"), 16, ["unknown metric 'maxabs'", "max_abs"]),
    ("input connected twice", ("ref -> ctrl.r[1]", "ref -> ctrl.r[1]\n  - ref -> ctrl.x[1]"), 13, ["already connected"]),
    ("event sets a non-tunable parameter", ("plant.k: 3.0", "plant.tau: 3.0"), 14, ["only tunable"]),
    ("size mismatch", ("{step: {at: 0.5, after: 10}", "{constant: [1, 2]"), 12, ["has 2 values", "has 1 inputs"]),
    ("unknown interface", ("plant: {fmu: {lag}}", "plant: {fmu: {lag}, interface: me2}"), 5, ["model-exchange or co-simulation"]),
    ("unknown unit", ("unit: deg}", "unit: degree_f}"), 8, ["unknown unit"]),
    ("missing required key", ("name: ok\n", ""), 1, ["needs 'name'"]),
    ("start value of a calculated output", ("plant: {fmu: {lag}}", 'plant: {fmu: {lag}, start: {"x[1]": 1}}'), 5, ["cannot be given a start value", "calculated"]),
    ("expect window after stop_time", ("below: 5,", "below: 5, window: [0, 3],"), 16, ["after stop_time"]),
    ("expectation neither claim nor fit", (', claim: "bounded"', ""), 16, ["claim:", "fit:"]),
    ("expectation both claim and fit", ('claim: "bounded"', 'claim: "bounded", fit: "b"'), 16, ["not claim and fit"]),
    ("about without a tolerance", ("below: 5,", "about: 5,"), 16, ["needs tol"]),
    ("correlation of one signal", ("metric: max_abs, signal: ctrl.u,", "metric: correlation, signal: ctrl.u,"), 16, ["two scalar signals"]),
    ("settling band not a percentage", ("metric: max_abs, signal: ctrl.u,", "metric: settling_time, band: 2 pc, signal: ctrl.u,"), 16, ["band '2 pc'", "2%"]),
    ("wrong interface on a step", ("plant: {fmu: {lag}}", "plant: {fmu: {lag}, interface: model-exchange, step: 0.01}"), 5, ["only applies to co-simulation"]),
]


def _text(case):
    what, edit, _, _ = case
    text = good()
    old, new = edit
    if "{lag}" in old:
        old, new = old.replace("{lag}", str(build("lag"))), new.replace("{lag}", str(build("lag")))
    assert old in text, (what, old)
    return text.replace(old, new, 1)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_malformed_scenario(case, tmp_path, capsys):
    what, _, line, words = case
    f = tmp_path / "ok.yaml"
    f.write_text(_text(case))
    rc = main(["check", str(f)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1, err
    prefix = f"{f}:"
    assert err[0].startswith(prefix), err[0]
    got_line = int(err[0][len(prefix):].split(":")[0])
    assert got_line == line, err[0]
    for w in words:
        assert w in err[0], (w, err[0])


def test_good_scenario_is_accepted(tmp_path, capsys):
    f = tmp_path / "ok.yaml"
    f.write_text(good())
    assert main(["check", str(f)]) == 0


def test_cli_exit_code_and_no_traceback(tmp_path):
    """The real command line: exit code 2, one line, no Python traceback."""
    f = tmp_path / "ok.yaml"
    f.write_text(_text(CASES[3]))
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(f), "--out", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and p.stderr.startswith(f"{f}:10: ")
