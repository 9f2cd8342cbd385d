"""Exports of voxel sets: watertight surface meshes (STL, trimesh) and point clouds (PLY).

The surface of the union of the voxel cubes is built directly on the integer lattice (numba):
one unit quad per exposed cube face, vertices at lattice points, so coordinates are exact and
there are no T-junctions. Cubes that touch only along an edge or at a corner make the union
non-manifold; the mesh resolves this consistently by treating such cubes as *separate*
(6-connected solid): at a lattice vertex with several surface sheets each sheet gets its own
vertex, and an edge shared by four faces gets one midpoint vertex per solid cube, so every mesh
edge has exactly two triangles. The result is a closed, consistently oriented 2-manifold
(``trimesh.Trimesh.is_watertight`` and ``is_winding_consistent``) with volume count·δ³ exactly.

STL stores no connectivity: readers re-join vertices by position, which would glue the
coincident copies back together. :func:`export_stl` therefore moves each duplicated vertex by
ε ≈ 1e-4·δ into its own solid (or, for an isolated empty corner, into that empty octant) so
that positions become distinct; the volume changes by O(ε·δ²) per such vertex.

manifold3d's ``batch_boolean(..., OpType.Add)`` of one cuboid per z-run was evaluated and
rejected: on touching cubes it returned volumes off by a fraction of a voxel and took ~15 s for
28k runs, against well under a second here.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import time
from typing import Any

import numpy as np
import trimesh
from numba import njit, prange

from coverings.voxels import VoxelSet, _dual_njit, _lookup, _merge_column, _search_le

__all__ = ["export_ply_points", "export_stl", "voxel_mesh"]

log = logging.getLogger(__name__)

_UNITS = {"mm": 1000.0, "m": 1.0}
_LARGE_RUNS = 200_000
_PBITS = 21
_PMASK = (1 << _PBITS) - 1


def _unit_scale(units: str) -> float:
    try:
        return _UNITS[units]
    except KeyError:
        raise ValueError(f"units must be 'mm' or 'm', got {units!r}") from None


# ----------------------------------------------------------------------------------------------
# lattice-vertex configuration tables
# ----------------------------------------------------------------------------------------------
# Around lattice point P the 8 voxels P + d - 1, d in {0,1}^3, have bit b = dx | dy<<1 | dz<<2;
# cfg is the 8-bit occupancy. The 12 faces inside this 2x2x2 block that meet P are numbered
# lf = a*4 + du + 2*dv (a = face normal axis, u = (a+1)%3, v = (a+2)%3), between the voxels
# (d_a = 0, du, dv) and (d_a = 1, du, dv).


def _adjacent(b1: int, b2: int, conn: int) -> bool:
    return 1 <= bin(b1 ^ b2).count("1") <= conn


def _component(start: set[int], pool: list[int], conn: int) -> set[int]:
    comp = set(start)
    stack = list(start)
    while stack:
        x = stack.pop()
        for y in pool:
            if y not in comp and _adjacent(x, y, conn):
                comp.add(y)
                stack.append(y)
    return comp


@functools.cache
def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """sheet (256,12) int64, nsheet (256,) int64, sdir (256,4,3) float64, diag (256,3) bool.

    sheet[cfg, lf]: surface sheet of face lf at P (-1 if not a boundary face); faces are
    paired at an edge with four boundary faces by the solid cube they bound ("separate").
    sdir: unit direction moving a sheet's vertex copy off the others (only where nsheet > 1).
    diag[cfg, e]: the lattice edge from P along +e has four boundary faces (diagonal cubes).
    """
    fvox = np.zeros((12, 2), np.int64)
    for a in range(3):
        u, v = (a + 1) % 3, (a + 2) % 3
        for du in (0, 1):
            for dv in (0, 1):
                bm = (du << u) | (dv << v)
                fvox[a * 4 + du + 2 * dv] = (bm, bm | (1 << a))
    sheet = np.full((256, 12), -1, np.int64)
    nsheet = np.zeros(256, np.int64)
    sdir = np.zeros((256, 4, 3), np.float64)
    diag = np.zeros((256, 3), np.bool_)
    for cfg in range(256):
        occ = [(cfg >> b) & 1 for b in range(8)]
        bnd = [occ[fvox[f, 0]] != occ[fvox[f, 1]] for f in range(12)]
        parent = list(range(12))

        def find(x: int, parent: list[int] = parent) -> int:
            while parent[x] != x:
                x = parent[x]
            return x

        for ax in range(3):
            for s in (0, 1):
                slab = [b for b in range(8) if ((b >> ax) & 1) == s]
                inc = [
                    f
                    for f in range(12)
                    if bnd[f] and f // 4 != ax and fvox[f, 0] in slab and fvox[f, 1] in slab
                ]
                if len(inc) == 2:
                    parent[find(inc[0])] = find(inc[1])
                elif len(inc) == 4:
                    if s == 1:
                        diag[cfg, ax] = True
                    for b in slab:
                        if occ[b]:
                            fv = [f for f in inc if b in fvox[f]]
                            parent[find(fv[0])] = find(fv[1])
        roots: dict[int, int] = {}
        for f in range(12):
            if bnd[f]:
                sheet[cfg, f] = roots.setdefault(find(f), len(roots))
        nsheet[cfg] = len(roots)
        if len(roots) < 2:
            continue
        filled = [b for b in range(8) if occ[b]]
        empty = [b for b in range(8) if not occ[b]]
        sides = []
        for sid in range(len(roots)):
            fs = [f for f in range(12) if sheet[cfg, f] == sid]
            fill = {int(fvox[f, 0] if occ[fvox[f, 0]] else fvox[f, 1]) for f in fs}
            emp = {int(fvox[f, 1] if occ[fvox[f, 0]] else fvox[f, 0]) for f in fs}
            sides.append((fill, emp))
        for sid, (fill, emp) in enumerate(sides):
            others = set().union(*(f2 | e2 for t, (f2, e2) in enumerate(sides) if t != sid))
            # the region this sheet encloses alone: its solid cubes (face-connected) or its
            # empty cubes (edge-connected), whichever contains no other sheet
            cands = [
                r
                for r in (_component(fill, filled, 1), _component(emp, empty, 2))
                if not r & others
            ]
            region = cands[0]
            d = np.array([[((b >> a) & 1) - 0.5 for a in range(3)] for b in region]).sum(0)
            sdir[cfg, sid] = d / np.linalg.norm(d)
    return sheet, nsheet, sdir, diag


# ----------------------------------------------------------------------------------------------
# numba kernels
# ----------------------------------------------------------------------------------------------


@njit(cache=True)
def _find_column(xs, x_ptr, ys, i, j):
    a = _search_le(xs, 0, xs.shape[0], i)
    if a < 0 or xs[a] != i:
        return -1
    c = _search_le(ys, x_ptr[a], x_ptr[a + 1], j)
    if c < x_ptr[a] or ys[c] != j:
        return -1
    return c


@njit(cache=True)
def _kernel_faces(xs, x_ptr, ys, y_ptr, runs, fill):
    """Exposed unit faces; returns count if not fill, else (base (nf,3), axis (nf,), sign (nf,)).

    Lattice coordinates: voxel i spans [i, i+1]. Face (base b, axis a, sign s) is the unit
    square at x_a = b_a spanning [b_u, b_u+1] x [b_v, b_v+1], outward normal s·e_a.
    """
    ny = ys.shape[0]
    maxr = 0
    for c in range(ny):
        maxr = max(maxr, y_ptr[c + 1] - y_ptr[c])
    scratch = np.empty((2 * maxr + 2, 2), np.int64)
    empty_runs = np.empty((0, 2), np.int64)
    nf = 0
    for a in range(xs.shape[0]):
        for c in range(x_ptr[a], x_ptr[a + 1]):
            nf += 2 * (y_ptr[c + 1] - y_ptr[c])
            for q in range(4):
                di = 1 if q == 0 else (-1 if q == 1 else 0)
                dj = 1 if q == 2 else (-1 if q == 3 else 0)
                n = _find_column(xs, x_ptr, ys, xs[a] + di, ys[c] + dj)
                if n >= 0:
                    m = _merge_column(
                        runs, y_ptr[c], y_ptr[c + 1], runs, y_ptr[n], y_ptr[n + 1], 2, scratch, 0
                    )
                else:
                    m = _merge_column(runs, y_ptr[c], y_ptr[c + 1], empty_runs, 0, 0, 2, scratch, 0)
                for r in range(m):
                    nf += scratch[r, 1] - scratch[r, 0] + 1
    base = np.empty((nf if fill else 0, 3), np.int64)
    axis = np.empty(nf if fill else 0, np.int64)
    sign = np.empty(nf if fill else 0, np.int64)
    if not fill:
        return nf, base, axis, sign
    f = 0
    for a in range(xs.shape[0]):
        i = xs[a]
        for c in range(x_ptr[a], x_ptr[a + 1]):
            j = ys[c]
            for r in range(y_ptr[c], y_ptr[c + 1]):
                base[f, 0] = i
                base[f, 1] = j
                base[f, 2] = runs[r, 0]
                axis[f] = 2
                sign[f] = -1
                f += 1
                base[f, 0] = i
                base[f, 1] = j
                base[f, 2] = runs[r, 1] + 1
                axis[f] = 2
                sign[f] = 1
                f += 1
            for q in range(4):
                di = 1 if q == 0 else (-1 if q == 1 else 0)
                dj = 1 if q == 2 else (-1 if q == 3 else 0)
                n = _find_column(xs, x_ptr, ys, i + di, j + dj)
                if n >= 0:
                    m = _merge_column(
                        runs, y_ptr[c], y_ptr[c + 1], runs, y_ptr[n], y_ptr[n + 1], 2, scratch, 0
                    )
                else:
                    m = _merge_column(runs, y_ptr[c], y_ptr[c + 1], empty_runs, 0, 0, 2, scratch, 0)
                for r in range(m):
                    for k in range(scratch[r, 0], scratch[r, 1] + 1):
                        base[f, 0] = i + (1 if di == 1 else 0)
                        base[f, 1] = j + (1 if dj == 1 else 0)
                        base[f, 2] = k
                        axis[f] = 0 if q < 2 else 1
                        sign[f] = 1 if (di + dj) > 0 else -1
                        f += 1
    return nf, base, axis, sign


@njit(cache=True)
def _corner(base, axis, f, q, out):
    """Lattice point of ring corner q (0..3) of face f into out (3,)."""
    a = axis[f]
    u = (a + 1) % 3
    v = (a + 2) % 3
    out[0] = base[f, 0]
    out[1] = base[f, 1]
    out[2] = base[f, 2]
    if q == 1 or q == 2:
        out[u] += 1
    if q == 2 or q == 3:
        out[v] += 1


@_dual_njit(0)
def _kernel_corner_keys(base, axis, lo):
    """(nf*4,) packed lattice keys of the face corners, relative to lo."""
    nf = base.shape[0]
    keys = np.empty(nf * 4, np.int64)
    for f in prange(nf):
        p = np.empty(3, np.int64)
        for q in range(4):
            _corner(base, axis, f, q, p)
            keys[4 * f + q] = (
                ((p[0] - lo[0]) << (2 * _PBITS)) | ((p[1] - lo[1]) << _PBITS) | (p[2] - lo[2])
            )
    return keys


@_dual_njit(5)
def _kernel_configs(xs, x_ptr, ys, y_ptr, runs, upts, lo):
    """8-bit occupancy of the 2x2x2 voxels around each unique lattice point."""
    n = upts.shape[0]
    cfg = np.empty(n, np.int64)
    for t in prange(n):
        key = upts[t]
        px = (key >> (2 * _PBITS)) + lo[0]
        py = ((key >> _PBITS) & _PMASK) + lo[1]
        pz = (key & _PMASK) + lo[2]
        c = 0
        for b in range(8):
            if _lookup(
                xs,
                x_ptr,
                ys,
                y_ptr,
                runs,
                px + (b & 1) - 1,
                py + ((b >> 1) & 1) - 1,
                pz + ((b >> 2) & 1) - 1,
            ):
                c |= 1 << b
        cfg[t] = c
    return cfg


@_dual_njit(0)
def _kernel_vertex_keys(base, axis, sign, cinv, cfg, sheet, diag):
    """(nf,8) vertex keys per face ring slot [c0, m01, c1, m12, c2, m23, c3, m30], -1 if absent.

    key = point_index*16 + code; code 0..3 = sheet copy of a lattice vertex, 4 + 2e + bit =
    midpoint copy on the lattice edge along e starting at the point (bit = which solid cube).
    """
    nf = base.shape[0]
    vk = np.full((nf, 8), -1, np.int64)
    lfc = (3, 2, 0, 1)  # lf offset of ring corner q
    for f in prange(nf):
        a = axis[f]
        u = (a + 1) % 3
        v = (a + 2) % 3
        fv = np.empty(3, np.int64)  # the solid voxel bounded by this face
        fv[0] = base[f, 0]
        fv[1] = base[f, 1]
        fv[2] = base[f, 2]
        if sign[f] > 0:
            fv[a] -= 1
        p = np.empty(3, np.int64)
        for q in range(4):
            pid = cinv[4 * f + q]
            vk[f, 2 * q] = pid * 16 + sheet[cfg[pid], a * 4 + lfc[q]]
            # ring edge q -> q+1: lower endpoint and axis
            if q == 0:
                lq = 0
                e = u
            elif q == 1:
                lq = 1
                e = v
            elif q == 2:
                lq = 3
                e = u
            else:
                lq = 0
                e = v
            lid = cinv[4 * f + lq]
            if diag[cfg[lid], e]:
                _corner(base, axis, f, lq, p)
                w = (e + 1) % 3
                bit = fv[w] - p[w] + 1
                vk[f, 2 * q + 1] = lid * 16 + 4 + 2 * e + bit
    return vk


@_dual_njit(0)
def _kernel_positions(ukeys, upts, cfg, lo, nsheet, sdir, delta, eps):
    """Vertex positions (metres) for sorted unique vertex keys; pinch copies moved by eps."""
    n = ukeys.shape[0]
    pos = np.empty((n, 3), np.float64)
    moved = np.zeros(n, np.bool_)
    for t in prange(n):
        key = ukeys[t]
        pid = key >> 4
        code = key & 15
        pk = upts[pid]
        c = cfg[pid]
        p0 = (pk >> (2 * _PBITS)) + lo[0]
        p1 = ((pk >> _PBITS) & _PMASK) + lo[1]
        p2 = (pk & _PMASK) + lo[2]
        x = p0 - 0.5
        y = p1 - 0.5
        z = p2 - 0.5
        dx = 0.0
        dy = 0.0
        dz = 0.0
        if code < 4:
            if nsheet[c] > 1 and eps > 0:
                dx = sdir[c, code, 0]
                dy = sdir[c, code, 1]
                dz = sdir[c, code, 2]
                moved[t] = True
        else:
            e = (code - 4) >> 1
            bit = (code - 4) & 1
            w = (e + 1) % 3
            w2 = (e + 2) % 3
            # the solid cube in the slab d_e = 1 with d_w = bit; its diagonal partner has the
            # other d_w, so d_w2 follows from the occupancy
            b0 = (1 << e) | (bit << w)
            dw2 = 0 if (c >> b0) & 1 else 1
            d = np.zeros(3)
            d[w] = (bit - 0.5) * math.sqrt(2.0)
            d[w2] = (dw2 - 0.5) * math.sqrt(2.0)
            if e == 0:
                x += 0.5
            elif e == 1:
                y += 0.5
            else:
                z += 0.5
            if eps > 0:
                dx = d[0]
                dy = d[1]
                dz = d[2]
                moved[t] = True
        pos[t, 0] = x * delta + eps * dx
        pos[t, 1] = y * delta + eps * dy
        pos[t, 2] = z * delta + eps * dz
    return pos, moved


@njit(cache=True)
def _kernel_triangles(base, axis, sign, vid, n_lattice_vertices, delta):
    """Triangles (nt,3) int64 and face-centre vertex positions (nc,3) metres."""
    nf = base.shape[0]
    ntri = 0
    ncen = 0
    for f in range(nf):
        k = 0
        for q in range(4):
            if vid[f, 2 * q + 1] >= 0:
                k += 1
        if k == 0:
            ntri += 2
        else:
            ntri += 4 + k
            ncen += 1
    tri = np.empty((ntri, 3), np.int64)
    cen = np.empty((ncen, 3), np.float64)
    ring = np.empty(8, np.int64)
    t = 0
    cc = 0
    for f in range(nf):
        m = 0
        if sign[f] > 0:
            for s in range(8):
                if vid[f, s] >= 0:
                    ring[m] = vid[f, s]
                    m += 1
        else:
            for s in range(8):
                idx = (8 - s) % 8  # c0, m30, c3, m23, ...
                if vid[f, idx] >= 0:
                    ring[m] = vid[f, idx]
                    m += 1
        if m == 4:
            tri[t, 0] = ring[0]
            tri[t, 1] = ring[1]
            tri[t, 2] = ring[2]
            tri[t + 1, 0] = ring[0]
            tri[t + 1, 1] = ring[2]
            tri[t + 1, 2] = ring[3]
            t += 2
        else:
            a = axis[f]
            u = (a + 1) % 3
            v = (a + 2) % 3
            for d in range(3):
                cen[cc, d] = (base[f, d] - 0.5) * delta
            cen[cc, u] += 0.5 * delta
            cen[cc, v] += 0.5 * delta
            ci = n_lattice_vertices + cc
            cc += 1
            for s in range(m):
                tri[t, 0] = ci
                tri[t, 1] = ring[s]
                tri[t, 2] = ring[(s + 1) % m]
                t += 1
    return tri, cen


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------


def _pinch_eps(vox: VoxelSet, eps_rel: float = 1e-4) -> float:
    """Pinch separation (m): eps_rel·δ, at least 16 float32 ulps of the largest coordinate."""
    span = float(np.abs(np.concatenate(vox.bounds())).max())
    eps = max(eps_rel * vox.delta, 16.0 * float(np.finfo(np.float32).eps) * span)
    if eps > 0.05 * vox.delta:
        log.warning(
            "pinch separation %.3g m is %.1f%% of delta (coordinates far from the "
            "origin for float32)",
            eps,
            100 * eps / vox.delta,
        )
    return eps


def _simplify(verts: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge coplanar triangles with manifold3d (exact: tolerance 0, float64 mesh)."""
    import manifold3d

    if not hasattr(manifold3d, "Mesh64") or not hasattr(manifold3d.Manifold, "simplify"):
        raise RuntimeError("simplify=True needs manifold3d with Mesh64 and Manifold.simplify")
    m = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(verts, dtype=np.float64),
            tri_verts=np.ascontiguousarray(tris, dtype=np.uint64),
        )
    )
    if m.status() != manifold3d.Error.NoError:
        raise RuntimeError(f"manifold3d rejected the voxel mesh: {m.status()}")
    out = m.simplify(0.0).to_mesh64()
    return (
        np.ascontiguousarray(np.asarray(out.vert_properties)[:, :3], dtype=np.float64),
        np.asarray(out.tri_verts, dtype=np.int64),
    )


