"""Independent interference verdicts of a :class:`kinematics.cell.Cell` with coal (the FCL
fork used by pinocchio): every checked pair as coal.Capsule / coal.Box objects, tested with
``coal.collide`` and ``coal.distance``. Used by tests/test_cell_oracle.py and
bench/cell_oracle.py."""

from __future__ import annotations

import numpy as np


def capsule_frames(segs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotations (..., 3, 3) with local z along p0 -> p1 (any frame for a point), centres
    (..., 3), lengths (...) of segments (..., 2, 3)."""
    d = segs[..., 1, :] - segs[..., 0, :]
    length = np.linalg.norm(d, axis=-1)
    safe = length > 1e-15
    u = np.where(safe[..., None], d / np.where(safe, length, 1.0)[..., None], [0.0, 0.0, 1.0])
    a = np.where((np.abs(u[..., 0]) < 0.9)[..., None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    rot = np.stack([e1, np.cross(u, e1), u], axis=-1)
    return rot, 0.5 * (segs[..., 0, :] + segs[..., 1, :]), length


def sphere_prune(cell, segs: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, P) True where a pair may touch, by bounding spheres alone (capsule: centre, half
    length + radius; box: centre, half diagonal): an obvious bound, independent of the
    kernel under test."""
    ext = cell.box_extents
    r = cell.radii
    c = 0.5 * (segs[:, :, 0] + segs[:, :, 1])
    rad = 0.5 * np.linalg.norm(segs[:, :, 1] - segs[:, :, 0], axis=-1) + r
    if len(ext):
        mid = 0.5 * (ext[:, :3] + ext[:, 3:])
        bc = np.einsum("nkij,kj->nki", poses[:, :, :, :3], mid) + poses[:, :, :, 3]
        c = np.concatenate([c, bc], axis=1)
        brad = 0.5 * np.linalg.norm(ext[:, 3:] - ext[:, :3], axis=1)
        rad = np.concatenate([rad, np.broadcast_to(brad, (segs.shape[0], len(ext)))], axis=1)
    a, b = _pairs(cell).T
    gap = np.linalg.norm(c[:, a] - c[:, b], axis=-1) - rad[:, a] - rad[:, b]
    return gap <= 1e-9


def _pairs(cell) -> np.ndarray:
    """Body index pairs in the kernel's order (capsule pairs, then box pairs)."""
    pairs = [(p.a, p.b) for p in cell.pairs.checked if p.kind == "capsule-capsule"]
    pairs += [(p.a, p.b) for p in cell.pairs.checked if p.kind == "capsule-box"]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def coal_verdicts(cell, q: np.ndarray, *, distances: bool = False):
    """(collide (N,) bool, min distance (N,) [m] or None) by coal over the cell's pairs.

    Verdicts: ``coal.collide`` of every pair that bounding spheres do not separate
    (:func:`sphere_prune`), stopping at the first colliding pair. With ``distances``,
    ``coal.distance`` of every pair (coal reports penetration only as a value <= 0)."""
    import coal

    segs = cell.link_segments(q)
    poses = cell.box_poses(q)
    ext = cell.box_extents
    radii = cell.radii
    nl = cell.n_links
    pairs = _pairs(cell)
    frot, fc, flen = capsule_frames(segs)
    maybe = (
        np.ones((len(q), len(pairs)), dtype=bool) if distances else sphere_prune(cell, segs, poses)
    )
    boxes = [coal.Box(*(e[3:] - e[:3])) for e in ext]
    creq, dreq = coal.CollisionRequest(), coal.DistanceRequest()
    n = segs.shape[0]
    hit = np.zeros(n, dtype=bool)
    dmin = np.full(n, np.inf) if distances else None
    for i in range(n):
        objs: dict[int, tuple] = {}

        def obj(k: int, i: int = i, objs: dict = objs):
            if k not in objs:
                if k < nl:
                    cap = coal.Capsule(float(radii[k]), float(flen[i, k]))
                    objs[k] = (cap, coal.Transform3s(frot[i, k], fc[i, k]))
                else:
                    e = ext[k - nl]
                    rot, t = poses[i, k - nl, :, :3], poses[i, k - nl, :, 3]
                    tf = coal.Transform3s(rot, rot @ (0.5 * (e[:3] + e[3:])) + t)
                    objs[k] = (boxes[k - nl], tf)
            return objs[k]

        for p in np.flatnonzero(maybe[i]):
            (sa, ta), (sb, tb) = obj(int(pairs[p, 0])), obj(int(pairs[p, 1]))
            if distances:
                d = coal.distance(sa, ta, sb, tb, dreq, coal.DistanceResult())
                dmin[i] = min(dmin[i], d)  # type: ignore[index]
                hit[i] |= d <= 0.0
            elif coal.collide(sa, ta, sb, tb, creq, coal.CollisionResult()):
                hit[i] = True
                break
    return hit, dmin


def random_poses(cell, n: int, seed: int) -> np.ndarray:
    """n joint vectors uniform in the cell's joint ranges (N, dof) [SI]."""
    rng = np.random.default_rng(seed)
    lo = np.array([j.lower for j in cell.joints])
    hi = np.array([j.upper for j in cell.joints])
    return lo + (hi - lo) * rng.random((n, len(lo)))
