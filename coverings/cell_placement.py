"""Placement (problem 2) between any two robots of any cell, at their scene mounts.

Each robot brings its *possible* technological area — a guaranteed outer set of every point of
every link capsule axis over its feasible configurations, voxels in its base frame — and a
sampler of feasible configurations. URDF arms: :mod:`coverings.urdf_layers` (cached);
tripods: the φ-swept certified area in frame 0 (``tripod_area_swept``: every φ of the
tripod's range, since φ is one of its joints), the shipped paper layer for the paper's
parameters, else computed for the robot's own parameters and ranges (:func:`tripod_area`);
planar arms: the certified plane area swept over the platform's x, y, λ ranges
(:func:`planar_area`). Computed areas are cached by the hash of their parameters. For
robots A and B at mounts (R_A, t_A), (R_B, t_B):

* **proven_safe**: a certified lower bound L of the distance between the two areas moved into
  the cell frame exceeds the largest radii sum r_a + r_b of a checked pair between them. L is
  the minimum over pairs (voxel of A, voxel of B) of the exact distance between two cubes of
  sides δ_A, δ_B (:func:`coverings.placement_proof.box_box_distances`) less
  :data:`~coverings.placement_proof.PROOF_SLACK`, over surface voxels only (the nearest points
  of two disjoint voxel unions lie on faces of surface voxels) after the containment tests (a
  surface voxel centre of one set inside a voxel of the other: L = 0); only pairs whose centres
  are within (nearest centre distance + both half diagonals) are evaluated, every other pair
  being farther than the nearest centre pair.
* **proven_intersect**: a witness — one feasible configuration of each robot (the feasible set
  the areas were built for) whose capsules of a checked pair intersect: exact segment distance
  of the two axes ≤ r_a + r_b − PROOF_SLACK, re-checked from scratch.
* **undecided**: neither; the gap (radii − L) and the smallest clearance the search found.

Beside it, the paper-style voxel criterion (condition 56): B's area re-voxelised on A's
lattice (:meth:`coverings.voxels.VoxelSet.transformed`), Δ = least voxel-centre distance,
``intersect`` (a shared voxel) / ``possible`` (Δ ≤ radii + √2·δ) / ``safe``.

Assumptions: links are capsules; URDF arms' feasible set is their joint box (self-collision
not excluded, so the areas stay outer); the tripod's is the covering's (constraints with
margins, no internal link intersection, φ anywhere in its range). Obstacles and the tripod's
turntable are not part of the areas.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from kinematics.cell import Cell
from kinematics.params import ConfigError
from kinematics.segments import segment_distances

from .placement import surface_indices
from .placement_proof import (
    PROOF_SLACK,
    PROVEN_INTERSECT,
    PROVEN_SAFE,
    UNDECIDED,
    PlacementProof,
    box_box_distances,
)
from .voxels import VoxelSet

log = logging.getLogger(__name__)

PAPER_SQRT2 = math.sqrt(2.0)  # k of condition (56) as printed


@dataclass(frozen=True, eq=False)
class RobotArea:
    """One robot's possible area (voxels in its base frame) and its feasible set.

    ``sample(rng, n)`` -> (n, dof) feasible joint vectors; ``feasible(q)`` -> (N,) bool;
    ``lo``, ``hi`` (dof,) the joint box the local witness search clips to [SI].
    """

    name: str
    index: int  # position of the robot in the cell
    area: VoxelSet
    sample: Callable[[np.random.Generator, int], np.ndarray]
    feasible: Callable[[np.ndarray], np.ndarray]
    lo: np.ndarray
    hi: np.ndarray
    source: str  # where the area came from (file, or "computed in N s")


def _surface_centres(vox: VoxelSet) -> np.ndarray:
    return surface_indices(vox).astype(np.float64) * vox.delta


def _in_set(vox: VoxelSet, pts: np.ndarray) -> np.ndarray:
    """(N,) bool: the point lies in a voxel of ``vox`` (index floor(x/δ + 0.5))."""
    ijk = np.floor(pts / vox.delta + 0.5).astype(np.int64)
    return vox.contains_indices(ijk)


def turntable_lower_bound(tripod, mount_t, area: VoxelSet, mount_o) -> float:
    """Certified lower bound [m] of the distance between the tripod's turntable at every
    tilt φ (any angle) and the voxels of ``area`` (another robot's, at ``mount_o``).

    The tilt turns frame 1 about the line x = −x0, z = 0 (along y), which stays put, so
    the plate at every φ lies in the solid cylinder about that line whose radius is the
    plate's farthest corner and whose length is its y extent; a voxel cube is then at least
    the distance of its centre to the cylinder less its half diagonal away."""
    from kinematics.robots.tripod import frame1_poses

    p = tripod.params
    lo, hi = (np.array(v) for v in tripod.turntable.box_frame1())
    x0 = p.base_offset_x
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    rho = float(np.hypot(corners[:, 0] + x0, corners[:, 2]).max())
    pose = frame1_poses(np.zeros(1), x0, p.base_offset_y)[0]  # any φ: the axis is fixed
    a0 = pose[:, :3] @ np.array([-x0, 0.0, 0.0]) + pose[:, 3]  # tripod base frame
    u = pose[:, :3] @ np.array([0.0, 1.0, 0.0])
    mt, mo = np.asarray(mount_t, float), np.asarray(mount_o, float)
    c = area.to_indices().astype(np.float64) * area.delta  # voxel centres, other's frame
    c = ((c @ mo[:, :3].T + mo[:, 3]) - mt[:, 3]) @ mt[:, :3]  # -> tripod base frame
    s = (c - a0) @ u
    r = np.linalg.norm(c - a0 - s[:, None] * u, axis=1)
    d = np.hypot(np.maximum(r - rho, 0.0), np.maximum(np.maximum(s - hi[1], lo[1] - s), 0.0))
    half = math.sqrt(3.0) / 2 * area.delta * (1 + 1e-9)
    return float(d.min()) - half - PROOF_SLACK if len(d) else math.inf


def area_lower_bound(a: VoxelSet, mount_a, b: VoxelSet, mount_b, *,
                     enough: float | None = None) -> tuple[float, np.ndarray, int]:  # fmt: skip
    """(L [m], closest (2, 3) cell frame, pairs evaluated): certified lower bound of the
    distance between voxel set ``a`` at ``mount_a`` (3, 4) and ``b`` at ``mount_b``; the
    least cube distance when L ≤ ``enough`` [m] (or ``enough`` is None), else possibly only
    the nearest centre distance − both half diagonals (still > ``enough``)."""
    ma, mb = np.asarray(mount_a, float), np.asarray(mount_b, float)
    ra, ta, rb, tb = ma[:, :3], ma[:, 3], mb[:, :3], mb[:, 3]
    sa, sb = _surface_centres(a), _surface_centres(b)
    # B's surface centres in A's frame, A's in B's frame: containment (distance 0)
    rel = ra.T @ rb  # B's axes in A's frame
    b_in_a = sb @ rel.T + ra.T @ (tb - ta)
    a_in_b = sa @ rel + rb.T @ (ta - tb)
    for pts, vox, own, other in ((b_in_a, a, sb, "b"), (a_in_b, b, sa, "a")):
        hit = np.flatnonzero(_in_set(vox, pts))
        if len(hit):
            k = hit[0]
            if other == "b":
                pb = rb @ own[k] + tb
                return 0.0, np.array([pb, pb]), 0
            pa = ra @ own[k] + ta
            return 0.0, np.array([pa, pa]), 0
    tree = cKDTree(sa)
    dnn, nn = tree.query(b_in_a, k=1)
    rho = math.sqrt(3.0) / 2 * (a.delta + b.delta) * (1 + 1e-9) + 1e-12
    half_a, half_b = np.full(3, a.delta / 2), np.full(3, b.delta / 2)
    k0 = int(np.argmin(dnn))
    if enough is not None and dnn[k0] - rho > enough:  # every pair is at least this far
        closest = np.array([ra @ sa[nn[k0]] + ta, rb @ sb[k0] + tb])
        return max(0.0, float(dnn[k0]) - rho - PROOF_SLACK), closest, 0
    # exact pair distances, B centres by increasing nearest-centre distance, in chunks; a
    # pair closer than the best so far has its centres within best + ρ (ball query)
    order = np.argsort(dnn)
    best = float(box_box_distances(sa[nn[k0]][None], half_a, b_in_a[k0][None], half_b, rel)[0])
    best_pair = (int(nn[k0]), k0)
    n_pairs = 1
    for c in range(0, len(order), 256):
        chunk = order[c : c + 256]
        chunk = chunk[dnn[chunk] <= best + rho]
        if not len(chunk):
            break
        lists = tree.query_ball_point(b_in_a[chunk], best + rho)
        bi = np.repeat(chunk, [len(v) for v in lists])
        ai = np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])
        if not len(ai):
            continue
        d = box_box_distances(sa[ai], half_a, b_in_a[bi], half_b, rel)
        n_pairs += len(d)
        k = int(np.argmin(d))
        if d[k] < best:
            best, best_pair = float(d[k]), (int(ai[k]), int(bi[k]))
    closest = np.array([ra @ sa[best_pair[0]] + ta, rb @ sb[best_pair[1]] + tb])
    return max(0.0, best - PROOF_SLACK), closest, n_pairs


def paper_criterion(a: VoxelSet, mount_a, b: VoxelSet, mount_b, radii: float) -> dict:
    """Condition (56) on the voxel sets, in A's frame on the coarser of the two lattices
    (δ = max(δ_A, δ_B)): both re-voxelised from sub-cell points (spacing ≤ δ/2, as
    :meth:`coverings.voxels.VoxelSet.transformed`), Δ = least voxel-centre distance."""
    from .placement import subcell_points

    ma, mb = np.asarray(mount_a, float), np.asarray(mount_b, float)
    rel = ma[:, :3].T @ mb[:, :3]
    off = ma[:, :3].T @ (mb[:, 3] - ma[:, 3])
    delta = max(a.delta, b.delta)

    def sub(v: VoxelSet) -> int:
        return max(2, math.ceil(2 * v.delta / delta))

    aa = a if a.delta == delta else VoxelSet.from_points(subcell_points(a, sub(a)), delta)
    bb = VoxelSet.from_points(subcell_points(b, sub(b)) @ rel.T + off, delta)
    aa = VoxelSet.from_indices(aa.to_indices(), delta)  # one frame label for the set ops
    thr = radii + PAPER_SQRT2 * delta
    if not aa.intersection(bb).is_empty:
        dist = 0.0
    else:
        dist = float(cKDTree(_surface_centres(aa)).query(_surface_centres(bb), k=1)[0].min())
    verdict = "intersect" if dist == 0.0 else ("possible" if dist <= thr else "safe")
    return {"verdict": verdict, "distance_mm": dist * 1e3, "threshold_mm": thr * 1e3,
            "delta_mm": delta * 1e3}  # fmt: skip


@dataclass
class CellPlacement:
    """Certified verdicts between two robots A, B of ``cell`` (their areas :class:`RobotArea`)."""

    cell: Cell
    a: RobotArea
    b: RobotArea
    seed: int = 0
    n_table: int = 20_000
    pairs: np.ndarray = field(init=False)  # (P, 2) link indices within A, within B
    pair_radii: np.ndarray = field(init=False)  # (P,) r_a + r_b [m]

    def __post_init__(self) -> None:
        if self.a.area.is_empty or self.b.area.is_empty:
            raise ConfigError(f"robots {self.a.name}, {self.b.name}: a technological area is "
                              "empty (no feasible configuration): nothing to prove")  # fmt: skip
        robots = self.cell.robots
        offs = np.cumsum([0] + [len(r.link_names) for r in robots])
        ia, ib = self.a.index, self.b.index
        rows = []
        for p in self.cell.pairs.checked:
            if p.kind != "capsule-capsule":
                continue
            for x, y in ((p.a, p.b), (p.b, p.a)):
                if offs[ia] <= x < offs[ia + 1] and offs[ib] <= y < offs[ib + 1]:
                    rows.append((x - offs[ia], y - offs[ib]))
        self.pairs = np.array(rows, dtype=np.int64).reshape(-1, 2)
        # checked link–box pairs between the two robots: (box owner, other robot, the
        # link's radius [m], "link/box" name) — a robot's moving box (the tripod's
        # turntable) is not part of its area, so it gets its own bound in prove()
        bodies = self.cell.pairs.bodies
        self.box_pairs: list[tuple[RobotArea, RobotArea, float, str]] = []
        for p in self.cell.pairs.checked:
            if p.kind != "capsule-box":
                continue
            cap, box = bodies[p.a], bodies[p.b]
            for own, oth in ((self.a, self.b), (self.b, self.a)):
                if box.robot == robots[own.index].name and cap.robot == robots[oth.index].name:
                    r = float(robots[oth.index].radii[p.a - offs[oth.index]])
                    self.box_pairs.append((own, oth, r, f"{cap.name}/{box.name}"))
        ra, rb = np.asarray(robots[ia].radii, float), np.asarray(robots[ib].radii, float)
        self.pair_radii = ra[self.pairs[:, 0]] + rb[self.pairs[:, 1]]
        self._rng = np.random.default_rng(self.seed)
        self.table_a = self.a.sample(self._rng, self.n_table)
        self.table_b = self.b.sample(self._rng, self.n_table)

    @property
    def radii(self) -> float:
        """[m] the largest radii sum of a checked pair between A and B (0 if none)."""
        return float(self.pair_radii.max()) if len(self.pair_radii) else 0.0

    def _segments(self, area: RobotArea, q: np.ndarray) -> np.ndarray:
        r, m = self.cell.robots[area.index], self.cell.mounts[area.index]
        return r.link_segments(q) @ m[:, :3].T + m[:, 3]

    def clearance(self, qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) least clearance [m] over the checked pairs between A and B, and (N,) the pair."""
        sa, sb = self._segments(self.a, qa), self._segments(self.b, qb)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        n, p = len(qa), len(self.pairs)
        a0, a1 = sa[:, i, 0].reshape(-1, 3), sa[:, i, 1].reshape(-1, 3)
        b0, b1 = sb[:, j, 0].reshape(-1, 3), sb[:, j, 1].reshape(-1, 3)
        d = segment_distances(a0, a1, b0, b1)[0]
        d = d.reshape(n, p) - self.pair_radii
        k = d.argmin(1)
        return d[np.arange(n), k], k

    def witness(self, *, pairs: int = 4000, rounds: int = 40) -> tuple[dict | None, float]:
        """(witness or None, least clearance found [m]): random pairs of the tables, then a
        local search from the best ones accepting only feasible configurations."""
        if not len(self.pairs) or not len(self.table_a) or not len(self.table_b):
            return None, math.inf
        rng = self._rng
        qa = self.table_a[rng.integers(0, len(self.table_a), pairs)]
        qb = self.table_b[rng.integers(0, len(self.table_b), pairs)]
        d, _ = self.clearance(qa, qb)
        keep = np.argsort(d)[:32]
        qa, qb, d = qa[keep].copy(), qb[keep].copy(), d[keep]
        wa, wb = self.a.hi - self.a.lo, self.b.hi - self.b.lo
        sa, sb = np.full(len(qa), 0.05), np.full(len(qb), 0.05)
        m = 16
        for _ in range(rounds):
            if (d <= -PROOF_SLACK).any():
                break
            ta = np.clip(np.repeat(qa, m, 0) + rng.normal(size=(len(qa) * m, qa.shape[1]))
                         * np.repeat(sa, m)[:, None] * wa, self.a.lo, self.a.hi)  # fmt: skip
            tb = np.clip(np.repeat(qb, m, 0) + rng.normal(size=(len(qb) * m, qb.shape[1]))
                         * np.repeat(sb, m)[:, None] * wb, self.b.lo, self.b.hi)  # fmt: skip
            ok = self.a.feasible(ta) & self.b.feasible(tb)
            flat = np.full(len(ta), np.inf)
            if ok.any():
                flat[ok] = self.clearance(ta[ok], tb[ok])[0]
            dd = flat.reshape(len(qa), m)
            best = dd.argmin(1)
            val = dd[np.arange(len(qa)), best]
            better = val < d
            pick = np.arange(len(qa)) * m + best
            qa[better], qb[better] = ta[pick[better]], tb[pick[better]]
            d = np.where(better, val, d)
            sa = np.where(better, np.minimum(sa * 1.5, 0.3), sa * 0.7)
            sb = np.where(better, np.minimum(sb * 1.5, 0.3), sb * 0.7)
        k = int(np.argmin(d))
        if d[k] > -PROOF_SLACK:
            return None, float(d[k])
        return self._check_witness(qa[k], qb[k]), float(d[k])

    def _check_witness(self, qa: np.ndarray, qb: np.ndarray) -> dict | None:
        """The witness as a dict, re-checked from scratch (feasibility, exact distance)."""
        qa, qb = qa[None], qb[None]
        if not (self.a.feasible(qa)[0] and self.b.feasible(qb)[0]):
            return None
        dk, pk = self.clearance(qa, qb)
        if dk[0] > -PROOF_SLACK:
            return None
        ra, rb = self.cell.robots[self.a.index], self.cell.robots[self.b.index]
        i, j = self.pairs[int(pk[0])]

        def edge(robot, q):
            return {f"{jt.name}_{'deg' if jt.unit == 'rad' else 'mm'}":
                    float(math.degrees(v) if jt.unit == "rad" else v * 1e3)
                    for jt, v in zip(robot.joints, q[0])}  # fmt: skip

        return {
            self.a.name: edge(ra, qa),
            self.b.name: edge(rb, qb),
            "q": {self.a.name: qa[0].tolist(), self.b.name: qb[0].tolist()},
            "links": [f"{ra.name}/{ra.link_names[i]}", f"{rb.name}/{rb.link_names[j]}"],
            "axis_distance_mm": (float(dk[0]) + float(self.pair_radii[pk[0]])) * 1e3,
            "radii_sum_mm": float(self.pair_radii[pk[0]]) * 1e3,
        }

    def prove(self, *, search: bool = True) -> PlacementProof:
        """The certified verdict at the scene mounts."""
        t0 = time.perf_counter()
        ma, mb = self.cell.mounts[self.a.index], self.cell.mounts[self.b.index]
        lb, closest, n = area_lower_bound(self.a.area, ma, self.b.area, mb, enough=self.radii)
        stats: dict = {"pairs_evaluated": n, "checked_pairs": len(self.pairs)}
        boxes_ok = True
        if lb > self.radii and self.box_pairs:
            stats["box_pairs"] = self._box_evidence()
            boxes_ok = all(e["lower_bound_mm"] > e["radius_mm"] for e in stats["box_pairs"])
        if lb > self.radii and boxes_ok:
            return PlacementProof(PROVEN_SAFE, lb, self.radii, closest, None, math.inf,
                                  time.perf_counter() - t0, stats)  # fmt: skip
        w, best = self.witness() if search else (None, math.inf)
        verdict = PROVEN_INTERSECT if w is not None else UNDECIDED
        return PlacementProof(verdict, lb, self.radii, closest, w, best,
                              time.perf_counter() - t0, stats)  # fmt: skip

    def _box_evidence(self) -> list[dict]:
        """Per box owner: a certified lower bound [mm] of the distance from its moving box
        at every joint value to the other robot's area, beside the largest link radius [mm]
        of a checked pair between them (the bound must exceed it)."""
        from kinematics.robots.tripod import TripodRobot

        out = []
        for own, oth in ((self.a, self.b), (self.b, self.a)):
            rows = [bp for bp in self.box_pairs if bp[0] is own]
            if not rows:
                continue
            robot = self.cell.robots[own.index]
            mo, mb = self.cell.mounts[own.index], self.cell.mounts[oth.index]
            if isinstance(robot, TripodRobot):
                lb = turntable_lower_bound(robot, mo, oth.area, mb)
            else:  # no bound for this kind's boxes: never proven safe
                lb = -math.inf
            out.append({"pairs": [bp[3] for bp in rows],
                        "lower_bound_mm": lb * 1e3,
                        "radius_mm": max(bp[2] for bp in rows) * 1e3})  # fmt: skip
        return out

    def paper(self) -> dict:
        """Condition (56) beside the proof (:func:`paper_criterion`)."""
        ma, mb = self.cell.mounts[self.a.index], self.cell.mounts[self.b.index]
        return paper_criterion(self.a.area, ma, self.b.area, mb, self.radii)


# ---------------------------------------------------------------------------------- areas


_MEMO: dict[str, VoxelSet] = {}  # URDF areas computed in this process, by options hash


def urdf_area(cell: Cell, index: int, *, delta: float, budget: int, cache: Path | None,
              write: bool = True) -> RobotArea:  # fmt: skip
    """A URDF robot's possible area: from the ``urdf-covering`` layer
    ``<robot>_area_possible.npz`` in ``cache`` when it was built for this chain at these
    options (δ, budget) or finer ones (δ and target no larger, budget no smaller: a finer
    possible set is still an outer set), else from the placement's own file
    ``<robot>_area_possible-<hash>.npz`` keyed by these options, else computed
    (:func:`coverings.urdf_layers.urdf_layers`, once per process for equal chains). A computed
    area is written as the ``urdf-covering`` layers only when none of those files exists,
    else to its own keyed file: a placement never replaces a layer it did not compute."""
    from kinematics.robots.urdf_chain import UrdfChain

    from .urdf_layers import KINDS, options_hash, save_urdf_layers, urdf_layers

    chain = cell.robots[index]
    if not isinstance(chain, UrdfChain):
        raise ConfigError(f"robots[{chain.name}]: not a URDF robot")
    key = options_hash(chain, delta, budget=budget)
    area, source = _MEMO.get(key), "computed earlier in this run"
    own = None if cache is None else Path(cache) / f"{chain.name}_area_possible-{key[:16]}.npz"
    if area is None and cache is not None:
        area, source = _stored_urdf_area(chain, Path(cache), own, key, delta, budget)
    if area is None:
        t0 = time.perf_counter()
        lay = urdf_layers(chain, delta, budget=budget)
        area = lay.area_possible
        source = f"computed in {time.perf_counter() - t0:.1f} s (δ = {delta * 1e3:g} mm)"
        if cache is not None and own is not None and write:
            names = [Path(cache) / f"{chain.name}_{kind}.npz" for kind in KINDS]
            try:
                if not any(n.exists() for n in names):
                    save_urdf_layers(chain, lay, cache)
                    source += f", written to {cache}"
                else:  # another layer is there (other options or chain, or damaged): kept
                    own.parent.mkdir(parents=True, exist_ok=True)
                    area.save(own, robot=lay.robot, kind="area_possible", hash=key,
                              tool=lay.tool, target=lay.target, stats=lay.stats)  # fmt: skip
                    source += f", written to {own} (beside {names[2].name}, left as it was)"
            except OSError as exc:  # a read-only cache: the result stands, only not kept
                log.warning("URDF layers not written to %s: %s", cache, exc)
                source += f", not written ({exc.strerror or exc})"
    _MEMO[key] = area
    return urdf_area_from(cell, index, area, source)


def _stored_urdf_area(chain, cache: Path, own: Path | None, key: str, delta: float,
                      budget: int) -> tuple[VoxelSet | None, str]:  # fmt: skip
    """(area, source) of :func:`urdf_area` from the files in ``cache``, or (None, "")."""
    from .npz_file import CoveringFileError
    from .urdf_layers import saved_options

    layer = cache / f"{chain.name}_area_possible.npz"
    for p in (layer, own):
        if p is None or not p.exists():
            continue
        try:
            vox, meta = VoxelSet.load(p, return_metadata=True)  # type: ignore[misc]
        except CoveringFileError as exc:
            log.info("%s", exc)
            continue
        if meta.get("hash") == key and meta.get("kind", "area_possible") == "area_possible":
            return vox, str(p)
        opts = saved_options(chain, vox.delta, meta) if p == layer else None
        if (opts is not None and meta.get("kind") == "area_possible" and opts["area"]
                and opts["delta"] <= delta and opts["target"] <= 2.0 * delta
                and opts["budget"] >= budget):  # fmt: skip
            return vox, (
                f"{p} (finer layer reused: δ = {opts['delta'] * 1e3:g} mm, budget "
                f"{opts['budget']}, for δ = {delta * 1e3:g} mm, budget {budget})"
            )
        log.info("%s: other options or chain (hash differs); not used", p)
    return None, ""


def urdf_area_from(cell: Cell, index: int, area: VoxelSet, source: str) -> RobotArea:
    """The :class:`RobotArea` of URDF robot ``index`` with the possible area ``area`` (its base
    frame); feasible set: the joint box."""
    chain = cell.robots[index]
    lo, hi = chain.limits()  # type: ignore[attr-defined]

    def sample(rng, n):
        return lo + (hi - lo) * rng.random((n, len(lo)))

    def feasible(q):
        q = np.asarray(q, float)
        return ((q >= lo) & (q <= hi)).all(1)

    return RobotArea(chain.name, index, area, sample, feasible, lo, hi, source)


#: δ [m] of a tripod's or planar arm's area computed for a placement (no shipped layer fits)
DEFAULT_AREA_DELTA = 0.02
#: Version of :func:`planar_swept_area` (part of its cache key: a code change invalidates it)
PLANAR_AREA_VERSION = 1


def _cached_area(key: str, path: Path | None, compute: Callable[[], VoxelSet],
                 write: bool, delta: float) -> tuple[VoxelSet, str]:  # fmt: skip
    """(area, source): from this process's memo, else ``path`` when its recorded hash is
    ``key``, else computed (timed) and written to ``path``."""
    from .npz_file import CoveringFileError

    if key in _MEMO:
        return _MEMO[key], "computed earlier in this run"
    if path is not None:
        try:
            vox, meta = VoxelSet.load(path, return_metadata=True)  # type: ignore[misc]
            if meta.get("hash") == key:
                _MEMO[key] = vox
                return vox, str(path)
            log.info("%s: stale (hash differs); recomputing", path)
        except CoveringFileError as exc:
            log.info("%s", exc)
    t0 = time.perf_counter()
    area = compute()
    source = f"computed in {time.perf_counter() - t0:.1f} s (δ = {delta * 1e3:g} mm)"
    if path is not None and write:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            area.save(path, hash=key)
            source += f", written to {path}"
        except OSError as exc:  # a read-only cache: the result stands, only not kept
            log.warning("area not written to %s: %s", path, exc)
            source += f", not written ({exc.strerror or exc})"
    _MEMO[key] = area
    return area, source


def tripod_area(cell: Cell, index: int, layers_dir: Path | None = None, *,
                delta: float | None = None, cache: Path | None = None,
                write: bool = True) -> RobotArea:  # fmt: skip
    """The tripod's φ-swept certified area (frame 0 = its base frame, every φ of its range):
    the paper's shipped ``tripod_area_swept`` layer (δ 5 mm) when the tripod's and its
    turntable's parameters equal the paper scene's and that layer is current (its hash covers
    both, :data:`coverings.store.LAYERS`); else the same layer computed for the robot's own
    parameters and joint ranges (:func:`coverings.layers.compute_layers` on a scene holding
    this tripod, δ = ``delta`` or :data:`DEFAULT_AREA_DELTA`), cached in ``cache`` by the hash
    of the tripod, turntable and covering parameters and the covering algorithm's version."""
    from kinematics.config import load_scene
    from kinematics.interference import check_batch
    from kinematics.model import CellModel
    from kinematics.robots.tripod import TripodRobot

    from .store import ALGORITHM_VERSION, layer_path, load_layers
    from .tripod_constraints import TripodConstraints, point_feasible

    robot = cell.robots[index]
    if not isinstance(robot, TripodRobot):
        raise ConfigError(f"robots[{robot.name}]: not a tripod")
    paper = load_scene()
    tp = robot.params
    same = robot.params == paper.tripod and robot.turntable == paper.turntable
    area = None
    if same:
        layers, problems = load_layers(paper, layers_dir, names=["tripod_area_swept"])
        if "tripod_area_swept" in problems:
            log.info("paper's tripod area not usable (%s); computing it",
                     problems["tripod_area_swept"])  # fmt: skip
        else:
            area = layers["tripod_area_swept"].possible
            src = str(layer_path(paper, "tripod_area_swept", layers_dir))
    d = DEFAULT_AREA_DELTA if delta is None else delta
    scene = replace(paper, name=robot.name, tripod=tp, turntable=robot.turntable,
                    covering=replace(paper.covering, delta=d))  # fmt: skip
    if area is None:
        from .layers import compute_layers

        # the area leaves out configurations with a platform joint on the turntable
        key = f"tripod-a{ALGORITHM_VERSION}-" + scene.geometry_hash("tripod", "turntable",
                                                                     "covering")  # fmt: skip
        path = None if cache is None else Path(cache) / f"{robot.name}_tripod_area_swept.npz"
        area, src = _cached_area(
            key, path,
            lambda: compute_layers(scene, ["tripod_area_swept"])["tripod_area_swept"].possible,
            write, d,
        )  # fmt: skip
    model = CellModel.from_scene(scene, pairs="tripod")
    cons = TripodConstraints(tp, det_sign=tp.det_sign)
    lo = np.array([j.lower for j in robot.joints])
    hi = np.array([j.upper for j in robot.joints])

    def feasible(q):
        q = np.asarray(q, float).reshape(-1, 4)
        ok = ((q >= lo) & (q <= hi)).all(1)
        ok[ok] = point_feasible(cons, q[ok, :3])
        if ok.any():
            full = np.zeros((int(ok.sum()), 10))
            full[:, :4] = q[ok]
            idx = np.flatnonzero(ok)
            ok[idx[check_batch(model, full).collide]] = False
        return ok

    def sample(rng, n):
        rows, got = [], 0
        for _ in range(50):
            q = lo + (hi - lo) * rng.random((4 * n, 4))
            q = q[feasible(q)]
            rows.append(q)
            got += len(q)
            if got >= n:
                break
        return np.concatenate(rows)[:n]

    return RobotArea(robot.name, index, area, sample, feasible, lo, hi, src)


def _or_shifts(mask: np.ndarray, axis: int, lo: int, hi: int) -> np.ndarray:
    """out[j] = OR of mask[j − s] over s ∈ [0, hi − lo] (out is longer by hi − lo along
    ``axis``; its index j stands for the input's index j + lo: a dilation by [lo, hi])."""
    n = mask.shape[axis]
    L = hi - lo
    cs = np.cumsum(mask, axis=axis, dtype=np.int64)
    cs = np.concatenate([np.zeros_like(np.take(cs, [0], axis=axis)), cs], axis=axis)
    j = np.arange(n + L)
    a, b = np.clip(j - L, 0, n), np.clip(j + 1, 0, n)
    return (np.take(cs, b, axis=axis) - np.take(cs, a, axis=axis)) > 0


def planar_swept_area(plane: VoxelSet, robot, delta: float) -> VoxelSet:
    """The planar arm's area in its base frame (frame 0) over its whole joint box: the plane
    area ``plane`` (frame "serial", points at y = 0) turned by every arm angle of the λ range
    and moved by every platform position (x, y) of the placement ranges, at height
    ``base_height``; voxels of side ``delta`` [m]. An outer set: the angle range is cut into
    sub-intervals of width w; a point of a plane cell (centre c, side δ_s) turned by any angle
    of a sub-interval lies within g = (|c_x| + δ_s/2)·2 sin(w/4) + δ_s/√2 of the centre turned
    by the middle angle; those centres are marked in their voxels and dilated by a ball of
    radius g + √3·δ (a centre's voxel centre is within √3δ/2 of it, a voxel holding a point
    within √3δ/2 of the point); the translations are index dilations by
    [⌊t_lo/δ⌋, ⌊t_hi/δ⌋ + 1] along x, y and z (z: [h, h])."""
    from scipy.ndimage import binary_dilation

    from kinematics.serial import arm_angle

    p, pl = robot.params, robot.placement
    if plane.is_empty:
        return VoxelSet.empty(delta)
    ends = sorted(arm_angle(v, p.plane_offset, p.lambda_sign) for v in pl.lam_range)
    a0, a1 = float(ends[0]), float(ends[1])
    c = plane.to_indices().astype(np.float64) * plane.delta
    px, pz, ds = c[:, 0], c[:, 2], plane.delta
    rho = float(np.abs(px).max()) + ds / 2
    w_max = 4.0 * math.asin(min(1.0, delta / (4.0 * max(rho, delta))))
    k = max(1, math.ceil((a1 - a0) / w_max)) if a1 > a0 else 1
    w = (a1 - a0) / k
    mids = a0 + w * (np.arange(k) + 0.5)
    g = rho * 2.0 * math.sin(w / 4.0) + ds / math.sqrt(2.0)
    rad = g + math.sqrt(3.0) * delta * (1 + 1e-9)
    r_vox = math.ceil(rad / delta)
    pts = np.concatenate([np.c_[px * math.cos(m), px * math.sin(m), pz] for m in mids])
    ijk = np.unique(np.floor(pts / delta + 0.5).astype(np.int64), axis=0)
    org = ijk.min(0) - r_vox
    shape = ijk.max(0) + r_vox - org + 1
    grid = np.zeros(tuple(shape), dtype=bool)
    grid[tuple((ijk - org).T)] = True
    o = np.arange(-r_vox, r_vox + 1)
    ball = (o[:, None, None] ** 2 + o[None, :, None] ** 2 + o[None, None, :] ** 2) * delta**2
    grid = binary_dilation(grid, structure=ball <= rad**2)
    for axis, (t0, t1) in enumerate((pl.x_range, pl.y_range, (p.base_height,) * 2)):
        lo, hi = math.floor(t0 / delta), math.floor(t1 / delta) + 1
        grid = _or_shifts(grid, axis, lo, hi)
        org[axis] += lo
    return VoxelSet.from_indices(np.argwhere(grid) + org, delta)


def planar_area(cell: Cell, index: int, *, delta: float | None = None,
                cache: Path | None = None, write: bool = True) -> RobotArea:  # fmt: skip
    """The planar arm's possible area in its base frame over its whole joint box (θ1..3 and
    the platform's x, y, λ): its certified plane area
    (:func:`coverings.serial_workspace.serial_workspace`, possible set, δ = ``delta`` or
    :data:`DEFAULT_AREA_DELTA`) swept by :func:`planar_swept_area`; cached in ``cache`` by
    the hash of the arm, placement ranges, δ and both algorithms' versions. Feasible set: the
    joint box."""
    from kinematics.config import load_scene
    from kinematics.robots.planar_arm import PlanarArmRobot

    from .serial_workspace import serial_workspace
    from .store import ALGORITHM_VERSION

    robot = cell.robots[index]
    if not isinstance(robot, PlanarArmRobot):
        raise ConfigError(f"robots[{robot.name}]: not a planar arm")
    d = DEFAULT_AREA_DELTA if delta is None else delta
    paper = load_scene()
    scene = replace(paper, name=robot.name, serial=robot.params,
                    placement_ranges=robot.placement,
                    covering=replace(paper.covering, delta=d))  # fmt: skip
    key = (f"planar-v{PLANAR_AREA_VERSION}-a{ALGORITHM_VERSION}-"
           + scene.geometry_hash("serial", "placement_ranges", "covering"))  # fmt: skip

    def compute() -> VoxelSet:
        sw = serial_workspace(scene)
        return planar_swept_area(sw.area_inner | sw.area_boundary, robot, d)

    path = None if cache is None else Path(cache) / f"{robot.name}_planar_area.npz"
    area, src = _cached_area(key, path, compute, write, d)
    lo = np.array([j.lower for j in robot.joints])
    hi = np.array([j.upper for j in robot.joints])

    def sample(rng, n):
        return lo + (hi - lo) * rng.random((n, len(lo)))

    def feasible(q):
        q = np.asarray(q, float)
        return ((q >= lo) & (q <= hi)).all(1)

    return RobotArea(robot.name, index, area, sample, feasible, lo, hi, src)


def robot_area(cell: Cell, index: int, *, delta: float, budget: int, cache: Path | None,
               area_delta: float | None = None) -> RobotArea:  # fmt: skip
    """The :class:`RobotArea` of robot ``index`` by its kind (``delta``, ``budget``: URDF
    layers; ``area_delta``: a tripod's or planar arm's computed area)."""
    from kinematics.robots.planar_arm import PlanarArmRobot
    from kinematics.robots.tripod import TripodRobot
    from kinematics.robots.urdf_chain import UrdfChain

    r = cell.robots[index]
    if isinstance(r, UrdfChain):
        return urdf_area(cell, index, delta=delta, budget=budget, cache=cache)
    if isinstance(r, TripodRobot):
        return tripod_area(cell, index, delta=area_delta, cache=cache)
    if isinstance(r, PlanarArmRobot):
        return planar_area(cell, index, delta=area_delta, cache=cache)
    raise ConfigError(f"robots[{r.name}]: no technological area for this robot kind "
                      "(supported: urdf, tripod, planar_arm)")  # fmt: skip


def robot_pairs(cell: Cell, names: list[str] | None) -> list[tuple[int, int]]:
    """Indices of the robot pairs to check: ``names`` = [A, B] or None (every pair)."""
    all_names = [r.name for r in cell.robots]
    if names is None:
        return list(itertools.combinations(range(len(all_names)), 2))
    if len(names) != 2 or names[0] == names[1]:
        raise ConfigError(f"--robots: expected two different robot names A,B, got {names}")
    for n in names:
        if n not in all_names:
            raise ConfigError(f"--robots: {n!r} is not a robot of the cell ({all_names})")
    return [(all_names.index(names[0]), all_names.index(names[1]))]