def _surface(vox: VoxelSet, eps_rel: float | None) -> tuple[np.ndarray, np.ndarray, int]:
    """(vertices (nv,3) m, triangles (nt,3) int64, #moved vertices) of the voxel union."""
    if vox.is_empty:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0
    lo, hi = vox.index_bounds()
    if ((hi - lo + 2) > _PMASK).any():
        raise ValueError("voxel set too extended to mesh (more than 2**21 - 2 voxels per axis)")
    arrs = (vox.xs, vox.x_ptr, vox.ys, vox.y_ptr, vox.runs)
    _, fbase, faxis, fsign = _kernel_faces(*arrs, True)
    ckeys = _kernel_corner_keys(fbase, faxis, lo)
    upts, cinv = np.unique(ckeys, return_inverse=True)
    cinv = np.ascontiguousarray(cinv.reshape(-1), dtype=np.int64)
    cfg = _kernel_configs(*arrs, upts, lo)
    sheet, nsheet, sdir, diag = _tables()
    vk = _kernel_vertex_keys(fbase, faxis, fsign, cinv, cfg, sheet, diag)
    valid = vk >= 0
    ukeys, vinv = np.unique(vk[valid], return_inverse=True)
    vid = np.full(vk.shape, -1, np.int64)
    vid[valid] = vinv.reshape(-1)
    eps = 0.0 if eps_rel is None else _pinch_eps(vox, eps_rel)
    pos, moved = _kernel_positions(ukeys, upts, cfg, lo, nsheet, sdir, vox.delta, eps)
    tri, cen = _kernel_triangles(fbase, faxis, fsign, vid, ukeys.shape[0], vox.delta)
    return np.concatenate([pos, cen]), tri, int(moved.sum())


