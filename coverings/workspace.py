"""The tripod's workspace (end effector O', eqs 7, 19) and technological area (every point of
every link axis), from a covering of (z, ψ, θ) (paper Sections 5, 6).

From the covering (:mod:`coverings.paving` with :mod:`coverings.tripod_constraints`):

* **nodes**: the points of a regular lattice in (z, ψ, θ) — steps chosen from a bound on
  how fast O' and the link points move (:func:`node_steps`), so that neighbouring nodes
  map at most δ/oversample apart — that fall in inner or boundary boxes (each lattice node
  belongs to exactly one box: boxes tile space and are taken half-open).
* **link intersections** are checked at the nodes (tripod-internal pairs, the batched
  kernel of :mod:`kinematics.interference`), as the paper does — not proven on boxes. Nodes
  of inner boxes whose links intersect are kept apart (``collisions``).
* **workspace, inner** voxels: O'(node) for intersection-free nodes proven feasible — nodes
  of inner boxes, and nodes of boundary boxes that pass the float point test with margins
  far above rounding error (:func:`coverings.tripod_constraints.point_feasible`). Each such
  voxel holds a point proven reachable (the points are kept: ``inner_points``).
* **workspace, possible** voxels: every voxel meeting the interval enclosure of O' over a
  lattice cell of an inner or boundary box — a guaranteed outer approximation of the
  reachable set (modulo link intersections); *boundary* = possible − inner.
* **technological area** (sampled, like the paper): the points of the legs, platform edges,
  base edges and the tool axis OO' at spacing ≤ δ/2 along each link, for every
  intersection-free node; inner = the voxels of such points of proven nodes (kept,
  one per sub-cell, as ``area_points``: each inner voxel holds a point of a link of a
  feasible configuration), boundary = the voxels of the other nodes' points. The
  turntable is a box, not a link axis: it is not part of the area (the interference check
  handles it). Legs are rasterised through their own plane: each leg stays in the vertical
  plane through D_i, so the set of its E_i positions is 2-D; it is deduplicated on a fine
  grid (δ/4) and each cell is joined to D_i (for the inner set: the first true E_i of the
  cell, never the cell centre).

The points behind the certain sets (``inner_points``, ``area_points``) are what the φ sweep
moves (:mod:`coverings.layers`): a moved cell centre need not be reachable.

All voxel sets are in frame 1 (the tripod base frame, which tilts with φ).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import njit, prange

from kinematics.interference import check_batch
from kinematics.model import CellModel
from kinematics.params import Scene
from kinematics.tripod import (
    LEG_DIRS,
    leg_plane,
    platform_centre,
    platform_joint,
    platform_rotation,
    point_speed_bounds,
    tool_point,
    tool_point_closed,
)

from .interval import Interval, lower, upper
from .paving import Paving, pave
from .tripod_constraints import CONSTRAINT_NAMES, TripodConstraints, point_feasible
from .voxels import VoxelSet

log = logging.getLogger(__name__)

_NODE_BATCH = 1_000_000  # nodes per link-check batch (memory: 80 B per node)


def node_steps(scene: Scene, oversample: float = 1.0) -> np.ndarray:
    """Lattice steps (Δz [m], Δψ, Δθ [rad]) such that every point of every tripod link moves
    at most δ/oversample along each axis step (bounds of
    :func:`kinematics.tripod.point_speed_bounds`)."""
    d = scene.covering.delta / oversample
    return d / point_speed_bounds(scene.tripod)


def covering_box(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo, hi, scale) of the initial box in (z, ψ, θ) from the scene's ranges."""
    t = scene.tripod
    lo = np.array([t.z_range[0], t.psi_range[0], t.theta_range[0]])
    hi = np.array([t.z_range[1], t.psi_range[1], t.theta_range[1]])
    a = scene.covering.angle_scale
    return lo, hi, np.array([1.0, a, a])


def cover_tripod(scene: Scene, constraints: TripodConstraints | None = None,
                 progress=None) -> Paving:  # fmt: skip
    """Covering of the scene's (z, ψ, θ) box at δ = scene.covering.delta."""
    constraints = constraints or TripodConstraints(scene.tripod, det_sign=scene.tripod.det_sign)
    if constraints.centred_width is None:  # centred forms on the final (δ-sized) boxes
        cw = 1.25 * scene.covering.delta / scene.covering.angle_scale
        constraints = dataclasses.replace(constraints, centred_width=cw)
    lo, hi, scale = covering_box(scene)
    return pave(
        constraints.classifier(), lo, hi, scale=scale, delta=scene.covering.delta,
        names=("z", "psi", "theta"), initial_splits=(4, 4, 4), progress=progress,
    )  # fmt: skip


# ------------------------------------------------------------------------ lattice nodes


@njit(cache=True)
def _axis_range(lo, hi, org, step, top):
    """Lattice indices i with lo <= org + i·step < hi (and = hi if hi is the top)."""
    i0 = math.ceil((lo - org) / step - 1e-9)
    if hi >= top:
        i1 = math.floor((hi - org) / step + 1e-9)
    else:
        i1 = math.ceil((hi - org) / step - 1e-9) - 1
    return i0, max(i1, i0 - 1)


@njit(cache=True, parallel=True)
def _count_nodes(lo, hi, org, step, top, counts):
    for b in prange(lo.shape[0]):
        n = 1
        for k in range(3):
            i0, i1 = _axis_range(lo[b, k], hi[b, k], org[k], step[k], top[k])
            n *= i1 - i0 + 1
        counts[b] = n


@njit(cache=True, parallel=True)
def _fill_nodes(lo, hi, org, step, top, offsets, nodes, box_of):
    for b in prange(lo.shape[0]):
        a0, a1 = _axis_range(lo[b, 0], hi[b, 0], org[0], step[0], top[0])
        b0, b1 = _axis_range(lo[b, 1], hi[b, 1], org[1], step[1], top[1])
        c0, c1 = _axis_range(lo[b, 2], hi[b, 2], org[2], step[2], top[2])
        w = offsets[b]
        for i in range(a0, a1 + 1):
            for j in range(b0, b1 + 1):
                for k in range(c0, c1 + 1):
                    nodes[w, 0] = min(org[0] + i * step[0], top[0])
                    nodes[w, 1] = min(org[1] + j * step[1], top[1])
                    nodes[w, 2] = min(org[2] + k * step[2], top[2])
                    box_of[w] = b
                    w += 1


