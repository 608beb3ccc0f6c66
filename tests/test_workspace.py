"""The installed tool on workspaces it did not come with (issue 24): `cosim init` in a folder
outside the checkout, a URDF robot and a second controller of the user's, the whole cycle
design -> fmu -> run -> sweep -> report -> bless -> regress through the `cosim` command, and
nothing written inside the checkout."""
from __future__ import annotations

import csv
import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

COSIM = Path(sys.executable).parent / "cosim"      # the console script `make venv` installs


def _cosim(*args, cwd, env=None, timeout=600):
    e = dict(os.environ)
    e.pop("COSIM_WORKSPACE", None)
    e.update(env or {})
    return subprocess.run([str(COSIM), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=e)


def _ok(p):
    assert p.returncode == 0 and "Traceback" not in p.stderr, (p.args, p.stdout, p.stderr)
    return p


def _git_status():
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                          capture_output=True, text=True, check=True).stdout


def _tree_hash(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    """A folder outside the checkout (pytest's temporary folders are under /tmp)."""
    d = tmp_path_factory.mktemp("elsewhere")
    assert ROOT not in d.resolve().parents
    return d


def test_cosim_is_installed_with_every_verb():
    assert COSIM.is_file(), "make venv installs the project (pip install -e .)"
    p = _ok(_cosim("--help", cwd="/"))
    for verb in ("run", "check", "list", "sweep", "margin", "compare", "export-ssp", "report",
                 "regress", "bless", "design", "fmu", "init"):
        assert f"    {verb} " in p.stdout, verb
    v = _ok(_cosim("--version", cwd="/"))
    from cosim import __version__
    assert v.stdout.strip() == f"cosim {__version__}"
    # importable from any folder, the same package as the checkout's (editable install)
    q = subprocess.run([sys.executable, "-c", "import cosim; print(cosim.__file__)"], cwd="/",
                       capture_output=True, text=True, check=True)
    assert Path(q.stdout.strip()).resolve() == ROOT / "cosim" / "__init__.py"


def test_cartpole_workspace_runs_out_of_the_box(outside):
    before = _git_status()
    ws = outside / "cartpole_ws"
    _ok(_cosim("init", ws, cwd=outside))
    assert (ws / "cosim.toml").is_file() and (ws / "controllers" / "designs").is_dir()
    _ok(_cosim("design", "--all", cwd=ws))
    # found from a subfolder, as git finds a repository; the run builds the FMUs it misses
    p = _ok(_cosim("run", "cartpole_lqr", cwd=ws / "scenarios"))
    assert "PASS: 3 hold" in p.stdout
    assert "fmus/cartpole.fmu missing: building it from models/cartpole.py" in p.stderr
    _ok(_cosim("fmu", cwd=ws / "scenarios"))        # up to date: nothing rebuilt
    assert (ws / "results" / "cartpole_lqr" / "cartpole_lqr.csv").is_file()
    assert (ws / "fmus" / "cartpole.fmu").is_file()
    # the workspace's own tests pass (the pole's unstable eigenvalue against the textbook)
    t = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        "-p", "no:xdist", "tests"], cwd=ws, capture_output=True, text=True)
    assert t.returncode == 0 and "2 passed" in t.stdout, t.stdout + t.stderr
    # --workspace and COSIM_WORKSPACE from a folder that is no workspace
    _ok(_cosim("--workspace", ws, "check", "cartpole_lqr", cwd=outside))
    _ok(_cosim("check", "cartpole_lqr", cwd=outside, env={"COSIM_WORKSPACE": str(ws)}))
    assert _git_status() == before


SECOND_CONTROLLER = '''"""A softer PD + gravity compensation of the same robot, written by the user."""
from cosim.control.laws import pd_gravity_compensation
from controllers.ur5_pd import KD  # noqa: F401  (one controller importing another)
from models.ur5 import model

NAME = "ur5_soft"


def design() -> dict:
    return {"controller": NAME, "law": "u = Kp (r - q) - Kd q' + g(q)",
            "model": "models/ur5.py", "Kp": 60.0, "Kd": 20.0, "saw": []}


def system(design):
    return pd_gravity_compensation(NAME, "soft PD + gravity compensation", model(),
                                   Kp=design["Kp"], Kd=design["Kd"])
'''