def voxel_mesh(
    vox: VoxelSet, *, separate_pinches: bool = False, simplify: bool = False
) -> trimesh.Trimesh:
    """Closed oriented triangle surface of the union of the voxel cubes, in metres.

    Watertight and winding-consistent with vertex connectivity (``process=False``); volume is
    exactly count·δ³. Non-manifold contacts (cubes touching along an edge / at a corner) are
    resolved as separate solids with coincident duplicated vertices; with
    ``separate_pinches=True`` those copies are moved apart by ~1e-4·δ (see module docstring),
    so the mesh stays watertight when a reader merges vertices by position. ``simplify=True``
    merges coplanar triangles with manifold3d (exact; typically ~45% fewer triangles on smooth
    sets, much less when many pinches were separated). Two triangles per exposed cube face
    otherwise.
    """
    if not isinstance(vox, VoxelSet):
        raise TypeError(f"expected a VoxelSet, got {type(vox).__name__}")
    t0 = time.perf_counter()
    if vox.n_runs > _LARGE_RUNS:
        log.warning(
            "meshing a large voxel set (%d runs, %d voxels); this may take a while",
            vox.n_runs,
            vox.count,
        )
    verts, tris, n_moved = _surface(vox, 1e-4 if separate_pinches else None)
    if simplify and len(tris):
        verts, tris = _simplify(verts, tris)
    mesh = trimesh.Trimesh(vertices=verts, faces=tris, process=False, validate=False)
    log.info(
        "voxel mesh: %d voxels, %d runs -> %d triangles, %d vertices (%d pinch copies "
        "moved) in %.3f s",
        vox.count,
        vox.n_runs,
        len(tris),
        len(verts),
        n_moved,
        time.perf_counter() - t0,
    )
    return mesh