def lattice_nodes(lo, hi, org, step, top) -> tuple[np.ndarray, np.ndarray]:
    """Lattice nodes inside boxes [lo, hi] (n, 3): (nodes (m, 3), box index (m,))."""
    counts = np.empty(lo.shape[0], dtype=np.int64)
    _count_nodes(lo, hi, org, step, top, counts)
    offsets = np.zeros(lo.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    nodes = np.empty((offsets[-1], 3))
    box_of = np.empty(offsets[-1], dtype=np.int64)
    _fill_nodes(lo, hi, org, step, top, offsets, nodes, box_of)
    return nodes, box_of


# ------------------------------------------------------------------------ dense grids


@dataclass
class Grid:
    """A dense boolean grid of voxels: index (i, j, k) of the set = origin + array index."""

    origin: np.ndarray  # (3,) int64
    mask: np.ndarray  # (nx, ny, nz) uint8
    delta: float

    @classmethod
    def around(cls, lo_m, hi_m, delta: float) -> Grid:
        o = np.floor(np.asarray(lo_m) / delta + 0.5).astype(np.int64) - 1
        e = np.floor(np.asarray(hi_m) / delta + 0.5).astype(np.int64) + 1
        return cls(o, np.zeros(tuple(e - o + 1), dtype=np.uint8), delta)

    def voxels(self, frame: str = "frame1") -> VoxelSet:
        return VoxelSet.from_dense(self.mask.astype(bool), self.origin, self.delta, frame=frame)


@njit(cache=True, inline="always")
def _mark(mask, org, inv_d, x, y, z):
    i = np.int64(math.floor(x * inv_d + 0.5)) - org[0]
    j = np.int64(math.floor(y * inv_d + 0.5)) - org[1]
    k = np.int64(math.floor(z * inv_d + 0.5)) - org[2]
    if 0 <= i < mask.shape[0] and 0 <= j < mask.shape[1] and 0 <= k < mask.shape[2]:
        mask[i, j, k] = 1
        return True
    return False


@njit(cache=True, parallel=True)
def _mark_tool(nodes, use, r, h, mask, org, inv_d):
    """O'(node) into mask for nodes with use[n]; returns the number that fell outside."""
    lost = 0
    for n in prange(nodes.shape[0]):
        if not use[n]:
            continue
        psi = nodes[n, 1]
        theta = nodes[n, 2]
        p = tool_point_closed(
            nodes[n, 0], math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta), r, h
        )
        if not _mark(mask, org, inv_d, p[0], p[1], p[2]):
            lost += 1
    return lost


@njit(cache=True, parallel=True)
def _tool_points(nodes, r, h):
    """O'(node) (n, 3) for nodes (n, 3), by the closed form (as :func:`_mark_tool`)."""
    out = np.empty((nodes.shape[0], 3))
    for n in prange(nodes.shape[0]):
        psi = nodes[n, 1]
        theta = nodes[n, 2]
        p = tool_point_closed(
            nodes[n, 0], math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta), r, h
        )
        out[n, 0] = p[0]
        out[n, 1] = p[1]
        out[n, 2] = p[2]
    return out


@njit(cache=True, parallel=True)
def _mark_tool_enclosures(lo, hi, step, r, h, mask, org, delta):
    """Mark every voxel meeting the interval enclosure of O' over each lattice cell of the
    boxes (cells: the box split into ceil(width/step) parts per axis)."""
    for b in prange(lo.shape[0]):
        nz = max(1, math.ceil((hi[b, 0] - lo[b, 0]) / step[0] - 1e-9))
        npsi = max(1, math.ceil((hi[b, 1] - lo[b, 1]) / step[1] - 1e-9))
        nth = max(1, math.ceil((hi[b, 2] - lo[b, 2]) / step[2] - 1e-9))
        wz = (hi[b, 0] - lo[b, 0]) / nz
        wp = (hi[b, 1] - lo[b, 1]) / npsi
        wt = (hi[b, 2] - lo[b, 2]) / nth
        for a in range(npsi):
            p0 = lo[b, 1] + a * wp
            psi = Interval(p0, hi[b, 1] if a == npsi - 1 else lo[b, 1] + (a + 1) * wp)
            sp = math.sin(psi)
            cp = math.cos(psi)
            for c in range(nth):
                t0 = lo[b, 2] + c * wt
                theta = Interval(t0, hi[b, 2] if c == nth - 1 else lo[b, 2] + (c + 1) * wt)
                st = math.sin(theta)
                ct = math.cos(theta)
                for e in range(nz):
                    z0 = lo[b, 0] + e * wz
                    z = Interval(z0, hi[b, 0] if e == nz - 1 else lo[b, 0] + (e + 1) * wz)
                    p = tool_point_closed(z, sp, cp, st, ct, r, h)
                    i0 = np.int64(math.floor(lower(p[0]) / delta + 0.5)) - org[0]
                    i1 = np.int64(math.floor(upper(p[0]) / delta + 0.5)) - org[0]
                    j0 = np.int64(math.floor(lower(p[1]) / delta + 0.5)) - org[1]
                    j1 = np.int64(math.floor(upper(p[1]) / delta + 0.5)) - org[1]
                    k0 = np.int64(math.floor(lower(p[2]) / delta + 0.5)) - org[2]
                    k1 = np.int64(math.floor(upper(p[2]) / delta + 0.5)) - org[2]
                    for i in range(max(i0, 0), min(i1, mask.shape[0] - 1) + 1):
                        for j in range(max(j0, 0), min(j1, mask.shape[1] - 1) + 1):
                            for k in range(max(k0, 0), min(k1, mask.shape[2] - 1) + 1):
                                mask[i, j, k] = 1


@njit(cache=True, inline="always")
def _mark_segment(mask, org, inv_d, p, q, spacing):
    n = max(1, np.int64(math.ceil(math.sqrt((q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2
                                             + (q[2] - p[2]) ** 2) / spacing)))  # fmt: skip
    for s in range(n + 1):
        t = s / n
        _mark(mask, org, inv_d, p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]),
              p[2] + t * (q[2] - p[2]))  # fmt: skip


