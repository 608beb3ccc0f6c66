"""Designs travel with their FMU: a controller FMU carries what its design saw, its gains and
the design file's hash (resources/provenance.json and a model-description tool entry, FMI 2.0
and 3.0), so the in-sample refusal holds for a scenario file in any folder and for any copy
of the FMU; an FMU whose provenance cannot be read is said once and judged as before."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
import yaml

from cosim.scenario import ScenarioError, load

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "controllers" / "designs" / "trlm_pid.yaml"


def _what() -> str:
    """The DE's cost run as the design file names it (read here, not through cosim)."""
    (run,) = yaml.safe_load(DESIGN.read_text())["saw"]
    return run["what"]


def refusal(line: int) -> str:
    """The in-sample refusal of the probe, word for word as it reads inside scenarios/."""
    return (f"{line}: this claim is judged on 0-5 s of a run the design of trlm_pid saw "
            f"({_what()}; controllers/designs/trlm_pid.yaml, saw:): label it fit: (a design "
            "target, not counted as reproduced) or judge it on a run the design did not see")


def probe_text(plant="trlm", ctrl="trlm_pid") -> tuple[str, int]:
    """scenarios/trlm_pid_step.yaml (the DE's own step run) with its first fit made a claim,
    and the line of that claim."""
    text = (ROOT / "scenarios" / "trlm_pid_step.yaml").read_text()
    text = text.replace("name: trlm_pid_step", "name: probe", 1)
    text = text.replace("fmu: trlm_pid\n", f"fmu: {ctrl}\n", 1)
    text = text.replace("fmu: trlm\n", f"fmu: {plant}\n", 1)
    i = text.index('fit: "th1 reaches')
    text = text[:i] + "claim" + text[i + 3:]
    return text, text[:text.rindex("  - {", 0, i)].count("\n") + 1


