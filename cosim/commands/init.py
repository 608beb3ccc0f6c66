"""`cosim init DIR [--from-urdf FILE]`: a new workspace with one worked example that runs.

Without --from-urdf: a cart-pole declared from multibody components, an LQR designed on its
linearisation, a scenario that catches the pole from 0.1 rad (its expectations are `fit:`
targets of our own design, never claims) and a test file. With --from-urdf: the robot of the
URDF (the file is copied into models/urdf/), a joint-space PD with gravity compensation and a
scenario that moves it to and holds a pose.

    cosim init my_robot && cd my_robot
    cosim design --all && cosim run cartpole_lqr

An existing folder that is not empty is refused and left as it was.
"""
from __future__ import annotations

import re
import shutil
import sys
import tempfile
from pathlib import Path


def add_arguments(ap) -> None:
    ap.add_argument("dir", help="the new workspace's folder (created; an empty one is used)")
    ap.add_argument("--from-urdf", metavar="FILE",
                    help="start from this robot (URDF) instead of the cart-pole")
    ap.add_argument("--name", help="the workspace's name (default: the folder's name)")


def run(args) -> int:
    from ..workspace import MARKER
    target = Path(args.dir)
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        what = "is a file" if not target.is_dir() else "is not empty"
        print(f"cosim init: {target} {what}; give a new or empty folder (nothing was "
              "changed)", file=sys.stderr)
        return 2
    name = args.name or target.resolve().name
    files = {MARKER: _toml(name), ".gitignore": GITIGNORE,
             "models/__init__.py": '"""The plants of this workspace: one file each, with '
                                   'model() -> System."""\n',
             "controllers/__init__.py": '"""The controllers: system(design) -> System, and '
                                        'design() -> dict."""\n',
             "controllers/designs/.keep": "", "scenarios/reference/.keep": "",
             "scenarios/sweeps/.keep": "", "scenarios/figures/.keep": ""}
    if args.from_urdf:
        try:
            files.update(_urdf_example(Path(args.from_urdf)))
        except ValueError as e:
            print(f"cosim init: {e}", file=sys.stderr)
            return 2
    else:
        files.update(CARTPOLE)
    files["README.md"] = _readme(name, files)
    # written into a temporary folder beside the target, then renamed: a failure (a full
    # disk) leaves no half workspace
    parent = target.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=parent))
    try:
        for rel, text in files.items():
            p = tmp / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(text, bytes):
                p.write_bytes(text)
            else:
                p.write_text(text)
        from ..atomic import place_folder
        if not place_folder(tmp, target):       # an empty folder is replaced whole
            raise OSError(f"{target} was filled while the workspace was written")
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        print(f"cosim init: cannot write {target}: {e.strerror or e}", file=sys.stderr)
        return 1
    example = [f for f in files if f.startswith("scenarios/") and f.endswith(".yaml")]
    print(f"cosim init: workspace {name!r} in {target}")
    print(f"  then: cd {target} && cosim design --all && cosim run "
          f"{Path(example[0]).stem}")
    return 0


def _toml(name: str) -> str:
    return (f'# a cosim workspace (cosim init); commands run anywhere inside it find it\n'
            f'name = "{_toml_text(name)}"\n'
            f'description = "made by cosim init"\n')


