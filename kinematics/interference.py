"""Batched link-interference check (paper Sections 4 and 8, problem 1).

For N configurations q (N, 10) (:data:`kinematics.params.Q_FIELDS`, SI) the kernel gives,
per configuration: whether any checked pair collides (clearance ≤ 0, eq. 33/35: the
capsules touch or overlap), the set of colliding pairs (bit mask), the minimum clearance
and the pair that attains it.

Clearance [m]: for two capsules, the distance between their axes minus both radii; for a
link against a box (turntable, obstacle), the distance from the link's axis to the box
minus its radius. Positive values are true gaps. Negative values say *that* bodies
overlap, not how deeply: it is not a penetration depth. For two capsules it is minus
their overlap along the line through the axes' closest points (−(r_a + r_b) once the axes
cross); for a link against a box it stops at −radius as soon as the axis touches or
enters the box, however deep the link lies in it.

Exactness with pruning: every capsule pair is computed exactly (:mod:`kinematics.segments`;
on random configurations a bound costs about as much as the exact vectorised distance).
A box pair (a link against the turntable or an obstacle) is skipped for a chunk of
configurations only when the gap between the link's bounding box and the box proves, in
every configuration of the chunk, that it can neither collide nor be the minimum.

Floating point: the batched kernel lets LLVM fuse a·b + c into one FMA (numba's
``fastmath={"contract"}``, no other fast-math flag): that changes results by an ulp, never
their meaning; the one-configuration kernels (closest points) are not fused. Numba lets a
callee inherit its caller's fastmath flags and then shares that compiled version with
every other caller, so the functions it calls that are not IR-inlined
(:mod:`kinematics.tripod`, :mod:`kinematics.serial`, :mod:`kinematics.segments`,
:mod:`kinematics.sincos`) set ``fastmath=False`` explicitly: only this file's inlined
loops are fused, and the coverings' results do not depend on which kernel was compiled
first. Links of constant length (everything but the legs) use their squared length from
the parameters. The block kernel asks LLVM for 512-bit vectors (:func:`_prefer_wide_vectors`;
AVX-512 CPUs only, ~17 % faster here, results bit-identical) and its blocks are scheduled
dynamically over the threads.

Everything is computed in the tripod's frame 1, where the turntable is axis-aligned: the
four serial points are moved into it (cheaper than moving the eight tripod points out);
obstacle boxes are axis-aligned in frame 0, so obstacle pairs use frame-0 copies.
"""

from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import dataclass

import numba
import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from . import model as M
from .params import N_Q, Q_FIELDS
from .segments import (
    closest_parameters,
    inverse_or_zero,
    segment_box,
    segment_segment,
)
from .serial import arm_angle, place_planar, planar_points_from_sincos
from .sincos import sincos
from .tripod import to_frame0, to_frame1, tripod_points_from_sincos

log = logging.getLogger(__name__)

_CHUNK = 64  # configurations per vectorised chunk
_BLOCKS = 64  # parallel work items (≥ threads, for load balance)


class _WideVectorAttributes(ir.FunctionAttributes):
    """Function attributes plus LLVM's ``"prefer-vector-width"="512"``."""

    def __bool__(self):
        return True

    def _to_list(self, *args, **kwargs):  # any llvmlite signature
        return super()._to_list(*args, **kwargs) + ['"prefer-vector-width"="512"']


@intrinsic
def _prefer_wide_vectors(typingctx):
    """Ask LLVM to vectorise the calling function with 512-bit vectors where the CPU has
    them (AVX-512; elsewhere the attribute is ignored). LLVM's x86 default prefers 256-bit
    vectors even on AVX-512 CPUs; clang's ``-mprefer-vector-width=512`` sets this same
    per-function attribute. Only vector width changes: no reassociation, so results are
    identical."""

    def codegen(context, builder, sig, args):
        attrs = builder.function.attributes
        if isinstance(attrs, ir.FunctionAttributes):  # llvmlite's IR text carries it
            attrs.__class__ = _WideVectorAttributes
        else:  # pragma: no cover - other llvmlite versions: only speed is lost
            log.debug("llvmlite FunctionAttributes changed: default vector width")
        return context.get_dummy_value()

    return types.none(), codegen


