"""Shared test fixtures.

FMUs by name (built on demand, reused while up to date):

    def test_something(fmu):
        path = fmu("dip_payload")        # -> pathlib.Path of fmus/dip_payload.fmu

or, outside a fixture, ``build_fmu_cached(name)``. A name is looked up, in this order, as a
test declaration tests/fmi_models/<name>.py (built into build/test-fmus/, not fmus/), a plant
models/<name>.py or a controller controllers/<name>.py with its design
controllers/designs/<name>.yaml (both built into fmus/). An FMU is rebuilt only when its
generated content changed (the GUID is a content hash), so the first test that asks for it
pays the ~1 s build and the others get the file. ``load_test_model(name)`` gives the `System`
of a tests/fmi_models declaration.
"""
from __future__ import annotations

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEST_MODEL_DIR = ROOT / "tests" / "fmi_models"
TEST_FMU_DIR = ROOT / "build" / "test-fmus"
FMU_DIR = ROOT / "fmus"

_built: dict[str, Path] = {}


def load_test_model(name: str):
    return importlib.import_module(f"tests.fmi_models.{name}").model()


def load_any_system(name: str):
    """The System of a test declaration, a plant or a controller, by name."""
    if (TEST_MODEL_DIR / f"{name}.py").is_file():
        return load_test_model(name)
    from cosim.workspace import load_system
    return load_system(name)


def build_fmu_cached(name: str) -> Path:
    """Path of the FMU `name`, building it if missing or stale (once per test session)."""
    if name not in _built:
        from cosim.fmi import build_fmu
        from cosim.workspace import SkipBuild
        out = TEST_FMU_DIR if (TEST_MODEL_DIR / f"{name}.py").is_file() else FMU_DIR
        try:
            system = load_any_system(name)
        except SkipBuild as e:  # a controller whose design has not been computed yet
            pytest.fail(str(e), pytrace=False)
        _built[name] = build_fmu(system, out)
    return _built[name]


_built3: dict[str, Path] = {}


def build_fmu3_cached(name: str) -> Path:
    """The FMI 3.0 twin of build_fmu_cached(name), in <its folder>/fmi3/."""
    if name not in _built3:
        from cosim.fmi import build_fmu
        from cosim.workspace import SkipBuild
        out = TEST_FMU_DIR if (TEST_MODEL_DIR / f"{name}.py").is_file() else FMU_DIR
        try:
            system = load_any_system(name)
        except SkipBuild as e:
            pytest.fail(str(e), pytrace=False)
        _built3[name] = build_fmu(system, out / "fmi3", fmi=3)
    return _built3[name]


_built3s: dict[str, Path] = {}


def build_fmu3_scalars_cached(name: str) -> Path:
    """The all-scalar FMI 3.0 build of `name` (build_fmu(..., fmi=3, arrays=False)), in
    build/test-fmus/fmi3-scalars/: the 3.0 layout importers that read scalars only need."""
    if name not in _built3s:
        from cosim.fmi import build_fmu
        _built3s[name] = build_fmu(load_any_system(name), TEST_FMU_DIR / "fmi3-scalars",
                                   fmi=3, arrays=False)
    return _built3s[name]


@pytest.fixture(scope="session")
def fmu3_scalars():
    """fmu3_scalars(name) -> Path of the all-scalar FMI 3.0 FMU of `name`."""
    return build_fmu3_scalars_cached


@pytest.fixture(scope="session")
def fmu3():
    """fmu3(name) -> Path of the FMI 3.0 FMU of a test model, plant or controller."""
    return build_fmu3_cached


@pytest.fixture(scope="session")
def fmu():
    """fmu(name) -> Path of a built FMU (see the module docstring)."""
    return build_fmu_cached
