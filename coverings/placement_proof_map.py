"""The placement map with proofs (issue 16): proven_safe / proven_intersect / undecided for
every placement of a grid, at one tilt (frame 1 area of :class:`PlacementProver`).

Fast pass, per placement (numba, :func:`_bound_kernel` and :func:`_witness_kernel`):

* **bound**: every serial pixel centre c is moved into frame 1 and looked up in the tripod
  area's exact distance transform (lattice voxel v of c: |c − v| ≤ √3δ/2); with e the
  smallest voxel-centre distance found, every cube of the area is at least
  e − √3δ − √2δ/2 from every pixel square (cube and square circumradii) — proven_safe when
  that exceeds the radii sum (less PROOF_SLACK). Centres beyond the indexed box count as
  ``margin`` away.
* **witness**: points along the link axes of the prover's feasible configuration tables
  (tripod: one point kept per cell of a grid of side :data:`WITNESS_CELL` in frame 1;
  serial: one per cell of the arm's plane) — a serial point that falls in a cell holding a
  tripod point within the radii sum (less PROOF_SLACK) is a witness pair; every witness of
  the map is re-checked by the exact capsule distance of the two configurations.

Cells left undecided then get the exact cube-square bound (:meth:`PlacementProver
.lower_bound`) and, with ``refine``, the full verdict with bisection
(:meth:`PlacementProver.prove` with ``refine=True``). The map equals single verdicts where
both are decided (they are proofs; a test compares them at sampled cells).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numba import njit, prange

from kinematics.interference import link_segments
from kinematics.model import N_LINKS
from kinematics.params import DEG, MM, Scene
from kinematics.serial import serial_frame_pose

from .npz_file import CoveringFileError, read_verified, write_verified
from .placement_proof import (
    PROOF_SLACK,
    PROOF_VERDICTS,
    PROVEN_INTERSECT,
    PROVEN_SAFE,
    UNDECIDED,
    PlacementProof,
    PlacementProver,
)

#: verdict codes of the map (colours red, amber, green as the paper criterion's map)
CODES = {PROVEN_INTERSECT: 0, UNDECIDED: 1, PROVEN_SAFE: 2}
#: [m] cell of the witness grids (a tripod and a serial point in one cell are ≤ √3·10 mm apart)
WITNESS_CELL = 0.01
_POINTS_PER_LINK = 9


@njit(cache=True, parallel=True)
def _bound_kernel(pts, rots, trans, off, inv_d, edt, origin, margin, out):
    """out[p] = smallest voxel-centre distance [voxels, squared] from the lattice voxels of
    pts moved by placement p (rots (P, 3, 3), trans (P, 3)) to the set; margin² if none in
    the index."""
    nx, ny, nz = edt.shape
    for p in prange(rots.shape[0]):
        best = margin
        r = rots[p]
        t = trans[p]
        for k in range(pts.shape[0]):
            x = r[0, 0] * pts[k, 0] + r[0, 1] * pts[k, 1] + r[0, 2] * pts[k, 2] + t[0]
            y = r[1, 0] * pts[k, 0] + r[1, 1] * pts[k, 1] + r[1, 2] * pts[k, 2] + t[1]
            z = r[2, 0] * pts[k, 0] + r[2, 1] * pts[k, 1] + r[2, 2] * pts[k, 2] + t[2]
            i = np.int64(math.floor((x - off[0]) * inv_d + 0.5)) - origin[0]
            j = np.int64(math.floor((y - off[1]) * inv_d + 0.5)) - origin[1]
            m = np.int64(math.floor((z - off[2]) * inv_d + 0.5)) - origin[2]
            if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
                v = edt[i, j, m]
                if v < best:
                    best = v
                    if best == 0.0:
                        break
        out[p] = best


@njit(cache=True, parallel=True)
def _witness_kernel(spts, rots, trans, grid, g_org, inv_c, tpts, lim2, reach, out):
    """out[p] = (serial point, tripod point) indices of a pair within √lim2 [m] for
    placement p, or (-1, -1): serial points spts (n, 3) in the arm's plane frame are moved
    into frame 1 and looked up in the tripod points' cell grid (the cell and the cells up
    to ``reach`` away on each axis)."""
    gx, gy, gz = grid.shape
    for p in prange(rots.shape[0]):
        out[p, 0] = -1
        out[p, 1] = -1
        r = rots[p]
        t = trans[p]
        for k in range(spts.shape[0]):
            x = r[0, 0] * spts[k, 0] + r[0, 1] * spts[k, 1] + r[0, 2] * spts[k, 2] + t[0]
            y = r[1, 0] * spts[k, 0] + r[1, 1] * spts[k, 1] + r[1, 2] * spts[k, 2] + t[1]
            z = r[2, 0] * spts[k, 0] + r[2, 1] * spts[k, 1] + r[2, 2] * spts[k, 2] + t[2]
            i0 = np.int64(math.floor(x * inv_c)) - g_org[0]
            j0 = np.int64(math.floor(y * inv_c)) - g_org[1]
            m0 = np.int64(math.floor(z * inv_c)) - g_org[2]
            for i in range(max(i0 - reach, 0), min(i0 + reach + 1, gx)):
                for j in range(max(j0 - reach, 0), min(j0 + reach + 1, gy)):
                    for m in range(max(m0 - reach, 0), min(m0 + reach + 1, gz)):
                        q = grid[i, j, m]
                        if q >= 0 and out[p, 0] < 0:
                            d2 = ((x - tpts[q, 0]) ** 2 + (y - tpts[q, 1]) ** 2
                                  + (z - tpts[q, 2]) ** 2)  # fmt: skip
                            if d2 <= lim2:
                                out[p, 0] = k
                                out[p, 1] = q
            if out[p, 0] >= 0:
                break


# one placement: the same kernels without threads (no thread-pool latency on a busy host)
_bound_one = njit(cache=True)(_bound_kernel.py_func)
_witness_one = njit(cache=True)(_witness_kernel.py_func)


def _first_per_cell(pts: np.ndarray, cell: float) -> np.ndarray:
    """Indices of the first point of each grid cell."""
    key = np.floor(pts / cell).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return np.sort(first)


class ProofMap:
    """Witness tables of a :class:`PlacementProver` for maps (built once)."""

    def __init__(self, prover: PlacementProver):
        if prover.phi is None:
            raise ValueError("the proven map is at one tilt (frame-1 area); not swept")
        self.prover = prover
        if not (len(prover.tripod_q) and len(prover.serial_q)):  # no witness can be found
            none = np.zeros(0, dtype=np.int64)
            self.tpts, self.spts = np.zeros((0, 3)), np.zeros((0, 3))
            self.t_cfg, self.t_link, self.s_cfg, self.s_link = none, none, none, none
            self.g_org = np.zeros(3, dtype=np.int64)
            self.grid = np.full((1, 1, 1), -1, dtype=np.int64)
            return
        sc = prover.scene
        t = np.linspace(0.0, 1.0, _POINTS_PER_LINK)
        # tripod link points in frame 1 (the tables are feasible configurations)
        q = prover._tripod_q(prover.tripod_q[:, :3])
        seg = link_segments(prover._model_t, q)[:, : N_LINKS - 3]  # (n, 10, 2, 3) frame 0
        pts = seg[:, :, None, 0] + t[None, None, :, None] * (
            seg[:, :, None, 1] - seg[:, :, None, 0]
        )
        pts = (pts - prover.t_t) @ prover.rot_t  # frame 0 -> frame 1: rotᵀ (p - t)
        cfg = np.repeat(np.arange(len(q)), (N_LINKS - 3) * len(t))
        lnk = np.tile(np.repeat(np.arange(N_LINKS - 3), len(t)), len(q))
        flat = pts.reshape(-1, 3)
        keep = _first_per_cell(flat, WITNESS_CELL)
        self.tpts = np.ascontiguousarray(flat[keep])
        self.t_cfg, self.t_link = cfg[keep], lnk[keep]
        key = np.floor(self.tpts / WITNESS_CELL).astype(np.int64)
        self.g_org = key.min(0)
        self.grid = np.full(tuple(key.max(0) - self.g_org + 1), -1, dtype=np.int64)
        self.grid[tuple((key - self.g_org).T)] = np.arange(len(key))
        # serial link points in the arm's plane frame (placement (0, 0, 0))
        qs = np.zeros((len(prover.serial_q), 10))
        qs[:, :4] = prover.tripod_q[0]
        qs[:, 4:7] = prover.serial_q
        segs = link_segments(prover._model_t, qs)[:, N_LINKS - 3 :]  # (n, 3, 2, 3) frame 0
        sp = segs[:, :, None, 0] + t[None, None, :, None] * (
            segs[:, :, None, 1] - segs[:, :, None, 0]
        )
        rot0, t0 = serial_frame_pose(sc.serial, 0.0, 0.0, 0.0)
        sp = ((sp - t0) @ rot0).reshape(-1, 3)
        s_cfg = np.repeat(np.arange(len(qs)), 3 * len(t))
        s_lnk = np.tile(np.repeat(np.arange(3), len(t)), len(qs))
        keep = _first_per_cell(sp, WITNESS_CELL / 2)
        self.spts = np.ascontiguousarray(sp[keep])
        self.s_cfg, self.s_link = s_cfg[keep], s_lnk[keep]

    def _poses(self, xs, ys, lam):
        pr = self.prover
        rots, trans = [], []
        for x in xs:
            for y in ys:
                r, t = pr._relative(float(x), float(y), float(lam))
                rots.append(r)
                trans.append(t)
        return np.ascontiguousarray(rots), np.ascontiguousarray(trans)

    def fast(self, xs, ys, lams, *, progress: Callable[[float, str], None] | None = None):
        """(verdict codes (nl, nx, ny) int8, lower bound [m] (nl, nx, ny), witness pairs
        (nl, nx, ny, 2) configuration indices (tripod, serial table), -1 for none)."""
        pr = self.prover
        d = pr.delta
        idx = pr.index
        shape = (len(lams), len(xs), len(ys))
        code = np.full(shape, CODES[UNDECIDED], dtype=np.int8)
        lb = np.empty(shape)
        wit = np.full((*shape, 2), -1, dtype=np.int64)
        loss = math.sqrt(3.0) * d + math.sqrt(2.0) / 2 * d
        margin2 = (idx.margin / d) ** 2
        lim2 = (pr.radii - PROOF_SLACK) ** 2
        for a, lam in enumerate(lams):
            rots, trans = self._poses(xs, ys, lam)
            e2 = np.empty(len(rots))
            _bound_kernel(pr.centres_s, rots, trans, pr.off_t, 1.0 / d, idx.edt, idx.origin,
                          margin2, e2)  # fmt: skip
            bound = np.maximum(np.sqrt(e2) * d - loss - PROOF_SLACK, 0.0)
            pairs = np.empty((len(rots), 2), dtype=np.int64)
            _witness_kernel(self.spts, rots, trans, self.grid, self.g_org,
                            1.0 / WITNESS_CELL, self.tpts, lim2, 0, pairs)  # fmt: skip
            c = np.full(len(rots), CODES[UNDECIDED], dtype=np.int8)
            c[bound > pr.radii] = CODES[PROVEN_SAFE]
            hit = np.flatnonzero(pairs[:, 0] >= 0)
            if len(hit):  # re-check each witness by the exact capsule distance
                qt = pr.tripod_q[self.t_cfg[pairs[hit, 1]]]
                qs = pr.serial_q[self.s_cfg[pairs[hit, 0]]]
                xy = np.array([(x, y) for x in xs for y in ys])[hit]
                ok = np.zeros(len(hit), dtype=bool)
                for k, (x, y) in enumerate(xy):
                    cl, _ = pr._clearance(qt[k : k + 1], qs[k : k + 1], x, y, float(lam))
                    ok[k] = cl[0] <= -PROOF_SLACK
                c[hit[ok]] = CODES[PROVEN_INTERSECT]
                w = wit[a].reshape(-1, 2)
                w[hit[ok], 0] = self.t_cfg[pairs[hit[ok], 1]]
                w[hit[ok], 1] = self.s_cfg[pairs[hit[ok], 0]]
            code[a] = c.reshape(len(xs), len(ys))
            lb[a] = bound.reshape(len(xs), len(ys))
            if progress is not None:
                progress((a + 1) / len(lams), f"λ = {math.degrees(lam):.0f}°")
        return code, lb, wit

    def prove(self, x_s: float, y_s: float, lam: float, *, refine: bool = False,
              budget: dict | None = None) -> PlacementProof:  # fmt: skip
        """One certified verdict, fast path first: the map's bound (proven_safe), then the
        witness grid (proven_intersect, re-checked exactly), else
        :meth:`PlacementProver.prove` (exact bound, witness search, ``refine``)."""

        t0 = time.perf_counter()
        pr = self.prover
        d = pr.delta
        rot, t = pr._relative(float(x_s), float(y_s), float(lam))
        rots, trans = np.ascontiguousarray(rot[None]), np.ascontiguousarray(t[None])
        e2 = np.empty(1)
        _bound_one(pr.centres_s, rots, trans, pr.off_t, 1.0 / d, pr.index.edt,
                   pr.index.origin, (pr.index.margin / d) ** 2, e2)  # fmt: skip
        loss = math.sqrt(3.0) * d + math.sqrt(2.0) / 2 * d
        bound = max(math.sqrt(e2[0]) * d - loss - PROOF_SLACK, 0.0)
        if bound > pr.radii:
            cs = pr.centres_s @ rot.T + t  # the pixel of the smallest distance, for the
            ijk = np.floor((cs - pr.off_t) / d + 0.5).astype(np.int64) - pr.index.origin
            inside = ((ijk >= 0) & (ijk < np.array(pr.index.edt.shape))).all(1)
            e = np.full(len(cs), np.inf)  # evidence's closest pair (centres)
            e[inside] = pr.index.edt[tuple(ijk[inside].T)]
            k = int(np.argmin(e))
            c = pr.centres_s[k] @ rot.T + t
            v = pr.centres_t[pr.tree_t.query(c)[1]]
            closest = np.array([pr.rot_t @ v + pr.t_t, pr.rot_t @ c + pr.t_t])
            return PlacementProof(PROVEN_SAFE, bound, pr.radii, closest, None, math.inf,
                                  time.perf_counter() - t0, {"fast_bound": True})  # fmt: skip
        found = self.grid_witness(x_s, y_s, lam)
        if found is not None:
            w, cl, closest = found
            return PlacementProof(PROVEN_INTERSECT, bound, pr.radii, closest, w, cl,
                                  time.perf_counter() - t0, {"fast_witness": True})  # fmt: skip
        return pr.prove(x_s, y_s, lam, refine=refine, budget=budget)

    def grid_witness(self, x_s: float, y_s: float, lam: float, reach: int = 2):
        """(witness dict, clearance [m], closest (2, 3) frame 0) from the witness grids
        (cells up to ``reach`` away), re-checked by the exact capsule distance; or None."""
        from kinematics.model import LINK_NAMES

        pr = self.prover
        rot, t = pr._relative(float(x_s), float(y_s), float(lam))
        rots, trans = np.ascontiguousarray(rot[None]), np.ascontiguousarray(t[None])
        pairs = np.empty((1, 2), dtype=np.int64)
        _witness_one(self.spts, rots, trans, self.grid, self.g_org, 1.0 / WITNESS_CELL,
                     self.tpts, (pr.radii - PROOF_SLACK) ** 2, reach, pairs)  # fmt: skip
        if pairs[0, 0] >= 0:
            qt = pr.tripod_q[self.t_cfg[pairs[0, 1]]][None]
            qs = pr.serial_q[self.s_cfg[pairs[0, 0]]][None]
            cl, link = pr._clearance(qt, qs, x_s, y_s, lam)
            if cl[0] <= -PROOF_SLACK:
                w = {
                    "tripod": {"z_mm": float(qt[0, 0]) * 1e3,
                               "psi_deg": math.degrees(qt[0, 1]),
                               "theta_deg": math.degrees(qt[0, 2]),
                               "phi_deg": math.degrees(qt[0, 3])},
                    "serial": {f"theta{i + 1}_deg": math.degrees(qs[0, i]) for i in range(3)},
                    "links": [LINK_NAMES[int(link[0, 0])], LINK_NAMES[int(link[0, 1])]],
                    "axis_distance_mm": (float(cl[0]) + pr.radii) * 1e3,
                }  # fmt: skip
                c = self.spts[pairs[0, 0]] @ rot.T + t
                closest = np.array([pr.rot_t @ self.tpts[pairs[0, 1]] + pr.t_t,
                                    pr.rot_t @ c + pr.t_t])  # fmt: skip
                return w, float(cl[0]), closest
        return None

    def map(self, xs, ys, lams, *, refine: bool = False,
            progress: Callable[[float, str], None] | None = None) -> dict:  # fmt: skip
        """The proven map: {"verdict" (nl, nx, ny) int8 codes (:data:`CODES`), "lower_bound"
        [m], "counts", "seconds", "refined" (cells that got the exact bound or bisection)}."""
        t0 = time.perf_counter()
        xs, ys, lams = (np.asarray(v, dtype=np.float64) for v in (xs, ys, lams))
        code, lb, _ = self.fast(xs, ys, lams, progress=progress)
        t_fast = time.perf_counter() - t0
        pr = self.prover
        und = np.argwhere(code == CODES[UNDECIDED])
        exact = 0
        refined = 0
        for a, i, j in und:
            pl = (float(xs[i]), float(ys[j]), float(lams[a]))
            if self.grid_witness(*pl) is not None:  # the neighbouring cells' points (cheap)
                code[a, i, j] = CODES[PROVEN_INTERSECT]
                continue
            b = pr.lower_bound(*pl)[0]  # the exact cube-square bound
            exact += 1
            lb[a, i, j] = max(lb[a, i, j], b)
            if b > pr.radii:
                code[a, i, j] = CODES[PROVEN_SAFE]
        if refine:
            und = np.argwhere(code == CODES[UNDECIDED])
            for n, (a, i, j) in enumerate(und):
                p = pr.prove(float(xs[i]), float(ys[j]), float(lams[a]), refine=True)
                refined += 1
                code[a, i, j] = CODES[p.verdict]
                lb[a, i, j] = max(lb[a, i, j], p.lower_bound)
                if progress is not None and n % 20 == 0:
                    progress(n / len(und), f"refining {n} of {len(und)}")
        counts = {v: int((code == CODES[v]).sum()) for v in PROOF_VERDICTS}
        return {"x": xs, "y": ys, "lam": lams, "verdict": code, "lower_bound": lb,
                "counts": counts, "seconds": time.perf_counter() - t0,
                "fast_seconds": t_fast, "exact_bounds": exact, "refined": refined}  # fmt: skip


PROOF_MAP_SCHEMA = "multirobot.placement_proof_map"
PROOF_MAP_SCHEMA_VERSION = 1
_ARRAYS = ("x", "y", "lam", "lower_bound", "verdict")
_RECOMPUTE = "recompute it with `multirobot placement --map --criterion certified`"


def _params_hash(scene: Scene) -> str:
    return scene.geometry_hash("tripod", "serial", "covering")


def save_proof_map(path, scene: Scene, m: dict, radii: float, **meta) -> None:
    """The proven map -> npz (schema, units, δ, parameter and content hashes, no pickle): x
    (nx,), y (ny,) [m], lam (nl,) [rad], lower_bound (nl, nx, ny) [m], verdict int8 codes."""
    info = {
        **meta,
        "schema": PROOF_MAP_SCHEMA,
        "schema_version": PROOF_MAP_SCHEMA_VERSION,
        "units": "m, rad",
        "scene": scene.name,
        "params_hash": _params_hash(scene),
        "delta": scene.covering.delta,
        "radii_sum": radii,
        "phi": scene.pose.phi,  # [rad]: the map holds at this tilt only
        "criterion": "certified",
        "verdict_codes": dict(CODES),
        "counts": m["counts"],
    }
    arrays = {k: np.asarray(m[k], dtype=np.float64) for k in ("x", "y", "lam", "lower_bound")}
    arrays["verdict"] = np.asarray(m["verdict"], dtype=np.int8)
    write_verified(path, info, arrays)


def load_proof_map(path, scene: Scene | None = None) -> dict:
    """Read a map of :func:`save_proof_map`; raises
    :class:`~coverings.npz_file.CoveringFileError` if missing, damaged, edited or stale."""
    meta, data = read_verified(
        path, schema=PROOF_MAP_SCHEMA, version=PROOF_MAP_SCHEMA_VERSION, names=_ARRAYS,
        what="proven placement map file", remedy=_RECOMPUTE,
    )  # fmt: skip
    x, y, lam, lb, ver = (data[k] for k in _ARRAYS)
    radii, phi = meta.get("radii_sum"), meta.get("phi")
    why = None
    if any(v.dtype != np.float64 for v in (x, y, lam, lb)) or ver.dtype != np.int8:
        why = "array dtypes"
    elif not (x.ndim == y.ndim == lam.ndim == 1) or lb.shape != (len(lam), len(x), len(y)) \
            or ver.shape != lb.shape:  # fmt: skip
        why = f"array shapes x {x.shape}, y {y.shape}, lam {lam.shape}, verdict {ver.shape}"
    elif not np.isin(ver, list(CODES.values())).all():
        why = "verdict codes"
    elif not isinstance(radii, (int, float)) or isinstance(radii, bool):
        why = f"radii_sum {radii!r}"
    elif not isinstance(phi, (int, float)) or isinstance(phi, bool) or not math.isfinite(phi):
        why = f"phi {phi!r}"
    elif not (lb[ver == CODES[PROVEN_SAFE]] > radii).all():
        why = "a proven_safe cell whose lower bound does not exceed the radii sum"
    if why is not None:
        raise CoveringFileError(f"{path}: damaged — {why}; {_RECOMPUTE}")
    if scene is not None and meta.get("params_hash") != _params_hash(scene):
        raise CoveringFileError(f"{path}: stale — computed from other tripod/serial/covering "
                                f"parameters than scene {scene.name!r}; {_RECOMPUTE}")  # fmt: skip
    assert isinstance(phi, (int, float))  # checked above
    if scene is not None and abs(phi - scene.pose.phi) > 1e-12:
        raise CoveringFileError(
            f"{path}: stale — proven at tilt φ = {phi / DEG:.6g} deg, scene {scene.name!r} has"
            f" φ = {scene.pose.phi / DEG:.6g} deg (a proven map holds at its tilt only);"
            f" {_RECOMPUTE}"
        )
    return {"x": x, "y": y, "lam": lam, "lower_bound": lb, "verdict": ver, "meta": meta}


def render_proof_map_png(path, data: dict) -> None:
    """One panel per λ: proven_safe green, undecided amber, proven_intersect red, legend
    with the counts; axes in mm. Needs matplotlib (``pip install .[plots]``)."""
    from .placement import render_verdict_png

    ver, meta = data["verdict"], data["meta"]
    cnt = {v: int((ver == c).sum()) for v, c in CODES.items()}
    order = (PROVEN_INTERSECT, UNDECIDED, PROVEN_SAFE)  # codes 0, 1, 2
    i, u, p = (f"{v.replace('_', ' ')} ({cnt[v]})" for v in order)
    render_verdict_png(
        path, data, (i, u, p),
        f"Certified placements, scene {meta['scene']!r} (δ = {meta['delta'] / MM:g} mm)",
    )  # fmt: skip
