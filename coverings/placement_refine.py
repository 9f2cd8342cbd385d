"""``--refine``: adaptive bisection of the covering's boxes near the closest pair, for a
placement the voxel bound of :mod:`coverings.placement_proof` leaves undecided (issue 16).

The tripod's possible area is a union of voxels that meet the link enclosures of lattice
cells of the covering's inner and boundary boxes; the voxels add up to √3·δ of slack. Here
the voxel level is skipped: every box B of the covering (inner ∪ boundary, a cover of the
feasible (z, ψ, θ) set) gets, by interval arithmetic, the boxes [E_i], [O], [O'] of its
link end points (frame 1, :func:`kinematics.tripod.leg_plane`,
:func:`kinematics.tripod.tool_point_closed`); every point of link l over B lies in the hull
of the two end-point boxes, which lies in the segment between their centres grown by the
box of the larger half-widths w. So for a serial pixel square S

    dist(link l over B, S) ≥ dist(centre segment, S) − ‖w‖₂

(the segment-square distance exact, as in :func:`coverings.placement_proof
.cube_square_distances`). Pairs (B, l) whose bound does not exceed the radii sum are
bisected (B along its widest scaled side) and re-enclosed (interval extensions are
inclusion-monotone: a child's bound is also at least its parent's). Base edges are exact
segments. The serial side stays at its pixels (side δ).

Budget: at most ``max_boxes`` re-enclosed boxes and ``max_seconds`` per placement
(defaults :data:`MAX_BOXES`, :data:`MAX_SECONDS`); refinement stops earlier when every pair
is above the radii sum (proven safe), when a pair's bound is 0 (the enclosure and a pixel
meet: refining cannot prove it safe; a witness is searched from the boxes' centres).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

from kinematics.params import Scene
from kinematics.segments import segment_box_distances
from kinematics.tripod import LEG_DIRS, leg_plane, tool_point_closed

from .interval import Interval, lower, upper
from .paving import Paving

#: default budget of one refinement: re-enclosed boxes, seconds
MAX_BOXES = 200_000
MAX_SECONDS = 2.0
#: links enclosed per box: leg1-3 (D_i E_i), platform12, 23, 31, tool (O O')
N_BOX_LINKS = 7
#: [m] taken off every bound for rounding (far above it)
SLACK = 1e-9


@njit(cache=True, parallel=True)
def _enclose(lo, hi, r, R, h, out):
    """out (n, 7, 2, 2, 3) [link, end point, lo / hi, xyz] [m]: interval boxes of the end
    points of the 7 moving tripod links over the boxes [lo, hi] (n, 3) in (z, ψ, θ)."""
    for b in prange(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        psi = Interval(lo[b, 1], hi[b, 1])
        th = Interval(lo[b, 2], hi[b, 2])
        sp = math.sin(psi)
        cp = math.cos(psi)
        st = math.sin(th)
        ct = math.cos(th)
        q0 = leg_plane(z, sp, cp, st, ct, r, 0)
        q1 = leg_plane(z, sp, cp, st, ct, r, 1)
        q2 = leg_plane(z, sp, cp, st, ct, r, 2)
        e0 = (q0[0] * LEG_DIRS[0][0], q0[0] * LEG_DIRS[0][1], q0[1])
        e1 = (q1[0] * LEG_DIRS[1][0], q1[0] * LEG_DIRS[1][1], q1[1])
        e2 = (q2[0] * LEG_DIRS[2][0], q2[0] * LEG_DIRS[2][1], q2[1])
        o = ((e0[0] + e1[0] + e2[0]) / 3.0, (e0[1] + e1[1] + e2[1]) / 3.0,
             (e0[2] + e1[2] + e2[2]) / 3.0)  # fmt: skip
        op = tool_point_closed(z, sp, cp, st, ct, r, h)
        for k in range(3):
            for i in range(3):
                e = e0 if i == 0 else (e1 if i == 1 else e2)
                f = e1 if i == 0 else (e2 if i == 1 else e0)
                d = R * LEG_DIRS[i][k] if k < 2 else 0.0
                out[b, i, 0, 0, k] = d  # D_i (exact)
                out[b, i, 0, 1, k] = d
                out[b, i, 1, 0, k] = lower(e[k])
                out[b, i, 1, 1, k] = upper(e[k])
                out[b, 3 + i, 0, 0, k] = lower(e[k])  # platform edge E_i E_{i+1}
                out[b, 3 + i, 0, 1, k] = upper(e[k])
                out[b, 3 + i, 1, 0, k] = lower(f[k])
                out[b, 3 + i, 1, 1, k] = upper(f[k])
            out[b, 6, 0, 0, k] = lower(o[k])
            out[b, 6, 0, 1, k] = upper(o[k])
            out[b, 6, 1, 0, k] = lower(op[k])
            out[b, 6, 1, 1, k] = upper(op[k])


def enclose(scene: Scene, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, 7, 2, 2, 3) [m] frame 1: the end-point boxes of the 7 moving links over the boxes
    [lo, hi] (n, 3) in (z [m], ψ, θ [rad]) (:func:`_enclose`)."""
    lo = np.ascontiguousarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.ascontiguousarray(hi, dtype=np.float64).reshape(-1, 3)
    if lo.shape != hi.shape or (lo > hi).any():
        raise ValueError("boxes: lo and hi (n, 3) with lo <= hi")
    tp = scene.tripod
    out = np.empty((len(lo), N_BOX_LINKS, 2, 2, 3))
    _enclose(lo, hi, tp.platform_radius, tp.base_radius, tp.tool_offset, out)
    return out


