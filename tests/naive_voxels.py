"""Slow, obviously-correct reference implementation of voxel sets (Python sets of tuples)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

Voxel = tuple[int, int, int]


def index_of(x: float, delta: float) -> int:
    """Voxel index of a coordinate: floor(x/δ + 0.5) (same float arithmetic as the kernels)."""
    return math.floor(x / delta + 0.5)


def from_points(points: Iterable[Iterable[float]], delta: float) -> set[Voxel]:
    return {tuple(index_of(float(c), delta) for c in p) for p in points}


def from_indices(ijk: Iterable[Iterable[int]]) -> set[Voxel]:
    return {(int(i), int(j), int(k)) for i, j, k in ijk}


def sorted_indices(s: set[Voxel]) -> np.ndarray:
    return np.array(sorted(s), dtype=np.int64).reshape(-1, 3)


def runs(s: set[Voxel]) -> list[tuple[int, int, int, int]]:
    """Maximal z runs as sorted (i, j, k0, k1) rows."""
    out: list[tuple[int, int, int, int]] = []
    for i, j, k in sorted(s):
        if out and out[-1][0] == i and out[-1][1] == j and out[-1][3] == k - 1:
            out[-1] = (i, j, out[-1][2], k)
        else:
            out.append((i, j, k, k))
    return out


def contains(s: set[Voxel], points: np.ndarray, delta: float) -> np.ndarray:
    res = []
    for p in points:
        if not all(math.isfinite(float(c)) for c in p):
            res.append(False)
            continue
        res.append(tuple(index_of(float(c), delta) for c in p) in s)
    return np.array(res, dtype=bool)


def bounds(s: set[Voxel], delta: float) -> tuple[np.ndarray, np.ndarray]:
    a = sorted_indices(s)
    return (a.min(0) - 0.5) * delta, (a.max(0) + 0.5) * delta


def dense(s: set[Voxel]) -> tuple[np.ndarray, np.ndarray]:
    a = sorted_indices(s)
    lo = a.min(0)
    mask = np.zeros(tuple(a.max(0) - lo + 1), dtype=bool)
    for v in a:
        mask[tuple(v - lo)] = True
    return mask, lo


def from_dense(mask: np.ndarray, origin: np.ndarray) -> set[Voxel]:
    return {tuple(int(c) for c in np.asarray(v) + origin) for v in zip(*np.nonzero(mask))}


def dilated(s: set[Voxel], radius_vox: float) -> set[Voxel]:
    """Voxels whose centre is within radius_vox (in voxel units) of a centre in s."""
    m = int(math.floor(radius_vox))
    offs = [
        (a, b, c)
        for a in range(-m, m + 1)
        for b in range(-m, m + 1)
        for c in range(-m, m + 1)
        if a * a + b * b + c * c <= radius_vox * radius_vox
    ]
    return {(i + a, j + b, k + c) for i, j, k in s for a, b, c in offs}
