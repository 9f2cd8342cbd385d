"""Data-driven interference check over capsule lists (any cell, any robot kinds).

Input per configuration: the capsule axis segments of every link (what
:meth:`kinematics.robots.RobotKind.link_segments` gives, moved into the cell frame) and the
poses of the boxes (oriented boxes: lo/hi in the box's own frame; fixed boxes need no
pose). The pair lists come from :func:`kinematics.pairs.derive_pairs`. Per configuration
the kernel returns whether any pair collides (clearance ≤ 0), the minimum clearance
(segment distance minus radii) and the pair attaining it (any of them at a tie) — pairs
are numbered capsule pairs first, then box pairs. Distances are the exact ones of
:mod:`kinematics.segments` (:func:`~kinematics.segments.closest_parameters`,
:func:`~kinematics.segments.segment_box`, the functions the fused kernel of
:mod:`kinematics.interference` inlines); a box pair is computed in the box's frame (the
segment moved by the inverse pose).

Layout is that of the fused kernel (chunks of 64 configurations that LLVM vectorises,
radius-sum classes, FMA contraction only); pruning goes further: lead pairs first, then a
ball bound per chunk for the other capsule pairs (:func:`pair_chunk`, :func:`plan_pairs`),
exact — the results are those of computing every pair. ``bench/interference.py`` measures
both kernels on the paper's cell in one run.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from .segments import closest_parameters, inverse_or_zero, segment_box, segment_distances

_CHUNK = 64  # configurations per vectorised chunk
_BLOCKS = 64  # parallel work items (≥ threads, for load balance)
#: [m] slack on the pruning bounds of :func:`pair_chunk` (covers their rounding)
PRUNE_MARGIN = 1e-9
#: largest |R Rᵀ - I| of a mount or box pose accepted as a rotation (rtol 0)
ROTATION_TOL = 1e-12
#: What :func:`pair_chunk` does with a capsule pair (its ``plan``, from :func:`plan_pairs`):
#: test its ball bound and compute it only if needed; compute it first (a lead pair);
#: compute it without a test (needed in most chunks, so the test would cost more).
PLAN_TEST, PLAN_LEAD, PLAN_ALWAYS = 0, 1, 2
LEAD_PAIRS = 8  # lead pairs at most
PLAN_SAMPLE = 4096  # configurations a plan is made from
PLAN_MIN_N = 8 * PLAN_SAMPLE  # check_capsules makes a plan for N >= this (else all PLAN_ALWAYS)
ALWAYS_ABOVE = 0.6  # a pair needed in more than this share of chunks is PLAN_ALWAYS


@njit(cache=True, error_model="numpy", inline="always")
def _to_box(bp, kb, i, x, y, z):
    """Point (x, y, z) of the cell frame in the frame of box kb in lane i, its pose
    bp[kb, :, i] a 12-tuple (R row-major, t): Rᵀ(p - t)."""
    dx = x - bp[kb, 9, i]
    dy = y - bp[kb, 10, i]
    dz = z - bp[kb, 11, i]
    return (
        bp[kb, 0, i] * dx + bp[kb, 3, i] * dy + bp[kb, 6, i] * dz,
        bp[kb, 1, i] * dx + bp[kb, 4, i] * dy + bp[kb, 7, i] * dz,
        bp[kb, 2, i] * dx + bp[kb, 5, i] * dy + bp[kb, 8, i] * dz,
    )


@njit(cache=True, error_model="numpy", parallel=True)
def _check_kernel(
    segs, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, poses, moving,
    collide, mask, clear, pair,
):  # fmt: skip
    """Blocks of chunks in parallel (numba prange), see :func:`_check_block`."""
    n_chunks = (segs.shape[0] + _CHUNK - 1) // _CHUNK
    n_blocks = min(n_chunks, _BLOCKS)
    for blk in prange(n_blocks):
        _check_block(
            segs, (n_chunks * blk) // n_blocks, (n_chunks * (blk + 1)) // n_blocks, radii,
            cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, poses, moving, collide,
            mask, clear, pair,
        )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _check_block(
    segs, c0, c1, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, poses,
    moving, collide, mask, clear, pair,
):  # fmt: skip
    """Chunks c0..c1-1 of _CHUNK configurations (a short last chunk padded with copies of
    its last row): segment origins and directions and the box poses transposed into
    scratch, then :func:`pair_chunk`."""
    n = segs.shape[0]
    n_links = segs.shape[1]
    n_cls = class_rsum.shape[0]
    n_box = boxes.shape[0]
    words = mask.shape[1]
    P = np.empty((n_links, 3, _CHUNK))
    D = np.empty((n_links, 3, _CHUNK))
    A = np.empty((n_links, _CHUNK))
    IA = np.empty((n_links, _CHUNK))
    BP = np.empty((max(n_box, 1), 12, _CHUNK))
    Q = np.empty((6, _CHUNK))
    bd2 = np.empty((n_cls, _CHUNK))
    bp2 = np.empty((n_cls, _CHUNK), dtype=np.int64)
    best = np.empty(_CHUNK)
    bestp = np.empty(_CHUNK, dtype=np.int64)
    msk = np.empty((words, _CHUNK), dtype=np.uint64)
    H = np.empty((n_links, _CHUNK))
    M = np.empty((n_links, 3, _CHUNK))
    LIM = np.empty(_CHUNK)
    BW = np.empty((max(n_box, 1), 6, _CHUNK))
    for c in range(c0, c1):
        i0 = c * _CHUNK
        m = min(_CHUNK, n - i0)
        for L in range(n_links):
            for i in range(_CHUNK):
                row = i0 + min(i, m - 1)
                for j in range(3):
                    P[L, j, i] = segs[row, L, 0, j]
                    D[L, j, i] = segs[row, L, 1, j] - segs[row, L, 0, j]
            for i in range(_CHUNK):
                aa = D[L, 0, i] * D[L, 0, i] + D[L, 1, i] * D[L, 1, i] + D[L, 2, i] * D[L, 2, i]
                A[L, i] = aa
                IA[L, i] = inverse_or_zero(aa)
        for kb in range(n_box):
            if moving[kb]:
                for i in range(_CHUNK):
                    row = i0 + min(i, m - 1)
                    for j in range(3):
                        for e in range(3):
                            BP[kb, 3 * j + e, i] = poses[row, kb, j, e]
                        BP[kb, 9 + j, i] = poses[row, kb, j, 3]
        pair_chunk(
            P, D, A, IA, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, BP,
            moving, Q, bd2, bp2, best, bestp, msk, H, M, LIM, BW,
        )  # fmt: skip
        store_chunk(i0, m, msk, best, bestp, collide, mask, clear, pair)


@njit(cache=True, error_model="numpy", inline="always")
def store_chunk(i0, m, msk, best, bestp, collide, mask, clear, pair):
    """The first m lanes of a chunk's results (:func:`pair_chunk`) into rows i0.. of the
    outputs collide (N,), mask (N, W), clear (N,), pair (N,)."""
    for i in range(m):
        hit = False
        for w in range(mask.shape[1]):
            mask[i0 + i, w] = msk[w, i]
            hit = hit or msk[w, i] != 0
        collide[i0 + i] = hit
        clear[i0 + i] = best[i]
        pair[i0 + i] = bestp[i]


@njit(cache=True, error_model="numpy", inline="always")
def _pair_d2(P, D, A, IA, la, lb, out):
    """Squared distance between the segments of links la and lb in every lane into out (C,)
    (:func:`~kinematics.segments.closest_parameters`)."""
    for i in range(_CHUNK):
        rx = P[la, 0, i] - P[lb, 0, i]
        ry = P[la, 1, i] - P[lb, 1, i]
        rz = P[la, 2, i] - P[lb, 2, i]
        d1x = D[la, 0, i]
        d1y = D[la, 1, i]
        d1z = D[la, 2, i]
        d2x = D[lb, 0, i]
        d2y = D[lb, 1, i]
        d2z = D[lb, 2, i]
        s, t = closest_parameters(
            rx, ry, rz, d1x, d1y, d1z, d2x, d2y, d2z, A[la, i], A[lb, i], IA[la, i], IA[lb, i]
        )
        ex = rx + s * d1x - t * d2x
        ey = ry + s * d1y - t * d2y
        ez = rz + s * d1z - t * d2z
        out[i] = ex * ex + ey * ey + ez * ez


@njit(cache=True, error_model="numpy", inline="always")
def _record(d2s, p, k, r2, bd2, bp2, msk):
    """Pair p (radius class k, radii sum² r2) at squared distances d2s (C,) into the
    per-class minima bd2, bp2 (the lower pair index at a tie) and the mask msk."""
    w = p >> 6
    bit = np.uint64(1) << np.uint64(p & 63)
    for i in range(_CHUNK):
        d2 = d2s[i]
        better = d2 < bd2[k, i] or (d2 == bd2[k, i] and p < bp2[k, i])
        bd2[k, i] = d2 if better else bd2[k, i]
        bp2[k, i] = p if better else bp2[k, i]
        msk[w, i] = (msk[w, i] | bit) if d2 <= r2 else msk[w, i]


@njit(cache=True, error_model="numpy", inline="always")
def pair_chunk(
    P, D, A, IA, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, BP, moving,
    Q, bd2, bp2, best, bestp, msk, H, M, LIM, BW,
):  # fmt: skip
    """Every checked pair of one chunk of _CHUNK configurations (lanes), the pair loop of
    the fused kernel of :mod:`kinematics.interference` over capsule lists; shared by
    :func:`check_capsules` and the fused any-cell kernel of :mod:`kinematics.cell_kernel`
    (inlined into both, so LLVM sees the scratch arrays as unaliased and vectorises).

    In: P, D (L, 3, C) segment origins and directions [m] (cell frame), A, IA (L, C) |D|²
    and its inverse (0 for a point), radii (L,), cap_pairs (P, 2), pclass (P,) radius-sum
    class of each capsule pair, class_rsum (n_cls,), plan (P,) int8 (PLAN_TEST,
    PLAN_LEAD, PLAN_ALWAYS; :func:`plan_pairs`), box_pairs (Q, 2) (link, box), boxes
    (K, 6) lo, hi in the box's frame, BP (K, 12, C) the pose of each moving box (R
    row-major, t; unused for a box with moving[k] False: axis-aligned in the cell frame).
    Scratch: Q (6, C), bd2, bp2 (n_cls, C), H (L, C), M (L, 3, C), LIM (C,), BW (K, 6,
    C). Out: best (C,) minimum clearance, bestp (C,) its pair (capsule pairs first, then
    box pairs; at a tie the lowest index of the lowest radius class), msk (W, C) bit p of
    word p // 64 set when pair p collides (clearance <= 0).

    Pruning, exact (the outputs are those of computing every pair, bit for bit): the lead
    pairs are computed first; their clearances give per lane LIM = max(their minimum, 0)
    + PRUNE_MARGIN, at least the minimum clearance and positive. Each link's capsule lies
    in the ball about its segment's midpoint M of radius H = |D|/2 + r; a PLAN_TEST pair
    whose ball bound |M_a - M_b| - H_a - H_b exceeds LIM in every lane of the chunk can
    neither collide nor be the minimum there and is skipped. The others get their squared
    distance exactly (one square root per radius-sum class at the end). A box pair is
    skipped when the gap between the segment's bounding box and the box's bounding box in
    the cell frame (for a moving box, then again in its own frame) exceeds the radius plus
    max(exact minimum, 0) + PRUNE_MARGIN in every lane. PRUNE_MARGIN (1 nm) covers the
    rounding of the bounds. No lead pair: no capsule pair is skipped.
    """
    n_cls = class_rsum.shape[0]
    n_cap = cap_pairs.shape[0]
    n_links = H.shape[0]
    bd2[:, :] = np.inf
    bp2[:, :] = -1
    msk[:, :] = 0
    n_lead = 0
    for i in range(_CHUNK):
        LIM[i] = np.inf
    for p in range(n_cap):
        if plan[p] != PLAN_LEAD:
            continue
        n_lead += 1
        la = cap_pairs[p, 0]
        lb = cap_pairs[p, 1]
        k = pclass[p]
        rsum = class_rsum[k]
        _pair_d2(P, D, A, IA, la, lb, Q[0])
        _record(Q[0], p, k, rsum * rsum, bd2, bp2, msk)
        for i in range(_CHUNK):
            LIM[i] = min(LIM[i], math.sqrt(Q[0, i]) - rsum)
    for i in range(_CHUNK):
        LIM[i] = max(LIM[i], 0.0) + PRUNE_MARGIN
    if n_lead > 0:  # from D itself (A may hold a rigid link's nominal length)
        for L in range(n_links):
            for i in range(_CHUNK):
                dx, dy, dz = D[L, 0, i], D[L, 1, i], D[L, 2, i]
                H[L, i] = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz) + radii[L]
                M[L, 0, i] = P[L, 0, i] + 0.5 * dx
                M[L, 1, i] = P[L, 1, i] + 0.5 * dy
                M[L, 2, i] = P[L, 2, i] + 0.5 * dz
    for p in range(n_cap):
        code = plan[p]
        if code == PLAN_LEAD:
            continue
        la = cap_pairs[p, 0]
        lb = cap_pairs[p, 1]
        k = pclass[p]
        rsum = class_rsum[k]
        if code == PLAN_TEST and n_lead > 0:
            needed = 0
            for i in range(_CHUNK):
                cx = M[la, 0, i] - M[lb, 0, i]
                cy = M[la, 1, i] - M[lb, 1, i]
                cz = M[la, 2, i] - M[lb, 2, i]
                reach = H[la, i] + H[lb, i] + LIM[i]
                needed += 1 if cx * cx + cy * cy + cz * cz <= reach * reach else 0
            if needed == 0:
                continue
        _pair_d2(P, D, A, IA, la, lb, Q[0])
        _record(Q[0], p, k, rsum * rsum, bd2, bp2, msk)
    for i in range(_CHUNK):
        best[i] = np.inf
        bestp[i] = -1
    for k in range(n_cls):
        rs = class_rsum[k]
        for i in range(_CHUNK):
            cl = math.sqrt(bd2[k, i]) - rs
            better = cl < best[i]
            best[i] = cl if better else best[i]
            bestp[i] = bp2[k, i] if better else bestp[i]
    if box_pairs.shape[0] == 0:
        return
    for kb in range(boxes.shape[0]):  # every box's bounding box in the cell frame, per lane
        if moving[kb]:
            mx = 0.5 * (boxes[kb, 0] + boxes[kb, 3])
            my = 0.5 * (boxes[kb, 1] + boxes[kb, 4])
            mz = 0.5 * (boxes[kb, 2] + boxes[kb, 5])
            hx = 0.5 * (boxes[kb, 3] - boxes[kb, 0])
            hy = 0.5 * (boxes[kb, 4] - boxes[kb, 1])
            hz = 0.5 * (boxes[kb, 5] - boxes[kb, 2])
            for j in range(3):
                for i in range(_CHUNK):
                    r0 = BP[kb, 3 * j, i]
                    r1 = BP[kb, 3 * j + 1, i]
                    r2 = BP[kb, 3 * j + 2, i]
                    c = r0 * mx + r1 * my + r2 * mz + BP[kb, 9 + j, i]
                    h = abs(r0) * hx + abs(r1) * hy + abs(r2) * hz
                    BW[kb, j, i] = c - h
                    BW[kb, 3 + j, i] = c + h
        else:
            for j in range(6):
                for i in range(_CHUNK):
                    BW[kb, j, i] = boxes[kb, j]
    for p in range(box_pairs.shape[0]):
        la = box_pairs[p, 0]
        kb = box_pairs[p, 1]
        ra = radii[la]
        needed = 0
        for i in range(_CHUNK):
            gx = _gap(P[la, 0, i], P[la, 0, i] + D[la, 0, i], BW[kb, 0, i], BW[kb, 3, i])
            gy = _gap(P[la, 1, i], P[la, 1, i] + D[la, 1, i], BW[kb, 1, i], BW[kb, 4, i])
            gz = _gap(P[la, 2, i], P[la, 2, i] + D[la, 2, i], BW[kb, 2, i], BW[kb, 5, i])
            lim = max(best[i], 0.0) + ra + PRUNE_MARGIN
            needed += 1 if gx * gx + gy * gy + gz * gz <= lim * lim else 0
        if needed == 0:
            continue
        lo = (boxes[kb, 0], boxes[kb, 1], boxes[kb, 2])
        hi = (boxes[kb, 3], boxes[kb, 4], boxes[kb, 5])
        pp = n_cap + p
        if moving[kb]:
            for i in range(_CHUNK):
                x0, y0, z0 = P[la, 0, i], P[la, 1, i], P[la, 2, i]
                x1, y1, z1 = x0 + D[la, 0, i], y0 + D[la, 1, i], z0 + D[la, 2, i]
                Q[0, i], Q[1, i], Q[2, i] = _to_box(BP, kb, i, x0, y0, z0)
                Q[3, i], Q[4, i], Q[5, i] = _to_box(BP, kb, i, x1, y1, z1)
            needed = 0  # again in the box's own frame (tighter)
            for i in range(_CHUNK):
                gx = _gap(Q[0, i], Q[3, i], lo[0], hi[0])
                gy = _gap(Q[1, i], Q[4, i], lo[1], hi[1])
                gz = _gap(Q[2, i], Q[5, i], lo[2], hi[2])
                lim = max(best[i], 0.0) + ra + PRUNE_MARGIN
                needed += 1 if gx * gx + gy * gy + gz * gz <= lim * lim else 0
            if needed == 0:
                continue
        else:
            for i in range(_CHUNK):
                Q[0, i], Q[1, i], Q[2, i] = P[la, 0, i], P[la, 1, i], P[la, 2, i]
                Q[3, i] = P[la, 0, i] + D[la, 0, i]
                Q[4, i] = P[la, 1, i] + D[la, 1, i]
                Q[5, i] = P[la, 2, i] + D[la, 2, i]
        w = pp >> 6
        bit = np.uint64(1) << np.uint64(pp & 63)
        for i in range(_CHUNK):
            d, _ = segment_box((Q[0, i], Q[1, i], Q[2, i]), (Q[3, i], Q[4, i], Q[5, i]), lo, hi)
            cl = d - ra
            better = cl < best[i]
            best[i] = cl if better else best[i]
            bestp[i] = pp if better else bestp[i]
            msk[w, i] = (msk[w, i] | bit) if cl <= 0.0 else msk[w, i]


@njit(cache=True, error_model="numpy", inline="always")
def _gap(a, b, lo, hi):
    """Gap between the interval spanned by a, b and [lo, hi] (0 if they overlap)."""
    return max(max(lo - max(a, b), min(a, b) - hi), 0.0)


@dataclass(frozen=True)
class CapsuleResult:
    """Per-configuration verdicts: collide (N,), minimum clearance (N,) [m], its pair index
    (N,) (capsule pairs first, then box pairs) and the colliding pairs as a bit mask (N, W)
    uint64 (bit p of word p // 64: :func:`kinematics.interference.mask_bits`)."""

    collide: np.ndarray
    clearance: np.ndarray
    min_pair: np.ndarray
    mask: np.ndarray

    def colliding_pairs(self, i: int) -> list[int]:
        """Pair indices colliding in configuration i."""
        from .interference import mask_bits

        return mask_bits(self.mask[i])


def _index_pairs(name: str, a, n_cols: int, limits: tuple[int, int]) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1, n_cols))
    for col, lim in enumerate(limits):
        if arr.size and (arr[:, col].min() < 0 or arr[:, col].max() >= lim):
            raise ValueError(f"{name}: column {col} must index 0..{lim - 1}")
    return arr