@njit(cache=True, inline="always")
def _node_points(node, r, h):
    """(E1, E2, E3, O, O') of a lattice node (z, ψ, θ) in frame 1."""
    m = platform_rotation(node[1], node[2])
    o = platform_centre(m, node[0], r)
    return (platform_joint(m, o, r, 0), platform_joint(m, o, r, 1), platform_joint(m, o, r, 2),
            o, tool_point(m, o, h))  # fmt: skip


@njit(cache=True, parallel=True)
def _mark_area_nodes(nodes, use, r, h, spacing, mask, org, inv_d, emask, e_org, inv_de):
    """Platform edges and tool axis of every used node into mask; E_i in-plane positions
    (ρ, z) into emask[i] (leg i's plane, fine grid)."""
    for n in prange(nodes.shape[0]):
        if not use[n]:
            continue
        e0, e1, e2, o, op = _node_points(nodes[n], r, h)
        _mark_segment(mask, org, inv_d, e0, e1, spacing)
        _mark_segment(mask, org, inv_d, e1, e2, spacing)
        _mark_segment(mask, org, inv_d, e2, e0, spacing)
        _mark_segment(mask, org, inv_d, o, op, spacing)
        for i in range(3):
            e = e0 if i == 0 else (e1 if i == 1 else e2)
            rho = e[0] * LEG_DIRS[i][0] + e[1] * LEG_DIRS[i][1]
            a = np.int64(math.floor(rho * inv_de + 0.5)) - e_org[0]
            c = np.int64(math.floor(e[2] * inv_de + 0.5)) - e_org[1]
            if 0 <= a < emask.shape[1] and 0 <= c < emask.shape[2]:
                emask[i, a, c] = 1


@njit(cache=True, parallel=True)
def _mark_legs(emask, e_org, de, R, spacing, mask, org, inv_d):
    """Join D_i to every marked in-plane E cell of leg i (cell centre)."""
    for a in prange(emask.shape[1]):
        for i in range(3):
            ux = LEG_DIRS[i][0]
            uy = LEG_DIRS[i][1]
            d = (R * ux, R * uy, 0.0)
            for c in range(emask.shape[2]):
                if emask[i, a, c]:
                    rho = (a + e_org[0]) * de
                    zz = (c + e_org[1]) * de
                    _mark_segment(mask, org, inv_d, d, (rho * ux, rho * uy, zz), spacing)


# ------------------------------------------------------------------------ certified area
#
# The possible technological area is an outer enclosure: for each lattice cell of every
# inner and boundary box, interval enclosures of the link end points (E_i from the legs'
# plane closed form, O as their centroid, O' closed form) and, for each link, every voxel
# meeting the convex hull of its two end boxes (a link point (1-t)p + tq, p, q in the end
# boxes, lies in that hull). The hull is covered by t-slabs: over t ∈ [t0, t1] each
# coordinate is linear in t, so the box spanned by the end boxes' blends at t0 and t1
# holds the slab exactly. Every bound is moved outward by AREA_SLACK before it is turned
# into a voxel index (far above the rounding of the blends, ~1e-16 m).

AREA_SLACK = 1e-12  # [m] outward slack on every enclosure bound
#: Lattice steps per enclosure cell along each axis (2: 8x fewer cells than nodes, 3 %
#: more voxels than 1 at δ = 5 mm, 5x faster)
AREA_CELL_STEPS = 2.0
_HULL_STEP = 0.5  # slab length along a link, in voxels


@njit(cache=True, inline="always")
def _mark_box(mask, org, lat, lo0, lo1, lo2, hi0, hi1, hi2):
    """Mark every voxel meeting the box [lo, hi] (bounds moved out by AREA_SLACK) on the
    lattice lat = (δ, offset x, y, z) [m] (voxel centres at offset + index·δ); returns the
    number of voxels that fell off the grid."""
    i0 = np.int64(math.floor((lo0 - lat[1] - AREA_SLACK) / lat[0] + 0.5)) - org[0]
    i1 = np.int64(math.floor((hi0 - lat[1] + AREA_SLACK) / lat[0] + 0.5)) - org[0]
    j0 = np.int64(math.floor((lo1 - lat[2] - AREA_SLACK) / lat[0] + 0.5)) - org[1]
    j1 = np.int64(math.floor((hi1 - lat[2] + AREA_SLACK) / lat[0] + 0.5)) - org[1]
    k0 = np.int64(math.floor((lo2 - lat[3] - AREA_SLACK) / lat[0] + 0.5)) - org[2]
    k1 = np.int64(math.floor((hi2 - lat[3] + AREA_SLACK) / lat[0] + 0.5)) - org[2]
    lost = 0
    if i0 < 0 or j0 < 0 or k0 < 0:
        lost += 1
    if i1 >= mask.shape[0] or j1 >= mask.shape[1] or k1 >= mask.shape[2]:
        lost += 1
    for i in range(max(i0, 0), min(i1, mask.shape[0] - 1) + 1):
        for j in range(max(j0, 0), min(j1, mask.shape[1] - 1) + 1):
            for k in range(max(k0, 0), min(k1, mask.shape[2] - 1) + 1):
                mask[i, j, k] = 1
    return lost


@njit(cache=True, inline="always")
def _mark_hull(mask, org, lat, plo, phi, qlo, qhi):
    """Mark every voxel meeting the convex hull of the boxes [plo, phi] and [qlo, qhi]
    (3-tuples [m]) by t-slabs of ≤ _HULL_STEP·δ; returns the voxels that fell off the grid."""
    d = 0.0
    for k in range(3):
        d = max(d, abs(qlo[k] - plo[k]), abs(qhi[k] - phi[k]))
    n = max(1, np.int64(math.ceil(d / (_HULL_STEP * lat[0]))))
    lost = 0
    for s in range(n):
        t0 = s / n
        t1 = (s + 1) / n
        a0 = (1.0 - t0) * plo[0] + t0 * qlo[0]
        a1 = (1.0 - t1) * plo[0] + t1 * qlo[0]
        b0 = (1.0 - t0) * plo[1] + t0 * qlo[1]
        b1 = (1.0 - t1) * plo[1] + t1 * qlo[1]
        c0 = (1.0 - t0) * plo[2] + t0 * qlo[2]
        c1 = (1.0 - t1) * plo[2] + t1 * qlo[2]
        u0 = (1.0 - t0) * phi[0] + t0 * qhi[0]
        u1 = (1.0 - t1) * phi[0] + t1 * qhi[0]
        v0 = (1.0 - t0) * phi[1] + t0 * qhi[1]
        v1 = (1.0 - t1) * phi[1] + t1 * qhi[1]
        w0 = (1.0 - t0) * phi[2] + t0 * qhi[2]
        w1 = (1.0 - t1) * phi[2] + t1 * qhi[2]
        lost += _mark_box(mask, org, lat, min(a0, a1), min(b0, b1), min(c0, c1),
                          max(u0, u1), max(v0, v1), max(w0, w1))  # fmt: skip
    return lost


