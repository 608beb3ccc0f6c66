"""Animations of recorded motion (cosim.animation): the frames a page draws against the
hand-written kinematics of the papers' robots, a run writing its page beside its CSV, the page
self-contained and deterministic, and, in Debian's chromium (headless), a page that loads
without console errors, shows the robot and plays in real time."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.animation import animate, animation
from cosim.animation.html import page, write
from tests.conftest import load_any_system
from tests.test_report import _chromium

ROOT = Path(__file__).resolve().parents[1]
rng = np.random.default_rng(26)


def _poses(name, x):
    from cosim.animation.scene import frame_poses
    return frame_poses(load_any_system(name), x)


def test_dip_frames_follow_the_cart_and_both_absolute_link_angles():
    """Payload at y + L sin(theta) + L0 sin(phi), height L cos(theta) + L0 cos(phi) (both
    angles from the upward vertical, positive towards +x: the paper's eqs. (2)-(4))."""
    L, L0 = 0.37, 0.36
    x = np.column_stack([rng.uniform(-0.5, 0.5, 20), rng.uniform(-3, 3, 20),
                         rng.uniform(-3, 3, 20), np.zeros((20, 3))])
    P = _poses("dip_payload", x)
    y, th, ph = x[:, 0], x[:, 1], x[:, 2]
    tip = np.einsum("tij,j->ti", P["phi"][:, :, :3], [0, 0, L0]) + P["phi"][:, :, 3]
    np.testing.assert_allclose(tip[:, 0], y + L * np.sin(th) + L0 * np.sin(ph), atol=1e-14)
    np.testing.assert_allclose(tip[:, 2], L * np.cos(th) + L0 * np.cos(ph), atol=1e-14)
    np.testing.assert_allclose(P["y"][:, 0, 3], y, atol=1e-15)
    for R in P["phi"][:, :, :3]:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)


def test_trlm_frames_follow_the_relative_joint_angles():
    """Bar ends of a chain hanging from the downward vertical: end 3 at
    (sum d_i sin(th1+..+th_i), -sum d_i cos(th1+..+th_i)) in the (y, z) plane."""
    d = [1.0, 0.8, 0.6]
    q = rng.uniform(-3, 3, (20, 3))
    x = np.zeros((20, 6))
    x[:, 0::2] = q
    P = _poses("trlm", x)
    a = np.cumsum(q, axis=1)
    np.testing.assert_allclose(P["bar3_end"][:, 1, 3], (d * np.sin(a)).sum(axis=1), atol=1e-13)
    np.testing.assert_allclose(P["bar3_end"][:, 2, 3], -(d * np.cos(a)).sum(axis=1), atol=1e-13)


