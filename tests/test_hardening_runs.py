"""Runs that are interrupted, concurrent, cut short or blessed when they should not be
(issue 13): results/<name>/ is always either the previous complete folder or the new one."""
from __future__ import annotations

import fcntl
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from cosim.cli import _load_csv, main
from tests.conftest import build_fmu_cached
from tests.master_models import ROOT, build

LOOP = """\
name: {name}
stop_time: {stop}
step: {step}
components:
  plant: {{fmu: {lag}, interface: {iface}, parameters: {{k: {k}}}}}
  ctrl: {{fmu: {gain}}}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
"""


def _loop(tmp_path, name="loop", stop=2.0, step=0.01, k=2.0, extra="", iface="co-simulation"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(LOOP.format(name=name, stop=stop, step=step, k=k, lag=build("lag"), iface=iface,
                             gain=build("gain")) + textwrap.dedent(extra))
    return p


def _consistent(folder, name):
    """The folder is one complete run: JSON, CSV and PNG of the same run."""
    doc = json.loads((folder / f"{name}.json").read_text())
    assert (folder / f"{name}.png").stat().st_size > 0
    res = _load_csv(name, folder.parent)        # header and rows as the JSON says
    for lab, m in doc["metrics"].items():       # and the JSON's numbers are this CSV's
        assert res.signals[lab][-1] == pytest.approx(m["final"], rel=1e-9, abs=1e-12), lab
    return doc


def _cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _leftovers(out):
    return [p.name for p in out.iterdir() if p.name.startswith(".") and ".tmp-" in p.name]


def test_sigint_at_random_moments_never_mixes_results(tmp_path):
    out = tmp_path / "results"
    rng = random.Random(13)
    scen = _loop(tmp_path, stop=12.0, step=1e-3, k=2.0)     # a run of about 2-3 s
    assert main(["run", "-q", str(scen), "--out", str(out)]) == 0
    final0 = _consistent(out / "loop", "loop")["metrics"]["ctrl.u[1]"]["final"]
    outcomes = []
    for i in range(10):
        # each try changes the loop gain, so a folder mixing two runs would show
        scen = _loop(tmp_path, stop=12.0, step=1e-3, k=2.0 + 0.1 * (i + 1))
        p = _cli(["run", "-q", str(scen), "--out", str(out)])
        time.sleep(rng.uniform(0.2, 3.5))      # start-up, stepping, writing or done
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err, err
        # -SIGINT: the signal came before Python had started (no handler yet, nothing
        # touched); the folder must then still be the previous complete run
        assert p.returncode in (0, 130, -signal.SIGINT), (p.returncode, err)
        outcomes.append(p.returncode)
        doc = _consistent(out / "loop", "loop")
        if p.returncode == 130:
            assert "interrupted" in err
        assert not _leftovers(out)
        assert not [d for d in os.listdir("/tmp") if d.startswith(f"cosim_{p.pid}_")]
        del doc
    assert 130 in outcomes, outcomes           # the signal did land during runs
    assert final0 is not None


def test_sigterm_stops_a_run_and_removes_extracted_fmus(tmp_path):
    out = tmp_path / "results"
    # 5 million steps: several seconds even for the compiled kernel (~1 us a step), so the
    # signal lands mid-run; coarse records keep the run's arrays small
    scen = _loop(tmp_path, stop=5000.0, step=1e-3, extra="record_step: 1.0\n")
    p = _cli(["run", "-q", str(scen), "--out", str(out)])
    time.sleep(2.0)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143 and "interrupted (SIGTERM)" in err, (p.returncode, err)
    assert not (out / "loop").exists()
    assert not [d for d in os.listdir("/tmp") if d.startswith(f"cosim_{p.pid}_")]


def test_two_concurrent_runs_of_one_name(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    scen = _loop(tmp_path, stop=10.0, step=1e-3)
    # this test holds the lock as a first run would, so the overlap is certain rather than
    # left to how fast two processes start (on a busy machine they once did not overlap)
    fd = os.open(out / ".loop.lock", os.O_CREAT | os.O_RDWR, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        b = _cli(["run", "-q", str(scen), "--out", str(out)])
        first = []
        reader = threading.Thread(target=lambda: first.append(b.stderr.readline()), daemon=True)
        reader.start()
        reader.join(timeout=60)
        assert first and "waiting: another run of 'loop'" in first[0], first
        assert b.poll() is None                     # still waiting, nothing written
        assert not (out / "loop").exists()
        a = _cli(["run", "-q", str(scen), "--out", str(out)])   # a third run queues too
    finally:
        os.close(fd)
    (_, ea), (_, eb) = a.communicate(timeout=120), b.communicate(timeout=120)
    assert a.returncode == b.returncode == 0, (ea, eb)
    csv = (out / "loop" / "loop.csv").read_bytes()
    assert b"\0" not in csv
    _consistent(out / "loop", "loop")
    assert not _leftovers(out)


def test_failed_run_replaces_stale_results_with_its_failure(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["run", "-q", str(_loop(tmp_path)), "--out", str(out)]) == 0
    assert (out / "loop" / "loop.csv").exists()
    # the same name now fails at run time: the plant's tau parameter refuses 0
    bad = _loop(tmp_path, extra="events:\n  - {at: 0.5, set: {plant.k: .nan}}\n")
    rc = main(["run", "-q", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    if rc == 2:                       # refused as a scenario mistake: results untouched
        assert (out / "loop" / "loop.csv").exists()
        return
    assert rc == 1 and "run failed" in err
    assert sorted(p.name for p in (out / "loop").iterdir()) == ["loop.json"]
    doc = json.loads((out / "loop" / "loop.json").read_text())
    assert doc["passed"] is False and doc["failure"] and doc["csv"] is None
    assert main(["plot", str(bad), "--out", str(out)]) == 2     # no stale CSV is used
    assert "no usable CSV" in capsys.readouterr().err


def test_truncated_csv_is_refused_by_readers(tmp_path, capsys):
    out = tmp_path / "results"
    scen = _loop(tmp_path)
    assert main(["run", "-q", str(scen), "--out", str(out)]) == 0
    f = out / "loop" / "loop.csv"
    f.write_bytes(f.read_bytes()[: len(f.read_bytes()) // 2].rsplit(b"\n", 1)[0] + b"\n")
    capsys.readouterr()
    assert main(["plot", str(scen), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rows" in err[0] and "rerun" in err[0]
    assert main(["compare", str(scen), str(scen), "--out", str(out)]) == 2


def test_out_pointing_at_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["run", "-q", str(_loop(tmp_path)), "--out", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"--out {f}: is a file, not a folder for results"]


def test_csv_header_with_commas_round_trips(tmp_path):
    pi = build_fmu_cached("sampled_pi")
    p = tmp_path / "pi.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: pi
        stop_time: 0.1
        step: 0.01
        components:
          ctrl: {{fmu: {pi}, parameters: {{"K[1,2]": 7.5}}}}
        record: ["ctrl.K[1,2]", "ctrl.u[1]"]
        """))
    out = tmp_path / "results"
    assert main(["run", "-q", str(p), "--out", str(out)]) == 0
    head = (out / "pi" / "pi.csv").read_text().splitlines()[0]
    assert head == 'time [s],"ctrl.K[1,2] [N/(m.s)]",ctrl.u[1] [N]'
    res = _load_csv("pi", out)
    assert np.all(res.signals["ctrl.K[1,2]"] == 7.5) and res.units["ctrl.K[1,2]"] == "N/(m.s)"


def test_run_cut_short_fails_even_a_holding_expectation(tmp_path, capsys):
    """A solver that gives up at t = 5e-8 s does not PASS "not balanced"."""
    p = tmp_path / "tiny.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: tiny
        stop_time: 1
        step: 0.01
        components:
          plant: {{fmu: {build("lag")}}}
          ctrl: {{fmu: {build("gain")}}}
        connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
        solver: {{max_step: 1.0e-12}}
        expect:
          - {{metric: max_abs, signal: "plant.x[1]", below: 10, claim: "bounded"}}
        """))
    out = tmp_path / "results"
    assert main(["run", str(p), "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "ended early at t = " in text and "PASS" not in text
    doc = json.loads((out / "tiny" / "tiny.json").read_text())
    assert doc["time_reached"] < 1e-3
    assert [v["holds"] for v in doc["expectations"]] == [False, False]


def test_expected_ending_is_a_verdict(tmp_path, capsys):
    ok = _loop(tmp_path, name="grows", stop=5.0, k=-5.0, extra="ending: diverges\n",
                iface="model-exchange")
    out = tmp_path / "results"
    assert main(["run", str(ok), "--out", str(out)]) == 0
    assert "run diverges before stop_time" in capsys.readouterr().out


def test_bless_refuses_a_diverged_run(tmp_path, monkeypatch, capsys):
    from cosim.regress import run as R
    monkeypatch.setattr(R, "SCENARIOS", tmp_path)
    monkeypatch.setattr(R, "REFERENCES", tmp_path / "reference")
    monkeypatch.setattr(R, "TOLERANCES", tmp_path / "reference" / "tolerances.yaml")
    _loop(tmp_path, name="grows", stop=5.0, k=-5.0,     # 1 + kK < 0: x grows as e^(13 t)
          iface="model-exchange")
    assert R.bless(["grows"], out=sys.stdout) == 1
    assert "REFUSED: the run diverged at t = " in capsys.readouterr().out
    assert not (tmp_path / "reference" / "grows.csv").exists()
    assert R.bless(["grows"], out=sys.stdout, force=True) == 0
    assert (tmp_path / "reference" / "grows.csv").exists()
    # a changed gain flips the verdict: bless names it
    _loop(tmp_path, name="stable", stop=2.0, extra="expect:\n  - {metric: max_abs, "
          "signal: \"plant.x[1]\", window: [1.5, 2], below: 0.01, fit: \"decay\"}\n")
    assert R.bless(["stable"], out=sys.stdout) == 0
    _loop(tmp_path, name="stable", stop=2.0, k=0.0, extra="expect:\n  - {metric: max_abs, "
          "signal: \"plant.x[1]\", window: [1.5, 2], below: 0.01, fit: \"decay\"}\n")
    capsys.readouterr()
    assert R.bless(["stable"], out=sys.stdout) == 0
    assert "verdict flipped: max_abs" in capsys.readouterr().out


def test_vector_reference_is_compared_element_by_element(tmp_path, capsys):
    """steady_state_error of a 2-vector against a 2-vector reference: element k against
    element k (comparing both with element 1 would give an error of 1 on the second)."""
    p = tmp_path / "vec.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: vec
        stop_time: 1
        step: 0.1
        components:
          plant: {{fmu: {build("lag")}, interface: co-simulation}}
        signals:
          a: {{constant: [1, 2]}}
          b: {{constant: [1, 2]}}
        record: [a, b, plant.x]
        expect:
          - {{metric: steady_state_error, signal: a, reference: b, below: 1.0e-9, fit: "same"}}
        """))
    out = tmp_path / "results"
    assert main(["run", str(p), "--out", str(out)]) == 0
    doc = json.loads((out / "vec" / "vec.json").read_text())
    assert doc["expectations"][0]["value"] == 0.0


def test_a_run_keeps_the_files_it_does_not_own(tmp_path, capsys):
    """results/<name>/ holds the run's CSV, JSON and PNG and whatever else was put there (an
    .ssp from export-ssp, a user's notes): a new run, passing or failing, replaces only its own."""
    out = tmp_path / "results"
    assert main(["run", "-q", str(_loop(tmp_path, k=2.0)), "--out", str(out)]) == 0
    folder = out / "loop"
    (folder / "loop.ssp").write_bytes(b"PK user archive")
    (folder / "notes").mkdir()
    (folder / "notes" / "a.txt").write_text("mine")
    first = (folder / "loop.csv").read_bytes()
    assert main(["run", "-q", str(_loop(tmp_path, k=3.0)), "--out", str(out)]) == 0
    assert (folder / "loop.ssp").read_bytes() == b"PK user archive"
    assert (folder / "notes" / "a.txt").read_text() == "mine"
    assert (folder / "loop.csv").read_bytes() != first      # the run's own files are new
    _consistent(folder, "loop")
    bad = _loop(tmp_path, extra="events:\n  - {at: 0.5, set: {plant.k: .nan}}\n")
    if main(["run", "-q", str(bad), "--out", str(out)]) == 1:
        # a failure removes the run's previous CSV and PNG, never the user's files
        assert sorted(p.name for p in folder.iterdir()) == ["loop.json", "loop.ssp", "notes"]
    assert (folder / "loop.ssp").read_bytes() == b"PK user archive"
    assert not _leftovers(out)


def test_staging_folders_of_a_killed_writer_are_cleaned(tmp_path):
    """kill -9 while results are written leaves .<name>.tmp-<pid>-* (and .old-<pid>) folders;
    the next run of the name removes those whose writer is gone, and only those."""
    out = tmp_path / "results"
    scen = _loop(tmp_path)
    assert main(["run", "-q", str(scen), "--out", str(out)]) == 0
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()                                   # a process id that no longer runs
    stale = [out / f".loop.tmp-{dead.pid}-abc123", out / f".loop.old-{dead.pid}"]
    live = out / f".loop.tmp-{os.getpid()}-keepme"        # a writer still running
    other = out / f".other.tmp-{dead.pid}-x"              # another name's: not ours to touch
    for d in [*stale, live, other]:
        d.mkdir()
        (d / "loop.csv").write_text("half")
    assert main(["run", "-q", str(scen), "--out", str(out)]) == 0
    assert not any(d.exists() for d in stale)
    assert live.exists() and other.exists()
    _consistent(out / "loop", "loop")


def test_a_signal_during_an_import_is_exit_130_not_a_traceback(monkeypatch, capsys):
    """A Ctrl-C while a compiled module initialises: its init turns the handler's SystemExit
    into ImportError (scipy.signal's did in CI, and the traceback showed); entry() still
    ends with 130 and the one line."""
    import cosim.cli as cli

    def importing(argv):
        try:
            os.kill(os.getpid(), signal.SIGINT)     # the handler raises SystemExit here
        except SystemExit as e:
            raise ImportError("initialization failed") from e
        return 0
    monkeypatch.setattr(cli, "main", importing)
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with pytest.raises(SystemExit) as e:
            cli.entry([])
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    assert e.value.code == 130
    assert capsys.readouterr().err.strip() == ("interrupted (SIGINT) outside a run; results, "
                                               "if any, are complete")