@njit(cache=True, inline="always")
def _ibox(p):
    """(lo, hi) 3-tuples of an Interval 3-tuple."""
    return (lower(p[0]), lower(p[1]), lower(p[2])), (upper(p[0]), upper(p[1]), upper(p[2]))


@njit(cache=True, inline="always")
def _touches_turntable(e, tt):
    """Is the joint E_i (Interval 3-tuple) within the link radius of the turntable box for
    every point of its enclosure? tt = (x_lo, y_lo, z_lo, x_hi, y_hi, z_hi, radius) [m], a
    negative radius: never. Then its platform edges' capsules touch the turntable (a link
    intersection: the configurations are not feasible)."""
    rad = tt[6]
    if rad < 0.0:
        return False
    m = 1e-9  # [m] margin, far above rounding
    return (lower(e[0]) >= tt[0] + m and upper(e[0]) <= tt[3] - m
            and lower(e[1]) >= tt[1] + m and upper(e[1]) <= tt[4] - m
            and lower(e[2]) >= tt[2] - rad + m and upper(e[2]) <= tt[5] + rad - m)  # fmt: skip


@njit(cache=True)
def _mark_cell(z, sp, cp, st, ct, r, h, lat, mask, org, emask, e_org, de, tt):
    """One lattice cell of :func:`_mark_area_enclosures` (Interval z and sines / cosines);
    nothing is marked when the cell is proven to collide with the turntable (``tt``)."""
    q0 = leg_plane(z, sp, cp, st, ct, r, 0)
    q1 = leg_plane(z, sp, cp, st, ct, r, 1)
    q2 = leg_plane(z, sp, cp, st, ct, r, 2)
    e0 = (q0[0] * LEG_DIRS[0][0], q0[0] * LEG_DIRS[0][1], q0[1])
    e1 = (q1[0] * LEG_DIRS[1][0], q1[0] * LEG_DIRS[1][1], q1[1])
    e2 = (q2[0] * LEG_DIRS[2][0], q2[0] * LEG_DIRS[2][1], q2[1])
    if _touches_turntable(e0, tt) or _touches_turntable(e1, tt) or _touches_turntable(e2, tt):
        return 0
    # O is the centroid of the E_i (the E_i^(2) sum to zero)
    o = ((e0[0] + e1[0] + e2[0]) / 3.0, (e0[1] + e1[1] + e2[1]) / 3.0,
         (e0[2] + e1[2] + e2[2]) / 3.0)  # fmt: skip
    op = tool_point_closed(z, sp, cp, st, ct, r, h)
    l0, h0 = _ibox(e0)
    l1, h1 = _ibox(e1)
    l2, h2 = _ibox(e2)
    lo_, ho_ = _ibox(o)
    lt, ht = _ibox(op)
    n_lost = _mark_hull(mask, org, lat, l0, h0, l1, h1)
    n_lost += _mark_hull(mask, org, lat, l1, h1, l2, h2)
    n_lost += _mark_hull(mask, org, lat, l2, h2, l0, h0)
    n_lost += _mark_hull(mask, org, lat, lo_, ho_, lt, ht)
    for i in range(3):
        q = q0 if i == 0 else (q1 if i == 1 else q2)
        a0 = np.int64(math.floor((lower(q[0]) - AREA_SLACK) / de + 0.5))
        a1 = np.int64(math.floor((upper(q[0]) + AREA_SLACK) / de + 0.5))
        c0 = np.int64(math.floor((lower(q[1]) - AREA_SLACK) / de + 0.5))
        c1 = np.int64(math.floor((upper(q[1]) + AREA_SLACK) / de + 0.5))
        a0 -= e_org[0]
        a1 -= e_org[0]
        c0 -= e_org[1]
        c1 -= e_org[1]
        if a0 < 0 or c0 < 0 or a1 >= emask.shape[1] or c1 >= emask.shape[2]:
            n_lost += 1
        for aa in range(max(a0, 0), min(a1, emask.shape[1] - 1) + 1):
            for cc in range(max(c0, 0), min(c1, emask.shape[2] - 1) + 1):
                emask[i, aa, cc] = 1
    return n_lost


@njit(cache=True, parallel=True)
def _mark_area_enclosures(lo, hi, step, r, h, lat, mask, org, emask, e_org, de, tt):
    """For every lattice cell of the boxes: the hulls of the platform edges and the tool
    axis into mask, the in-plane enclosure (ρ_i, z_Ei) of each E_i into emask[i] (cells of
    side de); returns the voxels and in-plane cells that fell off their grids."""
    lost = np.zeros(lo.shape[0], np.int64)
    for b in prange(lo.shape[0]):
        nz = max(1, math.ceil((hi[b, 0] - lo[b, 0]) / step[0] - 1e-9))
        npsi = max(1, math.ceil((hi[b, 1] - lo[b, 1]) / step[1] - 1e-9))
        nth = max(1, math.ceil((hi[b, 2] - lo[b, 2]) / step[2] - 1e-9))
        wz = (hi[b, 0] - lo[b, 0]) / nz
        wp = (hi[b, 1] - lo[b, 1]) / npsi
        wt = (hi[b, 2] - lo[b, 2]) / nth
        for a in range(npsi):
            p0 = lo[b, 1] + a * wp
            psi = Interval(p0, hi[b, 1] if a == npsi - 1 else lo[b, 1] + (a + 1) * wp)
            sp = math.sin(psi)
            cp = math.cos(psi)
            for c in range(nth):
                t0 = lo[b, 2] + c * wt
                theta = Interval(t0, hi[b, 2] if c == nth - 1 else lo[b, 2] + (c + 1) * wt)
                st = math.sin(theta)
                ct = math.cos(theta)
                for e in range(nz):
                    z0 = lo[b, 0] + e * wz
                    z = Interval(z0, hi[b, 0] if e == nz - 1 else lo[b, 0] + (e + 1) * wz)
                    lost[b] += _mark_cell(
                        z, sp, cp, st, ct, r, h, lat, mask, org, emask, e_org, de, tt
                    )
    return lost.sum()


