"""The serial arm's workspace and technological area in its plane (paper Section 7).

The admissible set (eq. 53) is the joint box θ_i ∈ [θ_i_min, θ_i_max] (link lengths fixed);
the workspace is its image under F = (f1, f2) of eqs (54)-(55). Covered on a lattice of
the joint box whose steps keep the tip within δ/oversample between neighbouring nodes
(|∂G/∂θ1| ≤ s1+s2+s3, |∂G/∂θ2| ≤ s2+s3, |∂G/∂θ3| ≤ s3):

* **inner** pixels hold F(node) — a reachable tip position;
* **possible** pixels meet the interval enclosure of F over a lattice cell — a guaranteed
  outer approximation of the workspace; boundary = possible − inner.

The technological area samples every link axis at spacing ≤ δ/2 for every node (inner)
and joins it with the interval enclosures of the link points over the cells (possible).
Voxel sets live in the arm's plane frame (``frame = "serial"``: x along the arm's
horizontal direction u, z up, origin at A', y = 0); areas are count·δ² [m²].
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from kinematics.params import Scene
from kinematics.serial import planar_points

from .interval import Interval, lower, upper
from .voxels import VoxelSet
from .workspace import AREA_SLACK, Grid


def serial_steps(scene: Scene, oversample: float = 1.0) -> np.ndarray:
    """Joint lattice steps [rad] keeping the tip within δ/oversample between nodes."""
    s1, s2, s3 = scene.serial.link_lengths
    d = scene.covering.delta / oversample
    return np.array([d / (s1 + s2 + s3), d / (s2 + s3), d / s3])


@njit(cache=True, inline="always")
def _mark2(mask, org, inv_d, x, z):
    i = np.int64(math.floor(x * inv_d + 0.5)) - org[0]
    k = np.int64(math.floor(z * inv_d + 0.5)) - org[2]
    if 0 <= i < mask.shape[0] and 0 <= k < mask.shape[2]:
        mask[i, 0, k] = 1


@njit(cache=True, inline="always")
def _mark2_seg(mask, org, inv_d, p, q, spacing):
    n = max(1, np.int64(math.ceil(math.sqrt((q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2) / spacing)))
    for s in range(n + 1):
        t = s / n
        _mark2(mask, org, inv_d, p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))


@njit(cache=True, inline="always")
def _mark2_box(mask, org, delta, x, z):
    """Every pixel meeting the Interval box (x, z) (bounds moved out by AREA_SLACK, which
    also covers the rounding of the last lattice node to the joint limit)."""
    i0 = np.int64(math.floor((lower(x) - AREA_SLACK) / delta + 0.5)) - org[0]
    i1 = np.int64(math.floor((upper(x) + AREA_SLACK) / delta + 0.5)) - org[0]
    k0 = np.int64(math.floor((lower(z) - AREA_SLACK) / delta + 0.5)) - org[2]
    k1 = np.int64(math.floor((upper(z) + AREA_SLACK) / delta + 0.5)) - org[2]
    for i in range(max(i0, 0), min(i1, mask.shape[0] - 1) + 1):
        for k in range(max(k0, 0), min(k1, mask.shape[2] - 1) + 1):
            mask[i, 0, k] = 1


@njit(cache=True)
def _shifted(f, ox, oz):
    """The four planar points f minus (ox, oz) (floats or Intervals, outward rounded)."""
    return ((f[0][0] - ox, f[0][1] - oz), (f[1][0] - ox, f[1][1] - oz),
            (f[2][0] - ox, f[2][1] - oz), (f[3][0] - ox, f[3][1] - oz))  # fmt: skip


@njit(cache=True, parallel=True)
def _serial_kernel(lo, n, step, s, spacing, delta, ws_in, ws_poss, ar_in, ar_poss, org, ox, oz):
    """Nodes lo + i·step (i < n per axis) and the cells between them (parallel over θ1);
    (ox, oz) [m]: a shifted lattice (pixel centres at offset + index·δ)."""
    inv_d = 1.0 / delta
    for a in prange(n[0]):
        t1 = lo[0] + a * step[0]
        i1 = Interval(t1, lo[0] + min(a + 1, n[0] - 1) * step[0])
        for b in range(n[1]):
            t2 = lo[1] + b * step[1]
            i2 = Interval(t2, lo[1] + min(b + 1, n[1] - 1) * step[1])
            for c in range(n[2]):
                t3 = lo[2] + c * step[2]
                f = planar_points(t1, t2, t3, s[0], s[1], s[2])
                if ox != 0.0 or oz != 0.0:
                    f = _shifted(f, ox, oz)
                _mark2(ws_in, org, inv_d, f[3][0], f[3][1])
                if b == 0 and c == 0:
                    _mark2_seg(ar_in, org, inv_d, f[0], f[1], spacing)
                if c == 0:
                    _mark2_seg(ar_in, org, inv_d, f[1], f[2], spacing)
                _mark2_seg(ar_in, org, inv_d, f[2], f[3], spacing)
                # enclosures over the cell [node, next node]
                i3 = Interval(t3, lo[2] + min(c + 1, n[2] - 1) * step[2])
                g = planar_points(i1, i2, i3, s[0], s[1], s[2])
                if ox != 0.0 or oz != 0.0:
                    g = _shifted(g, ox, oz)
                _mark2_box(ws_poss, org, delta, g[3][0], g[3][1])
                # a link's points over the cell lie in the convex hull of its two end
                # enclosures (each point is a convex combination of the ends)
                if b == 0 and c == 0:
                    _mark2_box_hull(ar_poss, org, delta, g[0], g[1])
                if c == 0:
                    _mark2_box_hull(ar_poss, org, delta, g[1], g[2])
                _mark2_box_hull(ar_poss, org, delta, g[2], g[3])


@njit(cache=True, inline="always")
def _mark2_box_hull(mask, org, delta, p, q):
    """Pixels meeting the convex hull of boxes p and q (Interval pairs), covered by
    sweeping the box p→q in steps of ≤ δ/2 and marking each swept box."""
    px = 0.5 * (lower(p[0]) + upper(p[0]))
    pz = 0.5 * (lower(p[1]) + upper(p[1]))
    qx = 0.5 * (lower(q[0]) + upper(q[0]))
    qz = 0.5 * (lower(q[1]) + upper(q[1]))
    hx = 0.5 * max(upper(p[0]) - lower(p[0]), upper(q[0]) - lower(q[0]))
    hz = 0.5 * max(upper(p[1]) - lower(p[1]), upper(q[1]) - lower(q[1]))
    n = max(1, np.int64(math.ceil(math.sqrt((qx - px) ** 2 + (qz - pz) ** 2) / (0.5 * delta))))
    ex = 0.5 * math.sqrt((qx - px) ** 2 + (qz - pz) ** 2) / n  # half step along the segment
    for s in range(n + 1):
        t = s / n
        cx = px + t * (qx - px)
        cz = pz + t * (qz - pz)
        _mark2_box(mask, org, delta, Interval(cx - hx - ex, cx + hx + ex),
                   Interval(cz - hz - ex, cz + hz + ex))  # fmt: skip


@dataclass(frozen=True)
class SerialWorkspace:
    """Workspace and technological area of the serial arm in its plane (frame "serial")."""

    inner: VoxelSet
    boundary: VoxelSet
    area_inner: VoxelSet
    area_boundary: VoxelSet
    stats: dict = field(default_factory=dict)

    def figures(self) -> dict[str, float]:
        d2 = self.inner.delta**2
        return {
            "workspace_certain_m2": self.inner.count * d2,
            "workspace_possible_m2": (self.inner.count + self.boundary.count) * d2,
            "area_certain_m2": self.area_inner.count * d2,
            "area_possible_m2": (self.area_inner.count + self.area_boundary.count) * d2,
            **{k: v for k, v in self.stats.items() if isinstance(v, int | float)},
        }


def serial_workspace(scene: Scene, *, oversample: float = 1.0,
                     offset: tuple[float, float] = (0.0, 0.0)) -> SerialWorkspace:  # fmt: skip
    """Workspace and technological area of the scene's serial arm (planar, SI); ``offset``
    (x, z) [m]: a shifted lattice (pixel centres at offset + index·δ, the sets' indices are
    on it)."""
    t0 = time.perf_counter()
    ss = scene.serial
    delta = scene.covering.delta
    lo = np.array(ss.joint_min, dtype=np.float64)
    hi = np.array(ss.joint_max, dtype=np.float64)
    step0 = serial_steps(scene, oversample)
    n = np.maximum(2, np.ceil((hi - lo) / step0).astype(np.int64) + 1)
    step = (hi - lo) / (n - 1)
    reach = float(sum(ss.link_lengths)) + 2 * delta
    g_lo = np.array([-reach, 0.0, -reach])
    g_hi = np.array([reach, 0.0, reach])
    grids = [Grid.around(g_lo, g_hi, delta) for _ in range(4)]
    for g in grids:  # planar: a single y layer (index 0)
        g.origin[1] = 0
        g.mask = np.ascontiguousarray(g.mask[:, :1, :])
    s = np.array(ss.link_lengths, dtype=np.float64)
    _serial_kernel(
        lo, n, step, s, delta / 2, delta, grids[0].mask, grids[1].mask, grids[2].mask,
        grids[3].mask, grids[0].origin, float(offset[0]), float(offset[1]),
    )  # fmt: skip
    ws_in, ws_poss, ar_in, ar_poss = (g.voxels(frame="serial") for g in grids)
    ws_poss = ws_poss | ws_in
    ar_poss = ar_poss | ar_in
    stats = {"nodes": int(np.prod(n)), "seconds": time.perf_counter() - t0}
    return SerialWorkspace(ws_in, ws_poss - ws_in, ar_in, ar_poss - ar_in, stats)