def check_capsules(
    segments, radii, cap_pairs, box_pairs=(), boxes=(), box_poses=None, *, threads=None, plan=None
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
        plan: (P,) int8, what :func:`pair_chunk` does with each capsule pair (speed only:
            the results are the same); None: :func:`plan_pairs` of PLAN_SAMPLE of the
            configurations when N >= PLAN_MIN_N, else every pair PLAN_ALWAYS.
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
    moving = np.full(bx.shape[0], box_poses is not None)
    if box_poses is None:
        poses = np.zeros((1, max(bx.shape[0], 1), 3, 4))
    else:
        poses = np.ascontiguousarray(np.asarray(box_poses, dtype=np.float64))
        if poses.shape != (n, bx.shape[0], 3, 4):
            raise ValueError(f"box_poses: expected ({n}, {bx.shape[0]}, 3, 4), got {poses.shape}")
        if not np.isfinite(poses).all():
            raise ValueError("box_poses: contain NaN or infinite values")
        err, det = rotation_error(poses[..., :3])
        if poses.size and (err.max() > ROTATION_TOL or det.min() <= 0):
            raise ValueError(f"box_poses: not rotations (|R Rᵀ - I| up to {err.max():.2g}, "
                             f"allowed {ROTATION_TOL:g}; det > 0)")  # fmt: skip
    rsum, pclass = radius_classes(r, cp)
    if plan is None:
        plan = np.full(cp.shape[0], PLAN_ALWAYS, dtype=np.int8)
        if n >= PLAN_MIN_N and cp.shape[0]:
            head = segs[:: n // PLAN_SAMPLE][:PLAN_SAMPLE]
            plan = plan_pairs(head, r, cp, _capsule_clearances(head, r, cp))
    plan = np.ascontiguousarray(plan, dtype=np.int8)
    if plan.shape != (cp.shape[0],) or not np.isin(plan, (0, 1, 2)).all():
        raise ValueError(f"plan: expected ({cp.shape[0]},) values in 0, 1, 2")
    collide = np.empty(n, dtype=np.bool_)
    mask = np.empty((n, mask_words(cp.shape[0] + bp.shape[0])), dtype=np.uint64)
    clear = np.empty(n)
    pair = np.empty(n, dtype=np.int64)
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        dynamic = n > 4 * _CHUNK * numba.get_num_threads()
        with numba.parallel_chunksize(1) if dynamic else contextlib.nullcontext():
            _check_kernel(
                segs, r, cp, pclass, rsum, plan, bp, bx, poses, moving, collide, mask, clear,
                pair,
            )  # fmt: skip
    finally:
        numba.set_num_threads(old)
    return CapsuleResult(collide, clear, pair, mask)


def plan_pairs(segments, radii, cap_pairs, clear) -> np.ndarray:
    """(P,) int8 plan of :func:`pair_chunk` from sample configurations: segments (N, L, 2, 3)
    [m] and the capsule pairs' clearances clear (N, P) [m]. Lead pairs: the (at most
    LEAD_PAIRS) most frequent nearest pairs. Each other pair: PLAN_ALWAYS when its ball
    bound does not exceed the lead pairs' LIM in some lane of more than ALWAYS_ABOVE of
    the sample's chunks of _CHUNK, else PLAN_TEST. Speed only: the kernel's results do
    not depend on the plan."""
    segs = np.asarray(segments, dtype=np.float64)
    cl = np.asarray(clear, dtype=np.float64)
    cp = np.asarray(cap_pairs, dtype=np.int64).reshape(-1, 2)
    n_cap = cp.shape[0]
    counts = np.bincount(np.argmin(cl, axis=1), minlength=n_cap)
    order = np.argsort(-counts, kind="stable")[:LEAD_PAIRS]
    lead = np.zeros(n_cap, dtype=np.bool_)
    lead[order[counts[order] > 0]] = True
    plan = np.where(lead, PLAN_LEAD, PLAN_TEST).astype(np.int8)
    n_chunks = segs.shape[0] // _CHUNK
    if n_chunks == 0:
        return plan
    lim = np.maximum(cl[:, lead].min(axis=1), 0.0)
    mid = segs.mean(axis=2)
    h = 0.5 * np.linalg.norm(segs[:, :, 1] - segs[:, :, 0], axis=2) + radii
    bound = (
        np.linalg.norm(mid[:, cp[:, 0]] - mid[:, cp[:, 1]], axis=2)
        - h[:, cp[:, 0]]
        - h[:, cp[:, 1]]
    )
    need = (bound <= lim[:, None])[: n_chunks * _CHUNK].reshape(n_chunks, _CHUNK, n_cap)
    share = need.any(axis=1).mean(axis=0)
    plan[(~lead) & (share > ALWAYS_ABOVE)] = PLAN_ALWAYS
    return plan


def _capsule_clearances(segs: np.ndarray, radii: np.ndarray, cap_pairs: np.ndarray) -> np.ndarray:
    """Every capsule pair's clearance (N, P) [m] (:func:`kinematics.segments.segment_distances`)."""
    a, b = cap_pairs[:, 0], cap_pairs[:, 1]
    n, n_cap = segs.shape[0], cap_pairs.shape[0]
    d, _, _ = segment_distances(*(x.reshape(n * n_cap, 3) for x in (
        segs[:, a, 0], segs[:, a, 1], segs[:, b, 0], segs[:, b, 1])))  # fmt: skip
    return d.reshape(n, n_cap) - radii[a] - radii[b]


def rotation_error(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max |R Rᵀ - I| (...,), det R (...,)) of rotation matrices r (..., 3, 3). The pruning
    bounds of :func:`pair_chunk` hold for rotations; mounts and box poses within
    ROTATION_TOL of one change them by far less than PRUNE_MARGIN."""
    r = np.asarray(r, dtype=np.float64)
    err = np.abs(r @ np.swapaxes(r, -1, -2) - np.eye(3)).max(axis=(-1, -2))
    return err, np.linalg.det(r)


def mask_words(n_pairs: int) -> int:
    """64-bit words of a pair mask for n_pairs pairs (at least one)."""
    return max(1, (n_pairs + 63) // 64)


def radius_classes(radii: np.ndarray, cap_pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(class_rsum (n_cls,), pclass (P,)): the distinct radius sums of the capsule pairs and
    each pair's class (the kernels take one square root per class)."""
    rsum, pclass = np.unique(radii[cap_pairs[:, 0]] + radii[cap_pairs[:, 1]], return_inverse=True)
    return (
        np.ascontiguousarray(rsum, dtype=np.float64),
        np.ascontiguousarray(pclass.reshape(-1), dtype=np.int64),
    )


def paper_cell_inputs(model, q):
    """The paper's cell (a :class:`kinematics.model.CellModel`) as capsule lists for
    :func:`check_capsules`: (segments, radii, cap_pairs, box_pairs, boxes, box_poses), pairs in
    the model's order (capsule pairs, then box pairs), box 0 the turntable (axis-aligned in
    frame 1, its pose from φ by :func:`kinematics.tripod.to_frame0`), then the obstacles.
    Also returns the model pair index of every pair of the list, (P + Q,)."""
    from . import model as M
    from .interference import link_segments, validate_configurations
    from .robots.tripod import frame1_poses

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
    poses[:, 0] = frame1_poses(q[:, 3], g[M.G_X0], g[M.G_Y0])
    order = np.concatenate([caps, boxes_idx])
    return segs, radii, cap_pairs, box_pairs, boxes, poses, order
