"""Moving voxel sets into another frame, for a list of rigid motions ``y = R_k x + t_k``, with
the guarantee each kind of set needs (the φ sweep of :mod:`coverings.layers`, eq. 18).

* :func:`sweep_points` — *certain* sets: the voxels holding a moved proven point. Each result
  voxel holds ``R_k p + t_k`` for a point ``p`` given (a reachable O' or a link point of a
  configuration proven feasible), so it holds a reachable point; cell centres are never moved
  (a cell centre need not be reachable).
* :func:`sweep_cells_outer` — *possible* sets: every voxel that meets a moved cell of the
  set, decided exactly by the separating-axis test of two boxes (cells and voxels are
  half-open, so boxes that only touch do not meet: the identity maps a set onto itself).
  If the set holds every point of a region, the result holds every moved point of it (to
  rounding of the moved points, ~1e-16 relative): a guaranteed outer set for the motions.

Both mark a dense boolean grid over the bounding box of the moved set (one byte per voxel) in
parallel; marks are idempotent, so the result does not depend on the thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .voxels import VoxelSet

__all__ = ["sweep_cells_outer", "sweep_points"]

_GROW_SLACK = 1e-9  # [voxels] added to an enlarged cell's half side (rounding of ρ, R, t)


def _motions(rotations, translations) -> tuple[np.ndarray, np.ndarray]:
    rot = np.ascontiguousarray(rotations, dtype=np.float64)
    tr = np.ascontiguousarray(translations, dtype=np.float64)
    if rot.ndim != 3 or rot.shape[1:] != (3, 3) or tr.shape != (rot.shape[0], 3):
        raise ValueError(
            f"rotations must be (K, 3, 3) and translations (K, 3), got {rot.shape}, {tr.shape}"
        )
    if rot.shape[0] == 0:
        raise ValueError("at least one motion is needed")
    if not (np.isfinite(rot).all() and np.isfinite(tr).all()):
        raise ValueError("rotations and translations must be finite")
    err = np.abs(np.einsum("kji,kjl->kil", rot, rot) - np.eye(3)).max()
    if err > 1e-9 or (np.linalg.det(rot) < 0).any():
        raise ValueError(f"rotations must be proper rotation matrices (|RᵀR - I| = {err:.2e})")
    return rot, tr


def _grid_for(lo: np.ndarray, hi: np.ndarray, rot, tr, delta: float, pad: float):
    """Index origin and shape of a grid holding every moved point of the box [lo, hi] (m)."""
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                        for c in (lo[2], hi[2])])  # fmt: skip
    moved = np.einsum("kij,nj->kni", rot, corners) + tr[:, None, :]
    m_lo = moved.reshape(-1, 3).min(0) - pad
    m_hi = moved.reshape(-1, 3).max(0) + pad
    org = np.floor(m_lo / delta + 0.5).astype(np.int64) - 1
    top = np.floor(m_hi / delta + 0.5).astype(np.int64) + 1
    return org, tuple(int(v) for v in top - org + 1)


@njit(cache=True, parallel=True)
def _kernel_mark_points(points, rot, tr, delta, org, mask):
    """Mark the voxel of R_k p + t_k for every point and motion; returns #points off the grid."""
    lost = np.zeros(points.shape[0], np.int64)
    for n in prange(points.shape[0]):
        x = points[n, 0]
        y = points[n, 1]
        z = points[n, 2]
        for k in range(rot.shape[0]):
            q0 = rot[k, 0, 0] * x + rot[k, 0, 1] * y + rot[k, 0, 2] * z + tr[k, 0]
            q1 = rot[k, 1, 0] * x + rot[k, 1, 1] * y + rot[k, 1, 2] * z + tr[k, 1]
            q2 = rot[k, 2, 0] * x + rot[k, 2, 1] * y + rot[k, 2, 2] * z + tr[k, 2]
            i = np.int64(math.floor(q0 / delta + 0.5)) - org[0]
            j = np.int64(math.floor(q1 / delta + 0.5)) - org[1]
            c = np.int64(math.floor(q2 / delta + 0.5)) - org[2]
            if 0 <= i < mask.shape[0] and 0 <= j < mask.shape[1] and 0 <= c < mask.shape[2]:
                mask[i, j, c] = True
            else:
                lost[n] += 1
    return lost.sum()