def segment_square_distances(p0, p1, c_square, rot, delta: float) -> np.ndarray:
    """(N,) exact distances [m] from segments p0-p1 (N, 3) to squares of side δ centred at
    c_square (N, 3) spanning the x-z plane of the frame ``rot`` (3, 3) (all in one frame)."""
    h = 0.5 * delta
    a = (np.asarray(p0, dtype=np.float64) - c_square) @ rot
    b = (np.asarray(p1, dtype=np.float64) - c_square) @ rot
    n = len(a)
    lo = np.tile([-h, 0.0, -h], (n, 1))
    return segment_box_distances(a, b, lo, -lo)[0]


@dataclass
class Refinement:
    """What one refinement did (:func:`refine_bound`)."""

    lower_bound: float  # [m] certified bound after refinement (min over every pair)
    settled: bool  # True when the bound exceeds the radii sum
    boxes_enclosed: int
    bisections: int
    open_pairs: int  # pairs (box, link) still at or below the radii sum
    seconds: float
    stop: str  # why it stopped
    seeds: np.ndarray  # (k, 3) centres (z, ψ, θ) of the boxes of the smallest bounds

    def as_dict(self, radii: float) -> dict:
        return {
            "lower_bound_mm": self.lower_bound * 1e3,
            "settled": self.settled,
            "boxes_enclosed": self.boxes_enclosed,
            "bisections": self.bisections,
            "open_pairs": self.open_pairs,
            "seconds": self.seconds,
            "stopped": self.stop,
            "gap_mm": (radii - self.lower_bound) * 1e3,
        }


#: the refiner starts from a covering this many times coarser than the scene's δ (any
#: covering's inner ∪ boundary boxes hold every feasible point; bisection refines it)
COARSE = 4.0
_SAMPLES = 9  # points along each centre segment for the nearest-pixel bound


def coarse_cover(scene: Scene, factor: float = COARSE) -> Paving:
    """A covering of the scene's (z, ψ, θ) box at accuracy factor·δ (the constraints and
    classifier of :func:`coverings.workspace.cover_tripod`)."""
    import dataclasses

    from .paving import pave
    from .tripod_constraints import TripodConstraints
    from .workspace import covering_box

    delta = factor * scene.covering.delta
    cons = TripodConstraints(scene.tripod, det_sign=scene.tripod.det_sign)
    if cons.centred_width is None:
        cons = dataclasses.replace(cons, centred_width=1.25 * delta / scene.covering.angle_scale)
    lo, hi, scale = covering_box(scene)
    return pave(cons.classifier(), lo, hi, scale=scale, delta=delta,
                names=("z", "psi", "theta"), initial_splits=(4, 4, 4))  # fmt: skip


