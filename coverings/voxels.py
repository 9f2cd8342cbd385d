"""Sparse voxel sets at a fixed step δ (Behera et al., Appl. Sci. 2021, Section 5, eq. 26).

A point x (metres) belongs to voxel ``i = floor(x / δ + 0.5)`` on each axis, so voxel
``(i, j, k)`` is centred at ``(iδ, jδ, kδ)`` and covers ``[(i-½)δ, (i+½)δ)`` per axis. The paper
writes ``[x/δ]``; we round to nearest so that voxel centres are integer multiples of δ.

The paper's "partially ordered set of integers" is stored with three CSR levels, all contiguous
read-only ``int64`` arrays (no Python object per voxel)::

    xs    (nx,)       ascending voxel x indices
    x_ptr (nx+1,)     ys[x_ptr[a]:x_ptr[a+1]] are the y indices of column row xs[a]
    ys    (ny,)       ascending within each x (one entry per (x, y) column)
    y_ptr (ny+1,)     runs[y_ptr[c]:y_ptr[c+1]] are the z runs of column c
    runs  (nr, 2)     inclusive z ranges [k0, k1], ascending, maximal (non-adjacent)

Set operations merge run lists (O(runs)); membership is a binary search per level. The kernels
are numba ``@njit(cache=True)`` functions on plain arrays behind validating Python methods.
"""

from __future__ import annotations

import json
import logging
import math
import os
import types
from typing import Any

import numpy as np
from numba import njit, prange

from .npz_file import CoveringFileError, read_verified, write_verified

__all__ = ["INDEX_MAX", "INDEX_MIN", "SCHEMA_VERSION", "VoxelSet"]

log = logging.getLogger(__name__)

_BITS = 21
_OFF = 1 << (_BITS - 1)
_MASK = (1 << _BITS) - 1
#: Smallest and largest voxel index per axis (21-bit packed keys).
INDEX_MIN = -_OFF
INDEX_MAX = _OFF - 1
#: Version of the ``.npz`` layout written by :meth:`VoxelSet.save` (2: with a content hash).
SCHEMA_VERSION = 2
_SCHEMA_NAME = "multirobot.voxelset"
_ARRAY_KEYS = ("xs", "x_ptr", "ys", "y_ptr", "runs")
_CHUNK_KEYS = 1 << 23  # voxel keys generated per chunk in transformed()

_OP_UNION, _OP_INTERSECTION, _OP_DIFFERENCE = 0, 1, 2
_PARALLEL_MIN = 1 << 15  # work items below which the serial build of a kernel is used


class _DualKernel:
    """A kernel compiled twice: ``parallel=True`` (prange) and serial, chosen by work size.

    Launching a parallel region costs µs to ms (much more on a loaded machine), which
    dominates small calls. The serial build is a clone with its own qualname, hence its own
    numba cache file.
    """

    def __init__(self, fn: Any, size_arg: int) -> None:
        self.par = njit(cache=True, parallel=True)(fn)
        clone = types.FunctionType(
            fn.__code__, fn.__globals__, fn.__name__ + "_serial", fn.__defaults__, fn.__closure__
        )
        clone.__qualname__ = fn.__qualname__ + "_serial"
        self.ser = njit(cache=True)(clone)
        self.size_arg = size_arg
        self.__doc__ = fn.__doc__

    def __call__(self, *args: Any, work: int | None = None) -> Any:
        n = args[self.size_arg].shape[0] if work is None else work
        return (self.par if n >= _PARALLEL_MIN else self.ser)(*args)


def _dual_njit(size_arg: int = 0) -> Any:
    """Decorator: :class:`_DualKernel`; work size = ``args[size_arg].shape[0]`` by default."""
    return lambda fn: _DualKernel(fn, size_arg)


# ----------------------------------------------------------------------------------------------
# numba kernels (private; contiguous int64 / float64 arrays, no validation)
# ----------------------------------------------------------------------------------------------


@_dual_njit(0)
def _kernel_keys_from_points(points, delta):
    """(N,3) float64 metres -> (N,) packed int64 keys, #non-finite, #out-of-range."""
    n = points.shape[0]
    keys = np.empty(n, np.int64)
    flag = np.zeros(n, np.uint8)  # 1 = non-finite, 2 = out of range
    lo = float(INDEX_MIN)
    hi = float(INDEX_MAX)
    for p in prange(n):
        key = 0
        for a in range(3):
            f = np.floor(points[p, a] / delta + 0.5)
            if not math.isfinite(f):
                flag[p] = 1
            elif f < lo or f > hi:
                if flag[p] == 0:
                    flag[p] = 2
            else:
                key = (key << _BITS) | (int(f) + _OFF)
        keys[p] = key
    n_bad = 0
    n_out = 0
    for p in range(n):
        if flag[p] == 1:
            n_bad += 1
        elif flag[p] == 2:
            n_out += 1
    return keys, n_bad, n_out


@_dual_njit(0)
def _kernel_keys_from_indices(ijk):
    """(N,3) int64 -> (N,) packed keys, #out-of-range."""
    n = ijk.shape[0]
    keys = np.empty(n, np.int64)
    flag = np.zeros(n, np.uint8)
    for p in prange(n):
        key = 0
        for a in range(3):
            v = ijk[p, a]
            if v < INDEX_MIN or v > INDEX_MAX:
                flag[p] = 1
            else:
                key = (key << _BITS) | (v + _OFF)
        keys[p] = key
    return keys, int(flag.sum())


