"""The report of a trajectory check: collisions, near contacts, limit intervals, over the
times of the trajectory (:func:`check_trajectory`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .certificate import PROVEN, Certificate, certify
from .interference import mask_bits
from .model import CellModel
from .motion_bounds import MotionBounds, motion_bounds
from .params import Scene
from .trajectory import Labels, Trajectory, threads_for, validate_waypoints
from .tripod import point_speed_bounds


@dataclass(frozen=True)
class CollisionEvent:
    """A stretch of the motion that collides (times [s], clearances [m]).

    The motion is proven free up to ``free_until`` and collides at ``first`` (a sample):
    contact begins in (free_until, first]; likewise it collides at ``last`` and is proven
    free again from ``free_from`` (None: it collides until the end)."""

    free_until: float | None
    first: float
    last: float
    free_from: float | None
    pairs: tuple[str, ...]  # colliding pairs at ``first``
    all_pairs: tuple[str, ...]  # colliding pairs at any sample of the event
    min_clearance: float


@dataclass(frozen=True)
class NearContact:
    """An interval [t0, t1] [s] where refinement reached the floor without proof: the
    clearance there is within the floor of zero (sampled: ``min_clearance`` [m])."""

    t0: float
    t1: float
    min_clearance: float
    pair: str


@dataclass(frozen=True)
class LimitInterval:
    """Tripod limits broken on [t0, t1] [s] (ends located by bisection between samples)."""

    t0: float
    t1: float
    limits: tuple[str, ...]  # FLAG_NAMES of every limit broken in the interval
    detail: tuple[str, ...]  # LimitReport.explain at the first bad sample


@dataclass(frozen=True, eq=False)
class TrajectoryReport:
    """Everything ``multirobot trajectory check`` says about a trajectory (SI)."""

    trajectory: Trajectory
    certificate: Certificate
    collisions: tuple[CollisionEvent, ...]
    near_contacts: tuple[NearContact, ...]
    min_clearance: float
    min_time: float
    min_pair: str
    lower_bound: float  # certified lower bound of the clearance over the whole motion [m]
    limit_violations: tuple[LimitInterval, ...]
    seconds: float

    @property
    def first_collision(self) -> CollisionEvent | None:
        return self.collisions[0] if self.collisions else None

    @property
    def proven_free(self) -> bool:
        """Every interval between samples proven free (no collision, no near-contact)."""
        return bool((self.certificate.iv_status == PROVEN).all())

    @property
    def n_samples(self) -> int:
        return len(self.certificate.t)

    def to_dict(self) -> dict:
        """JSON-ready summary, units at the edge (s, mm)."""
        mm = 1e3
        tr, cert = self.trajectory, self.certificate

        def event(e: CollisionEvent) -> dict:
            return {
                "free_until_s": e.free_until, "first_s": e.first, "last_s": e.last,
                "free_from_s": e.free_from, "pairs": list(e.pairs),
                "all_pairs": list(e.all_pairs), "min_clearance_mm": e.min_clearance * mm,
            }  # fmt: skip

        fc = self.first_collision
        return {
            "trajectory": tr.name,
            "duration_s": tr.duration,
            "waypoints": len(tr.times),
            "interpolation": tr.interpolation,
            "collides": bool(self.collisions),
            "first_collision": event(fc) if fc else None,
            "collisions": [event(e) for e in self.collisions],
            "min_clearance_mm": self.min_clearance * mm,
            "min_clearance_t_s": self.min_time,
            "min_pair": self.min_pair,
            "proof": "complete" if self.proven_free else "incomplete",
            "refinement_truncated": cert.truncated,
            "certified_min_clearance_mm": self.lower_bound * mm,
            "near_contacts": [
                {"t_s": [n.t0, n.t1], "min_clearance_mm": n.min_clearance * mm, "pair": n.pair}
                for n in self.near_contacts
            ],
            "tripod_limits_ok": not self.limit_violations,
            "limit_violations": [
                {"t_s": [v.t0, v.t1], "limits": list(v.limits), "detail": list(v.detail)}
                for v in self.limit_violations
            ],
            "samples": self.n_samples,
            "rounds": cert.rounds,
            "margin_mm": cert.margin * mm,
            "floor_mm": cert.floor * mm,
            "safety_mm": cert.safety * mm,
            "seconds": self.seconds,
        }


def check_trajectory(
    scene: Scene,
    traj: Trajectory,
    *,
    bounds: MotionBounds | None = None,
    margin: float = 5e-3,
    floor: float = 1e-5,
    safety: float = 0.0,
    time_tol: float = 1e-6,
    limit_step: float = 5e-4,
    progress: Callable[[float, str], None] | None = None,
) -> TrajectoryReport:
    """Certified interference check of a trajectory (see :func:`certify`; a clearance
    ≤ ``safety`` [m] counts as a collision) and its tripod limits (legs, det J sign, joint
    angles) at the samples, wherever the tripod has moved by ``limit_step`` [m] since the
    last evaluation, each broken-limit interval's ends located by bisection to
    ``time_tol`` [s]."""
    from .limits import FLAG_NAMES, tripod_limits

    t0 = time.perf_counter()
    # the Lipschitz bounds hold over the scene's ranges (the interpolants stay within the
    # waypoints' values): a trajectory built in Python is checked like a file
    labels = Labels("waypoint {}", range(len(traj.times)))
    validate_waypoints(scene, traj.times, traj.q, labels, traj.columns)
    mb = bounds or motion_bounds(CellModel.from_scene(scene))
    cert = certify(mb, traj, 1, margin=margin, floor=floor, safety=safety, progress=progress)
    limits = _limit_intervals(scene, traj, cert.t, time_tol, limit_step, tripod_limits,
                              FLAG_NAMES)  # fmt: skip
    return report(traj, cert, mb.model.pair_names(), limits, t0)


def report(
    traj: Trajectory, cert: Certificate, names: list[str], limits: list[LimitInterval],
    t0: float,
) -> TrajectoryReport:  # fmt: skip
    """The report of a certificate of ``traj`` (one piece): collision events, near
    contacts, the closest sample; ``names`` of the pairs, ``t0`` the start time
    (``time.perf_counter``)."""
    t = cert.t
    status = cert.iv_status
    bad = status != PROVEN
    collisions: list[CollisionEvent] = []
    near: list[NearContact] = []
    if bad.any():
        edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        for s0, s1 in zip(starts, stops):
            lo, hi = cert.iv_t[s0, 0], cert.iv_t[s1, 1]
            inside = np.arange(np.searchsorted(t, lo, "left"), np.searchsorted(t, hi, "right"))
            hits = inside[cert.collide[inside]]
            k = inside[np.argmin(cert.clearance[inside])]
            if hits.size:
                every = np.bitwise_or.reduce(cert.mask[hits], axis=0)
                collisions.append(
                    CollisionEvent(
                        free_until=None if s0 == 0 and cert.collide[0] else float(lo),
                        first=float(t[hits[0]]),
                        last=float(t[hits[-1]]),
                        free_from=None if s1 == len(status) - 1 and cert.collide[-1] else float(hi),
                        # within the safety distance but not touching: the closest pair
                        pairs=tuple(names[p] for p in cert.pairs_at(int(hits[0])))
                        or (names[cert.pair[hits[0]]],),
                        all_pairs=tuple(names[p] for p in mask_bits(every))
                        or (names[cert.pair[hits[0]]],),
                        min_clearance=float(cert.clearance[k]),
                    )
                )
            else:
                near.append(NearContact(float(lo), float(hi), float(cert.clearance[k]),
                                        names[cert.pair[k]]))  # fmt: skip
    i_min = int(np.argmin(cert.clearance))
    return TrajectoryReport(
        trajectory=traj,
        certificate=cert,
        collisions=tuple(collisions),
        near_contacts=tuple(near),
        min_clearance=float(cert.clearance[i_min]),
        min_time=float(t[i_min]),
        min_pair=names[cert.pair[i_min]],
        lower_bound=float(cert.lower_bound[0]),
        limit_violations=tuple(limits),
        seconds=time.perf_counter() - t0,
    )


def _limit_intervals(
    scene, traj, t, time_tol, limit_step, tripod_limits, flag_names
) -> list[LimitInterval]:
    """Runs of samples breaking a tripod limit, their ends bisected between samples.

    The limits depend on (z, ψ, θ) only; they are evaluated at the samples where the
    tripod links have moved by ``limit_step`` [m] (point-motion bound) since the last
    evaluated one (so a leg length is known to within about that between evaluations)."""
    tp = scene.tripod
    q = traj.at(t)[:, :3]
    cum = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(q, axis=0)) @ point_speed_bounds(tp))])
    bucket = np.floor(cum / limit_step)
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = bucket[1:] != bucket[:-1]
    keep[-1] = True
    t, q = t[keep], q[keep]
    with threads_for(len(t)):
        rep = tripod_limits(tp, q)
    bad = ~rep.ok
    if not bad.any():
        return []
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    # bisect each ok|bad transition: (lo ok, hi bad) for entries, (lo bad, hi ok) for exits
    enter = starts[starts > 0]
    leave = stops[stops < len(t) - 1]
    lo = np.concatenate([t[enter - 1], t[leave]])
    hi = np.concatenate([t[enter], t[leave + 1]])
    bad_hi = np.concatenate([np.ones(len(enter), bool), np.zeros(len(leave), bool)])
    while len(lo) and (hi - lo).max() > time_tol:
        mid = 0.5 * (lo + hi)
        with threads_for(len(mid)):
            mbad = ~tripod_limits(tp, traj.at(mid)).ok
        go_lo = mbad == bad_hi  # the transition lies in [lo, mid]
        hi = np.where(go_lo, mid, hi)
        lo = np.where(go_lo, lo, mid)
    t_in = dict(zip(enter.tolist(), hi[: len(enter)].tolist()))
    t_out = dict(zip(leave.tolist(), lo[len(enter) :].tolist()))
    out = []
    for s0, s1 in zip(starts, stops):
        flags = int(np.bitwise_or.reduce(rep.flags[s0 : s1 + 1]))
        out.append(
            LimitInterval(
                t0=float(t_in.get(int(s0), t[s0])),
                t1=float(t_out.get(int(s1), t[s1])),
                limits=tuple(n for k, n in enumerate(flag_names) if flags >> k & 1),
                detail=tuple(rep.explain(int(s0), tp)),
            )
        )
    return out