def sweep_points(points, rotations, translations, delta: float, *, frame=None) -> VoxelSet:
    """Voxels (step δ [m]) holding ``R_k p + t_k`` for a point p of ``points`` (N, 3) [m] and a
    motion k (``rotations`` (K, 3, 3), ``translations`` (K, 3) [m]); voxel index
    ``floor(y/δ + 0.5)`` as :meth:`VoxelSet.from_points`."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("points must be finite")
    rot, tr = _motions(rotations, translations)
    if pts.shape[0] == 0:
        return VoxelSet.empty(delta, frame=frame)
    org, shape = _grid_for(pts.min(0), pts.max(0), rot, tr, delta, 0.0)
    mask = np.zeros(shape, np.bool_)
    lost = _kernel_mark_points(pts, rot, tr, float(delta), org, mask)
    if lost:
        raise RuntimeError(f"{lost} moved points fell outside the grid (bug)")
    return VoxelSet.from_dense(mask, org, delta, frame=frame)


@njit(cache=True, inline="always")
def _boxes_meet(d0, d1, d2, R, k, a, b):
    """Do the open cube of half side a, axes = columns of R[k], centred at -d, and the
    axis-aligned open cube of half side b centred at 0 meet (separating-axis test, 15 axes;
    open: the half-open cells meet iff their interiors do, or they share a face the same way
    up, which only the identity-like axes see and the half-open convention excludes)?"""
    d = (d0, d1, d2)
    for i in range(3):  # the voxel's axes
        rb = a * (abs(R[k, i, 0]) + abs(R[k, i, 1]) + abs(R[k, i, 2]))
        if abs(d[i]) >= b + rb:
            return False
    for j in range(3):  # the moved cell's axes
        s = d[0] * R[k, 0, j] + d[1] * R[k, 1, j] + d[2] * R[k, 2, j]
        ra = b * (abs(R[k, 0, j]) + abs(R[k, 1, j]) + abs(R[k, 2, j]))
        if abs(s) >= ra + a:
            return False
    for i in range(3):  # cross products of an axis of each
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        for j in range(3):
            j1 = (j + 1) % 3
            j2 = (j + 2) % 3
            ra = b * (abs(R[k, i2, j]) + abs(R[k, i1, j]))
            rb = a * (abs(R[k, i, j2]) + abs(R[k, i, j1]))
            if abs(d[i2] * R[k, i1, j] - d[i1] * R[k, i2, j]) >= ra + rb and ra + rb > 0:
                return False
    return True


@njit(cache=True, parallel=True)
def _kernel_mark_cells(ijk, rot, tr, delta, org, mask, grow, axis):
    """Mark every voxel meeting a moved cell; returns #candidate voxels off the grid.

    Works in voxel units (index space), where the centres of the cells are integers: the
    identity and integer shifts are then exact. With grow[k] > 0 the moved cell's half side
    is 0.5 + grow[k]·ρ + _GROW_SLACK, ρ [voxels] an upper bound of the distance of the
    cell's points from the line axis = (point (3,) [m], unit direction (3,))."""
    b = 0.5
    lost = np.zeros(ijk.shape[0], np.int64)
    for n in prange(ijk.shape[0]):
        x = float(ijk[n, 0])
        y = float(ijk[n, 1])
        z = float(ijk[n, 2])
        # distance of the cell centre from the axis (voxel units), plus its half diagonal
        wx = x - axis[0] / delta
        wy = y - axis[1] / delta
        wz = z - axis[2] / delta
        cx = wy * axis[5] - wz * axis[4]
        cy = wz * axis[3] - wx * axis[5]
        cz = wx * axis[4] - wy * axis[3]
        rho = math.sqrt(cx * cx + cy * cy + cz * cz) + 0.5 * math.sqrt(3.0)
        for k in range(rot.shape[0]):
            a = b
            if grow[k] > 0.0:
                a = b + grow[k] * rho * (1.0 + 1e-12) + _GROW_SLACK
            c0 = rot[k, 0, 0] * x + rot[k, 0, 1] * y + rot[k, 0, 2] * z + tr[k, 0] / delta
            c1 = rot[k, 1, 0] * x + rot[k, 1, 1] * y + rot[k, 1, 2] * z + tr[k, 1] / delta
            c2 = rot[k, 2, 0] * x + rot[k, 2, 1] * y + rot[k, 2, 2] * z + tr[k, 2] / delta
            e0 = a * (abs(rot[k, 0, 0]) + abs(rot[k, 0, 1]) + abs(rot[k, 0, 2]))
            e1 = a * (abs(rot[k, 1, 0]) + abs(rot[k, 1, 1]) + abs(rot[k, 1, 2]))
            e2 = a * (abs(rot[k, 2, 0]) + abs(rot[k, 2, 1]) + abs(rot[k, 2, 2]))
            i0 = np.int64(math.floor(c0 - e0 - 0.5))
            i1 = np.int64(math.ceil(c0 + e0 + 0.5))
            j0 = np.int64(math.floor(c1 - e1 - 0.5))
            j1 = np.int64(math.ceil(c1 + e1 + 0.5))
            m0 = np.int64(math.floor(c2 - e2 - 0.5))
            m1 = np.int64(math.ceil(c2 + e2 + 0.5))
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    for m in range(m0, m1 + 1):
                        if not _boxes_meet(i - c0, j - c1, m - c2, rot, k, a, b):
                            continue
                        u = i - org[0]
                        v = j - org[1]
                        w = m - org[2]
                        if (
                            0 <= u < mask.shape[0]
                            and 0 <= v < mask.shape[1]
                            and (0 <= w < mask.shape[2])
                        ):
                            mask[u, v, w] = True
                        else:
                            lost[n] += 1
    return lost.sum()


