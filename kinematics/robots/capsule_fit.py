"""Capsules around collision geometry: the smallest enclosing capsule along a principal axis,
and how far it stands off the geometry (the gap).

**Fit.** For points v_i with radii r_i ≥ 0 (mesh vertices and box corners have r = 0, a
sphere is its centre with its radius) and a line c + t·u, the capsule with axis segment
[c + a·u, c + b·u] and radius R contains every ball B(v_i, r_i) iff R ≥ ρ_i + r_i and
b ≥ t_i - √((R - r_i)² - ρ_i²), a ≤ t_i + √((R - r_i)² - ρ_i²) (t_i, ρ_i: axial and radial
coordinates of v_i). For each R the shortest segment is therefore explicit, and
:func:`fit_capsule` minimises the capsule's volume πR²L + 4/3πR³ over R (a grid, then a
golden-section refinement). The line runs along each of the points' three principal axes
(PCA) in turn, through the points' centroid or through the centre of their bounding box
across that axis; the smallest of these six capsules wins. A capsule is convex, so containing
the vertices of a mesh it contains the mesh's convex hull and the mesh.

**Gap.** ``gap`` = max over the capsule's *surface* of the distance to the geometry's
triangles [m]. If capsules A and B are disjoint, their closest points lie on their surfaces,
so the true clearance between the two geometries is at least the capsule clearance
(containment) and at most the capsule clearance + gap_A + gap_B. :func:`capsule_gap`
returns a guaranteed upper bound: the maximum over surface samples whose geodesic covering
radius is ≤ ``spacing``, plus ``spacing`` (the distance is 1-Lipschitz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Capsule:
    """Capsule: axis segment p0–p1 [m] (a link's frame) and radius [m]."""

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float

    @property
    def length(self) -> float:
        """Length of the axis segment [m]."""
        return float(np.linalg.norm(np.subtract(self.p1, self.p0)))

    @property
    def volume(self) -> float:
        """πR²L + 4/3πR³ [m³]."""
        r = self.radius
        return math.pi * r * r * self.length + 4.0 / 3.0 * math.pi * r**3

    def transformed(self, transform: np.ndarray) -> Capsule:
        """The capsule moved by a rigid transform (4, 4) (or (3, 4))."""
        t = np.asarray(transform, dtype=np.float64)
        rot, off = t[:3, :3], t[:3, 3]
        return Capsule(
            tuple(rot @ np.asarray(self.p0) + off),  # type: ignore[arg-type]
            tuple(rot @ np.asarray(self.p1) + off),  # type: ignore[arg-type]
            self.radius,
        )


def _segment_for_radius(t, rho, r, big_r):
    """Shortest axial interval [a, b] for capsule radius big_r (arrays over R)."""
    h = np.sqrt(np.maximum((big_r[:, None] - r[None, :]) ** 2 - rho[None, :] ** 2, 0.0))
    b = np.max(t[None, :] - h, axis=1)
    a = np.min(t[None, :] + h, axis=1)
    return a, b


def _volume(a, b, big_r):
    return math.pi * big_r**2 * np.maximum(b - a, 0.0) + 4.0 / 3.0 * math.pi * big_r**3


def _fit_along(points, radii, centre, u):
    """Smallest capsule along the line centre + t·u containing every ball (points, radii)."""
    d = points - centre
    t = d @ u
    rho = np.linalg.norm(d - t[:, None] * u[None, :], axis=1)
    r_min = float(np.max(rho + radii))
    span = float(np.max(t + radii) - np.min(t - radii))
    grid = r_min + span * np.linspace(0.0, 1.0, 257) ** 2  # dense near r_min
    a, b = _segment_for_radius(t, rho, radii, grid)
    v = _volume(a, b, grid)
    k = int(np.argmin(v))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    for _ in range(60):  # golden section on [lo, hi]
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        ab = _segment_for_radius(t, rho, radii, np.array([x1, x2]))
        v12 = _volume(ab[0], ab[1], np.array([x1, x2]))
        if v12[0] <= v12[1]:
            hi = x2
        else:
            lo = x1
    cand = np.array([grid[k], hi])
    ab = _segment_for_radius(t, rho, radii, cand)
    v = _volume(ab[0], ab[1], cand)
    j = int(np.argmin(v))
    big_r, a_, b_ = float(cand[j]), float(ab[0][j]), float(ab[1][j])
    if a_ > b_:  # a sphere suffices: any centre in [b, a]
        a_ = b_ = 0.5 * (a_ + b_)
    return Capsule(tuple(centre + a_ * u), tuple(centre + b_ * u), big_r), float(v[j])  # type: ignore[arg-type]


def fit_capsule(points, radii=None) -> Capsule:
    """Smallest-volume capsule along one of the principal axes containing every ball.

    Args:
        points: (M, 3) [m], M ≥ 1.
        radii: (M,) [m] ≥ 0, or None for points.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0 or not np.isfinite(p).all():
        raise ValueError("fit_capsule: need at least one finite point")
    r = np.zeros(len(p)) if radii is None else np.asarray(radii, dtype=np.float64).reshape(-1)
    if r.shape != (len(p),) or (r < 0).any() or not np.isfinite(r).all():
        raise ValueError("fit_capsule: radii must be (M,) finite and >= 0")
    mean = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - mean, full_matrices=True)
    best: tuple[Capsule, float] | None = None
    for u in vt:
        u = u / np.linalg.norm(u)
        e = np.linalg.svd(u[None, :])[2][1:]  # two unit vectors across u
        cross = (p - mean) @ e.T
        mid = 0.5 * (cross.min(axis=0) + cross.max(axis=0))
        for centre in (mean, mean + mid @ e):
            cap = _fit_along(p, r, centre, u)
            if best is None or cap[1] < best[1]:
                best = cap
    assert best is not None
    return best[0]


def capsule_excess(capsule: Capsule, points, radii=None) -> float:
    """max_i (dist(v_i, axis segment) + r_i) - R [m]: ≤ 0 iff every ball is inside."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    r = np.zeros(len(p)) if radii is None else np.asarray(radii, dtype=np.float64).reshape(-1)
    a, b = np.asarray(capsule.p0), np.asarray(capsule.p1)
    d = b - a
    dd = float(d @ d)
    s = np.clip(((p - a) @ d) / dd, 0.0, 1.0) if dd > 0 else np.zeros(len(p))
    dist = np.linalg.norm(p - (a + s[:, None] * d), axis=1)
    return float(np.max(dist + r) - capsule.radius)


def capsule_surface_points(capsule: Capsule, spacing: float) -> np.ndarray:
    """Points (K, 3) on the capsule's surface, every surface point within geodesic distance
    ``spacing`` [m] of one of them (rings ≤ spacing apart, points on a ring ≤ spacing apart).
    """
    a, b = np.asarray(capsule.p0, dtype=np.float64), np.asarray(capsule.p1, dtype=np.float64)
    big_r = capsule.radius
    d = b - a
    length = float(np.linalg.norm(d))
    u = d / length if length > 0 else np.array([0.0, 0.0, 1.0])
    e1, e2 = np.linalg.svd(u[None, :])[2][1:]
    n_ring = max(3, math.ceil(2 * math.pi * big_r / spacing))
    phi = np.linspace(0.0, 2 * math.pi, n_ring, endpoint=False)
    circle = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # (n_ring, 3)
    out = []
    n_ax = max(1, math.ceil(length / spacing))
    for t in np.linspace(0.0, length, n_ax + 1):
        out.append(a + t * u + big_r * circle)
    n_lat = max(1, math.ceil(0.5 * math.pi * big_r / spacing))
    for end, sign in ((a, -1.0), (b, 1.0)):
        for th in np.linspace(0.0, 0.5 * math.pi, n_lat + 1)[1:]:  # polar angle from the rim
            ring_r = big_r * math.cos(th)
            m = max(1, math.ceil(2 * math.pi * ring_r / spacing))
            ph = np.linspace(0.0, 2 * math.pi, m, endpoint=False)
            ring = np.cos(ph)[:, None] * e1 + np.sin(ph)[:, None] * e2
            out.append(end + sign * big_r * math.sin(th) * u + ring_r * ring)
    return np.concatenate(out, axis=0)


@njit(cache=True, error_model="numpy", inline="always")
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@njit(cache=True, error_model="numpy", fastmath=False)
def point_triangle_sq(px, py, pz, tri):
    """Squared distance from p to triangle tri (3, 3) (Ericson, RTCD §5.1.5: Voronoi regions)."""
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    abx, aby, abz = tri[1, 0] - ax, tri[1, 1] - ay, tri[1, 2] - az
    acx, acy, acz = tri[2, 0] - ax, tri[2, 1] - ay, tri[2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    bpx, bpy, bpz = px - tri[1, 0], py - tri[1, 1], pz - tri[1, 2]
    d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
    d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
    cpx, cpy, cpz = px - tri[2, 0], py - tri[2, 1], pz - tri[2, 2]
    d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
    d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    if d1 <= 0.0 and d2 <= 0.0:  # vertex a
        v, w = 0.0, 0.0
    elif d3 >= 0.0 and d4 <= d3:  # vertex b
        v, w = 1.0, 0.0
    elif d6 >= 0.0 and d5 <= d6:  # vertex c
        v, w = 0.0, 1.0
    elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
        v, w = d1 / (d1 - d3), 0.0
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
        v, w = 0.0, d2 / (d2 - d6)
    elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:  # edge bc
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        v = 1.0 - w
    else:  # inside the face
        den = va + vb + vc
        v, w = vb / den, vc / den
    qx = ax + v * abx + w * acx - px
    qy = ay + v * aby + w * acy - py
    qz = az + v * abz + w * acz - pz
    return qx * qx + qy * qy + qz * qz


@njit(cache=True, error_model="numpy", parallel=True)
def _min_dist_kernel(points, tris, out):
    for i in prange(points.shape[0]):
        best = np.inf
        for k in range(tris.shape[0]):
            d = point_triangle_sq(points[i, 0], points[i, 1], points[i, 2], tris[k])
            best = min(best, d)
        out[i] = math.sqrt(best)


def distances_to_triangles(points, triangles) -> np.ndarray:
    """Distance (K,) [m] from each point (K, 3) to the nearest of the triangles (T, 3, 3)."""
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    t = np.ascontiguousarray(np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3))
    if t.shape[0] == 0:
        raise ValueError("distances_to_triangles: no triangles")
    if not (np.isfinite(p).all() and np.isfinite(t).all()):
        raise ValueError("distances_to_triangles: NaN or infinite coordinates")
    out = np.empty(p.shape[0])
    _min_dist_kernel(p, t, out)
    return out


@njit(cache=True, error_model="numpy", parallel=True)
def _max_min_kernel(points, tris, first, thr2, out):
    """out[i] = squared distance from point i to the triangles, or some value ≤ thr2 if it is
    ≤ thr2 (early exit: such points cannot raise a maximum that is ≥ thr2 anyway). The
    triangles listed in first[i] are tried first."""
    for i in prange(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        best = np.inf
        for j in range(first.shape[1]):
            best = min(best, point_triangle_sq(px, py, pz, tris[first[i, j]]))
        if best > thr2:
            for k in range(tris.shape[0]):
                best = min(best, point_triangle_sq(px, py, pz, tris[k]))
                if best <= thr2:
                    break
        out[i] = best


def max_distance_to_triangles(points, triangles) -> float:
    """max over the points (K, 3) of the distance to the nearest triangle (T, 3, 3) [m].

    Same value as ``distances_to_triangles(points, triangles).max()``, found faster: the
    maximum over every 64th point is a threshold; a point whose distance to one of its 8
    triangles of nearest centroid is already below it is settled.
    """
    from scipy.spatial import cKDTree

    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    t = np.ascontiguousarray(np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3))
    thr = float(distances_to_triangles(p[::64], t).max())
    k = min(8, t.shape[0])
    _, first = cKDTree(t.mean(axis=1)).query(p, k=k)
    first = np.ascontiguousarray(np.asarray(first, dtype=np.int64).reshape(len(p), k))
    out = np.empty(len(p))
    _max_min_kernel(p, t, first, thr * thr, out)
    return max(thr, math.sqrt(float(out.max())))


def capsule_gap(capsule: Capsule, triangles, spacing: float = 1e-3) -> float:
    """Upper bound [m] of the max over the capsule's surface of the distance to the
    triangles (T, 3, 3): sampled maximum + ``spacing`` (see the module docstring)."""
    pts = capsule_surface_points(capsule, spacing)
    return max_distance_to_triangles(pts, triangles) + spacing
