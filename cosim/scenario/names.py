"""The one rule for scenario names: they become folder and file names under results/.

A name is letters, digits, `_`, `.` and `-` (no path separator, no shell character), not `.`
or `..` (which would address the parent or a hidden file), not `sweeps` (results/sweeps/ is
the sweeps' namespace), at most 100 characters (a file name of results/<name>/<name>.json
stays far below the 255-byte limit).
"""
from __future__ import annotations

import re

NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
MAX_NAME = 100


def name_problem(name) -> str | None:
    """Why `name` is not a valid scenario name, or None when it is."""
    if not isinstance(name, str) or not name:
        return "a scenario name must be a non-empty word"
    if len(name) > MAX_NAME:
        return f"a scenario name has at most {MAX_NAME} characters (this one has {len(name)})"
    if not NAME_RE.fullmatch(name):
        bad = sorted({ch for ch in name if not NAME_RE.fullmatch(ch)})
        shown = "".join(bad)[:10].encode("unicode_escape").decode()
        return f"a scenario name is letters, digits, _ . - only (not {shown!r})"
    if name.startswith("-"):
        return "a scenario name does not start with - (it would read as an option)"
    if name == "sweeps":
        return "'sweeps' is not a scenario name (results/sweeps/ holds the sweeps' folders)"
    if name in (".", ".."):
        return f"{name!r} is not a scenario name (it names a folder)"
    return None


def bad_name_error(arg: str, problem: str):
    """A ScenarioError for a command-line name: printed as one line without file:line."""
    from .errors import ScenarioError

    class BadName(ScenarioError):
        def __str__(self):
            return self.message

    shown = arg if len(arg) <= 60 else arg[:57] + "..."
    return BadName(arg, 0, f"scenario name {shown!r}: {problem}")
