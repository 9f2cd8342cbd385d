"""Slow, obvious reference implementations for the kinematics tests.

Written from the paper and from first principles, in plain numpy / Python: nothing here
calls the kernels of :mod:`kinematics` (only constants such as the model's pair list are
read). Every function is vectorised over a leading axis N unless its name ends in ``_mp``
(scalar, mpmath) or ``_one`` (one configuration, Python loops).

* Segments: the convex quadratic |P(s) - Q(t)|² over [0, 1]² (interior stationary point
  if it is inside, else the four edge minima = point-to-segment distances of the four
  endpoints); the same in mpmath; dense sampling with a Lipschitz bound.
* Segment–box: dense sampling refined by ternary search on the convex distance, and an
  exact piece-by-piece minimisation of the convex piecewise quadratic.
* Tripod: M_2_1 = Ry(θ)·Rx(ψ)·Rz(α) as matrix products, α = arctan(sinψ sinθ /
  (cosψ + cosθ)) (printed branch, complex-safe for complex-step differentiation) or its
  atan2 branch (continuous past |ψ|, |θ| = 90°), eqs (2)-(3) for O, 4×4 homogeneous
  matrices of eqs (6) and (18), legs as 3-D distances |E_i - D_i| (eq. 9).
* Serial arm: eqs (54)-(55) as printed (sums of cosines/sines of partial angle sums).
* Interference: every pair of a :class:`kinematics.model.CellModel`, naive distances.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np

SQRT3 = math.sqrt(3.0)

# ----------------------------------------------------------------------------------------
# segments


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def point_segment(p, a, b):
    """Distance from points p to segments ab (arrays (N, 3), any real dtype): (d, t)."""
    d = b - a
    dd = _dot(d, d)
    num = _dot(p - a, d)
    safe = np.where(dd > 0, dd, 1)
    t = np.where(dd > 0, np.clip(num / safe, 0, 1), 0)
    foot = a + t[:, None] * d
    return np.sqrt(_dot(p - foot, p - foot)), t


def segment_segment(p0, p1, q0, q1):
    """Minimum distance between segments p0p1 and q0q1 (arrays (N, 3)): (d, s, t).

    Candidates: the interior stationary point of |r + s·d1 - t·d2|² (if the 2×2 system
    is regular and the solution lies in [0, 1]²), and the minima over the four edges
    s = 0, s = 1, t = 0, t = 1 (point-to-segment distances). The smallest wins.
    """
    p0, p1, q0, q1 = (np.asarray(v) for v in (p0, p1, q0, q1))
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    b = _dot(d1, d2)
    c = _dot(d1, r)
    f = _dot(d2, r)
    den = a * e - b * b
    ok = den > 0
    safe = np.where(ok, den, 1)
    s_i = (b * f - c * e) / safe
    t_i = (a * f - b * c) / safe
    inside = ok & (s_i >= 0) & (s_i <= 1) & (t_i >= 0) & (t_i <= 1)
    s_i = np.where(inside, s_i, 0)
    t_i = np.where(inside, t_i, 0)
    w = r + s_i[:, None] * d1 - t_i[:, None] * d2
    d_i = np.where(inside, np.sqrt(_dot(w, w)), np.inf)
    one = np.ones_like(a)
    zero = np.zeros_like(a)
    d_a, t_a = point_segment(p0, q0, q1)  # s = 0
    d_b, t_b = point_segment(p1, q0, q1)  # s = 1
    d_c, s_c = point_segment(q0, p0, p1)  # t = 0
    d_d, s_d = point_segment(q1, p0, p1)  # t = 1
    ds = np.stack([d_i, d_a, d_b, d_c, d_d])
    ss = np.stack([s_i, zero, one, s_c, s_d])
    ts = np.stack([t_i, t_a, t_b, zero, one])
    k = np.argmin(ds, axis=0)
    idx = np.arange(ds.shape[1])
    return ds[k, idx], ss[k, idx], ts[k, idx]


def segment_segment_mp(p0, p1, q0, q1, dps: int = 80):
    """The same minimisation in mpmath at ``dps`` digits for one pair (3-sequences of
    floats, taken exactly). Returns the distance as an mpf."""
    with mpmath.workdps(dps):
        P0, P1, Q0, Q1 = ([mpmath.mpf(float(x)) for x in v] for v in (p0, p1, q0, q1))

        def sub(u, v):
            return [u[k] - v[k] for k in range(3)]

        def dot(u, v):
            return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

        def pseg(p, a, b):
            d = sub(b, a)
            dd = dot(d, d)
            t = min(max(dot(sub(p, a), d) / dd, 0), 1) if dd > 0 else mpmath.mpf(0)
            w = [p[k] - a[k] - t * d[k] for k in range(3)]
            return mpmath.sqrt(dot(w, w))

        d1, d2, r = sub(P1, P0), sub(Q1, Q0), sub(P0, Q0)
        a, e, b, c, f = dot(d1, d1), dot(d2, d2), dot(d1, d2), dot(d1, r), dot(d2, r)
        cands = [pseg(P0, Q0, Q1), pseg(P1, Q0, Q1), pseg(Q0, P0, P1), pseg(Q1, P0, P1)]
        den = a * e - b * b
        if den > 0:
            s = (b * f - c * e) / den
            t = (a * f - b * c) / den
            if 0 <= s <= 1 and 0 <= t <= 1:
                w = [r[k] + s * d1[k] - t * d2[k] for k in range(3)]
                cands.append(mpmath.sqrt(dot(w, w)))
        return min(cands)


def segment_segment_sampled(p0, p1, q0, q1, n: int = 257):
    """Dense sampling: min over n equally spaced s of the exact distance from P(s) to the
    segment Q. Returns (upper, slack): the true minimum lies in [upper - slack, upper]
    (the distance to Q is |d1|-Lipschitz in s)."""
    d1 = p1 - p0
    best = np.full(p0.shape[0], np.inf)
    for s in np.linspace(0.0, 1.0, n):
        d, _ = point_segment(p0 + s * d1, q0, q1)
        best = np.minimum(best, d)
    return best, np.sqrt(_dot(d1, d1)) * 0.5 / (n - 1)


# ----------------------------------------------------------------------------------------
# segment–box


def point_box(p, lo, hi):
    """Distance from points p (N, 3) to boxes [lo, hi] (N, 3)."""
    g = p - np.clip(p, lo, hi)
    return np.sqrt(_dot(g, g))


def segment_box_ternary(p0, p1, lo, hi, samples: int = 65, iters: int = 110):
    """Segment–box distance by dense sampling, then ternary search on the convex function
    t -> dist(p0 + t·(p1 - p0), box) inside the bracket of the best sample: (d, t)."""
    d = p1 - p0
    ts = np.linspace(0.0, 1.0, samples)
    vals = np.stack([point_box(p0 + t * d, lo, hi) for t in ts])
    j = np.argmin(vals, axis=0)
    a = ts[np.maximum(j - 1, 0)]
    b = ts[np.minimum(j + 1, samples - 1)]
    for _ in range(iters):
        m1 = a + (b - a) / 3
        m2 = b - (b - a) / 3
        f1 = point_box(p0 + m1[:, None] * d, lo, hi)
        f2 = point_box(p0 + m2[:, None] * d, lo, hi)
        left = f1 <= f2  # the minimum lies in [a, m2]
        b = np.where(left, m2, b)
        a = np.where(left, a, m1)
    cand = np.stack([a, b, 0.5 * (a + b), ts[j]])
    dist = np.stack([point_box(p0 + c[:, None] * d, lo, hi) for c in cand])
    k = np.argmin(dist, axis=0)
    idx = np.arange(p0.shape[0])
    return dist[k, idx], cand[k, idx]


def segment_box_pieces(p0, p1, lo, hi):
    """Exact segment–box distance: dist² is convex piecewise quadratic in t, its pieces cut
    where a coordinate crosses a slab face. Every piece is minimised in closed form
    (active axes read at the piece's midpoint) and the smallest true distance among these
    minimisers and all cut points is returned: (d, t)."""
    n = p0.shape[0]
    d = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cuts = np.concatenate([(lo - p0) / d, (hi - p0) / d], axis=1)
    cuts = np.where(np.isfinite(cuts), np.clip(cuts, 0.0, 1.0), 0.0)
    ts = np.sort(np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), cuts], axis=1), axis=1)
    cands = [ts[:, k] for k in range(ts.shape[1])]
    for k in range(ts.shape[1] - 1):
        ta, tb = ts[:, k], ts[:, k + 1]
        x = p0 + (0.5 * (ta + tb))[:, None] * d
        target = np.where(x < lo, lo, np.where(x > hi, hi, np.nan))
        active = ~np.isnan(target)
        num = -np.sum(np.where(active, (p0 - np.nan_to_num(target)) * d, 0.0), axis=1)
        den = np.sum(np.where(active, d * d, 0.0), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            tstar = np.where(den > 0, num / den, 0.5 * (ta + tb))
        cands.append(np.clip(tstar, ta, tb))
    cand = np.stack(cands)
    dist = np.stack([point_box(p0 + c[:, None] * d, lo, hi) for c in cand])
    j = np.argmin(dist, axis=0)
    idx = np.arange(n)
    return dist[j, idx], cand[j, idx]


# ----------------------------------------------------------------------------------------
# tripod (paper Section 3)


def _stack_mat(rows):
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return _stack_mat([[o, z, z], [z, c, -s], [z, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return _stack_mat([[c, z, s], [z, o, z], [-s, z, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return _stack_mat([[c, -s, z], [s, c, z], [z, z, o]])


def alpha(psi, theta, branch: str = "atan"):
    """Eq. (1). ``atan``: as printed (valid for |ψ|, |θ| < 90°, complex-safe);
    ``atan2``: the branch continuous across cosψ + cosθ = 0 (real only)."""
    u = np.sin(psi) * np.sin(theta)
    v = np.cos(psi) + np.cos(theta)
    if branch == "atan":
        return np.arctan(u / v)
    if branch == "atan2":
        return np.arctan2(u, v)
    raise ValueError(branch)


def homogeneous(rot, t):
    """4×4 matrices (N, 4, 4) from rotations (N, 3, 3) and translations (N, 3)."""
    n = rot.shape[0]
    m = np.zeros((n, 4, 4), dtype=np.result_type(rot, t))
    m[:, :3, :3] = rot
    m[:, :3, 3] = t
    m[:, 3, 3] = 1
    return m


def m_2_1(z, psi, theta, r, branch: str = "atan"):
    """Eq. (6): the 4×4 transform frame 2 -> frame 1, with x1, y1 from eqs (2)-(3)."""
    z, psi, theta = np.broadcast_arrays(*(np.atleast_1d(v) for v in (z, psi, theta)))
    a = alpha(psi, theta, branch)
    rot = rot_y(theta) @ rot_x(psi) @ rot_z(a)
    ct, st, cp, sp, ca, sa = (
        np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi), np.cos(a), np.sin(a)
    )  # fmt: skip
    x1 = r / 2 * (ct * ca + sp * st * sa - cp * ca)  # eq. (2)
    y1 = -r * cp * sa  # eq. (3)
    return homogeneous(rot, np.stack([x1, y1, z + 0 * x1], axis=-1))


def m_1_0(phi, x0=0.0, y0=0.0):
    """Eq. (18): the 4×4 transform frame 1 -> frame 0, (N, 4, 4)."""
    phi = np.atleast_1d(np.asarray(phi, dtype=np.float64))
    c, s = np.cos(phi), np.sin(phi)
    o, z = np.ones_like(c), np.zeros_like(c)
    return _stack_mat([[c, z, -s, x0 * c], [z, o, z, y0 + z], [s, z, c, s * x0], [z, z, z, o]])


def apply(m, pts):
    """Homogeneous transform of points: m (N, 4, 4), pts (N, K, 3) -> (N, K, 3)."""
    h = np.concatenate([pts, np.ones(pts.shape[:-1] + (1,), dtype=pts.dtype)], axis=-1)
    return np.einsum("nij,nkj->nki", m, h)[..., :3]


def tripod_frame1(z, psi, theta, r, R, h, branch: str = "atan"):
    """(N, 8, 3) points D1 D2 D3 E1 E2 E3 O O' in frame 1: D_i from eq. (13), E_i, O, O'
    as M_2_1 times their frame-2 coordinates (eqs 4-5, 10-12)."""
    m = m_2_1(z, psi, theta, r, branch)
    n = m.shape[0]
    c = np.cos(np.arange(3) * 2 * np.pi / 3)
    s = np.sin(np.arange(3) * 2 * np.pi / 3)
    s[0] = 0.0
    e2 = np.array([[r * c[i], r * s[i], 0.0] for i in range(3)] + [[0, 0, 0], [0, 0, h]])
    e1 = apply(m, np.broadcast_to(e2.astype(m.dtype), (n, 5, 3)))
    d = np.array([[R, 0, 0], [-0.5 * R, 0.5 * SQRT3 * R, 0], [-0.5 * R, -0.5 * SQRT3 * R, 0]])
    d1 = np.broadcast_to(d.astype(m.dtype), (n, 3, 3))
    return np.concatenate([d1, e1], axis=1)


def tripod_frame0(z, psi, theta, phi, r, R, h, x0=0.0, y0=0.0, branch: str = "atan2"):
    """Frame-0 points (N, 8, 3): eq. (18) applied to :func:`tripod_frame1`."""
    p1 = tripod_frame1(z, psi, theta, r, R, h, branch)
    return apply(m_1_0(phi, x0, y0), p1)


def legs(z, psi, theta, r, R, branch: str = "atan"):
    """Leg lengths (N, 3), eq. (9): |E_i - D_i| in 3-D (complex-safe: no abs)."""
    p = tripod_frame1(z, psi, theta, r, R, 0.0, branch)
    w = p[:, 3:6] - p[:, 0:3]
    return np.sqrt(np.sum(w * w, axis=-1))


def jacobian_complex_step(z, psi, theta, r, R, step: float = 1e-30):
    """∂l_i/∂(z, θ, ψ) (N, 3, 3) by complex-step differentiation of :func:`legs`
    (printed α, so |ψ|, |θ| < 90°). Columns in the order z, θ, ψ."""
    z, psi, theta = (np.asarray(v, dtype=np.complex128) for v in (z, psi, theta))
    cols = []
    for k in range(3):
        dz, dt, dp = ((1j * step if j == k else 0.0) for j in range(3))
        cols.append(legs(z + dz, psi + dp, theta + dt, r, R).imag / step)
    return np.stack(cols, axis=-1)


_FD8 = ((1, 4 / 5), (2, -1 / 5), (3, 4 / 105), (4, -1 / 280))  # 8th-order central weights


def jacobian_fd(z, psi, theta, r, R, step: float = 2e-3):
    """∂l_i/∂(z, θ, ψ) (N, 3, 3) by 8th-order central finite differences of :func:`legs`
    with the atan2 branch of α (valid past 90°). Columns z, θ, ψ."""
    z, psi, theta = (np.asarray(v, dtype=np.float64) for v in (z, psi, theta))
    cols = []
    for k in range(3):
        acc = 0.0
        for j, w in _FD8:
            hz, ht, hp = ((j * step if i == k else 0.0) for i in range(3))
            plus = legs(z + hz, psi + hp, theta + ht, r, R, "atan2")
            minus = legs(z - hz, psi - hp, theta - ht, r, R, "atan2")
            acc = acc + w * (plus - minus)
        cols.append(acc / step)
    return np.stack(cols, axis=-1)


def joint_angle_cosines(z, psi, theta, r, R, branch: str = "atan2"):
    """cos β_i^(j) (N, 3, 3), eqs (30)-(32) as printed but with the denominators √3·r·l_i
    and r·l_i (platform edge and radius); [i, 0] uses E_{i+1}, [i, 1] O, [i, 2] E_{i+2}."""
    p = tripod_frame1(z, psi, theta, r, R, 0.0, branch)
    d, e, o = p[:, 0:3], p[:, 3:6], p[:, 6]
    out = np.empty(d.shape[:2] + (3,))
    for i in range(3):
        leg = d[:, i] - e[:, i]
        li = np.sqrt(_dot(leg, leg))
        out[:, i, 0] = _dot(leg, e[:, (i + 1) % 3] - e[:, i]) / (SQRT3 * r * li)
        out[:, i, 1] = _dot(leg, o - e[:, i]) / (r * li)
        out[:, i, 2] = _dot(leg, e[:, (i + 2) % 3] - e[:, i]) / (SQRT3 * r * li)
    return out


def joint_angles(z, psi, theta, r, R, branch: str = "atan2"):
    """β_i^(j) [rad] (N, 3, 3) = arccos of :func:`joint_angle_cosines` (clipped to [-1, 1])."""
    return np.arccos(np.clip(joint_angle_cosines(z, psi, theta, r, R, branch), -1.0, 1.0))


# ----------------------------------------------------------------------------------------
# serial arm (paper Section 7)


def serial_planar(t1, t2, t3, s):
    """(N, 4, 2) planar points A', B', C', G: eqs (54)-(55) for k = 0..3 links, i.e.
    f1 = Σ_i s_i cos(Σ_{j≤i} θ_j), f2 = Σ_i s_i sin(Σ_{j≤i} θ_j)."""
    th = np.stack([np.atleast_1d(t1), np.atleast_1d(t2), np.atleast_1d(t3)], axis=-1)
    n = th.shape[0]
    out = np.zeros((n, 4, 2))
    for k in range(1, 4):
        for i in range(k):
            ang = np.sum(th[:, : i + 1], axis=1)
            out[:, k, 0] += s[i] * np.cos(ang)
            out[:, k, 1] += s[i] * np.sin(ang)
    return out


def serial_frame0(q, s, base_height, plane_offset=0.0, lambda_sign=1.0):
    """(N, 4, 3) serial joint points in frame 0 for configurations q (N, 10): A' at
    (x_s, y_s, base_height), planar x along u = (cos a, sin a, 0) with
    a = lambda_sign·λ + plane_offset, planar y along Z0."""
    q = np.atleast_2d(q)
    f = serial_planar(q[:, 4], q[:, 5], q[:, 6], s)
    a = lambda_sign * q[:, 9] + plane_offset
    u = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)
    base = np.stack([q[:, 7], q[:, 8], np.full_like(a, base_height)], axis=-1)
    return base[:, None, :] + f[:, :, :1] * u[:, None, :] + f[:, :, 1:] * np.array([0, 0, 1.0])


# ----------------------------------------------------------------------------------------
# interference (paper Sections 4 and 8)

# endpoints of the 13 links in the 12-point table D1 D2 D3 E1 E2 E3 O O' A' B' C' G
LINK_POINTS = (
    (0, 3), (1, 4), (2, 5),
    (3, 4), (4, 5), (5, 3),
    (0, 1), (1, 2), (2, 0),
    (6, 7),
    (8, 9), (9, 10), (10, 11),
)  # fmt: skip


def cell_points(scene, q):
    """All 12 joint points of configurations q (N, 10): (frame 1, frame 0), each (N, 12, 3)."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    tp, ss = scene.tripod, scene.serial
    t1 = tripod_frame1(
        q[:, 0], q[:, 1], q[:, 2], tp.platform_radius, tp.base_radius, tp.tool_offset, "atan2"
    )
    m10 = m_1_0(q[:, 3], tp.base_offset_x, tp.base_offset_y)
    s0 = serial_frame0(q, ss.link_lengths, ss.base_height, ss.plane_offset, ss.lambda_sign)
    s1 = apply(np.linalg.inv(m10), s0)
    p1 = np.concatenate([t1, s1], axis=1)
    p0 = np.concatenate([apply(m10, t1), s0], axis=1)
    return p1, p0


def interference_batch(model, q):
    """Clearance (N, P) [m] of every pair of ``model`` (segment distance minus radii; for a
    box the segment–box distance minus the link radius), loops over pairs only."""
    scene = model.scene
    p1, p0 = cell_points(scene, q)
    n = p1.shape[0]
    tlo, thi = (np.broadcast_to(np.array(v), (n, 3)) for v in scene.turntable.box_frame1())
    n_links = len(LINK_POINTS)
    out = np.empty((n, model.n_pairs))
    for p, (a, b) in enumerate(model.pairs):
        ia, ja = LINK_POINTS[a]
        if b < n_links:  # capsule pair, in frame 0
            ib, jb = LINK_POINTS[b]
            d, _, _ = segment_segment(p0[:, ia], p0[:, ja], p0[:, ib], p0[:, jb])
            out[:, p] = d - model.radii[a] - model.radii[b]
        elif b == n_links:  # the turntable, axis-aligned in frame 1
            d, _ = segment_box_pieces(p1[:, ia], p1[:, ja], tlo, thi)
            out[:, p] = d - model.radii[a]
        else:  # an obstacle, axis-aligned in frame 0
            box = scene.obstacles[b - n_links - 1]
            lo, hi = (np.broadcast_to(np.array(v), (n, 3)) for v in (box.lo, box.hi))
            d, _ = segment_box_pieces(p0[:, ia], p0[:, ja], lo, hi)
            out[:, p] = d - model.radii[a]
    return out


def interference_one(model, q):
    """Clearances (P,) of one configuration q (10,), one pair at a time (Python loop)."""
    q = np.asarray(q, dtype=np.float64).reshape(1, -1)
    scene = model.scene
    p1, p0 = cell_points(scene, q)
    n_links = len(LINK_POINTS)
    out = []
    for a, b in model.pairs:
        ia, ja = LINK_POINTS[a]
        seg = (p0[:, ia], p0[:, ja])
        if b < n_links:
            ib, jb = LINK_POINTS[b]
            d = segment_segment(*seg, p0[:, ib], p0[:, jb])[0][0]
            out.append(d - model.radii[a] - model.radii[b])
            continue
        if b == n_links:
            lo, hi = scene.turntable.box_frame1()
            seg = (p1[:, ia], p1[:, ja])
        else:
            box = scene.obstacles[b - n_links - 1]
            lo, hi = box.lo, box.hi
        d = segment_box_ternary(*seg, np.array([lo]), np.array([hi]))[0][0]
        out.append(d - model.radii[a])
    return np.array(out)
