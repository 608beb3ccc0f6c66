"""Where the example-robot-data URDFs are (installed by `make robots` outside the venv).

The folder is $COSIM_ROBOT_DATA, else ~/.cache/cosim/example-robot-data-<version>; the
package ships its robots under cmeel.prefix/share/example-robot-data/robots/.
"""
from __future__ import annotations

import os
from pathlib import Path

VERSION = "6.0.0"
ROBOTS = {
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}
# Fixed fingers for the 7-joint arm (the second finger mimics the first, so both are welded).
PANDA_LOCKED = {"panda_finger_joint1": 0.0}


def cache_dir() -> Path:
    env = os.environ.get("COSIM_ROBOT_DATA")
    return Path(env) if env else Path.home() / ".cache" / "cosim" / f"example-robot-data-{VERSION}"


def urdf_path(robot: str) -> Path | None:
    """Path of a robot's URDF, or None when the package is not installed."""
    p = cache_dir() / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / ROBOTS[robot]
    return p if p.is_file() else None


def missing_reason() -> str:
    return (f"example-robot-data {VERSION} is not installed in {cache_dir()} "
            "(`make robots` installs it; it needs the Python package index)")
