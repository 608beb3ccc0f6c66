"""The workspace: a folder of models, controllers and scenarios that the tool works on.

A workspace is a folder with a `cosim.toml` (or a `[tool.cosim]` table in its
`pyproject.toml`) and, inside it:

    models/                 plants: <name>.py with model() -> System
    controllers/            controllers: <name>.py with system(design) -> System (and design())
      designs/              computed designs, <name>.yaml (`cosim design`)
    scenarios/              one YAML file per experiment
      reference/            regression references (`cosim bless`, `cosim regress`)
      sweeps/  figures/     sweep files, figure files
    fmus/ results/ report/  what the tool writes (generated, not committed)

Every command finds its workspace the way git finds a repository: `--workspace DIR`, else
the environment variable COSIM_WORKSPACE, else the current folder and then each folder above
it. Outside any workspace, commands that are given files (a scenario path, an FMU) still run
and write their results under the current folder.

Plants and controllers are discovered, never listed: every `models/*.py` and
`controllers/*.py` whose name does not start with `_`. The workspace's root goes first on
sys.path, so model files import each other as `models.<name>` and `controllers.<name>`, as a
Modelica library's classes name each other; one process works on one workspace at a time.
"""
from __future__ import annotations

import importlib
import os
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

MARKER = "cosim.toml"
ENV = "COSIM_WORKSPACE"
# the keys cosim.toml (or [tool.cosim]) may hold; anything else is a mistake worth a line
KEYS = {"name": "the workspace's name (text)",
        "description": "one line saying what the workspace is for (text)"}


class WorkspaceError(ValueError):
    """A workspace that cannot be used as it is: the message names the file (and line)."""