class BoxRefiner:
    """The boxes of a covering (inner ∪ boundary) with their link enclosures, for
    :meth:`refine_bound` on many placements at one tilt (frame 1)."""

    def __init__(self, scene: Scene, paving: Paving):
        self.scene = scene
        self.lo = np.concatenate([paving.inner_lo, paving.boundary_lo])
        self.hi = np.concatenate([paving.inner_hi, paving.boundary_hi])
        self.scale = np.asarray(paving.scale, dtype=np.float64)
        self.enc = enclose(scene, self.lo, self.hi)
        tp = scene.tripod
        R = tp.base_radius
        d = np.array([[R * LEG_DIRS[i][0], R * LEG_DIRS[i][1], 0.0] for i in range(3)])
        self.base = np.stack([d, np.roll(d, -1, axis=0)], 1)  # (3, 2, 3) base edges

    def refine_bound(self, plane: np.ndarray, rot: np.ndarray, tr: np.ndarray, delta: float,
                     radii: float, close: np.ndarray | None = None, *,
                     max_boxes: int = MAX_BOXES,
                     max_seconds: float = MAX_SECONDS) -> Refinement:  # fmt: skip
        """Refined lower bound of the distance between the tripod's links (every
        configuration of the covering's boxes) and the serial pixels (centres ``plane`` (N, 3)
        in the arm's plane frame, y = 0, on a lattice of step δ; into frame 1 by p ↦ rot p +
        tr; squares of side δ).

        Per pair (box, link): the nearest-pixel bound min_k √(h_k² + max(0, e_k − √2δ/2)²)
        − √2δ/2 − s/2 − ‖w‖ (p_k: _SAMPLES points at spacing s on the centre segment, h_k
        its distance to the plane, e_k the in-plane distance transform of the pixel centres
        at p_k's cell); once a box is small (half-diagonal ≤ 2δ) the exact segment-square bound
        over the pixels in reach; never below its parent's bound.

        ``close`` (k, 3) [m] frame 1: centres of the voxels (side δ) of the tripod's
        certified possible area within the radii sum of the pixels. Every link point lies
        in that area, so a pair whose enclosure misses every close voxel has its points in
        voxels beyond the radii sum: it is settled (this keeps the bisection near the
        closest pair)."""
        t0 = time.perf_counter()
        cs = plane @ rot.T + tr
        tree = cKDTree(cs)
        sq_r = math.sqrt(2.0) / 2 * delta
        in_plane = _PlaneIndex(plane, delta)
        close_tree = cKDTree(close) if close is not None and len(close) else None
        if close is not None and not len(close):  # no voxel within reach: all settled
            return Refinement(
                radii + SLACK,
                True,
                0,
                0,
                0,
                time.perf_counter() - t0,
                "no voxel of the area within the radii sum",
                np.empty((0, 3)),
            )
        best = math.inf
        for p, q in self.base:  # base edges: exact segments
            best = min(best, _segment_to_squares(p, q, cs, tree, rot, delta, radii, sq_r))
        lo, hi, enc = self.lo, self.hi, self.enc
        link = np.tile(np.arange(N_BOX_LINKS), len(lo))
        box = np.repeat(np.arange(len(lo)), N_BOX_LINKS)
        parent_lb = np.full(len(link), -math.inf)
        enclosed = len(lo)
        bisections = 0
        stop = "every pair above the radii sum"
        seeds = np.empty((0, 3))
        t = np.linspace(0.0, 1.0, _SAMPLES)
        n_open = 0
        while True:
            e = enc[box, link]  # (m, 2, 2, 3)
            c = 0.5 * (e[:, :, 0] + e[:, :, 1])  # (m, 2, 3) end-point centres
            w = np.linalg.norm(0.5 * np.maximum(e[:, 0, 1] - e[:, 0, 0],
                                                e[:, 1, 1] - e[:, 1, 0]), axis=1)  # fmt: skip
            seg = c[:, 1] - c[:, 0]
            pts = c[:, None, 0] + t[None, :, None] * seg[:, None, :]
            nn = in_plane.lower((pts.reshape(-1, 3) - tr) @ rot).reshape(len(box), _SAMPLES)
            s_half = 0.5 * np.linalg.norm(seg, axis=1) / (_SAMPLES - 1)
            lb = nn.min(1) - sq_r - s_half - w - SLACK
            lb = np.maximum(lb, parent_lb)
            if close is not None:
                lb = np.where((lb <= radii) & _misses(c, w, e, close, close_tree, delta),
                              radii + SLACK, lb)  # fmt: skip
            # small boxes: the exact segment-square bound
            b_lo, b_hi = e[:, :, 0].min(1), e[:, :, 1].max(1)
            half = 0.5 * np.linalg.norm(b_hi - b_lo, axis=1)
            small = np.flatnonzero((lb <= radii) & (half <= 2 * delta))
            if len(small):
                mid = 0.5 * (b_lo[small] + b_hi[small])
                lists = tree.query_ball_point(mid, half[small] + radii + sq_r + 2 * SLACK)
                cnt = np.array([len(v) for v in lists], dtype=np.int64)
                it = np.repeat(np.arange(len(small)), cnt)
                if len(it):
                    si = np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])
                    j = small[it]
                    d = segment_square_distances(c[j, 0], c[j, 1], cs[si], rot, delta) - w[j]
                    ex = np.full(len(small), math.inf)
                    np.minimum.at(ex, it, d - SLACK)
                else:
                    ex = np.full(len(small), math.inf)
                # squares out of reach are beyond the radii sum + 2 SLACK, so the bound is
                # the exact one capped there (none in reach: the cap)
                ex = np.minimum(ex, radii + SLACK)
                lb[small] = np.maximum(lb[small], ex)
            open_ = lb <= radii
            n_open = int(open_.sum())
            done_lb = float(lb[~open_].min()) if n_open < len(lb) else math.inf
            best = min(best, done_lb)
            if not n_open:
                break
            oi = np.flatnonzero(open_)
            order = oi[np.argsort(lb[oi])[:64]]
            seeds = 0.5 * (lo[box[order]] + hi[box[order]])
            worst = float(lb[oi].min())
            if worst <= 0.0 and _tiny(lo, hi, box[order[:1]], self.scale, delta):
                best = min(best, worst)
                stop = "an enclosure meets a pixel at the finest box size"
                break
            ob = np.unique(box[oi])
            if enclosed + 2 * len(ob) > max_boxes or time.perf_counter() - t0 > max_seconds:
                best = min(best, worst)
                stop = (f"budget: {enclosed} boxes enclosed (max {max_boxes}), "
                        f"{time.perf_counter() - t0:.2f} s (max {max_seconds:g} s)")  # fmt: skip
                break
            # bisect every box with an open pair along its widest scaled side
            wid = (hi[ob] - lo[ob]) * self.scale
            ax = wid.argmax(1)
            r = np.arange(len(ob))
            m = 0.5 * (lo[ob, ax] + hi[ob, ax])
            lo_a, hi_a = lo[ob].copy(), hi[ob].copy()
            lo_b, hi_b = lo[ob].copy(), hi[ob].copy()
            hi_a[r, ax] = m
            lo_b[r, ax] = m
            n_lo, n_hi = np.concatenate([lo_a, lo_b]), np.concatenate([hi_a, hi_b])
            new_enc = enclose(self.scene, n_lo, n_hi)
            enclosed += len(n_lo)
            bisections += len(ob)
            # the open pairs' children (both halves, same link), with the parent's bound
            pos = np.full(len(lo), -1, dtype=np.int64)
            pos[ob] = r
            k = pos[box[oi]]
            box = np.concatenate([k, k + len(ob)])
            link = np.tile(link[oi], 2)
            parent_lb = np.tile(lb[oi], 2)
            lo, hi, enc = n_lo, n_hi, new_enc
        if not math.isfinite(best):  # nothing within reach
            best = radii + SLACK
        settled = best > radii
        return Refinement(best, settled, enclosed, bisections, 0 if settled else n_open,
                          time.perf_counter() - t0, stop, seeds)  # fmt: skip