@njit(cache=True, inline="always")
def _squares_meet(d0, d2, R, k, a, b):
    """The x and z face tests of :func:`_boxes_meet` (same formulas) for a motion R[k] that
    keeps the y axis: do the open squares (x-z sections) of the moved cell (half side a)
    centred at -d and of the voxel (half side b) at 0 meet?"""
    if abs(d0) >= b + a * (abs(R[k, 0, 0]) + abs(R[k, 0, 1]) + abs(R[k, 0, 2])):
        return False
    if abs(d2) >= b + a * (abs(R[k, 2, 0]) + abs(R[k, 2, 1]) + abs(R[k, 2, 2])):
        return False
    for j in (0, 2):
        s = d0 * R[k, 0, j] + d2 * R[k, 2, j]
        if abs(s) >= b * (abs(R[k, 0, j]) + abs(R[k, 1, j]) + abs(R[k, 2, j])) + a:
            return False
    return True


@njit(cache=True, parallel=True)
def _kernel_mark_columns(cols, ptr, runs, rot, tr, delta, org, mask, grow, axis):
    """:func:`_kernel_mark_cells` for motions that keep the y axis (R e_y = e_y, one t_y):
    a cell's marks then depend on its y only by the same shift, so each column (x, z)
    (cols (C, 2) voxel indices) is tested once at y = 0 and its marks are laid along each
    of its runs of consecutive y (runs[ptr[n]:ptr[n + 1]] = (y_first, y_last)); the axis
    must be parallel to y (ρ is then independent of y). Returns #voxels off the grid."""
    b = 0.5
    lost = np.zeros(cols.shape[0], np.int64)
    for n in prange(cols.shape[0]):
        x = float(cols[n, 0])
        z = float(cols[n, 1])
        wx = x - axis[0] / delta
        wz = z - axis[2] / delta
        rho = math.sqrt(wz * wz + wx * wx) + 0.5 * math.sqrt(3.0)
        for k in range(rot.shape[0]):
            a = b
            if grow[k] > 0.0:
                a = b + grow[k] * rho * (1.0 + 1e-12) + _GROW_SLACK
            c0 = rot[k, 0, 0] * x + rot[k, 0, 2] * z + tr[k, 0] / delta
            c1 = tr[k, 1] / delta
            c2 = rot[k, 2, 0] * x + rot[k, 2, 2] * z + tr[k, 2] / delta
            e0 = a * (abs(rot[k, 0, 0]) + abs(rot[k, 0, 2]))
            e2 = a * (abs(rot[k, 2, 0]) + abs(rot[k, 2, 2]))
            i0 = np.int64(math.floor(c0 - e0 - 0.5))
            i1 = np.int64(math.ceil(c0 + e0 + 0.5))
            m0 = np.int64(math.floor(c2 - e2 - 0.5))
            m1 = np.int64(math.ceil(c2 + e2 + 0.5))
            # the cells and voxels are prisms along y: they meet iff their y ranges and
            # their x-z squares do (the face tests of _boxes_meet; its cross-product axes
            # only repeat them, so this is never smaller); the voxels meeting the cell's y
            # range are j in [j0, j1] (the y test of _boxes_meet)
            j0 = np.int64(math.floor(c1 - a - 0.5))
            j1 = np.int64(math.ceil(c1 + a + 0.5))
            while j0 <= j1 and abs(j0 - c1) >= b + a:
                j0 += 1
            while j1 >= j0 and abs(j1 - c1) >= b + a:
                j1 -= 1
            if j0 > j1:
                continue
            for i in range(i0, i1 + 1):
                u = i - org[0]
                for m in range(m0, m1 + 1):
                    w = m - org[2]
                    if not _squares_meet(i - c0, m - c2, rot, k, a, b):
                        continue
                    for r in range(ptr[n], ptr[n + 1]):
                        v0 = runs[r, 0] + j0 - org[1]
                        v1 = runs[r, 1] + j1 - org[1]
                        if (0 <= u < mask.shape[0] and 0 <= w < mask.shape[2] and v0 >= 0
                                and v1 < mask.shape[1]):  # fmt: skip
                            for v in range(v0, v1 + 1):
                                mask[u, v, w] = True
                        else:
                            lost[n] += v1 - v0 + 1
    return lost.sum()


