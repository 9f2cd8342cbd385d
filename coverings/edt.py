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
def _edt_axis(g, axis):
    """Apply the 1-D transform along ``axis`` of the 3-D float64 array g (in place)."""
    nx, ny, nz = g.shape
    if axis == 0:
        for j in prange(ny):
            f = np.empty(nx)
            d = np.empty(nx)
            v = np.empty(nx, dtype=np.int64)
            z = np.empty(nx + 1)
            for k in range(nz):
                for i in range(nx):
                    f[i] = g[i, j, k]
                _edt_1d(f, nx, d, v, z)
                for i in range(nx):
                    g[i, j, k] = d[i]
    elif axis == 1:
        for i in prange(nx):
            f = np.empty(ny)
            d = np.empty(ny)
            v = np.empty(ny, dtype=np.int64)
            z = np.empty(ny + 1)
            for k in range(nz):
                for j in range(ny):
                    f[j] = g[i, j, k]
                _edt_1d(f, ny, d, v, z)
                for j in range(ny):
                    g[i, j, k] = d[j]
    else:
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
    g = np.where(np.asarray(mask, dtype=bool), 0.0, INF)
    g = np.ascontiguousarray(g)
    for axis in range(3):
        _edt_axis(g, axis)
    return g