@njit(cache=True, parallel=True)
def _mark_leg_hulls(emask, e_org, de, R, lat, mask, org):
    """Every voxel meeting the hull of D_i and an in-plane cell of emask[i] (the closed cell
    [ρ ± de/2] × [z ± de/2] of leg i's plane); returns the voxels that fell off the grid."""
    lost = np.zeros(emask.shape[1], np.int64)
    for a in prange(emask.shape[1]):
        for i in range(3):
            ux = LEG_DIRS[i][0]
            uy = LEG_DIRS[i][1]
            d = (R * ux, R * uy, 0.0)
            r0 = (a + e_org[0] - 0.5) * de
            r1 = (a + e_org[0] + 0.5) * de
            x0 = min(r0 * ux, r1 * ux)
            x1 = max(r0 * ux, r1 * ux)
            y0 = min(r0 * uy, r1 * uy)
            y1 = max(r0 * uy, r1 * uy)
            for c in range(emask.shape[2]):
                if emask[i, a, c]:
                    z0 = (c + e_org[1] - 0.5) * de
                    z1 = (c + e_org[1] + 0.5) * de
                    lost[a] += _mark_hull(mask, org, lat, d, d, (x0, y0, z0), (x1, y1, z1))
    return lost.sum()


def certified_area(lo: np.ndarray, hi: np.ndarray, step: np.ndarray, r: float, R: float,
                   h: float, delta: float, g_lo: np.ndarray, g_hi: np.ndarray,
                   turntable=None, offset=None) -> VoxelSet:  # fmt: skip
    """Voxels (frame 1) meeting the interval enclosure of every tripod link axis (legs,
    platform edges, tool axis OO', base edges) over every lattice cell (steps ``step``) of
    the boxes [lo, hi] (n, 3) in (z, ψ, θ): a guaranteed outer set of every link point of
    every configuration in the boxes. ``g_lo``/``g_hi`` [m]: the grid (an error if an
    enclosure leaves it). ``turntable`` = (lo (3,), hi (3,), link radius) [m] leaves out
    the cells where interval arithmetic proves a platform joint E_i within the link radius
    of the turntable box (every configuration there has a platform edge touching it: a
    link intersection, as :mod:`kinematics.interference` counts it). ``offset`` (3,) [m]:
    a shifted lattice, voxel centres at offset + index·δ (the result's indices are on it)."""
    g = Grid.around(g_lo, g_hi, delta)
    de = delta / 2
    e_lo = np.floor(np.array([-(R + 2 * r), g_lo[2]]) / de).astype(np.int64) - 2
    e_hi = np.floor(np.array([R + 2 * r, g_hi[2]]) / de).astype(np.int64) + 2
    emask = np.zeros((3, *(e_hi - e_lo + 1)), dtype=np.uint8)
    tt: tuple[float, ...] = (0.0,) * 6 + (-1.0,)
    if turntable is not None:
        t_lo, t_hi, rad = turntable
        tt = (*(float(v) for v in t_lo), *(float(v) for v in t_hi), float(rad))
    off = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
    lat = (float(delta), float(off[0]), float(off[1]), float(off[2]))
    lost = _mark_area_enclosures(np.ascontiguousarray(lo), np.ascontiguousarray(hi), step, r,
                                 h, lat, g.mask, g.origin, emask, e_lo, de, tt)  # fmt: skip
    lost += _mark_leg_hulls(emask, e_lo, de, R, lat, g.mask, g.origin)
    for i in range(3):  # base edges (static, part of the robot)
        p, q = _base(R, i), _base(R, (i + 1) % 3)
        lost += _mark_hull(g.mask, g.origin, lat, p, p, q, q)
    if lost:
        raise RuntimeError(f"{lost} link enclosures left the area grid (bug)")
    return g.voxels()


def area_grid(R: float, r: float, h: float, z_lo: float, z_hi: float,
              margin: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(lo, hi) (3,) [m] of the frame-1 grid for the tripod's technological area (base radius
    R, platform radius r, tool offset h, platform heights [z_lo, z_hi]), with ``margin`` to
    spare: R + 2r + h from the axis horizontally. The markers report a point or enclosure
    outside it (an error, never a voxel lost)."""
    ext = R + 2 * r + h + margin
    return (np.array([-ext, -ext, min(0.0, z_lo - r) - margin]),
            np.array([ext, ext, z_hi + r + h + margin]))  # fmt: skip


def certified_tripod_area(scene: Scene, paving: Paving, *, link_model: CellModel | None = None,
                          turntable: bool = True, offset=None) -> VoxelSet:  # fmt: skip
    """The certified possible technological area (frame 1) of the scene's tripod over the
    inner and boundary boxes of ``paving`` (:func:`certified_area`); with ``turntable``,
    cells proven to put a platform joint on the turntable are left out when the link model
    (default: ``CellModel.from_scene(scene, pairs="tripod")``) checks the platform edges
    against it. ``offset`` (3,) [m]: a shifted lattice."""
    tp = scene.tripod
    delta = scene.covering.delta
    r, R, h = tp.platform_radius, tp.base_radius, tp.tool_offset
    lo0, hi0, _ = covering_box(scene)
    a_lo, a_hi = area_grid(R, r, h, lo0[0], hi0[0], 10 * delta)
    tt = None
    if turntable:
        model = link_model or CellModel.from_scene(scene, pairs="tripod")
        edges = ("platform12", "platform23", "platform31")
        if all(f"{e}–turntable" in model.pair_names() for e in edges):
            t_lo, t_hi = scene.turntable.box_frame1()
            tt = (t_lo, t_hi, min(float(model.radii[model.body_names.index(e)]) for e in edges))
    all_lo = np.concatenate([paving.inner_lo, paving.boundary_lo])
    all_hi = np.concatenate([paving.inner_hi, paving.boundary_hi])
    return certified_area(all_lo, all_hi, node_steps(scene) * AREA_CELL_STEPS, r, R, h, delta,
                          a_lo, a_hi, tt, offset)  # fmt: skip


# ------------------------------------------------------------------------ proven points
#
# The certain technological area is built from points of links of proven, intersection-free
# nodes (never from cell centres), and keeps them: one representative per sub-cell
# (δ/_SUB), the first in node order, so that the φ sweep can move true points. Chunks of
# nodes run in parallel, each with its own first-writer grid; merging keeps, per sub-cell,
# the point of the lowest chunk: the globally first point, whatever the thread count.

_SUB = 2  # sub-cells per voxel edge for the representatives (a power of 2: exact keys)


@njit(cache=True, inline="always")
def _put_point(fill, org, sub, delta, p, out, cnt):
    """Keep p in out[cnt] if its sub-cell is not yet filled; returns the new count (may
    exceed out's length: the caller retries with more room), -1-count if p is off the grid."""
    a = np.int64(math.floor((p[0] / delta + 0.5) * sub)) - org[0]
    b = np.int64(math.floor((p[1] / delta + 0.5) * sub)) - org[1]
    c = np.int64(math.floor((p[2] / delta + 0.5) * sub)) - org[2]
    if not (0 <= a < fill.shape[0] and 0 <= b < fill.shape[1] and 0 <= c < fill.shape[2]):
        return -1 - cnt
    if fill[a, b, c]:
        return cnt
    fill[a, b, c] = 1
    if cnt < out.shape[0]:
        out[cnt, 0] = p[0]
        out[cnt, 1] = p[1]
        out[cnt, 2] = p[2]
    return cnt + 1


@njit(cache=True, inline="always")
def _put_segment(fill, org, sub, delta, p, q, spacing, out, cnt):
    """The sample points of segment pq (as :func:`_mark_segment`) through :func:`_put_point`."""
    n = max(1, np.int64(math.ceil(math.sqrt((q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2
                                             + (q[2] - p[2]) ** 2) / spacing)))  # fmt: skip
    for s in range(n + 1):
        t = s / n
        x = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2]))
        cnt = _put_point(fill, org, sub, delta, x, out, cnt)
        if cnt < 0:
            return cnt
    return cnt


