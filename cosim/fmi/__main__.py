"""`python -m cosim.fmi [--fmi 3] [name ...]`: build FMUs into fmus/ (FMI 3.0: fmus/fmi3/), only
those whose content changed.

A name is looked up as models/<name>.py (a plant: `model()`) or controllers/<name>.py (a
controller: `system(design)`, the design read from controllers/designs/<name>.yaml). With no
names every plant and every controller is built; a controller without a design file is
skipped with a message (run `make design` first).

`--urdf robot.urdf [--name N] [--end-stops] [--lock J=V] [--frames L,..] [--jacobians]
[--floating-base]` builds the FMU of a URDF robot instead (joint positions and velocities as
states, joint efforts as inputs u[1..n]); a bad file gets one line naming the element and
exit status 2, and an FMU of the same name built from another model is never replaced.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from cosim.modeling import ModelError, System, suggest

from .build import BuildError, build_fmu

ROOT = Path(__file__).resolve().parents[2]
PLANT_DIR = ROOT / "models"
CONTROLLER_DIR = ROOT / "controllers"


class SkipBuild(Exception):
    """Not an error: the FMU cannot be built yet (a controller's design is missing)."""


def _names(folder: Path) -> list[str]:
    return sorted(p.stem for p in folder.glob("*.py") if not p.stem.startswith("_"))


def plant_names() -> list[str]:
    return _names(PLANT_DIR)


def controller_names() -> list[str]:
    """controllers/<plant>_<law>.py files (helpers with other names are not controllers)."""
    plants = plant_names()
    return [n for n in _names(CONTROLLER_DIR) if any(n.startswith(p + "_") for p in plants)]


def _import(package: str, name: str):
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    return importlib.import_module(f"{package}.{name}")


def _load_design(name: str) -> dict:
    path = CONTROLLER_DIR / "designs" / f"{name}.yaml"
    if not path.is_file():
        raise SkipBuild(f"{name}: skipped, no design file {path.relative_to(ROOT)} "
                        f"(run `make design` first)")
    try:
        from cosim.control.designs import load_design
    except ImportError:  # the design layer is optional for the exporter
        import yaml
        return yaml.safe_load(path.read_text())
    return load_design(name)


def load_system(name: str) -> System:
    """The System declared under `name` (plant or controller), or raise ModelError."""
    if name in plant_names():
        mod = _import("models", name)
        if not hasattr(mod, "model"):
            raise ModelError(f"models/{name}.py: no function model() -> System")
        return mod.model()
    if name in controller_names():
        mod = _import("controllers", name)
        if not hasattr(mod, "system"):
            raise ModelError(f"controllers/{name}.py: no function system(design) -> System")
        return mod.system(_load_design(name))
    raise ModelError(f"no model or controller named {name!r} in models/ or controllers/"
                     + suggest(name, plant_names() + controller_names()))


def _source_of(name: str) -> str:
    folder = "models" if name in plant_names() else "controllers"
    return f"{folder}/{name}.py"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cosim.fmi", description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help="models/<name>.py or controllers/<name>.py")
    ap.add_argument("--out", default=str(ROOT / "fmus"), help="output folder (default fmus/)")
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                    help="FMI version (default 2; 3 builds into <out>/fmi3/)")
    ap.add_argument("--scalars", action="store_true",
                    help="--fmi 3: every variable a scalar (no arrays), for importers that "
                         "read scalars only (casadi 3.8)")
    ap.add_argument("--urdf", metavar="FILE", help="build the FMU of a URDF robot")
    ap.add_argument("--name", help="model (FMU) name for --urdf (default: the robot's name)")
    ap.add_argument("--end-stops", action="store_true",
                    help="--urdf: joint <limit>s become rigid end stops (state events)")
    ap.add_argument("--lock", action="append", default=[], metavar="JOINT[=VALUE]",
                    help="--urdf: weld a joint at VALUE (default 0), e.g. a gripper's fingers")
    ap.add_argument("--frames", default="", metavar="LINK,LINK",
                    help="--urdf: links whose position, rotation matrix and spatial velocity "
                         "(world coordinates) become outputs, e.g. tool0,wrist_3_link")
    ap.add_argument("--floating-base", action="store_true",
                    help="--urdf: the root link flies free (6 DOF: position, unit quaternion, "
                         "twist; a legged robot without contact)")
    ap.add_argument("--jacobians", action="store_true",
                    help="--urdf: the --frames' Jacobians as outputs too (<link>_J[r,k])")
    args = ap.parse_args(argv)
    out = Path(args.out) / "fmi3" if args.fmi == 3 else Path(args.out)
    if args.scalars and args.fmi != 3:
        ap.error("--scalars goes with --fmi 3")
    arrays = not args.scalars
    if args.urdf:
        return _build_urdf(args, out)
    if args.name or args.end_stops or args.lock or args.frames or args.jacobians or \
            args.floating_base:
        ap.error("--name, --end-stops, --lock, --frames, --jacobians and --floating-base go "
                 "with --urdf")
    names = args.names or plant_names() + controller_names()
    failed = 0
    for name in names:
        try:
            system = load_system(name)
            build_fmu(system, out, force=args.force, verbose=True, fmi=args.fmi, arrays=arrays)
        except SkipBuild as e:
            print(e)
            continue
        except (ModelError, BuildError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            failed += 1
            continue
        except Exception as e:  # a broken declaration file: say which, without a traceback
            print(f"error: {_source_of(name)}: {type(e).__name__}: {e}", file=sys.stderr)
            failed += 1
            continue
    return 1 if failed else 0


def _other_model_there(fmu: Path, system: System) -> str | None:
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
    from cosim.modeling.multibody.urdf import from_urdf
    if args.names:
        print("error: give either --urdf FILE or model names, not both", file=sys.stderr)
        return 2
    locked = {}
    for item in args.lock:
        joint, _, value = item.partition("=")
        try:
            locked[joint] = float(value) if value else 0.0
        except ValueError:
            print(f"error: --lock {item}: the value after '=' must be a number", file=sys.stderr)
            return 2
    try:
        frames = [f.strip() for f in args.frames.split(",") if f.strip()]
        if args.jacobians and not frames:
            print("error: --jacobians needs --frames LINK,...", file=sys.stderr)
            return 2
        system = from_urdf(args.urdf, name=args.name, end_stops=args.end_stops, locked=locked,
                           frames=frames, jacobians=args.jacobians,
                           floating_base=args.floating_base)
    except ModelError as e:  # URDFError included: one line, the element and what is wrong
        print(f"error: {e}", file=sys.stderr)
        return 2
    other = _other_model_there(out / f"{system.name}.fmu", system)
    if other and not args.force:
        # the FMU's name comes from <robot name>: never replace another model's FMU by it
        print(f"error: {out / (system.name + '.fmu')} holds another model ({other}); give "
              "--name to build this robot under another name, or --force to replace it",
              file=sys.stderr)
        return 2
    try:
        build_fmu(system, out, force=args.force, verbose=True, fmi=args.fmi, arrays=not args.scalars)
    except (BuildError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