def _columns(ijk: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cols (C, 2) (x, z) indices, ptr (C + 1,), runs (N_runs, 2) (y_first, y_last)) of the
    voxel indices ijk (N, 3): the runs of consecutive y of each column."""
    s = ijk[np.lexsort((ijk[:, 1], ijk[:, 2], ijk[:, 0]))]
    new_col = np.r_[True, (s[1:, 0] != s[:-1, 0]) | (s[1:, 2] != s[:-1, 2])]
    start = np.flatnonzero(new_col | np.r_[True, s[1:, 1] != s[:-1, 1] + 1])
    end = np.r_[start[1:], len(s)] - 1
    runs = np.ascontiguousarray(np.c_[s[start, 1], s[end, 1]])
    first = np.flatnonzero(new_col[start])
    cols = np.ascontiguousarray(s[start[first]][:, [0, 2]])
    return cols, np.r_[first, len(runs)].astype(np.int64), runs


def _keeps_y(rot: np.ndarray, tr: np.ndarray, axis: np.ndarray) -> bool:
    """Do all motions keep the y axis (exactly), with one t_y, and the axis parallel to y?"""
    ey = np.array([0.0, 1.0, 0.0])
    return bool((rot[:, 1, :] == ey).all() and (rot[:, :, 1] == ey).all()
                and (tr[:, 1] == tr[0, 1]).all() and axis[3] == 0.0 and axis[5] == 0.0)  # fmt: skip


def sweep_cells_outer(vox: VoxelSet, rotations, translations, *, frame=None, grow=None,
                      axis=None, by_columns: bool = True) -> VoxelSet:  # fmt: skip
    """Every voxel (same δ) meeting ``R_k C + t_k`` for a cell C (half-open cube of side δ)
    of ``vox`` and a motion k: holds every moved point of every cell (guaranteed outer set).

    ``grow`` (K,) and ``axis`` ((3,) point [m], (3,) unit direction, in the frame of
    ``vox``): motion k stands for a range of motions R_k' = R_k·Rot(axis, ω) (plus the same
    translation) that move no point of a cell farther than grow[k]·ρ from R_k C + t_k, ρ the
    point's distance from the axis. The moved cell is then enlarged by grow[k]·ρ_max (its
    half side: a cube of half side 0.5δ + e, same axes, holds the cell plus every point
    within e of it). For rotations about the axis by ω ∈ [-w/2, w/2]: grow = 2 sin(w/4)
    (the chord from the middle angle to an end).

    Motions that keep the y axis (the tilt's) take the same test once per column of cells
    (:func:`_kernel_mark_columns`; ``by_columns=False``: cell by cell, for comparison)."""
    rot, tr = _motions(rotations, translations)
    delta = vox.delta
    if vox.is_empty:
        return VoxelSet.empty(delta, frame=frame)
    g = np.zeros(rot.shape[0]) if grow is None else np.asarray(grow, dtype=np.float64)
    if g.shape != (rot.shape[0],) or not np.isfinite(g).all() or (g < 0).any():
        raise ValueError(f"grow must be (K,) finite and >= 0, got shape {g.shape}")
    ax = np.zeros(6)
    if axis is not None:
        p, u = (np.asarray(v, dtype=np.float64) for v in axis)
        if p.shape != (3,) or u.shape != (3,) or abs(np.linalg.norm(u) - 1.0) > 1e-12:
            raise ValueError("axis must be ((3,) point [m], (3,) unit direction)")
        ax = np.r_[p, u]
    elif (g > 0).any():
        raise ValueError("grow needs the axis")
    lo, hi = vox.bounds()
    rho_max = float(np.sqrt(((np.r_[lo, hi].reshape(2, 3) - ax[:3]) ** 2).sum(1)).max())
    org, shape = _grid_for(lo, hi, rot, tr, delta, 2 * delta + 2 * float(g.max()) * rho_max)
    mask = np.zeros(shape, np.bool_)
    ijk = np.ascontiguousarray(vox.to_indices())
    if by_columns and _keeps_y(rot, tr, ax):
        cols, ptr, runs = _columns(ijk)
        lost = _kernel_mark_columns(cols, ptr, runs, rot, tr, float(delta), org, mask, g, ax)
    else:
        lost = _kernel_mark_cells(ijk, rot, tr, float(delta), org, mask, g, ax)
    if lost:
        raise RuntimeError(f"{lost} moved cells fell outside the grid (bug)")
    return VoxelSet.from_dense(mask, org, delta, frame=frame)
