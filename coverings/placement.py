"""Safe placement of the two robots (paper Section 8, problem 2; condition 56).

For a placement (x_s, y_s, λ) of the serial arm, Δ is the minimum distance between the
voxel centres of the two technological areas, both in the tripod's frame 0. Verdict:

* ``intersect``: the areas share a voxel (Δ = 0);
* ``possible``: apart, but Δ ≤ D_link + k·δ — a collision of the links is possible
  (D_link = sum of the two link radii, the paper's link diameter when both are equal;
  k = √2 as printed in condition (56); ``diagonal="cube"`` uses √3, the sound value for
  cubic voxels, since a voxel centre is up to √3δ/2 from a point of its cube);
* ``safe``: Δ > D_link + k·δ.

Speed: the tripod's area is indexed once by an exact Euclidean distance transform of its
lattice (:mod:`coverings.edt`) over its bounding box plus a margin. The serial area is
moved into frame 0 as sub-cell points re-voxelised on the same lattice (the definition
:meth:`coverings.voxels.VoxelSet.transformed` uses), so every serial voxel is a lattice
point and its distance to the tripod area is one table look-up. Δ is exact: squared
distances are integers in voxel units. Serial voxels outside the indexed box are at least
``margin`` away; if every serial voxel is, Δ is found by brute force over the two
surfaces (nearest voxels of lattice sets lie on their 6-connected surfaces).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from kinematics.params import MM, Box, Scene
from kinematics.serial import serial_frame_pose

from .edt import INF, squared_edt
from .npz_file import CoveringFileError, read_verified, write_verified
from .voxels import VoxelSet

log = logging.getLogger(__name__)

VERDICTS = ("intersect", "possible", "safe")
CLUSTER_VOXELS = 10  # edge of the blocks of serial points the map's branch and bound skips
INTERSECT, POSSIBLE, SAFE = 0, 1, 2


@dataclass(frozen=True)
class AreaIndex:
    """A voxel set (frame 0) indexed for distance queries."""

    voxels: VoxelSet
    origin: np.ndarray  # (3,) int64 lattice index of edt[0, 0, 0]
    edt: np.ndarray  # (nx, ny, nz) float32 squared distance [voxels²] to the set
    surface: np.ndarray  # (m, 3) int64 lattice indices of the set's surface voxels
    margin: float  # [m]: points outside the indexed box are at least this far

    @property
    def delta(self) -> float:
        return self.voxels.delta


def surface_indices(vox: VoxelSet) -> np.ndarray:
    """(m, 3) lattice indices of voxels with at least one 6-neighbour outside the set."""
    ijk = vox.to_indices()
    if ijk.shape[0] == 0:
        return ijk
    keep = np.zeros(ijk.shape[0], dtype=bool)
    for axis in range(3):
        for s in (-1, 1):
            nb = ijk.copy()
            nb[:, axis] += s
            keep |= ~vox.contains_indices(nb)
    return np.ascontiguousarray(ijk[keep])


def index_area(vox: VoxelSet, margin: float = 0.3) -> AreaIndex:
    """Index ``vox`` (frame 0): exact distance transform over its box + ``margin`` [m]."""
    if vox.is_empty:
        raise ValueError("cannot index an empty technological area")
    t0 = time.perf_counter()
    lo, hi = vox.index_bounds()
    pad = int(math.ceil(margin / vox.delta)) + 1
    origin = np.asarray(lo, dtype=np.int64) - pad
    mask, morg = vox.to_dense()
    shape = tuple(int(v) for v in (np.asarray(hi) - np.asarray(lo) + 1 + 2 * pad))
    full = np.zeros(shape, dtype=bool)
    off = np.asarray(morg) - origin
    full[off[0] : off[0] + mask.shape[0], off[1] : off[1] + mask.shape[1],
         off[2] : off[2] + mask.shape[2]] = mask  # fmt: skip
    edt = squared_edt(full).astype(np.float32)
    idx = AreaIndex(vox, origin, edt, surface_indices(vox), margin)
    log.info(
        "indexed %d voxels (%d surface) on a %s grid in %.2f s",
        vox.count, idx.surface.shape[0], shape, time.perf_counter() - t0,
    )  # fmt: skip
    return idx


def subcell_points(vox: VoxelSet, subsample: int = 2) -> np.ndarray:
    """(n·s³, 3) sub-cell centres of every voxel [m] (the points that
    :meth:`VoxelSet.transformed` moves)."""
    c = vox.to_points()
    s = subsample
    off = (np.arange(s) + 0.5) / s - 0.5
    o = np.stack(np.meshgrid(off, off, off, indexing="ij"), -1).reshape(-1, 3) * vox.delta
    return np.ascontiguousarray((c[:, None, :] + o[None]).reshape(-1, 3))


@njit(cache=True)
def _min_lookup(pts, rot, trans, inv_d, edt, origin):
    """Move points by (rot, trans), voxelise, look up the squared EDT: (min d², argmin,
    lattice index of the argmin, number of points outside the indexed box)."""
    best = INF
    arg = -1
    outside = 0
    bi = np.zeros(3, dtype=np.int64)
    for n in range(pts.shape[0]):
        x = rot[0, 0] * pts[n, 0] + rot[0, 1] * pts[n, 1] + rot[0, 2] * pts[n, 2] + trans[0]
        y = rot[1, 0] * pts[n, 0] + rot[1, 1] * pts[n, 1] + rot[1, 2] * pts[n, 2] + trans[1]
        z = rot[2, 0] * pts[n, 0] + rot[2, 1] * pts[n, 1] + rot[2, 2] * pts[n, 2] + trans[2]
        i = np.int64(math.floor(x * inv_d + 0.5))
        j = np.int64(math.floor(y * inv_d + 0.5))
        k = np.int64(math.floor(z * inv_d + 0.5))
        a = i - origin[0]
        b = j - origin[1]
        c = k - origin[2]
        if 0 <= a < edt.shape[0] and 0 <= b < edt.shape[1] and 0 <= c < edt.shape[2]:
            v = edt[a, b, c]
            if v < best:
                best = v
                arg = n
                bi[0] = i
                bi[1] = j
                bi[2] = k
        else:
            outside += 1
    return best, arg, bi, outside


@njit(cache=True)
def _nearest(surface, p):
    """Index into ``surface`` (m, 3) of the lattice point nearest to lattice point p."""
    best = np.int64(1) << 62
    arg = -1
    for n in range(surface.shape[0]):
        d = ((surface[n, 0] - p[0]) ** 2 + (surface[n, 1] - p[1]) ** 2
             + (surface[n, 2] - p[2]) ** 2)  # fmt: skip
        if d < best:
            best = d
            arg = n
    return arg, best


@njit(cache=True, parallel=True)
def _brute_min(a, b):
    """min over a (n, 3), b (m, 3) int64 lattice points of the squared distance."""
    out = np.empty(a.shape[0], dtype=np.int64)
    for n in prange(a.shape[0]):
        out[n] = _nearest(b, a[n])[1]
    return out


@dataclass(frozen=True)
class PlacementResult:
    """Distance between the two technological areas for one placement."""

    distance: float  # Δ [m] between voxel centres
    verdict: str  # "intersect" | "possible" | "safe"
    threshold: float  # D_link + k·δ [m]
    closest: np.ndarray  # (2, 3) [m]: the tripod voxel centre and the serial voxel centre
    seconds: float
    stats: dict = field(default_factory=dict)


def threshold(scene: Scene, delta: float, diagonal: str = "paper") -> float:
    """D_link + k·δ of condition (56); k = √2 ("paper") or √3 ("cube")."""
    k = {"paper": math.sqrt(2.0), "cube": math.sqrt(3.0)}.get(diagonal)
    if k is None:
        raise ValueError(f"diagonal must be 'paper' or 'cube', got {diagonal!r}")
    d_link = 0.5 * (scene.tripod.link_diameter + scene.serial.link_diameter)
    return d_link + k * delta


def verdict_of(distance: float, thr: float) -> str:
    if distance == 0.0:
        return "intersect"
    return "possible" if distance <= thr else "safe"


def serial_pose(scene: Scene, x_s: float, y_s: float, lam: float):
    """(rot, trans) of the serial plane frame in frame 0 for a placement."""
    return serial_frame_pose(scene.serial, x_s, y_s, lam)


class PlacementChecker:
    """Distance between the tripod's and the serial arm's technological areas for many
    placements; the tripod area (frame 0) is indexed once."""

    def __init__(self, scene: Scene, tripod_area: VoxelSet, serial_area: VoxelSet, *,
                 margin: float = 0.3, diagonal: str = "paper", subsample: int = 2):  # fmt: skip
        if tripod_area.delta != serial_area.delta:
            raise ValueError(
                f"areas must share δ: {tripod_area.delta / MM:g} mm vs "
                f"{serial_area.delta / MM:g} mm"
            )
        self.scene = scene
        self.delta = tripod_area.delta
        self.index = index_area(tripod_area, margin)
        self.serial_area = serial_area
        self.points = subcell_points(serial_area, subsample)
        self.subsample = subsample
        self.threshold = threshold(scene, self.delta, diagonal)
        self._clusters: tuple[np.ndarray, ...] | None = None  # for map(), built on first use

    def serial_voxels(self, x_s: float, y_s: float, lam: float) -> VoxelSet:
        """The serial area in frame 0 for a placement (the set the distance is taken to)."""
        rot, t = serial_pose(self.scene, x_s, y_s, lam)
        return self.serial_area.transformed(rot, t, subsample=self.subsample, frame="frame0")

    def check(self, x_s: float, y_s: float, lam: float) -> PlacementResult:
        """Δ, verdict and the closest voxels for one placement (SI)."""
        t0 = time.perf_counter()
        d = self.delta
        rot, t = serial_pose(self.scene, x_s, y_s, lam)
        best, arg, bi, outside = _min_lookup(
            self.points, np.ascontiguousarray(rot), np.ascontiguousarray(t), 1.0 / d,
            self.index.edt, self.index.origin,
        )  # fmt: skip
        margin_vox2 = (self.index.margin / d) ** 2
        stats = {"serial_points": int(self.points.shape[0]), "outside_index": int(outside)}
        if arg >= 0 and (best <= margin_vox2 or outside == 0):
            s_idx = bi.copy()
            if best == 0.0:  # the serial voxel is a tripod voxel
                t_idx = s_idx
            else:  # nearest voxels of lattice sets lie on their surfaces
                k, d2 = _nearest(self.index.surface, s_idx)
                t_idx = self.index.surface[k]
                if d2 != best:
                    raise RuntimeError("distance transform and surface search disagree")
            dist = math.sqrt(best) * d
        else:  # everything beyond the indexed margin: exact brute force over surfaces
            sv = self.serial_voxels(x_s, y_s, lam)
            s_surf = surface_indices(sv)
            dd = _brute_min(s_surf, self.index.surface)
            j = int(np.argmin(dd))
            s_idx = s_surf[j]
            t_idx = self.index.surface[_nearest(self.index.surface, s_idx)[0]]
            dist = math.sqrt(float(dd[j])) * d
            stats["brute_force"] = True
        closest = np.array([t_idx, s_idx], dtype=np.float64) * d
        return PlacementResult(
            dist, verdict_of(dist, self.threshold), self.threshold, closest,
            time.perf_counter() - t0, stats,
        )  # fmt: skip

    # ------------------------------------------------------------------ placement map

    def clusters(self) -> tuple[np.ndarray, ...]:
        """The serial sub-cell points grouped in blocks of :data:`CLUSTER_VOXELS`³ voxels:
        (points sorted by block (n, 3) [m], block starts (k + 1,), block centres (k, 3)
        [m], block radii (k,) [m] — every point of a block is within its radius of its
        centre)."""
        if self._clusters is None:
            pts = self.points
            key = np.floor(pts / (CLUSTER_VOXELS * self.delta)).astype(np.int64)
            _, inv = np.unique(key, axis=0, return_inverse=True)
            inv = inv.ravel()
            order = np.argsort(inv, kind="stable")
            pts = np.ascontiguousarray(pts[order])
            counts = np.bincount(inv)
            starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
            lo = np.minimum.reduceat(pts, starts[:-1], axis=0)
            hi = np.maximum.reduceat(pts, starts[:-1], axis=0)
            centres = np.ascontiguousarray(0.5 * (lo + hi))
            cid = np.repeat(np.arange(len(counts)), counts)
            r = np.linalg.norm(pts - centres[cid], axis=1)
            radii = np.maximum.reduceat(r, starts[:-1]) * (1 + 1e-9) + 1e-12
            self._clusters = (pts, starts, centres, radii)
        return self._clusters

    def map(self, xs, ys, lams, *, progress: Callable[[float, str], None] | None = None,
            prune: bool = True):  # fmt: skip
        """Δ [m] for every placement of the grid xs × ys for each λ: (n_lam, n_x, n_y).

        Values beyond the indexed margin are reported as +inf (they are safe: Δ > margin ≥
        the threshold is checked at construction of the grid).

        ``prune`` (default): branch and bound over blocks of the serial points
        (:meth:`clusters`) — a block whose lower bound on the distance exceeds the best
        found so far (or the margin) is not scanned; the result is the same as the full
        scan (``prune=False``, every point of every placement), which the tests compare.
        """
        if self.index.margin < self.threshold:
            raise ValueError("index margin must exceed the safety threshold")
        xs = np.asarray(xs, dtype=np.float64)
        ys = np.asarray(ys, dtype=np.float64)
        lams = np.asarray(lams, dtype=np.float64)
        out = np.empty((len(lams), len(xs), len(ys)))
        margin2 = (self.index.margin / self.delta) ** 2
        for a, lam in enumerate(lams):
            rots = []
            trans = []
            for x in xs:
                for y in ys:
                    r, t = serial_pose(self.scene, float(x), float(y), float(lam))
                    rots.append(r)
                    trans.append(t)
            R, T = np.ascontiguousarray(rots), np.ascontiguousarray(trans)
            if prune:
                pts, starts, centres, radii = self.clusters()
                lo, hi = self.index.voxels.index_bounds()
                res = _map_kernel_pruned(
                    pts, starts, centres, radii, R, T, 1.0 / self.delta, self.index.edt,
                    self.index.origin, lo.astype(np.float64), hi.astype(np.float64), margin2,
                )  # fmt: skip
            else:
                res = _map_kernel(self.points, R, T, 1.0 / self.delta, self.index.edt,
                                  self.index.origin)  # fmt: skip
            out[a] = res.reshape(len(xs), len(ys))
            if progress is not None:
                progress((a + 1) / len(lams), f"λ = {math.degrees(lam):.0f}°")
        return np.where(out <= margin2, np.sqrt(out) * self.delta, np.inf)


@njit(cache=True, parallel=True)
def _map_kernel(pts, rots, trans, inv_d, edt, origin):
    out = np.empty(rots.shape[0])
    for p in prange(rots.shape[0]):
        best, _, _, _ = _min_lookup(pts, rots[p], trans[p], inv_d, edt, origin)
        out[p] = best
    return out


@njit(cache=True, parallel=True)
def _map_kernel_pruned(pts, starts, centres, radii, rots, trans, inv_d, edt, origin, lo, hi,
                       limit):  # fmt: skip
    """min d² [voxels²] per placement like :func:`_map_kernel`, exact for every value ≤
    ``limit`` (larger values only need to stay larger), scanning blocks of points in the
    order of a lower bound and stopping once the bound passes the best value found.

    Bound of a block (voxel units): L = the lattice point nearest its moved centre c,
    |c - L| ≤ √3/2; a point p of the block lands on lattice point q, |q - c| ≤ r + √3/2;
    so d(q, area) ≥ d(L, area) - √3 - r, with d(L, area) = √edt[L] inside the indexed box;
    outside it, d(q, area) ≥ d(c, [lo, hi]) - √3/2 - r ([lo, hi]: the area's lattice
    bounds; the bound keeps the full √3 of slack)."""
    n_blocks = centres.shape[0]
    out = np.empty(rots.shape[0])
    slack = math.sqrt(3.0) + 1e-6
    for p in prange(rots.shape[0]):
        rot = rots[p]
        t = trans[p]
        lb = np.empty(n_blocks)
        for c in range(n_blocks):
            x = (rot[0, 0] * centres[c, 0] + rot[0, 1] * centres[c, 1]
                 + rot[0, 2] * centres[c, 2] + t[0]) * inv_d  # fmt: skip
            y = (rot[1, 0] * centres[c, 0] + rot[1, 1] * centres[c, 1]
                 + rot[1, 2] * centres[c, 2] + t[1]) * inv_d  # fmt: skip
            z = (rot[2, 0] * centres[c, 0] + rot[2, 1] * centres[c, 1]
                 + rot[2, 2] * centres[c, 2] + t[2]) * inv_d  # fmt: skip
            a = np.int64(math.floor(x + 0.5)) - origin[0]
            b = np.int64(math.floor(y + 0.5)) - origin[1]
            k = np.int64(math.floor(z + 0.5)) - origin[2]
            if 0 <= a < edt.shape[0] and 0 <= b < edt.shape[1] and 0 <= k < edt.shape[2]:
                lb[c] = math.sqrt(edt[a, b, k]) - slack - radii[c] * inv_d
            else:  # outside the indexed box: distance of c to the area's bounding box
                gx = max(lo[0] - x, 0.0, x - hi[0])
                gy = max(lo[1] - y, 0.0, y - hi[1])
                gz = max(lo[2] - z, 0.0, z - hi[2])
                lb[c] = math.sqrt(gx * gx + gy * gy + gz * gz) - slack - radii[c] * inv_d
        best = INF
        for c in np.argsort(lb):
            bound = lb[c]
            if bound > 0.0 and (bound * bound >= best or bound * bound > limit):
                break
            v, _, _, _ = _min_lookup(pts[starts[c] : starts[c + 1]], rot, t, inv_d, edt, origin)
            if v < best:
                best = v
            if best == 0.0:
                break
        out[p] = best
    return out


def classify_map(distance: np.ndarray, thr: float) -> np.ndarray:
    """Verdict codes (INTERSECT / POSSIBLE / SAFE) of a distance map."""
    return np.where(distance == 0.0, INTERSECT, np.where(distance <= thr, POSSIBLE, SAFE))


# ------------------------------------------------------------------ obstacles


def obstacle_distances(area: VoxelSet, obstacles: tuple[Box, ...]) -> list[dict]:
    """Minimum distance [m] from the voxel centres of ``area`` (frame 0) to each obstacle box
    (frame 0), with the closest voxel centre; 0 when a voxel centre lies in the box."""
    pts = area.to_points()
    out = []
    for b in obstacles:
        lo = np.asarray(b.lo)
        hi = np.asarray(b.hi)
        gap = pts - np.clip(pts, lo, hi)
        d = np.sqrt((gap**2).sum(axis=1))
        j = int(np.argmin(d)) if len(d) else -1
        out.append({
            "obstacle": b.name,
            "distance": float(d[j]) if j >= 0 else math.inf,
            "closest_voxel": pts[j].tolist() if j >= 0 else None,
        })  # fmt: skip
    return out


# ------------------------------------------------------------------ the scene's areas


def placement_areas(scene: Scene, layers: dict, *, swept: bool = False, phi: float | None = None,
                    which: str = "possible") -> tuple[VoxelSet, VoxelSet]:  # fmt: skip
    """(tripod area in frame 0, serial area in its plane frame) from loaded layers.

    The tripod's area is taken at the tilt ``phi`` (default: the scene pose's φ — the paper's
    problem-2 cases reproduce with the problem-1 tilt φ = 78°, see README), or swept over
    every φ (``swept``). ``which`` = "possible" (inner ∪ boundary voxels, the safe choice
    for a collision verdict) or "certain" (inner only).
    """
    from kinematics.tripod import frame1_transform

    def pick(layer):
        return layer.possible if which == "possible" else layer.inner

    if which not in ("possible", "certain"):
        raise ValueError(f"which must be 'possible' or 'certain', got {which!r}")
    need = ["serial_area", "tripod_area_swept" if swept else "tripod_area"]
    missing = [n for n in need if n not in layers]
    if missing:
        raise ValueError(f"layers missing: {missing}; run `multirobot covering`")
    serial = pick(layers["serial_area"])
    if swept:
        tripod = pick(layers["tripod_area_swept"])
    else:
        tp = scene.tripod
        ang = scene.pose.phi if phi is None else phi
        rot, t = frame1_transform(ang, tp.base_offset_x, tp.base_offset_y)
        tripod = pick(layers["tripod_area"]).transformed(rot, t, frame="frame0")
    return tripod, serial


MAP_SCHEMA = "multirobot.placement_map"
#: Version of the placement-map file format. 2: with a content hash (version 1 had none).
MAP_SCHEMA_VERSION = 2
_MAP_ARRAYS = ("x", "y", "lam", "distance", "verdict")
_RECOMPUTE = "recompute it with `multirobot placement --map`"


def _map_params_hash(scene: Scene) -> str:
    return scene.geometry_hash("tripod", "serial", "covering")


def save_map(path, scene: Scene, xs, ys, lams, distance, thr: float, **meta) -> None:
    """Placement map -> npz (schema, units, δ, parameter hash, content hash; no pickle):
    x (nx,), y (ny,) [m], lam (nl,) [rad], distance (nl, nx, ny) [m] (-1 for +inf) and
    verdict (nl, nx, ny) int8 codes."""
    info = {
        **meta,
        "schema": MAP_SCHEMA,
        "schema_version": MAP_SCHEMA_VERSION,
        "units": "m, rad",
        "scene": scene.name,
        "params_hash": _map_params_hash(scene),
        "delta": scene.covering.delta,
        "threshold": thr,
        "verdict_codes": {"intersect": INTERSECT, "possible": POSSIBLE, "safe": SAFE},
    }
    d = np.asarray(distance, dtype=np.float64)
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in (("x", xs), ("y", ys), ("lam", lams))}
    arrays["distance"] = np.where(np.isfinite(d), d, -1.0)
    arrays["verdict"] = classify_map(d, thr).astype(np.int8)
    write_verified(path, info, arrays)


def load_map(path, scene: Scene | None = None) -> dict:
    """Read a placement map written by :func:`save_map` (distance +inf beyond the index);
    with ``scene``, also check it was computed from the scene's current parameters. Raises
    :class:`~coverings.npz_file.CoveringFileError` naming the file and saying it is
    missing, damaged, edited or damaged, or stale."""
    meta, data = read_verified(
        path, schema=MAP_SCHEMA, version=MAP_SCHEMA_VERSION, names=_MAP_ARRAYS,
        what="placement map file", remedy=_RECOMPUTE,
    )  # fmt: skip
    x, y, lam, d, ver = (data[k] for k in _MAP_ARRAYS)
    thr = meta.get("threshold")
    shape = (len(lam), len(x), len(y)) if x.ndim == y.ndim == lam.ndim == 1 else None
    why = None
    if any(a.dtype != np.float64 for a in (x, y, lam, d)) or ver.dtype != np.int8:
        why = "array dtypes"
    elif shape is None or d.shape != shape or ver.shape != shape:
        why = f"array shapes x {x.shape}, y {y.shape}, lam {lam.shape}, distance {d.shape}"
    elif not all(np.isfinite(a).all() for a in (x, y, lam)) or not ((d >= 0) | (d == -1)).all():
        why = "non-finite grid or negative distance"
    elif not isinstance(thr, (int, float)) or isinstance(thr, bool) or not math.isfinite(thr):
        why = f"threshold {thr!r}"
    else:
        d = np.where(d < 0, np.inf, d)
        if not np.array_equal(ver, classify_map(d, thr)):
            why = "verdicts disagree with the distances"
    if why is not None:
        raise CoveringFileError(f"{path}: damaged — {why}; {_RECOMPUTE}")
    if scene is not None and meta.get("params_hash") != _map_params_hash(scene):
        raise CoveringFileError(
            f"{path}: stale — computed from other tripod/serial/covering parameters (hash "
            f"{meta.get('params_hash')} != {_map_params_hash(scene)} of scene "
            f"{scene.name!r}); {_RECOMPUTE}"
        )
    return {"x": x, "y": y, "lam": lam, "distance": d, "verdict": ver, "meta": meta}


def render_map_png(path, data: dict, *, tripod_footprint=None) -> None:
    """A picture a designer can read: one panel per λ, safe / possible / intersect colours
    with a legend, axes in mm. Needs matplotlib (``pip install .[plots]``)."""
    meta = data["meta"]
    possible = f"collision possible (Δ ≤ {meta['threshold'] / MM:.1f} mm)"
    render_verdict_png(
        path, data, ("technological areas intersect", possible, "safe"),
        f"Serial-arm placements, scene {meta['scene']!r} (δ = {meta['delta'] / MM:g} mm)",
        tripod_footprint=tripod_footprint,
    )  # fmt: skip


def render_verdict_png(path, data: dict, labels: tuple[str, str, str], title: str, *,
                       tripod_footprint=None) -> None:  # fmt: skip
    """One panel per λ of the verdict codes 0 / 1 / 2 (red / amber / green, ``labels`` in
    that order) over x_s, y_s [mm], a legend and ``title``. Needs matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise RuntimeError("PNG maps need matplotlib: pip install -e '.[plots]'") from exc
    xs, ys, lams, ver = data["x"] / MM, data["y"] / MM, data["lam"], data["verdict"]
    n = len(lams)
    cols = min(n, 4)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.9 * rows + 0.6), squeeze=False)
    colours = ("#d62728", "#ffbf00", "#2ca02c")
    cmap = ListedColormap(list(colours))
    dx = (xs[1] - xs[0]) if len(xs) > 1 else 1.0
    dy = (ys[1] - ys[0]) if len(ys) > 1 else 1.0
    ext = (xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2)
    for a, ax in enumerate(axes.flat):
        if a >= n:
            ax.axis("off")
            continue
        ax.imshow(ver[a].T, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=2,
                  interpolation="nearest")  # fmt: skip
        if tripod_footprint is not None:
            fx, fy = tripod_footprint
            ax.plot(fx / MM, fy / MM, "k-", lw=0.8)
        ax.set_title(f"λ = {math.degrees(lams[a]):.0f}°", fontsize=9)
        ax.set_xlabel("x_s [mm]", fontsize=8)
        ax.set_ylabel("y_s [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.legend(
        handles=[Patch(color=c, label=lab) for c, lab in reversed(list(zip(colours, labels)))],
        loc="lower center", ncol=3, fontsize=8, frameon=False,
    )  # fmt: skip
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)