@njit(cache=True)
def _kernel_build_from_sorted_keys(keys):
    """Sorted packed keys (duplicates allowed) -> xs, x_ptr, ys, y_ptr, runs."""
    n = keys.shape[0]
    nx = 0
    ny = 0
    nr = 0
    pi = -1
    pj = -1
    pk = -1
    first = True
    for p in range(n):
        key = keys[p]
        i = key >> (2 * _BITS)
        j = (key >> _BITS) & _MASK
        k = key & _MASK
        if first or i != pi:
            nx += 1
            ny += 1
            nr += 1
        elif j != pj:
            ny += 1
            nr += 1
        elif k == pk:
            continue
        elif k != pk + 1:
            nr += 1
        first = False
        pi, pj, pk = i, j, k
    xs = np.empty(nx, np.int64)
    x_ptr = np.empty(nx + 1, np.int64)
    ys = np.empty(ny, np.int64)
    y_ptr = np.empty(ny + 1, np.int64)
    runs = np.empty((nr, 2), np.int64)
    ax = -1
    ay = -1
    ar = -1
    first = True
    for p in range(n):
        key = keys[p]
        i = key >> (2 * _BITS)
        j = (key >> _BITS) & _MASK
        k = key & _MASK
        if first or i != pi:
            ax += 1
            xs[ax] = i - _OFF
            x_ptr[ax] = ay + 1
            ay += 1
            ys[ay] = j - _OFF
            y_ptr[ay] = ar + 1
            ar += 1
            runs[ar, 0] = k - _OFF
        elif j != pj:
            ay += 1
            ys[ay] = j - _OFF
            y_ptr[ay] = ar + 1
            ar += 1
            runs[ar, 0] = k - _OFF
        elif k == pk:
            continue
        elif k != pk + 1:
            ar += 1
            runs[ar, 0] = k - _OFF
        runs[ar, 1] = k - _OFF
        first = False
        pi, pj, pk = i, j, k
    x_ptr[nx] = ny
    y_ptr[ny] = nr
    return xs, x_ptr, ys, y_ptr, runs


@njit(cache=True)
def _kernel_column_x(xs, x_ptr):
    """Per-column x index, (ny,)."""
    ny = x_ptr[-1]
    cx = np.empty(ny, np.int64)
    for a in range(xs.shape[0]):
        for c in range(x_ptr[a], x_ptr[a + 1]):
            cx[c] = xs[a]
    return cx


@njit(cache=True)
def _kernel_rows_from_columns(cx):
    """Ascending per-column x (ny,) -> xs, x_ptr."""
    ny = cx.shape[0]
    nx = 0
    for c in range(ny):
        if c == 0 or cx[c] != cx[c - 1]:
            nx += 1
    xs = np.empty(nx, np.int64)
    x_ptr = np.empty(nx + 1, np.int64)
    a = -1
    for c in range(ny):
        if c == 0 or cx[c] != cx[c - 1]:
            a += 1
            xs[a] = cx[c]
            x_ptr[a] = c
    x_ptr[nx] = ny
    return xs, x_ptr


@njit(cache=True)
def _merge_column(ra, a0, a1, rb, b0, b1, op, out, nout):
    """Boolean op on two sorted maximal run lists; appends maximal runs to out, returns nout."""
    big = np.int64(1) << 62
    ia = a0
    ib = b0
    in_a = False
    in_b = False
    cur = False
    start = np.int64(0)
    while True:
        if ia < a1:
            na = ra[ia, 1] + 1 if in_a else ra[ia, 0]
        else:
            na = big
        if ib < b1:
            nb = rb[ib, 1] + 1 if in_b else rb[ib, 0]
        else:
            nb = big
        x = min(na, nb)
        if x == big:
            break
        if na == x:
            if in_a:
                in_a = False
                ia += 1
            else:
                in_a = True
        if nb == x:
            if in_b:
                in_b = False
                ib += 1
            else:
                in_b = True
        if op == 0:
            o = in_a or in_b
        elif op == 1:
            o = in_a and in_b
        else:
            o = in_a and not in_b
        if o != cur:
            if o:
                start = x
            else:
                out[nout, 0] = start
                out[nout, 1] = x - 1
                nout += 1
            cur = o
        if op != 0 and ia >= a1:
            break
    return nout


@njit(cache=True)
def _kernel_setop(cxa, ysa, pa, ra, cxb, ysb, pb, rb, op):
    """Column-wise merge of two sets -> (cx, ys, y_ptr, runs) of the result."""
    na = ysa.shape[0]
    nb = ysb.shape[0]
    cx = np.empty(na + nb, np.int64)
    cy = np.empty(na + nb, np.int64)
    ptr = np.empty(na + nb + 1, np.int64)
    out = np.empty((ra.shape[0] + rb.shape[0], 2), np.int64)
    nc = 0
    nout = 0
    ca = 0
    cb = 0
    while ca < na or cb < nb:
        if ca < na and cb < nb:
            if cxa[ca] < cxb[cb] or (cxa[ca] == cxb[cb] and ysa[ca] < ysb[cb]):
                side = 0
            elif cxa[ca] == cxb[cb] and ysa[ca] == ysb[cb]:
                side = 2
            else:
                side = 1
        elif ca < na:
            side = 0
            if op == 1:
                break
        else:
            side = 1
            if op != 0:
                break
        start = nout
        if side == 0:
            if op != 1:
                for r in range(pa[ca], pa[ca + 1]):
                    out[nout, 0] = ra[r, 0]
                    out[nout, 1] = ra[r, 1]
                    nout += 1
            x = cxa[ca]
            y = ysa[ca]
            ca += 1
        elif side == 1:
            if op == 0:
                for r in range(pb[cb], pb[cb + 1]):
                    out[nout, 0] = rb[r, 0]
                    out[nout, 1] = rb[r, 1]
                    nout += 1
            x = cxb[cb]
            y = ysb[cb]
            cb += 1
        else:
            nout = _merge_column(ra, pa[ca], pa[ca + 1], rb, pb[cb], pb[cb + 1], op, out, nout)
            x = cxa[ca]
            y = ysa[ca]
            ca += 1
            cb += 1
        if nout > start:
            cx[nc] = x
            cy[nc] = y
            ptr[nc] = start
            nc += 1
    ptr[nc] = nout
    return cx[:nc].copy(), cy[:nc].copy(), ptr[: nc + 1].copy(), out[:nout].copy()


