"""`cosim fmu [--fmi 3] [name ...]`: build FMUs into the workspace's fmus/ (FMI 3.0:
fmus/fmi3/), only those whose content changed.

A name is a plant models/<name>.py (`model()`) or a controller controllers/<name>.py
(`system(design)`, the design read from controllers/designs/<name>.yaml). With no names every
plant and every controller is built; a controller without a design file is skipped with a
message (`cosim design NAME` first).

Binaries for linux64, win64, darwin64 and darwin-aarch64 (Windows and macOS cross-compiled
by zig); `--platforms linux64` (or any comma-separated few) builds only those.

`--urdf robot.urdf [--name N] [--end-stops] [--lock J=V] [--frames L,..] [--jacobians]
[--floating-base]` builds the FMU of a URDF robot instead (joint positions and velocities as
states, joint efforts as inputs u[1..n]); a bad file gets one line naming the element and
exit status 2, and an FMU of the same name built from another model is never replaced.
"""
from __future__ import annotations

import sys
from pathlib import Path

# from this size on, `cosim fmu --urdf` says it is building the model before it starts (a
# 4999-link welded chain, 1.3 MB, takes 11-13 s in from_urdf; a 200-joint chain, 68 kB, 2 s)
LARGE_URDF_BYTES = 512 * 1024


def add_arguments(ap) -> None:
    ap.add_argument("names", nargs="*", help="models/<name>.py or controllers/<name>.py")
    ap.add_argument("--out", default=None, help="output folder (default the workspace's fmus/)")
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                    help="FMI version (default 2; 3 builds into <out>/fmi3/)")
    ap.add_argument("--scalars", action="store_true",
                    help="--fmi 3: every variable a scalar (no arrays), for importers that "
                         "read scalars only (casadi 3.8)")
    ap.add_argument("--platforms", metavar="LIST",
                    help="comma-separated: linux64, win64, darwin64, darwin-aarch64, or all "
                         "(default $COSIM_PLATFORMS, else all; Windows and macOS need pip's "
                         "ziglang)")
    ap.add_argument("--urdf", metavar="FILE", help="build the FMU of a URDF robot")
    ap.add_argument("--name", help="model (FMU) name for --urdf (default: the robot's name)")
    ap.add_argument("--end-stops", action="store_true",
                    help="--urdf: joint <limit>s become end stops that hold (an impact, then "
                         "a one-sided penalty contact)")
    ap.add_argument("--lock", action="append", default=[], metavar="JOINT[=VALUE]",
                    help="--urdf: weld a joint at VALUE (default 0), e.g. a gripper's fingers")
    ap.add_argument("--frames", default="", metavar="LINK,LINK",
                    help="--urdf: links whose position, rotation matrix and spatial velocity "
                         "(world coordinates) become outputs, e.g. tool0,wrist_3_link")
    ap.add_argument("--jacobians", action="store_true",
                    help="--urdf: the --frames' Jacobians as outputs too (<link>_J[r,k])")
    ap.add_argument("--floating-base", action="store_true",
                    help="--urdf: the root link flies free (6 DOF: position, unit quaternion, "
                         "twist; a legged robot without contact)")


