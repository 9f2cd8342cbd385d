"""Collision-free joint-space paths over all robots' joints of any cell: the PRM of
:mod:`kinematics.planner` (same roadmap, certified edges, shortcutting and timing) with the
cell's checks.

Nodes are sampled uniformly in every joint's range and kept if free with a clearance
> ``safety`` (:meth:`Cell.check`) and within the tripod limits of the cell's tripod robots
(tightened as the paper planner's: legs by 1 mm, joint angles by 0.5°); the metric is
d(q, q') = w·|q − q'| with w the cell's Lipschitz weights
(:func:`kinematics.cell_motion.cell_bounds`: a bound on how far any link point moves [m]);
edges are certified by :func:`kinematics.certificate.certify` with those bounds.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .cell_motion import CellBounds, cell_bounds
from .certificate import certify
from .limits import tripod_limits
from .params import DEG, MM, ConfigError
from .planner import Edges, PlanResult, path_length, roadmap, shortcut, timed
from .scene_file import CellFile
from .trajectory import threads_for


@dataclass(frozen=True)
class CellEdgeChecker:
    """Certified edge checks of a cell (the counterpart of
    :class:`kinematics.planner.EdgeChecker`).

    Attributes:
        bounds: the cell's Lipschitz weights.
        tripods: (first column, tightened tripod parameters) of each tripod robot.
        margin, floor, safety: of :func:`kinematics.certificate.certify` [m].
    """

    bounds: CellBounds
    tripods: tuple[tuple[int, object], ...] = ()
    margin: float = 5 * MM
    floor: float = 1e-2 * MM
    safety: float = 1 * MM

    @classmethod
    def for_cell(cls, cf: CellFile, **kw) -> CellEdgeChecker:
        from .robots.tripod import TripodRobot

        tripods, k = [], 0
        for r in cf.cell.robots:
            if isinstance(r, TripodRobot):
                tp = r.params
                tight = dataclasses.replace(
                    tp, leg_min=tp.leg_min + 1 * MM, leg_max=tp.leg_max - 1 * MM,
                    joint_angle_min=tp.joint_angle_min + 0.5 * DEG,
                    joint_angle_max=tp.joint_angle_max - 0.5 * DEG,
                )  # fmt: skip
                tripods.append((k, tight))
            k += len(r.joints)
        return cls(cell_bounds(cf.cell), tuple(tripods), **kw)

    def limits_ok(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: every tripod robot within its (tightened) limits."""
        ok = np.ones(len(q), dtype=bool)
        with threads_for(len(q)):
            for k, tp in self.tripods:
                ok &= tripod_limits(tp, np.ascontiguousarray(q[:, k : k + 4])).ok  # type: ignore[arg-type]
        return ok

    def nodes_ok(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: configurations q (N, dof) free with clearance > safety, limits ok."""
        res = self.bounds.cell.check(q)
        return (res.clearance > self.safety) & self.limits_ok(q)

    def edges_ok(self, qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, int]:
        """((E,) bool, samples used): each straight edge proven free (clearance > safety)
        and within the tripod limits at every sample."""
        if len(qa) == 0:
            return np.zeros(0, dtype=bool), 0
        edges = Edges(qa, qb)
        cert = certify(self.bounds, edges, len(edges), margin=self.margin, floor=self.floor,
                       safety=self.safety, stop_at_collision=True)  # fmt: skip
        free = cert.piece_free()
        lim = self.limits_ok(edges.at(cert.t, cert.piece))
        bad = np.zeros(len(edges), dtype=bool)
        np.logical_or.at(bad, cert.piece, ~lim)
        return free & ~bad, len(cert.t)


def _validate_end(checker: CellEdgeChecker, cf: CellFile, q: np.ndarray, which: str) -> None:
    cell = cf.cell
    for k, j in enumerate(cell.joints):
        if not j.lower - 1e-9 <= q[k] <= j.upper + 1e-9:
            key = cf.joint_key(k)
            f, u = (DEG, "deg") if j.unit == "rad" else (MM, "mm")
            raise ConfigError(
                f"{which}: {key} = {q[k] / f:g} {u} outside [{j.lower / f:g}, {j.upper / f:g}] {u}"
            )
    c = checker.bounds.clearances(q[None])[0]
    if c.size and c.min() <= checker.safety:
        name = cell.pair_names[int(c.argmin())]
        raise ConfigError(
            f"{which} pose is not free: clearance {c.min() / MM:.2f} mm ({name}), "
            f"required > {checker.safety / MM:g} mm"
        )
    if not checker.limits_ok(q[None])[0]:
        raise ConfigError(f"{which} pose breaks the tripod limits (tightened by 1 mm / 0.5°)")


def plan_cell(
    cf: CellFile,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    seed: int = 0,
    nodes: int = 1000,
    max_nodes: int = 16000,
    k: int = 12,
    margin: float = 5 * MM,
    safety: float = 1 * MM,
    speed: float = 0.2,
    shortcut_rounds: int = 40,
    name: str = "plan",
    progress: Callable[[float, str], None] | None = None,
) -> PlanResult | None:
    """Plan a collision-free motion start -> goal (joint vectors (dof,) SI) over all the
    cell's joints (arguments as :func:`kinematics.planner.plan`). None when no path is
    found within ``max_nodes``."""
    t0 = time.perf_counter()
    cell = cf.cell
    qs = np.array(start, dtype=np.float64).reshape(cell.dof)
    qg = np.array(goal, dtype=np.float64).reshape(cell.dof)
    checker = CellEdgeChecker.for_cell(cf, margin=margin, safety=safety)
    _validate_end(checker, cf, qs, "start")
    _validate_end(checker, cf, qg, "goal")
    w = checker.bounds.w_all
    columns = tuple(j.name for j in cell.joints)
    rng = np.random.default_rng(seed)
    lo = np.array([j.lower for j in cell.joints])
    hi = np.array([j.upper for j in cell.joints])

    ok, n_samples = checker.edges_ok(qs[None, :], qg[None, :])
    n_edges = 1
    if ok[0]:
        path = np.stack([qs, qg])
        length = path_length(path, w)
        traj = timed(path, w, speed, name, columns)
        return PlanResult(path, path, length, length, True, 2, 1, n_samples,
                          time.perf_counter() - t0, traj)  # fmt: skip

    def sample(n: int) -> np.ndarray:
        return rng.uniform(lo, hi, (n, cell.dof))

    found = roadmap(checker, qs, qg, sample, list(range(cell.dof)), nodes=nodes,
                    max_nodes=max_nodes, k=k, progress=progress)  # fmt: skip
    if found is None:
        return None
    x, route, e1, s1 = found
    raw = x[route]
    path, e2, s2 = shortcut(checker, raw, rng, rounds=shortcut_rounds)
    return PlanResult(
        path=path, raw=raw, length=path_length(path, w), raw_length=path_length(raw, w),
        straight_free=False, nodes=len(x), edges=n_edges + e1 + e2,
        samples=n_samples + s1 + s2, seconds=time.perf_counter() - t0,
        trajectory=timed(path, w, speed, name, columns),
    )  # fmt: skip
