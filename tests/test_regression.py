"""Issue 6: every scenario against its stored reference, and proof that the check has teeth.

The mutation tests change one number the way a developer would (a plant parameter, a
controller gain), rebuild that one FMU into a scratch fmus/ folder, and run the whole
regression from there: exactly the scenarios that use the changed FMU must fail.
"""
from __future__ import annotations

import dataclasses
import io
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from cosim.fmi import build_fmu
from cosim.workspace import controller_names, load_system, plant_names
from cosim.regress import reference as refmod
from cosim.regress.compare import compare, load_tolerances
from cosim.regress.run import REFERENCES, SCENARIOS, TOLERANCES, check, run_one, scenario_names

ROOT = Path(__file__).resolve().parents[1]


def _designed(name: str) -> bool:
    return (ROOT / "controllers" / "designs" / f"{name}.yaml").is_file()


@pytest.fixture(scope="module")
def all_fmus(fmu):
    names = plant_names() + [c for c in controller_names() if _designed(c)]
    return {n: fmu(n) for n in names}


def _users(fmu_name: str) -> set[str]:
    """Scenarios with a component built from `fmu_name`."""
    out = set()
    for name in scenario_names():
        comps = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())["components"]
        if any(Path(str(c["fmu"])).stem == fmu_name for c in comps.values()):
            out.add(name)
    return out


def _failing(report: str) -> set[str]:
    return {line.split()[0] for line in report.splitlines()
            if len(line.split()) > 1 and line.split()[1] == "FAIL" and not line.startswith(" ")}


def test_every_scenario_has_a_reference():
    missing = [n for n in scenario_names() if not (REFERENCES / f"{n}.csv").is_file()]
    assert not missing, f"no reference for {missing}: run `make bless NAME=...`"


def test_every_scenario_matches_its_reference(all_fmus):
    out = io.StringIO()
    code = check(out=out)
    assert code == 0, out.getvalue()


def test_runs_are_bit_identical(all_fmus):
    # Same inputs, same FMUs: the full-resolution signals hash to the same value twice.
    for name in scenario_names():
        a, b = run_one(name), run_one(name)
        assert a.header["results_sha256"] == b.header["results_sha256"], name


def _scratch_fmus(tmp_path, all_fmus, name, system) -> Path:
    (tmp_path / "fmus").mkdir()
    for n, p in all_fmus.items():
        if n != name:
            shutil.copy(p, tmp_path / "fmus" / p.name)
    build_fmu(system, tmp_path / "fmus")
    return tmp_path


def _scaled_parameter(system, pname, factor):
    i = system.index("parameters", pname)
    par = system.parameters[i]
    system.parameters[i] = dataclasses.replace(par, value=par.value * factor)
    return system


@pytest.mark.parametrize("plant,parameter", [("dip_payload", "M"), ("coaxial_arm", "Mc")])
def test_a_one_percent_plant_change_fails_exactly_its_scenarios(all_fmus, tmp_path, monkeypatch,
                                                                plant, parameter):
    system = _scaled_parameter(load_system(plant), parameter, 1.01)
    # the checkout's scenarios and references, the scratch FMUs of the current folder
    monkeypatch.setenv("COSIM_WORKSPACE", str(ROOT))
    monkeypatch.chdir(_scratch_fmus(tmp_path, all_fmus, plant, system))
    out = io.StringIO()
    assert check(out=out) == 1
    report = out.getvalue()
    assert _failing(report) == _users(plant), report
    assert "FAIL" in report.split("Largest deviations")[1]  # the table names the offenders


def test_a_one_percent_gain_change_fails_exactly_its_scenarios(all_fmus, tmp_path, monkeypatch):
    from cosim.control.designs import load_design
    import controllers.coaxial_arm_lq as lq

    design = load_design("coaxial_arm_lq")
    design["K"] = (np.asarray(design["K"], dtype=float) * np.where(
        np.arange(np.size(design["K"])).reshape(np.shape(design["K"])) == 1, 1.01, 1.0)).tolist()
    monkeypatch.setenv("COSIM_WORKSPACE", str(ROOT))
    monkeypatch.chdir(_scratch_fmus(tmp_path, all_fmus, "coaxial_arm_lq", lq.system(design)))
    out = io.StringIO()
    assert check(out=out) == 1
    assert _failing(out.getvalue()) == _users("coaxial_arm_lq"), out.getvalue()


def test_restoring_the_fmus_passes_again(all_fmus):
    # After the mutation tests (which never touched fmus/), the real FMUs still pass.
    assert check(names=sorted(_users("dip_payload"))[:3], out=io.StringIO()) == 0


def test_a_reference_perturbed_by_five_percent_fails(all_fmus, tmp_path):
    name = "lqi_120deg"
    ref = refmod.read(REFERENCES / f"{name}.csv")
    sig = max(ref.signals, key=lambda k: np.max(np.abs(ref.signals[k])))
    k = int(np.argmax(np.abs(ref.signals[sig])))
    ref.signals[sig] = ref.signals[sig].copy()
    ref.signals[sig][k] *= 1.05
    devs = compare(ref, run_one(name), load_tolerances(TOLERANCES))
    failed = [d for d in devs if d.failed]
    assert [d.item for d in failed] == [sig]
    assert failed[0].time == pytest.approx(ref.time[k])


def test_reference_files_round_trip(tmp_path):
    t = np.linspace(0, 1, 11)
    r = refmod.Reference("x", t, {"a": np.sin(t), "b[1]": np.cos(t)}, {"m": {"v": 1.5}},
                         {"0:ok": True}, {"toolchain": "cosim"})
    refmod.write(tmp_path / "x.csv", r)
    back = refmod.read(tmp_path / "x.csv")
    assert np.allclose(back.signals["a"], r.signals["a"], rtol=1e-9, atol=0)   # 10 digits
    assert back.metrics == r.metrics and back.verdicts == r.verdicts
    assert not [d for d in compare(r, back) if d.failed]