@njit(cache=True, error_model="numpy", inline="always")
def _pt(a, k):
    return (a[k, 0], a[k, 1], a[k, 2])


@njit(cache=True, error_model="numpy")
def _pair_exact(p, pairs, kind, ends, pts1, pts0, radii, g, obst):
    """Exact clearance of pair p: (clearance, s, t) — t unused for boxes."""
    a = pairs[p, 0]
    b = pairs[p, 1]
    k = kind[p]
    if k == M.KIND_CAPSULE:
        d, s, t = segment_segment(
            _pt(pts1, ends[a, 0]), _pt(pts1, ends[a, 1]),
            _pt(pts1, ends[b, 0]), _pt(pts1, ends[b, 1]),
        )  # fmt: skip
        return d - radii[a] - radii[b], s, t
    # one inlined segment_box for both box kinds (it dominates the compile time)
    if k == M.KIND_TURNTABLE:  # the turntable is axis-aligned in frame 1
        pa = pts1
        lo = (g[M.G_TT_LO], g[M.G_TT_LO + 1], g[M.G_TT_LO + 2])
        hi = (g[M.G_TT_HI], g[M.G_TT_HI + 1], g[M.G_TT_HI + 2])
    else:  # obstacles are axis-aligned in frame 0
        pa = pts0
        j = b - M.TURNTABLE - 1
        lo = (obst[j, 0], obst[j, 1], obst[j, 2])
        hi = (obst[j, 3], obst[j, 4], obst[j, 5])
    d, s = segment_box(_pt(pa, ends[a, 0]), _pt(pa, ends[a, 1]), lo, hi)
    return d - radii[a], s, 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _gap(a, b, lo, hi):
    """Gap between the interval spanned by a, b and [lo, hi] (0 if they overlap)."""
    return max(max(lo - max(a, b), min(a, b) - hi), 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def _segment_box_gap(x0, y0, z0, x1, y1, z1, lo, hi):
    """Squared distance between the bounding box of a segment and the box [lo, hi]: a
    lower bound of the squared segment–box distance."""
    gx = _gap(x0, x1, lo[0], hi[0])
    gy = _gap(y0, y1, lo[1], hi[1])
    gz = _gap(z0, z1, lo[2], hi[2])
    return gx * gx + gy * gy + gz * gz


@njit(cache=True, error_model="numpy", inline="always")
def _put(P, k, i, p):
    P[k, 0, i] = p[0]
    P[k, 1, i] = p[1]
    P[k, 2, i] = p[2]


@njit(cache=True, error_model="numpy", inline="always")
def _put_sincos(sc, k, i, x):
    sn, cs = sincos(x)
    sc[0, k, i] = sn
    sc[1, k, i] = cs


@njit(cache=True, error_model="numpy", inline="always")
def _chunk_points(q, i0, m, g, sc, P, P0, need0):
    """Joint points of configurations i0..i0+m-1 into P (12, 3, C) (frame 1) and, if
    need0, P0 (frame 0). sc (2, 7, C) receives sin/cos of ψ, θ, φ, the arm angle, θ1, θ1+θ2,
    θ1+θ2+θ3 (vectorised, :func:`kinematics.sincos.sincos`). Written without loops over
    tuples so that LLVM vectorises over the configurations."""
    # a view starting at row 0: loop indices are then provably >= 0, so numba's
    # negative-index wraparound folds away and LLVM vectorises the loops
    qc = q[i0 : i0 + m]
    off = g[M.G_OFF]
    lsign = g[M.G_LSIGN]
    for i in range(m):
        row = i
        t12 = qc[row, 4] + qc[row, 5]
        _put_sincos(sc, 0, i, qc[row, 1])
        _put_sincos(sc, 1, i, qc[row, 2])
        _put_sincos(sc, 2, i, qc[row, 3])
        _put_sincos(sc, 3, i, arm_angle(qc[row, 9], off, lsign))
        _put_sincos(sc, 4, i, qc[row, 4])
        _put_sincos(sc, 5, i, t12)
        _put_sincos(sc, 6, i, t12 + qc[row, 6])
    r = g[M.G_r]
    R = g[M.G_R]
    h = g[M.G_h]
    x0 = g[M.G_X0]
    y0 = g[M.G_Y0]
    for i in range(m):
        row = i
        tp = tripod_points_from_sincos(
            qc[row, 0], sc[0, 0, i], sc[1, 0, i], sc[0, 1, i], sc[1, 1, i], r, R, h
        )
        sphi = sc[0, 2, i]
        cphi = sc[1, 2, i]
        f = planar_points_from_sincos(
            sc[1, 4, i], sc[0, 4, i], sc[1, 5, i], sc[0, 5, i], sc[1, 6, i], sc[0, 6, i],
            g[M.G_S1], g[M.G_S2], g[M.G_S3],
        )  # fmt: skip
        sp = place_planar(f, qc[row, 7], qc[row, 8], g[M.G_ZA], sc[1, 3, i], sc[0, 3, i])
        _put(P, 0, i, tp[0])
        _put(P, 1, i, tp[1])
        _put(P, 2, i, tp[2])
        _put(P, 3, i, tp[3])
        _put(P, 4, i, tp[4])
        _put(P, 5, i, tp[5])
        _put(P, 6, i, tp[6])
        _put(P, 7, i, tp[7])
        _put(P, 8, i, to_frame1(sp[0], cphi, sphi, x0, y0))
        _put(P, 9, i, to_frame1(sp[1], cphi, sphi, x0, y0))
        _put(P, 10, i, to_frame1(sp[2], cphi, sphi, x0, y0))
        _put(P, 11, i, to_frame1(sp[3], cphi, sphi, x0, y0))
    if need0:  # obstacles are axis-aligned in frame 0
        for i in range(m):
            sphi = sc[0, 2, i]
            cphi = sc[1, 2, i]
            for k in range(12):
                p = to_frame0((P[k, 0, i], P[k, 1, i], P[k, 2, i]), cphi, sphi, x0, y0)
                P0[k, 0, i] = p[0]
                P0[k, 1, i] = p[1]
                P0[k, 2, i] = p[2]


@njit(cache=True, error_model="numpy")
def _pose_points(q, i, g, sc, P, P0):
    """Joint points of configuration i into P / P0 (:func:`_chunk_points` with one column).
    Not inlined: the single-pose kernels (:func:`_detail_kernel`, :func:`_segments_kernel`)
    share one compiled copy, which halves their compile time from an empty cache."""
    _chunk_points(q, i, 1, g, sc, P, P0, True)


@njit(cache=True, error_model="numpy", parallel=True)
def _check_kernel(
    q, g, radii, pairs, kind, pclass, class_rsum, ends, len2, obst, collide, mask, clearance,
    min_pair, nonfinite,
):  # fmt: skip
    """Batched check: blocks of chunks in parallel (numba prange), see :func:`_check_block`.
    nonfinite (n_chunks,) receives, per chunk, how many of its values are NaN or ±inf."""
    n_chunks = (q.shape[0] + _CHUNK - 1) // _CHUNK
    n_blocks = min(n_chunks, _BLOCKS)
    for blk in prange(n_blocks):
        _check_block(
            q, (n_chunks * blk) // n_blocks, (n_chunks * (blk + 1)) // n_blocks, g, radii, pairs,
            kind, pclass, class_rsum, ends, len2, obst, collide, mask, clearance, min_pair,
            nonfinite,
        )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _check_block(
    q, c0, c1, g, radii, pairs, kind, pclass, class_rsum, ends, len2, obst, collide, mask,
    clearance, min_pair, nonfinite,
):  # fmt: skip
    """Chunks c0..c1-1 of _CHUNK configurations. Every stage is a loop over a full chunk
    that LLVM vectorises: sin/cos, joint points, link vectors, each capsule pair exactly
    (squared distance; one square root per radius class at the end), each box pair (skipped
    for the whole chunk when its lower bound proves it can neither collide nor be the
    minimum in any of the chunk's configurations).

    Vectorisation needs (i) scratch allocated here, so LLVM knows it aliases nothing,
    (ii) loops over a constant trip count from index 0 (a short last chunk is padded with
    copies of its last row), so numba's negative-index wraparound folds away.
    """
    _prefer_wide_vectors()
    n = q.shape[0]
    n_pairs = pairs.shape[0]
    n_links = M.N_LINKS
    n_cls = class_rsum.shape[0]
    words = mask.shape[1]
    need0 = obst.shape[0] > 0
    sc = np.empty((2, 7, _CHUNK))
    P = np.empty((12, 3, _CHUNK))
    P0 = np.empty((12, 3, _CHUNK))
    D = np.empty((n_links, 3, _CHUNK))
    A = np.empty((n_links, _CHUNK))
    IA = np.empty((n_links, _CHUNK))
    bd2 = np.empty((n_cls, _CHUNK))
    bp2 = np.empty((n_cls, _CHUNK), dtype=np.int32)
    best = np.empty(_CHUNK)
    bestp = np.empty(_CHUNK, dtype=np.int32)
    msk = np.empty((words, _CHUNK), dtype=np.uint64)
    qb = np.empty((_CHUNK, q.shape[1]))
    for L in range(n_links):  # links of constant length (len2 not NaN)
        A[L, :] = len2[L]
        IA[L, :] = inverse_or_zero(len2[L])
    for c in range(c0, c1):
        i0 = c * _CHUNK
        m = min(_CHUNK, n - i0)
        if m == _CHUNK:
            src = q[i0 : i0 + _CHUNK]
        else:
            for i in range(_CHUNK):
                qb[i, :] = q[i0 + min(i, m - 1), :]
            src = qb
        flat = src.reshape(_CHUNK * N_Q)
        bad = 0
        for k in range(_CHUNK * N_Q):
            bad += 0 if flat[k] - flat[k] == 0.0 else 1  # NaN or ±inf
        nonfinite[c] = bad
        bd2[:, :] = np.inf
        bp2[:, :] = -1
        msk[:, :] = 0
        _chunk_points(src, 0, _CHUNK, g, sc, P, P0, need0)
        for L in range(n_links):
            e0 = ends[L, 0]
            e1 = ends[L, 1]
            for i in range(_CHUNK):
                D[L, 0, i] = P[e1, 0, i] - P[e0, 0, i]
                D[L, 1, i] = P[e1, 1, i] - P[e0, 1, i]
                D[L, 2, i] = P[e1, 2, i] - P[e0, 2, i]
            if len2[L] == len2[L]:
                continue  # constant length: A, IA filled once
            for i in range(_CHUNK):
                aa = D[L, 0, i] * D[L, 0, i] + D[L, 1, i] * D[L, 1, i] + D[L, 2, i] * D[L, 2, i]
                A[L, i] = aa
                IA[L, i] = inverse_or_zero(aa)
        # capsule pairs: exact squared distances
        for p in range(n_pairs):
            if kind[p] != M.KIND_CAPSULE:
                continue
            la = pairs[p, 0]
            lb = pairs[p, 1]
            pa = ends[la, 0]
            pb = ends[lb, 0]
            k = pclass[p]
            r2 = class_rsum[k] * class_rsum[k]
            w = p >> 6
            bit = np.uint64(1) << np.uint64(p & 63)
            pp = np.int32(p)
            for i in range(_CHUNK):
                rx = P[pa, 0, i] - P[pb, 0, i]
                ry = P[pa, 1, i] - P[pb, 1, i]
                rz = P[pa, 2, i] - P[pb, 2, i]
                d1x = D[la, 0, i]
                d1y = D[la, 1, i]
                d1z = D[la, 2, i]
                d2x = D[lb, 0, i]
                d2y = D[lb, 1, i]
                d2z = D[lb, 2, i]
                s, t = closest_parameters(
                    rx, ry, rz, d1x, d1y, d1z, d2x, d2y, d2z, A[la, i], A[lb, i],
                    IA[la, i], IA[lb, i],
                )  # fmt: skip
                ex = rx + s * d1x - t * d2x
                ey = ry + s * d1y - t * d2y
                ez = rz + s * d1z - t * d2z
                d2 = ex * ex + ey * ey + ez * ez
                better = d2 < bd2[k, i]
                bd2[k, i] = d2 if better else bd2[k, i]
                bp2[k, i] = pp if better else bp2[k, i]
                msk[w, i] = (msk[w, i] | bit) if d2 <= r2 else msk[w, i]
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
        # box pairs: prune the whole chunk from a bounding-box bound, else exact
        for p in range(n_pairs):
            kd = kind[p]
            if kd == M.KIND_CAPSULE:
                continue
            la = pairs[p, 0]
            e0 = ends[la, 0]
            e1 = ends[la, 1]
            ra = radii[la]
            if kd == M.KIND_TURNTABLE:
                lo = (g[M.G_TT_LO], g[M.G_TT_LO + 1], g[M.G_TT_LO + 2])
                hi = (g[M.G_TT_HI], g[M.G_TT_HI + 1], g[M.G_TT_HI + 2])
                Q = P
            else:
                j = pairs[p, 1] - M.TURNTABLE - 1
                lo = (obst[j, 0], obst[j, 1], obst[j, 2])
                hi = (obst[j, 3], obst[j, 4], obst[j, 5])
                Q = P0
            needed = 0
            for i in range(_CHUNK):
                lbd = _segment_box_gap(
                    Q[e0, 0, i], Q[e0, 1, i], Q[e0, 2, i], Q[e1, 0, i], Q[e1, 1, i], Q[e1, 2, i],
                    lo, hi,
                )  # fmt: skip
                lim = max(best[i], 0.0) + ra
                needed += 1 if lbd <= lim * lim else 0
            if needed == 0:
                continue
            w = p >> 6
            bit = np.uint64(1) << np.uint64(p & 63)
            pp = np.int32(p)
            for i in range(_CHUNK):
                d, _ = segment_box(
                    (Q[e0, 0, i], Q[e0, 1, i], Q[e0, 2, i]),
                    (Q[e1, 0, i], Q[e1, 1, i], Q[e1, 2, i]),
                    lo,
                    hi,
                )
                cl = d - ra
                better = cl < best[i]
                best[i] = cl if better else best[i]
                bestp[i] = pp if better else bestp[i]
                msk[w, i] = (msk[w, i] | bit) if cl <= 0.0 else msk[w, i]
        for i in range(m):
            row = i0 + i
            hit = False
            for w in range(words):
                mask[row, w] = msk[w, i]
                hit = hit or msk[w, i] != 0
            collide[row] = hit
            clearance[row] = best[i]
            min_pair[row] = bestp[i]


@njit(cache=True, error_model="numpy")
def _detail_kernel(q, g, radii, pairs, kind, ends, obst, clear, closest):
    """All pairs exactly, with closest points in frame 0: clear (N, P), closest (N, P, 2, 3)."""
    sc = np.empty((2, 7, 1))
    P = np.empty((12, 3, 1))
    P0 = np.empty((12, 3, 1))
    c_tt = np.empty(3)
    for i in range(q.shape[0]):
        _pose_points(q, i, g, sc, P, P0)
        pts1 = P[:, :, 0]
        pts0 = P0[:, :, 0]
        sphi = sc[0, 2, 0]
        cphi = sc[1, 2, 0]
        for p in range(pairs.shape[0]):
            cl, s, t = _pair_exact(p, pairs, kind, ends, pts1, pts0, radii, g, obst)
            clear[i, p] = cl
            a = pairs[p, 0]
            b = pairs[p, 1]
            a0 = _pt(pts0, ends[a, 0])
            a1 = _pt(pts0, ends[a, 1])
            for j in range(3):
                closest[i, p, 0, j] = a0[j] + s * (a1[j] - a0[j])
            if kind[p] == M.KIND_CAPSULE:
                b0 = _pt(pts0, ends[b, 0])
                b1 = _pt(pts0, ends[b, 1])
                for j in range(3):
                    closest[i, p, 1, j] = b0[j] + t * (b1[j] - b0[j])
            elif kind[p] == M.KIND_TURNTABLE:
                e0 = _pt(pts1, ends[a, 0])
                e1 = _pt(pts1, ends[a, 1])
                for j in range(3):
                    x = e0[j] + s * (e1[j] - e0[j])
                    c_tt[j] = min(max(x, g[M.G_TT_LO + j]), g[M.G_TT_HI + j])
                w = to_frame0((c_tt[0], c_tt[1], c_tt[2]), cphi, sphi, g[M.G_X0], g[M.G_Y0])
                for j in range(3):
                    closest[i, p, 1, j] = w[j]
            else:
                jj = b - M.TURNTABLE - 1
                for j in range(3):
                    x = closest[i, p, 0, j]
                    closest[i, p, 1, j] = min(max(x, obst[jj, j]), obst[jj, 3 + j])


def _as_configurations(q) -> np.ndarray:
    """(N, 10) contiguous float64 copy/view of q; raises ValueError on a wrong shape."""
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != N_Q:
        raise ValueError(f"configurations: expected shape (N, {N_Q}) with columns {Q_FIELDS}")
    return np.ascontiguousarray(q)


def _raise_first_nonfinite(q: np.ndarray) -> None:
    bad = ~np.isfinite(q)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(
            f"configurations: row {row}, field {Q_FIELDS[col]!r} = {q[row, col]!r} is not finite"
        )


def validate_configurations(q) -> np.ndarray:
    """(N, 10) contiguous float64 copy/view of q; raises ValueError naming the bad field."""
    q = _as_configurations(q)
    _raise_first_nonfinite(q)
    return q


@dataclass(frozen=True)
class BatchResult:
    """Per-configuration interference verdicts (arrays of length N)."""

    collide: np.ndarray  # (N,) bool
    mask: np.ndarray  # (N, W) uint64, bit p of word p//64 set if pair p collides
    clearance: np.ndarray  # (N,) float64 [m], min over pairs of axis distance - radii
    min_pair: np.ndarray  # (N,) int32 index of the pair attaining it

    def colliding_pairs(self, i: int) -> list[int]:
        """Pair indices colliding in configuration i."""
        return mask_bits(self.mask[i])


def mask_bits(words) -> list[int]:
    """Indices of the set bits of a pair mask (words of 64 bits, bit p of word p // 64)."""
    out = []
    for w, word in enumerate(words):
        word = int(word)
        while word:
            b = (word & -word).bit_length() - 1
            out.append(w * 64 + b)
            word &= word - 1
    return out


def check_batch(model: M.CellModel, q, *, threads: int | None = None) -> BatchResult:
    """Interference of N configurations q (N, 10) (SI) in parallel (numba prange).

    ``threads`` limits the numba thread count for this call (benchmarks).
    """
    q = _as_configurations(q)  # finiteness is checked inside the kernel, in parallel
    n = q.shape[0]
    words = max(1, (model.n_pairs + 63) // 64)
    nonfinite = np.zeros((n + _CHUNK - 1) // _CHUNK, dtype=np.int64)
    collide = np.empty(n, dtype=np.bool_)
    mask = np.empty((n, words), dtype=np.uint64)
    clearance = np.empty(n)
    min_pair = np.empty(n, dtype=np.int32)
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        # dynamic scheduling of the blocks: a thread slowed by other load does not hold up
        # the call (static halves finish when the slower thread does); not worth its ~3 µs
        # for a few chunks
        dynamic = n > 4 * _CHUNK * numba.get_num_threads()
        with numba.parallel_chunksize(1) if dynamic else contextlib.nullcontext():
            _check_kernel(
                q, model.geom, model.radii, model.pairs, model.pair_kind, model.pair_class,
                model.class_rsum, M.LINK_ENDPOINTS, model.link_length_sq, model.obstacles,
                collide, mask, clearance, min_pair, nonfinite,
            )  # fmt: skip
    finally:
        numba.set_num_threads(old)
    if nonfinite.any():
        _raise_first_nonfinite(q)
    return BatchResult(collide, mask, clearance, min_pair)


@dataclass(frozen=True)
class PairReport:
    """Every checked pair of one configuration: for the CLI, the viewer and tests."""

    names: list[str]
    clearance: np.ndarray  # (P,) [m], axis distance - radii (not a penetration depth)
    closest: np.ndarray  # (P, 2, 3) closest points in frame 0 [m]
    pairs: np.ndarray  # (P, 2) body indices

    @property
    def colliding(self) -> list[int]:
        return [int(p) for p in np.flatnonzero(self.clearance <= 0.0)]

    @property
    def min_index(self) -> int:
        return int(np.argmin(self.clearance))


def check_detail(model: M.CellModel, q) -> list[PairReport]:
    """All pairs of each configuration exactly (no pruning), with closest points."""
    q = validate_configurations(q)
    clear = np.empty((q.shape[0], model.n_pairs))
    closest = np.empty((q.shape[0], model.n_pairs, 2, 3))
    _detail_kernel(
        q, model.geom, model.radii, model.pairs, model.pair_kind, M.LINK_ENDPOINTS,
        model.obstacles, clear, closest,
    )  # fmt: skip
    names = model.pair_names()
    return [PairReport(names, clear[i], closest[i], model.pairs) for i in range(q.shape[0])]


def link_segments(model: M.CellModel, q) -> np.ndarray:
    """Capsule axes of every link in frame 0: (N, 13, 2, 3) [m] (:data:`LINK_NAMES` order)."""
    q = validate_configurations(q)
    out = np.empty((q.shape[0], M.N_LINKS, 2, 3))
    _segments_kernel(q, model.geom, M.LINK_ENDPOINTS, out)
    return out


@njit(cache=True, error_model="numpy")
def _segments_kernel(q, g, ends, out):
    sc = np.empty((2, 7, 1))
    P = np.empty((12, 3, 1))
    P0 = np.empty((12, 3, 1))
    for i in range(q.shape[0]):
        _pose_points(q, i, g, sc, P, P0)
        for L in range(ends.shape[0]):
            for e in range(2):
                for j in range(3):
                    out[i, L, e, j] = P0[ends[L, e], j, 0]


def warm_up(model: M.CellModel, *, batch: bool = True) -> None:
    """Compile (or load from cache) the kernels so the first real call does not stall:
    ``check_detail`` and ``link_segments`` (one pose: what the viewer needs) and, with
    ``batch``, the parallel ``check_batch`` kernel (about half of the compile time from an
    empty cache; the viewer compiles it only when a trajectory is loaded)."""
    q = model.scene.pose.as_array()[None, :]
    if batch:
        check_batch(model, q)
    check_detail(model, q)
    link_segments(model, q)