def test_coaxial_wheel_rolls_and_furuta_pendulum_tip_moves_with_the_arm():
    r = 0.15
    x = np.zeros((5, 8))
    x[:, 0] = rng.uniform(-1, 1, 5)          # theta1
    x[:, 3] = rng.uniform(-9, 9, 5)          # wheel angle relative to body 1
    P = _poses("coaxial_arm", x)
    np.testing.assert_allclose(P["axle"][:, 0, 3], r * (x[:, 3] + x[:, 0]), atol=1e-14)
    np.testing.assert_allclose(P["axle"][:, 2, 3], r, atol=1e-15)
    # the wheel frame turns by the absolute wheel angle phi + theta1 about y
    ang = np.arctan2(P["wheel_angle"][:, 0, 2], P["wheel_angle"][:, 0, 0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (ang - x[:, 3] - x[:, 0]))), 0, atol=1e-12)
    arm, pend = rng.uniform(-3, 3, 5), rng.uniform(-3, 3, 5)
    P = _poses("furuta", np.column_stack([arm, pend, np.zeros((5, 2))]))
    Lr = 0.085
    np.testing.assert_allclose(P["pendulum"][:, :2, 3],
                               np.column_stack([Lr * np.cos(arm), Lr * np.sin(arm)]), atol=1e-15)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, fmu):
    """dip_lqr_ic1 run and written as `cosim run` writes it."""
    fmu("dip_payload"), fmu("dip_payload_lqr")
    out = tmp_path_factory.mktemp("results")
    p = subprocess.run([sys.executable, "-m", "cosim", "run", "--out", str(out), "dip_lqr_ic1"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return out / "dip_lqr_ic1"


def test_a_run_writes_its_animation_beside_its_csv(run_dir):
    html = run_dir / "dip_lqr_ic1.html"
    assert html.is_file()
    text = html.read_text()
    data = json.loads(re.search(r'<script type="application/json" id="cosim-data">(.*?)'
                                r'</script>', text, re.S).group(1))
    import csv
    with open(run_dir / "dip_lqr_ic1.csv", newline="") as f:
        rows = list(csv.reader(f))
    t = np.array([float(r[0]) for r in rows[1:]])
    np.testing.assert_allclose(data["time"], t, atol=1e-9)      # every recorded sample
    y = np.array([float(r[rows[0].index("plant.x[1] [m]")]) for r in rows[1:]])
    cart = np.array(data["poses"]["y"]).reshape(-1, 12)[:, 3]
    np.testing.assert_allclose(cart, y, atol=1e-6)               # the cart where the CSV says
    # self-contained: no script, style or image fetched from anywhere
    assert not re.search(r'<(script|link|img)[^>]+(src|href)=', text)
    assert "three.js Authors" in text or "THREE" in text
    # animate() serves the page that is there; rewritten from the CSV it is the same bytes
    assert animate(run_dir) == html
    before = html.read_bytes()
    html.unlink()
    assert animate(run_dir).read_bytes() == before


def test_animate_names_what_is_missing_in_one_line(tmp_path):
    from cosim.animation import AnimationError
    with pytest.raises(AnimationError, match=r"no results of a run named 'nothing_here'"):
        animate("nothing_here", out_root=tmp_path)
    system = load_any_system("furuta")
    from cosim.animation.shapes import box
    with pytest.raises(AnimationError, match="geometry names frame 'nowhere'; the model's "
                                             "frames are world, arm, pendulum"):
        animation(system, [box("nowhere", (1, 1, 1))], [0.0], np.zeros((1, 4)), "t")
    from cosim.animation.scene import states_from_signals
    with pytest.raises(AnimationError, match=r"neither plant.x\[2\] nor plant.pendulum"):
        states_from_signals(system, "plant", {"plant.x[1]": np.zeros(3)})


PROBE = """<script>
window.__errors = [];
window.addEventListener("error", function (e) { window.__errors.push(String(e.message)); });
var __ce = console.error;
console.error = function () { window.__errors.push(Array.prototype.join.call(arguments, " "));
                              __ce.apply(console, arguments); };
window.addEventListener("load", function () {
  var a = window.cosimAnimation, s0 = a.state();
  a.play();
  var tries = 0;
  // a loaded machine gives headless chromium few frames: look again (up to 5 s more of its
  // virtual time) until playback has moved past 0.05 s, then report what it shows
  setTimeout(function probe() {
    var s1 = a.state();
    if (s1.time <= 0.05 && ++tries < 20) { setTimeout(probe, 250); return; }
    var pre = document.createElement("pre");
    pre.id = "probe";
    pre.textContent = JSON.stringify({start: s0, after: s1, errors: window.__errors,
      remote: performance.getEntriesByType("resource").map(function (r) { return r.name; })
              .filter(function (n) { return n.indexOf("file:") !== 0; })});
    document.body.appendChild(pre);
  }, 2000);
});
</script>"""


def _browser(browser, tmp, args):
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--enable-unsafe-swiftshader", f"--user-data-dir={tmp / 'profile'}",
           "--enable-logging=stderr", "--v=0", "--virtual-time-budget=8000"] + args
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def _page_console(stderr: str) -> list[str]:
    """The page's console lines (chromium's notes on its software GL driver are not)."""
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln and "GL Driver Message" not in ln]


