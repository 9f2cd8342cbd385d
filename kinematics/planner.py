"""Collision-free joint-space paths for both robots (placement fixed): a PRM over the
batched checker, every edge certified like a trajectory, then shortcutting.

"How do I get from here to there without a collision": nodes are sampled uniformly in
the joint ranges (tripod z, ψ, θ, φ; serial θ1..θ3), kept if free and within the tripod
limits; each node is joined to its k nearest neighbours in the metric
d(q, q') = w·|q − q'| (w: :func:`kinematics.motion_bounds.motion_bounds`, so d bounds how
far any link point moves [m]); all candidate edges are checked in one batch (straight
segments in joint space, :func:`kinematics.certificate.certify`: proven free with a
clearance ≥ ``safety``; tripod limits at every sample, with slightly tightened limits);
Dijkstra finds the shortest path; nodes are added until start and goal connect. The path
is shortened greedily (farthest visible waypoint, batched) and by random shortcuts between
points along it (batched, seeded), then timed at a bound on the link-point speed.
"""

from __future__ import annotations

import dataclasses
import heapq
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .certificate import certify
from .interference import check_batch
from .limits import tripod_limits
from .model import CellModel
from .motion_bounds import MotionBounds, motion_bounds
from .params import (
    DEG,
    MM,
    Q_FIELDS,
    ConfigError,
    Configuration,
    Scene,
    TripodParams,
    to_edge_units,
)
from .trajectory import Trajectory, field_ranges, threads_for

log = logging.getLogger(__name__)

#: Q columns the planner moves (the placement x_s, y_s, λ stays fixed).
JOINTS = (0, 1, 2, 3, 4, 5, 6)


