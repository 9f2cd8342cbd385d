"""Compute every covering layer of a scene (the files the viewer and ``placement`` read).

* ``tripod_workspace`` / ``tripod_area`` (frame 1) and ``tripod_link_collisions``:
  :func:`coverings.workspace.tripod_workspace`;
* ``tripod_workspace_swept`` / ``tripod_area_swept`` (frame 0): the union over the tilt
  φ ∈ [φ_min, φ_max] in steps of ``covering.phi_step`` (paper: 0°-90°, 2°) of the frame-1
  sets moved into frame 0 (eq. 18) by :mod:`coverings.phi_sweep`: certain voxels from the moved
  proven points behind the frame-1 certain sets (never from moved cell centres, which need
  not be reachable), possible voxels = every voxel meeting a moved frame-1 possible cell.
  The possible sets enclose the continuous range of φ (:func:`sweep_possible`, mode
  "interval"); mode "sampled" keeps the paper's steps (points far from the tilt axis move
  ρ·Δφ between two steps, 20 mm at ρ = 0.6 m for 2°: a sampling of the sweep). The certain
  sets use the sampled φ values (any φ in range is a valid tilt);
* ``serial_workspace`` / ``serial_area`` (the arm's plane frame):
  :func:`coverings.serial_workspace.serial_workspace`.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable

import numpy as np

from kinematics.params import DEG, Scene
from kinematics.tripod import frame1_transform

from .phi_sweep import sweep_cells_outer, sweep_points
from .serial_workspace import serial_workspace
from .store import LAYERS, Layer, layer_path, save_layer
from .tripod_constraints import TripodConstraints
from .voxels import VoxelSet
from .workspace import tripod_workspace

log = logging.getLogger(__name__)

Progress = Callable[[float, str], None]


def phi_values(scene: Scene) -> np.ndarray:
    """The tilt angles of the sweep [rad]: φ_min, φ_min + step, ..., φ_max."""
    lo, hi = scene.tripod.phi_range
    step = scene.covering.phi_step
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    vals = np.minimum(lo + step * np.arange(n), hi)  # never past φ_max by a rounding
    if hi - vals[-1] > 1e-12:
        vals = np.append(vals, hi)
    return vals


def phi_motions(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(rotations (K, 3, 3), translations (K, 3) [m]): frame 1 -> frame 0 at each φ of
    :func:`phi_values` (eq. 18)."""
    tp = scene.tripod
    ms = [frame1_transform(float(p), tp.base_offset_x, tp.base_offset_y) for p in phi_values(scene)]
    return np.array([m[0] for m in ms]), np.array([m[1] for m in ms])


def sweep_certain(scene: Scene, points: np.ndarray, delta: float | None = None) -> VoxelSet:
    """Frame-0 voxels holding a proven frame-1 point (N, 3) [m] moved by a φ of the sweep:
    each holds a reachable point (the points must be proven: O' or link points of feasible
    configurations, e.g. ``TripodWorkspace.inner_points`` / ``area_points``)."""
    rot, tr = phi_motions(scene)
    d = scene.covering.delta if delta is None else delta
    return sweep_points(points, rot, tr, d, frame="frame0")


#: Largest move [voxels] of a point of the swept set between the middle and an end of a
#: φ sub-interval of the continuous sweep (sets the number of sub-intervals; 0.5: 236
#: sub-intervals for the paper's area, 0.5 % more voxels than 0.25 in 60 % of the time)
PHI_CHORD_VOXELS = 0.5


def phi_intervals(scene: Scene, reach: float, delta: float | None = None) -> np.ndarray:
    """(K, 2) φ sub-intervals [rad] tiling [φ_min, φ_max] (consecutive ones share their end
    exactly), narrow enough that no point within ``reach`` [m] of the tilt axis moves more
    than PHI_CHORD_VOXELS·δ from where it is at the middle angle."""
    lo, hi = scene.tripod.phi_range
    d = scene.covering.delta if delta is None else delta
    w = 4.0 * math.asin(min(1.0, PHI_CHORD_VOXELS * d / (2.0 * max(reach, d))))
    k = max(1, math.ceil((hi - lo) / w))
    edges = lo + (hi - lo) * np.arange(k + 1) / k
    edges[-1] = hi
    return np.c_[edges[:-1], edges[1:]]