def _toml_text(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def _readme(name: str, files: dict) -> str:
    models = ", ".join(sorted(Path(f).stem for f in files if f.startswith("models/")
                              and f.endswith(".py") and not f.endswith("__init__.py")))
    scen = ", ".join(sorted(Path(f).stem for f in files if f.startswith("scenarios/")
                            and f.endswith(".yaml")))
    return f"""# {name}

A cosim workspace: plants in `models/` ({models}), controllers in `controllers/` (their
designs in `controllers/designs/`), experiments in `scenarios/` ({scen}).

    cosim design --all        # compute every controller's design
    cosim fmu                 # build the FMUs into fmus/
    cosim run {scen.split(', ')[0]:<15s} # run it, results in results/
    cosim bless && cosim regress      # store references, then check against them
    python -m pytest tests    # the workspace's own tests

`fmus/`, `results/` and `report/` are generated (see .gitignore).
"""


GITIGNORE = "fmus/\nresults/\nreport/\n__pycache__/\n"

CARTPOLE_MODEL = '''"""A cart-pole from multibody components: a cart on a rail (prismatic joint along x, pushed
by a force u[1]) carrying a uniform rod on a revolute joint about y, angle 0 upright."""
from cosim.modeling.multibody import Assembly, body, effort, prismatic, revolute

CART_MASS, POLE_MASS, POLE_LENGTH = 1.0, 0.2, 0.6      # kg, kg, m


def model():
    a = Assembly("cartpole", "cart-pole from components")
    cart = prismatic(a.world, "cart", axis="x", description="cart position on the rail")
    body(cart, "cart_body", mass=CART_MASS)
    effort(cart, "force on the cart")
    pole = revolute(cart, "pole", axis="y", description="pole angle from the upward vertical")
    m, L = POLE_MASS, POLE_LENGTH
    body(pole, "pole_rod", mass=m, com=(0, 0, L / 2), inertia=(m * L**2 / 12, m * L**2 / 12, 0.0))
    return a.build()
'''

CARTPOLE_LQR = '''"""LQR for the cart-pole on the model's own linearisation at the upright equilibrium.
Weights: cart position (m), pole angle (rad), their rates, force (N); chosen for this example.
Law: u = -K (x - x_ref), r[1] the cart position set-point."""
import numpy as np

from cosim.control.designs import require
from cosim.control.laws import Reference, state_feedback
from cosim.control.linear import lqr
from models.cartpole import model

NAME = "cartpole_lqr"
Q = [10.0, 50.0, 1.0, 1.0]
R = 0.1
REFS = [Reference(0, "cart position set-point")]


def design() -> dict:
    plant = model()
    x0 = np.zeros(plant.nx)
    A, B, _, _ = plant.linearize(x0, np.zeros(plant.nu))
    K, S, E = lqr(A, B, Q, R)
    return {"controller": NAME, "law": "u = -K (x - x_ref), x_ref = [r[1], 0, 0, 0]",
            "model": "models/cartpole.py",
            "operating_point": {"x": x0, "u": [0.0], "note": "pole upright"},
            "weights": {"Q": Q, "R": R},
            "method": "continuous LQR (python-control lqr) on the model's linearisation",
            "K": K, "closed_loop_eigenvalues": {"real": np.real(E), "imag": np.imag(E)}}


def system(design: dict):
    K = require(design, "K", (1, 4))
    return state_feedback(NAME, "LQR of the cart-pole", model(), K, REFS)
'''

CARTPOLE_SCENARIO = '''name: cartpole_lqr
description: "Cart-pole (models/cartpole.py), LQR catches the pole from 0.1 rad off upright."
stop_time: 5
step: 1.0e-3
record_step: 1.0e-2
components:
  plant:
    fmu: cartpole
    interface: model-exchange
    start: {pole: {value: 0.1, unit: rad}}
  ctrl: {fmu: cartpole_lqr, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
signals:
  cart_ref: {constant: 0, unit: m}
connections:
  - plant.x -> ctrl.x
  - cart_ref -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u]
plots:
  - {title: "cart position", signals: ["plant.x[1]"], unit: m}
  - {title: "pole angle", signals: ["plant.x[2]"], unit: deg}
  - {title: "force", signals: [ctrl.u], unit: N}
# targets of our own design (fit:), never counted as reproduced claims
expect:
  - {metric: balanced, signals: ["plant.x[2]"], is: true, limit: 0.35, tol: 0.002,
     fit: "the LQR holds the pole within 20 deg and brings it upright"}
  - {metric: settling_time, signals: ["plant.x[2]"], reference: 0, band: 2%, below: 3.0,
     fit: "the pole angle settles within 3 s (2 % band)"}
  - {metric: final_value, signal: "plant.x[1]", between: [-0.01, 0.01],
     fit: "the cart returns to its set-point (within 1 cm)"}
'''

CARTPOLE_TEST = '''"""Checks of the worked example against answers found without the tool."""
import numpy as np

from cosim.workspace import load_system
from models.cartpole import CART_MASS, POLE_LENGTH, POLE_MASS


def test_upright_falls_at_the_rate_of_a_rod_on_a_free_cart():
    """The linearisation's unstable eigenvalue equals the textbook one of a uniform rod on a
    cart that moves freely: lambda^2 = g m c (M + m) / ((M + m)(I + m c^2) - (m c)^2),
    c = L/2, I = m L^2/12."""
    plant = load_system("cartpole")
    M, m, L, g = CART_MASS, POLE_MASS, POLE_LENGTH, 9.81
    c, inertia = L / 2, POLE_MASS * POLE_LENGTH**2 / 12
    lam = np.sqrt(g * m * c * (M + m) / ((M + m) * (inertia + m * c**2) - (m * c) ** 2))
    A, B, _, _ = plant.linearize(np.zeros(plant.nx), np.zeros(plant.nu))
    assert np.isclose(max(np.linalg.eigvals(A).real), lam, rtol=1e-9)


def test_the_designed_loop_is_stable():
    import yaml
    from pathlib import Path
    design = yaml.safe_load((Path(__file__).parents[1] / "controllers" / "designs" /
                             "cartpole_lqr.yaml").read_text())
    plant = load_system("cartpole")
    A, B, _, _ = plant.linearize(np.zeros(plant.nx), np.zeros(plant.nu))
    K = np.asarray(design["K"], dtype=float)
    assert max(np.linalg.eigvals(A - B @ K).real) < 0
'''

CARTPOLE = {"models/cartpole.py": CARTPOLE_MODEL, "controllers/cartpole_lqr.py": CARTPOLE_LQR,
            "scenarios/cartpole_lqr.yaml": CARTPOLE_SCENARIO,
            "tests/test_cartpole.py": CARTPOLE_TEST}


def _ident(s: str) -> str:
    s = re.sub(r"\W", "_", s).strip("_").lower() or "robot"
    return s if not s[0].isdigit() else f"robot_{s}"


def _urdf_example(path: Path) -> dict:
    """models/<robot>.py (from_urdf of the copied file), a PD + gravity compensation and a
    scenario that moves to a pose 0.1 rad from its start and holds it."""
    import xml.etree.ElementTree as ET
    if not path.is_file():
        raise ValueError(f"--from-urdf {path}: no such file")
    try:
        root = ET.fromstring(path.read_bytes())
    except ET.ParseError as e:
        raise ValueError(f"{path}:{e.position[0]}: not valid XML ({e})") from None
    if root.tag != "robot":
        raise ValueError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    robot = _ident(root.get("name") or path.stem)
    from ..modeling import ModelError
    from ..modeling.multibody.urdf import from_urdf
    try:
        plant = from_urdf(path)
    except ModelError as e:
        raise ValueError(str(e)) from None
    n = plant.nu
    names = [v.name for v in plant.states[:n]]
    limits = {j.get("name"): j.find("limit") for j in root.iter("joint")}
    start = []
    for nm in names:
        lim = limits.get(nm)
        lo = float(lim.get("lower", "nan")) if lim is not None else float("nan")
        hi = float(lim.get("upper", "nan")) if lim is not None else float("nan")
        mid = 0.5 * (lo + hi) if lo < hi else 0.0
        start.append(round(mid, 3))
    pose = [round(s + 0.1, 3) for s in start]
    model = f'''"""The robot of models/urdf/{path.name}, imported with from_urdf (joint positions and
velocities as states, joint efforts as inputs u[1..{n}] in the file's order of movable joints)."""
from pathlib import Path

from cosim.modeling.multibody.urdf import from_urdf

URDF = Path(__file__).parent / "urdf" / {path.name!r}


def model():
    return from_urdf(URDF, name={robot!r})
'''
    ctrl = f'''"""Joint-space PD with gravity compensation for {robot}: u = Kp (r - q) - Kd q' + g(q), g
from the plant's own inverse dynamics. Gains chosen for this example (no tuning run)."""
from cosim.control.laws import pd_gravity_compensation
from models.{robot} import model

NAME = "{robot}_pd"
KP, KD = 200.0, 40.0


def design() -> dict:
    return {{"controller": NAME, "law": "u = Kp (r - q) - Kd q' + g(q)",
            "model": "models/{robot}.py", "Kp": KP, "Kd": KD, "saw": []}}


def system(design: dict):
    return pd_gravity_compensation(NAME, "PD + gravity compensation of {robot}", model(),
                                   Kp=design["Kp"], Kd=design["Kd"])
'''
    refs = "\n".join(f"  r{i}: {{constant: {v}, unit: rad}}" for i, v in enumerate(pose, 1))
    conns = "\n".join(f"  - r{i} -> ctrl.r[{i}]" for i in range(1, n + 1))
    starts = ", ".join(f"{nm}: {{value: {v}, unit: rad}}" for nm, v in zip(names, start))
    finals = "\n".join(
        f'  - {{metric: final_value, signal: "plant.x[{i}]", between: [{v - 0.01:.3f}, '
        f'{v + 0.01:.3f}],\n     fit: "joint {nm} reaches its set-point (within 0.01 rad)"}}'
        for i, (nm, v) in enumerate(zip(names, pose), 1))
    scenario = f'''name: {robot}_hold
description: "{robot} from its URDF, PD + gravity compensation moves it 0.1 rad per joint and holds the pose."
stop_time: 3
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {{fmu: {robot}, interface: model-exchange, start: {{{starts}}}}}
  ctrl: {{fmu: {robot}_pd, interface: model-exchange}}
solver: {{method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}}
signals:
{refs}
connections:
  - plant.x -> ctrl.x
{conns}
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u]
# targets of our own design (fit:), never counted as reproduced claims
expect:
{finals}
'''
    test = f'''"""Checks of {robot}: its gravity torques are those the controller cancels."""
import numpy as np

from cosim.workspace import load_system


def test_at_rest_on_the_set_point_the_command_is_the_gravity_torque():
    """At q = r and q' = 0 the command is the gravity torque, so the plant's own dynamics give
    zero accelerations there: the controller cancels gravity exactly."""
    plant = load_system({robot!r})
    import yaml
    from pathlib import Path
    design = yaml.safe_load((Path(__file__).parents[1] / "controllers" / "designs" /
                             "{robot}_pd.yaml").read_text())
    from controllers.{robot}_pd import system
    ctrl = system(design)
    n = plant.nu
    q = np.array({start!r})
    u = np.asarray(ctrl.output([], np.r_[q, np.zeros(n), q])).ravel()
    xdot = np.asarray(plant.rhs(np.r_[q, np.zeros(n)], u)).ravel()
    assert np.max(np.abs(xdot[n:])) < 1e-9
'''
    return {f"models/urdf/{path.name}": path.read_bytes(), f"models/{robot}.py": model,
            f"controllers/{robot}_pd.py": ctrl, f"scenarios/{robot}_hold.yaml": scenario,
            f"tests/test_{robot}.py": test}
