"""The exported SSP of dip_lqr_ic1 in fmucontainer (fmu-manipulation-toolbox 2.0): the
container FMU, simulated by fmpy, starts from the scenario's initial state (y, theta, phi) =
(0.1 m, 0.1 rad, -0.1 rad) and follows our master's co-simulation run to one exchange of the
feedback (the container's default PARALLEL mode exchanges Jacobi, like libcosim: measured
1.8-2.5 % of each signal's largest value over 1 s; bound 5 %, tests/test_ssp_export.py).

fmucontainer 2.0's SSP reader takes the SSD's Components and Connections only: it skips the
ParameterBindings, so a container built from the .ssp itself starts from rest (asserted
below). `export-ssp --fmucontainer` therefore also writes fmucontainer's JSON
description of the same archive (cosim/ssp/fmucontainer.py: its FMUs, connections, and its
bindings as `start` values: y_start, theta_start, phi_start, m3, r[1]); the container is
built from that, through the command line as a user would."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml


from cosim.runner import run_scenario
from cosim.ssp import export_ssp

STOP, STEP = 1.0, 1e-3
SIGNALS = ["plant.x[1]", "plant.x[2]", "plant.x[3]", "ctrl.u[1]"]
FMUCONTAINER = Path(sys.executable).parent / "fmucontainer"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """dip_lqr_ic1 with both FMUs as co-simulation (what SSP tools run), 1 s: the archive
    and our master's run of it."""
    from tests.conftest import ROOT
    from tests.conftest import build_fmu_cached
    build_fmu_cached("dip_payload"), build_fmu_cached("dip_payload_lqr")
    d = tmp_path_factory.mktemp("fmucontainer")
    doc = yaml.safe_load((ROOT / "scenarios" / "dip_lqr_ic1.yaml").read_text())
    doc.update(name="dip_lqr_ic1_cs", stop_time=STOP, step=STEP, expect=[], plots=[])
    doc.pop("record_step", None)
    for c in doc["components"].values():
        c["fmu"] = str(ROOT / "fmus" / f"{c['fmu']}.fmu")
        c["interface"] = "co-simulation"
    p = d / "dip_lqr_ic1_cs.yaml"
    p.write_text(yaml.safe_dump(doc))
    path, warnings = export_ssp(p, d)
    assert warnings == []
    return path, run_scenario(p, progress=False, analyse=False)


def _fmucontainer(folder: Path, description: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(FMUCONTAINER), "-container", description, "-fmu-directory",
                           str(folder)], cwd=folder, capture_output=True, text=True,
                          timeout=300)


def _simulate_apart(fmu: Path, tmp_path: Path, stop=None, output=None):
    """fmpy's simulate_fmu of the container in a process of its own: fmucontainer's
    multi-threaded container crashed in fmi2Instantiate in two of seven CI runs (a
    segmentation fault that took the pytest worker, and the suite, down with it). A crash is run once more;
    a second crash, or any other failure, fails the test with what it printed."""
    out = tmp_path / "container_result.npy"
    stop, output = STOP if stop is None else stop, SIGNALS if output is None else output
    code = (f"import numpy as np; from fmpy import simulate_fmu; "
            f"r = simulate_fmu({str(fmu)!r}, stop_time={stop!r}, step_size={STEP!r}, "
            f"output_interval={STEP!r}, output={output!r}); np.save({str(out)!r}, r)")
    for attempt in (1, 2):
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300)
        if p.returncode == 0:
            return np.load(out)
        assert p.returncode < 0 and attempt == 1, (p.returncode, p.stderr[-2000:])
    raise AssertionError("unreachable")


def _export_container(ssp, tmp_path):
    """`cosim export-ssp --fmucontainer` of the exported CS scenario: (its folder, the
    finished process)."""
    scen = ssp.parent.parent / "dip_lqr_ic1_cs.yaml"
    out = tmp_path / "results"
    done = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--out", str(out),
                           "--fmucontainer", str(scen)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return out / "dip_lqr_ic1_cs" / "fmucontainer", done


