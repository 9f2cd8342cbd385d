"""Exact Euclidean distance transform of a voxel set on its lattice (numba).

Felzenszwalb & Huttenlocher's separable algorithm (lower envelope of parabolas), one pass
per axis. Distances are squared and in voxel units: integers, exact in float64. For every
lattice point of a box, the squared distance to the nearest voxel (centre) of the set.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

INF = 1e30


@njit(cache=True)
def _edt_1d(f, n, d, v, z):
    """d[q] = min_p (q - p)² + f[p] for q < n over the finite f[p] (v, z scratch)."""
    k = -1
    for q in range(n):
        if f[q] >= INF:
            continue
        s = 0.0
        while k >= 0:
            p = v[k]
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * q - 2.0 * p)
            if s <= z[k]:
                k -= 1  # parabola p is nowhere lowest: drop it
            else:
                break
        if k < 0:
            k = 0
            v[0] = q
            z[0] = -INF
        else:
            k += 1
            v[k] = q
            z[k] = s
        z[k + 1] = INF
    if k < 0:
        for q in range(n):
            d[q] = INF
        return
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        p = v[k]
        d[q] = (q - p) * (q - p) + f[p]


@njit(cache=True, parallel=True)
def _edt_last_axis(g):
    """Apply the 1-D transform along the last axis of the C-contiguous 3-D array g (in
    place), in parallel over the first axis."""
    nx, ny, nz = g.shape
    for i in prange(nx):
        f = np.empty(nz)
        d = np.empty(nz)
        v = np.empty(nz, dtype=np.int64)
        z = np.empty(nz + 1)
        for j in range(ny):
            for k in range(nz):
                f[k] = g[i, j, k]
            _edt_1d(f, nz, d, v, z)
            for k in range(nz):
                g[i, j, k] = d[k]


def squared_edt(mask: np.ndarray) -> np.ndarray:
    """(nx, ny, nz) float64 squared distances (voxel units) from every cell of ``mask``'s grid
    to the nearest True cell; INF (1e30) everywhere if the mask is empty."""
    g = np.ascontiguousarray(np.where(np.asarray(mask, dtype=bool), 0.0, INF))
    for axis in range(3):  # one pass per axis, each along a contiguous last axis
        h = np.ascontiguousarray(np.moveaxis(g, axis, 2))
        _edt_last_axis(h)
        g = np.moveaxis(h, 2, axis)
    return np.ascontiguousarray(g)
