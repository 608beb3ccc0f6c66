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
