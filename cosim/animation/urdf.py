"""A URDF robot as it looks: its <visual> meshes (STL, Collada, OBJ) and primitives on the
frames of its assembly (cosim.modeling.multibody.urdf: the root link is `world`, every
other link the frame of the joint that carries it), and those frames' poses over a recorded
motion, without building the robot's dynamics."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from .scene import Animation, AnimationError
from .shapes import Shape, box, cylinder, mesh, sphere

FORMATS = {".stl": "stl", ".dae": "dae", ".obj": "obj"}


def resolve(uri: str, urdf: Path) -> Path | None:
    """A mesh file named in a URDF: `package://pkg/rest`, `file://path` or relative to the
    URDF; a package is looked for in the URDF's folder and above it (as ROS lays them out)."""
    if uri.startswith("file://"):
        p = Path(uri[len("file://"):])
        return p if p.is_file() else None
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://"):].partition("/")
        for above in urdf.resolve().parents:
            for cand in (above / pkg / rest, above / rest) if above.name != pkg else \
                    (above / rest,):
                if cand.is_file():
                    return cand
        return None
    p = (urdf.parent / uri)
    return p if p.is_file() else None


def _color(visual, default="#b0b8c0") -> str:
    m = getattr(visual, "material", None)
    rgba = getattr(getattr(m, "color", None), "rgba", None) if m is not None else None
    if rgba is None:
        return default
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def geometry(urdf, robot=None) -> list[Shape]:
    """The shapes of every link's <visual>s; AnimationError naming a mesh that is missing
    or of a kind the viewer cannot read."""
    import yourdfpy
    urdf = Path(urdf)
    if robot is None:
        robot = yourdfpy.URDF.load(str(urdf), build_scene_graph=False, load_meshes=False).robot
    from ..modeling.multibody.assembly import ident
    frame_of = {j.child: ident(j.name) for j in robot.joints}
    shapes = []
    for link in robot.links:
        frame = frame_of.get(link.name, "world")
        for v in link.visuals:
            T = np.eye(4) if v.origin is None else np.asarray(v.origin, float)
            g, color = v.geometry, _color(v)
            if g.mesh is not None:
                path = resolve(g.mesh.filename, urdf)
                fmt = FORMATS.get(Path(g.mesh.filename).suffix.lower())
                if path is None or fmt is None:
                    raise AnimationError(f"{urdf}: link {link.name!r}: mesh {g.mesh.filename} "
                                         + ("not found" if path is None else
                                            "is not STL, Collada or OBJ"))
                scale = np.broadcast_to(np.asarray(1.0 if g.mesh.scale is None
                                                   else g.mesh.scale, float), 3)
                shapes.append(mesh(frame, path.read_bytes(), fmt, T, tuple(scale), color))
            elif g.box is not None:
                s = box(frame, g.box.size, color=color)
                shapes.append(Shape(frame, "box", s.size, T, color))
            elif g.cylinder is not None:
                s = cylinder(frame, g.cylinder.radius, g.cylinder.length, color=color)
                shapes.append(Shape(frame, "cylinder", s.size, T, color))
            elif g.sphere is not None:
                shapes.append(Shape(frame, "sphere", (float(g.sphere.radius),), T, color))
    return shapes


def frame_poses(assembly, q: np.ndarray) -> dict[str, np.ndarray]:
    """World poses (T, 3, 4) of every frame of a URDF assembly at joint positions q (T, n)."""
    frames = assembly.frames()
    qs = assembly.mm.q
    f = ca.Function("frames", [qs], [ca.horzcat(fr.R, fr.p) for fr in frames])
    q = np.atleast_2d(np.asarray(q, float))
    out = f.map(q.shape[0])(q.T)
    out = out if isinstance(out, (list, tuple)) else [out]
    return {fr.name: np.asarray(ca.DM(m)).reshape(3, q.shape[0], 4).transpose(1, 0, 2)
            for fr, m in zip(frames, out)}


def animation(urdf, time, q, title: str, locked=None) -> Animation:
    """The animation of a URDF robot moving through joint positions q (T, n; the file's
    order of movable joints, as the FMU's states)."""
    from ..modeling.multibody.urdf import urdf_assembly
    a, movable = urdf_assembly(urdf, locked=locked)
    q = np.atleast_2d(np.asarray(q, float))
    if q.shape[1] != len(movable):
        raise AnimationError(f"{urdf}: {len(movable)} movable joints, the motion has "
                             f"{q.shape[1]} positions")
    shapes = geometry(urdf)
    poses = frame_poses(a, q)
    used = {s.frame for s in shapes}
    return Animation(title, np.asarray(time, float),
                     {k: v for k, v in poses.items() if k in used}, shapes)
