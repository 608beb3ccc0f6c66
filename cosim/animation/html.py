"""One self-contained HTML page that plays an `Animation`: meshcat's viewer (three.js and
its STL/Collada loaders, from the pinned pip package `meshcat`, inlined when the page is
written: never committed here), the shapes as meshcat scene objects, the frames' poses per
sample, and a player (play/pause button or space, time slider or arrow keys, speed; real
time at 1x).

The page works offline (nothing is fetched) and is deterministic: the same animation gives
the same bytes. `window.cosimAnimation` lets a test seek and read the player's state.
"""
from __future__ import annotations

import base64
import importlib.util
import json
from pathlib import Path

import numpy as np

from .scene import Animation, AnimationError

MESHCAT_VERSION = "0.3.2"      # = requirements.lock's meshcat pin


def viewer_js() -> str:
    """meshcat's bundled viewer (three.js inside), read from the installed package."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise AnimationError(f"meshcat is not installed: the animation page inlines its "
                             f"viewer (pip install --no-deps meshcat=={MESHCAT_VERSION})")
    path = Path(list(spec.submodule_search_locations)[0]) / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise AnimationError(f"{path}: missing from the meshcat package")
    return path.read_text(encoding="utf-8")


def _color(hexstr: str) -> int:
    return int(hexstr.lstrip("#"), 16)


def _matrix(T: np.ndarray) -> list[float]:
    """three.js Matrix4.fromArray order (column-major), rounded for a stable text."""
    return [round(float(v), 7) + 0.0 for v in np.asarray(T, float).T.reshape(-1)]


def _geometry(shape, uid: str) -> dict:
    if shape.kind == "box":
        x, y, z = shape.size
        return {"uuid": uid, "type": "BoxGeometry", "width": x, "height": y, "depth": z}
    if shape.kind == "sphere":
        return {"uuid": uid, "type": "SphereGeometry", "radius": shape.size[0],
                "widthSegments": 24, "heightSegments": 16}
    if shape.kind == "cylinder":
        r, length = shape.size
        return {"uuid": uid, "type": "CylinderGeometry", "radiusTop": r, "radiusBottom": r,
                "height": length, "radialSegments": 24}
    if shape.kind == "mesh":
        data = (base64.b64encode(shape.mesh).decode() if shape.mesh_format == "stl"
                else shape.mesh.decode("utf-8", "replace"))
        return {"uuid": uid, "type": "_meshfile_geometry", "format": shape.mesh_format,
                "data": data}
    raise AnimationError(f"shape kind {shape.kind!r}: box, sphere, cylinder or mesh")


def _object(shape, path: str) -> dict:
    T = np.array(shape.pose, float)
    if shape.kind == "cylinder":
        # three.js builds cylinders along y, the shapes here along z
        T = T @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    if shape.kind == "mesh":
        T = T @ np.diag(list(shape.scale) + [1.0])
    g, m = f"{path}/geometry", f"{path}/material"
    return {"type": "set_object", "path": path, "object": {
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [_geometry(shape, g)],
        "materials": [{"uuid": m, "type": "MeshLambertMaterial", "color": _color(shape.color),
                       "transparent": shape.opacity < 1, "opacity": shape.opacity,
                       "side": 2}],
        "object": {"uuid": path, "type": "Mesh", "geometry": g, "material": m,
                   "matrix": _matrix(T)}}}


def _extent(shape) -> float:
    """Radius of a sphere about the shape's origin that holds it (meshes: 0.1 m)."""
    if shape.kind == "box":
        return float(np.linalg.norm(shape.size)) / 2
    if shape.kind == "cylinder":
        return float(np.hypot(shape.size[0], shape.size[1] / 2))
    if shape.kind == "sphere":
        return shape.size[0]
    return 0.1


def _view(anim: Animation) -> dict:
    """A camera that frames every shape at every sample, looking along the world's +y (the
    plane of the planar robots), a little from the side and above, and a grid under it."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for s in anim.shapes:
        P = anim.poses[s.frame]
        c = np.einsum("tij,j->ti", P[:, :, :3], s.pose[:3, 3]) + P[:, :, 3]
        e = _extent(s)
        lo, hi = np.minimum(lo, c.min(axis=0) - e), np.maximum(hi, c.max(axis=0) + e)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.1)
    look = np.array([0.45, -1.0, 0.35])
    camera = centre + 1.9 * radius * look / np.linalg.norm(look)
    return {"target": [round(float(c), 4) for c in centre],
            "camera": [round(float(c), 4) for c in camera],
            # meshcat's grid: 20 m, 0.5 m squares; scaled to 4 robot radii under the robot
            "grid": round(4 * radius / 20, 4), "floor": round(float(lo[2]), 4)}


def page(anim: Animation) -> str:
    frames = sorted(anim.poses)
    objects = [_object(s, f"robot/{s.frame}/{i}") for i, s in enumerate(anim.shapes)]
    data = {
        "title": anim.title,
        "time": [round(float(t), 9) + 0.0 for t in anim.time],
        "frames": frames,
        # per frame: T x 12 numbers, [R | p] row by row
        "poses": {f: [round(float(v), 6) + 0.0 for v in anim.poses[f].reshape(-1)]
                  for f in frames},
        "objects": objects,
        "view": _view(anim),
    }
    text = json.dumps(data, separators=(",", ":"), sort_keys=True).replace("</", "<\\/")
    title = (anim.title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;"))
    return (TEMPLATE.replace("@TITLE@", title).replace("@VIEWER@", viewer_js())
            .replace("@DATA@", text).replace("@PLAYER@", PLAYER))


def write(anim: Animation, path: Path) -> Path:
    """The page, written atomically (cosim.atomic: a temporary file, then a rename)."""
    from .. import atomic
    return atomic.write_text(Path(path), page(anim), mode=0o644)


TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
 body { margin: 0; font: 14px sans-serif; overflow: hidden; }
 #meshcat-pane { width: 100vw; height: calc(100vh - 44px); }
 #bar { height: 44px; display: flex; align-items: center; gap: 10px; padding: 0 10px;
        background: #223; color: #eee; box-sizing: border-box; }
 #bar input[type=range] { flex: 1; }
 #bar button, #bar select { font: inherit; }
 #clock { font-variant-numeric: tabular-nums; min-width: 11em; }
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="bar">
 <button id="play" type="button">Play</button>
 <input id="slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">
 <span id="clock"></span>
 <label>speed <select id="speed">
  <option value="0.25">0.25x</option><option value="0.5">0.5x</option>
  <option value="1" selected>1x (real time)</option><option value="2">2x</option>
  <option value="4">4x</option></select></label>
 <span id="title">@TITLE@</span>
</div>
<script>@VIEWER@</script>
<script type="application/json" id="cosim-data">@DATA@</script>
<script>@PLAYER@</script>
</body>
</html>
"""