def cosim(args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def _outside(tmp_path):
    assert ROOT not in tmp_path.resolve().parents     # a folder outside the checkout
    return tmp_path


def test_the_des_own_step_is_refused_from_a_folder_outside_the_checkout_as_inside(fmu, tmp_path):
    ctrl, plant = fmu("trlm_pid"), fmu("trlm")
    # inside: a scenarios/ folder of the project layout, FMUs by name from the checkout
    proj = tmp_path / "proj"
    (proj / "scenarios").mkdir(parents=True)
    text, line = probe_text()
    (proj / "scenarios" / "probe.yaml").write_text(text)
    inside = cosim(["run", "--out", str(tmp_path / "out"), str(proj / "scenarios" / "probe.yaml")],
                   ROOT)
    # outside: any folder, no controllers/designs/ anywhere near, the project's FMUs by path
    away = _outside(tmp_path) / "somewhere" / "else"
    away.mkdir(parents=True)
    (away / "probe.yaml").write_text(probe_text(plant, ctrl)[0])
    outside = cosim(["run", "--out", str(tmp_path / "out"), "probe.yaml"], away)
    assert inside.returncode == 2 and outside.returncode == 2, (inside.stderr, outside.stderr)
    assert inside.stderr == f"{proj / 'scenarios' / 'probe.yaml'}:{refusal(line)}\n"
    assert outside.stderr == f"probe.yaml:{refusal(line)}\n"
    assert not list((tmp_path / "out").rglob("*.*"))      # refused before anything ran


def test_a_renamed_copy_of_the_fmus_elsewhere_still_refuses(fmu, tmp_path, capsys):
    lib = _outside(tmp_path) / "lib"
    lib.mkdir()
    ctrl, plant = lib / "my_controller.fmu", lib / "my_robot.fmu"
    shutil.copy(fmu("trlm_pid"), ctrl)
    shutil.copy(fmu("trlm"), plant)
    (tmp_path / "work").mkdir()
    f = tmp_path / "work" / "probe.yaml"
    text, line = probe_text(plant, ctrl)
    f.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load(f)
    assert str(err.value) == f"{f}:{refusal(line)}"
    assert capsys.readouterr().err == ""                  # our FMUs: nothing to warn about


def test_the_provenance_holds_the_design_files_gains_runs_and_hash(fmu):
    with zipfile.ZipFile(fmu("trlm_pid")) as z:
        raw = z.read("resources/provenance.json")
        md = ET.fromstring(z.read("modelDescription.xml"))
    prov = json.loads(raw)
    design = yaml.safe_load(DESIGN.read_text())
    gains = prov["gains"]
    for j, ch in enumerate(design["channels"], start=1):
        for k in ("Kp", "Ki", "Kd", "v_max"):
            assert gains[f"{k}[{j}]"] == ch[k], (k, j)
        assert gains[f"Tf[{j}]"] == design["filter_and_antiwindup"]["Tf_s"]
        assert gains[f"Tt[{j}]"] == design["filter_and_antiwindup"]["Tt_s"]
    assert prov["saw"] == design["saw"]
    assert prov["design"]["sha256"] == hashlib.sha256(DESIGN.read_bytes()).hexdigest()
    # the modelDescription names the file and its hash; the gains are the FMU's start values
    (tool,) = [t for t in md.iter("Tool") if t.get("name") == "cosim.provenance"]
    d = tool.find("Design")
    assert d.get("file") == "resources/provenance.json"
    assert d.get("sha256") == hashlib.sha256(raw).hexdigest()
    assert d.get("designSha256") == prov["design"]["sha256"] and d.get("controller") == "trlm_pid"
    starts = {v.get("name"): float(v.find("Real").get("start"))
              for v in md.iter("ScalarVariable") if v.get("causality") == "parameter"}
    assert all(starts[k] == v for k, v in gains.items())


def test_an_lqr_fmu_carries_its_gain_matrix_and_that_it_saw_no_run(fmu):
    with zipfile.ZipFile(fmu("dip_payload_lqr")) as z:
        prov = json.loads(z.read("resources/provenance.json"))
    design = yaml.safe_load((ROOT / "controllers" / "designs" / "dip_payload_lqr.yaml").read_text())
    K = design["K"]
    assert {f"K[{i},{j}]": K[i - 1][j - 1] for i in range(1, len(K) + 1)
            for j in range(1, len(K[0]) + 1)}.items() <= prov["gains"].items()
    assert prov["saw"] == [] == design["saw"]


def test_two_builds_give_the_same_bytes_and_fmi3_carries_the_provenance_too(tmp_path):
    from cosim.fmi import build_fmu
    from cosim.workspace import load_system
    a = build_fmu(load_system("trlm_pid"), tmp_path / "a", force=True)
    b = build_fmu(load_system("trlm_pid"), tmp_path / "b", force=True)
    assert a.read_bytes() == b.read_bytes()
    a3 = build_fmu(load_system("trlm_pid"), tmp_path / "a3", force=True, fmi=3)
    b3 = build_fmu(load_system("trlm_pid"), tmp_path / "b3", force=True, fmi=3)
    assert a3.read_bytes() == b3.read_bytes()
    with zipfile.ZipFile(a) as z2, zipfile.ZipFile(a3) as z3:
        assert z3.read("resources/provenance.json") == z2.read("resources/provenance.json")
        md3 = ET.fromstring(z3.read("modelDescription.xml"))
    (ann,) = [x for x in md3.iter("Annotation") if x.get("type") == "cosim.provenance"]
    assert ann.find("Design").get("controller") == "trlm_pid"
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(a)) == [] and validate_fmu(str(a3)) == []
    # the 3.0 build refuses the DE's own step as the 2.0 one does
    f = tmp_path / "probe.yaml"
    text, line = probe_text(ROOT / "fmus" / "trlm.fmu", a3)
    f.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load(f)
    assert str(err.value) == f"{f}:{refusal(line)}"


