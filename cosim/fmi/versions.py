"""The FMI versions the exporter writes, each as what differs: its model description
writer, its C API layer over the version-free core (c/fmu_core.c), its headers and its
binary folders. Everything above (build.py) takes one of these and asks nothing else.

    variables.py (one neutral list)          c/fmu_core.c (one core)
        |                 |                     |                  |
    description2.py  description3.py      c/fmi2_functions.c  c/fmi3_functions.c
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType

from . import description2, description3
from .platforms import Platform

CORE_SOURCES = ("fmu_core.c", "fmu_core.h", "model.h")


@dataclass(frozen=True)
class FmiVersion:
    number: int
    writer: ModuleType           # model_description, extra_sources, description_variables
    api_source: str              # c/<this>: the exported API over the core
    headers: tuple[str, ...]     # the standard's headers the layer includes (fmpy's c-code)
    has_arrays: bool             # can its model description hold arrays
    one_macos_folder: bool       # both macOS builds in one universal library
    folder_attr: str             # the Platform field naming its binaries/ folder
    subfolder: str               # `cosim fmu` builds into <out>/<this>/ ("": <out>/)
    do_step: str                 # its words, for the documentation page
    error: str
    type_names: dict = field(default_factory=dict)

    @property
    def c_files(self) -> tuple[str, ...]:
        """The hand-written C shipped in sources/."""
        return CORE_SOURCES + (self.api_source,)

    @property
    def compiled(self) -> list[str]:
        """The translation units, in the order they are compiled."""
        return ["fmu_core.c", self.api_source, "model.c", "model_casadi.c"]

    def binary_folder(self, platform: Platform) -> str:
        return getattr(platform, self.folder_attr)


FMI2 = FmiVersion(2, description2, "fmi2_functions.c",
                  ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                  has_arrays=False, one_macos_folder=True, folder_attr="folder2", subfolder="",
                  do_step="fmi2DoStep", error="fmi2Error",
                  type_names={"float64": "Real", "int32": "Integer"})
FMI3 = FmiVersion(3, description3, "fmi3_functions.c",
                  ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
                  has_arrays=True, one_macos_folder=False, folder_attr="tuple3",
                  subfolder="fmi3", do_step="fmi3DoStep", error="fmi3Error",
                  type_names={"float64": "Float64", "int32": "Int32"})
VERSIONS = {v.number: v for v in (FMI2, FMI3)}
