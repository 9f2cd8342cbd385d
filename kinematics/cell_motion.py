"""Lipschitz bounds of any cell's kinematics for the certified motion check
(:func:`kinematics.certificate.certify`): per checked pair of a :class:`~kinematics.cell.Cell`,
how fast its clearance can change per unit of each joint of the cell.

Each robot kind bounds how far any point of its links (and moving boxes) moves per unit of
each of its joints (``motion_weights(common)``: the tripod and the planar arm the paper
cell's bounds of :mod:`kinematics.motion_bounds`, a URDF chain from its joint axes and link
offsets). Mounts are fixed and obstacles do not move. A pair's clearance (axis distance
minus radii, or axis to box) changes by at most the motion of its two bodies' points, so its
weight is the sum of the two bodies' rows; for two bodies of one robot the joints on the
common prefix of their joint paths move both rigidly together and count 0. Pairs are
grouped by the robots they join (``a``, ``a–b``, ``a–obstacles``); a group certifies with
the largest weights and the smallest clearance of its pairs.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Protocol, cast

import numpy as np

from .cell import Cell
from .params import ConfigError

_CHUNK = 8192  # configurations per pair_clearances call (memory: chunk × pairs × 8 bytes)


class MovingKind(Protocol):
    """A robot kind with motion bounds (every kind of :mod:`kinematics.robots`)."""

    def motion_weights(self, common: Collection[str] = ()) -> np.ndarray:
        """(n_links + n_boxes, dof) [m per unit of each joint]: bound on how far any point
        of each link (then each moving box) moves; joints in ``common`` count 0."""
        ...


def _weights(robot, common: Collection[str] = ()) -> np.ndarray:
    if not hasattr(robot, "motion_weights"):
        raise ConfigError(f"robots[{robot.name}]: its kind has no motion bounds (motion_weights)")
    return cast(MovingKind, robot).motion_weights(common)


def _common_prefix(a: tuple[str, ...], b: tuple[str, ...]) -> tuple[str, ...]:
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return a[:n]


def _body_refs(cell: Cell) -> list[tuple[int, int, tuple[str, ...]] | None]:
    """Per body of the pair table: (robot index, row of its ``motion_weights``, joint path),
    or None for an obstacle. Rows: a robot's links, then its moving boxes (as the pair
    table's bodies: every robot's links first, then the robots' boxes, then obstacles)."""
    refs: list[tuple[int, int, tuple[str, ...]] | None] = []
    for r_i, r in enumerate(cell.robots):
        refs += [(r_i, k, p) for k, p in enumerate(r.link_joint_paths)]
    for r_i, r in enumerate(cell.robots):
        n = len(r.link_names)
        refs += [(r_i, n + k, p) for k, p in enumerate(getattr(r, "box_joint_paths", ()))]
    refs += [None] * len(cell.obstacles)
    return refs


def cell_pair_weights(cell: Cell) -> tuple[np.ndarray, list[str]]:
    """((P, dof) [m per unit] weights of the checked pairs in :attr:`Cell.pair_names` order,
    (P,) group names)."""
    refs = _body_refs(cell)
    offsets = np.cumsum([0] + [len(r.joints) for r in cell.robots])
    own = [_weights(r) for r in cell.robots]
    caps = [p for p in cell.pairs.checked if p.kind == "capsule-capsule"]
    boxes = [p for p in cell.pairs.checked if p.kind == "capsule-box"]
    out = np.zeros((len(caps) + len(boxes), cell.dof))
    groups: list[str] = []
    for k, p in enumerate(caps + boxes):
        ra, rb = refs[p.a], refs[p.b]
        ends = [x for x in (ra, rb) if x is not None]
        if ra is not None and rb is not None and ra[0] == rb[0]:
            r_i = ra[0]
            w = _weights(cell.robots[r_i], _common_prefix(ra[2], rb[2]))
            out[k, offsets[r_i] : offsets[r_i + 1]] = w[ra[1]] + w[rb[1]]
        else:
            for r_i, row, _ in ends:
                out[k, offsets[r_i] : offsets[r_i + 1]] += own[r_i][row]
        names = sorted(
            {cell.robots[x[0]].name for x in ends}, key=[r.name for r in cell.robots].index
        )
        if len(ends) < 2:
            names.append("obstacles")
        groups.append("–".join(names))
    return out, groups


