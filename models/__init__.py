"""The plant library: one declaration file per plant, each with `model() -> System`.

    from models import load
    plant = load("dip_payload")          # or "trlm", "coaxial_arm", "furuta"
"""
from __future__ import annotations

import importlib

from cosim.modeling import ModelError, System, suggest

PLANTS = ("dip_payload", "trlm", "coaxial_arm", "furuta")


def load(name: str) -> System:
    """Build the plant `name` (a module models/<name>.py with a `model()` function)."""
    if name not in PLANTS:
        raise ModelError(f"no plant named {name!r} in models/ (valid: {', '.join(PLANTS)})"
                         + suggest(name, PLANTS))
    return importlib.import_module(f"models.{name}").model()
