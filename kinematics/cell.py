"""A cell of any robots: robot kinds at their mounts, obstacle boxes, the derived pair table,
link segments in the cell frame and the interference check of :mod:`kinematics.cell_kernel`
(forward kinematics fused into the pair loop of :mod:`kinematics.capsule_kernel`).

Joint vector of the cell q_all (N, dof): every robot's joints in the order of
:attr:`Cell.robots`, each robot's in its own order (:attr:`Cell.joint_names` gives
``robot.joint``). A mount is the pose of a robot's base frame in the cell frame (3, 4)
[R | t] [m]: p_cell = R p_base + t. For the paper's cell (:meth:`Cell.from_scene`) q_all
is the configuration vector of :data:`kinematics.params.Q_FIELDS` and both mounts are the
identity; :mod:`kinematics.cell_kernel` gives it the verdicts of the paper's fused kernel
(:func:`kinematics.interference.check_batch`) at its speed (``bench/interference.py``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .capsule_kernel import ROTATION_TOL, CapsuleResult, rotation_error
from .cell_kernel import CellData, check_cell, pack_cell, pair_details
from .pairs import AllowedPair, PairTable, derive_pairs
from .params import Box, ConfigError, Scene
from .robots import Joint, RobotKind

IDENTITY = np.hstack([np.eye(3), np.zeros((3, 1))])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation (3, 3) of roll, pitch, yaw [rad] as URDF reads them: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def mount_pose(position, rpy) -> np.ndarray:
    """(3, 4) pose from a position (3,) [m] and roll/pitch/yaw (3,) [rad]."""
    return np.hstack([rpy_matrix(*rpy), np.asarray(position, dtype=np.float64).reshape(3, 1)])


def _compose(mount: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """mount (3, 4) ∘ poses (..., 3, 4)."""
    out = np.empty_like(poses)
    out[..., :3] = mount[:, :3] @ poses[..., :3]
    out[..., 3] = poses[..., 3] @ mount[:, :3].T + mount[:, 3]
    return out


@dataclass(frozen=True, eq=False)
class Cell:
    """Robots, their mounts, obstacles (fixed, axis-aligned in the cell frame), the pair table."""

    robots: tuple[RobotKind, ...]
    mounts: tuple[np.ndarray, ...]
    obstacles: tuple[Box, ...] = ()
    allowed_pairs: tuple[AllowedPair, ...] = ()
    pairs: PairTable = field(init=False)

    def __post_init__(self) -> None:
        if len(self.mounts) != len(self.robots):
            raise ConfigError("cell: one mount per robot")
        for r, m in zip(self.robots, self.mounts):
            m = np.asarray(m, dtype=np.float64)
            if m.shape != (3, 4) or not np.isfinite(m).all():
                raise ConfigError(f"robots[{r.name}].mount: expected a finite (3, 4) pose")
            err, det = rotation_error(m[:, :3])
            if not (err <= ROTATION_TOL and det > 0):
                raise ConfigError(f"robots[{r.name}].mount: not a rotation (|R Rᵀ - I| = "
                                  f"{float(err):.2g}, allowed {ROTATION_TOL:g}; det = "
                                  f"{float(det):.6g}, must be > 0)")  # fmt: skip
        object.__setattr__(self, "pairs", derive_pairs(self.robots, self.obstacles,
                                                       self.allowed_pairs))  # fmt: skip

    @classmethod
    def from_scene(cls, scene: Scene, *, names: tuple[str, str] = ("tripod", "arm")) -> Cell:
        """The paper's cell of a :class:`~kinematics.params.Scene` (identity mounts)."""
        from .robots.planar_arm import PlanarArmRobot
        from .robots.tripod import TripodRobot

        robots = (
            TripodRobot(names[0], scene.tripod, scene.turntable),
            PlanarArmRobot(names[1], scene.serial, scene.placement_ranges),
        )
        return cls(robots, (IDENTITY, IDENTITY), scene.obstacles)

    # ------------------------------------------------------------------ joints
    @property
    def joints(self) -> tuple[Joint, ...]:
        """Every joint, named ``robot.joint``."""
        return tuple(
            Joint(f"{r.name}.{j.name}", j.unit, j.lower, j.upper) for r in self.robots
            for j in r.joints
        )  # fmt: skip

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def dof(self) -> int:
        return sum(len(r.joints) for r in self.robots)

    def split(self, q) -> list[np.ndarray]:
        """q_all (N, dof) -> each robot's (N, dof_r) (contiguous)."""
        a = np.asarray(q, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != self.dof:
            raise ValueError(
                f"q: expected shape (N, {self.dof}) {self.joint_names}, got {np.shape(q)}"
            )
        out, k = [], 0
        for r in self.robots:
            n = len(r.joints)
            out.append(np.ascontiguousarray(a[:, k : k + n]))
            k += n
        return out

    # ------------------------------------------------------------------ geometry
    @property
    def n_links(self) -> int:
        return sum(len(r.link_names) for r in self.robots)

    @property
    def radii(self) -> np.ndarray:
        return np.concatenate([np.asarray(r.radii, dtype=np.float64) for r in self.robots])

    def link_segments(self, q) -> np.ndarray:
        """Capsule axes of every link (N, n_links, 2, 3) [m] in the cell frame."""
        parts = []
        for r, m, qr in zip(self.robots, self.mounts, self.split(q)):
            s = r.link_segments(qr)
            parts.append(s @ m[:, :3].T + m[:, 3])
        return np.ascontiguousarray(np.concatenate(parts, axis=1))

    @property
    def box_extents(self) -> np.ndarray:
        """(K, 6) lo, hi of every box in its own frame [m]: robots' moving boxes, obstacles."""
        rows = []
        for r in self.robots:
            if getattr(r, "box_names", ()):
                rows.append(np.asarray(r.box_extents).reshape(-1, 6))  # type: ignore[attr-defined]
        rows += [np.array([[*b.lo, *b.hi]]) for b in self.obstacles]
        return np.concatenate(rows).reshape(-1, 6) if rows else np.zeros((0, 6))

    def box_poses(self, q) -> np.ndarray:
        """(N, K, 3, 4) pose of every box's frame in the cell frame."""
        qs = self.split(q)
        n = qs[0].shape[0] if qs else np.asarray(q).reshape(-1, 1).shape[0]
        parts = []
        for r, m, qr in zip(self.robots, self.mounts, qs):
            if getattr(r, "box_names", ()):
                parts.append(_compose(m, r.box_poses(qr)))  # type: ignore[attr-defined]
        fixed = np.broadcast_to(IDENTITY, (n, len(self.obstacles), 3, 4))
        return np.ascontiguousarray(np.concatenate([*parts, fixed], axis=1))

    def _pair_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        nl = self.n_links
        cap = [(p.a, p.b) for p in self.pairs.checked if p.kind == "capsule-capsule"]
        box = [(p.a, p.b - nl) for p in self.pairs.checked if p.kind == "capsule-box"]
        as_pairs = [np.array(x, dtype=np.int64).reshape(-1, 2) for x in (cap, box)]
        return as_pairs[0], as_pairs[1]

    @property
    def pair_names(self) -> list[str]:
        """Names ``a -- b`` of the checked pairs in the kernel's order (capsule pairs, then box)."""
        caps = [p for p in self.pairs.checked if p.kind == "capsule-capsule"]
        boxes = [p for p in self.pairs.checked if p.kind == "capsule-box"]
        return [" -- ".join(self.pairs.names(p)) for p in caps + boxes]

    @functools.cached_property
    def _kernel_data(self) -> CellData:
        return pack_cell(self)

    def check(self, q, *, threads: int | None = None) -> CapsuleResult:
        """Interference of N configurations q (N, dof) [SI]: collide, minimum clearance [m],
        its pair (indexes :attr:`pair_names`) and the colliding pairs' mask, from the fused
        kernel :func:`kinematics.cell_kernel.check_cell` (exact, every pair)."""
        return check_cell(self._kernel_data, q, names=self.joint_names, threads=threads)

    def pair_clearances(self, q) -> np.ndarray:
        """Clearance [m] of every checked pair (N, P) in :attr:`pair_names` order, every pair
        exactly (:func:`kinematics.cell_kernel.pair_details`)."""
        return pair_details(self._kernel_data, q, names=self.joint_names)[1]

    def closest_points(self, q) -> np.ndarray:
        """Closest points (N, P, 2, 3) [m] in the cell frame of every checked pair (in
        :attr:`pair_names` order) at q (N, dof): on the two capsule axes, or on the link's
        axis then on the box's surface (inside the box: the axis point itself). The
        minimum pair's are ``closest_points(q)[i, check(q).min_pair[i]]``."""
        return pair_details(self._kernel_data, q, names=self.joint_names)[2]


def joint_vector(
    cell: Cell, values: dict[str, float], base: Sequence[float] | None = None
) -> np.ndarray:
    """(dof,) SI from ``{"robot.joint": value}`` on top of ``base`` (default: zeros)."""
    names = cell.joint_names
    q = np.zeros(len(names)) if base is None else np.array(base, dtype=np.float64)
    for k, v in values.items():
        if k not in names:
            raise ConfigError(f"joint {k!r}: not a joint of the cell (joints: {', '.join(names)})")
        q[names.index(k)] = v
    return q
