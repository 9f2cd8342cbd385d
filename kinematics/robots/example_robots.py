"""Real robots from the PyPI package ``example-robot-data`` (extra ``robots``): UR5, Panda.

The wheel installs its URDFs and meshes under ``<site-packages>/cmeel.prefix/share/
example-robot-data/robots``; its URDFs refer to meshes as
``package://example-robot-data/robots/...``, resolved here through the distribution's
install folder (no Python loader module needed, nothing downloaded).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

from ..params import ConfigError

DISTRIBUTION = "example-robot-data"
INSTALL_HINT = 'pip install "multirobot[robots]" (in a clone: pip install -e ".[robots]")'
#: URDF of each shipped robot, relative to the package's share folder.
ROBOT_URDFS = {
    "ur5": "robots/ur_description/urdf/ur5_robot.urdf",
    "panda": "robots/panda_description/urdf/panda.urdf",
}


def share_dir() -> Path:
    """The installed ``share/example-robot-data`` folder; ConfigError saying how to get it."""
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            f"the robot models need the package {DISTRIBUTION!r}: {INSTALL_HINT}"
        ) from None
    d = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (d / "robots").is_dir():
        raise ConfigError(
            f"{DISTRIBUTION} is installed but {d / 'robots'} is missing: reinstall ({INSTALL_HINT})"
        )
    return d


def package_dirs() -> dict[str, Path]:
    """``package://`` name -> folder for the example-robot-data URDFs."""
    return {DISTRIBUTION: share_dir()}


def urdf_path(robot: str) -> Path:
    """Path of a shipped robot's URDF (``"ur5"`` or ``"panda"``)."""
    if robot not in ROBOT_URDFS:
        raise ConfigError(f"robot {robot!r}: not one of the shipped robots {sorted(ROBOT_URDFS)}")
    return share_dir() / ROBOT_URDFS[robot]


def load_robot(robot: str, **kwargs: Any):
    """:func:`kinematics.robots.urdf_chain.load_urdf_chain` of a shipped robot (name = key)."""
    from .urdf_chain import load_urdf_chain

    kwargs.setdefault("name", robot)
    return load_urdf_chain(urdf_path(robot), **kwargs)
