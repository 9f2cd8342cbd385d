"""Slow, obvious references for URDF chains and capsule geometry (plain numpy, no kernels).

* Forward kinematics: 4×4 homogeneous matrices straight from yourdfpy's parsed joints,
  rotation by scipy's rotation vector (axis·angle), recursion from the root, one
  configuration at a time.
* Point–triangle distance: projection on the plane if it falls inside (barycentric
  coordinates), else the nearest of the three edges (point–segment).
* Capsule surface distance: random points on the capsule's surface.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def urdf_frames_one(robot, q_by_joint: dict[str, float]) -> dict[str, np.ndarray]:
    """Every link's 4×4 pose in the root frame; q_by_joint: every moving joint's value."""
    by_child = {j.child: j for j in robot.joints}
    out: dict[str, np.ndarray] = {}

    def pose(link: str) -> np.ndarray:
        if link in out:
            return out[link]
        j = by_child.get(link)
        if j is None:
            t = np.eye(4)
        else:
            m = np.eye(4)
            if j.type != "fixed":
                u = np.asarray(j.axis if j.axis is not None else (1.0, 0, 0), dtype=float)
                u = u / np.linalg.norm(u)
                v = q_by_joint[j.name]
                if j.type in ("revolute", "continuous"):
                    m[:3, :3] = Rotation.from_rotvec(u * v).as_matrix()
                else:
                    m[:3, 3] = u * v
            o = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            t = pose(j.parent) @ o @ m
        out[link] = t
        return t

    for lk in robot.links:
        pose(lk.name)
    return out


def point_segment_dist(p, a, b) -> float:
    d = b - a
    dd = float(d @ d)
    s = 0.0 if dd == 0 else min(max(float((p - a) @ d) / dd, 0.0), 1.0)
    return float(np.linalg.norm(p - (a + s * d)))


def point_triangle_dist(p, tri) -> float:
    """Distance from p (3,) to the triangle tri (3, 3)."""
    a, b, c = tri
    n = np.cross(b - a, c - a)
    nn = float(n @ n)
    if nn > 0:
        x = p - (float((p - a) @ n) / nn) * n  # projection on the plane
        # barycentric coordinates of x
        v0, v1, v2 = b - a, c - a, x - a
        d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
        d20, d21 = v2 @ v0, v2 @ v1
        den = d00 * d11 - d01 * d01
        v = (d11 * d20 - d01 * d21) / den
        w = (d00 * d21 - d01 * d20) / den
        if v >= 0 and w >= 0 and v + w <= 1:
            return float(np.linalg.norm(p - x))
    return min(
        point_segment_dist(p, a, b), point_segment_dist(p, b, c), point_segment_dist(p, a, c)
    )


def random_capsule_surface(p0, p1, radius, n, rng) -> np.ndarray:
    """n random points (n, 3) on the surface of the capsule (p0, p1, radius)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    t = rng.uniform(0, 1, n)
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    d = p1 - p0
    L = float(np.linalg.norm(d))
    if L > 0:
        u = d / L
        # on the cylinder: remove the axial part; on a cap: keep directions pointing out
        side = rng.uniform(0, 1, n) < (2 * L) / (2 * L + 4 * radius)
        radial = dirs - (dirs @ u)[:, None] * u
        radial /= np.linalg.norm(radial, axis=1)[:, None]
        cyl = p0 + t[:, None] * d + radius * radial
        sgn = np.sign(dirs @ u)
        caps = np.where((sgn > 0)[:, None], p1, p0) + radius * dirs
        return np.where(side[:, None], cyl, caps)
    return p0 + radius * dirs


def capsule_axis_distance(p, p0, p1) -> float:
    return point_segment_dist(np.asarray(p, float), np.asarray(p0, float), np.asarray(p1, float))


def sphere_volume(r: float) -> float:
    return 4.0 / 3.0 * math.pi * r**3
