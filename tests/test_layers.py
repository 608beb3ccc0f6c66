"""Layers that say what they do: judging (cosim.analysis) never runs anything, so importing
it loads neither the runner nor the master; the figure and claims files are read through the
scenario package's public API; the interrupt flag is one module (cosim.interrupt)."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_analysis_layer_imports_no_runner_and_no_master():
    code = ("import sys, cosim.analysis.claims, cosim.analysis.expect, cosim.analysis.outcome; "
            "print(sorted(m for m in sys.modules if m.startswith(('cosim.master', 'cosim.runner'))))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def _private_imports(path: Path):
    tree = ast.parse(path.read_text())
    return [(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
            for a in n.names if a.name.startswith("_") and "scenario" in (n.module or "")]


def test_figure_and_claims_files_use_the_scenario_packages_public_api():
    for f in ("cosim/report/figspec.py", "cosim/analysis/claims.py"):
        assert _private_imports(ROOT / f) == [], f


def test_one_interrupt_flag_under_both_names():
    import cosim.interrupt as bottom
    import cosim.master.interrupt as old
    assert old.check is bottom.check and old.handling is bottom.handling


def _module_of(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, known: set[str]) -> set[str]:
    """The cosim modules `path` imports anywhere (in functions too: a lazy import is still a
    dependency), with the packages each import runs."""
    mod = _module_of(path)
    pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = set()
    tree = ast.parse(path.read_text())
    # a module's script entry (`if __name__ == "__main__":`, e.g. a shim to the cosim command)
    # never runs on import: it is no dependency of the module
    for n in tree.body:
        if isinstance(n, ast.If) and "__name__" in ast.unparse(n.test):
            tree.body.remove(n)
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            base = pkg.split(".")[:len(pkg.split(".")) - n.level + 1] if n.level else []
            target = ".".join(base + ([n.module] if n.module else []))
            names = [target] + [f"{target}.{a.name}" for a in n.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            out |= {".".join(parts[:i]) for i in range(1, len(parts) + 1)}
    return out & known


def _reachable(start: str) -> set[str]:
    files = {_module_of(p): p for p in (ROOT / "cosim").rglob("*.py")}
    seen, todo = set(), [start]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += _imports(files[m], set(files))
    return seen


def test_margins_and_the_report_import_each_other_no_more():
    """The report shows margins (it imports cosim.margin); a margin's content key came from
    cosim.report.cache, so each imported the other. The key is cosim.content_key now: nothing
    cosim.margin reaches, lazily or not, is part of the report."""
    assert "cosim.margin" in _reachable("cosim.report.margins")      # the direction kept
    reached = _reachable("cosim.margin")
    assert "cosim.content_key" in reached
    assert sorted(m for m in reached if m == "cosim.report" or m.startswith("cosim.report.")) \
        == []


def test_no_module_but_the_engine_reads_a_master_underscore_attribute():
    """The stepping algorithms (kernel.py, adaptive.py, the sensitivities) and Session drive
    a run through the Master's public names (engine.py's 'the core, as the stepping
    algorithms drive it'); only engine.py touches the attributes behind them. A Master is
    named m, master, _master, self.m or run.m across the package."""
    root = Path(__file__).resolve().parents[1] / "cosim"
    names = {"m", "master", "_master"}
    found = []
    for path in sorted(root.rglob("*.py")):
        if path == root / "master" / "engine.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                continue
            v = node.value
            if (isinstance(v, ast.Name) and v.id in names) or \
                    (isinstance(v, ast.Attribute) and v.attr in names):
                found.append(f"{path.relative_to(root)}:{node.lineno}: .{node.attr}")
    assert not found, found
