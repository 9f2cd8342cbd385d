"""One interference kernel for every cell, forward kinematics fused in (data-driven).

:func:`pack_cell` flattens a :class:`kinematics.cell.Cell` into arrays once — per robot its
kind code, first joint column, first point row, first box, mount and the parameters of its
kind; for URDF chains the reduced body table of
:meth:`~kinematics.robots.urdf_chain.UrdfChain.reduced_tables` (fixed joints merged, every
joint axis turned to z: parent, joint origin, type, joint column, mimic multiplier and
offset) and the capsule ends in their bodies; the links as pairs of point rows; the pair
table. The kernel (:func:`check_cell`) then runs, per chunk of 64 configurations in a
``prange`` block, every robot's forward kinematics with the formulas of its kind (the
tripod's :func:`~kinematics.tripod.tripod_points_from_sincos` and
:func:`~kinematics.tripod.to_frame0`, the planar arm's
:func:`~kinematics.serial.planar_points_from_sincos` and
:func:`~kinematics.serial.place_planar`, the URDF chain's
:func:`~kinematics.robots.urdf_chain.compose` / ``turn_z`` / ``slide_z`` / ``apply``;
sin/cos from the vectorisable :func:`kinematics.sincos.sincos`) straight into the chunk's
scratch, then the pair loop :func:`kinematics.capsule_kernel.pair_chunk` — no per-pose
Python and no (N, n_links, 2, 3) array. Nothing is generated per cell: the kernel is
compiled once (``cache=True``) for every cell, so it does not depend on import order or on
the cache's state. A new robot kind adds its code and a branch in :func:`_fk_chunk` here.

Points of a robot are computed in its base frame and moved by its mount (skipped for the
identity); the tripod's turntable pose is mount ∘ frame 1 (φ). Results are exact: the
pair loop skips a pair for a chunk only when a bound proves it can neither collide nor be
the minimum there, following the cell's pair plan (``CellData.plan``, made once by
:func:`pack_cell` from sample poses; speed only). :func:`check_cell` gives what
:class:`~kinematics.capsule_kernel.CapsuleResult` holds; :func:`pair_details` every pair's
clearance and closest points (one configuration at a time, no pruning).
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numba import njit, prange

from . import model as M
from .capsule_kernel import (
    _CHUNK,
    PLAN_ALWAYS,
    PLAN_SAMPLE,
    CapsuleResult,
    mask_words,
    pair_chunk,
    plan_pairs,
    radius_classes,
    store_chunk,
)
from .robots.urdf_chain import FIXED, REVOLUTE, apply, compose, origin_tuple, slide_z, turn_z
from .segments import inverse_or_zero, segment_box, segment_segment
from .serial import arm_angle, place_planar, planar_points_from_sincos
from .sincos import sincos
from .tripod import to_frame0, tripod_points_from_sincos

if TYPE_CHECKING:
    from .cell import Cell

_BLOCKS = 64  # parallel work items (≥ threads, for load balance)
KIND_TRIPOD, KIND_PLANAR, KIND_URDF = 0, 1, 2
# columns of CellData.rob_i
R_KIND, R_QCOL, R_PT0, R_BOX0, R_BODY0, R_BODY1, R_CAP0, R_CAP1, R_IDENT = range(9)
_N_SC = 4  # sin/cos slots per robot in the chunk scratch
_IDENTITY12 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CellData:
    """A cell as flat arrays for the kernels (see the module docstring)."""

    dof: int
    n_points: int
    rob_i: np.ndarray  # (R, 9) int64: kind, q column, point row, box, bodies, capsules, ident
    rob_f: np.ndarray  # (R, 6) float64 kind parameters
    mounts: np.ndarray  # (R, 3, 4)
    body_i: np.ndarray  # (NB, 3) int64: parent (global, -1 the mount), joint type, q column
    body_f: np.ndarray  # (NB, 2) float64: mimic multiplier, offset
    body_origin: np.ndarray  # (NB, 3, 4) joint frames, z the joint axis (reduced_tables)
    cap_body: np.ndarray  # (NC,) int64 global body of each URDF capsule
    cap_ends: np.ndarray  # (NC, 2, 3) capsule ends in the body frame
    ends: np.ndarray  # (L, 2) int64 point rows of each link's segment
    len2: np.ndarray  # (L,) squared length [m²] of rigid links (NaN: the tripod's legs)
    radii: np.ndarray  # (L,)
    cap_pairs: np.ndarray  # (P, 2)
    pclass: np.ndarray  # (P,)
    class_rsum: np.ndarray  # (n_cls,)
    box_pairs: np.ndarray  # (Q, 2) (link, box)
    boxes: np.ndarray  # (K, 6)
    moving: np.ndarray  # (K,) bool
    plan: np.ndarray  # (P,) int8 what the pair loop does with each capsule pair (speed only)

    @property
    def n_pairs(self) -> int:
        return int(self.cap_pairs.shape[0] + self.box_pairs.shape[0])


def pack_cell(cell: Cell) -> CellData:
    """The arrays of :class:`CellData` for ``cell`` (robots of kinds tripod, planar_arm,
    urdf)."""
    from .robots.planar_arm import PlanarArmRobot
    from .robots.tripod import TripodRobot
    from .robots.urdf_chain import UrdfChain

    rob_i, rob_f = [], []
    body_i: list[np.ndarray] = []
    body_f: list[np.ndarray] = []
    body_o: list[np.ndarray] = []
    cap_body: list[np.ndarray] = []
    cap_ends: list[np.ndarray] = []
    ends: list[np.ndarray] = []
    len2: list[np.ndarray] = []  # squared length of links whose length never changes, else NaN
    qcol = pt = box = nb = nc = 0
    for r, m in zip(cell.robots, cell.mounts):
        m = np.asarray(m, dtype=np.float64)
        ident = int(np.array_equal(m, np.hstack([np.eye(3), np.zeros((3, 1))])))
        f = np.zeros(6)
        if isinstance(r, TripodRobot):
            p = r.params
            kind, n_pts = KIND_TRIPOD, 8
            f[:5] = (p.platform_radius, p.base_radius, p.tool_offset, p.base_offset_x,
                     p.base_offset_y)  # fmt: skip
            ends.append(M.LINK_ENDPOINTS[: len(M.TRIPOD_LINKS)] + pt)
            b0 = box
            box += 1
            mid = np.array([[(j.lower + j.upper) / 2 for j in r.joints]])
            seg = r.link_segments(mid)[0]
            ln = np.sum((seg[:, 1] - seg[:, 0]) ** 2, axis=1)
            ln[[M.TRIPOD_LINKS.index(f"leg{k}") for k in (1, 2, 3)]] = np.nan
            len2.append(ln)
            row = [kind, qcol, pt, b0, nb, nb, nc, nc, ident]
        elif isinstance(r, PlanarArmRobot):
            sp = r.params
            kind, n_pts = KIND_PLANAR, 4
            f[:] = (*sp.link_lengths, sp.base_height, sp.plane_offset, sp.lambda_sign)
            ends.append(M.LINK_ENDPOINTS[len(M.TRIPOD_LINKS) :] - 8 + pt)
            len2.append(np.square(np.asarray(sp.link_lengths, dtype=np.float64)))
            row = [kind, qcol, pt, -1, nb, nb, nc, nc, ident]
        elif isinstance(r, UrdfChain):
            kind = KIND_URDF
            red = r.reduced_tables()
            n_b, n_c = len(red.parent), len(r.capsules)
            n_pts = 2 * n_c
            par = np.where(red.parent >= 0, red.parent + nb, -1)
            qc = np.where(red.qidx >= 0, red.qidx + qcol, -1)
            body_i.append(np.stack([par, red.jtype, qc], axis=1))
            body_f.append(np.stack([red.mult, red.offset], axis=1))
            body_o.append(red.origin)
            cap_body.append(red.cap_body + nb)
            cap_ends.append(red.cap_ends)
            ends.append(pt + np.arange(2 * n_c).reshape(n_c, 2))
            len2.append(np.sum((r.cap_ends[:, 1] - r.cap_ends[:, 0]) ** 2, axis=1))
            row = [kind, qcol, pt, -1, nb, nb + n_b, nc, nc + n_c, ident]
            nb += n_b
            nc += n_c
        else:
            raise TypeError(f"robot {r.name}: kind {type(r).__name__} has no fused kernel")
        rob_i.append(row)
        rob_f.append(f)
        qcol += len(r.joints)
        pt += n_pts
    cap, boxp = cell._pair_arrays()
    radii = cell.radii
    class_rsum, pclass = radius_classes(radii, cap)
    n_moving = box
    boxes = cell.box_extents

    def arr(parts, shape, dtype):
        return np.ascontiguousarray(np.concatenate(parts) if parts else np.zeros(shape), dtype)

    data = CellData(
        dof=qcol,
        n_points=pt,
        rob_i=np.ascontiguousarray(rob_i, dtype=np.int64),
        rob_f=np.ascontiguousarray(rob_f, dtype=np.float64),
        mounts=np.ascontiguousarray(cell.mounts, dtype=np.float64),
        body_i=arr(body_i, (0, 3), np.int64),
        body_f=arr(body_f, (0, 2), np.float64),
        body_origin=arr(body_o, (0, 3, 4), np.float64),
        cap_body=arr(cap_body, (0,), np.int64),
        cap_ends=arr(cap_ends, (0, 2, 3), np.float64),
        ends=arr(ends, (0, 2), np.int64),
        len2=arr(len2, (0,), np.float64),
        radii=np.ascontiguousarray(radii),
        cap_pairs=np.ascontiguousarray(cap, dtype=np.int64),
        pclass=pclass,
        class_rsum=class_rsum,
        box_pairs=np.ascontiguousarray(boxp, dtype=np.int64),
        boxes=np.ascontiguousarray(boxes, dtype=np.float64),
        moving=np.arange(boxes.shape[0]) < n_moving,
        plan=np.full(len(cap), PLAN_ALWAYS, dtype=np.int8),
    )
    return dataclasses.replace(data, plan=_plan(data, cell))


def _plan(data: CellData, cell: Cell) -> np.ndarray:
    """The pair loop's plan (:func:`kinematics.capsule_kernel.plan_pairs`) from PLAN_SAMPLE
    configurations drawn uniformly in the joint ranges (a fixed seed: the same cell gets
    the same plan; speed only, the results do not depend on it)."""
    n_cap = data.cap_pairs.shape[0]
    if n_cap == 0 or data.dof == 0:
        return data.plan
    lo = np.array([j.lower for j in cell.joints], dtype=np.float64)
    hi = np.array([j.upper for j in cell.joints], dtype=np.float64)
    rng = np.random.default_rng(20261218)
    q = lo + (hi - lo) * rng.random((PLAN_SAMPLE, data.dof))
    segs, clear, _ = pair_details(data, q)
    return plan_pairs(segs, data.radii, data.cap_pairs, clear[:, :n_cap])


# ----------------------------------------------------------------------------------------
# forward kinematics of one chunk


@njit(cache=True, error_model="numpy", inline="always")
def _put(PT, k, i, p):
    PT[k, 0, i] = p[0]
    PT[k, 1, i] = p[1]
    PT[k, 2, i] = p[2]


@njit(cache=True, error_model="numpy", inline="always")
def _put_sincos(SC, k, i, x):
    sn, cs = sincos(x)
    SC[0, k, i] = sn
    SC[1, k, i] = cs


@njit(cache=True, error_model="numpy", inline="always")
def _frame(W, b, i):
    return (
        W[b, 0, i], W[b, 1, i], W[b, 2, i], W[b, 3, i], W[b, 4, i], W[b, 5, i],
        W[b, 6, i], W[b, 7, i], W[b, 8, i], W[b, 9, i], W[b, 10, i], W[b, 11, i],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _store(W, b, i, w):
    for j in range(12):
        W[b, j, i] = w[j]


@njit(cache=True, error_model="numpy", inline="always")
def _fk_chunk(
    src, m, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body, cap_ends, PT, BP,
    SC, W,
):  # fmt: skip
    """Points of every robot into PT (n_points, 3, C) and moving box poses into BP (K, 12,
    C), cell frame, for the m configurations src[0:m] (m = C in the batched kernel, where a
    constant trip count lets LLVM vectorise; 1 in :func:`_detail_kernel`). SC (2, 4, C),
    W (NB, 12, C) scratch."""
    for r in range(rob_i.shape[0]):
        kind = rob_i[r, R_KIND]
        c0 = rob_i[r, R_QCOL]
        pt = rob_i[r, R_PT0]
        mt = origin_tuple(mounts, r)
        if kind == KIND_TRIPOD:
            rr, RR, hh, x0, y0 = rob_f[r, 0], rob_f[r, 1], rob_f[r, 2], rob_f[r, 3], rob_f[r, 4]
            for i in range(m):
                _put_sincos(SC, 0, i, src[i, c0 + 1])
                _put_sincos(SC, 1, i, src[i, c0 + 2])
                _put_sincos(SC, 2, i, src[i, c0 + 3])
            for i in range(m):
                tp = tripod_points_from_sincos(
                    src[i, c0], SC[0, 0, i], SC[1, 0, i], SC[0, 1, i], SC[1, 1, i], rr, RR, hh
                )
                sphi = SC[0, 2, i]
                cphi = SC[1, 2, i]
                _put(PT, pt + 0, i, to_frame0(tp[0], cphi, sphi, x0, y0))
                _put(PT, pt + 1, i, to_frame0(tp[1], cphi, sphi, x0, y0))
                _put(PT, pt + 2, i, to_frame0(tp[2], cphi, sphi, x0, y0))
                _put(PT, pt + 3, i, to_frame0(tp[3], cphi, sphi, x0, y0))
                _put(PT, pt + 4, i, to_frame0(tp[4], cphi, sphi, x0, y0))
                _put(PT, pt + 5, i, to_frame0(tp[5], cphi, sphi, x0, y0))
                _put(PT, pt + 6, i, to_frame0(tp[6], cphi, sphi, x0, y0))
                _put(PT, pt + 7, i, to_frame0(tp[7], cphi, sphi, x0, y0))
                # the turntable (frame 1) in the base frame: its origin and axes by eq. 18
                kb = rob_i[r, R_BOX0]
                t = to_frame0((0.0, 0.0, 0.0), cphi, sphi, x0, y0)
                ex = to_frame0((1.0, 0.0, 0.0), cphi, sphi, x0, y0)
                ey = to_frame0((0.0, 1.0, 0.0), cphi, sphi, x0, y0)
                ez = to_frame0((0.0, 0.0, 1.0), cphi, sphi, x0, y0)
                f1 = (
                    ex[0] - t[0], ey[0] - t[0], ez[0] - t[0],
                    ex[1] - t[1], ey[1] - t[1], ez[1] - t[1],
                    ex[2] - t[2], ey[2] - t[2], ez[2] - t[2],
                    t[0], t[1], t[2],
                )  # fmt: skip
                _store(BP, kb, i, f1)
            if rob_i[r, R_IDENT] == 0:  # a loop of its own: no branch in the loop above
                kb = rob_i[r, R_BOX0]
                for i in range(m):
                    _store(BP, kb, i, compose(mt, _frame(BP, kb, i)))
            n_pts = 8
        elif kind == KIND_PLANAR:
            s1, s2, s3, zb, off, lsign = (
                rob_f[r, 0], rob_f[r, 1], rob_f[r, 2], rob_f[r, 3], rob_f[r, 4], rob_f[r, 5],
            )  # fmt: skip
            for i in range(m):
                t12 = src[i, c0] + src[i, c0 + 1]
                _put_sincos(SC, 0, i, arm_angle(src[i, c0 + 5], off, lsign))
                _put_sincos(SC, 1, i, src[i, c0])
                _put_sincos(SC, 2, i, t12)
                _put_sincos(SC, 3, i, t12 + src[i, c0 + 2])
            for i in range(m):
                f = planar_points_from_sincos(
                    SC[1, 1, i], SC[0, 1, i], SC[1, 2, i], SC[0, 2, i], SC[1, 3, i], SC[0, 3, i],
                    s1, s2, s3,
                )  # fmt: skip
                sp = place_planar(f, src[i, c0 + 3], src[i, c0 + 4], zb, SC[1, 0, i], SC[0, 0, i])
                _put(PT, pt + 0, i, sp[0])
                _put(PT, pt + 1, i, sp[1])
                _put(PT, pt + 2, i, sp[2])
                _put(PT, pt + 3, i, sp[3])
            n_pts = 4
        else:  # KIND_URDF, reduced tables: W_body = W_parent · O · (Rz(v) or Tz(v)), W_-1 the mount
            for b in range(rob_i[r, R_BODY0], rob_i[r, R_BODY1]):
                par = body_i[b, 0]
                jt = body_i[b, 1]
                col = body_i[b, 2]
                o = origin_tuple(body_origin, b)
                mo = compose(mt, o)  # W_parent · O of a child of the mount: once per chunk
                mu, of = body_f[b, 0], body_f[b, 1]
                if jt == FIXED:
                    for i in range(m):
                        _store(W, b, i, mo if par < 0 else compose(_frame(W, par, i), o))
                elif jt == REVOLUTE:
                    for i in range(m):
                        sn, cs = sincos(mu * src[i, col] + of)
                        base = mo if par < 0 else compose(_frame(W, par, i), o)
                        _store(W, b, i, turn_z(base, cs, sn))
                else:  # PRISMATIC
                    for i in range(m):
                        base = mo if par < 0 else compose(_frame(W, par, i), o)
                        _store(W, b, i, slide_z(base, mu * src[i, col] + of))
            k = pt
            for c in range(rob_i[r, R_CAP0], rob_i[r, R_CAP1]):
                b = cap_body[c]
                e0x, e0y, e0z = cap_ends[c, 0, 0], cap_ends[c, 0, 1], cap_ends[c, 0, 2]
                e1x, e1y, e1z = cap_ends[c, 1, 0], cap_ends[c, 1, 1], cap_ends[c, 1, 2]
                for i in range(m):
                    w = _frame(W, b, i)
                    _put(PT, k, i, apply(w, e0x, e0y, e0z))
                    _put(PT, k + 1, i, apply(w, e1x, e1y, e1z))
                k += 2
            n_pts = 0  # already in the cell frame
        if rob_i[r, R_IDENT] == 0:
            for k in range(pt, pt + n_pts):
                for i in range(m):
                    _put(PT, k, i, apply(mt, PT[k, 0, i], PT[k, 1, i], PT[k, 2, i]))


# ----------------------------------------------------------------------------------------
# the batched kernel


@njit(cache=True, error_model="numpy", parallel=True)
def _cell_kernel(
    q, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body, cap_ends, n_points, ends,
    len2, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, moving, collide,
    mask, clear, pair, nonfinite,
):  # fmt: skip
    """Blocks of chunks in parallel (numba prange), see :func:`_cell_block`."""
    n_chunks = (q.shape[0] + _CHUNK - 1) // _CHUNK
    n_blocks = min(n_chunks, _BLOCKS)
    for blk in prange(n_blocks):
        _cell_block(
            q, (n_chunks * blk) // n_blocks, (n_chunks * (blk + 1)) // n_blocks, rob_i, rob_f,
            mounts, body_i, body_f, body_origin, cap_body, cap_ends, n_points, ends, len2,
            radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, moving, collide, mask,
            clear, pair, nonfinite,
        )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _cell_block(
    q, c0, c1, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body, cap_ends,
    n_points, ends, len2, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes,
    moving, collide, mask, clear, pair, nonfinite,
):  # fmt: skip
    """Chunks c0..c1-1 of _CHUNK configurations (a short last chunk padded with copies of
    its last row): finiteness count, :func:`_fk_chunk`, link directions, then
    :func:`kinematics.capsule_kernel.pair_chunk`. Rigid links take |D|² from len2 (set
    once), as the paper's kernel does."""
    n = q.shape[0]
    dof = q.shape[1]
    n_links = ends.shape[0]
    n_cls = class_rsum.shape[0]
    words = mask.shape[1]
    PT = np.empty((max(n_points, 1), 3, _CHUNK))
    BP = np.empty((max(boxes.shape[0], 1), 12, _CHUNK))
    SC = np.empty((2, _N_SC, _CHUNK))
    W = np.empty((max(body_i.shape[0], 1), 12, _CHUNK))
    P = np.empty((max(n_links, 1), 3, _CHUNK))
    D = np.empty((max(n_links, 1), 3, _CHUNK))
    A = np.empty((max(n_links, 1), _CHUNK))
    IA = np.empty((max(n_links, 1), _CHUNK))
    Q = np.empty((6, _CHUNK))
    bd2 = np.empty((n_cls, _CHUNK))
    bp2 = np.empty((n_cls, _CHUNK), dtype=np.int64)
    best = np.empty(_CHUNK)
    bestp = np.empty(_CHUNK, dtype=np.int64)
    msk = np.empty((words, _CHUNK), dtype=np.uint64)
    qb = np.empty((_CHUNK, dof))
    H = np.empty((max(n_links, 1), _CHUNK))
    M = np.empty((max(n_links, 1), 3, _CHUNK))
    LIM = np.empty(_CHUNK)
    BW = np.empty((max(boxes.shape[0], 1), 6, _CHUNK))
    for L in range(n_links):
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
        flat = src.reshape(_CHUNK * dof)
        bad = 0
        for k in range(_CHUNK * dof):
            bad += 0 if flat[k] - flat[k] == 0.0 else 1  # NaN or ±inf
        nonfinite[c] = bad
        _fk_chunk(
            src, _CHUNK, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body, cap_ends,
            PT, BP, SC, W,
        )  # fmt: skip
        for L in range(n_links):
            e0 = ends[L, 0]
            e1 = ends[L, 1]
            for i in range(_CHUNK):
                P[L, 0, i] = PT[e0, 0, i]
                P[L, 1, i] = PT[e0, 1, i]
                P[L, 2, i] = PT[e0, 2, i]
                dx = PT[e1, 0, i] - PT[e0, 0, i]
                dy = PT[e1, 1, i] - PT[e0, 1, i]
                dz = PT[e1, 2, i] - PT[e0, 2, i]
                D[L, 0, i] = dx
                D[L, 1, i] = dy
                D[L, 2, i] = dz
            if len2[L] == len2[L]:
                continue  # rigid: A, IA set once
            for i in range(_CHUNK):
                aa = D[L, 0, i] * D[L, 0, i] + D[L, 1, i] * D[L, 1, i] + D[L, 2, i] * D[L, 2, i]
                A[L, i] = aa
                IA[L, i] = inverse_or_zero(aa)
        pair_chunk(
            P, D, A, IA, radii, cap_pairs, pclass, class_rsum, plan, box_pairs, boxes, BP,
            moving, Q, bd2, bp2, best, bestp, msk, H, M, LIM, BW,
        )  # fmt: skip
        store_chunk(i0, m, msk, best, bestp, collide, mask, clear, pair)