@njit(cache=True, parallel=True)
def _area_points_chunks(nodes, use, bounds, r, h, spacing, fill, org, sub, delta, out, cnt,
                        efill, e_org, inv_de, eout, ecnt):  # fmt: skip
    """Chunk k (nodes bounds[k]:bounds[k+1]): first points per sub-cell of the platform
    edges and tool axis into out[k] (count cnt[k]), first E_i per in-plane cell (δ/4) of
    leg i into eout[k] rows (i, x, y, z) (count ecnt[k])."""
    for k in prange(bounds.shape[0] - 1):
        c = 0
        ce = 0
        for n in range(bounds[k], bounds[k + 1]):
            if not use[n]:
                continue
            e0, e1, e2, o, op = _node_points(nodes[n], r, h)
            c = _put_segment(fill[k], org, sub, delta, e0, e1, spacing, out[k], c)
            if c >= 0:
                c = _put_segment(fill[k], org, sub, delta, e1, e2, spacing, out[k], c)
            if c >= 0:
                c = _put_segment(fill[k], org, sub, delta, e2, e0, spacing, out[k], c)
            if c >= 0:
                c = _put_segment(fill[k], org, sub, delta, o, op, spacing, out[k], c)
            if c < 0:
                break
            for i in range(3):
                e = e0 if i == 0 else (e1 if i == 1 else e2)
                rho = e[0] * LEG_DIRS[i][0] + e[1] * LEG_DIRS[i][1]
                a = np.int64(math.floor(rho * inv_de + 0.5)) - e_org[0]
                b = np.int64(math.floor(e[2] * inv_de + 0.5)) - e_org[1]
                if 0 <= a < efill.shape[2] and 0 <= b < efill.shape[3] and not efill[k, i, a, b]:
                    efill[k, i, a, b] = 1
                    if ce < eout.shape[1]:
                        eout[k, ce, 0] = i
                        eout[k, ce, 1] = e[0]
                        eout[k, ce, 2] = e[1]
                        eout[k, ce, 3] = e[2]
                    ce += 1
        cnt[k] = c
        ecnt[k] = ce


@njit(cache=True, parallel=True)
def _leg_points_chunks(legs, bounds, R, spacing, fill, org, sub, delta, out, cnt):
    """Chunk k (rows bounds[k]:bounds[k+1] of legs (i, x, y, z)): first points per sub-cell
    of the segments D_i E into out[k] (count cnt[k])."""
    for k in prange(bounds.shape[0] - 1):
        c = 0
        for n in range(bounds[k], bounds[k + 1]):
            i = int(legs[n, 0])
            d = (R * LEG_DIRS[i][0], R * LEG_DIRS[i][1], 0.0)
            e = (legs[n, 1], legs[n, 2], legs[n, 3])
            c = _put_segment(fill[k], org, sub, delta, d, e, spacing, out[k], c)
            if c < 0:
                break
        cnt[k] = c


def _chunk_bounds(n: int) -> np.ndarray:
    k = max(1, min(numba.get_num_threads(), n))
    return np.linspace(0, n, k + 1).round().astype(np.int64)


