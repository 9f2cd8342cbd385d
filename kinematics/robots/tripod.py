"""The paper's parallel tripod on its tilting turntable as a robot kind.

Joints (SI): z [m], ψ, θ, φ [rad] (the first four columns of :data:`kinematics.params.Q_FIELDS`;
φ is the turntable's tilt, a joint of this robot). Links: the ten capsules of the fused
kernel (:data:`kinematics.model.TRIPOD_LINKS`, endpoints :data:`kinematics.model.LINK_ENDPOINTS`
over the points of :func:`kinematics.tripod.tripod_points`); one moving box, the turntable
(axis-aligned in frame 1, its pose from φ by :func:`kinematics.tripod.to_frame0`). The robot's
base frame is the paper's frame 0 (eq. 18, with the offsets x0, y0 of the parameters).

Pairs inside the robot are those of the fused kernel (:func:`kinematics.model.pair_exclusion`):
a tripod is a closed chain, so joint paths alone cannot say which links share a joint.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from .. import model as M
from ..params import TripodParams, TurntableParams
from ..tripod import to_frame0, tripod_points
from . import Joint, check_joint_batch

#: Joint names in the order of a joint vector (the paper's z, ψ, θ, φ).
JOINT_NAMES = ("z", "psi", "theta", "phi")
_PLATFORM_PATH = ("phi", "z", "psi", "theta")
_BASE_PATH = ("phi",)


def frame1_poses(phi: np.ndarray, x0: float, y0: float) -> np.ndarray:
    """Pose of frame 1 in frame 0 for each φ (N,): (N, 3, 4) [R | t] with p0 = R p1 + t,
    from :func:`kinematics.tripod.to_frame0` (eq. 18)."""
    phi = np.asarray(phi, dtype=np.float64)
    c, s = np.cos(phi), np.sin(phi)
    zero = np.zeros_like(phi)
    t = np.stack(to_frame0((zero, zero, zero), c, s, x0, y0), axis=1)
    out = np.empty((phi.shape[0], 3, 4))
    out[:, :, 3] = t
    for k, e in enumerate(np.eye(3)):
        col = np.stack(to_frame0((zero + e[0], zero + e[1], zero + e[2]), c, s, x0, y0), axis=1)
        out[:, :, k] = col - t
    return out


@dataclass(frozen=True, eq=False)
class TripodRobot:
    """The tripod (:class:`~kinematics.params.TripodParams`) and its turntable; implements
    :class:`kinematics.robots.RobotKind` plus one moving box (``box_*``)."""

    name: str
    params: TripodParams = field(default_factory=TripodParams)
    turntable: TurntableParams = field(default_factory=TurntableParams)

    @property
    def joints(self) -> tuple[Joint, ...]:
        p = self.params
        return (
            Joint("z", "m", *p.z_range),
            Joint("psi", "rad", *p.psi_range),
            Joint("theta", "rad", *p.theta_range),
            Joint("phi", "rad", *p.phi_range),
        )

    @property
    def link_names(self) -> tuple[str, ...]:
        return M.TRIPOD_LINKS

    @property
    def radii(self) -> np.ndarray:
        return np.full(len(M.TRIPOD_LINKS), self.params.link_diameter / 2)

    @property
    def gaps(self) -> np.ndarray:
        """Capsules are the links themselves (the paper's model): gap 0."""
        return np.zeros(len(M.TRIPOD_LINKS))

    @property
    def link_joint_paths(self) -> tuple[tuple[str, ...], ...]:
        names = self.link_names
        return tuple(_BASE_PATH if n.startswith("base") else _PLATFORM_PATH for n in names)

    # the turntable
    @property
    def box_names(self) -> tuple[str, ...]:
        return ("turntable",)

    @property
    def box_joint_paths(self) -> tuple[tuple[str, ...], ...]:
        return (_BASE_PATH,)

    @property
    def box_extents(self) -> np.ndarray:
        """(1, 6) lo, hi of the turntable in frame 1 [m]."""
        lo, hi = self.turntable.box_frame1()
        return np.array([[*lo, *hi]], dtype=np.float64)

    def box_poses(self, q) -> np.ndarray:
        """(N, 1, 3, 4): pose of the turntable's frame (frame 1) in the base frame."""
        q = check_joint_batch(self, q)
        p = self.params
        return frame1_poses(q[:, 3], p.base_offset_x, p.base_offset_y)[:, None]

    def pair_exclusion(self, a: str, b: str) -> tuple[str, str] | None:
        """Why two bodies of this robot are not checked (None: checked), from the fused
        kernel's rule :func:`kinematics.model.pair_exclusion`."""
        why = M.pair_exclusion(a, b)
        if why == "rigid":
            return "rigid", "same rigid body (platform + tool, or base + turntable)"
        if why == "adjacent":
            shared = ", ".join(sorted(M._joints(a) & M._joints(b)))
            return "adjacent", f"share a joint ({shared})"
        return None

    def motion_weights(self, common: Collection[str] = ()) -> np.ndarray:
        """(n_links + 1, 4) [m per m or rad]: bound on how far any point of each link (then
        the turntable) moves per unit of (z, ψ, θ, φ), over the joint ranges
        (:func:`kinematics.motion_bounds.tripod_rates`, the paper cell's bounds). Joints in
        ``common`` move the other body of a pair with it: only φ (at the root) can; the
        platform links move relative to each other with z, ψ, θ (a closed chain)."""
        from ..motion_bounds import tripod_rates

        lz, lpsi, ltheta, rho_t, rho_b, rho_tt = tripod_rates(self.params, self.turntable)
        tilt = 0.0 if "phi" in common else 1.0
        rows = [
            (0.0, 0.0, 0.0, tilt * rho_b) if n.startswith("base")
            else (lz, lpsi, ltheta, tilt * rho_t) for n in self.link_names
        ]  # fmt: skip
        rows.append((0.0, 0.0, 0.0, tilt * rho_tt))
        return np.array(rows, dtype=np.float64)

    def link_segments(self, q) -> np.ndarray:
        """(N, 10, 2, 3) [m] capsule axes in the base frame (frame 0)."""
        q = check_joint_batch(self, q)
        p = self.params
        pts = tripod_points(q, p.platform_radius, p.base_radius, p.tool_offset,
                            p.base_offset_x, p.base_offset_y)[:, 1]  # fmt: skip
        ends = M.LINK_ENDPOINTS[: len(M.TRIPOD_LINKS)]
        return np.ascontiguousarray(pts[:, ends])