PLAYER = r"""
(function () {
  var data = JSON.parse(document.getElementById("cosim-data").textContent);
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var THREE = MeshCat.THREE;
  function bytes(b64) {
    var s = atob(b64), a = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }
  data.objects.forEach(function (cmd) {
    cmd.object.geometries.forEach(function (g) {
      if (g.type === "_meshfile_geometry" && g.format === "stl") g.data = bytes(g.data);
    });
    viewer.handle_command(cmd);
  });
  // camera and grid sized to the robot (meshcat's camera sits in a y-up frame)
  var v = data.view, t = v.target, c = v.camera;
  viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position",
                      [c[0] - t[0], c[2] - t[2], -(c[1] - t[1])]);
  viewer.set_transform(["Cameras", "default"],
                       new THREE.Matrix4().makeTranslation(t[0], t[1], t[2]).toArray());
  var grid = viewer.scene_tree.find(["Grid"]).object;
  grid.scale.set(v.grid, v.grid, v.grid);
  grid.position.set(t[0], t[1], v.floor);
  var n = data.time.length, k = 0, playing = false, wall0 = 0, sim0 = 0, clockT = 0;
  var slider = document.getElementById("slider"), clock = document.getElementById("clock");
  var button = document.getElementById("play"), speed = document.getElementById("speed");
  slider.max = String(n - 1);
  var m = new THREE.Matrix4();
  function show(i) {
    k = Math.max(0, Math.min(n - 1, i));
    data.frames.forEach(function (f) {
      var a = data.poses[f], o = 12 * k;
      m.set(a[o], a[o + 1], a[o + 2], a[o + 3], a[o + 4], a[o + 5], a[o + 6], a[o + 7],
            a[o + 8], a[o + 9], a[o + 10], a[o + 11], 0, 0, 0, 1);
      viewer.set_transform(["robot", f], m.toArray());
    });
    viewer.set_dirty();
    slider.value = String(k);
    clock.textContent = "t = " + data.time[k].toFixed(2) + " s / " +
                        data.time[n - 1].toFixed(2) + " s";
  }
  function index(t) {          // the last sample at or before t
    var lo = 0, hi = n - 1;
    if (t >= data.time[hi]) return hi;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (data.time[mid] <= t) lo = mid; else hi = mid; }
    return lo;
  }
  function tick(now) {
    if (!playing) return;
    var t = sim0 + (now - wall0) / 1000 * parseFloat(speed.value);
    clockT = t;                // where the wall clock says the run is
    show(index(t));
    if (k >= n - 1) { pause(); return; }
    requestAnimationFrame(tick);
  }
  function play() {
    if (k >= n - 1) show(0);
    playing = true; button.textContent = "Pause";
    wall0 = performance.now(); sim0 = data.time[k]; clockT = sim0;
    requestAnimationFrame(tick);
  }
  function pause() { playing = false; button.textContent = "Play"; }
  button.addEventListener("click", function () { if (playing) pause(); else play(); });
  slider.addEventListener("input", function () { pause(); show(parseInt(slider.value, 10)); });
  speed.addEventListener("change", function () { if (playing) { pause(); play(); } });
  document.addEventListener("keydown", function (e) {     // space: play/pause; arrows: step
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") return;
    if (e.key === " ") { e.preventDefault(); if (playing) pause(); else play(); }
    else if (e.key === "ArrowRight") { pause(); show(k + 1); }
    else if (e.key === "ArrowLeft") { pause(); show(k - 1); }
  });
  show(0);
  window.cosimAnimation = {
    play: play, pause: pause,
    seek: function (t) { pause(); show(index(t)); viewer.render(); },
    state: function () { return {index: k, time: data.time[k], playing: playing, samples: n,
                                 clock: clockT, speed: parseFloat(speed.value)}; },
    image: function () { return viewer.capture_image(); }
  };
  var q = /[?&]t=([^&]+)/.exec(location.search);   // ?t=end or ?t=1.5: start there
  if (q) window.cosimAnimation.seek(q[1] === "end" ? data.time[n - 1] : parseFloat(q[1]));
  if (/[?&]autoplay/.test(location.search)) play();
})();
"""