def test_the_animation_loads_shows_the_robot_and_plays_in_a_real_browser(run_dir, tmp_path):
    browser = _chromium()
    html = run_dir / "dip_lqr_ic1.html"
    probe = tmp_path / "probe.html"
    probe.write_text(html.read_text().replace("<head>", "<head>" + PROBE, 1))
    p = _browser(browser, tmp_path, ["--dump-dom", probe.as_uri()])
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, re.S)
    assert m, f"the page did not finish loading: {p.stderr[-2000:]}"
    got = json.loads(m.group(1).replace("&quot;", '"'))
    assert got["errors"] == [] and got["remote"] == [] and _page_console(p.stderr) == []
    assert got["start"]["index"] == 0 and got["start"]["playing"] is False
    # it plays in real time: the sample shown is the last one at or before the time the
    # wall clock gives at 1x (headless chromium draws few frames: their clock, not the timer's)
    after = got["after"]
    # moved on from the first sample (the probe waits for 0.05 s, but a loaded CI machine
    # once gave headless chromium only two frames in its whole virtual-time budget)
    assert after["playing"] and after["speed"] == 1 and after["index"] > 0 \
        and after["time"] > 0, got
    assert after["time"] <= after["clock"] < after["time"] + 0.01 + 1e-9, got
    shots = {}
    for when in ("0", "end"):
        shot = tmp_path / f"t_{when}.png"
        p = _browser(browser, tmp_path, ["--window-size=800,600", f"--screenshot={shot}",
                                         html.as_uri() + f"?t={when}"])
        assert shot.is_file(), p.stderr[-2000:]
        assert _page_console(p.stderr) == []
        import matplotlib.image as mpimg
        shots[when] = mpimg.imread(shot)[..., :3]
    for img in shots.values():     # the payload (red sphere) and the cart (blue box) drawn
        red = (img[..., 0] > 0.6) & (img[..., 1] < 0.35) & (img[..., 2] < 0.3)
        assert red.sum() > 30
    changed = np.abs(shots["0"] - shots["end"]).max(axis=2) > 0.1
    assert changed.mean() > 0.002, changed.mean()     # the robot moved between the frames


def test_the_page_is_deterministic_and_plays_meshes(tmp_path):
    """The same animation gives the same bytes; an STL mesh goes in as base64 for meshcat's
    STL loader (a cube written here)."""
    import struct
    from cosim.animation.shapes import mesh
    tri = [((0, 0, 1), (0, 0, 0), (1, 0, 0), (0, 1, 0))]
    stl = b"\0" * 80 + struct.pack("<I", 1) + b"".join(
        struct.pack("<12fH", *[c for v in t for c in v], 0) for t in tri)
    system = load_any_system("furuta")
    shapes = [mesh("arm", stl, "stl", scale=(0.1, 0.1, 0.1))]
    a = animation(system, shapes, [0.0, 1.0], np.zeros((2, 4)), "mesh")
    one, two = write(a, tmp_path / "a.html"), write(a, tmp_path / "b.html")
    assert one.read_bytes() == two.read_bytes()
    import base64
    assert base64.b64encode(stl).decode() in page(a)


# -- URDF robots: meshes on the frames, frames against pinocchio -----------------------------

@pytest.fixture(scope="module")
def ur5_path():
    from cosim.modeling.multibody.robot_data import missing_reason, urdf_path
    path = urdf_path("ur5")
    if path is None:
        pytest.skip(missing_reason())
    return path


def test_urdf_frames_carry_each_link_where_pinocchio_puts_it(ur5_path):
    pin = pytest.importorskip("pinocchio")
    from cosim.animation.urdf import frame_poses, geometry
    from cosim.modeling.multibody.urdf import urdf_assembly
    a, movable = urdf_assembly(ur5_path)
    shapes = geometry(ur5_path)
    assert {s.kind for s in shapes} == {"mesh"} and len(shapes) == 7   # base + 6 links, DAE
    assert all(s.mesh_format == "dae" and s.mesh.startswith(b"<?xml") for s in shapes)
    import yourdfpy
    robot = yourdfpy.URDF.load(str(ur5_path), build_scene_graph=False,
                               load_meshes=False).robot
    carried = {j.child: j.name for j in robot.joints}
    model = pin.buildModelFromUrdf(str(ur5_path))
    data = model.createData()
    q = rng.uniform(-np.pi, np.pi, (10, 6))
    P = frame_poses(a, q)
    from cosim.modeling.multibody.assembly import ident
    for k in range(10):
        pin.framesForwardKinematics(model, data, q[k])
        for link in ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
                     "wrist_2_link", "wrist_3_link", "tool0"):
            M = data.oMf[model.getFrameId(link)]
            got = P[ident(carried[link])][k]
            np.testing.assert_allclose(got[:, :3], M.rotation, atol=1e-12)
            np.testing.assert_allclose(got[:, 3], M.translation, atol=1e-12)