def run(args) -> int:
    from ..fmi.build import BuildError, build_fmu
    from ..modeling import ModelError
    from ..workspace import SkipBuild, current
    ws = current()
    base = Path(args.out) if args.out else ws.fmus
    from ..fmi.versions import VERSIONS
    version = VERSIONS[args.fmi]
    out = base / version.subfolder if version.subfolder else base
    if args.scalars and not version.has_arrays:
        return _usage("--scalars goes with --fmi "
                      + " or ".join(str(n) for n, v in VERSIONS.items() if v.has_arrays))
    from ..fmi.platforms import parse_platforms
    try:
        args.platforms = parse_platforms(args.platforms)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.urdf:
        return _build_urdf(args, out)
    if args.name or args.end_stops or args.lock or args.frames or args.jacobians or \
            args.floating_base:
        return _usage("--name, --end-stops, --lock, --frames, --jacobians and "
                      "--floating-base go with --urdf")
    names = args.names or ws.plant_names() + ws.controller_names()
    rc = 0
    for name in names:
        try:
            system = ws.load_system(name)
        except SkipBuild as e:
            print(e)
            continue
        except ModelError as e:     # the declaration is wrong: bad input, the others still built
            print(f"error: {e}", file=sys.stderr)
            rc = 2
            continue
        try:
            build_fmu(system, out, force=args.force, verbose=True, fmi=args.fmi,
                      arrays=not args.scalars, platforms=args.platforms)
        except (ModelError, BuildError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            rc = max(rc, 1)
    return rc


def _usage(msg: str) -> int:
    print(f"cosim fmu: {msg} (see cosim fmu --help)", file=sys.stderr)
    return 2


def _other_model_there(fmu: Path, system) -> str | None:
    """What the FMU already at `fmu` was built from, if not from this URDF (the same robot
    in the same file name: a rebuild), else None."""
    import zipfile

    from lxml import etree
    if not fmu.exists():
        return None
    ours = system.description.split(":")[0]          # "URDF robot 'r' (file.urdf)"
    try:
        with zipfile.ZipFile(fmu) as z:
            raw = z.read("modelDescription.xml")
        root = etree.fromstring(raw, etree.XMLParser(resolve_entities=False, no_network=True))
        theirs = root.get("description") or ""
    except (OSError, KeyError, zipfile.BadZipFile, etree.XMLSyntaxError, ValueError):
        return "a file that is not a readable FMU"
    return None if theirs.split(":")[0] == ours else repr(theirs[:80])


def _build_urdf(args, out) -> int:
    from ..fmi.build import BuildError, build_fmu
    from ..modeling import ModelError
    from ..modeling.multibody.urdf import from_urdf
    if args.names:
        print("error: give either --urdf FILE or model names, not both", file=sys.stderr)
        return 2
    locked = {}
    for item in args.lock:
        joint, eq, value = item.partition("=")
        if not joint.strip():
            print(f"error: --lock {item}: give a joint name (JOINT or JOINT=VALUE)",
                  file=sys.stderr)
            return 2
        try:
            locked[joint] = float(value) if not eq else float(value or "no value")
        except ValueError:
            print(f"error: --lock {item}: the value after '=' must be a number", file=sys.stderr)
            return 2
    frames = [f.strip() for f in args.frames.split(",") if f.strip()]
    if args.jacobians and not frames:
        return _usage("--jacobians needs --frames LINK,...")
    import time
    try:
        size = Path(args.urdf).stat().st_size
    except OSError:
        size = 0                    # from_urdf names the file that cannot be read
    t0 = time.perf_counter()
    if size >= LARGE_URDF_BYTES:    # a few thousand links take seconds: say so first
        print(f"{args.urdf}: {size / 1e6:.1f} MB of URDF: building the model (about 3 ms a "
              "link)", flush=True)      # stdout, as "built in": stderr is a refusal's line
    try:
        system = from_urdf(args.urdf, name=args.name, end_stops=args.end_stops, locked=locked,
                           frames=frames, jacobians=args.jacobians,
                           floating_base=args.floating_base)
    except ModelError as e:  # URDFError included: one line, the element and what is wrong
        print(f"error: {e}", file=sys.stderr)
        return 2
    if size >= LARGE_URDF_BYTES:
        print(f"{args.urdf}: model built in {time.perf_counter() - t0:.1f} s", flush=True)
    other = _other_model_there(out / f"{system.name}.fmu", system)
    if other and not args.force:
        # the FMU's name comes from <robot name>: never replace another model's FMU by it
        print(f"error: {out / (system.name + '.fmu')} holds another model ({other}); give "
              "--name to build this robot under another name, or --force to replace it",
              file=sys.stderr)
        return 2
    try:
        build_fmu(system, out, force=args.force, verbose=True, fmi=args.fmi,
                  arrays=not args.scalars, platforms=args.platforms)
    except (BuildError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0