def _first_per_key(points: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Rows of points whose key (integer rows) appears for the first time (in row order);
    the key rows are numbered in their bounding box first (np.unique on rows is 30x slower)."""
    if len(keys) == 0:
        return points[:0]
    k = keys - keys.min(0)
    _, first = np.unique(np.ravel_multi_index(k.T, k.max(0) + 1), return_index=True)
    return points[np.sort(first)]


def _sub_keys(points: np.ndarray, delta: float, sub: int) -> np.ndarray:
    return np.floor((points / delta + 0.5) * sub).astype(np.int64)


def proven_area_points(nodes, use, r, R, h, delta, lo0, hi0) -> np.ndarray:
    """(M, 3) points [m] of the technological area in frame 1, each on a link axis (platform
    edges, tool axis, legs, base edges) of a node with ``use`` (proven, intersection-free):
    one per sub-cell of side δ/_SUB, at link spacing ≤ δ/2 (as the area's marking). Every
    voxel of ``VoxelSet.from_points(result)`` holds a point of a feasible configuration."""
    spacing = delta / 2
    sub = _SUB
    lo, hi = area_grid(R, r, h, lo0[0], hi0[0], 2 * delta)
    org = np.floor((lo / delta + 0.5) * sub).astype(np.int64) - 1
    shape = tuple(int(v) for v in np.floor((hi / delta + 0.5) * sub).astype(np.int64) - org + 2)
    de = delta / 4
    e_lo = np.floor(np.array([-(r + r), lo0[0] - r]) / de).astype(np.int64) - 2
    e_hi = np.floor(np.array([R + r + r, hi0[0] + r]) / de).astype(np.int64) + 2
    idx = np.flatnonzero(use)
    sel = np.ascontiguousarray(nodes[idx])
    ones = np.ones(len(sel), dtype=np.bool_)
    bounds = _chunk_bounds(len(sel))
    nk = len(bounds) - 1
    room = 1 << 20
    while True:
        fill = np.zeros((nk, *shape), np.uint8)
        out = np.empty((nk, room, 3))
        cnt = np.zeros(nk, np.int64)
        efill = np.zeros((nk, 3, *(e_hi - e_lo + 1)), np.uint8)
        eout = np.empty((nk, room, 4))
        ecnt = np.zeros(nk, np.int64)
        _area_points_chunks(sel, ones, bounds, r, h, spacing, fill, org, sub, delta, out, cnt,
                            efill, e_lo, 1.0 / de, eout, ecnt)  # fmt: skip
        if (cnt < 0).any():
            raise RuntimeError("a link point fell outside the area grid (bug)")
        if cnt.max(initial=0) <= room and ecnt.max(initial=0) <= room:
            break
        room = int(max(cnt.max(), ecnt.max())) + 1
    edge_pts = np.concatenate([out[k, : cnt[k]] for k in range(nk)])
    e_all = np.concatenate([eout[k, : ecnt[k]] for k in range(nk)])
    e_key = np.c_[e_all[:, 0].astype(np.int64),
                  np.floor((e_all[:, 1] * np.array(LEG_DIRS)[e_all[:, 0].astype(int), 0]
                            + e_all[:, 2] * np.array(LEG_DIRS)[e_all[:, 0].astype(int), 1])
                           / de + 0.5).astype(np.int64),
                  np.floor(e_all[:, 3] / de + 0.5).astype(np.int64)]  # fmt: skip
    legs = np.ascontiguousarray(_first_per_key(e_all, e_key))
    # base edges (static): appended as a chunk of their own, after the legs
    base = np.array([_base(R, i) for i in range(3)])
    lb = _chunk_bounds(len(legs))
    nl = len(lb) - 1
    room = 1 << 18
    while True:
        fill = np.zeros((nl, *shape), np.uint8)
        lout = np.empty((nl, room, 3))
        lcnt = np.zeros(nl, np.int64)
        _leg_points_chunks(legs, lb, R, spacing, fill, org, sub, delta, lout, lcnt)
        if (lcnt < 0).any():
            raise RuntimeError("a leg point fell outside the area grid (bug)")
        if lcnt.max(initial=0) <= room:
            break
        room = int(lcnt.max()) + 1
    leg_pts = np.concatenate([lout[k, : lcnt[k]] for k in range(nl)])
    n_b = [max(1, math.ceil(np.linalg.norm(base[(i + 1) % 3] - base[i]) / spacing))
           for i in range(3)]  # fmt: skip
    base_pts = np.concatenate([base[i] + (np.arange(n_b[i] + 1) / n_b[i])[:, None]
                               * (base[(i + 1) % 3] - base[i]) for i in range(3)])  # fmt: skip
    pts = np.concatenate([edge_pts, leg_pts, base_pts])
    return np.ascontiguousarray(_first_per_key(pts, _sub_keys(pts, delta, sub)))


# ------------------------------------------------------------------------ the workspace


@dataclass(frozen=True)
class TripodWorkspace:
    """Workspace and technological area of the tripod in frame 1 (see module docstring)."""

    paving: Paving
    constraints: TripodConstraints
    inner: VoxelSet  # O' voxels proven to contain a reachable point (intersection-free)
    boundary: VoxelSet  # outer enclosure minus inner
    collisions: VoxelSet  # O' of inner-box nodes where tripod links intersect
    area_inner: VoxelSet  # technological area from inner-box nodes
    area_boundary: VoxelSet  # ... from boundary-box nodes, minus area_inner
    stats: dict = field(default_factory=dict)
    #: (n, 3) O' [m] of the proven, intersection-free nodes: the points behind ``inner``
    inner_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: (m, 3) link points [m] behind ``area_inner`` (:func:`proven_area_points`)
    area_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def figures(self) -> dict[str, float]:
        d3 = self.inner.delta**3
        return {
            "workspace_certain_m3": self.inner.count * d3,
            "workspace_possible_m3": (self.inner.count + self.boundary.count) * d3,
            "link_collision_m3": self.collisions.count * d3,
            "area_certain_m3": self.area_inner.count * d3,
            "area_possible_m3": (self.area_inner.count + self.area_boundary.count) * d3,
            **{k: v for k, v in self.stats.items() if isinstance(v, int | float)},
        }


def tripod_workspace(
    scene: Scene,
    constraints: TripodConstraints | None = None,
    *,
    check_links: bool = True,
    area: bool = True,
    oversample: float = 1.0,
    paving: Paving | None = None,
    link_model: CellModel | None = None,
    area_method: str = "certified",
    progress=None,
) -> TripodWorkspace:
    """Compute the workspace (and technological area) of the scene's tripod in frame 1.

    ``link_model`` sets the pairs checked at the nodes (default: every tripod-internal pair,
    turntable included: ``CellModel.from_scene(scene, pairs="tripod")``).
    ``area_method``: "certified" (default: the possible area is the interval enclosure of
    :func:`certified_area`, a guaranteed outer set) or "sampled" (the paper's: link points
    of the intersection-free lattice nodes, for comparison).
    """
    tp = scene.tripod
    delta = scene.covering.delta
    constraints = constraints or TripodConstraints(tp, det_sign=tp.det_sign)
    stats: dict = {}
    t0 = time.perf_counter()

    def report(frac, msg):
        if progress is not None:
            progress(frac, msg)

    if paving is None:
        paving = cover_tripod(scene, constraints, progress=lambda f, m: report(0.4 * f, m))
    stats["covering_s"] = paving.seconds
    stats["inner_boxes"] = paving.n_inner
    stats["boundary_boxes"] = paving.n_boundary
    stats["box_evaluations"] = paving.evaluations
    # which constraint left the boundary boxes undecided (a box may count for several)
    stats["boundary_undecided"] = {
        name: int(((paving.boundary_flags >> bit) & 1).sum())
        for bit, name in enumerate(CONSTRAINT_NAMES)
        if ((paving.boundary_flags >> bit) & 1).any()
    }
    lo0, hi0, _ = covering_box(scene)
    step = node_steps(scene, oversample)
    r, R, h = tp.platform_radius, tp.base_radius, tp.tool_offset

    report(0.4, "lattice nodes")
    t1 = time.perf_counter()
    n_in = paving.n_inner
    all_lo = np.ascontiguousarray(np.concatenate([paving.inner_lo, paving.boundary_lo]))
    all_hi = np.ascontiguousarray(np.concatenate([paving.inner_hi, paving.boundary_hi]))
    nodes, box_of = lattice_nodes(all_lo, all_hi, lo0, step, hi0)
    # proven feasible: nodes of inner boxes, and nodes of boundary boxes that pass the
    # float point test with margins (far above rounding error)
    proven = box_of < n_in
    bnd = ~proven
    proven[bnd] = point_feasible(constraints, nodes[bnd])
    stats["nodes"] = int(nodes.shape[0])
    stats["nodes_in_inner_boxes"] = int((box_of < n_in).sum())
    stats["nodes_proven"] = int(proven.sum())

    # link intersections at nodes (tripod-internal pairs)
    free = np.ones(nodes.shape[0], dtype=bool)
    pair_counts: dict[str, int] = {}
    if check_links and nodes.shape[0]:
        report(0.45, f"link intersections at {nodes.shape[0]} nodes")
        model = link_model or CellModel.from_scene(scene, pairs="tripod")
        q = np.zeros((min(_NODE_BATCH, nodes.shape[0]), 10))
        for s in range(0, nodes.shape[0], _NODE_BATCH):
            e = min(s + _NODE_BATCH, nodes.shape[0])
            qq = q[: e - s]
            qq[:, :3] = nodes[s:e]
            res = check_batch(model, qq)
            free[s:e] = ~res.collide
            for i in np.flatnonzero(res.collide)[:100000]:
                for p in res.colliding_pairs(int(i)):
                    name = model.pair_name(p)
                    pair_counts[name] = pair_counts.get(name, 0) + 1
        stats["nodes_with_link_intersections"] = int((~free).sum())
        stats["proven_nodes_with_link_intersections"] = int((~free & proven).sum())
    stats["colliding_pairs"] = dict(sorted(pair_counts.items(), key=lambda kv: -kv[1]))
    stats["nodes_s"] = time.perf_counter() - t1

    report(0.6, "end-effector voxels")
    t2 = time.perf_counter()
    ext = r + h + 2 * delta
    g_lo = np.array([-ext, -ext, lo0[0] - h - 2 * delta])
    g_hi = np.array([ext, ext, hi0[0] + h + 2 * delta])
    inv_d = 1.0 / delta
    g_coll = Grid.around(g_lo, g_hi, delta)
    g_poss = Grid.around(g_lo, g_hi, delta)
    inner_points = _tool_points(np.ascontiguousarray(nodes[proven & free]), r, h)
    lost = _mark_tool(nodes, proven & ~free, r, h, g_coll.mask, g_coll.origin, inv_d)
    _mark_tool_enclosures(all_lo, all_hi, step, r, h, g_poss.mask, g_poss.origin, delta)
    if lost:
        raise RuntimeError(f"{lost} end-effector points fell outside the voxel grid (bug)")
    inner = VoxelSet.from_points(inner_points, delta, frame="frame1")
    possible = g_poss.voxels() | inner
    collisions = g_coll.voxels()
    stats["workspace_s"] = time.perf_counter() - t2

    area_inner = area_boundary = VoxelSet.empty(delta, frame="frame1")
    area_points = np.zeros((0, 3))
    if area:
        report(0.75, "technological area")
        t3 = time.perf_counter()
        spacing = delta / 2
        a_lo, a_hi = area_grid(R, r, h, lo0[0], hi0[0], 2 * delta)
        de = delta / 4
        e_lo = np.floor(np.array([-(r + r), lo0[0] - r]) / de).astype(np.int64) - 2
        e_hi = np.floor(np.array([R + r + r, hi0[0] + r]) / de).astype(np.int64) + 2
        area_points = proven_area_points(nodes, proven & free, r, R, h, delta, lo0, hi0)
        area_inner = VoxelSet.from_points(area_points, delta, frame="frame1")
        if area_method == "certified":
            # possible: interval enclosures of every link over every lattice cell of every
            # inner and boundary box (a guaranteed outer set); certain: proven points only
            possible_area = certified_tripod_area(
                scene, paving, link_model=link_model if check_links else None,
                turntable=check_links,
            )  # fmt: skip
        elif area_method == "sampled":
            # the paper's definition: every link sample of every intersection-free node
            # (legs joined to the in-plane E cells)
            g = Grid.around(a_lo, a_hi, delta)
            emask = np.zeros((3, *(e_hi - e_lo + 1)), dtype=np.uint8)
            _mark_area_nodes(nodes, free, r, h, spacing, g.mask, g.origin, inv_d, emask, e_lo,
                             1.0 / de)  # fmt: skip
            _mark_legs(emask, e_lo, de, R, spacing, g.mask, g.origin, inv_d)
            for i in range(3):  # base edges (static, part of the robot)
                _mark_segment(g.mask, g.origin, inv_d, _base(R, i), _base(R, (i + 1) % 3),
                              spacing)  # fmt: skip
            possible_area = g.voxels()
        else:
            raise ValueError(f"area_method must be 'certified' or 'sampled', got {area_method!r}")
        area_boundary = possible_area - area_inner
        stats["area_method"] = area_method
        stats["area_points"] = int(area_points.shape[0])
        stats["area_s"] = time.perf_counter() - t3
    stats["total_s"] = time.perf_counter() - t0
    return TripodWorkspace(
        paving=paving,
        constraints=constraints,
        inner=inner,
        boundary=possible - inner,
        collisions=collisions,
        area_inner=area_inner,
        area_boundary=area_boundary,
        stats=stats,
        inner_points=inner_points,
        area_points=area_points,
    )


def _base(R, i):
    return (R * LEG_DIRS[i][0], R * LEG_DIRS[i][1], 0.0)