def sweep_possible(scene: Scene, vox: VoxelSet, mode: str = "interval") -> VoxelSet:
    """Frame-0 voxels meeting a cell of ``vox`` (frame 1) moved by a tilt of the sweep.

    ``mode`` = "interval" (default): φ over the whole continuous range [φ_min, φ_max], in
    sub-intervals (:func:`phi_intervals`), each enclosed by the cells moved at its middle
    angle and enlarged by the chord bound 2ρ·sin(w/4) (ρ a bound of the cell's distance from
    the tilt axis, w the sub-interval's width): holds every point of every cell moved by
    every φ of the range (a guaranteed outer set of the continuous sweep). "sampled": the
    φ values of :func:`phi_values` only (the paper's sweep in steps of
    ``covering.phi_step``), which misses points between two sample angles."""
    tp = scene.tripod
    if mode == "sampled":
        rot, tr = phi_motions(scene)
        return sweep_cells_outer(vox, rot, tr, frame="frame0")
    if mode != "interval":
        raise ValueError(f"mode must be 'interval' or 'sampled', got {mode!r}")
    if vox.is_empty:
        return VoxelSet.empty(vox.delta, frame="frame0")
    axis_point = np.array([-tp.base_offset_x, 0.0, 0.0])
    lo, hi = vox.bounds()
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                        for c in (lo[2], hi[2])])  # fmt: skip
    reach = float(np.hypot(corners[:, 0] - axis_point[0], corners[:, 2]).max())
    iv = phi_intervals(scene, reach, vox.delta)
    ms = [frame1_transform(0.5 * (a + b), tp.base_offset_x, tp.base_offset_y) for a, b in iv]
    rot = np.array([m[0] for m in ms])
    tr = np.array([m[1] for m in ms])
    grow = 2.0 * np.sin(0.25 * (iv[:, 1] - iv[:, 0]))
    return sweep_cells_outer(vox, rot, tr, frame="frame0", grow=grow,
                             axis=(axis_point, np.array([0.0, 1.0, 0.0])))  # fmt: skip


def compute_layers(
    scene: Scene,
    names=None,
    *,
    progress: Progress | None = None,
    constraints: TripodConstraints | None = None,
    phi_sweep: str = "interval",
) -> dict[str, Layer]:
    """Compute the named layers (default: all) for ``scene``; ``constraints`` overrides the
    tripod constraints implied by the scene (det J sign, joint angles); ``phi_sweep``: the
    swept layers' possible sets over the continuous φ range ("interval") or at the sampled
    φ values of ``covering.phi_step`` ("sampled", the paper's figure; see
    :func:`sweep_possible`)."""
    names = list(names or LAYERS)
    unknown = set(names) - set(LAYERS)
    if unknown:
        raise ValueError(f"unknown layer(s) {sorted(unknown)}; known: {sorted(LAYERS)}")
    t0 = time.perf_counter()

    def rep(lo, hi):
        def f(frac, msg):
            if progress is not None:
                progress(lo + (hi - lo) * frac, msg)

        return f

    out: dict[str, Layer] = {}
    delta = scene.covering.delta
    need_tripod = [n for n in names if n.startswith("tripod")]
    if need_tripod:
        ws = tripod_workspace(
            scene,
            constraints,
            area=any("area" in n for n in need_tripod),
            progress=rep(0.0, 0.5),
        )
        c = ws.constraints
        meta = {
            "figures": ws.figures(),
            "colliding_pairs": ws.stats.get("colliding_pairs"),
            "constraints": {"det_sign": c.det_sign, "joint_angles": c.joint_angles},
        }
        tri = {
            "tripod_workspace": (ws.inner, ws.boundary),
            "tripod_area": (ws.area_inner, ws.area_boundary),
            "tripod_link_collisions": (ws.collisions, VoxelSet.empty(delta, frame="frame1")),
        }
        for n, (a, b) in tri.items():
            if n in names:
                out[n] = Layer(n, "frame1", a, b, dict(meta))
        points = {"tripod_workspace": ws.inner_points, "tripod_area": ws.area_points}
        for n in (n for n in names if n.endswith("_swept")):
            b = n.removesuffix("_swept")
            inner = sweep_certain(scene, points[b], delta)
            possible = sweep_possible(scene, tri[b][0] | tri[b][1], phi_sweep) | inner
            out[n] = Layer(
                n, "frame0", inner, possible - inner,
                {"phi_deg": [float(p / DEG) for p in phi_values(scene)], "phi_sweep": phi_sweep},
            )  # fmt: skip
    if any(n.startswith("serial") for n in names):
        if progress is not None:
            progress(0.9, "serial arm")
        sw = serial_workspace(scene)
        meta = {"figures": sw.figures()}
        if "serial_workspace" in names:
            out["serial_workspace"] = Layer("serial_workspace", "serial", sw.inner, sw.boundary,
                                            dict(meta))  # fmt: skip
        if "serial_area" in names:
            out["serial_area"] = Layer("serial_area", "serial", sw.area_inner,
                                       sw.area_boundary, dict(meta))  # fmt: skip
    if progress is not None:
        progress(1.0, f"done in {time.perf_counter() - t0:.1f} s")
    return out


def compute_and_save(
    scene: Scene,
    names=None,
    directory: str | os.PathLike | None = None,
    *,
    progress: Progress | None = None,
    constraints: TripodConstraints | None = None,
    phi_sweep: str = "interval",
) -> dict[str, Layer]:
    """Compute the layers and write them next to each other (see :mod:`coverings.store`)."""
    layers = compute_layers(scene, names, progress=progress, constraints=constraints,
                            phi_sweep=phi_sweep)  # fmt: skip
    for name, layer in layers.items():
        save_layer(layer, layer_path(scene, name, directory), scene)
    return layers
