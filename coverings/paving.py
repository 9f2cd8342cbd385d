"""Nonuniform coverings by boxes (paper Section 5): inner / boundary / outside.

Given an initial box B0 in R^d and constraints g_j(x) ≤ 0 that can be enclosed over a box
(interval arithmetic, :mod:`coverings.interval`), a box B is

* **inner** if max over B of every g_j is ≤ 0 (M(B) ≤ 0: every point is feasible),
* **outside** if min over B of some g_j is > 0 (m(B) > 0: no point is feasible),
* otherwise bisected along its widest *scaled* edge until its scaled diameter (the
  largest scaled edge) is below δ; what remains undecided is **boundary**.

Edges are compared in one unit through ``scale`` (metres per unit of each variable, e.g.
1 for z [m], 0.1 m/rad for angles): without it "widest edge" mixes millimetres and
radians. Guarantee (given sound enclosures): every feasible point of B0 lies in an inner
or boundary box, and every point of an inner box is feasible.

The engine is iterative and level-synchronous: all boxes of a level are classified by a
parallel numba kernel supplied by the caller, then split / sorted by a numba kernel into
preallocated arrays. No Python recursion; the Python loop runs once per level (~20).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

log = logging.getLogger(__name__)

OUTSIDE, INNER, UNDECIDED = 0, 1, 2

#: classify(lo (n, d), hi (n, d), todo (n,) int64, codes (n,) int8 out, flags (n,) int64 out):
#: ``todo`` has a bit set for every constraint still to check on the box (a constraint proven
#: on a box holds on its children); ``flags`` receives the bits left undecided.
Classifier = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
ALL_CONSTRAINTS = np.int64(-1)  # every bit set


@dataclass(frozen=True)
class Paving:
    """Result of :func:`pave`. Boxes are (n, d) arrays of lower / upper corners."""

    inner_lo: np.ndarray
    inner_hi: np.ndarray
    boundary_lo: np.ndarray
    boundary_hi: np.ndarray
    boundary_flags: np.ndarray  # (n_boundary,) int64: constraints left undecided (bits)
    box_lo: np.ndarray  # the initial box
    box_hi: np.ndarray
    scale: np.ndarray  # (d,) metres per unit of each variable
    delta: float  # accuracy [m, scaled]
    evaluations: int  # boxes classified
    levels: int
    seconds: float
    names: tuple[str, ...] = ()

    @property
    def n_inner(self) -> int:
        return int(self.inner_lo.shape[0])

    @property
    def n_boundary(self) -> int:
        return int(self.boundary_lo.shape[0])

    def volume(self, which: str = "inner") -> float:
        """Sum of box volumes in the variables' own units (not scaled)."""
        lo, hi = (
            (self.inner_lo, self.inner_hi)
            if which == "inner"
            else (self.boundary_lo, self.boundary_hi)
        )
        return float(np.prod(hi - lo, axis=1).sum()) if lo.size else 0.0

    def contains(self, x: np.ndarray, which: str = "inner") -> np.ndarray:
        """(N,) bool: points x (N, d) inside some box of the given class (tests)."""
        lo, hi = (
            (self.inner_lo, self.inner_hi)
            if which == "inner"
            else (self.boundary_lo, self.boundary_hi)
        )
        return _contains_kernel(np.ascontiguousarray(x, dtype=np.float64), lo, hi)


@njit(cache=True, parallel=True)
def _contains_kernel(x, lo, hi):
    out = np.zeros(x.shape[0], dtype=np.bool_)
    for i in prange(x.shape[0]):
        for b in range(lo.shape[0]):
            inside = True
            for k in range(x.shape[1]):
                if x[i, k] < lo[b, k] or x[i, k] > hi[b, k]:
                    inside = False
                    break
            if inside:
                out[i] = True
                break
    return out


@njit(cache=True)
def _sort_level(lo, hi, codes, flags, scale, delta, nxt_lo, nxt_hi, nxt_todo, inn_lo, inn_hi,
                bnd_lo, bnd_hi, bnd_flags):  # fmt: skip
    """Route the classified boxes of one level: inner / boundary / split into two children.

    Returns (n_next, n_inner, n_boundary) written into the output arrays.
    """
    d = lo.shape[1]
    n_next = 0
    n_inn = 0
    n_bnd = 0
    for b in range(lo.shape[0]):
        c = codes[b]
        if c == OUTSIDE:
            continue
        if c == INNER:
            for k in range(d):
                inn_lo[n_inn, k] = lo[b, k]
                inn_hi[n_inn, k] = hi[b, k]
            n_inn += 1
            continue
        # undecided: widest scaled edge
        kmax = 0
        wmax = -1.0
        for k in range(d):
            w = (hi[b, k] - lo[b, k]) * scale[k]
            if w > wmax:
                wmax = w
                kmax = k
        if wmax < delta:
            for k in range(d):
                bnd_lo[n_bnd, k] = lo[b, k]
                bnd_hi[n_bnd, k] = hi[b, k]
            bnd_flags[n_bnd] = flags[b]
            n_bnd += 1
            continue
        m = 0.5 * (lo[b, kmax] + hi[b, kmax])
        for k in range(d):
            nxt_lo[n_next, k] = lo[b, k]
            nxt_hi[n_next, k] = hi[b, k]
            nxt_lo[n_next + 1, k] = lo[b, k]
            nxt_hi[n_next + 1, k] = hi[b, k]
        nxt_hi[n_next, kmax] = m
        nxt_lo[n_next + 1, kmax] = m
        nxt_todo[n_next] = flags[b]
        nxt_todo[n_next + 1] = flags[b]
        n_next += 2
    return n_next, n_inn, n_bnd