def test_container_from_the_exported_ssp_starts_from_the_initial_state(exported, tmp_path):
    ssp, ours = exported
    folder, done = _export_container(ssp, tmp_path)
    assert f"fmucontainer -container dip_lqr_ic1_cs.json -fmu-directory {folder}" in done.stdout
    desc = json.loads((folder / "dip_lqr_ic1_cs.json").read_text())
    assert ["dip_payload.fmu", "theta_start", "0.1"] in desc["start"]
    assert len(desc["link"]) == 7                      # x[1..6] -> ctrl, u[1] -> plant
    assert {lab for _, _, lab in desc["output"]} >= set(SIGNALS)
    done = _fmucontainer(folder, "dip_lqr_ic1_cs.json")
    assert done.returncode == 0, done.stdout + done.stderr
    fmu = folder / "dip_lqr_ic1_cs_container.fmu"
    res = _simulate_apart(fmu, tmp_path)
    assert (res["plant.x[1]"][0], res["plant.x[2]"][0], res["plant.x[3]"][0]) == (0.1, 0.1, -0.1)
    assert abs(res["plant.x[2]"][-1]) < 0.05          # balancing: theta from 0.1 to 0.026
    assert len(res) == len(ours.signals["plant.x[1]"])
    for lab in SIGNALS:
        b = ours.signals[lab]
        err = np.max(np.abs(np.asarray(res[lab]) - b))
        assert err <= 1e-6 + 5e-2 * np.max(np.abs(b)), (lab, err)


def test_fmucontainer_ssp_reader_drops_the_bindings(exported, tmp_path):
    """The same archive given to fmucontainer as .ssp: a container is built, but without the
    bindings (no start values in its container.txt), so it runs from rest: theta stays 0."""
    ssp, _ = exported
    folder = tmp_path / "fmus"
    folder.mkdir()
    (folder / ssp.name).write_bytes(ssp.read_bytes())
    done = _fmucontainer(folder, f"{ssp.name}:{STEP}")
    assert done.returncode == 0, done.stdout + done.stderr
    fmu = folder / (ssp.stem + ".fmu")
    text = zipfile.ZipFile(fmu).read("resources/container.txt").decode()
    block = text.split("# Start values of dip_payload.fmu - real64")[1].splitlines()
    assert block[1] == "0 0"                          # no start value for the plant
    res = _simulate_apart(fmu, tmp_path, stop=0.2, output=["dip_payload.x[2]"])
    assert np.all(res["dip_payload.x[2]"] == 0.0)


def test_the_container_instantiated_from_8_threads_at_once_gives_one_result(exported, tmp_path):
    """The crash in fmi2Instantiate (issue 28), looked for in a plain C host: 8 threads
    instantiate the container (each loads our two FMUs inside) at one barrier, 3 rounds, and
    step it 50 times; every instance must give the one-thread values to the bit, in a process
    that exits 0 (tests/fmi_models/fmu_threads.c; tests/test_fmi_threads.py does the same
    for our FMUs alone, with helgrind)."""
    from cosim.fmi.build import fmi_headers_dir
    from fmpy import read_model_description
    from tests.fmi_models.harness import unpack
    ssp, _ = exported
    folder, done = _export_container(ssp, tmp_path)
    assert _fmucontainer(folder, "dip_lqr_ic1_cs.json").returncode == 0
    fmu = unpack(folder / "dip_lqr_ic1_cs_container.fmu")
    md = read_model_description(str(fmu))
    so = fmu / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    exe = tmp_path / "fmu_threads"
    subprocess.run(["gcc", "-O1", f"-I{fmi_headers_dir()}", "-o", str(exe),
                    str(Path(__file__).parent / "fmi_models" / "fmu_threads.c"), "-ldl",
                    "-lpthread"], check=True)
    n_real = max(v.valueReference for v in md.modelVariables if v.type == "Real") + 1

    def values(threads, rounds):
        r = subprocess.run([str(exe), str(so), md.guid, (fmu / "resources").as_uri(),
                            str(n_real), str(STEP), "50", str(threads), str(rounds)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
        return [tuple(line.split()[2:]) for line in r.stdout.splitlines()]
    [alone] = values(1, 1)
    assert float(alone[12]) == pytest.approx(0.1522, abs=1e-3)    # plant.x[1] moved from 0.1
    got = values(8, 3)
    assert len(got) == 24 and all(v == alone for v in got)
