"""The paper's planar 3-link serial arm on its movable platform as a robot kind.

Joints (SI), the last six columns of :data:`kinematics.params.Q_FIELDS`: θ1, θ2, θ3 [rad]
(eqs 54-55) and the platform's placement x, y [m], λ [rad] (the variables of the paper's
problem 2, so named poses may move the platform; the arm's plane direction is
:func:`kinematics.serial.arm_angle`). Links: serial1..3 (A'B', B'C', C'G of
:func:`kinematics.serial.serial_points`). The base frame is the paper's frame 0; a scene's
mount moves it in the cell.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from .. import model as M
from ..params import N_Q, PlacementRanges, SerialParams
from ..serial import serial_points
from . import Joint, check_joint_batch

JOINT_NAMES = ("theta1", "theta2", "theta3", "x", "y", "lambda")
_N_ARM = 3


@dataclass(frozen=True, eq=False)
class PlanarArmRobot:
    """The arm (:class:`~kinematics.params.SerialParams`) with its placement ranges;
    implements :class:`kinematics.robots.RobotKind`."""

    name: str
    params: SerialParams = field(default_factory=SerialParams)
    placement: PlacementRanges = field(default_factory=PlacementRanges)

    @property
    def joints(self) -> tuple[Joint, ...]:
        p, pl = self.params, self.placement
        return (
            *(Joint(f"theta{k + 1}", "rad", p.joint_min[k], p.joint_max[k]) for k in range(3)),
            Joint("x", "m", *pl.x_range),
            Joint("y", "m", *pl.y_range),
            Joint("lambda", "rad", *pl.lam_range),
        )

    @property
    def link_names(self) -> tuple[str, ...]:
        return M.SERIAL_LINKS

    @property
    def radii(self) -> np.ndarray:
        return np.full(_N_ARM, self.params.link_diameter / 2)

    @property
    def gaps(self) -> np.ndarray:
        return np.zeros(_N_ARM)

    @property
    def link_joint_paths(self) -> tuple[tuple[str, ...], ...]:
        base = ("x", "y", "lambda")
        return tuple(base + tuple(f"theta{j + 1}" for j in range(k + 1)) for k in range(_N_ARM))

    def motion_weights(self, common: Collection[str] = ()) -> np.ndarray:
        """(3, 6) [m per rad or m]: bound on how far any point of each link moves per unit
        of each joint (:func:`kinematics.motion_bounds.serial_link_rates`, the paper cell's
        bounds); joints in ``common`` (shared by both bodies of a pair: a serial chain
        moves them together) count 0."""
        from ..motion_bounds import serial_link_rates

        w = serial_link_rates(self.params)
        w[:, [k for k, j in enumerate(JOINT_NAMES) if j in common]] = 0.0
        return w

    def link_segments(self, q) -> np.ndarray:
        """(N, 3, 2, 3) [m] capsule axes in the base frame (frame 0)."""
        q = check_joint_batch(self, q)
        q10 = np.zeros((q.shape[0], N_Q))
        q10[:, 4:] = q
        p = self.params
        pts = serial_points(q10, p.link_lengths, p.base_height, p.plane_offset, p.lambda_sign)
        ends = M.LINK_ENDPOINTS[len(M.TRIPOD_LINKS) :] - 8  # serial points are 8..11
        return np.ascontiguousarray(pts[:, ends])
