"""Certified interference check of a continuous motion (trajectories, planner edges).

The proof (:func:`certify`). Follow any body-fixed point p of a link along the motion
q(s): |dp/ds| ≤ Σ_j w_j |dq_j/ds| with w_j ≥ |∂p/∂q_j| over the scene's ranges
(:func:`kinematics.motion_bounds.body_weights`), so |p(s) − p(a)| ≤ w·TV[a, s], TV the
per-coordinate total variation of q, additive in s and equal to |q(s) − q(a)| within a
segment (each coordinate is monotone there; the samples include the waypoints). A pair's
clearance (distance of the capsule axes, or axis to box, minus the radii) moves by at most
the displacement of its two bodies' points: |c_p(s) − c_p(a)| ≤ w_p·TV[a, s], w_p = w_a +
w_b, or the relative bound of bodies that move together
(:func:`kinematics.motion_bounds.pair_weights`). On [a, b] therefore c_p(s) ≥ max(c_p(a) −
w_p·TV[a, s], c_p(b) − w_p·TV[s, b]) with TV[a, s] + TV[s, b] = |q(b) − q(a)|: if c_p(a),
c_p(b) > 0 and c_p(a) + c_p(b) > w_p·|q(b) − q(a)| the pair is free on all of [a, b], with
c_p ≥ (c_p(a) + c_p(b) − w_p·|q(b) − q(a)|)/2 there. Pairs are grouped; a group uses the
largest weights and the smallest clearance of its pairs.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit, prange

from .interference import check_batch, mask_bits
from .motion_bounds import MotionBounds
from .params import ConfigError
from .trajectory import SMALL_BATCH, threads_for

log = logging.getLogger(__name__)


PROVEN, NEAR, BOUNDARY, COLLIDING = 0, 1, 2, 3
_EPS = 1e-9  # m: floating-point slack of the clearance test


class MotionPath(Protocol):
    """Pieces of continuous motion, each monotone per coordinate between its knots."""

    def at(self, t: np.ndarray, piece: np.ndarray) -> np.ndarray: ...

    def initial_samples(self, w: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True, eq=False)
class Certificate:
    """What :func:`certify` proved about a path (times in the pieces' own parameter).

    Samples (all evaluated configurations, sorted by piece then time):
        piece, t: (N,); clearance: (N,) [m] smallest clearance of the evaluated groups
        (at refined samples only the groups not yet proven are evaluated);
        pair: (N,) global pair index attaining it; collide: (N,) bool (clearance ≤ safety);
        mask: (N, W) uint64 colliding pairs (bit p of word p // 64).
    Intervals (a partition of every piece's span, sorted):
        iv_piece, iv_t: (M,), (M, 2); iv_status: (M,) PROVEN (free, proven) / NEAR
        (unproven, refinement hit the floor: a near-contact) / BOUNDARY (one end collides)
        / COLLIDING (both ends collide).
    lower_bound: (n_pieces,) [m] certified lower bound of the clearance over the whole
        piece (negative when it collides: a bound on the clearance as the interference
        module defines it, not a penetration depth); dead: (n_pieces,)
        bool, refinement stopped at the first collision (the bound is then meaningless).
    """

    piece: np.ndarray
    t: np.ndarray
    clearance: np.ndarray
    pair: np.ndarray
    collide: np.ndarray
    mask: np.ndarray
    iv_piece: np.ndarray
    iv_t: np.ndarray
    iv_status: np.ndarray
    lower_bound: np.ndarray
    dead: np.ndarray
    rounds: int
    seconds: float
    margin: float
    floor: float
    safety: float
    truncated: bool = False  # max_samples / max_rounds reached: some NEAR are not near

    def piece_free(self) -> np.ndarray:
        """(n_pieces,) bool: every interval of the piece proven free."""
        n = len(self.lower_bound)
        bad = np.zeros(n, dtype=bool)
        np.logical_or.at(bad, self.iv_piece, self.iv_status != PROVEN)
        return ~bad & ~self.dead

    def pairs_at(self, i: int) -> list[int]:
        """Global indices of the pairs colliding at sample i."""
        return mask_bits(self.mask[i])


_G_PROVEN, _G_COLLIDING, _G_FREE, _G_BOUNDARY, _G_NONE = 0, 3, 4, 5, -1


@njit(cache=True, parallel=True, error_model="numpy")
def _global_test(q, c, piece, w, eps, status, lb):
    """For each pair of consecutive samples (i, i+1) of a piece: _G_PROVEN if
    c_i + c_i+1 > w·|Δq| + eps with both c > 0 (lb = the certified lower bound
    (c_i + c_i+1 − w·|Δq|)/2), _G_COLLIDING if both c ≤ 0, else _G_FREE (both free,
    unproven) or _G_BOUNDARY (one end collides); _G_NONE between pieces."""
    for i in prange(status.shape[0]):
        if piece[i] != piece[i + 1]:
            status[i] = _G_NONE
            continue
        d = 0.0
        for j in range(q.shape[1]):
            d += w[j] * abs(q[i + 1, j] - q[i, j])
        ca = c[i]
        cb = c[i + 1]
        fa = ca > 0.0
        fb = cb > 0.0
        lb[i] = 0.5 * (ca + cb - d)
        if fa and fb:
            status[i] = _G_PROVEN if ca + cb > d + eps else _G_FREE
        elif not fa and not fb:
            status[i] = _G_COLLIDING
        else:
            status[i] = _G_BOUNDARY


def _min_into(lower: np.ndarray, piece: np.ndarray, values: np.ndarray) -> None:
    """lower[piece[i]] = min(lower[piece[i]], values[i])."""
    if values.size == 0:
        return
    if piece[0] == piece[-1] and (piece == piece[0]).all():
        lower[piece[0]] = min(lower[piece[0]], float(values.min()))
    else:
        np.minimum.at(lower, piece, values)


def _order(piece: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Permutation sorting by (piece, t); a stable sort of t for one piece (the samples
    come as long sorted runs, which timsort merges in linear time)."""
    if piece.size == 0 or (piece == piece[0]).all():
        return np.argsort(t, kind="stable")
    return np.lexsort((t, piece))


class _Store:
    """Growing columns of evaluated samples."""

    def __init__(self):
        self.parts: list[tuple] = []

    def add(self, piece, t, c, pair, collide, mask):
        self.parts.append((piece, t, c, pair, collide, mask))

    def arrays(self):
        cols = [np.concatenate(col) for col in zip(*self.parts)]
        order = _order(cols[0], cols[1])
        return [c[order] for c in cols]


class CellBoundsLike(Protocol):
    """Bounds that evaluate their own clearances (:class:`kinematics.cell_motion.CellBounds`):
    ``w_all``, ``weights`` (G, dof), ``names`` (G,), and the two evaluations below."""

    @property
    def names(self) -> tuple[str, ...]: ...

    @property
    def weights(self) -> np.ndarray: ...

    @property
    def w_all(self) -> np.ndarray: ...

    def check_all(self, q: np.ndarray) -> tuple: ...

    def group_eval(self, q: np.ndarray, which: np.ndarray) -> tuple: ...


def _check_all(mb, q: np.ndarray):
    """(clearance (N,), min pair (N,), collide (N,), mask (N, W)) of every pair at q."""
    if not isinstance(mb, MotionBounds):
        return mb.check_all(q)
    res = check_batch(mb.model, q, threads=1 if len(q) < SMALL_BATCH else None)
    return res.clearance, res.min_pair, res.collide, res.mask


def _group_eval(mb, q: np.ndarray, which: np.ndarray):
    """Clearances of the groups ``which`` (n, G) bool at q (n, 10): c (n, G) [m] (+inf
    where not evaluated), min pair (n, G) global, colliding-pair mask (n, W) global."""
    if not isinstance(mb, MotionBounds):
        return mb.group_eval(q, which)
    n, g_n = which.shape
    c = np.full((n, g_n), np.inf)
    pair = np.full((n, g_n), -1, dtype=np.int64)
    words = max(1, (mb.model.n_pairs + 63) // 64)
    mask = np.zeros((n, words), dtype=np.uint64)
    for g in range(g_n):
        rows = np.flatnonzero(which[:, g])
        if rows.size == 0 or mb.subpairs[g].size == 0:
            continue
        res = check_batch(mb.submodels[g], q[rows], threads=1 if rows.size < SMALL_BATCH else None)
        c[rows, g] = res.clearance
        pair[rows, g] = mb.subpairs[g][np.maximum(res.min_pair, 0)]
        hit = np.flatnonzero(res.collide)
        if hit.size:
            local = np.unpackbits(res.mask[hit].view(np.uint8), axis=1, bitorder="little")
            for lp in np.flatnonzero(local.any(axis=0)):
                gp = int(mb.subpairs[g][lp])
                on = hit[local[:, lp].astype(bool)]
                mask[rows[on], gp >> 6] |= np.uint64(1) << np.uint64(gp & 63)
    return c, pair, mask


def certify(
    mb: MotionBounds | CellBoundsLike,
    path: MotionPath,
    n_pieces: int = 1,
    *,
    margin: float = 5e-3,
    floor: float = 1e-5,
    safety: float = 0.0,
    stop_at_collision: bool = False,
    max_samples: int = 50_000_000,
    max_rounds: int = 64,
    progress: Callable[[float, str], None] | None = None,
) -> Certificate:
    """Prove a path free of collisions between its samples, or find where it is not.

    Args:
        mb: :func:`motion_bounds` of the paper's model, or
            :func:`kinematics.cell_motion.cell_bounds` of any cell.
        path: the motion (a :class:`Trajectory`, or pieces such as planner edges).
        n_pieces: number of pieces of ``path``.
        margin: target bound [m] on any point's motion per initial step.
        floor: an interval whose motion bound is ≤ this [m] is not bisected further: if
            unproven it is a near-contact (clearance within ``floor`` of zero); a collision
            boundary is located to within it.
        safety: clearance [m] required (it is subtracted from every clearance).
        stop_at_collision: stop refining a piece at its first colliding sample (planner).
        max_samples: refinement stops (remaining intervals: NEAR) beyond this many samples.
        max_rounds: bisection rounds at most.
        progress: ``progress(fraction, message)`` callback.

    Method: check the initial samples with all pairs; an interval is proven when
    c(a) + c(b) > w·V for the weights w valid for every pair. Elsewhere, each group of
    pairs is tested with its own weights and clearance; intervals failing for some group
    are bisected, the midpoint evaluated for the failing groups only, until proven, or a
    sample collides, or the interval's motion bound is ≤ ``floor``. Intervals with one
    colliding end are bisected (all groups) to locate the contact.
    """
    t_start = time.perf_counter()
    if margin <= 0 or floor <= 0:
        raise ConfigError("margin and floor must be > 0 mm")
    w_all = mb.w_all
    W = mb.weights
    g_n = len(mb.names)
    all_groups = np.ones(g_n, dtype=bool)
    piece, t = path.initial_samples(w_all, margin)
    if len(t) > max_samples:
        raise ConfigError(
            f"{len(t)} samples needed for a margin of {margin * 1e3:g} mm (limit {max_samples});"
            " raise the margin"
        )
    q = path.at(t, piece)
    clearance, min_pair, _, mask0 = _check_all(mb, q)
    c = clearance - safety
    store = _Store()
    coll = c <= 0.0
    store.add(piece, t, clearance, min_pair.astype(np.int64), coll, mask0.copy())
    lower = np.full(n_pieces, np.inf)
    dead = np.zeros(n_pieces, dtype=bool)
    if stop_at_collision:
        dead[piece[coll]] = True
    finals: list[tuple] = []

    def final(pc, ta, tb, status, lb=None):
        if len(pc):
            finals.append((pc, ta, tb, np.full(len(pc), status, dtype=np.int8)))
            if lb is not None:
                _min_into(lower, pc, lb)

    def final_iv(iv, sel, status):  # unproven: record its clearance lower bound too
        sub = {k: v[sel] for k, v in iv.items()}
        final(sub["piece"], sub["ta"], sub["tb"], status, _unproven_bound(sub, w_all) + safety)

    # round 0: the global test on consecutive samples of the same piece
    status0 = np.empty(max(len(t) - 1, 0), dtype=np.int8)
    lb0 = np.empty(len(status0))
    with threads_for(len(t)):
        _global_test(q, c, piece, w_all, _EPS, status0, lb0)
    ok = np.flatnonzero(status0 == _G_PROVEN)
    _min_into(lower, piece[ok], lb0[ok] + safety)
    final(piece[ok], t[ok], t[ok + 1], PROVEN)
    both = np.flatnonzero(status0 == _G_COLLIDING)
    final(piece[both], t[both], t[both + 1], COLLIDING, lb0[both] + safety)
    a = np.flatnonzero(status0 >= _G_FREE)
    b = a + 1
    free2 = status0[a] == _G_FREE
    ends = np.unique(np.concatenate([a, b]))
    cg = np.full((len(ends), g_n), np.inf)
    if len(ends):
        cg_e, _, _ = _group_eval(mb, q[ends], np.ones((len(ends), g_n), dtype=bool))
        cg = cg_e - safety
    ia, ib = np.searchsorted(ends, a), np.searchsorted(ends, b)
    iv = {
        "piece": piece[a], "ta": t[a], "tb": t[b], "qa": q[a], "qb": q[b],
        "ca": cg[ia], "cb": cg[ib], "mask": np.ones((len(a), g_n), dtype=bool),
        "kind": np.where(free2, 0, 1).astype(np.int8),
    }  # fmt: skip
    del q, cg
    iv = _test(iv, W, lower, safety, final)
    n_samples = len(t)
    rounds = 0
    truncated = False
    while len(iv["piece"]) and rounds < max_rounds:
        if stop_at_collision:
            keep = ~dead[iv["piece"]]
            iv = {k: v[keep] for k, v in iv.items()}
        V = np.abs(iv["qb"] - iv["qa"])
        dg = V @ W.T
        d_fail = np.where(iv["mask"], dg, 0.0).max(axis=1) if g_n else np.zeros(len(V))
        stop = np.where(iv["kind"] == 0, d_fail, V @ w_all) <= floor
        if n_samples + int((~stop).sum()) > max_samples:
            truncated = bool((~stop).any())
            stop[:] = True
            log.warning("certify: %d samples reached, the rest stays unproven", max_samples)
        for kind, status in ((0, NEAR), (1, BOUNDARY)):
            final_iv(iv, stop & (iv["kind"] == kind), status)
        iv = {k: v[~stop] for k, v in iv.items()}
        m = len(iv["piece"])
        if m == 0:
            break
        rounds += 1
        tm = 0.5 * (iv["ta"] + iv["tb"])
        qm = path.at(tm, iv["piece"])
        which = np.where((iv["kind"] == 1)[:, None], all_groups[None, :], iv["mask"])
        cm, pm, mm = _group_eval(mb, qm, which)
        cmin = cm.min(axis=1)
        arg = cm.argmin(axis=1)
        cm = cm - safety
        collm = cmin - safety <= 0.0
        store.add(iv["piece"], tm, cmin, pm[np.arange(m), arg], collm, mm)
        n_samples += m
        if stop_at_collision:
            dead[iv["piece"][collm]] = True
        child_mask = np.where((iv["kind"] == 1)[:, None], all_groups[None, :], iv["mask"])
        left = {
            "piece": iv["piece"], "ta": iv["ta"], "tb": tm, "qa": iv["qa"], "qb": qm,
            "ca": iv["ca"], "cb": cm, "mask": child_mask,
        }  # fmt: skip
        right = {
            "piece": iv["piece"], "ta": tm, "tb": iv["tb"], "qa": qm, "qb": iv["qb"],
            "ca": cm, "cb": iv["cb"], "mask": child_mask,
        }  # fmt: skip
        kids = {k: np.concatenate([left[k], right[k]]) for k in left}
        ca_coll = (kids["ca"] <= 0.0).any(axis=1)
        cb_coll = (kids["cb"] <= 0.0).any(axis=1)
        inside = ca_coll & cb_coll
        final_iv(kids, inside, COLLIDING)
        kids["kind"] = np.where(ca_coll | cb_coll, 1, 0).astype(np.int8)
        kids = {k: v[~inside] for k, v in kids.items()}
        iv = _test(kids, W, lower, safety, final)
        if progress is not None:
            progress(min(1.0, rounds / 20), f"round {rounds}: {len(iv['piece'])} open")
    if len(iv["piece"]):  # max_rounds reached
        truncated = True
        for kind, status in ((0, NEAR), (1, BOUNDARY)):
            final_iv(iv, iv["kind"] == kind, status)
    sp, st, sc, spair, scoll, smask = store.arrays()
    if finals:
        fp, fa, fb, fs = (np.concatenate(col) for col in zip(*finals))
    else:
        fp, fa, fb, fs = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0),
                          np.zeros(0, dtype=np.int8))  # fmt: skip
    order = _order(fp, fa)
    return Certificate(
        piece=sp, t=st, clearance=sc, pair=spair, collide=scoll, mask=smask,
        iv_piece=fp[order], iv_t=np.column_stack([fa[order], fb[order]]), iv_status=fs[order],
        lower_bound=lower, dead=dead, rounds=rounds, seconds=time.perf_counter() - t_start,
        margin=margin, floor=floor, safety=safety, truncated=truncated,
    )  # fmt: skip


def _unproven_bound(iv: dict, w_all: np.ndarray) -> np.ndarray:
    """Lower bound of the (safety-reduced) clearance on unproven intervals: with ĉ the
    smallest evaluated clearance at an end (exact at a colliding end, and a bound for the
    groups still failing at a free end; the others are bounded where they were proven),
    (ĉ_a + ĉ_b − w·V)/2 if both ends are alike, else ĉ_colliding − w·V."""
    ca, cb = iv["ca"].min(axis=1), iv["cb"].min(axis=1)
    d = np.abs(iv["qb"] - iv["qa"]) @ w_all
    two = 0.5 * (ca + cb - d)
    one = np.where(ca <= 0, ca, cb) - d
    return np.where((ca <= 0) == (cb <= 0), two, one)


def _test(iv: dict, W: np.ndarray, lower: np.ndarray, safety: float, final) -> dict:
    """Per-group proof test of free intervals (kind 0): groups passing leave the mask
    (their lower bound is recorded); intervals with an empty mask are PROVEN. Returns the
    intervals still open."""
    if len(iv["piece"]) == 0:
        return iv
    dg = np.abs(iv["qb"] - iv["qa"]) @ W.T
    with np.errstate(invalid="ignore"):
        s = iv["ca"] + iv["cb"]
        ok = (s > dg + _EPS) & (iv["ca"] > 0) & (iv["cb"] > 0)
    free = iv["kind"] == 0
    now = ok & iv["mask"] & free[:, None]
    if now.any():
        lb = np.where(now, 0.5 * (s - dg), np.inf).min(axis=1) + safety
        rows = np.flatnonzero(now.any(axis=1))
        _min_into(lower, iv["piece"][rows], lb[rows])
    mask = iv["mask"] & ~now
    done = free & ~mask.any(axis=1)
    final(iv["piece"][done], iv["ta"][done], iv["tb"][done], PROVEN)
    iv = dict(iv, mask=mask)
    return {k: v[~done] for k, v in iv.items()}
