"""Solids of the cell for display and export, built with manifold3d (watertight, float32).

Display/export only — distances come from :mod:`kinematics.interference`, never from these
meshes. Every solid is built once, in its own local frame; the viewer then only moves it.

* A link is a capsule (spherocylinder): the convex hull of two spheres, its axis along the
  local +z axis from (0, 0, 0) to (0, 0, length) (:func:`capsule`).
* A tripod leg changes length, so it is drawn as a *telescope*: an outer tube hanging from
  D_i and an inner rod hanging from E_i, two capsules of the same radius and of the fixed
  length :func:`telescope_length` = l_max / 2, sliding along the axis D_iE_i
  (:func:`telescope_segments`). Their union is exactly the capsule D_iE_i whenever
  l_max / 2 ≤ |D_iE_i| ≤ l_max — which contains [l_min, l_max] when l_max ≤ 2 l_min (the
  paper: 300/600 mm, equality). Beyond l_max the viewer stretches both parts along the
  axis (:func:`telescope_stretch`): one visibly strained leg, amber, never two pieces with
  a gap; below l_max / 2 each part pokes out past the far joint (under-length).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import manifold3d
import numpy as np

if TYPE_CHECKING:  # trimesh is imported by the exports only (1-2 s of start-up otherwise)
    import trimesh

log = logging.getLogger(__name__)

#: Vertices around a capsule's circumference (manifold3d rounds up to a multiple of 4).
DEFAULT_SEGMENTS = 24


def capsule(length: float, radius: float, *, segments: int = DEFAULT_SEGMENTS):
    """Watertight capsule: axis (0,0,0)-(0,0,length) [m], radius [m].

    The polygonal surface is inscribed in the true capsule (vertices on it), so its volume
    is slightly below πr²L + 4/3 πr³.
    """
    if not (length >= 0 and radius > 0):
        raise ValueError(f"capsule: need length >= 0 and radius > 0, got {length}, {radius}")
    sphere = manifold3d.Manifold.sphere(radius, segments)
    return manifold3d.Manifold.batch_hull([sphere, sphere.translate((0.0, 0.0, length))])


def rod(length: float, radius: float, *, segments: int = 12):
    """Watertight cylinder, axis (0,0,0)-(0,0,length) [m] (markers)."""
    return manifold3d.Manifold.cylinder(length, radius, radius, segments)


def box(lo, hi):
    """Axis-aligned box between corners lo and hi [m]."""
    lo = np.asarray(lo, dtype=np.float64)
    size = np.asarray(hi, dtype=np.float64) - lo
    if (size <= 0).any():
        raise ValueError(f"box: hi must exceed lo in every axis, got {lo}, {lo + size}")
    return manifold3d.Manifold.cube(tuple(size), False).translate(tuple(lo))


def prism(polygon_xy, z0: float, z1: float):
    """Convex prism over a convex polygon (K, 2) [m] between heights z0 < z1."""
    p = np.asarray(polygon_xy, dtype=np.float64)
    pts = [(x, y, z) for z in (z0, z1) for x, y in p]
    return manifold3d.Manifold.hull_points(pts)


def mesh_arrays(solid) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float32 [m], faces (F, 3) uint32) of a manifold3d solid."""
    mesh = solid.to_mesh()
    verts = np.ascontiguousarray(np.asarray(mesh.vert_properties)[:, :3], dtype=np.float32)
    faces = np.ascontiguousarray(np.asarray(mesh.tri_verts), dtype=np.uint32)
    return verts, faces


def to_trimesh(solid, matrix: np.ndarray | None = None, color=None) -> trimesh.Trimesh:
    """trimesh copy of a solid, optionally moved by a 4x4 transform and coloured (RGB)."""
    import trimesh

    verts, faces = mesh_arrays(solid)
    tm = trimesh.Trimesh(verts.astype(np.float64), faces.astype(np.int64), process=False)
    if matrix is not None:
        tm.apply_transform(matrix)
    if color is not None:
        rgba = np.tile(np.array([*color[:3], 255], dtype=np.uint8), (len(tm.faces), 1))
        tm.visual = trimesh.visual.ColorVisuals(tm, face_colors=rgba)
    return tm


def telescope_length(leg_min: float, leg_max: float) -> float:
    """Length [m] of each of the two capsules that draw a leg (see the module docstring).

    l_max / 2: the union is then exact for every leg length in [l_max / 2, l_max]. If
    l_max > 2 l_min, no two-part telescope fits; legs shorter than l_max / 2 then show the
    parts overshooting the far joint (warned once here).
    """
    if not 0 < leg_min < leg_max:
        raise ValueError(f"telescope_length: need 0 < l_min < l_max, got {leg_min}, {leg_max}")
    part = leg_max / 2
    if part > leg_min:
        log.warning(
            "l_max = %.0f mm > 2 l_min = %.0f mm: legs between l_min and l_max/2 are drawn "
            "with their telescope parts overshooting the joints",
            leg_max * 1e3,
            2 * leg_min * 1e3,
        )
    return part


def telescope_segments(d: np.ndarray, e: np.ndarray, part_length: float | np.ndarray) -> np.ndarray:
    """Axes of the outer tube and the inner rod of legs D→E.

    Args:
        d: (N, 3) base joints D_i [m].
        e: (N, 3) platform joints E_i [m].
        part_length: length of each part [m] (:func:`telescope_length`), or (N, 1) per
            leg (stretched parts).

    Returns:
        (2, N, 2, 3): [0] outer tube [D, D + L·u], [1] inner rod [E - L·u, E],
        u = (E - D)/|E - D|. Each segment starts where its capsule's local origin goes.
    """
    d = np.asarray(d, dtype=np.float64)
    e = np.asarray(e, dtype=np.float64)
    u = e - d
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    step = part_length * u
    outer = np.stack([d, d + step], axis=-2)
    inner = np.stack([e - step, e], axis=-2)
    return np.stack([outer, inner])


def telescope_stretch(d: np.ndarray, e: np.ndarray, part_length: float) -> np.ndarray:
    """(N,) axial scale of both parts of legs D→E: 1 while they overlap (|DE| ≤ 2L), else
    |DE| / 2L, so the two scaled parts meet at the leg's middle (NaN if D or E is)."""
    length = np.linalg.norm(np.asarray(e, float) - np.asarray(d, float), axis=-1)
    return np.maximum(length / (2.0 * part_length), 1.0)
