"""Placement verdicts that are proofs (issue 16; the paper's condition 56 stays in
:mod:`coverings.placement` as the "paper" criterion).

For a placement (x_s, y_s, λ) of the serial arm, with the tripod's *possible* area T (voxels:
half-open cubes of side δ, in frame 1 at a fixed tilt φ, or in frame 0 for the φ-swept area)
and the serial arm's possible area S (pixels: squares of side δ in the arm's plane — every
point of the arm's link axes lies in that plane):

* **proven_safe**: a certified lower bound L of the distance between T and S (moved into one
  frame) exceeds the sum of the two link radii. The possible areas hold every point of every
  link axis of every feasible configuration (:func:`coverings.workspace.certified_area`, the
  serial arm's cell enclosures), so every tripod capsule is then apart from every serial
  capsule, for every pair of feasible configurations. L is the minimum over pairs (voxel,
  pixel) of the exact distance between a cube and a square — the minimum over the square's
  4 edges against the cube and the cube's 12 edges against the square, each the exact
  segment-box distance of :func:`kinematics.segments.segment_box` (in the cube's frame, and in
  the square's frame, where the square is a flat box) — less PROOF_SLACK for rounding. Only
  pairs whose centres are within (nearest centre distance + both circumradii) are evaluated:
  every other pair is farther than the nearest centre pair's box distance.
* **proven_intersect**: a witness — one feasible tripod configuration (constraints with
  margins, :func:`coverings.tripod_constraints.point_feasible`, and no tripod link
  intersection, :func:`kinematics.interference.check_batch`) and one serial configuration in
  its joint box, at the placement (and the tilt), whose capsules intersect: the exact
  segment distance of two link axes is at most the radii's sum less PROOF_SLACK.
* **undecided**: neither; ``gap`` = radii sum − L (how much closer the bound would have to
  come) and the smallest capsule clearance found by the witness search.

Assumptions: the covering's constraints define the tripod's feasible set (legs, joint angles,
det J sign, ranges, no internal link intersection), the serial arm's is its joint box; links
are capsules (axis, radius). The turntable and obstacles are not part of the areas.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from kinematics.interference import check_batch, link_segments
from kinematics.model import N_LINKS, TRIPOD_LINKS, CellModel
from kinematics.params import ConfigError, Scene
from kinematics.segments import segment_box_distances, segment_distances
from kinematics.serial import serial_frame_pose

from .placement import index_area, surface_indices
from .tripod_constraints import TripodConstraints, point_feasible
from .voxels import VoxelSet

PROVEN_SAFE, PROVEN_INTERSECT, UNDECIDED = "proven_safe", "proven_intersect", "undecided"
PROOF_VERDICTS = (PROVEN_SAFE, PROVEN_INTERSECT, UNDECIDED)
#: [m] taken off every certified distance and off a witness's radii sum: far above the
#: rounding of the transforms and of the segment-box distances (~1e-15 m at 1 m)
PROOF_SLACK = 1e-9
_N_T = len(TRIPOD_LINKS)

# the 12 edges of the unit cube [-1/2, 1/2]³ and the 4 of the unit square in x-z
_C = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_CUBE_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)
                        if np.abs(_C[a] - _C[b]).sum() == 1.0])  # fmt: skip
_S = np.array([[-0.5, 0.0, -0.5], [0.5, 0.0, -0.5], [0.5, 0.0, 0.5], [-0.5, 0.0, 0.5]])
_SQUARE_EDGES = np.array([(0, 1), (1, 2), (2, 3), (3, 0)])


def cube_square_distances(c_cube, c_square, rot, delta: float) -> np.ndarray:
    """(N,) exact distances [m] between axis-aligned cubes of side δ centred at c_cube (N, 3)
    and squares of side δ centred at c_square (N, 3), both in the cube's frame; the square's
    edges are δ·rot[:, 0] and δ·rot[:, 2] (it spans the x-z plane of the frame rot (3, 3))."""
    c_cube = np.asarray(c_cube, dtype=np.float64).reshape(-1, 3)
    c_square = np.asarray(c_square, dtype=np.float64).reshape(-1, 3)
    n = len(c_cube)
    rot = np.asarray(rot, dtype=np.float64)
    h = 0.5 * delta
    # the square's 4 edges against the cube, in the cube's frame
    sq = c_square[:, None, :] + (_S * delta) @ rot.T  # (N, 4, 3)
    p0 = sq[:, _SQUARE_EDGES[:, 0]].reshape(-1, 3)
    p1 = sq[:, _SQUARE_EDGES[:, 1]].reshape(-1, 3)
    lo = np.repeat(c_cube - h, 4, axis=0)
    d1 = segment_box_distances(p0, p1, lo, lo + delta)[0].reshape(n, 4).min(1)
    # the cube's 12 edges against the square, in the square's frame (a flat box)
    cu = ((c_cube - c_square)[:, None, :] + _C * delta) @ rot  # (N, 8, 3): rotᵀ (x - c_sq)
    q0 = cu[:, _CUBE_EDGES[:, 0]].reshape(-1, 3)
    q1 = cu[:, _CUBE_EDGES[:, 1]].reshape(-1, 3)
    flat_lo = np.tile([-h, 0.0, -h], (len(q0), 1))
    flat_hi = np.tile([h, 0.0, h], (len(q0), 1))
    d2 = segment_box_distances(q0, q1, flat_lo, flat_hi)[0].reshape(n, 12).min(1)
    return np.minimum(d1, d2)


@dataclass(frozen=True)
class PlacementProof:
    """The certified verdict of one placement and its evidence (SI)."""

    verdict: str  # proven_safe | proven_intersect | undecided
    lower_bound: float  # [m] certified lower bound of the distance between the possible areas
    radii: float  # [m] sum of the two link radii
    closest: np.ndarray  # (2, 3) [m] frame 0: centres of the voxel and pixel at the bound
    witness: dict | None  # configurations, link names, capsule axis distance [m]
    best_clearance: float  # [m] smallest capsule clearance the witness search found (or inf)
    seconds: float
    stats: dict = field(default_factory=dict)

    @property
    def gap(self) -> float:
        """[m] radii − lower bound (> 0: not proven safe by that much)."""
        return self.radii - self.lower_bound

    def as_dict(self) -> dict:
        out = {
            "verdict": self.verdict,
            "lower_bound_mm": self.lower_bound * 1e3,
            "radii_sum_mm": self.radii * 1e3,
            "gap_mm": self.gap * 1e3,
            "closest_mm": (self.closest * 1e3).tolist(),
            "best_clearance_mm": None
            if not math.isfinite(self.best_clearance)
            else self.best_clearance * 1e3,
            "witness": self.witness,
            "seconds": self.seconds,
        }
        if "refine" in self.stats:
            out["refinement"] = self.stats["refine"]
        if self.verdict == UNDECIDED:
            out["refine"] = (
                f"the bound is {self.gap * 1e3:.1f} mm short of the radii sum"
                + ("" if "refine" in self.stats else
                   "; `--refine` (bisection of the covering boxes near the closest pair, "
                   "and a longer witness search from them) may settle it")
                + ("; refinement stopped: " + self.stats["refine"]["stopped"]
                   if "refine" in self.stats else "")
            )  # fmt: skip
        return out


class PlacementProver:
    """Certified verdicts for many placements of the serial arm.

    ``tripod_area``: possible voxels in the frame given by ``tripod_pose`` = (R, t), p0 = R p
    + t (frame 1 at the tilt ``phi``; or frame 0 with ``phi=None`` for the swept area, any φ
    in range for the witnesses); ``serial_area``: possible pixels in the arm's plane frame.
    """

    def __init__(self, scene: Scene, tripod_area: VoxelSet, serial_area: VoxelSet, *,
                 phi: float | None, seed: int = 0, n_tripod: int = 20_000,
                 n_serial: int = 20_000, margin: float = 0.1, tripod_offset=None,
                 serial_offset=None):  # fmt: skip
        from kinematics.tripod import frame1_transform

        if tripod_area.delta != serial_area.delta:
            raise ValueError("areas must share δ")
        if tripod_area.is_empty or serial_area.is_empty:
            raise ConfigError("the tripod's or the serial arm's technological area is empty "
                              "(no feasible configuration at this tilt): nothing to prove; "
                              "check the scene's ranges and limits")  # fmt: skip
        self.scene = scene
        self.delta = tripod_area.delta
        self.phi = phi
        tp = scene.tripod
        if phi is None:
            self.rot_t, self.t_t = np.eye(3), np.zeros(3)
        else:
            self.rot_t, self.t_t = frame1_transform(phi, tp.base_offset_x, tp.base_offset_y)
        # only surface voxels can be nearest to a square outside the set (the set's boundary
        # is made of their faces); a square inside it has its centre in a voxel (EDT = 0)
        # (offsets: the areas' lattices, voxel centres at offset + index·δ)
        self.off_t = np.zeros(3) if tripod_offset is None else np.asarray(tripod_offset, float)
        off_s = (0.0, 0.0) if serial_offset is None else serial_offset
        self.index = index_area(tripod_area, margin)
        self.centres_t = surface_indices(tripod_area) * self.delta + self.off_t
        self.tree_t = cKDTree(self.centres_t)
        sp = serial_area.to_points()
        self.centres_s = np.c_[sp[:, 0] + off_s[0], np.zeros(len(sp)), sp[:, 2] + off_s[1]]
        self.radii = 0.5 * (tp.link_diameter + scene.serial.link_diameter)
        self._rho = math.sqrt(3.0) / 2 * self.delta + math.sqrt(2.0) / 2 * self.delta
        self._rng = np.random.default_rng(seed)
        self._tables(n_tripod, n_serial)

    # ------------------------------------------------------------------ the lower bound

    def _relative(self, x_s, y_s, lam):
        """(R, t): serial plane frame -> the tripod area's frame."""
        rot_s, t_s = serial_frame_pose(self.scene.serial, x_s, y_s, lam)
        return self.rot_t.T @ rot_s, self.rot_t.T @ (t_s - self.t_t)

    def lower_bound(self, x_s: float, y_s: float, lam: float) -> tuple[float, np.ndarray, int]:
        """(L [m], closest (2, 3) frame 0, pairs evaluated): certified lower bound of the
        distance between the two possible areas for the placement."""
        rot, t = self._relative(x_s, y_s, lam)
        cs = self.centres_s @ rot.T + t
        # centre distances to the set from the distance transform at each centre's voxel
        # (the centre is within √3δ/2 of it): bounds that pick the candidates
        idx = self.index
        ijk = np.floor((cs - self.off_t) / self.delta + 0.5).astype(np.int64) - idx.origin
        inside = ((ijk >= 0) & (ijk < np.array(idx.edt.shape))).all(1)
        e = np.full(len(cs), np.inf)
        e[inside] = np.sqrt(idx.edt[tuple(ijk[inside].T)].astype(np.float64)) * self.delta
        hit = np.flatnonzero(e == 0.0)
        if len(hit):  # a serial pixel's centre lies in a tripod voxel: the areas meet
            c = cs[hit[0]]
            v = np.floor((c - self.off_t) / self.delta + 0.5) * self.delta + self.off_t
            return 0.0, np.array([self.rot_t @ v + self.t_t, self.rot_t @ c + self.t_t]), 0
        half = math.sqrt(3.0) / 2 * self.delta * (1 + 1e-9)
        if inside.any():
            upper_c = float((e[inside] + half).min())  # ≥ the nearest centre distance
            lower_c = np.where(inside, e - half, idx.margin)
        else:  # every centre beyond the indexed margin: nearest centres by the tree
            upper_c = float(self.tree_t.query(cs, k=1)[0].min())
            lower_c = np.full(len(cs), -np.inf)
        reach = upper_c + self._rho + 1e-12
        near = np.flatnonzero(lower_c <= reach)
        lists = self.tree_t.query_ball_point(cs[near], reach)
        si = np.repeat(near, [len(v) for v in lists])
        ti = np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])
        d = cube_square_distances(self.centres_t[ti], cs[si], rot, self.delta)
        k = int(np.argmin(d))
        lb = max(0.0, float(d[k]) - PROOF_SLACK)
        closest = np.array([self.rot_t @ self.centres_t[ti[k]] + self.t_t,
                            self.rot_t @ cs[si[k]] + self.t_t])  # fmt: skip
        return lb, closest, len(d)

    # ------------------------------------------------------------------ witnesses

    def _tables(self, n_tripod: int, n_serial: int) -> None:
        """Feasible tripod configurations (z, ψ, θ, φ) and serial joint vectors, drawn once."""
        sc = self.scene
        tp, ss = sc.tripod, sc.serial
        cons = TripodConstraints(tp, det_sign=tp.det_sign)
        self._cons = cons
        self._model_t = CellModel.from_scene(sc, pairs="tripod")
        lo = np.array([tp.z_range[0], tp.psi_range[0], tp.theta_range[0]])
        hi = np.array([tp.z_range[1], tp.psi_range[1], tp.theta_range[1]])
        rows: list[np.ndarray] = []
        n = 0
        for _ in range(50):
            x = lo + (hi - lo) * self._rng.random((4 * n_tripod, 3))
            x = x[point_feasible(cons, x)]
            q = self._tripod_q(x)
            q = q[~check_batch(self._model_t, q).collide]
            rows.append(q[:, :4])
            n += len(q)
            if n >= n_tripod:
                break
        self.tripod_q = np.concatenate(rows)[:n_tripod]
        jl, jh = np.array(ss.joint_min), np.array(ss.joint_max)
        self.serial_q = jl + (jh - jl) * self._rng.random((n_serial, 3))
        self._jl, self._jh, self._lo, self._hi = jl, jh, lo, hi

    def _tripod_q(self, x: np.ndarray, phi=None) -> np.ndarray:
        """Full configurations (N, 10) with tripod part x (N, 3) [and φ]."""
        q = np.zeros((len(x), 10))
        q[:, :3] = x
        if phi is not None:
            q[:, 3] = phi
        elif self.phi is not None:
            q[:, 3] = self.phi
        else:
            a, b = self.scene.tripod.phi_range
            q[:, 3] = a + (b - a) * self._rng.random(len(x))
        return q

    def _clearance(self, qt, qs, x_s, y_s, lam):
        """(N,) min over tripod × serial link pairs of axis distance − radii, and (N, 2) the
        link indices: qt (N, 4) tripod (z, ψ, θ, φ), qs (N, 3) serial joints."""
        q = np.zeros((len(qt), 10))
        q[:, :4] = qt
        q[:, 4:7] = qs
        q[:, 7:] = np.column_stack(np.broadcast_arrays(x_s, y_s, lam))  # one or (N,) each
        seg = link_segments(self._model_t, q)  # (N, 13, 2, 3)
        a = np.repeat(np.arange(_N_T), N_LINKS - _N_T)
        b = np.tile(np.arange(_N_T, N_LINKS), _N_T)
        p0 = seg[:, a, 0].reshape(-1, 3)
        p1 = seg[:, a, 1].reshape(-1, 3)
        r0 = seg[:, b, 0].reshape(-1, 3)
        r1 = seg[:, b, 1].reshape(-1, 3)
        d = segment_distances(p0, p1, r0, r1)[0].reshape(len(qt), -1) - self.radii
        k = d.argmin(1)
        return d[np.arange(len(qt)), k], np.c_[a[k], b[k]]

    def _feasible_tripod(self, qt: np.ndarray) -> np.ndarray:
        tp = self.scene.tripod
        ok = point_feasible(self._cons, qt[:, :3])
        ok &= (qt[:, 3] >= tp.phi_range[0]) & (qt[:, 3] <= tp.phi_range[1])
        if ok.any():
            q = np.zeros((int(ok.sum()), 10))
            q[:, :4] = qt[ok]
            idx = np.flatnonzero(ok)
            ok[idx[check_batch(self._model_t, q).collide]] = False
        return ok

    def witness(self, x_s: float, y_s: float, lam: float, *, rounds: int = 40,
                pairs: int = 4000, seeds=None) -> tuple[dict | None, float]:  # fmt: skip
        """(witness or None, smallest clearance found [m]): random pairs of the tables, then
        a local search from the best pairs that only accepts feasible configurations.
        ``seeds`` (k, 3) (z, ψ, θ): more tripod starting points (the feasible ones are used,
        each with random serial configurations)."""
        rng = self._rng
        if not len(self.tripod_q) or not len(self.serial_q):
            return None, math.inf  # no feasible configuration sampled: no witness
        it = rng.integers(0, len(self.tripod_q), pairs)
        js = rng.integers(0, len(self.serial_q), pairs)
        qt, qs = self.tripod_q[it], self.serial_q[js]
        if seeds is not None and len(seeds):
            st = self._tripod_q(np.repeat(np.asarray(seeds, dtype=np.float64), 16, 0))[:, :4]
            st = st[self._feasible_tripod(st)]
            qt = np.concatenate([qt, st])
            qs = np.concatenate([qs, self.serial_q[rng.integers(0, len(self.serial_q), len(st))]])
        d, _ = self._clearance(qt, qs, x_s, y_s, lam)
        keep = np.argsort(d)[:32]
        qt, qs, d = qt[keep].copy(), qs[keep].copy(), d[keep]
        scale_t = np.tile([0.02, 0.1, 0.1, 0.05], (len(qt), 1))
        scale_s = np.full((len(qs), 3), 0.1)
        m = 16
        for _ in range(rounds):
            if (d <= -PROOF_SLACK).any():
                break
            tq = np.repeat(qt, m, 0) + rng.normal(size=(len(qt) * m, 4)) * np.repeat(scale_t, m, 0)
            if self.phi is not None:
                tq[:, 3] = self.phi
            sq = np.clip(np.repeat(qs, m, 0) + rng.normal(size=(len(qs) * m, 3))
                         * np.repeat(scale_s, m, 0), self._jl, self._jh)  # fmt: skip
            ok = self._feasible_tripod(tq)
            flat = np.full(len(tq), np.inf)
            if ok.any():
                flat[ok] = self._clearance(tq[ok], sq[ok], x_s, y_s, lam)[0]
            dd = flat.reshape(len(qt), m)
            best = dd.argmin(1)
            better = dd[np.arange(len(qt)), best] < d
            pick = np.arange(len(qt)) * m + best
            qt[better], qs[better] = tq[pick[better]], sq[pick[better]]
            d = np.where(better, dd[np.arange(len(qt)), best], d)
            scale_t[better] = np.minimum(scale_t[better] * 1.5, [0.05, 0.3, 0.3, 0.2])
            scale_s[better] = np.minimum(scale_s[better] * 1.5, 0.5)
            scale_t[~better] *= 0.7
            scale_s[~better] *= 0.7
        k = int(np.argmin(d))
        if d[k] > -PROOF_SLACK:
            return None, float(d[k])
        # re-check the witness from scratch
        dk, link = self._clearance(qt[k : k + 1], qs[k : k + 1], x_s, y_s, lam)
        if not (self._feasible_tripod(qt[k : k + 1])[0] and dk[0] <= -PROOF_SLACK):
            return None, float(d[k])
        from kinematics.model import LINK_NAMES

        w = {
            "tripod": {"z_mm": float(qt[k, 0]) * 1e3, "psi_deg": math.degrees(qt[k, 1]),
                       "theta_deg": math.degrees(qt[k, 2]), "phi_deg": math.degrees(qt[k, 3])},
            "serial": {f"theta{i + 1}_deg": math.degrees(qs[k, i]) for i in range(3)},
            "links": [LINK_NAMES[int(link[0, 0])], LINK_NAMES[int(link[0, 1])]],
            "axis_distance_mm": (float(dk[0]) + self.radii) * 1e3,
        }  # fmt: skip
        return w, float(dk[0])

    # ------------------------------------------------------------------ the verdict

    def prove(self, x_s: float, y_s: float, lam: float, *, search: bool = True,
              refine: bool = False, budget: dict | None = None) -> PlacementProof:  # fmt: skip
        """The certified verdict for one placement (SI). ``refine``: an undecided verdict
        gets :meth:`refine` (bisection; ``budget`` = max_boxes / max_seconds) and a longer
        witness search from the boxes nearest the serial area."""
        t0 = time.perf_counter()
        lb, closest, n_pairs = self.lower_bound(x_s, y_s, lam)
        stats: dict = {"pairs_evaluated": n_pairs}
        if lb > self.radii:
            return PlacementProof(PROVEN_SAFE, lb, self.radii, closest, None, math.inf,
                                  time.perf_counter() - t0, stats)  # fmt: skip
        w, best = self.witness(x_s, y_s, lam) if search else (None, math.inf)
        if w is None and refine:
            ref = self.refine(x_s, y_s, lam, **(budget or {}))
            stats["refine"] = ref.as_dict(self.radii)
            if ref.settled:
                return PlacementProof(PROVEN_SAFE, ref.lower_bound, self.radii, closest, None,
                                      best, time.perf_counter() - t0, stats)  # fmt: skip
            lb = max(lb, ref.lower_bound)  # both bound the same distance
            if search:
                w, b2 = self.witness(x_s, y_s, lam, rounds=120, pairs=8000, seeds=ref.seeds)
                best = min(best, b2)
        verdict = PROVEN_INTERSECT if w is not None else UNDECIDED
        return PlacementProof(verdict, lb, self.radii, closest, w, best,
                              time.perf_counter() - t0, stats)  # fmt: skip

    def refine(self, x_s: float, y_s: float, lam: float, **budget):
        """Bisection of the covering's boxes near the serial area for a placement
        (:meth:`coverings.placement_refine.BoxRefiner.refine_bound`; the covering is computed
        once, on first use). At one tilt only (not the swept area)."""
        if self.phi is None:
            raise ConfigError("--refine: the swept area (--swept) is not refined; refine at "
                              "one tilt")  # fmt: skip
        if getattr(self, "_refiner", None) is None:
            from .placement_refine import BoxRefiner, coarse_cover

            self._refiner = BoxRefiner(self.scene, coarse_cover(self.scene))
            self._all_t = self.index.voxels.to_points() + self.off_t
            self._all_tree = cKDTree(self._all_t)
        rot, t = self._relative(x_s, y_s, lam)
        cs = self.centres_s @ rot.T + t
        # the area's voxels within the radii sum of a pixel (exact cube-square distance)
        reach = self.radii + self._rho + 1e-9
        lists = self._all_tree.query_ball_point(cs, reach)
        si = np.repeat(np.arange(len(cs)), [len(v) for v in lists])
        close = np.empty((0, 3))
        if len(si):
            ti = np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])
            d = cube_square_distances(self._all_t[ti], cs[si], rot, self.delta)
            close = self._all_t[np.unique(ti[d - PROOF_SLACK <= self.radii])]
        ref = self._refiner.refine_bound(self.centres_s, rot, t, self.delta, self.radii, close,
                                         **budget)  # fmt: skip
        return ref