class Edges:
    """Straight joint-space segments qa[e] -> qb[e], e = 0..E-1, as pieces of a
    :class:`kinematics.certificate.MotionPath` with parameter t ∈ [0, 1]."""

    def __init__(self, qa: np.ndarray, qb: np.ndarray):
        self.qa = np.ascontiguousarray(qa, dtype=np.float64)
        self.qb = np.ascontiguousarray(qb, dtype=np.float64)

    def __len__(self) -> int:
        return len(self.qa)

    def at(self, t: np.ndarray, piece: np.ndarray) -> np.ndarray:
        u = np.asarray(t)[:, None]
        return (1.0 - u) * self.qa[piece] + u * self.qb[piece]

    def initial_samples(self, w: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        n = np.maximum(1, np.ceil(np.abs(self.qb - self.qa) @ w / margin)).astype(np.int64)
        piece = np.repeat(np.arange(len(n)), n + 1)
        i = np.arange(len(piece)) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
        return piece, i / n[piece]


@dataclass(frozen=True)
class EdgeChecker:
    """Certified edge checks against one scene (see the module docstring).

    Attributes:
        bounds: Lipschitz weights of the scene's model.
        tripod: tripod parameters with the limits tightened by ``limit_margin`` (legs by
            1 mm, joint angles by 0.5°), for checks at samples.
        margin, floor, safety: of :func:`kinematics.certificate.certify` [m].
    """

    bounds: MotionBounds
    tripod: TripodParams
    margin: float = 5 * MM
    floor: float = 1e-2 * MM
    safety: float = 1 * MM

    @classmethod
    def for_scene(cls, scene: Scene, **kw) -> EdgeChecker:
        tp = scene.tripod
        tight = dataclasses.replace(
            tp, leg_min=tp.leg_min + 1 * MM, leg_max=tp.leg_max - 1 * MM,
            joint_angle_min=tp.joint_angle_min + 0.5 * DEG,
            joint_angle_max=tp.joint_angle_max - 0.5 * DEG,
        )  # fmt: skip
        return cls(motion_bounds(CellModel.from_scene(scene)), tight, **kw)

    def nodes_ok(self, q: np.ndarray) -> np.ndarray:
        """(N,) bool: configurations q (N, 10) free with clearance > safety, limits ok."""
        with threads_for(len(q)):
            res = check_batch(self.bounds.model, q)
            return (res.clearance > self.safety) & tripod_limits(self.tripod, q).ok

    def edges_ok(self, qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, int]:
        """((E,) bool, samples used): each straight edge proven free (clearance > safety)
        and within the tripod limits at every sample."""
        if len(qa) == 0:
            return np.zeros(0, dtype=bool), 0
        edges = Edges(qa, qb)
        cert = certify(self.bounds, edges, len(edges), margin=self.margin, floor=self.floor,
                       safety=self.safety, stop_at_collision=True)  # fmt: skip
        free = cert.piece_free()
        with threads_for(len(cert.t)):
            lim = tripod_limits(self.tripod, edges.at(cert.t, cert.piece)).ok
        bad = np.zeros(len(edges), dtype=bool)
        np.logical_or.at(bad, cert.piece, ~lim)
        return free & ~bad, len(cert.t)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A planned motion (SI).

    Attributes:
        path: (M, 10) waypoints after shortcutting; raw: (M0, 10) the graph path.
        length, raw_length: Σ w·|Δq| [m] (bound on the link-point travel).
        straight_free: whether the direct start -> goal edge was already free.
        nodes: roadmap nodes; edges: edges checked; samples: checker samples in all.
        seconds: wall time; trajectory: the timed path (linear, see :func:`timed`).
    """

    path: np.ndarray
    raw: np.ndarray
    length: float
    raw_length: float
    straight_free: bool
    nodes: int
    edges: int
    samples: int
    seconds: float
    trajectory: Trajectory


def path_length(path: np.ndarray, w: np.ndarray) -> float:
    """Σ w·|Δq| along waypoints path (M, 10) [m]."""
    return float((np.abs(np.diff(path, axis=0)) @ w).sum())


def timed(
    path: np.ndarray, w: np.ndarray, speed: float, name: str = "plan",
    columns: tuple[str, ...] = ("z", "psi", "theta", "phi", "theta1", "theta2", "theta3"),
) -> Trajectory:  # fmt: skip
    """Linear trajectory through ``path`` (M, 10) (a cell's: (M, dof)) with no link point
    faster than ``speed`` [m/s] (segment time = w·|Δq| / speed); ``columns``: the moving
    fields (joints)."""
    seg = np.abs(np.diff(path, axis=0)) @ w / speed
    times = np.concatenate([[0.0], np.cumsum(np.maximum(seg, 1e-3))])
    return Trajectory(times, path, "linear", name, columns)


def _knn(x: np.ndarray, w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Edges (i, j), i < j, joining each node to its k nearest nodes in w·|Δ|."""
    pairs = []
    for s in range(0, len(x), 256):
        d = (np.abs(x[s : s + 256, None, :] - x[None, :, :]) * w).sum(axis=2)
        rows = np.arange(s, min(s + 256, len(x)))
        d[rows - s, rows] = np.inf
        kk = min(k, len(x) - 1)
        nn = np.argpartition(d, kk - 1, axis=1)[:, :kk]
        pairs.append(np.column_stack([np.repeat(rows, kk), nn.ravel()]))
    e = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
    return e[:, 0], e[:, 1]


def _dijkstra(n: int, ei: np.ndarray, ej: np.ndarray, cost: np.ndarray, s: int, g: int):
    """Shortest path s -> g over undirected edges (ei, ej, cost); list of nodes or None."""
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, c in zip(ei.tolist(), ej.tolist(), cost.tolist()):
        adj[i].append((j, c))
        adj[j].append((i, c))
    dist = [math.inf] * n
    prev = [-1] * n
    dist[s] = 0.0
    heap = [(0.0, s)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == g:
            break
        if d > dist[u]:
            continue
        for v, c in adj[u]:
            nd = d + c
            if nd < dist[v]:
                dist[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    if not math.isfinite(dist[g]):
        return None
    out = [g]
    while out[-1] != s:
        out.append(prev[out[-1]])
    return out[::-1]


def _validate_end(checker: EdgeChecker, scene: Scene, cfg: Configuration, which: str) -> None:
    q = cfg.as_array()
    rng = field_ranges(scene)
    for j in JOINTS:
        if not rng[j, 0] - 1e-9 <= q[j] <= rng[j, 1] + 1e-9:
            f = Q_FIELDS[j]
            raise ConfigError(
                f"{which}: {f} = {to_edge_units(f, q[j]):g} outside "
                f"[{to_edge_units(f, rng[j, 0]):g}, {to_edge_units(f, rng[j, 1]):g}]"
            )
    res = check_batch(checker.bounds.model, q)
    if res.clearance[0] <= checker.safety:
        name = checker.bounds.model.pair_name(int(res.min_pair[0]))
        raise ConfigError(
            f"{which} pose is not free: clearance {res.clearance[0] / MM:.2f} mm ({name}), "
            f"required > {checker.safety / MM:g} mm"
        )
    lim = tripod_limits(scene.tripod, q[None, :])
    if not lim.ok[0]:
        why = "; ".join(lim.explain(0, scene.tripod))
        raise ConfigError(f"{which} pose breaks tripod limits: {why}")


def plan(
    scene: Scene,
    start: Configuration,
    goal: Configuration,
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
    """Plan a collision-free motion start -> goal (placement of ``start`` kept).

    Args:
        scene: the cell; start, goal: configurations (SI) with the same placement.
        seed: of the random generator (the result is reproducible).
        nodes: roadmap nodes at first; doubled until start and goal connect, up to
            ``max_nodes``.
        k: neighbours per node. margin, safety: of the edge certificate [m].
        speed: link-point speed bound [m/s] for the timing.
        shortcut_rounds: rounds of random shortcutting (32 candidates each).
        name: of the trajectory.

    Returns None when no path is found within ``max_nodes``.
    """
    t0 = time.perf_counter()
    qs, qg = start.as_array(), goal.as_array()
    if not np.allclose(qs[7:], qg[7:], atol=1e-12):
        raise ConfigError("start and goal must share the placement (x_mm, y_mm, lambda_deg)")
    checker = EdgeChecker.for_scene(scene, margin=margin, safety=safety)
    _validate_end(checker, scene, start, "start")
    _validate_end(checker, scene, goal.replace(x_s=start.x_s, y_s=start.y_s, lam=start.lam),
                  "goal")  # fmt: skip
    qg[7:] = qs[7:]
    w = checker.bounds.w_all
    rng = np.random.default_rng(seed)
    lo, hi = field_ranges(scene)[:, 0], field_ranges(scene)[:, 1]
    n_edges = n_samples = 0

    ok, used = checker.edges_ok(qs[None, :], qg[None, :])
    n_samples += used
    n_edges += 1
    if ok[0]:
        path = np.stack([qs, qg])
        length = path_length(path, w)
        return PlanResult(path, path, length, length, True, 2, 1, n_samples,
                          time.perf_counter() - t0, timed(path, w, speed, name))  # fmt: skip

    def sample(n: int) -> np.ndarray:
        cand = np.tile(qs, (n, 1))
        cand[:, :7] = rng.uniform(lo[:7], hi[:7], (n, 7))
        return cand

    found = roadmap(checker, qs, qg, sample, list(JOINTS), nodes=nodes, max_nodes=max_nodes,
                    k=k, progress=progress)  # fmt: skip
    if found is None:
        return None
    x, route, e1, s1 = found
    n_edges += e1
    n_samples += s1
    raw = x[route]
    path, e2, s2 = shortcut(checker, raw, rng, rounds=shortcut_rounds)
    n_edges += e2
    n_samples += s2
    return PlanResult(
        path=path, raw=raw, length=path_length(path, w), raw_length=path_length(raw, w),
        straight_free=False, nodes=len(x), edges=n_edges, samples=n_samples,
        seconds=time.perf_counter() - t0, trajectory=timed(path, w, speed, name),
    )  # fmt: skip


class _Checker(Protocol):
    """What the roadmap and shortcutting need of an edge checker (:class:`EdgeChecker`,
    :class:`kinematics.cell_planner.CellEdgeChecker`)."""

    @property
    def bounds(self) -> Any: ...

    def nodes_ok(self, q: np.ndarray) -> np.ndarray: ...

    def edges_ok(self, qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, int]: ...


def roadmap(
    checker: _Checker,
    qs: np.ndarray,
    qg: np.ndarray,
    sample: Callable[[int], np.ndarray],
    cols: list[int],
    *,
    nodes: int,
    max_nodes: int,
    k: int,
    progress: Callable[[float, str], None] | None = None,
) -> tuple[np.ndarray, list[int], int, int] | None:
    """The PRM: valid nodes from ``sample(n)`` (n candidate configurations), each joined to
    its k nearest in w·|Δq| over the moving columns ``cols``, edges certified in batches,
    Dijkstra start (node 0) -> goal (node 1); nodes doubled until they connect. Returns
    (nodes x, route, edges checked, samples) or None beyond ``max_nodes``."""
    w = checker.bounds.w_all
    n_edges = n_samples = 0
    x = np.stack([qs, qg])
    ei = np.zeros(0, dtype=np.int64)
    ej = np.zeros(0, dtype=np.int64)
    free = np.zeros(0, dtype=bool)
    route = None
    target = nodes
    rate = 0.05  # running estimate of the fraction of valid samples
    while route is None:
        want = target - (len(x) - 2)
        new = []
        empty = 0
        while want > 0:
            cand = sample(int(min(2e6, max(1024, 1.2 * want / rate))))
            good = cand[checker.nodes_ok(cand)]
            rate = max(len(good) / len(cand), 1e-4)
            new.append(good[:want])
            want -= len(new[-1])
            empty = empty + 1 if len(good) == 0 else 0
            if empty >= 10:
                log.warning("no valid configuration in the last %d samples", 10 * len(cand))
                return None
        x = np.concatenate([x, *new])
        a, b = _knn(x[:, cols], w[cols], k)
        known = set(zip(ei.tolist(), ej.tolist()))
        fresh = np.array([(i, j) not in known for i, j in zip(a.tolist(), b.tolist())], dtype=bool)
        a, b = a[fresh], b[fresh]
        ok, used = checker.edges_ok(x[a], x[b])
        n_samples += used
        n_edges += len(a)
        ei, ej, free = np.concatenate([ei, a]), np.concatenate([ej, b]), np.concatenate([free, ok])
        cost = np.abs(x[ei[free]] - x[ej[free]]) @ w
        route = _dijkstra(len(x), ei[free], ej[free], cost, 0, 1)
        if progress is not None:
            progress(min(1.0, len(x) / max_nodes), f"{len(x)} nodes, {int(free.sum())} free edges")
        log.info("roadmap: %d nodes, %d/%d edges free, connected: %s", len(x), int(free.sum()),
                 len(free), route is not None)  # fmt: skip
        if route is None:
            if len(x) - 2 >= max_nodes:
                return None
            target = min(2 * (len(x) - 2), max_nodes)
    return x, route, n_edges, n_samples


def _greedy(checker: _Checker, path: np.ndarray) -> tuple[np.ndarray, int, int]:
    """From each kept waypoint jump to the farthest one with a free straight edge (all
    candidates of a jump in one batch)."""
    n_edges = n_samples = 0
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        js = np.arange(len(path) - 1, i + 1, -1)
        ok, used = checker.edges_ok(np.repeat(path[i][None], len(js), axis=0), path[js])
        n_edges += len(js)
        n_samples += used
        i = int(js[np.argmax(ok)]) if ok.any() else i + 1
        out.append(path[i])
    return np.array(out), n_edges, n_samples


def shortcut(
    checker: _Checker, path: np.ndarray, rng: np.random.Generator, *, rounds: int = 40,
    candidates: int = 32,
) -> tuple[np.ndarray, int, int]:  # fmt: skip
    """Shorten a free polyline path (M, 10): greedily jump to the farthest waypoint whose
    straight edge is free, then ``rounds`` rounds of random shortcuts between two points
    along the path (``candidates`` edges per batch; the free one saving most is taken),
    then the greedy pass again. Returns (path, edges checked, samples)."""
    w = checker.bounds.w_all
    path, n_edges, n_samples = _greedy(checker, path)
    for _ in range(rounds):
        seg = np.abs(np.diff(path, axis=0)) @ w
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if len(path) < 3 or cum[-1] <= 0:
            break
        s = np.sort(rng.uniform(0, cum[-1], (candidates, 2)), axis=1)
        ka = np.clip(np.searchsorted(cum, s[:, 0], side="right") - 1, 0, len(seg) - 1)
        kb = np.clip(np.searchsorted(cum, s[:, 1], side="right") - 1, 0, len(seg) - 1)
        keep = kb > ka  # points on different segments
        if not keep.any():
            continue
        s, ka, kb = s[keep], ka[keep], kb[keep]
        pa = _along(path, cum, seg, ka, s[:, 0])
        pb = _along(path, cum, seg, kb, s[:, 1])
        gain = (s[:, 1] - s[:, 0]) - np.abs(pb - pa) @ w  # length saved
        ok, used = checker.edges_ok(pa, pb)
        n_edges += len(pa)
        n_samples += used
        ok &= gain > 1e-6
        if not ok.any():
            continue
        c = int(np.argmax(np.where(ok, gain, -np.inf)))
        path = np.concatenate([path[: ka[c] + 1], pa[c][None], pb[c][None], path[kb[c] + 1 :]])
        path = _drop_duplicates(path)
    path, e2, s2 = _greedy(checker, path)
    return path, n_edges + e2, n_samples + s2


def _along(path, cum, seg, k, s):
    """Points at arc length s on segments k of the polyline path (cumulative length cum)."""
    u = ((s - cum[k]) / np.maximum(seg[k], 1e-300))[:, None]
    a, b = path[k], path[k + 1]
    return np.where(a == b, a, (1 - u) * a + u * b)  # constant columns stay exact


def _drop_duplicates(path: np.ndarray) -> np.ndarray:
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.abs(np.diff(path, axis=0)).max(axis=1) > 1e-12
    keep[-1] = True
    return path[keep]
