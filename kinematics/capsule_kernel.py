"""Data-driven interference check over capsule lists (any cell, any robot kinds).

Input per configuration: the capsule axis segments of every link (what
:meth:`kinematics.robots.RobotKind.link_segments` gives, moved into the cell frame) and the
poses of the boxes (oriented boxes: lo/hi in the box's own frame; fixed boxes need no
pose). The pair lists come from :func:`kinematics.pairs.derive_pairs`. Per configuration
the kernel returns whether any pair collides (clearance ≤ 0), the minimum clearance
(segment distance minus radii) and the pair attaining it — pairs are numbered capsule pairs
first, then box pairs. Distances are the exact ones of :mod:`kinematics.segments`
(:func:`~kinematics.segments.segment_segment`, :func:`~kinematics.segments.segment_box`,
the same functions the fused kernel of :mod:`kinematics.interference` inlines); a box pair is
computed in the box's frame (the segment moved by the inverse pose).

Not (yet) chunk-vectorised like the fused kernel; ``bench/interference.py`` measures both
on the paper's cell in one run.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from .segments import segment_box, segment_segment

_BLOCK = 256  # configurations per parallel task


@njit(cache=True, error_model="numpy", inline="always")
def _to_box(pose, x, y, z):
    """Point (x, y, z) of the cell frame in the frame of a box with pose (3, 4): Rᵀ(p - t)."""
    dx = x - pose[0, 3]
    dy = y - pose[1, 3]
    dz = z - pose[2, 3]
    return (
        pose[0, 0] * dx + pose[1, 0] * dy + pose[2, 0] * dz,
        pose[0, 1] * dx + pose[1, 1] * dy + pose[2, 1] * dz,
        pose[0, 2] * dx + pose[1, 2] * dy + pose[2, 2] * dz,
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def _one(seg, radii, cap_pairs, box_pairs, boxes, poses, fixed):
    """(collide, clearance, pair) of one configuration; seg (L, 2, 3), poses (K, 3, 4)."""
    best = np.inf
    bestp = -1
    hit = False
    for p in range(cap_pairs.shape[0]):
        a = cap_pairs[p, 0]
        b = cap_pairs[p, 1]
        d, _, _ = segment_segment(
            (seg[a, 0, 0], seg[a, 0, 1], seg[a, 0, 2]), (seg[a, 1, 0], seg[a, 1, 1], seg[a, 1, 2]),
            (seg[b, 0, 0], seg[b, 0, 1], seg[b, 0, 2]), (seg[b, 1, 0], seg[b, 1, 1], seg[b, 1, 2]),
        )  # fmt: skip
        cl = d - radii[a] - radii[b]
        hit = hit or cl <= 0.0
        if cl < best:
            best = cl
            bestp = p
    n_cap = cap_pairs.shape[0]
    for p in range(box_pairs.shape[0]):
        a = box_pairs[p, 0]
        k = box_pairs[p, 1]
        lo = (boxes[k, 0], boxes[k, 1], boxes[k, 2])
        hi = (boxes[k, 3], boxes[k, 4], boxes[k, 5])
        if fixed:
            p0 = (seg[a, 0, 0], seg[a, 0, 1], seg[a, 0, 2])
            p1 = (seg[a, 1, 0], seg[a, 1, 1], seg[a, 1, 2])
        else:
            p0 = _to_box(poses[k], seg[a, 0, 0], seg[a, 0, 1], seg[a, 0, 2])
            p1 = _to_box(poses[k], seg[a, 1, 0], seg[a, 1, 1], seg[a, 1, 2])
        d, _ = segment_box(p0, p1, lo, hi)
        cl = d - radii[a]
        hit = hit or cl <= 0.0
        if cl < best:
            best = cl
            bestp = n_cap + p
    return hit, best, bestp


@njit(cache=True, error_model="numpy", parallel=True)
def _check_kernel(segs, radii, cap_pairs, box_pairs, boxes, poses, fixed, collide, clear, pair):
    n = segs.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in prange(n_blocks):
        for i in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            h, c, p = _one(
                segs[i], radii, cap_pairs, box_pairs, boxes, poses[0 if fixed else i], fixed
            )
            collide[i] = h
            clear[i] = c
            pair[i] = p


@dataclass(frozen=True)
class CapsuleResult:
    """Per-configuration verdicts (N,): collide, minimum clearance [m], its pair index."""

    collide: np.ndarray
    clearance: np.ndarray
    min_pair: np.ndarray


def _index_pairs(name: str, a, n_cols: int, limits: tuple[int, int]) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1, n_cols))
    for col, lim in enumerate(limits):
        if arr.size and (arr[:, col].min() < 0 or arr[:, col].max() >= lim):
            raise ValueError(f"{name}: column {col} must index 0..{lim - 1}")
    return arr


def check_capsules(
    segments, radii, cap_pairs, box_pairs=(), boxes=(), box_poses=None, *, threads=None
) -> CapsuleResult:
    """Interference of N configurations given as capsule lists.

    Args:
        segments: (N, L, 2, 3) [m] capsule axis ends in the cell frame.
        radii: (L,) [m] capsule radii.
        cap_pairs: (P, 2) link index pairs.
        box_pairs: (Q, 2) (link index, box index) pairs.
        boxes: (K, 6) lo (3), hi (3) [m] of each box in its own frame.
        box_poses: None (every box axis-aligned in the cell frame) or (N, K, 3, 4) [m] the
            pose of each box in each configuration (p_cell = R p_box + t).
        threads: numba threads for this call (benchmarks).
    """
    segs = np.ascontiguousarray(np.asarray(segments, dtype=np.float64))
    if segs.ndim != 4 or segs.shape[2:] != (2, 3):
        raise ValueError(f"segments: expected shape (N, L, 2, 3), got {segs.shape}")
    n, n_links = segs.shape[:2]
    if not np.isfinite(segs).all():
        raise ValueError("segments: contain NaN or infinite coordinates")
    r = np.ascontiguousarray(np.asarray(radii, dtype=np.float64))
    if r.shape != (n_links,) or not (np.isfinite(r).all() and (r >= 0).all()):
        raise ValueError(f"radii: expected ({n_links},) finite values >= 0")
    bx = np.ascontiguousarray(np.asarray(boxes, dtype=np.float64).reshape(-1, 6))
    if (bx[:, :3] > bx[:, 3:]).any():
        raise ValueError("boxes: lo must be <= hi on every axis")
    cp = _index_pairs("cap_pairs", cap_pairs, 2, (n_links, n_links))
    bp = _index_pairs("box_pairs", box_pairs, 2, (n_links, bx.shape[0]))
    fixed = box_poses is None
    if fixed:
        poses = np.zeros((1, max(bx.shape[0], 1), 3, 4))
    else:
        poses = np.ascontiguousarray(np.asarray(box_poses, dtype=np.float64))
        if poses.shape != (n, bx.shape[0], 3, 4):
            raise ValueError(f"box_poses: expected ({n}, {bx.shape[0]}, 3, 4), got {poses.shape}")
    collide = np.empty(n, dtype=np.bool_)
    clear = np.empty(n)
    pair = np.empty(n, dtype=np.int64)
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        with numba.parallel_chunksize(1) if n > 8 * _BLOCK else contextlib.nullcontext():
            _check_kernel(segs, r, cp, bp, bx, poses, fixed, collide, clear, pair)
    finally:
        numba.set_num_threads(old)
    return CapsuleResult(collide, clear, pair)


def paper_cell_inputs(model, q):
    """The paper's cell (a :class:`kinematics.model.CellModel`) as capsule lists for
    :func:`check_capsules`: (segments, radii, cap_pairs, box_pairs, boxes, box_poses), pairs in
    the model's order (capsule pairs, then box pairs), box 0 the turntable (axis-aligned in
    frame 1, its pose from φ by :func:`kinematics.tripod.to_frame0`), then the obstacles.
    Also returns the model pair index of every pair of the list, (P + Q,)."""
    from . import model as M
    from .interference import link_segments, validate_configurations
    from .tripod import to_frame0

    q = validate_configurations(q)
    segs = link_segments(model, q)
    radii = model.radii[: M.N_LINKS].copy()
    kind = model.pair_kind
    caps = np.flatnonzero(kind == M.KIND_CAPSULE)
    boxes_idx = np.flatnonzero(kind != M.KIND_CAPSULE)
    cap_pairs = model.pairs[caps]
    box_pairs = np.stack([model.pairs[boxes_idx, 0], model.pairs[boxes_idx, 1] - M.TURNTABLE], 1)
    g = model.geom
    tt = list(g[M.G_TT_LO : M.G_TT_LO + 3]) + list(g[M.G_TT_HI : M.G_TT_HI + 3])
    boxes = np.array([tt] + [list(o) for o in model.obstacles], dtype=np.float64)
    n = q.shape[0]
    poses = np.zeros((n, boxes.shape[0], 3, 4))
    poses[:, 1:, :, :3] = np.eye(3)
    c, s = np.cos(q[:, 3]), np.sin(q[:, 3])
    zero = np.zeros(n)
    t = np.stack(to_frame0((zero, zero, zero), c, s, g[M.G_X0], g[M.G_Y0]), axis=1)
    poses[:, 0, :, 3] = t
    for k, e in enumerate(np.eye(3)):
        col = np.stack(to_frame0((zero + e[0], zero + e[1], zero + e[2]), c, s, g[M.G_X0],
                                 g[M.G_Y0]), axis=1)  # fmt: skip
        poses[:, 0, :, k] = col - t
    order = np.concatenate([caps, boxes_idx])
    return segs, radii, cap_pairs, box_pairs, boxes, poses, order