def prover_for(scene: Scene, layers: dict, *, swept: bool = False, phi: float | None = None,
               **kw) -> PlacementProver:  # fmt: skip
    """A :class:`PlacementProver` on the loaded layers' possible areas (the tripod's at the
    scene pose's tilt, or swept)."""
    need = ["serial_area", "tripod_area_swept" if swept else "tripod_area"]
    missing = [n for n in need if n not in layers]
    if missing:
        raise ValueError(f"layers missing: {missing}; run `multirobot covering`")
    serial = layers["serial_area"].possible
    if swept:
        return PlacementProver(scene, layers["tripod_area_swept"].possible, serial, phi=None,
                               **kw)  # fmt: skip
    ang = scene.pose.phi if phi is None else phi
    return PlacementProver(scene, layers["tripod_area"].possible, serial, phi=ang, **kw)


# ---------------------------------------------------------------------------------------
# The general form (any two areas in any two frames; used by :mod:`coverings.cell_placement`)


def box_box_distances(c_a, half_a, c_b, half_b, rot) -> np.ndarray:
    """(N,) exact distances [m] between axis-aligned boxes centred at c_a (N, 3) with half
    extents half_a (3,) and boxes centred at c_b (N, 3) with half extents half_b (3,) (a zero
    half extent makes a flat box), both centres in A's frame, B's axes the columns of rot
    (3, 3). As :func:`cube_square_distances`: the minimum of B's 12 edges against box A (in
    A's frame) and A's 12 edges against box B (in B's frame) — two disjoint convex polytopes
    have a nearest pair with a point on an edge of either; an edge inside the other gives 0."""
    c_a = np.asarray(c_a, dtype=np.float64).reshape(-1, 3)
    c_b = np.asarray(c_b, dtype=np.float64).reshape(-1, 3)
    ha = np.asarray(half_a, dtype=np.float64).reshape(3)
    hb = np.asarray(half_b, dtype=np.float64).reshape(3)
    rot = np.asarray(rot, dtype=np.float64)
    n = len(c_a)
    corners = 2.0 * _C  # (8, 3) in {-1, 1}³
    # B's edges in A's frame against box A
    vb = c_b[:, None, :] + (corners * hb) @ rot.T  # (N, 8, 3)
    p0 = vb[:, _CUBE_EDGES[:, 0]].reshape(-1, 3)
    p1 = vb[:, _CUBE_EDGES[:, 1]].reshape(-1, 3)
    lo = np.repeat(c_a - ha, 12, axis=0)
    d1 = segment_box_distances(p0, p1, lo, lo + 2.0 * ha)[0].reshape(n, 12).min(1)
    # A's edges in B's frame against box B (centred at the origin)
    va = ((c_a - c_b)[:, None, :] + corners * ha) @ rot  # (N, 8, 3): rotᵀ (x - c_b)
    q0 = va[:, _CUBE_EDGES[:, 0]].reshape(-1, 3)
    q1 = va[:, _CUBE_EDGES[:, 1]].reshape(-1, 3)
    blo = np.broadcast_to(-hb, q0.shape)
    bhi = np.broadcast_to(hb, q0.shape)
    d2 = segment_box_distances(q0, q1, blo, bhi)[0].reshape(n, 12).min(1)
    return np.minimum(d1, d2)