@dataclass
class Workspace:
    root: Path
    name: str = ""
    description: str = ""
    found: bool = True          # False: no cosim.toml here or above (a loose folder)
    config: Path | None = None
    _registry: dict | None = field(default=None, repr=False)

    # -- paths ---------------------------------------------------------------------------
    @property
    def models(self) -> Path:
        return self.root / "models"

    @property
    def controllers(self) -> Path:
        return self.root / "controllers"

    @property
    def designs(self) -> Path:
        return self.controllers / "designs"

    @property
    def scenarios(self) -> Path:
        return self.root / "scenarios"

    @property
    def references(self) -> Path:
        return self.scenarios / "reference"

    @property
    def sweeps(self) -> Path:
        return self.scenarios / "sweeps"

    @property
    def figures(self) -> Path:
        return self.scenarios / "figures"

    @property
    def fmus(self) -> Path:
        return self.root / "fmus"

    @property
    def results(self) -> Path:
        return self.root / "results"

    @property
    def report(self) -> Path:
        return self.root / "report"

    def design_path(self, name: str) -> Path:
        return self.designs / f"{name}.yaml"

    def scenario_path(self, name: str) -> Path:
        return self.scenarios / f"{name}.yaml"

    def scenario_files(self) -> list[Path]:
        return sorted(self.scenarios.glob("*.yaml"))

    def rel(self, p: Path) -> str:
        """`p` relative to the workspace where it lies inside it (for messages)."""
        try:
            return Path(p).resolve().relative_to(self.root).as_posix()
        except ValueError:
            return str(p)

    # -- the model registry ----------------------------------------------------------------
    def registry(self) -> dict[str, Path]:
        """name -> declaration file of every plant and controller; two of one name refuse."""
        if self._registry is None:
            reg: dict[str, Path] = {}
            for folder in (self.models, self.controllers):
                for p in sorted(folder.glob("*.py")):
                    if p.stem.startswith("_"):
                        continue
                    if p.stem in reg:
                        raise WorkspaceError(
                            f"{self.rel(p)}:1: a model named {p.stem!r} is declared twice "
                            f"(also {self.rel(reg[p.stem])}); rename one of the files")
                    reg[p.stem] = p
            self._registry = reg
        return self._registry

    def plant_names(self) -> list[str]:
        return [n for n, p in self.registry().items() if p.parent == self.models]

    def controller_names(self) -> list[str]:
        return [n for n, p in self.registry().items() if p.parent == self.controllers]

    def module(self, name: str):
        """The declaration module of plant or controller `name` (imported once)."""
        from .modeling import ModelError, suggest
        reg = self.registry()
        if name not in reg:
            where = "models/ or controllers/ of " + str(self.root)
            raise ModelError(f"no model or controller named {name!r} in {where}"
                             + suggest(name, list(reg)))
        self.activate()
        package = "models" if reg[name].parent == self.models else "controllers"
        try:
            return importlib.import_module(f"{package}.{name}")
        except SyntaxError as e:
            raise ModelError(f"{self.rel(Path(e.filename or reg[name]))}:{e.lineno}: "
                             f"{e.msg}") from None
        except ModelError:
            raise
        except Exception as e:      # a model file that raises on import: its line, no traceback
            raise ModelError(f"{_raising_line(e, reg[name], self)}: {type(e).__name__} while "
                             f"importing: {e}") from None

    def load_system(self, name: str):
        """The System declared under `name` (plant or controller), or raise ModelError."""
        from .modeling import ModelError
        mod = self.module(name)
        src = self.rel(self.registry()[name])
        try:
            if name in self.plant_names():
                if not hasattr(mod, "model"):
                    raise ModelError(f"{src}: no function model() -> System")
                return mod.model()
            if not hasattr(mod, "system"):
                raise ModelError(f"{src}: no function system(design) -> System")
            system = mod.system(self.load_design(name))
        except (ModelError, SkipBuild):
            raise
        except Exception as e:
            raise ModelError(f"{_raising_line(e, self.registry()[name], self)}: "
                             f"{type(e).__name__}: {e}") from None
        from .control.designs import with_provenance
        return with_provenance(system, name)     # the FMU carries what its design saw

    def load_design(self, name: str) -> dict:
        path = self.design_path(name)
        if not path.is_file():
            raise SkipBuild(f"{name}: skipped, no design file {self.rel(path)} "
                            f"(run `cosim design {name}` first)")
        from .control.designs import load_design
        return load_design(name)

    def designable(self) -> list[str]:
        """Controllers whose module defines design(), in dependency order: a controller
        that imports another (`from controllers import x`) is designed after it."""
        names = self.controller_names()
        deps = {n: _controller_imports(self.registry()[n], names) for n in names}
        order: list[str] = []

        def visit(n, path=()):
            if n in order:
                return
            if n in path:
                raise WorkspaceError(f"{self.rel(self.registry()[n])}:1: controllers import "
                                     f"each other in a cycle: {' -> '.join(path + (n,))}")
            for d in deps[n]:
                visit(d, path + (n,))
            order.append(n)

        for n in names:
            visit(n)
        return [n for n in order if _defines(self.registry()[n], "design")]

    def activate(self) -> None:
        """Put this workspace's root first on sys.path; forget another workspace's
        `models`/`controllers` packages if they were imported in this process."""
        root = str(self.root)
        for pkg in ("models", "controllers"):
            m = sys.modules.get(pkg)
            f = getattr(m, "__file__", None) if m else None
            if m is not None and (f is None or Path(f).resolve().parent.parent != self.root):
                for k in [k for k in sys.modules if k == pkg or k.startswith(pkg + ".")]:
                    del sys.modules[k]
        if sys.path[:1] != [root]:
            if root in sys.path:
                sys.path.remove(root)
            sys.path.insert(0, root)
        importlib.invalidate_caches()


class SkipBuild(Exception):
    """Not an error: the FMU cannot be built yet (a controller's design is missing)."""


def _defines(path: Path, fn: str) -> bool:
    import ast
    try:
        tree = ast.parse(path.read_text(), str(path))
    except SyntaxError:
        return True             # let the import report it, with its line
    return any(isinstance(n, ast.FunctionDef) and n.name == fn for n in tree.body)


def _controller_imports(path: Path, names) -> list[str]:
    import ast
    try:
        tree = ast.parse(path.read_text(), str(path))
    except SyntaxError:
        return []
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and n.module == "controllers":
            out += [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom) and (n.module or "").startswith("controllers."):
            out.append(n.module.split(".", 1)[1])
        elif isinstance(n, ast.Import):
            out += [a.name.split(".", 1)[1] for a in n.names
                    if a.name.startswith("controllers.")]
    return [o for o in dict.fromkeys(out) if o in names and o != path.stem]