def export_stl(
    vox: VoxelSet, path: str | os.PathLike, *, units: str = "mm", simplify: bool = False
) -> int:
    """Write the watertight voxel-union surface as binary STL; returns the triangle count.

    STL has no units and CAD tools assume millimetres, so coordinates are written in mm by
    default (``units="m"`` writes metres). Duplicated pinch vertices are separated by ~1e-4·δ
    so that the file is watertight after position-based vertex merging; coordinates are
    float32 in the file. ``simplify`` as in :func:`voxel_mesh`.
    """
    scale = _unit_scale(units)
    if vox.is_empty:
        raise ValueError("cannot export an empty VoxelSet to STL")
    t0 = time.perf_counter()
    mesh = voxel_mesh(vox, separate_pinches=True, simplify=simplify)
    if scale != 1.0:
        mesh = trimesh.Trimesh(
            vertices=mesh.vertices * scale, faces=mesh.faces, process=False, validate=False
        )
    mesh.export(os.fspath(path), file_type="stl")
    n = len(mesh.faces)
    log.info(
        "STL %s: %d triangles (%s) written in %.3f s",
        os.fspath(path),
        n,
        units,
        time.perf_counter() - t0,
    )
    return n


def export_ply_points(
    points: VoxelSet | Any,
    path: str | os.PathLike,
    *,
    units: str = "mm",
    colors: Any = None,
) -> int:
    """Write a binary PLY point cloud; returns the number of points.

    points: a VoxelSet (its voxel centres) or (N,3) float metres. colors: None, one colour or
    (N,3|4) per point, uint8 or floats in [0, 1]. Coordinates scaled to ``units``.
    """
    scale = _unit_scale(units)
    pts = points.to_points() if isinstance(points, VoxelSet) else np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("points contain non-finite coordinates")
    col = None
    if colors is not None:
        c = np.asarray(colors)
        if c.ndim == 1:
            c = np.broadcast_to(c, (len(pts), c.shape[0]))
        if c.ndim != 2 or c.shape[0] != len(pts) or c.shape[1] not in (3, 4):
            raise ValueError(f"colors must be (N,3|4) for N = {len(pts)} points, got {c.shape}")
        if np.issubdtype(c.dtype, np.floating):
            if c.size and (c.min() < 0 or c.max() > 1):
                raise ValueError("float colors must lie in [0, 1]")
            c = np.round(c * 255.0)
        col = np.ascontiguousarray(c, dtype=np.uint8)
    cloud = trimesh.PointCloud(pts * scale, colors=col)
    cloud.export(os.fspath(path), file_type="ply")
    log.info("PLY %s: %d points (%s)", os.fspath(path), len(pts), units)
    return len(pts)
