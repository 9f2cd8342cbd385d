"""Robot kinds behind one small interface: joints, link capsules for batches of joint vectors.

A robot kind (the URDF chain of :mod:`kinematics.robots.urdf_chain`; later the tripod and the
planar arm) describes

* its **joints** — name, unit (``"rad"`` or ``"m"``) and range, in the order of the columns of
  a joint vector;
* its **links** — one capsule (p0, p1, radius) each, named, with the moving joints between the
  robot's base and the link (:attr:`RobotKind.link_joint_paths`: what the pair table of
  :mod:`kinematics.pairs` needs to find adjacent and rigidly connected links);
* :meth:`RobotKind.link_segments` — the capsules' axis segments for a batch of joint vectors
  q (N, dof) as an array (N, n_links, 2, 3) float64 [m] in the robot's base frame;
* ``motion_weights(common)`` — (n_links + n_boxes, dof) bounds on how far any point of a
  link (then a moving box) moves per unit of each joint, joints in ``common`` not counted:
  the Lipschitz weights of the certified motion check (:mod:`kinematics.cell_motion`).

Interval link segments over boxes of joint values need :mod:`coverings.interval`, which
``kinematics`` must not import: they are functions of the coverings package with the
signature of :class:`IntervalLinkSegments` (for URDF chains
:func:`coverings.urdf_workspace.interval_link_segments`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..params import ConfigError

__all__ = ["ConfigError", "IntervalLinkSegments", "Joint", "RobotKind", "check_joint_batch"]

#: Units a joint value may have.
JOINT_UNITS = ("rad", "m")


@dataclass(frozen=True)
class Joint:
    """One joint coordinate: name, unit (``"rad"`` or ``"m"``) and range [lower, upper] (SI)."""

    name: str
    unit: str
    lower: float
    upper: float

    def __post_init__(self) -> None:
        if self.unit not in JOINT_UNITS:
            raise ConfigError(f"joint {self.name}: unit {self.unit!r} is not one of {JOINT_UNITS}")
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ConfigError(
                f"joint {self.name}: range [{self.lower}, {self.upper}] {self.unit} must be finite"
            )
        if not self.lower <= self.upper:
            raise ConfigError(
                f"joint {self.name}: lower = {self.lower} {self.unit} must be <= upper ="
                f" {self.upper} {self.unit}"
            )


@runtime_checkable
class RobotKind(Protocol):
    """What every robot kind provides (see the module docstring)."""

    @property
    def name(self) -> str:
        """The robot's name (prefix of its link names in a cell)."""
        ...

    @property
    def joints(self) -> tuple[Joint, ...]:
        """The joint coordinates, in the order of a joint vector's columns."""
        ...

    @property
    def link_names(self) -> tuple[str, ...]:
        """Names of the links that carry a capsule, in the order of :meth:`link_segments`."""
        ...

    @property
    def radii(self) -> np.ndarray:
        """Capsule radii (n_links,) [m]."""
        ...

    @property
    def link_joint_paths(self) -> tuple[tuple[str, ...], ...]:
        """For each link, the names of the moving joints from the base to it (base first).

        Links with equal paths are rigidly connected; an empty path is fixed to the base.
        """
        ...

    def link_segments(self, q: np.ndarray) -> np.ndarray:
        """Capsule axis segments (N, n_links, 2, 3) [m], base frame, for q (N, dof) (SI)."""
        ...


class IntervalLinkSegments(Protocol):
    """Enclosures of the link segments over boxes of joint values (coverings package).

    ``f(robot, q_lo, q_hi) -> (lo, hi)``: q_lo, q_hi (B, dof) [SI]; lo, hi (B, n_links, 2, 3)
    [m] bound every coordinate of both segment ends for every q in the box.
    """

    def __call__(
        self, robot: RobotKind, q_lo: np.ndarray, q_hi: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


def check_joint_batch(robot: RobotKind, q, what: str = "q") -> np.ndarray:
    """q as a contiguous float64 array (N, dof); raises ValueError naming the problem."""
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    dof = len(robot.joints)
    if a.ndim != 2 or a.shape[1] != dof:
        raise ValueError(
            f"{what}: expected shape (N, {dof}) for {robot.name}'s joints"
            f" {[j.name for j in robot.joints]}, got {np.shape(q)}"
        )
    if not np.isfinite(a).all():
        raise ValueError(f"{what}: contains NaN or infinite joint values")
    return np.ascontiguousarray(a)