@dataclass(frozen=True, eq=False)
class CellBounds:
    """Lipschitz weights of a cell's pairs, grouped for :func:`kinematics.certificate.certify`
    (the counterpart of :class:`kinematics.motion_bounds.MotionBounds` for any cell; the
    clearances come from :meth:`Cell.pair_clearances`).

    Attributes:
        cell: the cell.
        names: (G,) group names.
        weights: (G, dof) per group: elementwise max of its pairs' weights [m per unit].
        pair_weights: (P, dof) per pair; pair_group: (P,) group of each pair.
        subpairs: per group, the global pair indices of its pairs.
    """

    cell: Cell
    names: tuple[str, ...]
    weights: np.ndarray
    pair_weights: np.ndarray
    pair_group: np.ndarray
    subpairs: tuple[np.ndarray, ...]

    @property
    def w_all(self) -> np.ndarray:
        """(dof,) weights valid for every pair."""
        if len(self.weights) == 0:
            return np.zeros(self.cell.dof)
        return self.weights.max(axis=0)

    @property
    def n_pairs(self) -> int:
        return len(self.pair_group)

    @property
    def pair_names(self) -> list[str]:
        return self.cell.pair_names

    def clearances(self, q: np.ndarray) -> np.ndarray:
        """(N, P) [m] clearance of every pair (chunked :meth:`Cell.pair_clearances`)."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, self.cell.dof)
        if self.n_pairs == 0:
            return np.full((len(q), 0), np.inf)
        return np.concatenate(
            [self.cell.pair_clearances(q[s : s + _CHUNK]) for s in range(0, len(q), _CHUNK)]
        ) if len(q) else np.zeros((0, self.n_pairs))  # fmt: skip

    def _mask(self, c: np.ndarray) -> np.ndarray:
        """(N, W) uint64: bit p set where pair p's clearance c (N, P) is ≤ 0."""
        words = max(1, (self.n_pairs + 63) // 64)
        hit = np.zeros((len(c), words * 64), dtype=bool)
        hit[:, : c.shape[1]] = c <= 0.0
        return np.packbits(hit, axis=1, bitorder="little").view(np.uint64)

    def check_all(self, q: np.ndarray):
        """(clearance (N,) [m], min pair (N,), collide (N,), mask (N, W)) over all pairs:
        :meth:`Cell.check` (the fast kernel), the colliding pairs of colliding rows from
        :meth:`clearances`."""
        q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, self.cell.dof)
        n = len(q)
        words = max(1, (self.n_pairs + 63) // 64)
        mask = np.zeros((n, words), dtype=np.uint64)
        if self.n_pairs == 0:
            return np.full(n, np.inf), np.zeros(n, np.int64), np.zeros(n, bool), mask
        res = self.cell.check(q)
        cmin = np.asarray(res.clearance, dtype=np.float64)
        hit = np.flatnonzero(cmin <= 0.0)
        if hit.size:
            mask[hit] = self._mask(self.clearances(q[hit]))
        return cmin, np.asarray(res.min_pair, dtype=np.int64), cmin <= 0.0, mask

    def group_eval(self, q: np.ndarray, which: np.ndarray):
        """Clearances of the groups ``which`` (n, G) bool at q (n, dof): c (n, G) [m] (+inf
        where not evaluated), min pair (n, G) global, colliding-pair mask (n, W) global."""
        n, g_n = which.shape
        c = np.full((n, g_n), np.inf)
        pair = np.full((n, g_n), -1, dtype=np.int64)
        rows = np.flatnonzero(which.any(axis=1))
        words = max(1, (self.n_pairs + 63) // 64)
        mask = np.zeros((n, words), dtype=np.uint64)
        if rows.size == 0:
            return c, pair, mask
        cp = self.clearances(q[rows])
        for g in range(g_n):
            sel = self.subpairs[g]
            on = which[rows, g]
            if sel.size == 0 or not on.any():
                continue
            sub = cp[on][:, sel]
            arg = sub.argmin(axis=1)
            c[rows[on], g] = sub[np.arange(len(sub)), arg]
            pair[rows[on], g] = sel[arg]
        cp = np.where(which[rows][:, self.pair_group], cp, np.inf)  # only evaluated groups
        mask[rows] = self._mask(cp)
        return c, pair, mask


def cell_bounds(cell: Cell) -> CellBounds:
    """Group a cell's pairs by the robots they join and compute their Lipschitz weights."""
    pw, keys = cell_pair_weights(cell)
    names = tuple(dict.fromkeys(keys))
    group = np.array([names.index(k) for k in keys], dtype=np.int64)
    weights = np.array([pw[group == g].max(axis=0) for g in range(len(names))])
    weights = weights.reshape(len(names), cell.dof)
    subs = tuple(np.flatnonzero(group == g) for g in range(len(names)))
    return CellBounds(cell, names, weights, pw, group, subs)