def _misses(c, w, e, close, tree, delta) -> np.ndarray:
    """(m,) bool: does the enclosure (centre segment c (m, 2, 3) grown by w (m,)) miss
    every close voxel (exact segment-box distance > w)?"""
    b_lo, b_hi = e[:, :, 0].min(1), e[:, :, 1].max(1)
    mid = 0.5 * (b_lo + b_hi)
    reach = 0.5 * np.linalg.norm(b_hi - b_lo, axis=1) + math.sqrt(3.0) / 2 * delta + 1e-9
    lists = tree.query_ball_point(mid, reach)
    cnt = np.array([len(v) for v in lists], dtype=np.int64)
    out = np.ones(len(c), dtype=bool)
    it = np.repeat(np.arange(len(c)), cnt)
    if len(it):
        vi = np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])
        lo = close[vi] - 0.5 * delta
        d = segment_box_distances(c[it, 0], c[it, 1], lo, lo + delta)[0] - w[it] - SLACK
        hit = np.zeros(len(c), dtype=bool)
        hit[it[d <= 0.0]] = True
        out &= ~hit
    return out


class _PlaneIndex:
    """Lower bounds of the distance from points to the pixel centres of a planar set."""

    def __init__(self, plane: np.ndarray, delta: float):
        from scipy.ndimage import distance_transform_edt

        self.delta = delta
        uv = plane[:, [0, 2]]
        self.u0 = uv.min(0)
        ij = np.rint((uv - self.u0) / delta).astype(np.int64)
        self.pad = int(math.ceil(0.1 / delta)) + 1
        mask = np.ones(tuple(ij.max(0) + 1 + 2 * self.pad), dtype=bool)
        mask[tuple((ij + self.pad).T)] = False
        self.edt = distance_transform_edt(mask) * delta  # [m] cell centre to nearest pixel
        self.u0 = self.u0 - self.pad * delta

    def lower(self, q: np.ndarray) -> np.ndarray:
        """(n,) [m] ≤ the distance from q (n, 3) (plane frame) to every pixel centre."""
        d = self.delta
        ij = np.rint((q[:, [0, 2]] - self.u0) / d).astype(np.int64)
        shape = np.array(self.edt.shape)
        inside = ((ij >= 0) & (ij < shape)).all(1)
        e = np.full(len(q), (self.pad - 1) * d)  # outside: beyond the padding
        e[inside] = self.edt[tuple(ij[inside].T)]
        e = np.maximum(e - math.sqrt(2.0) / 2 * d * (1 + 1e-12), 0.0)
        return np.sqrt(q[:, 1] ** 2 + e**2)


def _tiny(lo, hi, idx, scale, delta) -> bool:
    """Is the box idx below δ/64 on every scaled side (no use bisecting further)?"""
    return bool((((hi[idx] - lo[idx]) * scale) < delta / 64).all())


def _segment_to_squares(p, q, cs, tree, rot, delta, radii, sq_r) -> float:
    """Certified lower bound [m] of the distance from the segment p-q to the squares: the
    exact distance to those within reach less SLACK, capped at radii + SLACK (the squares
    out of reach are farther than radii + 2 SLACK)."""
    mid = 0.5 * (p + q)
    reach = 0.5 * float(np.linalg.norm(q - p)) + radii + sq_r + 2 * SLACK
    idx = np.asarray(tree.query_ball_point(mid, reach), dtype=np.int64)
    if not len(idx):
        return radii + SLACK
    n = len(idx)
    d = segment_square_distances(np.tile(p, (n, 1)), np.tile(q, (n, 1)), cs[idx], rot, delta)
    return min(float(d.min()) - SLACK, radii + SLACK)