def pave(
    classify: Classifier,
    box_lo,
    box_hi,
    *,
    scale,
    delta: float,
    names: tuple[str, ...] = (),
    initial_splits=None,
    max_boxes: int = 200_000_000,
    progress: Callable[[float, str], None] | None = None,
) -> Paving:
    """Cover the box [box_lo, box_hi] (d,) by inner and boundary boxes to accuracy δ.

    ``initial_splits`` (d,) optionally cuts the initial box into a uniform grid first
    (cheap, and gives the parallel kernel work from the first level on).
    ``progress(fraction, message)`` is called once per level.
    """
    t0 = time.perf_counter()
    box_lo = np.asarray(box_lo, dtype=np.float64)
    box_hi = np.asarray(box_hi, dtype=np.float64)
    scale = np.ascontiguousarray(scale, dtype=np.float64)
    d = box_lo.shape[0]
    if box_hi.shape != (d,) or scale.shape != (d,):
        raise ValueError("box_lo, box_hi and scale must have the same length d")
    if not (np.isfinite(box_lo).all() and np.isfinite(box_hi).all() and (box_lo < box_hi).all()):
        raise ValueError(f"initial box must be finite with lo < hi, got {box_lo}, {box_hi}")
    if not (delta > 0 and np.isfinite(delta)) or not (scale > 0).all():
        raise ValueError("delta and scale must be positive")
    splits = np.ones(d, dtype=np.int64) if initial_splits is None else np.asarray(initial_splits)
    grids = [np.linspace(box_lo[k], box_hi[k], int(splits[k]) + 1) for k in range(d)]
    mesh_lo = np.stack(np.meshgrid(*[g[:-1] for g in grids], indexing="ij"), -1).reshape(-1, d)
    mesh_hi = np.stack(np.meshgrid(*[g[1:] for g in grids], indexing="ij"), -1).reshape(-1, d)
    lo = np.ascontiguousarray(mesh_lo)
    hi = np.ascontiguousarray(mesh_hi)
    todo = np.full(lo.shape[0], ALL_CONSTRAINTS, dtype=np.int64)
    inner_lo, inner_hi, bnd_lo, bnd_hi, bnd_fl = [], [], [], [], []
    evaluations = 0
    level = 0
    # expected number of levels, for progress: halvings until every scaled edge < delta
    widths = (box_hi - box_lo) * scale / np.maximum(splits, 1)
    expected = max(1, int(np.sum(np.ceil(np.log2(np.maximum(widths / delta, 1.0))))) + 1)
    while lo.shape[0]:
        n = lo.shape[0]
        evaluations += n
        if evaluations > max_boxes:
            raise RuntimeError(f"covering exceeded {max_boxes} box evaluations; increase delta")
        codes = np.empty(n, dtype=np.int8)
        flags = np.zeros(n, dtype=np.int64)
        classify(lo, hi, todo, codes, flags)
        nxt_lo = np.empty((2 * n, d))
        nxt_hi = np.empty((2 * n, d))
        nxt_todo = np.empty(2 * n, dtype=np.int64)
        i_lo = np.empty((n, d))
        i_hi = np.empty((n, d))
        b_lo = np.empty((n, d))
        b_hi = np.empty((n, d))
        b_fl = np.empty(n, dtype=np.int64)
        n_next, n_inn, n_bnd = _sort_level(
            lo, hi, codes, flags, scale, float(delta), nxt_lo, nxt_hi, nxt_todo, i_lo, i_hi, b_lo,
            b_hi, b_fl,
        )  # fmt: skip
        inner_lo.append(i_lo[:n_inn])
        inner_hi.append(i_hi[:n_inn])
        bnd_lo.append(b_lo[:n_bnd])
        bnd_hi.append(b_hi[:n_bnd])
        bnd_fl.append(b_fl[:n_bnd])
        lo = np.ascontiguousarray(nxt_lo[:n_next])
        hi = np.ascontiguousarray(nxt_hi[:n_next])
        todo = np.ascontiguousarray(nxt_todo[:n_next])
        level += 1
        log.debug("level %d: %d boxes, %d inner, %d boundary, %d split", level, n, n_inn,
                  n_bnd, n_next // 2)  # fmt: skip
        if progress is not None:
            progress(min(level / expected, 0.99), f"covering level {level}: {n} boxes")

    def cat(parts, shape):
        return np.ascontiguousarray(np.concatenate(parts)) if parts else np.empty(shape)

    return Paving(
        inner_lo=cat(inner_lo, (0, d)),
        inner_hi=cat(inner_hi, (0, d)),
        boundary_lo=cat(bnd_lo, (0, d)),
        boundary_hi=cat(bnd_hi, (0, d)),
        boundary_flags=np.concatenate(bnd_fl) if bnd_fl else np.empty(0, dtype=np.int64),
        box_lo=box_lo,
        box_hi=box_hi,
        scale=scale,
        delta=float(delta),
        evaluations=evaluations,
        levels=level,
        seconds=time.perf_counter() - t0,
        names=tuple(names),
    )
