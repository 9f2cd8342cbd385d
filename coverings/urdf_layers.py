"""Workspace and technological-area layers of a URDF arm (its base frame), at resolution δ.

Feasible configurations: every q inside the joint ranges of the chain (self-collision is not
excluded, so the outer sets stay outer; the certain sets hold points of configurations
within the ranges, which may self-collide).

* Tool point: the origin of the tip body's frame (default: the last, in depth-first order,
  of the bodies behind the most moving joints, e.g. the UR5's ``tool0``, the Panda's
  ``panda_hand_tcp`` side; ``tool=`` names another body).
* **possible** (a guaranteed outer set): the joint box is paved by bisection; each box's
  interval forward kinematics (:mod:`coverings.urdf_workspace`, outward rounded) encloses the
  tool point and both ends of every link capsule's axis over the box. A box is kept once
  every enclosure is narrower than ``target`` (default 2δ) or when the box budget is spent;
  otherwise it is split at the middle of the joint of largest effect (joint width × its
  lever: the largest distance of a tool point or link end from the joint's origin over a few
  random configurations — a heuristic; it only decides where to split, never what is kept).
  Every voxel met by a kept box's tool enclosure is in the workspace; every voxel met by the
  convex hull of a link axis's two end boxes (the hull holds the segment for every
  configuration of the box) is in the area. The hull is covered by pieces: for t ∈ [t0, t1]
  the points (1-t)·a + t·b (a, b in the end boxes) lie in the box hull of the two
  interpolated boxes at t0 and t1, with t steps ≤ δ along the axis; boxes are padded by
  :data:`PAD` against the rounding of that interpolation.
* **certain**: voxels holding a proven point. At the centres of the kept boxes and at
  random configurations within the ranges, the interval kinematics of the degenerate box
  [q, q] encloses the exact point (tool point; link axis points (1-t)·p0 + t·p1 at spacing
  ≤ δ); the voxel is marked only when that enclosure (padded) lies inside one voxel. Each
  certain voxel keeps its witness (q; for the area also the link and t).

Voxel index: ``floor(x/δ + 0.5)`` (:class:`coverings.voxels.VoxelSet`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from kinematics.params import ConfigError
from kinematics.robots.urdf_chain import FIXED, REVOLUTE, UrdfChain

from .urdf_workspace import _run, _run_centred
from .voxels import VoxelSet

log = logging.getLogger(__name__)

PAD = 1e-9  # [m] added to every box against the float rounding of the hull interpolation
MAX_GRID = 200_000_000  # voxels of the dense grid the possible sets are painted into
DEFAULT_BUDGET = 2_000_000  # boxes evaluated by the paving


@dataclass(frozen=True, eq=False)
class UrdfLayers:
    """The layers of one URDF arm in its base frame (frame name ``frame``).

    ``*_witness_ijk`` (n, 3) are the certain voxels (one row each) with their witness
    configuration ``*_witness_q`` (n, dof) [SI]; the area's witness point is
    (1-t)·p0 + t·p1 of link ``area_witness_link`` at ``area_witness_t``.
    """

    robot: str
    frame: str
    delta: float
    target: float
    tool: str
    workspace_possible: VoxelSet
    workspace_certain: VoxelSet
    workspace_witness_ijk: np.ndarray
    workspace_witness_q: np.ndarray
    area_possible: VoxelSet
    area_certain: VoxelSet
    area_witness_ijk: np.ndarray
    area_witness_q: np.ndarray
    area_witness_link: np.ndarray
    area_witness_t: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)


def tool_points(chain: UrdfChain, q, tool: str | None = None) -> np.ndarray:
    """Tool points (N, 3) [m] (origin of the tool body's frame) for q (N, dof), float FK."""
    k = _tool_index(chain, tool)
    return chain.frames(q)[:, k, :, 3]


def _depth(chain: UrdfChain, k: int) -> int:
    n = 0
    while chain.parent[k] >= 0:
        n += int(chain.qidx[k] >= 0)
        k = int(chain.parent[k])
    return n


def _tool_index(chain: UrdfChain, tool: str | None) -> int:
    if tool is None:  # the last of the bodies behind the most moving joints
        depth = [_depth(chain, k) for k in range(len(chain.body_names))]
        return max(range(len(depth)), key=lambda k: (depth[k], k))
    if tool not in chain.body_names:
        raise ValueError(f"tool body {tool!r} is not a link of {chain.name}: {chain.body_names}")
    return chain.body_names.index(tool)


@njit(cache=True)
def _paint_kernel(a_lo, a_hi, b_lo, b_hi, delta, pad, org, grid):
    """Mark in ``grid`` (voxel org + (a, b, c)) every voxel met by the hull of the boxes
    [a_lo, a_hi] and [b_lo, b_hi] (M, 3) (pieces of t-length giving steps <= delta);
    True (and stop) if a piece leaves the grid."""
    for m in range(a_lo.shape[0]):
        d = 0.0
        for j in range(3):
            d = max(d, abs(0.5 * (b_lo[m, j] + b_hi[m, j] - a_lo[m, j] - a_hi[m, j])))
        n = int(math.ceil(d / delta)) if d > 0.0 else 1
        n = max(n, 1)
        for s in range(n):
            t0 = s / n
            t1 = (s + 1) / n
            i0 = np.empty(3, np.int64)
            i1 = np.empty(3, np.int64)
            for j in range(3):
                lo0 = (1.0 - t0) * a_lo[m, j] + t0 * b_lo[m, j]
                lo1 = (1.0 - t1) * a_lo[m, j] + t1 * b_lo[m, j]
                hi0 = (1.0 - t0) * a_hi[m, j] + t0 * b_hi[m, j]
                hi1 = (1.0 - t1) * a_hi[m, j] + t1 * b_hi[m, j]
                lo = min(lo0, lo1) - pad
                hi = max(hi0, hi1) + pad
                i0[j] = int(math.floor(lo / delta + 0.5)) - org[j]
                i1[j] = int(math.floor(hi / delta + 0.5)) - org[j]
            for j in range(3):
                if i0[j] < 0 or i1[j] >= grid.shape[j]:
                    return True
            for a in range(i0[0], i1[0] + 1):
                for b in range(i0[1], i1[1] + 1):
                    for c in range(i0[2], i1[2] + 1):
                        grid[a, b, c] = True
    return False


@njit(cache=True, inline="always")
def _rho_range(xlo, xhi, ylo, yhi, ax, ay):
    """Distance range from the vertical line (ax, ay) to the rectangle [xlo,xhi]×[ylo,yhi]."""
    dx = max(xlo - ax, 0.0, ax - xhi)
    dy = max(ylo - ay, 0.0, ay - yhi)
    fx = max(abs(xlo - ax), abs(xhi - ax))
    fy = max(abs(ylo - ay), abs(yhi - ay))
    return math.sqrt(dx * dx + dy * dy), math.sqrt(fx * fx + fy * fy)


@njit(cache=True)
def _paint_ring_kernel(a_lo, a_hi, b_lo, b_hi, delta, pad, ax, ay, drho, korg, grid):
    """Like :func:`_paint_kernel`, for the solid of revolution about the vertical line
    (ax, ay): mark in ``grid`` (rho cell r = floor(rho/drho), z layer korg + c) every cell
    met by the (rho, z) range of a hull piece."""
    for m in range(a_lo.shape[0]):
        d = 0.0
        for j in range(3):
            d = max(d, abs(0.5 * (b_lo[m, j] + b_hi[m, j] - a_lo[m, j] - a_hi[m, j])))
        n = int(math.ceil(d / delta)) if d > 0.0 else 1
        n = max(n, 1)
        for s in range(n):
            t0 = s / n
            t1 = (s + 1) / n
            lo = np.empty(3)
            hi = np.empty(3)
            for j in range(3):
                lo0 = (1.0 - t0) * a_lo[m, j] + t0 * b_lo[m, j]
                lo1 = (1.0 - t1) * a_lo[m, j] + t1 * b_lo[m, j]
                hi0 = (1.0 - t0) * a_hi[m, j] + t0 * b_hi[m, j]
                hi1 = (1.0 - t1) * a_hi[m, j] + t1 * b_hi[m, j]
                lo[j] = min(lo0, lo1) - pad
                hi[j] = max(hi0, hi1) + pad
            r0, r1 = _rho_range(lo[0], hi[0], lo[1], hi[1], ax, ay)
            i0 = int(math.floor(max(r0 - pad, 0.0) / drho))
            i1 = int(math.floor((r1 + pad) / drho))
            k0 = int(math.floor(lo[2] / delta + 0.5)) - korg
            k1 = int(math.floor(hi[2] / delta + 0.5)) - korg
            if i1 >= grid.shape[0] or k0 < 0 or k1 >= grid.shape[1]:
                return True
            for a in range(i0, i1 + 1):
                for c in range(k0, k1 + 1):
                    grid[a, c] = True
    return False


@njit(cache=True)
def _rings_to_voxels(grid, korg, drho, delta, pad, ax, ay, org, out):
    """out[a, b, c] (voxel org + (a, b, c)) = the voxel's (rho, z) range meets a marked
    cell of ``grid`` (rho cells, z layers korg + c)."""
    for a in range(out.shape[0]):
        xlo = (org[0] + a - 0.5) * delta
        xhi = (org[0] + a + 0.5) * delta
        for b in range(out.shape[1]):
            ylo = (org[1] + b - 0.5) * delta
            yhi = (org[1] + b + 0.5) * delta
            r0, r1 = _rho_range(xlo, xhi, ylo, yhi, ax, ay)
            i0 = int(math.floor(max(r0 - pad, 0.0) / drho))
            i1 = min(int(math.floor((r1 + pad) / drho)), grid.shape[0] - 1)
            for c in range(out.shape[2]):
                kk = org[2] + c - korg
                if kk < 0 or kk >= grid.shape[1]:
                    continue
                for i in range(i0, i1 + 1):
                    if grid[i, kk]:
                        out[a, b, c] = True
                        break


def _revolution_axis(chain: UrdfChain) -> tuple[float, float] | None:
    """(ax, ay) [m] of the first joint's axis when every point it moves revolves about the
    vertical line through (ax, ay) (a revolute joint driven by q[0] only, z axis exactly,
    fixed ancestors with identity rotations, range of a full turn), else None."""
    lo, hi = chain.limits()
    bodies = np.flatnonzero(chain.qidx == 0)
    if len(bodies) != 1 or hi[0] - lo[0] < 2 * math.pi - 1e-9:
        return None
    b = int(bodies[0])
    if int(chain.jtype[b]) != REVOLUTE or abs(chain.axis[b, 2]) != 1.0:
        return None
    k, t = b, np.zeros(3)
    while k >= 0:
        if k != b and int(chain.jtype[k]) != FIXED:
            return None
        if not np.array_equal(chain.origin[k, :, :3], np.eye(3)):
            return None
        t = t + chain.origin[k, :, 3]
        k = int(chain.parent[k])
    return float(t[0]), float(t[1])


@njit(cache=True)
def _single_voxel_kernel(lo, hi, delta, pad, out):
    """out[m] = the voxel index (3,) holding the padded box [lo, hi] (M, 3), or a row with
    out[m, 0] = INT64_MIN when the box meets more than one voxel."""
    for m in range(lo.shape[0]):
        ok = True
        for j in range(3):
            a = int(math.floor((lo[m, j] - pad) / delta + 0.5))
            b = int(math.floor((hi[m, j] + pad) / delta + 0.5))
            if a != b:
                ok = False
            out[m, j] = a
        if not ok:
            out[m, 0] = np.iinfo(np.int64).min


def _single_voxels(lo: np.ndarray, hi: np.ndarray, delta: float) -> np.ndarray:
    out = np.empty((lo.shape[0], 3), np.int64)
    _single_voxel_kernel(np.ascontiguousarray(lo), np.ascontiguousarray(hi), delta, PAD, out)
    return out


def _levers(chain: UrdfChain, k_tool: int, rng: np.random.Generator) -> np.ndarray:
    """Per joint (dof,): a rough lever [m] (largest distance from the body frame origin of
    the joint to a tool point or link end) over a few random configurations; 1 for a
    prismatic joint. Only a splitting heuristic."""
    lo, hi = chain.limits()
    q = rng.uniform(lo, hi, size=(32, len(lo)))
    f = chain.frames(q)
    s = chain.link_segments(q).reshape(len(q), -1, 3)
    pts = np.concatenate([f[:, k_tool, :, 3][:, None], s], axis=1)  # (N, P, 3)
    lever = np.full(len(lo), 1e-3)
    for b in range(len(chain.body_names)):
        i = int(chain.qidx[b])
        if i < 0:
            continue
        if int(chain.jtype[b]) != REVOLUTE:
            lever[i] = max(lever[i], 1.0)
            continue
        d = np.linalg.norm(pts - f[:, b, None, :, 3], axis=2).max()
        lever[i] = max(lever[i], abs(chain.mult[b]) * d)
    return lever


def _ends(s_lo, s_hi):
    """(B, L, 2, 3) -> end boxes a_lo, a_hi, b_lo, b_hi each (B*L, 3)."""
    a_lo = s_lo[:, :, 0].reshape(-1, 3)
    a_hi = s_hi[:, :, 0].reshape(-1, 3)
    b_lo = s_lo[:, :, 1].reshape(-1, 3)
    b_hi = s_hi[:, :, 1].reshape(-1, 3)
    return a_lo, a_hi, b_lo, b_hi


def _dedup(ijk: np.ndarray, *rest: np.ndarray):
    """First row of each distinct voxel index row."""
    if len(ijk) == 0:
        return (ijk, *rest)
    _, first = np.unique(ijk, axis=0, return_index=True)
    first.sort()
    return (ijk[first], *(r[first] for r in rest))


def urdf_layers(
    chain: UrdfChain,
    delta: float,
    *,
    target: float | None = None,
    budget: int = DEFAULT_BUDGET,
    n_random: int = 100_000,
    n_area_configs: int = 50_000,
    tool: str | None = None,
    area: bool = True,
    seed: int = 0,
    frame: str | None = None,
    revolve: bool = True,
    centred: bool = False,
) -> UrdfLayers:
    """Possible and certain workspace / area layers of ``chain`` (module docstring).

    Args:
        delta: voxel edge [m], > 0.
        target: a box is kept once all its enclosures are narrower than this [m]
            (default 2·delta), > 0.
        budget: most joint boxes evaluated (>= 1); when the next level would pass it, only
            the widest pending boxes are split and the others kept as they are (still outer,
            only coarser).
        n_random: random configurations for the certain workspace, and at most as many
            box centres (the interval FK costs ~30-60 µs per configuration for the UR5).
        n_area_configs: configurations (box centres first, then random) for the certain area.
        tool: body whose frame origin is the tool point (default: the last body).
        area: also the area layers (else they are empty).
        revolve: use the first joint's symmetry when :func:`_revolution_axis` finds it.
        centred: intersect the paving boxes' enclosures with their mean-value form
            (:func:`coverings.urdf_workspace._run_centred`; tighter for narrow boxes, so
            boxes are kept sooner; measured on the UR5: the same volumes at budgets that
            leave the kept boxes wide, 1.7-5× slower — off by default).
    """
    if not (isinstance(delta, (int, float)) and math.isfinite(delta) and delta > 0):
        raise ValueError(f"delta must be a finite length > 0 m, got {delta!r}")
    delta = float(delta)
    target = 2.0 * delta if target is None else float(target)
    if not (math.isfinite(target) and target > 0):
        raise ValueError(f"target must be a finite length > 0 m, got {target!r}")
    if budget < 1:
        raise ValueError(f"budget must be >= 1 boxes, got {budget}")
    frame = frame or f"{chain.name}_base"
    k_tool = _tool_index(chain, tool)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    q_lo, q_hi = chain.limits()
    dof = len(q_lo)
    lever = _levers(chain, k_tool, rng)

    # root enclosure: the grid
    f_lo, f_hi, s_lo, s_hi = _run(chain, q_lo[None], q_hi[None])
    all_lo = np.concatenate([f_lo[0, k_tool, 9:][None], s_lo[0].reshape(-1, 3)]).min(axis=0)
    all_hi = np.concatenate([f_hi[0, k_tool, 9:][None], s_hi[0].reshape(-1, 3)]).max(axis=0)
    axis = _revolution_axis(chain) if revolve else None
    if axis is not None:  # the xy square around the disk the revolved points fill
        r_max = _rho_range(all_lo[0], all_hi[0], all_lo[1], all_hi[1], *axis)[1]
        all_lo[:2] = np.array(axis) - r_max
        all_hi[:2] = np.array(axis) + r_max
    # two voxels of margin (sub-box enclosures lie inside the root enclosure)
    org = np.floor((all_lo - PAD) / delta + 0.5).astype(np.int64) - 2
    top = np.floor((all_hi + PAD) / delta + 0.5).astype(np.int64) + 2
    shape = tuple(int(v) for v in top - org + 1)
    if math.prod(shape) > MAX_GRID:
        raise ConfigError(
            f"delta = {delta * 1e3:g} mm (--delta-mm) gives a grid of {shape} voxels over the "
            f"root enclosure (more than {MAX_GRID}); choose a larger delta"
        )
    if axis is None:
        ws_grid = np.zeros(shape, np.bool_)
        ar_grid = np.zeros(shape, np.bool_)

        def paint(a_lo, a_hi, b_lo, b_hi, grid):
            if _paint_kernel(a_lo, a_hi, b_lo, b_hi, delta, PAD, org, grid):
                raise RuntimeError("an enclosure left the root enclosure's grid")
    else:
        ax, ay = axis
        drho = delta / 4
        rshape = (int((r_max + 2 * delta) / drho) + 2, shape[2])
        ws_grid = np.zeros(rshape, np.bool_)
        ar_grid = np.zeros(rshape, np.bool_)

        def paint(a_lo, a_hi, b_lo, b_hi, grid):
            if _paint_ring_kernel(a_lo, a_hi, b_lo, b_hi, delta, PAD, ax, ay, drho, org[2], grid):
                raise RuntimeError("an enclosure left the root enclosure's (rho, z) grid")

    boxes_lo, boxes_hi = q_lo[None].copy(), q_hi[None].copy()
    if axis is not None:  # every point moved by q[0] revolves: pave with q[0] fixed
        # (the mid-range value: its enclosures lie inside the root enclosure's grid)
        boxes_lo[:, 0] = boxes_hi[:, 0] = 0.5 * (q_lo[0] + q_hi[0])
    evaluated, kept, level, budget_hit = 0, 0, 0, False
    centres: list[np.ndarray] = []
    enclose = _run_centred if centred else _run
    while len(boxes_lo):
        f_lo, f_hi, s_lo, s_hi = enclose(chain, boxes_lo, boxes_hi)
        evaluated += len(boxes_lo)
        t_lo = np.ascontiguousarray(f_lo[:, k_tool, 9:])
        t_hi = np.ascontiguousarray(f_hi[:, k_tool, 9:])
        width = (t_hi - t_lo).max(axis=1)
        if area and s_lo.shape[1]:
            width = np.maximum(width, (s_hi - s_lo).max(axis=(1, 2, 3)))
        done = width <= target
        n_split = int((~done).sum())
        if evaluated + 2 * n_split > budget:  # split only the widest boxes the budget allows
            allow = max(0, (budget - evaluated) // 2)
            order = np.argsort(-np.where(done, -np.inf, width), kind="stable")
            done[order[allow:]] = True
            budget_hit = n_split > allow
        idx = np.flatnonzero(done)
        if len(idx):
            paint(t_lo[idx], t_hi[idx], t_lo[idx], t_hi[idx], ws_grid)
            if area and s_lo.shape[1]:
                e0, e1, e2, e3 = (np.ascontiguousarray(e) for e in _ends(s_lo[idx], s_hi[idx]))
                paint(e0, e1, e2, e3, ar_grid)
            cen = 0.5 * (boxes_lo[idx] + boxes_hi[idx])
            if axis is not None:  # any q[0] in the range: spread the centres over it
                cen[:, 0] = rng.uniform(q_lo[0], q_hi[0], size=len(cen))
            centres.append(cen)
            kept += len(idx)
        rest = np.flatnonzero(~done)
        lo, hi = boxes_lo[rest], boxes_hi[rest]
        j = np.argmax((hi - lo) * lever, axis=1)
        mid = 0.5 * (lo[np.arange(len(rest)), j] + hi[np.arange(len(rest)), j])
        lo2, hi1 = lo.copy(), hi.copy()
        hi1[np.arange(len(rest)), j] = mid
        lo2[np.arange(len(rest)), j] = mid
        boxes_lo = np.concatenate([lo, lo2])
        boxes_hi = np.concatenate([hi1, hi])
        level += 1
        log.debug("level %d: %d boxes kept, %d pending", level, kept, len(boxes_lo))
    t_pave = time.perf_counter() - t0
    if axis is not None:
        grids = []
        for g in (ws_grid, ar_grid):
            out = np.zeros(shape, np.bool_)
            _rings_to_voxels(g, org[2], drho, delta, PAD, ax, ay, org, out)
            grids.append(out)
        ws_grid, ar_grid = grids
    ws_possible = VoxelSet.from_dense(ws_grid, org, delta, frame=frame)
    ar_possible = VoxelSet.from_dense(ar_grid, org, delta, frame=frame)

    # certain: degenerate boxes at box centres and random configurations
    cen = np.concatenate(centres) if centres else np.empty((0, dof))
    if len(cen) > n_random:  # as many box centres as random configurations, at most
        cen = cen[rng.choice(len(cen), n_random, replace=False)]
    rand = rng.uniform(q_lo, q_hi, size=(n_random, dof))
    qs = np.concatenate([cen, rand])
    ws_ijk, ws_q = [], []
    for c in range(0, len(qs), 100_000):
        q = qs[c : c + 100_000]
        f_lo, f_hi, _, _ = _run(chain, q, q)
        ijk = _single_voxels(f_lo[:, k_tool, 9:], f_hi[:, k_tool, 9:], delta)
        ok = ijk[:, 0] != np.iinfo(np.int64).min
        ws_ijk.append(ijk[ok])
        ws_q.append(q[ok])
    w_ijk, w_q = _dedup(np.concatenate(ws_ijk), np.concatenate(ws_q))
    ws_certain = VoxelSet.from_indices(w_ijk, delta, frame=frame)

    a_ijk = np.empty((0, 3), np.int64)
    a_q = np.empty((0, dof))
    a_link = np.empty(0, np.int64)
    a_t = np.empty(0)
    if area and chain.cap_body.shape[0]:
        qa = qs[np.linspace(0, len(qs) - 1, min(n_area_configs, len(qs))).astype(np.int64)]
        parts: list[tuple[np.ndarray, ...]] = []
        for c in range(0, len(qa), 20_000):
            q = qa[c : c + 20_000]
            _, _, s_lo, s_hi = _run(chain, q, q)
            a0l, a0h, a1l, a1h = s_lo[:, :, 0], s_hi[:, :, 0], s_lo[:, :, 1], s_hi[:, :, 1]
            length = np.linalg.norm(0.5 * (a1l + a1h - a0l - a0h), axis=2).max(axis=0)  # (L,)
            for link in range(s_lo.shape[1]):
                n = max(1, int(math.ceil(length[link] / delta)))
                for t in np.linspace(0.0, 1.0, n + 1):
                    lo = (1 - t) * a0l[:, link] + t * a1l[:, link]
                    hi = (1 - t) * a0h[:, link] + t * a1h[:, link]
                    ijk = _single_voxels(lo, hi, delta)
                    ok = ijk[:, 0] != np.iinfo(np.int64).min
                    k = int(ok.sum())
                    parts.append((ijk[ok], q[ok], np.full(k, link), np.full(k, t)))
            # keep the lists short: dedup as we go
            cat = [np.concatenate([p[i] for p in parts]) for i in range(4)]
            parts = [_dedup(*cat)]
        a_ijk, a_q, a_link, a_t = parts[0]
    ar_certain = VoxelSet.from_indices(a_ijk, delta, frame=frame)
    stats = {
        "boxes_evaluated": evaluated,
        "boxes_kept": kept,
        "budget": budget,
        "budget_hit": budget_hit,
        "levels": level,
        "revolution_axis_xy": axis,
        "revolve": revolve,
        "centred": centred,
        "n_random": n_random,
        "n_area_configs": n_area_configs,
        "seed": seed,
        "area": area,
        "seconds_paving": round(t_pave, 3),
        "seconds": round(time.perf_counter() - t0, 3),
        "workspace_possible": ws_possible.count,
        "workspace_certain": ws_certain.count,
        "area_possible": ar_possible.count,
        "area_certain": ar_certain.count,
    }
    log.info("%s layers at %g mm: %s", chain.name, delta * 1e3, stats)
    return UrdfLayers(
        chain.name, frame, delta, target, chain.body_names[k_tool],
        ws_possible, ws_certain, w_ijk, w_q,
        ar_possible, ar_certain, a_ijk, a_q, a_link, a_t, stats,
    )  # fmt: skip


ALGORITHM = "urdf-layers-v2"  # bump when the construction changes (part of the hash)
KINDS = ("workspace_possible", "workspace_certain", "area_possible", "area_certain")


def options_hash(chain: UrdfChain, delta: float, *, target: float | None = None,
                 tool: str | None = None, budget: int = DEFAULT_BUDGET, revolve: bool = True,
                 centred: bool = False, n_random: int = 100_000, n_area_configs: int = 50_000,
                 seed: int = 0, area: bool = True) -> str:  # fmt: skip
    """SHA-256 of everything the layers of ``urdf_layers(chain, delta, ...)`` depend on: the
    chain (tree, origins, axes, joint ranges, capsule axes), δ, the target width, the tool, the
    budget, the revolution shortcut, the certain sets' sample counts and seed, whether the
    area was computed (``area=False`` leaves the area sets empty: another hash; the hash of
    the default is that of files written before the flag was recorded), and the algorithm
    (the defaults of :func:`urdf_layers`)."""
    h = hashlib.sha256(ALGORITHM.encode())
    lo, hi = chain.limits()
    for a in (chain.parent, chain.origin, chain.jtype, chain.axis, chain.qidx, chain.mult,
              chain.offset, chain.cap_body, chain.cap_ends, lo, hi):  # fmt: skip
        arr = np.ascontiguousarray(a)
        h.update(str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes())
    target = 2.0 * float(delta) if target is None else float(target)
    tool_name = chain.body_names[_tool_index(chain, tool)]
    opts = [budget, revolve, n_random, n_area_configs, seed, centred]
    h.update(json.dumps([float(delta), target, tool_name, *opts]).encode())
    if not area:
        h.update(b"area=False")
    return h.hexdigest()


def layers_hash(chain: UrdfChain, lay: UrdfLayers) -> str:
    """:func:`options_hash` of the options ``lay`` was built with."""
    st = lay.stats
    return options_hash(chain, lay.delta, target=lay.target, tool=lay.tool,
                        budget=st["budget"], revolve=st["revolve"],
                        centred=st.get("centred", False),
                        n_random=st["n_random"], n_area_configs=st["n_area_configs"],
                        seed=st["seed"], area=st.get("area", True))  # fmt: skip


def saved_options(chain: UrdfChain, delta: float, meta: dict[str, Any]) -> dict[str, Any] | None:
    """The options (δ [m], target [m], tool, budget, ...) a set written by
    :func:`save_urdf_layers` was built with (its δ and ``VoxelSet.load`` metadata ``meta``)
    when they give back its recorded hash for ``chain`` — a layer of this very chain by this
    algorithm —, else None (another chain, another algorithm, or metadata not ours)."""
    st: Any = meta.get("stats")
    try:
        opts: dict[str, Any] = {
            "target": float(meta["target"]),
            "tool": str(meta["tool"]),
            "budget": int(st["budget"]),
            "revolve": bool(st["revolve"]),
            "centred": bool(st.get("centred", False)),
            "n_random": int(st["n_random"]),
            "n_area_configs": int(st["n_area_configs"]),
            "seed": int(st["seed"]),
            "area": bool(st.get("area", True)),
        }
        key = options_hash(chain, float(delta), **opts)
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return {"delta": float(delta), **opts} if key == meta.get("hash") else None


def save_urdf_layers(chain: UrdfChain, lay: UrdfLayers, directory: str | Path) -> list[Path]:
    """Write the four sets as ``<robot>_<kind>.npz`` (kinds :data:`KINDS`) in ``directory``,
    each with the robot, :func:`layers_hash`, δ and the stats in its metadata (the witnesses
    stay in memory)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    key = layers_hash(chain, lay)
    out = []
    for kind in KINDS:
        p = d / f"{lay.robot}_{kind}.npz"
        getattr(lay, kind).save(p, robot=lay.robot, kind=kind, hash=key, tool=lay.tool,
                                target=lay.target, stats=lay.stats)  # fmt: skip
        out.append(p)
    return out
