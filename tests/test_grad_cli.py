"""`cosim grad` (cosim/grad_cli.py): the table, the JSON beside it, one-line refusals."""
from __future__ import annotations

import json

import pytest

from cosim import grad_cli


def test_grad_prints_units_and_writes_json_that_matches_the_api(tmp_path, capsys):
    out = tmp_path / "g.json"
    rc = grad_cli.cli(["dip_lqr_ic1", "--measure",
                       "{metric: sum_sq, signals: ['plant.x[1]', 'plant.x[2]', 'plant.x[3]'], "
                       "window: [0, 5], scale: 1000}",
                       "--wrt", "ctrl.K[1,1],plant.m3", "--json", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "m^2/kg" in text and "exact" in text
    doc = json.loads(out.read_text())
    rows = {r["wrt"]: r for r in doc["gradient"]}
    assert rows["plant.m3"]["unit"] == "m^2/kg"
    from cosim.master import Session, load_plan
    with Session(load_plan("scenarios/dip_lqr_ic1.yaml")) as s:
        G = s.gradient(doc["measure_spec"], ["ctrl.K[1,1]", "plant.m3"])
    assert rows["plant.m3"]["value"] == G.grad["plant.m3"] != 0
    # the values it was taken at: the scenario's payload (0.432 kg) and the FMU's gain
    assert doc["parameters"]["plant.m3"]["value"] == 0.432 == G.at["plant.m3"]
    from fmpy import read_model_description
    md = read_model_description("fmus/dip_payload_lqr.fmu")
    k11 = next(float(v.start) for v in md.modelVariables if v.name == "K[1,1]")
    assert doc["parameters"]["ctrl.K[1,1]"]["value"] == k11
    assert not list(tmp_path.glob(".g.json.*"))           # no temporary left


def test_grad_writes_the_recorded_sensitivities(tmp_path):
    rc = grad_cli.cli(["dip_lqr_ic1", "--measure", "final:plant.x[1]", "--wrt", "plant.m3",
                       "--out", str(tmp_path), "--sensitivities"])
    assert rc == 0
    lines = (tmp_path / "dip_lqr_ic1/sensitivities.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[:2] == ["time", "d(plant.x[1])/d(plant.m3)"]
    assert lines[1].split(",")[1] == "m/kg"
    last = [float(x) for x in lines[-1].split(",")]
    doc = json.loads((tmp_path / "dip_lqr_ic1/gradient_final.json").read_text())
    # the final value's gradient is the last sample of the recorded sensitivity
    assert last[1] == doc["gradient"][0]["value"]


@pytest.mark.parametrize("argv, says", [
    (["trlm_pid_step", "--measure", "settling_time:plant.x[1]", "--wrt", "ctrl.Kp[1]"],
     "not differentiable"),
    (["trlm_pid_step", "--measure", "itae:plant.x[1]", "--wrt", "ctrl.u[1]"],
     "not a parameter"),
    (["trlm_pid_step", "--measure", "itae", "--wrt", "ctrl.Kp[1]"], "metric:signal"),
    (["trlm_pid_step", "--measure", "itae:plant.x[1]", "--wrt", "ctrl.Kp[1]",
      "--window", "a,b"], "--window"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, says):
    rc = grad_cli.cli(argv + ["--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and says in err and "\n" not in err and "Traceback" not in err
