"""URDF import: a robot description file becomes an assembly of our components.

    from cosim.modeling.multibody.urdf import from_urdf
    def model():
        return from_urdf(Path(__file__).with_name("robot.urdf"))

Conventions (those of the seed plants): one coordinate per movable joint (revolute, continuous,
prismatic) in the file's order of joints, states `<joint>` then `<joint>_dot` (x = [q; q']),
exposed as outputs x[1..2n]; inputs u[1..n] are the joint efforts (N.m or N) in the same order.
`<dynamics damping>` is a viscous damper and `friction` a smoothed Coulomb friction, both
tunable parameters `<joint>_damping` / `<joint>_friction`; `<limit>` becomes end stops that
hold (an impact, then a one-sided penalty contact) when asked (`end_stops=True`), the inputs'
min/max (effort, clamped), the rate outputs' min/max (velocity) and the range of a start
value (a joint whose 0 is outside starts at the mid-point). `frames=` adds links' poses,
velocities (and Jacobians) as outputs; `floating_base=True` a free-flying root. Fixed joints
weld links; mimic joints follow their master. The
file is read with yourdfpy after a strict XML parse (yourdfpy would otherwise recover from
malformed XML); every inconsistency is a `URDFError` naming the file, line and element.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..system import ModelError, System
from .assembly import Assembly, Const, Param, ident
from .components import body, coulomb_friction, effort, end_stop, fixed, frame_sensor, mimic
from .frames import rotation

MOVABLE = ("revolute", "continuous", "prismatic")
# End stops (end_stops=True): the penetration of the penalty contact under a static load equal
# to the joint's effort limit (stiffness = effort / this); rad or m.
STOP_PENETRATION = {"revolute": 0.005, "prismatic": 0.0005}
SUPPORTED = MOVABLE + ("fixed",)


class URDFError(ModelError):
    """The URDF cannot become a model: the message names file:line, the element and why."""


# What a URDF may hold (README, Limits): a bounded answer. Each link is a body of the
# symbolic model, welded or not; measured on a chain welded to one revolute joint, `cosim
# fmu --urdf` took 24-42 s and 0.27 GB at 5000 links (2 busy cores), 134 s at 10 000, and
# 100 000 gave no answer in 150 s. A file over MAX_BYTES is refused before it is parsed.
MAX_LINKS = 5000
MAX_NAME = 100          # characters of the model (FMU file) name, as scenario names
MAX_BYTES = 64 * 2**20


def _lines(path: Path):
    """Strict XML parse; line numbers of <link>/<joint> elements by name."""
    from lxml import etree
    try:
        size = Path(path).stat().st_size
    except OSError:
        size = 0                        # missing: lxml's message below says so
    if size > MAX_BYTES:
        raise URDFError(f"{path}: {size / 2**20:.0f} MB; a URDF of at most "
                        f"{MAX_BYTES // 2**20} MB is read (and at most {MAX_LINKS} links)")
    try:
        root = etree.parse(str(path), etree.XMLParser(remove_comments=True)).getroot()
    except OSError as e:
        raise URDFError(f"{path}: cannot read: {e}") from None
    except etree.XMLSyntaxError as e:
        line = e.lineno if getattr(e, "lineno", None) else (e.position[0] if e.position else 0)
        raise URDFError(f"{path}:{line}: malformed XML: {e.msg}") from None
    if root.tag != "robot":
        raise URDFError(f"{path}:{root.sourceline}: root element is <{root.tag}>, "
                        "a URDF needs <robot>")
    where, count = {}, {"link": 0, "joint": 0}
    for el in root:
        if el.tag in count:
            count[el.tag] += 1
            if count[el.tag] > MAX_LINKS:
                total = sum(1 for e in root if e.tag == el.tag)
                raise URDFError(f"{path}:{el.sourceline}: {el.tag} {MAX_LINKS + 1} of {total}: "
                                f"a URDF of at most {MAX_LINKS} links and {MAX_LINKS} joints "
                                "is built (each link, welded or not, is a body of the model)")
        if el.tag in ("link", "joint") and el.get("name") is not None:
            key = (el.tag, el.get("name"))
            if key in where:
                raise URDFError(f"{path}:{el.sourceline}: {el.tag} {key[1]!r} is declared "
                                f"twice (first at line {where[key]}); names must be unique")
            where[key] = el.sourceline
    _check_numbers(root, path)
    return root, where


# The numeric attributes of URDF elements (wherever the element is): each must be finite.
NUMERIC = {"origin": ("xyz", "rpy"), "mass": ("value",), "axis": ("xyz",),
           "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
           "limit": ("lower", "upper", "effort", "velocity"),
           "dynamics": ("damping", "friction"), "mimic": ("multiplier", "offset"),
           "safety_controller": ("soft_lower_limit", "soft_upper_limit", "k_position",
                                 "k_velocity"),
           "calibration": ("rising", "falling")}
NON_NEGATIVE = {"dynamics": ("damping", "friction"), "limit": ("effort", "velocity")}


def _owner(el):
    """'joint 'j'' / 'link 'l'' holding an element, for messages."""
    while el is not None and el.tag not in ("joint", "link"):
        el = el.getparent()
    return f"{el.tag} {el.get('name')!r}: " if el is not None else ""


def _check_numbers(root, path):
    """Every number a finite float (NaN and inf would pass yourdfpy or trace back later),
    damping, friction, effort and velocity limits >= 0."""
    for el in root.iter(*NUMERIC):
        for attr in NUMERIC[el.tag]:
            text = el.get(attr)
            if text is None:
                continue
            try:
                vals = [float(v) for v in text.split()]
            except ValueError:
                vals = None
            n = 3 if attr in ("xyz", "rpy") else 1
            if vals is None or len(vals) != n or not all(np.isfinite(vals)):
                raise URDFError(f"{path}:{el.sourceline}: {_owner(el)}<{el.tag} {attr}="
                                f"{text!r}>: expected {'3 finite numbers' if n == 3 else 'a finite number'}")
            if attr in NON_NEGATIVE.get(el.tag, ()) and vals[0] < 0:
                raise URDFError(f"{path}:{el.sourceline}: {_owner(el)}<{el.tag} {attr}="
                                f"{text!r}>: must be >= 0")


def _load(path: Path, root):
    """yourdfpy's model of the tree lxml read (parsed once). A <robot> without the name
    attribute (ur3.urdf of example-robot-data) is named after its file."""
    import io

    import yourdfpy
    from lxml import etree
    if root.get("name") is None:
        root.set("name", path.stem)
    try:
        return yourdfpy.URDF.load(io.BytesIO(etree.tostring(root)), mesh_dir=str(path.parent),
                                  build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False,
                                  load_collision_meshes=False).robot
    except Exception as e:  # yourdfpy's own complaints, as one line
        raise URDFError(f"{path}: {type(e).__name__}: {e}") from None


def _float(v):
    return 0.0 if v is None else float(v)


def _R_p(T):
    T = np.eye(4) if T is None else np.asarray(T, dtype=float)
    R = T[:3, :3]
    # yourdfpy's rpy matrices carry cos(pi/2) = 6e-17: snap those so the equations stay clean
    R = np.where(np.abs(R) < 1e-15, 0.0, R)
    return R, T[:3, 3]


def limits(j):
    """(lower, upper) of a revolute or prismatic joint's <limit>, or None. A joint starts
    at 0 when 0 is inside its limits, else at their mid-point (Panda joint 4: [-3.07, -0.07]
    starts at -1.57)."""
    lim = j.limit
    if j.type not in ("revolute", "prismatic") or lim is None or lim.lower is None \
            or lim.upper is None:
        return None
    return float(lim.lower), float(lim.upper)


def check_tree(robot, path, where):
    """The kinematic structure: known links, one parent per link, one root, no loops."""
    def at(kind, name):
        line = where.get((kind, name))
        return f"{path}:{line}" if line else str(path)

    links = {l.name for l in robot.links}
    if not links:
        raise URDFError(f"{path}: <robot> has no <link>")
    parent_of = {}
    for j in robot.joints:
        if j.type not in SUPPORTED:
            why = {"floating": "a free-flying base needs 6 coordinates and a quaternion",
                   "planar": "a planar joint needs 3 coordinates"}.get(j.type, "unknown type")
            raise URDFError(f"{at('joint', j.name)}: joint {j.name!r}: type {j.type!r} is not "
                            f"supported ({why}); use revolute, continuous, prismatic or fixed")
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                raise URDFError(f"{at('joint', j.name)}: joint {j.name!r}: {role} link "
                                f"{link!r} is not declared")
        if j.child in parent_of:
            raise URDFError(f"{at('joint', j.name)}: joint {j.name!r}: link {j.child!r} already "
                            f"has parent joint {parent_of[j.child].name!r}: a kinematic loop "
                            "(only trees are supported)")
        parent_of[j.child] = j
    roots = [l.name for l in robot.links if l.name not in parent_of]
    if len(roots) != 1:
        if not roots:
            raise URDFError(f"{path}: every link has a parent joint: a kinematic loop "
                            "(only trees are supported)")
        raise URDFError(f"{path}: several root links {roots}: the links are not one tree")
    children = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    seen, stack = set(), [roots[0]]
    while stack:
        l = stack.pop()
        seen.add(l)
        stack += [j.child for j in children.get(l, [])]
    lost = sorted(links - seen)
    if lost:
        j = parent_of[lost[0]]
        raise URDFError(f"{at('joint', j.name)}: joint {j.name!r}: link {lost[0]!r} is on a "
                        "kinematic loop, not reachable from the root")
    return roots[0], children, parent_of


def check_inertia(robot, path, where, children, movable_names):
    def at(kind, name):
        line = where.get((kind, name))
        return f"{path}:{line}" if line else str(path)

    mass = {}
    for l in robot.links:
        i = l.inertial
        if i is None:
            mass[l.name] = 0.0
            continue
        if i.mass is None:
            raise URDFError(f"{at('link', l.name)}: link {l.name!r}: <inertial> has no <mass>")
        if i.inertia is None:
            raise URDFError(f"{at('link', l.name)}: link {l.name!r}: <inertial> has no <inertia>")
        m, I = float(i.mass), np.asarray(i.inertia, dtype=float)
        if not np.isfinite(m) or m < 0:
            raise URDFError(f"{at('link', l.name)}: link {l.name!r}: mass {m} must be >= 0")
        if not np.all(np.isfinite(I)):
            raise URDFError(f"{at('link', l.name)}: link {l.name!r}: <inertia> has a "
                            f"non-finite entry ({', '.join(f'{v:g}' for v in I.ravel())}); "
                            "give six finite numbers")
        if m > 0:
            # semi-definite is enough (pinocchio's rule): a point mass (sensor, tool frame:
            # talos' wrist_left_ft_link) or a thin rod rides on the link it is welded to
            ev = np.linalg.eigvalsh(0.5 * (I + I.T))
            if ev[0] < -1e-12 * max(1.0, float(np.max(np.abs(I)))):
                raise URDFError(f"{at('link', l.name)}: link {l.name!r}: <inertia> is not "
                                "positive semi-definite (eigenvalues "
                                f"{', '.join(f'{e:g}' for e in ev)})")
        mass[l.name] = m

    # the mass beyond each link, leaves first (no recursion: chains of any depth)
    is_child = {j.child for j in robot.joints}          # once: not once per link
    order, stack = [], [l.name for l in robot.links if l.name not in is_child]
    while stack:
        link = stack.pop()
        order.append(link)
        stack += [j.child for j in children.get(link, [])]
    beyond = {}
    for link in reversed(order):
        beyond[link] = mass[link] + sum(beyond[j.child] for j in children.get(link, []))

    for j in robot.joints:
        if j.name in movable_names and beyond[j.child] <= 0:
            raise URDFError(f"{at('joint', j.name)}: joint {j.name!r} moves link {j.child!r}, "
                            "which has zero mass (and so does everything beyond it): the "
                            "joint's coordinate would have no inertia")


def urdf_assembly(path, name=None, end_stops=False, locked=None, restitution=0.0,
                  gravity=9.81, backend="auto", floating_base=False):
    """The Assembly of a URDF (before build: add sensors or components to it), and the list
    of its movable joints in file order. `locked`: {joint: position} welds joints (e.g. the
    fingers of a gripper) at a fixed position."""
    path = Path(path)
    root, where = _lines(path)
    robot = _load(path, root)
    locked = dict(locked or {})
    for jn, v in locked.items():
        try:
            ok = np.isfinite(float(v))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise URDFError(f"{path}: locked joint {jn!r}: position {v!r} must be a finite "
                            "number")
    unknown = set(locked) - {j.name for j in robot.joints}
    if unknown:
        raise URDFError(f"{path}: locked joints {sorted(unknown)} are not in the file")
    root, children, _ = check_tree(robot, path, where)
    by_name = {j.name: j for j in robot.joints}
    # a mimic of a locked joint is locked too
    for j in robot.joints:
        if j.mimic is not None and j.mimic.joint in locked and j.name not in locked:
            locked[j.name] = (_float(j.mimic.multiplier) if j.mimic.multiplier is not None
                              else 1.0) * locked[j.mimic.joint] + _float(j.mimic.offset)
    for jn, v in locked.items():        # welded where the joint cannot go: refused
        lim = limits(by_name[jn])
        if lim is not None and not lim[0] <= float(v) <= lim[1]:
            how = "" if by_name[jn].mimic is None or by_name[jn].mimic.joint not in locked \
                else f" (it mimics locked joint {by_name[jn].mimic.joint!r})"
            raise URDFError(f"{path}:{where.get(('joint', jn), '')}: locked joint {jn!r}: "
                            f"position {float(v):g}{how} is outside its <limit> "
                            f"[{lim[0]:g}, {lim[1]:g}]; lock it within")
    movable = [j for j in robot.joints if j.type in MOVABLE and j.mimic is None
               and j.name not in locked]
    mimics = [j for j in robot.joints if j.type in MOVABLE and j.mimic is not None
              and j.name not in locked]
    for j in mimics:
        if j.mimic.joint not in by_name or by_name[j.mimic.joint].type not in MOVABLE:
            raise URDFError(f"{path}:{where.get(('joint', j.name), '')}: joint {j.name!r}: "
                            f"<mimic joint={j.mimic.joint!r}> must name a movable joint")
    for j in robot.joints:
        lim = j.limit
        if j.type in ("revolute", "prismatic") and lim is not None and lim.lower is not None \
                and lim.upper is not None and float(lim.lower) > float(lim.upper):
            raise URDFError(f"{path}:{where.get(('joint', j.name), '')}: joint {j.name!r}: "
                            f"<limit> lower {float(lim.lower):g} > upper {float(lim.upper):g}")
    check_inertia(robot, path, where, children, {j.name for j in movable + mimics})
    model_name = ident(name or robot.name or path.stem)
    if len(model_name) > MAX_NAME:      # it names the FMU's file: the file system's limit
        given = "--name" if name else "<robot name>"
        raise URDFError(f"{path}: the model name from {given} has {len(model_name)} "
                        f"characters; an FMU name has at most {MAX_NAME}: give a shorter --name")
    a = Assembly(model_name, f"URDF robot {robot.name!r} ({path.name}): {len(movable)} "
                 "movable joints", gravity=gravity, parametrise=False,
                 shared_heights=True)   # (fresh copies per body: O(depth) each, and recursive)
    a.scalable = backend != "energy"      # expressions O(n) in the joints (Assembly)
    mm = a.mm
    coords = {}
    for k, j in enumerate(movable):
        unit = "m" if j.type == "prismatic" else "rad"
        lim = limits(j)
        start = 0.0 if lim is None or lim[0] <= 0.0 <= lim[1] else 0.5 * (lim[0] + lim[1])
        where_lim = "" if lim is None else f", limits [{lim[0]:g}, {lim[1]:g}] {unit}"
        vel = _float(j.limit.velocity) if j.limit is not None else 0.0
        q, qd = mm.coordinate(ident(j.name), unit, f"{j.type} joint {j.name} "
                              f"({j.parent} -> {j.child}{where_lim})", start=start,
                              limits=lim, rate_limit=vel if vel > 0 else None)
        coords[j.name] = (q, qd, k)
    joints = {}
    frames = {}
    link_of = {x.name: x for x in robot.links}

    def grow(link, frame):
        """Bodies of `link` on `frame`, then the joints to its children; returns the
        (child link, frame) pairs to grow next."""
        frames[link] = frame
        l = link_of[link]
        if l.inertial is not None and float(l.inertial.mass or 0) > 0:
            Ri, pi = _R_p(l.inertial.origin)
            I = Ri @ np.asarray(l.inertial.inertia, dtype=float) @ Ri.T
            I = 0.5 * (I + I.T)
            body(frame, f"{ident(link)}_body", mass=Const(l.inertial.mass),
                 com=tuple(Const(v) for v in pi), inertia=ca.SX(ca.DM(I)))
        nxt = []
        for j in children.get(link, []):
            R0, p0 = _R_p(j.origin)
            axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            if j.type != "fixed" and not np.linalg.norm(axis) > 1e-12:
                raise URDFError(f"{path}:{where.get(('joint', j.name), '')}: joint "
                                f"{j.name!r}: <axis xyz> {tuple(float(v) for v in axis)} has "
                                "zero length; give a nonzero direction")
            kind = "prismatic" if j.type == "prismatic" else "revolute"
            o = ca.DM(p0)
            if j.type == "fixed" or j.name in locked:
                if j.name in locked:
                    v = float(locked[j.name])
                    if kind == "revolute":
                        R0 = R0 @ np.array(ca.DM(rotation(axis, v)).full())
                    else:
                        p0 = p0 + R0 @ (axis / np.linalg.norm(axis)) * v
                child = fixed(frame, f"{ident(j.name)}", origin=ca.SX(ca.DM(p0)),
                              R=ca.SX(ca.DM(R0)))
            elif j.mimic is not None:
                master = joints[j.mimic.joint] if j.mimic.joint in joints else None
                if master is None:
                    raise URDFError(f"{path}:{where.get(('joint', j.name), '')}: joint "
                                    f"{j.name!r}: its mimic master {j.mimic.joint!r} must come "
                                    "before it in the tree")
                mult = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
                child = mimic(frame, j.name, master, mult, _float(j.mimic.offset), axis=axis,
                              origin=ca.SX(o), R=ca.SX(ca.DM(R0)), kind=kind)
            else:
                child = a.add_joint(frame, j.name, kind, axis, ca.SX(o), ca.SX(ca.DM(R0)),
                                    False, 0.0, "m" if kind == "prismatic" else "rad", "",
                                    coordinate=coords[j.name])
                joints[j.name] = child.joint
            nxt.append((j.child, child))
        return nxt

    # depth first in file order, as a recursion would, without its depth limit
    top = a.floating_base("base") if floating_base else a.world
    pending = [iter([(root, top)])]
    while pending:
        step = next(pending[-1], None)
        if step is None:
            pending.pop()
            continue
        pending.append(iter(grow(*step)))
    # Efforts, dissipation and end stops in file order of the movable joints.
    for j in movable:
        jt = joints[j.name]
        lim = j.limit
        bound = f" (URDF effort limit {float(lim.effort):g}: clamped to it)" if lim is not None \
            and lim.effort is not None and float(lim.effort) > 0 else ""
        eff = _float(lim.effort) if lim is not None else 0.0
        effort(jt, f"{'force' if jt.kind == 'prismatic' else 'torque'} at joint {j.name}{bound}",
               limit=eff if eff > 0 else None)
    for j in movable:
        jt = joints[j.name]
        dyn = j.dynamics
        damping = _float(dyn.damping) if dyn is not None else 0.0
        friction = _float(dyn.friction) if dyn is not None else 0.0
        lin = jt.kind == "prismatic"
        c = a.param(j.name, "damping", Param(damping), "N.s/m" if lin else "N.m.s/rad",
                    "viscous damping (URDF <dynamics damping>)", min=0.0)
        mm.damper(c, jt.relative)
        if friction > 0:
            coulomb_friction(jt, j.name, Param(friction))
        lim = j.limit
        if end_stops and j.type in ("revolute", "prismatic") and lim is not None and \
                lim.lower is not None and lim.upper is not None:
            eff = _float(lim.effort)
            k = Param(eff / STOP_PENETRATION[jt.kind]) if eff > 0 else None
            end_stop(jt, Param(float(lim.lower)), Param(float(lim.upper)), Param(restitution),
                     stiffness=k, damping="critical")
    a.link_frames = frames
    return a, movable


def from_urdf(path, name=None, end_stops=False, locked=None, restitution=0.0, gravity=9.81,
              backend="auto", frames=(), jacobians=False, floating_base=False) -> System:
    """The System of a URDF robot (see the module doc). backend "auto" is the recursive one
    (articulated-body algorithm; with mimic joints, Newton-Euler and one solve). `frames`:
    links whose pose, spatial velocity (and with `jacobians` their Jacobians) become outputs
    (components.frame_sensor, named after the link). `floating_base`: the root link flies
    free (Assembly.floating_base: states base_x.., quaternion base_qw.., twist base_vx..,
    base_wx.. in the base's axes, after the joints' [q; q'])."""
    if floating_base and backend == "energy":
        raise URDFError(f"{path}: a floating base needs the recursive back-end")
    a, _ = urdf_assembly(path, name, end_stops, locked, restitution, gravity, backend,
                         floating_base)
    for link in frames:
        if link not in a.link_frames:
            from ..system import suggest
            raise URDFError(f"{path}: frame {link!r} is not a link of the robot"
                            + suggest(link, sorted(a.link_frames)))
        frame_sensor(a.link_frames[link], ident(link), jacobian=jacobians)
    return a.build("recursive" if backend == "auto" else backend)