def _validate(data: CellData, q, names: tuple[str, ...]) -> np.ndarray:
    a = np.asarray(q, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != data.dof:
        raise ValueError(f"q: expected shape (N, {data.dof}) {names}, got {np.shape(q)}")
    return np.ascontiguousarray(a)


def _raise_nonfinite(q: np.ndarray, names: tuple[str, ...]) -> None:
    bad = ~np.isfinite(q)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(f"q: row {row}, joint {names[col]!r} = {q[row, col]!r} is not finite")


def check_cell(
    data: CellData, q, *, names: tuple[str, ...] = (), threads: int | None = None
) -> CapsuleResult:
    """Interference of N joint vectors q (N, dof) [SI] of the cell packed in ``data``:
    collide, minimum clearance [m], its pair (capsule pairs first, then box pairs: the
    order of :attr:`kinematics.cell.Cell.pair_names`), the colliding pairs' mask.

    ``names`` (the joint names) go into error messages; ``threads`` limits the numba
    threads for this call (benchmarks)."""
    names = names or tuple(f"q[{k}]" for k in range(data.dof))
    q = _validate(data, q, names)
    n = q.shape[0]
    collide = np.empty(n, dtype=np.bool_)
    mask = np.empty((n, mask_words(data.n_pairs)), dtype=np.uint64)
    clear = np.empty(n)
    pair = np.empty(n, dtype=np.int64)
    nonfinite = np.zeros((n + _CHUNK - 1) // _CHUNK, dtype=np.int64)
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        dynamic = n > 4 * _CHUNK * numba.get_num_threads()
        with numba.parallel_chunksize(1) if dynamic else contextlib.nullcontext():
            _cell_kernel(
                q, data.rob_i, data.rob_f, data.mounts, data.body_i, data.body_f,
                data.body_origin, data.cap_body, data.cap_ends, data.n_points, data.ends,
                data.len2, data.radii, data.cap_pairs, data.pclass, data.class_rsum, data.plan,
                data.box_pairs, data.boxes, data.moving, collide, mask, clear, pair, nonfinite,
            )  # fmt: skip
    finally:
        numba.set_num_threads(old)
    if nonfinite.any():
        _raise_nonfinite(q, names)
    return CapsuleResult(collide, clear, pair, mask)


# ----------------------------------------------------------------------------------------
# every pair, one configuration at a time


@njit(cache=True, error_model="numpy")
def _detail_kernel(
    q, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body, cap_ends, n_points, ends,
    radii, cap_pairs, box_pairs, boxes, moving, segs, clear, closest,
):  # fmt: skip
    """Per configuration: the link segments segs (N, L, 2, 3), every pair's clearance
    clear (N, P) and closest points closest (N, P, 2, 3) (cell frame; for a box pair the
    segment's point, then the box's)."""
    PT = np.empty((max(n_points, 1), 3, 1))
    BP = np.empty((max(boxes.shape[0], 1), 12, 1))
    SC = np.empty((2, _N_SC, 1))
    W = np.empty((max(body_i.shape[0], 1), 12, 1))
    n_cap = cap_pairs.shape[0]
    for n in range(q.shape[0]):
        _fk_chunk(
            q[n : n + 1], 1, rob_i, rob_f, mounts, body_i, body_f, body_origin, cap_body,
            cap_ends, PT, BP, SC, W,
        )  # fmt: skip
        for L in range(ends.shape[0]):
            for e in range(2):
                for j in range(3):
                    segs[n, L, e, j] = PT[ends[L, e], j, 0]
        for p in range(n_cap):
            a = cap_pairs[p, 0]
            b = cap_pairs[p, 1]
            a0 = (segs[n, a, 0, 0], segs[n, a, 0, 1], segs[n, a, 0, 2])
            a1 = (segs[n, a, 1, 0], segs[n, a, 1, 1], segs[n, a, 1, 2])
            b0 = (segs[n, b, 0, 0], segs[n, b, 0, 1], segs[n, b, 0, 2])
            b1 = (segs[n, b, 1, 0], segs[n, b, 1, 1], segs[n, b, 1, 2])
            d, s, t = segment_segment(a0, a1, b0, b1)
            clear[n, p] = d - radii[a] - radii[b]
            for j in range(3):
                closest[n, p, 0, j] = a0[j] + s * (a1[j] - a0[j])
                closest[n, p, 1, j] = b0[j] + t * (b1[j] - b0[j])
        for p in range(box_pairs.shape[0]):
            a = box_pairs[p, 0]
            kb = box_pairs[p, 1]
            lo = (boxes[kb, 0], boxes[kb, 1], boxes[kb, 2])
            hi = (boxes[kb, 3], boxes[kb, 4], boxes[kb, 5])
            a0 = (segs[n, a, 0, 0], segs[n, a, 0, 1], segs[n, a, 0, 2])
            a1 = (segs[n, a, 1, 0], segs[n, a, 1, 1], segs[n, a, 1, 2])
            pose = _IDENTITY12
            if moving[kb]:
                pose = (
                    BP[kb, 0, 0], BP[kb, 1, 0], BP[kb, 2, 0], BP[kb, 3, 0], BP[kb, 4, 0],
                    BP[kb, 5, 0], BP[kb, 6, 0], BP[kb, 7, 0], BP[kb, 8, 0], BP[kb, 9, 0],
                    BP[kb, 10, 0], BP[kb, 11, 0],
                )  # fmt: skip
            l0 = _inverse_apply(pose, a0)
            l1 = _inverse_apply(pose, a1)
            d, s = segment_box(l0, l1, lo, hi)
            clear[n, p + n_cap] = d - radii[a]
            c = (
                min(max(l0[0] + s * (l1[0] - l0[0]), lo[0]), hi[0]),
                min(max(l0[1] + s * (l1[1] - l0[1]), lo[1]), hi[1]),
                min(max(l0[2] + s * (l1[2] - l0[2]), lo[2]), hi[2]),
            )
            w = apply(pose, c[0], c[1], c[2])
            for j in range(3):
                closest[n, p + n_cap, 0, j] = a0[j] + s * (a1[j] - a0[j])
                closest[n, p + n_cap, 1, j] = w[j]


@njit(cache=True, error_model="numpy", inline="always")
def _inverse_apply(a, p):
    """Rᵀ(p - t) for the transform a (12-tuple)."""
    dx, dy, dz = p[0] - a[9], p[1] - a[10], p[2] - a[11]
    return (
        a[0] * dx + a[3] * dy + a[6] * dz,
        a[1] * dx + a[4] * dy + a[7] * dz,
        a[2] * dx + a[5] * dy + a[8] * dz,
    )


def pair_details(
    data: CellData, q, *, names: tuple[str, ...] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(segments (N, L, 2, 3), clearances (N, P), closest points (N, P, 2, 3)) [m], cell
    frame, every pair exactly (no pruning), pairs in :func:`check_cell`'s order."""
    names = names or tuple(f"q[{k}]" for k in range(data.dof))
    q = _validate(data, q, names)
    _raise_nonfinite(q, names)
    n, n_links = q.shape[0], data.ends.shape[0]
    segs = np.empty((n, n_links, 2, 3))
    clear = np.empty((n, data.n_pairs))
    closest = np.empty((n, data.n_pairs, 2, 3))
    _detail_kernel(
        q, data.rob_i, data.rob_f, data.mounts, data.body_i, data.body_f, data.body_origin,
        data.cap_body, data.cap_ends, data.n_points, data.ends, data.radii, data.cap_pairs,
        data.box_pairs, data.boxes, data.moving, segs, clear, closest,
    )  # fmt: skip
    return segs, clear, closest