def test_a_provenance_file_changed_inside_the_fmu_is_not_believed(fmu, tmp_path, capsys):
    """Someone edits resources/provenance.json to drop the DE's run: its sha256 no longer is
    the one the modelDescription names, so it is said, and not used."""
    src = fmu("trlm_pid")
    bad = _outside(tmp_path) / "trlm_pid.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "resources/provenance.json":
                prov = json.loads(data)
                prov["saw"] = []
                data = json.dumps(prov).encode()
            zout.writestr(info, data)
    f = tmp_path / "probe.yaml"
    f.write_text(probe_text(ROOT / "fmus" / "trlm.fmu", bad)[0])
    load(f)                                   # no design file beside: judged as a claim
    (w,) = capsys.readouterr().err.splitlines()
    assert w.startswith(f"warning: {bad}: resources/provenance.json does not match the sha256")


def test_a_foreign_fmu_is_said_once_and_its_claim_judged(tmp_path):
    from tests.fmi_models.c_fmu import build_c_fmu
    decay = build_c_fmu("decay")               # hand-written C, no provenance
    f = _outside(tmp_path) / "decay_claim.yaml"
    f.write_text(f"""name: decay_claim
stop_time: 3
step: 0.01
components:
  ctrl: {{fmu: {decay}, interface: co-simulation}}
record: [ctrl.y]
expect:
  - {{metric: final_value, signal: ctrl.y, below: 0.06, claim: "decays to e^-3"}}
""")
    r = cosim(["run", "--out", str(tmp_path / "out"), f.name], tmp_path)
    assert r.returncode == 0, r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and str(decay) in warnings[0] and "foreign FMU" in warnings[0]
    (e,) = json.loads((tmp_path / "out" / "decay_claim" / "decay_claim.json").read_text())[
        "expectations"]
    # x' = -x, one explicit Euler step of 0.01 s per step: x(3) = 0.99^300
    assert e["kind"] == "claim" and e["holds"] and e["value"] == pytest.approx(0.99 ** 300,
                                                                               rel=1e-9)


def test_our_controller_built_without_provenance_is_said_once_and_judged_as_before(tmp_path,
                                                                                  capsys):
    """One of ours built before FMUs carried provenance: it is said once, and its claims are
    judged as written wherever the scenario is (`make fmus` rebuilds it with provenance)."""
    from cosim.fmi import build_fmu
    from cosim.workspace import load_system
    system = load_system("trlm_pid")
    system.provenance = None
    old = build_fmu(system, _outside(tmp_path) / "old")
    with zipfile.ZipFile(old) as z:
        assert "resources/provenance.json" not in z.namelist()
    plant = ROOT / "fmus" / "trlm.fmu"
    text, line = probe_text(plant, old)
    proj = tmp_path / "proj"
    (proj / "scenarios").mkdir(parents=True)
    (proj / "controllers" / "designs").mkdir(parents=True)
    shutil.copy(DESIGN, proj / "controllers" / "designs")
    inside = proj / "scenarios" / "probe.yaml"
    inside.write_text(text)
    load(inside)
    away = tmp_path / "away.yaml"
    away.write_text(text.replace("name: probe", "name: away"))
    load(away)
    load(away)
    err_lines = capsys.readouterr().err.splitlines()
    assert len(err_lines) == 1 and err_lines[0].startswith(f"warning: {old}: a controller FMU "
                                                           "without its design's provenance")


def test_a_controller_fmu_not_built_yet_is_judged_by_the_design_file_beside(tmp_path, capsys):
    """Before `make fmus` (a fresh checkout) the design file beside the scenarios still
    refuses the claim, silently: the run itself reports the missing FMU."""
    proj = _outside(tmp_path) / "proj"
    (proj / "scenarios").mkdir(parents=True)
    (proj / "controllers" / "designs").mkdir(parents=True)
    shutil.copy(DESIGN, proj / "controllers" / "designs")
    f = proj / "scenarios" / "probe.yaml"
    text, line = probe_text(ROOT / "fmus" / "trlm.fmu", proj / "fmus" / "trlm_pid.fmu")
    f.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load(f)
    assert str(err.value) == f"{f}:{refusal(line)}" and capsys.readouterr().err == ""