@njit(cache=True)
def _search_le(a, lo, hi, v):
    """Largest index q in [lo, hi) with a[q] <= v, or lo - 1."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@njit(cache=True)
def _lookup(xs, x_ptr, ys, y_ptr, runs, i, j, k):
    """True if voxel (i, j, k) is in the set (three binary searches)."""
    a = _search_le(xs, 0, xs.shape[0], i)
    if a < 0 or xs[a] != i:
        return False
    c = _search_le(ys, x_ptr[a], x_ptr[a + 1], j)
    if c < x_ptr[a] or ys[c] != j:
        return False
    lo = y_ptr[c]
    hi = y_ptr[c + 1]
    while lo < hi:  # last run with k0 <= k
        mid = (lo + hi) >> 1
        if runs[mid, 0] <= k:
            lo = mid + 1
        else:
            hi = mid
    r = lo - 1
    return r >= y_ptr[c] and k <= runs[r, 1]


@_dual_njit(5)
def _kernel_contains_points(xs, x_ptr, ys, y_ptr, runs, points, delta):
    n = points.shape[0]
    res = np.zeros(n, np.bool_)
    lo = float(INDEX_MIN)
    hi = float(INDEX_MAX)
    for p in prange(n):
        fi = np.floor(points[p, 0] / delta + 0.5)
        fj = np.floor(points[p, 1] / delta + 0.5)
        fk = np.floor(points[p, 2] / delta + 0.5)
        if lo <= fi <= hi and lo <= fj <= hi and lo <= fk <= hi:  # False for NaN too
            res[p] = _lookup(xs, x_ptr, ys, y_ptr, runs, int(fi), int(fj), int(fk))
    return res


@_dual_njit(5)
def _kernel_contains_indices(xs, x_ptr, ys, y_ptr, runs, ijk):
    n = ijk.shape[0]
    res = np.zeros(n, np.bool_)
    for p in prange(n):
        res[p] = _lookup(xs, x_ptr, ys, y_ptr, runs, ijk[p, 0], ijk[p, 1], ijk[p, 2])
    return res


@njit(cache=True)
def _kernel_to_indices(xs, x_ptr, ys, y_ptr, runs, count):
    out = np.empty((count, 3), np.int64)
    q = 0
    for a in range(xs.shape[0]):
        for c in range(x_ptr[a], x_ptr[a + 1]):
            for r in range(y_ptr[c], y_ptr[c + 1]):
                for k in range(runs[r, 0], runs[r, 1] + 1):
                    out[q, 0] = xs[a]
                    out[q, 1] = ys[c]
                    out[q, 2] = k
                    q += 1
    return out


@njit(cache=True)
def _kernel_runs_table(xs, x_ptr, ys, y_ptr, runs):
    nr = runs.shape[0]
    out = np.empty((nr, 4), np.int64)
    for a in range(xs.shape[0]):
        for c in range(x_ptr[a], x_ptr[a + 1]):
            for r in range(y_ptr[c], y_ptr[c + 1]):
                out[r, 0] = xs[a]
                out[r, 1] = ys[c]
                out[r, 2] = runs[r, 0]
                out[r, 3] = runs[r, 1]
    return out


@njit(cache=True)
def _kernel_to_dense(xs, x_ptr, ys, y_ptr, runs, origin, shape):
    mask = np.zeros((shape[0], shape[1], shape[2]), np.bool_)
    for a in range(xs.shape[0]):
        for c in range(x_ptr[a], x_ptr[a + 1]):
            for r in range(y_ptr[c], y_ptr[c + 1]):
                for k in range(runs[r, 0], runs[r, 1] + 1):
                    mask[xs[a] - origin[0], ys[c] - origin[1], k - origin[2]] = True
    return mask


@njit(cache=True)
def _kernel_from_dense(mask, origin):
    """C-ordered bool mask (nx,ny,nz) with index origin -> xs, x_ptr, ys, y_ptr, runs."""
    nx, ny, nz = mask.shape
    cx = 0
    cc = 0
    cr = 0
    for i in range(nx):
        row = False
        for j in range(ny):
            col = False
            prev = False
            for k in range(nz):
                v = mask[i, j, k]
                if v and not prev:
                    cr += 1
                    col = True
                prev = v
            if col:
                cc += 1
                row = True
        if row:
            cx += 1
    xs = np.empty(cx, np.int64)
    x_ptr = np.empty(cx + 1, np.int64)
    ys = np.empty(cc, np.int64)
    y_ptr = np.empty(cc + 1, np.int64)
    runs = np.empty((cr, 2), np.int64)
    ax = 0
    ac = 0
    ar = 0
    for i in range(nx):
        c_row = ac
        for j in range(ny):
            r_col = ar
            prev = False
            for k in range(nz):
                v = mask[i, j, k]
                if v and not prev:
                    runs[ar, 0] = origin[2] + k
                elif prev and not v:
                    runs[ar, 1] = origin[2] + k - 1
                    ar += 1
                prev = v
            if prev:
                runs[ar, 1] = origin[2] + nz - 1
                ar += 1
            if ar > r_col:
                ys[ac] = origin[1] + j
                y_ptr[ac] = r_col
                ac += 1
        if ac > c_row:
            xs[ax] = origin[0] + i
            x_ptr[ax] = c_row
            ax += 1
    x_ptr[cx] = cc
    y_ptr[cc] = cr
    return xs, x_ptr, ys, y_ptr, runs


@_dual_njit(0)
def _kernel_transform_keys(rt, r0, r1, offs, delta, rot, trans):
    """Packed keys of rot @ (centre + sub-cell offset) + trans for the voxels of runs r0..r1.

    rt: (nr,4) runs table; offs: (m,3) sub-cell offsets in metres. Returns keys, #out-of-range.
    """
    m = offs.shape[0]
    nrun = r1 - r0
    start = np.empty(nrun + 1, np.int64)
    start[0] = 0
    for q in range(nrun):
        start[q + 1] = start[q] + (rt[r0 + q, 3] - rt[r0 + q, 2] + 1) * m
    keys = np.empty(start[nrun], np.int64)
    lo = float(INDEX_MIN)
    hi = float(INDEX_MAX)
    n_out = np.zeros(nrun, np.int64)
    for q in prange(nrun):
        r = r0 + q
        cx = rt[r, 0] * delta
        cy = rt[r, 1] * delta
        pos = start[q]
        for k in range(rt[r, 2], rt[r, 3] + 1):
            cz = k * delta
            for s in range(m):
                px = cx + offs[s, 0]
                py = cy + offs[s, 1]
                pz = cz + offs[s, 2]
                key = 0
                for a in range(3):
                    w = rot[a, 0] * px + rot[a, 1] * py + rot[a, 2] * pz + trans[a]
                    f = np.floor(w / delta + 0.5)
                    if f < lo or f > hi:
                        n_out[q] += 1
                        f = 0.0
                    key = (key << _BITS) | (int(f) + _OFF)
                keys[pos] = key
                pos += 1
    return keys, int(n_out.sum())


@njit(cache=True)
def _kernel_dilate_runs(rt, offs_xy, half):
    """Runs shifted by each (di, dj) and widened by half[t] on both sides -> (n,4) table."""
    nr = rt.shape[0]
    m = offs_xy.shape[0]
    out = np.empty((nr * m, 4), np.int64)
    q = 0
    for r in range(nr):
        for t in range(m):
            out[q, 0] = rt[r, 0] + offs_xy[t, 0]
            out[q, 1] = rt[r, 1] + offs_xy[t, 1]
            out[q, 2] = rt[r, 2] - half[t]
            out[q, 3] = rt[r, 3] + half[t]
            q += 1
    return out


@njit(cache=True)
def _kernel_build_from_sorted_runs(tab):
    """(n,4) runs table sorted by (i, j, k0), overlaps allowed -> xs, x_ptr, ys, y_ptr, runs."""
    n = tab.shape[0]
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    ptr = np.empty(n + 1, np.int64)
    runs = np.empty((n, 2), np.int64)
    nc = 0
    nr = 0
    for p in range(n):
        i = tab[p, 0]
        j = tab[p, 1]
        if nc == 0 or i != cx[nc - 1] or j != cy[nc - 1]:
            cx[nc] = i
            cy[nc] = j
            ptr[nc] = nr
            nc += 1
            runs[nr, 0] = tab[p, 2]
            runs[nr, 1] = tab[p, 3]
            nr += 1
        elif tab[p, 2] <= runs[nr - 1, 1] + 1:
            runs[nr - 1, 1] = max(runs[nr - 1, 1], tab[p, 3])
        else:
            runs[nr, 0] = tab[p, 2]
            runs[nr, 1] = tab[p, 3]
            nr += 1
    ptr[nc] = nr
    return cx[:nc].copy(), cy[:nc].copy(), ptr[: nc + 1].copy(), runs[:nr].copy()


@njit(cache=True)
def _kernel_validate(xs, x_ptr, ys, y_ptr, runs):
    """Structural check. Returns (code, position); code 0 = valid."""
    nx = xs.shape[0]
    ny = ys.shape[0]
    nr = runs.shape[0]
    if x_ptr.shape[0] != nx + 1:
        return 1, -1
    if y_ptr.shape[0] != ny + 1:
        return 2, -1
    if x_ptr[0] != 0 or x_ptr[nx] != ny:
        return 3, -1
    if y_ptr[0] != 0 or y_ptr[ny] != nr:
        return 4, -1
    for a in range(nx):
        if x_ptr[a + 1] <= x_ptr[a]:
            return 5, a
        if a > 0 and xs[a] <= xs[a - 1]:
            return 6, a
        if xs[a] < INDEX_MIN or xs[a] > INDEX_MAX:
            return 12, a
    for c in range(ny):
        if y_ptr[c + 1] <= y_ptr[c]:
            return 7, c
        if ys[c] < INDEX_MIN or ys[c] > INDEX_MAX:
            return 12, c
    for a in range(nx):
        for c in range(x_ptr[a] + 1, x_ptr[a + 1]):
            if ys[c] <= ys[c - 1]:
                return 8, c
    for c in range(ny):
        for r in range(y_ptr[c], y_ptr[c + 1]):
            if runs[r, 1] < runs[r, 0]:
                return 9, r
            if runs[r, 0] < INDEX_MIN or runs[r, 1] > INDEX_MAX:
                return 12, r
            if r > y_ptr[c] and runs[r, 0] <= runs[r - 1, 1] + 1:
                return 10, r
    return 0, -1


_VALIDATION_MESSAGES = {
    1: "len(x_ptr) != len(xs) + 1",
    2: "len(y_ptr) != len(ys) + 1",
    3: "inconsistent pointers: x_ptr must start at 0 and end at len(ys)",
    4: "inconsistent pointers: y_ptr must start at 0 and end at len(runs)",
    5: "x_ptr not strictly increasing (empty or negative x row) at row {pos}",
    6: "xs not strictly ascending at row {pos}",
    7: "y_ptr not strictly increasing (empty or negative column) at column {pos}",
    8: "ys not strictly ascending within an x row at column {pos}",
    9: "run {pos} has k1 < k0",
    10: "runs not sorted, overlapping or not maximal (adjacent) at run {pos}",
    12: "index out of the representable range [{lo}, {hi}] at entry {pos}",
}


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def _check_delta(delta: float) -> float:
    d = float(delta)
    if not (math.isfinite(d) and d > 0.0):
        raise ValueError(f"voxel step delta must be a positive finite length (m), got {delta!r}")
    return d


def _as_n3(a: Any, dtype: type, name: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if dtype is np.int64 and arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be an integer array, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _sort_keys(keys: np.ndarray) -> np.ndarray:
    keys.sort()
    return keys


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


# ----------------------------------------------------------------------------------------------
# VoxelSet
# ----------------------------------------------------------------------------------------------


class VoxelSet:
    """Immutable sparse set of voxels of step ``delta`` (m); CSR layout described in the module.

    Voxel ``(i, j, k)`` is the cell ``[(i-½)δ, (i+½)δ) × [(j-½)δ, (j+½)δ) × [(k-½)δ, (k+½)δ)``
    centred at ``(iδ, jδ, kδ)`` (the paper's ``[x/δ]``, rounded to nearest). Indices are limited
    to ``[INDEX_MIN, INDEX_MAX] = [-2**20, 2**20 - 1]`` per axis (±1048 m at δ = 1 mm).

    Construct with :meth:`from_points`, :meth:`from_indices`, :meth:`from_dense`,
    :meth:`from_arrays`, :meth:`empty` or :meth:`load`. ``frame`` is an optional label of the
    coordinate frame the set is expressed in; binary operations refuse to mix two different
    non-``None`` frames.
    """

    __slots__ = ("_xs", "_x_ptr", "_ys", "_y_ptr", "_runs", "_delta", "_frame", "_count")
    _xs: np.ndarray
    _x_ptr: np.ndarray
    _ys: np.ndarray
    _y_ptr: np.ndarray
    _runs: np.ndarray
    _delta: float
    _frame: str | None
    _count: int

    # construction ------------------------------------------------------------------------------

    @classmethod
    def _raw(cls, xs, x_ptr, ys, y_ptr, runs, delta: float, frame: str | None) -> VoxelSet:
        self = object.__new__(cls)
        arrays = [np.ascontiguousarray(a, dtype=np.int64) for a in (xs, x_ptr, ys, y_ptr, runs)]
        arrays[4] = arrays[4].reshape(-1, 2)
        _readonly(*arrays)
        set_ = object.__setattr__
        for name, a in zip(("_xs", "_x_ptr", "_ys", "_y_ptr", "_runs"), arrays):
            set_(self, name, a)
        set_(self, "_delta", float(delta))
        set_(self, "_frame", None if frame is None else str(frame))
        r = arrays[4]
        set_(self, "_count", int((r[:, 1] - r[:, 0] + 1).sum()) if r.shape[0] else 0)
        return self

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError(
            "construct a VoxelSet with VoxelSet.from_points / from_indices / from_dense / "
            "from_arrays / empty / load"
        )

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("VoxelSet is immutable")

    def __delattr__(self, name: str) -> None:
        raise AttributeError("VoxelSet is immutable")

    def __reduce__(self):
        return (
            _rebuild,
            (self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, self._delta, self._frame),
        )

    @classmethod
    def empty(cls, delta: float, *, frame: str | None = None) -> VoxelSet:
        """The empty set at step ``delta`` (m)."""
        z = np.zeros(0, np.int64)
        return cls._raw(
            z,
            np.zeros(1, np.int64),
            z,
            np.zeros(1, np.int64),
            np.zeros((0, 2), np.int64),
            _check_delta(delta),
            frame,
        )

    @classmethod
    def _from_keys(cls, keys: np.ndarray, delta: float, frame: str | None) -> VoxelSet:
        keys = _sort_keys(keys)
        return cls._raw(*_kernel_build_from_sorted_keys(keys), delta, frame)  # type: ignore[call-arg]

    @classmethod
    def from_points(cls, points: Any, delta: float, *, frame: str | None = None) -> VoxelSet:
        """Voxels containing ``points`` (N,3) float64 metres; index ``floor(x/δ + 0.5)``.

        Raises ``ValueError`` for non-finite points or indices outside ``[INDEX_MIN, INDEX_MAX]``.
        """
        delta = _check_delta(delta)
        pts = _as_n3(points, np.float64, "points")
        if pts.shape[0] == 0:
            return cls.empty(delta, frame=frame)
        keys, n_bad, n_out = _kernel_keys_from_points(pts, delta)
        if n_bad:
            raise ValueError(f"points contain {n_bad} rows with non-finite coordinates")
        if n_out:
            lim = INDEX_MAX * delta
            raise ValueError(
                f"{n_out} points map to voxel indices outside [{INDEX_MIN}, {INDEX_MAX}] "
                f"(|x| <= {lim:.6g} m at delta = {delta * 1e3:g} mm); max |x| = "
                f"{np.abs(pts).max():.6g} m"
            )
        return cls._from_keys(keys, delta, frame)

    @classmethod
    def from_indices(cls, ijk: Any, delta: float, *, frame: str | None = None) -> VoxelSet:
        """Set of integer voxel indices ``ijk`` (N,3); duplicates and any order allowed."""
        delta = _check_delta(delta)
        idx = _as_n3(ijk, np.int64, "ijk")
        if idx.shape[0] == 0:
            return cls.empty(delta, frame=frame)
        keys, n_out = _kernel_keys_from_indices(idx)
        if n_out:
            raise ValueError(
                f"{n_out} voxel indices outside [{INDEX_MIN}, {INDEX_MAX}] "
                f"(min {idx.min()}, max {idx.max()})"
            )
        return cls._from_keys(keys, delta, frame)

    @classmethod
    def from_dense(
        cls, mask: Any, origin_index: Any, delta: float, *, frame: str | None = None
    ) -> VoxelSet:
        """Set from a boolean grid ``mask`` (nx,ny,nz); ``mask[a,b,c]`` is voxel origin+(a,b,c).

        Fast path for callers that rasterise into dense grids (one linear scan, numba).
        """
        delta = _check_delta(delta)
        m = np.asarray(mask)
        if m.ndim != 3:
            raise ValueError(f"mask must be 3-D (nx, ny, nz), got shape {m.shape}")
        if m.dtype != np.bool_:
            raise ValueError(f"mask must be a boolean array, got dtype {m.dtype}")
        m = np.ascontiguousarray(m)
        org = np.asarray(origin_index)
        if org.shape != (3,) or not np.issubdtype(org.dtype, np.integer):
            raise ValueError(f"origin_index must be 3 integers, got {origin_index!r}")
        org = org.astype(np.int64)
        top = org + np.asarray(m.shape, np.int64) - 1
        if (org < INDEX_MIN).any() or (top > INDEX_MAX).any():
            raise ValueError(
                f"dense grid spans indices {org.tolist()}..{top.tolist()}, outside "
                f"[{INDEX_MIN}, {INDEX_MAX}]"
            )
        return cls._raw(*_kernel_from_dense(m, org), delta, frame)  # type: ignore[call-arg]

    @classmethod
    def from_arrays(
        cls,
        xs: Any,
        x_ptr: Any,
        ys: Any,
        y_ptr: Any,
        runs: Any,
        delta: float,
        *,
        frame: str | None = None,
    ) -> VoxelSet:
        """Set from the CSR arrays (copied and validated; ``ValueError`` says what is wrong)."""
        delta = _check_delta(delta)
        arrs = []
        for name, a, nd in zip(_ARRAY_KEYS, (xs, x_ptr, ys, y_ptr, runs), (1, 1, 1, 1, 2)):
            arr = np.asarray(a)
            if arr.ndim != nd or (nd == 2 and arr.shape[1] != 2):
                want = "(n, 2)" if nd == 2 else "1-D"
                raise ValueError(f"array {name!r} must be {want}, got shape {arr.shape}")
            if arr.size and not np.issubdtype(arr.dtype, np.integer):
                raise ValueError(f"array {name!r} must be integer, got dtype {arr.dtype}")
            arrs.append(np.array(arr, dtype=np.int64, order="C"))
        code, pos = _kernel_validate(*arrs)
        if code:
            msg = _VALIDATION_MESSAGES[code].format(pos=pos, lo=INDEX_MIN, hi=INDEX_MAX)
            raise ValueError(f"invalid voxel set arrays: {msg}")
        return cls._raw(*arrs, delta, frame)  # type: ignore[arg-type,call-arg]

    # accessors ---------------------------------------------------------------------------------

    @property
    def xs(self) -> np.ndarray:
        """(nx,) int64 ascending x indices (read-only)."""
        return self._xs

    @property
    def x_ptr(self) -> np.ndarray:
        """(nx+1,) int64 pointers into :attr:`ys` (read-only)."""
        return self._x_ptr

    @property
    def ys(self) -> np.ndarray:
        """(ny,) int64 y index of each (x, y) column (read-only)."""
        return self._ys

    @property
    def y_ptr(self) -> np.ndarray:
        """(ny+1,) int64 pointers into :attr:`runs` (read-only)."""
        return self._y_ptr

    @property
    def runs(self) -> np.ndarray:
        """(nr,2) int64 inclusive maximal z runs [k0, k1] (read-only)."""
        return self._runs

    @property
    def delta(self) -> float:
        """Voxel step δ in metres."""
        return self._delta

    @property
    def frame(self) -> str | None:
        """Label of the coordinate frame, or None."""
        return self._frame

    @property
    def count(self) -> int:
        """Number of voxels."""
        return self._count

    def __len__(self) -> int:
        return self._count

    @property
    def n_runs(self) -> int:
        """Number of maximal z runs."""
        return int(self._runs.shape[0])

    @property
    def n_columns(self) -> int:
        """Number of non-empty (x, y) columns."""
        return int(self._ys.shape[0])

    @property
    def volume(self) -> float:
        """Total volume count·δ³ in m³."""
        return self._count * self._delta**3

    @property
    def is_empty(self) -> bool:
        """True if the set has no voxel."""
        return self._count == 0

    def __bool__(self) -> bool:
        return self._count > 0

    def with_frame(self, frame: str | None) -> VoxelSet:
        """Same voxels with another frame label (arrays shared)."""
        return type(self)._raw(
            self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, self._delta, frame
        )

    def index_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min_ijk, max_ijk) (3,) int64 inclusive voxel index bounds; ValueError if empty."""
        if self.is_empty:
            raise ValueError("bounds of an empty VoxelSet are undefined")
        lo = np.array([self._xs[0], self._ys.min(), self._runs[:, 0].min()], np.int64)
        hi = np.array([self._xs[-1], self._ys.max(), self._runs[:, 1].max()], np.int64)
        return lo, hi

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min_xyz, max_xyz) (3,) float64 metres of the voxel *cells*; ValueError if empty."""
        lo, hi = self.index_bounds()
        return (lo - 0.5) * self._delta, (hi + 0.5) * self._delta

    # conversions -------------------------------------------------------------------------------

    def to_indices(self) -> np.ndarray:
        """(n,3) int64 voxel indices sorted by x, then y, then z."""
        return _kernel_to_indices(
            self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, self._count
        )

    def to_points(self) -> np.ndarray:
        """(n,3) float64 voxel centres in metres (same order as :meth:`to_indices`)."""
        return self.to_indices() * self._delta

    def runs_table(self) -> np.ndarray:
        """(n_runs,4) int64 rows [i, j, k0, k1] (inclusive), sorted."""
        return _kernel_runs_table(self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs)

    def to_dense(self) -> tuple[np.ndarray, np.ndarray]:
        """(mask (nx,ny,nz) bool, origin_index (3,) int64) over the index bounding box.

        Allocates the whole bounding box (one byte per voxel).

        ``mask[a,b,c]`` is voxel ``origin_index + (a,b,c)``; an empty set gives a (0,0,0) mask.
        """
        if self.is_empty:
            return np.zeros((0, 0, 0), np.bool_), np.zeros(3, np.int64)
        lo, hi = self.index_bounds()
        shape = hi - lo + 1
        return _kernel_to_dense(
            self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, lo, shape
        ), lo

    # set algebra -------------------------------------------------------------------------------

    def _check_compatible(self, other: Any, op: str) -> str | None:
        if not isinstance(other, VoxelSet):
            raise TypeError(f"{op} needs another VoxelSet, got {type(other).__name__}")
        if other._delta != self._delta:
            raise ValueError(
                f"{op} of voxel sets with different steps: delta = {self._delta!r} m "
                f"({self._delta * 1e3:g} mm) vs {other._delta!r} m ({other._delta * 1e3:g} mm)"
            )
        if self._frame is not None and other._frame is not None and self._frame != other._frame:
            raise ValueError(
                f"{op} of voxel sets in different frames: {self._frame!r} vs {other._frame!r}"
            )
        return self._frame if self._frame is not None else other._frame

    def _setop(self, other: VoxelSet, op: int, name: str) -> VoxelSet:
        frame = self._check_compatible(other, name)
        cxa = _kernel_column_x(self._xs, self._x_ptr)
        cxb = _kernel_column_x(other._xs, other._x_ptr)
        cx, cy, ptr, runs = _kernel_setop(
            cxa, self._ys, self._y_ptr, self._runs, cxb, other._ys, other._y_ptr, other._runs, op
        )
        xs, x_ptr = _kernel_rows_from_columns(cx)
        return type(self)._raw(xs, x_ptr, cy, ptr, runs, self._delta, frame)

    def union(self, other: VoxelSet) -> VoxelSet:
        """Voxels in ``self`` or ``other`` (same δ required); O(runs)."""
        return self._setop(other, _OP_UNION, "union")

    def intersection(self, other: VoxelSet) -> VoxelSet:
        """Voxels in both sets (same δ required); O(runs)."""
        return self._setop(other, _OP_INTERSECTION, "intersection")

    def difference(self, other: VoxelSet) -> VoxelSet:
        """Voxels in ``self`` but not in ``other`` (same δ required); O(runs)."""
        return self._setop(other, _OP_DIFFERENCE, "difference")

    def __or__(self, other: VoxelSet) -> VoxelSet:
        return self.union(other)

    def __and__(self, other: VoxelSet) -> VoxelSet:
        return self.intersection(other)

    def __sub__(self, other: VoxelSet) -> VoxelSet:
        return self.difference(other)

    def issubset(self, other: VoxelSet) -> bool:
        """True if every voxel of ``self`` is in ``other``."""
        return self.difference(other).is_empty

    # membership --------------------------------------------------------------------------------

    def contains(self, points: Any) -> np.ndarray:
        """(N,) bool: does the voxel containing each point (N,3) m belong to the set.

        Non-finite or out-of-range points give False.
        """
        pts = _as_n3(points, np.float64, "points")
        return _kernel_contains_points(
            self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, pts, self._delta
        )

    def contains_indices(self, ijk: Any) -> np.ndarray:
        """(N,) bool membership of integer voxel indices ``ijk`` (N,3)."""
        idx = _as_n3(ijk, np.int64, "ijk")
        return _kernel_contains_indices(
            self._xs, self._x_ptr, self._ys, self._y_ptr, self._runs, idx
        )

    # geometry ----------------------------------------------------------------------------------

    def transformed(
        self,
        rotation: Any,
        translation: Any,
        *,
        subsample: int = 2,
        frame: str | None = None,
    ) -> VoxelSet:
        """Map into another frame, ``y = R x + t``, re-voxelised from points at the same δ.

        Each voxel is sampled at the ``subsample³`` centres of its sub-cells (spacing
        h = δ/subsample); the samples are transformed and voxelised. Effect: every result voxel
        contains a transformed point of the set, and every point of the transformed set lies
        within ``√3·h/2`` of a result voxel (a covering up to the sub-sample spacing, not a
        guaranteed outer cover; dilate by that radius for one). For ``subsample >= 2`` the
        sample lattice's covering radius is below δ/2, so no holes appear: every voxel whose
        inscribed ball lies inside the transformed set is in the result.

        rotation: (3,3) proper rotation matrix; translation: (3,) metres; ``frame`` labels the
        result. Memory is bounded by processing ~8M samples at a time.
        """
        R = np.ascontiguousarray(rotation, dtype=np.float64)
        t = np.ascontiguousarray(translation, dtype=np.float64).reshape(-1)
        if R.shape != (3, 3) or t.shape != (3,):
            raise ValueError(
                f"rotation must be (3,3) and translation (3,), got {R.shape}, {t.shape}"
            )
        if not (np.isfinite(R).all() and np.isfinite(t).all()):
            raise ValueError("rotation and translation must be finite")
        err = np.abs(R.T @ R - np.eye(3)).max()
        if err > 1e-6 or np.linalg.det(R) < 0:
            raise ValueError(
                f"rotation must be a proper rotation matrix (|RᵀR - I| = {err:.2e},"
                f" det = {np.linalg.det(R):.6f})"
            )
        n = int(subsample)
        if n < 1 or n != subsample:
            raise ValueError(f"subsample must be a positive integer, got {subsample!r}")
        if self.is_empty:
            return VoxelSet.empty(self._delta, frame=frame)
        g = ((np.arange(n) + 0.5) / n - 0.5) * self._delta
        offs = np.ascontiguousarray(
            np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
        )
        rt = self.runs_table()
        lengths = rt[:, 3] - rt[:, 2] + 1
        cum = np.concatenate([[0], np.cumsum(lengths * n**3)])
        pieces: list[VoxelSet] = []
        r0 = 0
        nr = rt.shape[0]
        while r0 < nr:
            r1 = int(np.searchsorted(cum, cum[r0] + _CHUNK_KEYS, side="right")) - 1
            r1 = min(max(r1, r0 + 1), nr)
            keys, n_out = _kernel_transform_keys(
                rt, r0, r1, offs, self._delta, R, t, work=int(cum[r1] - cum[r0])
            )
            if n_out:
                raise ValueError(
                    f"{n_out} transformed samples fall outside the voxel index "
                    f"range [{INDEX_MIN}, {INDEX_MAX}]"
                )
            pieces.append(VoxelSet._from_keys(keys, self._delta, frame))
            r0 = r1
        while len(pieces) > 1:
            pieces = [
                pieces[q] | pieces[q + 1] if q + 1 < len(pieces) else pieces[q]
                for q in range(0, len(pieces), 2)
            ]
        return pieces[0]

    def dilated(self, radius: float) -> VoxelSet:
        """Voxels whose centre is within ``radius`` (m) of the centre of a voxel of the set.

        Cell-wise, the result covers the union of the cells dilated by ``radius - √3·δ``.
        Cost O(runs · (radius/δ)²).
        """
        r = float(radius)
        if not (math.isfinite(r) and r >= 0):
            raise ValueError(f"radius must be a finite non-negative number, got {radius!r}")
        q = r / self._delta
        m = int(math.floor(q))
        if self.is_empty or m == 0:
            return self
        d = np.arange(-m, m + 1)
        di, dj = np.meshgrid(d, d, indexing="ij")
        rem = q * q - di.astype(np.float64) ** 2 - dj.astype(np.float64) ** 2
        keep = rem >= 0
        offs = np.ascontiguousarray(np.stack([di[keep], dj[keep]], -1).astype(np.int64))
        half = np.floor(np.sqrt(rem[keep]) + 1e-9).astype(np.int64)
        lo, hi = self.index_bounds()
        if (lo - m < INDEX_MIN).any() or (hi + m > INDEX_MAX).any():
            raise ValueError("dilated set exceeds the voxel index range")
        tab = _kernel_dilate_runs(self.runs_table(), offs, half)
        order = np.lexsort((tab[:, 2], tab[:, 1], tab[:, 0]))
        cx, cy, ptr, runs = _kernel_build_from_sorted_runs(np.ascontiguousarray(tab[order]))
        xs, x_ptr = _kernel_rows_from_columns(cx)
        return type(self)._raw(xs, x_ptr, cy, ptr, runs, self._delta, self._frame)

    # comparison --------------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        """Same δ and same voxels (the frame label is not compared)."""
        if not isinstance(other, VoxelSet):
            return NotImplemented
        return (
            self._delta == other._delta
            and self._count == other._count
            and np.array_equal(self._runs, other._runs)
            and np.array_equal(self._ys, other._ys)
            and np.array_equal(self._xs, other._xs)
            and np.array_equal(self._y_ptr, other._y_ptr)
            and np.array_equal(self._x_ptr, other._x_ptr)
        )

    def __hash__(self) -> int:
        return hash(
            (
                self._delta,
                self._count,
                self._xs.tobytes(),
                self._ys.tobytes(),
                self._y_ptr.tobytes(),
                self._runs.tobytes(),
            )
        )

    def __repr__(self) -> str:
        fr = f", frame={self._frame!r}" if self._frame is not None else ""
        return (
            f"VoxelSet(count={self._count}, runs={self.n_runs}, delta={self._delta * 1e3:g} mm{fr})"
        )

    # persistence -------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike, **metadata: Any) -> None:
        """Write a compressed ``.npz`` (no pickle): the CSR arrays plus a JSON ``meta`` string,
        with a content hash (:func:`coverings.npz_file.write_verified`).

        ``meta`` holds schema name/version, units "m", δ, frame, count, n_runs and the caller's
        keyword ``metadata`` (must be JSON-serialisable) under ``"user"``.
        """
        meta = {
            "schema": _SCHEMA_NAME,
            "schema_version": SCHEMA_VERSION,
            "units": "m",
            "delta": self._delta,
            "frame": self._frame,
            "count": self._count,
            "n_runs": self.n_runs,
            "user": metadata,
        }
        try:
            json.dumps(meta, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"metadata must be JSON-serialisable: {exc}") from exc
        write_verified(path, meta, {k: getattr(self, f"_{k}") for k in _ARRAY_KEYS})

    @staticmethod
    def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
        """The full metadata dict of a saved set (schema fields plus ``"user"``)."""
        return _read_npz(path)[1]

    @classmethod
    def load(
        cls, path: str | os.PathLike, *, return_metadata: bool = False
    ) -> VoxelSet | tuple[VoxelSet, dict[str, Any]]:
        """Read a file written by :meth:`save` and validate it (content hash, schema, arrays).

        Returns the set, or ``(set, user_metadata)`` if ``return_metadata``. A missing,
        damaged, edited, foreign or older-format file raises
        :class:`~coverings.npz_file.CoveringFileError` naming the file and saying which.
        """
        arrays, meta = _read_npz(path)
        try:
            xs, x_ptr, ys, y_ptr, runs = (arrays[k] for k in _ARRAY_KEYS)
            vox = cls.from_arrays(
                xs, x_ptr, ys, y_ptr, runs, meta["delta"], frame=meta.get("frame")
            )
        except (ValueError, TypeError, OverflowError) as exc:
            raise CoveringFileError(f"{os.fspath(path)}: damaged voxels ({exc})") from exc
        if meta.get("count") != vox.count:
            raise CoveringFileError(
                f"{os.fspath(path)}: damaged — metadata count {meta.get('count')!r} "
                f"!= {vox.count} voxels in the arrays"
            )
        user = meta.get("user", {})
        if not isinstance(user, dict):
            raise CoveringFileError(f"{os.fspath(path)}: damaged — 'user' metadata not an object")
        return (vox, user) if return_metadata else vox


def _rebuild(xs, x_ptr, ys, y_ptr, runs, delta, frame) -> VoxelSet:
    return VoxelSet._raw(xs, x_ptr, ys, y_ptr, runs, delta, frame)


def _read_npz(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, metadata) of a saved set, hash and schema checked; the metadata's own fields
    (units, δ, frame) checked too. Raises CoveringFileError."""
    name = os.fspath(path)
    meta, arrays = read_verified(
        path,
        schema=_SCHEMA_NAME,
        version=SCHEMA_VERSION,
        names=_ARRAY_KEYS,
        what="voxel file",
        remedy="save the set again (VoxelSet.save)",
    )
    if meta.get("units") != "m":
        raise CoveringFileError(f"{name}: damaged — units {meta.get('units')!r}, expected 'm'")
    try:
        _check_delta(meta["delta"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CoveringFileError(f"{name}: damaged — bad delta {meta.get('delta')!r}") from exc
    frame = meta.get("frame")
    if frame is not None and not isinstance(frame, str):
        raise CoveringFileError(f"{name}: damaged — frame must be a string or null")
    return arrays, meta