def test_urdf_workspace_whole_cycle_through_the_installed_command(outside):
    from cosim.modeling.multibody.robot_data import missing_reason, urdf_path
    urdf = urdf_path("ur5")
    if urdf is None:
        pytest.skip(missing_reason())
    before = _git_status()
    ws = outside / "ur5_ws"
    _ok(_cosim("init", ws, "--from-urdf", urdf, cwd=outside))
    (ws / "controllers" / "ur5_soft.py").write_text(SECOND_CONTROLLER)
    hold = (ws / "scenarios" / "ur5_hold.yaml").read_text()
    (ws / "scenarios" / "ur5_soft_hold.yaml").write_text(
        hold.replace("name: ur5_hold", "name: ur5_soft_hold")
            .replace("fmu: ur5_pd,", "fmu: ur5_soft,").replace("stop_time: 3", "stop_time: 6"))
    p = _ok(_cosim("design", "--all", cwd=ws))
    # discovered, and designed after the controller it imports
    assert p.stdout.index("ur5_pd") < p.stdout.index("ur5_soft")
    _ok(_cosim("fmu", cwd=ws))
    p = _ok(_cosim("run", "ur5_hold", "ur5_soft_hold", cwd=ws))
    assert "ur5_hold       PASS: 6 hold" in p.stdout and "ur5_soft_hold  PASS: 6 hold" in p.stdout
    # PD + the exact gravity torque: no steady-state error, whatever the gains
    with open(ws / "results" / "ur5_soft_hold" / "ur5_soft_hold.csv") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    pose = [float(v) for v in __import__("re").findall(r"constant: ([-0-9.]+)", hold)]
    last = [float(v) for v in rows[-1][1:7]]
    assert max(abs(a - b) for a, b in zip(last, pose)) < 1e-3, (last, pose)
    s = _ok(_cosim("sweep", "ur5_hold", "--vary", "plant.shoulder_pan_joint=0:0.2:3",
                   "--serial", "-q", cwd=ws))
    table = ws / "results" / "sweeps" / "sweep_ur5_hold" / "sweep_ur5_hold.csv"
    assert table.is_file(), s.stdout
    with open(table) as f:
        points = list(csv.DictReader(f))
    assert len(points) == 3 and {r["status"] for r in points} == {"ok"}, points
    r = _ok(_cosim("report", "--no-run", cwd=ws))
    assert (ws / "report" / "index.html").is_file() and "ur5_soft" in \
        (ws / "report" / "claims.md").read_text()
    _ok(_cosim("bless", cwd=ws))
    assert (ws / "scenarios" / "reference" / "ur5_soft_hold.csv").is_file()
    g = _ok(_cosim("regress", cwd=ws))
    assert "0 of 2 scenarios differ" in g.stdout, g.stdout
    assert _git_status() == before, "nothing is written inside the checkout"
    del r


def test_init_refuses_a_folder_that_is_not_empty(outside):
    d = outside / "taken"
    d.mkdir()
    (d / "notes.txt").write_text("mine\n")
    (d / "models").mkdir()
    (d / "models" / "x.py").write_text("print('mine')\n")
    h = _tree_hash(d)
    p = _cosim("init", d, cwd=outside)
    assert p.returncode == 2 and "not empty" in p.stderr and p.stderr.count("\n") == 1
    assert _tree_hash(d) == h


def _ws(outside, name, toml='name = "t"\n'):
    d = outside / name
    (d / "models").mkdir(parents=True)
    (d / "controllers").mkdir()
    (d / "cosim.toml").write_text(toml)
    (d / "models" / "__init__.py").write_text("")
    (d / "controllers" / "__init__.py").write_text("")
    return d


def _one_line(p, *words):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    err = p.stderr.strip()
    assert "\n" not in err and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)


def test_two_models_of_one_name_are_refused(outside):
    d = _ws(outside, "twice")
    (d / "models" / "arm.py").write_text("def model():\n    pass\n")
    (d / "controllers" / "arm.py").write_text("def system(design):\n    pass\n")
    _one_line(_cosim("fmu", cwd=d), "arm.py:1", "declared twice", "models/arm.py")


def test_unknown_key_in_cosim_toml(outside):
    d = _ws(outside, "badtoml", 'name = "t"\n\nscenario_dir = "elsewhere"\n')
    _one_line(_cosim("list", cwd=d), "cosim.toml:3", "unknown key 'scenario_dir'", "name")


def test_model_file_that_raises_on_import(outside):
    d = _ws(outside, "raising")
    (d / "models" / "broken.py").write_text("import math\n\nLENGTH = 1 / 0\n\n"
                                            "def model():\n    pass\n")
    _one_line(_cosim("fmu", "broken", cwd=d), "models/broken.py:3", "ZeroDivisionError")


def test_module_entry_points_are_the_verbs(outside):
    """`python -m cosim.fmi X` behaves as `cosim fmu X`: the same output and exit code."""
    a = subprocess.run([sys.executable, "-m", "cosim.fmi", "no_such_model"], cwd=ROOT,
                       capture_output=True, text=True)
    b = _cosim("fmu", "no_such_model", cwd=ROOT)
    assert (a.returncode, a.stdout, a.stderr) == (b.returncode, b.stdout, b.stderr)
    assert a.returncode == 2 and "no model or controller named 'no_such_model'" in a.stderr