def _raising_line(exc: BaseException, path: Path, ws: Workspace) -> str:
    """file:line of the innermost frame of the traceback inside the workspace."""
    tb, best = exc.__traceback__, None
    while tb is not None:
        f = Path(tb.tb_frame.f_code.co_filename)
        try:
            f.resolve().relative_to(ws.root)
            best = (f, tb.tb_lineno)
        except ValueError:
            pass
        tb = tb.tb_next
    if best is None:
        return ws.rel(path)
    return f"{ws.rel(best[0])}:{best[1]}"


# -- finding a workspace ---------------------------------------------------------------------

def _config_of(folder: Path) -> tuple[Path, dict] | None:
    """(file, table) of the workspace marker in `folder`, or None."""
    marker = folder / MARKER
    if marker.is_file():
        return marker, _read_toml(marker)
    py = folder / "pyproject.toml"
    if py.is_file():
        try:
            data = tomllib.loads(py.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError):
            return None             # somebody else's broken pyproject is not ours to judge
        table = data.get("tool", {}).get("cosim")
        if isinstance(table, dict):
            return py, table
    return None


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise WorkspaceError(f"{path}: not valid TOML ({e})") from None
    except UnicodeDecodeError:
        raise WorkspaceError(f"{path}: not a text file (UTF-8)") from None


def _line_of(path: Path, key: str) -> int:
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        if line.split("=", 1)[0].strip().strip('"\'') == key or line.strip() == f"[{key}]":
            return i
    return 1


def _checked(path: Path, table: dict, root: Path) -> Workspace:
    for k, v in table.items():
        if k not in KEYS:
            from .modeling import suggest
            raise WorkspaceError(
                f"{path}:{_line_of(path, k)}: unknown key {k!r}"
                + suggest(k, list(KEYS)) + "; valid keys: "
                + "; ".join(f"{n} ({w})" for n, w in KEYS.items()))
        if not isinstance(v, str):
            raise WorkspaceError(f"{path}:{_line_of(path, k)}: {k} must be text, "
                                 f"not {type(v).__name__}")
    return Workspace(root.resolve(), table.get("name", root.name),
                     table.get("description", ""), True, path)


def find(start: str | Path | None = None, explicit: str | Path | None = None) -> Workspace:
    """The workspace: `explicit` (or $COSIM_WORKSPACE) as given, else the first folder
    from `start` (the current folder) upward that has a cosim.toml or [tool.cosim]."""
    explicit = explicit or os.environ.get(ENV) or None
    if explicit:
        root = Path(explicit).expanduser()
        if not root.is_dir():
            raise WorkspaceError(f"workspace {str(root)!r} is not a folder "
                                 f"({'--workspace' if not os.environ.get(ENV) else ENV})")
        got = _config_of(root)
        if got is None:
            raise WorkspaceError(f"{root}: not a cosim workspace (no {MARKER} and no "
                                 "[tool.cosim] in pyproject.toml); `cosim init DIR` makes one")
        return _checked(*got, root)
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        got = _config_of(folder)
        if got is not None:
            return _checked(*got, folder)
    return Workspace(here, here.name, "", False, None)


_current: Workspace | None = None
_chosen = False             # set by use(): kept whatever the current folder becomes
_found_from: str | None = None


def current() -> Workspace:
    """The workspace of this process: the one use() chose, else the one found from the
    current folder (found again when the current folder changes)."""
    global _current, _found_from
    if _chosen and _current is not None:
        return _current
    here = os.getcwd()
    if _current is None or here != _found_from:
        _current, _found_from = find(), here
    return _current


def use(ws: Workspace | str | Path | None) -> Workspace | None:
    """Make `ws` (a Workspace or a folder) the workspace of this process; None: find it from
    the current folder again, as current() does by default (and return None)."""
    global _current, _chosen, _found_from
    if ws is None:
        _current, _chosen, _found_from = None, False, None
        return None
    else:
        _current = ws if isinstance(ws, Workspace) else find(explicit=ws)
        _chosen = True
    return current()


def require() -> Workspace:
    """current(), refusing a loose folder (for commands that need models or scenarios)."""
    ws = current()
    if not ws.found:
        raise WorkspaceError(f"{ws.root}: not inside a cosim workspace (no {MARKER} here or "
                             f"above); `cosim init DIR` makes one, or pass --workspace DIR")
    return ws


# module-level shorthands used across the tool
def load_system(name: str):
    return current().load_system(name)


def plant_names() -> list[str]:
    return current().plant_names()


def controller_names() -> list[str]:
    return current().controller_names()