@pytest.fixture(scope="module")
def ur5_run(ur5_path, tmp_path_factory):
    """A UR5 FMU (cosim.fmi --urdf) falling under gravity for 1 s, written as a run is."""
    from cosim.analysis.report import write_results
    from cosim.fmi import build_fmu
    from cosim.master import load_plan
    from cosim.modeling.multibody.urdf import from_urdf
    from cosim.runner import run
    from tests.conftest import TEST_FMU_DIR
    pf = build_fmu(from_urdf(ur5_path), TEST_FMU_DIR)
    d = tmp_path_factory.mktemp("ur5")
    scenario = d / "ur5_fall.yaml"
    scenario.write_text(f"""name: ur5_fall
description: UR5 from its URDF, no torque, falls from a pose under gravity.
stop_time: 1
step: 1.0e-2
record_step: 1.0e-2
components:
  plant: {{fmu: {pf}, interface: model-exchange,
           start: {{shoulder_lift_joint: {{value: -0.5, unit: rad}}}}}}
record: [plant.x]
""")
    plan = load_plan(scenario)
    return write_results(plan, run(plan, analyse=False), d / "results") / "ur5_fall.html"


def test_a_urdf_run_draws_its_meshes_and_they_move_in_a_real_browser(ur5_run, tmp_path):
    assert ur5_run.is_file()
    text = ur5_run.read_text()
    assert text.count('"format":"dae"') == 7
    browser = _chromium()
    probe = tmp_path / "probe.html"
    probe.write_text(text.replace("<head>", "<head>" + PROBE, 1))
    p = _browser(browser, tmp_path, ["--dump-dom", probe.as_uri()])
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, re.S)
    assert m, f"the page did not finish loading: {p.stderr[-2000:]}"
    got = json.loads(m.group(1).replace("&quot;", '"'))
    assert got["errors"] == [] and got["remote"] == []     # Collada's info lines are no errors
    import matplotlib.image as mpimg
    shots = {}
    for when in ("0", "end"):
        shot = tmp_path / f"t_{when}.png"
        _browser(browser, tmp_path, ["--window-size=800,600", f"--screenshot={shot}",
                                     ur5_run.as_uri() + f"?t={when}"])
        shots[when] = mpimg.imread(shot)[..., :3]
    for img in shots.values():     # grey meshes on meshcat's blue background
        grey = (np.ptp(img, axis=2) < 0.06) & (img.mean(axis=2) > 0.55)
        assert grey.mean() > 0.003, grey.mean()
    assert (np.abs(shots["0"] - shots["end"]).max(axis=2) > 0.1).mean() > 0.002


def test_a_geometry_that_raises_costs_the_animation_not_the_run(run_dir, monkeypatch, capsys):
    """write_results keeps the CSV, JSON and PNG when drawing fails (one warning line)."""
    import cosim.animation as anim
    from cosim.master import load_plan

    def broken(p):
        raise KeyError("no_such_parameter")
    system, _ = anim._model("dip_payload")
    monkeypatch.setattr(anim, "_model", lambda name: (system, broken)
                        if name == "dip_payload" else None)
    plan = load_plan(ROOT / "scenarios" / "dip_lqr_ic1.yaml")

    class Res:
        time = np.array([0.0, 1.0])
        signals = {f"plant.x[{k}]": np.zeros(2) for k in range(1, 7)}
    assert anim.write_for_run(plan, Res(), run_dir) is None
    assert capsys.readouterr().err.splitlines() == [
        "warning: dip_lqr_ic1: no animation: KeyError: 'no_such_parameter'"]


def test_the_report_links_a_run_to_its_animation(run_dir, tmp_path):
    from cosim.report.__main__ import copy_run_files
    from cosim.report.page import _rel
    files = copy_run_files(run_dir.parent, ["dip_lqr_ic1"], tmp_path / "report")
    html = tmp_path / "report" / "runs" / "dip_lqr_ic1" / "dip_lqr_ic1.html"
    assert html in files["dip_lqr_ic1"]
    assert html.read_bytes() == (run_dir / "dip_lqr_ic1.html").read_bytes()
    assert _rel(html, tmp_path / "report") == "runs/dip_lqr_ic1/dip_lqr_ic1.html"


def test_cosim_animate_prints_the_page_or_one_line(run_dir, tmp_path, capsys):
    from cosim.cli import main
    assert main(["animate", "--no-open", str(run_dir)]) == 0
    assert capsys.readouterr().out.strip() == str(run_dir / "dip_lqr_ic1.html")
    assert main(["animate", "--no-open", "--out", str(tmp_path), "nothing_here"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("cosim animate: ") and "nothing_here" in err[0]
