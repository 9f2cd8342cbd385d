"""Tests of ``kinematics.segments``: segment–segment and segment–box distances.

References (``tests/naive.py``): the convex quadratic over [0, 1]² (interior point or
the four edge minima) in float64 and in 80-digit mpmath, dense sampling with a Lipschitz
bound, and for boxes dense sampling + ternary search and an exact piece-by-piece
minimisation. The default run checks well over 10⁶ segment pairs (vectorised) and
7·10⁵ segment–box cases.

Accuracy (metres inside; 1e-12 m = 1e-9 mm): ≤ 1e-12 m on every family except the
deliberately nasty ones, which are bounded separately; nearly parallel segments whose
lines pass ≥ 1 mm apart (the collision-relevant case) stay ≤ 1e-12 m at every angle.
* nearly parallel segments that (almost) cross, distance < 1 µm: the closest points are
  ill-conditioned; error ≤ |d|·γ (worst at the parallel threshold γ ≈ 1e-7 rad:
  ~1e-7 m = 1e-4 mm measured), falling to ~1e-13 m for γ ≥ 1e-3 rad;
* huge coordinates (10³-10⁶ m): error relative to the coordinates ≤ 2e-15 (generic),
  ≤ 1e-12 (crossings at small angles, as at 1 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.segments import segment_box_distances, segment_distances

try:
    import naive
except ImportError:  # tests/ made a package
    from tests import naive

TOL = 1e-12  # m (= 1e-9 mm)
SEED = 20210528


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _perp(rng, u):
    w = _unit(rng, len(u))
    w -= np.sum(w * u, axis=1, keepdims=True) * u
    return w / np.linalg.norm(w, axis=1, keepdims=True)


def _col(rng, n, lo, hi):
    return rng.uniform(lo, hi, (n, 1))


def generic(rng, n, scale=1.0):
    """Independent uniform endpoints in [-scale, scale]³."""
    return tuple(rng.uniform(-scale, scale, (n, 3)) for _ in range(4))


def cell_like(rng, n):
    """Link-sized segments (3 mm - 1 m) whose distance is mostly 0-100 mm."""
    x = rng.uniform(-1, 1, (n, 3))
    u, v = _unit(rng, n), _unit(rng, n)
    off = _unit(rng, n) * _col(rng, n, 0, 0.1)
    a, b = _col(rng, n, 0.003, 1), _col(rng, n, 0.003, 1)
    s, t = _col(rng, n, -1.2, 0.2), _col(rng, n, -1.2, 0.2)
    p0 = x + s * a * u
    q0 = x + off + t * b * v
    return p0, p0 + a * u, q0, q0 + b * v


def degenerate(rng, n):
    """Zero-length segments (P a point, Q a point, both points), axis-parallel segments,
    parallel, anti-parallel, collinear overlapping, collinear disjoint, exact crossings."""
    k = n // 9
    out = []
    p0, p1, q0, q1 = generic(rng, k)
    out.append((p0, p0.copy(), q0, q1))  # P is a point
    out.append((p0, p1, q1.copy(), q1))  # Q is a point
    out.append((p0, p0.copy(), q0, q0.copy()))  # both points
    # axis-parallel: every segment along a coordinate axis
    ax = np.eye(3)[rng.integers(0, 3, k)]
    bx = np.eye(3)[rng.integers(0, 3, k)]
    out.append((p0, p0 + ax * _col(rng, k, -1, 1), q0, q0 + bx * _col(rng, k, -1, 1)))
    # parallel / anti-parallel, offset sideways and along
    u = _unit(rng, k)
    w = _perp(rng, u) * _col(rng, k, 0, 0.1)
    a, c = _col(rng, k, 0.01, 1), _col(rng, k, -1.5, 1.5)
    b = _col(rng, k, 0.01, 1)
    out.append((p0, p0 + a * u, p0 + w + c * u, p0 + w + (c + b) * u))
    out.append((p0, p0 + a * u, p0 + w + (c + b) * u, p0 + w + c * u))
    # collinear: overlapping (c in [0, a]) and disjoint (c > a)
    out.append((p0, p0 + a * u, p0 + c * a * u, p0 + (c * a + b) * u))
    out.append((p0, p0 + a * u, p0 + (a + b + 1e-3) * u, p0 + (2 * a + b) * u))
    # crossing: both segments through a common point X (distance 0 up to rounding), at
    # angles above 0.01 rad (near-parallel crossings are the nasty family, tested apart)
    v = _unit(rng, k)
    near = np.abs(np.sum(u * v, axis=1)) > math.cos(0.01)
    v[near] = _perp(rng, u[near])
    out.append((p0 - a * u, p0 + b * u, p0 - b * v, p0 + a * v))
    return tuple(np.concatenate([o[i] for o in out]) for i in range(4))


def nearly_parallel(rng, n, angle, gap):
    """Segments at angle ``angle`` [rad] whose supporting lines pass ``gap`` [m] apart
    near a common point X (gap 0: they cross), with overlapping or disjoint spans."""
    u = _unit(rng, n)
    v = np.cos(angle) * u + np.sin(angle) * _perp(rng, u)
    x = rng.uniform(-1, 1, (n, 3))
    off = _perp(rng, u) * gap
    a, b = _col(rng, n, 0.1, 1), _col(rng, n, 0.1, 1)
    c = _col(rng, n, -1.5, 1.5)
    d = c + _col(rng, n, 0.1, 1)
    return x - a * u, x + b * u, x + off + c * v, x + off + d * v


def _errors_vs_mp(p0, p1, q0, q1, idx):
    d, _, _ = segment_distances(p0[idx], p1[idx], q0[idx], q1[idx])
    ref = np.array([float(naive.segment_segment_mp(p0[i], p1[i], q0[i], q1[i])) for i in idx])
    return np.abs(d - ref)


def _assert_close_to_naive(p0, p1, q0, q1, tol=TOL, max_suspects=400):
    """Kernel vs the float64 naive; the few cases where they differ by more than tol (the
    float64 naive itself is ill-conditioned for nearly parallel segments) are settled by
    mpmath. Returns the worst error against the best available reference."""
    d, _, _ = segment_distances(p0, p1, q0, q1)
    dn, _, _ = naive.segment_segment(p0, p1, q0, q1)
    err = np.abs(d - dn)
    suspects = np.flatnonzero(err > tol)
    assert len(suspects) <= max_suspects, f"{len(suspects)} cases differ by > {tol} m"
    if len(suspects):
        emp = _errors_vs_mp(p0, p1, q0, q1, suspects)
        assert emp.max() <= tol, f"worst {emp.max():.3g} m at {suspects[np.argmax(emp)]}"
        err[suspects] = emp
    return err.max()


# ----------------------------------------------------------------------------------------
# segment–segment against the references


def test_generic_against_naive_1e6():
    rng = np.random.default_rng(SEED)
    worst = 0.0
    for _ in range(2):
        worst = max(worst, _assert_close_to_naive(*generic(rng, 400_000)))
    worst = max(worst, _assert_close_to_naive(*cell_like(rng, 300_000)))
    assert worst <= TOL


def test_degenerate_against_naive():
    rng = np.random.default_rng(SEED + 1)
    p0, p1, q0, q1 = degenerate(rng, 180_000)
    _assert_close_to_naive(p0, p1, q0, q1)
    # the exact crossings (last ninth) have distance 0 up to the rounding of the endpoints
    k = len(p0) // 9
    d, _, _ = segment_distances(p0[-k:], p1[-k:], q0[-k:], q1[-k:])
    assert d.max() <= TOL


def test_degenerate_exact_values():
    """Hand-made cases with known answers (metres)."""
    o = np.zeros(3)
    x, y, z = np.eye(3)
    cases = [
        # (p0, p1, q0, q1, distance)
        (o, x, o + y, x + y, 1.0),  # parallel, overlapping
        (o, x, x + y, o + y, 1.0),  # anti-parallel
        (o, x, 2 * x, 3 * x, 1.0),  # collinear, disjoint
        (o, 2 * x, x, 3 * x, 0.0),  # collinear, overlapping
        (o, x, 3 * x + 4 * y, 3 * x + 4 * y, np.hypot(2, 4)),  # Q a point
        (o, o, 3 * z, 3 * z, 3.0),  # both points
        (o, o, o, o, 0.0),
        (-x, x, -y + z, y + z, 1.0),  # skew, crossing in projection
        (-x, x, -y, y, 0.0),  # crossing
        (o, x, 0.5 * x + y, 0.5 * x + 5 * y, 1.0),  # T, closest at an endpoint of Q
        (o, x, 2 * x + y, 3 * x + 2 * y, np.sqrt(2.0)),  # endpoint to endpoint
    ]
    for p0, p1, q0, q1, want in cases:
        d, s, t = segment_distances(p0, p1, q0, q1)
        assert abs(d[0] - want) <= 1e-15, (p0, p1, q0, q1, d[0], want)
        assert 0.0 <= s[0] <= 1.0 and 0.0 <= t[0] <= 1.0


def test_against_dense_sampling():
    """min over 257 samples of P against the exact distance to Q: the kernel's distance
    lies in [sampled - Lipschitz slack, sampled] (up to rounding)."""
    rng = np.random.default_rng(SEED + 2)
    parts = [generic(rng, 20_000), cell_like(rng, 20_000), degenerate(rng, 18_000)]
    p0, p1, q0, q1 = (np.concatenate([c[i] for c in parts]) for i in range(4))
    d, _, _ = segment_distances(p0, p1, q0, q1)
    upper, slack = naive.segment_segment_sampled(p0, p1, q0, q1)
    assert np.all(d <= upper + TOL)
    assert np.all(d >= upper - slack - TOL)


@pytest.mark.parametrize("angle", [1e-3, 1e-5, 1e-7, 1e-8, 1e-9, 1e-10, 1e-12])
def test_nearly_parallel_at_collision_distances(angle):
    """Lines 1 mm and 30 mm apart (the collision threshold): ≤ 1e-9 mm at every angle,
    against mpmath. (Before the parallel branch chose its end from the numerator's sign,
    this was ~1e-4 mm at 1e-7 rad.)"""
    rng = np.random.default_rng(SEED + 3)
    for gap in (1e-3, 0.03):
        p0, p1, q0, q1 = nearly_parallel(rng, 300, angle, gap)
        assert _errors_vs_mp(p0, p1, q0, q1, np.arange(300)).max() <= TOL
        _assert_close_to_naive(*nearly_parallel(rng, 20_000, angle, gap), max_suspects=20_000)


# (angle [rad], gap [m]) -> bound [m] for the nasty near-crossings; measured worst
# values are ~3x smaller (e.g. 7.7e-8 m at 1e-7 rad, gap 0)
NASTY = {
    (1e-3, 0.0): 2e-12,
    (1e-5, 0.0): 2e-10,
    (1e-7, 0.0): 2.5e-7,
    (1e-8, 0.0): 3e-8,
    (1e-10, 0.0): 3e-10,
    (1e-12, 0.0): 3e-12,
    (1e-7, 1e-6): 2e-8,
    (1e-10, 1e-6): 3e-10,
}


@pytest.mark.parametrize(("angle", "gap"), sorted(NASTY))
def test_nearly_parallel_near_crossing_bounded(angle, gap):
    rng = np.random.default_rng(SEED + 4)
    p0, p1, q0, q1 = nearly_parallel(rng, 250, angle, gap)
    err = _errors_vs_mp(p0, p1, q0, q1, np.arange(250))
    assert err.max() <= NASTY[(angle, gap)]
    # never more than |d1|·γ + rounding: the error is first order in the angle at most
    assert np.all(err <= 2.0 * np.linalg.norm(p1 - p0, axis=1) * angle + 2 * TOL)


@pytest.mark.parametrize("scale", [1e-9, 1e-6, 1e-3, 1e3, 1e6])
def test_tiny_and_huge_coordinates(scale):
    """Scaled copies of the generic and degenerate families: the error scales with the
    coordinates (relative 2e-15 generic, 1e-12 for the degenerate family)."""
    rng = np.random.default_rng(SEED + 5)
    parts = [generic(rng, 30_000), degenerate(rng, 27_000)]
    _assert_close_to_naive(*(v * scale for v in parts[0]), tol=2e-15 * scale)
    # the degenerate family holds crossings at small random angles: error ~ eps·scale/γ
    _assert_close_to_naive(*(v * scale for v in parts[1]), tol=TOL * scale)
    # an offset of the whole (1 m) scene by ~scale: the distance changes by ~ulp(offset)
    shift = np.array([1.0, -2.0, 3.0]) * scale
    d0, _, _ = segment_distances(*parts[0])
    d1, _, _ = segment_distances(*(v + shift for v in parts[0]))
    assert np.abs(d1 - d0).max() <= 8e-16 * (1 + 4 * scale)


# ----------------------------------------------------------------------------------------
# segment–segment invariants


def test_invariants_1e6():
    rng = np.random.default_rng(SEED + 6)
    parts = [generic(rng, 300_000), cell_like(rng, 300_000), degenerate(rng, 90_000)]
    p0, p1, q0, q1 = (np.concatenate([c[i] for c in parts]) for i in range(4))
    d, s, t = segment_distances(p0, p1, q0, q1)
    assert np.all((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))
    # the returned parameters reproduce the distance
    w = p0 + s[:, None] * (p1 - p0) - q0 - t[:, None] * (q1 - q0)
    assert np.abs(np.linalg.norm(w, axis=1) - d).max() <= 1e-15 * 8
    # symmetric in the two segments and in the order of each segment's endpoints
    for args in ((q0, q1, p0, p1), (p1, p0, q0, q1), (p0, p1, q1, q0), (q1, q0, p1, p0)):
        d2, _, _ = segment_distances(*args)
        assert np.abs(d2 - d).max() <= TOL
    # never above any endpoint-to-endpoint distance
    for a in (p0, p1):
        for b in (q0, q1):
            assert np.all(d <= np.linalg.norm(a - b, axis=1) + 1e-15)
    # rigid motions do not change it
    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    shift = rng.uniform(-1, 1, 3)
    d3, _, _ = segment_distances(*(v @ rot.T + shift for v in (p0, p1, q0, q1)))
    assert np.abs(d3 - d).max() <= 1e-14


def test_crossing_segments_have_zero_distance():
    """Segments through a common point that is exactly representable (integer grid)."""
    rng = np.random.default_rng(SEED + 7)
    n = 100_000
    x = rng.integers(-8, 8, (n, 3)).astype(float)
    u = rng.integers(-4, 5, (n, 3)).astype(float)
    v = rng.integers(-4, 5, (n, 3)).astype(float)
    a, b = rng.integers(1, 4, (2, n, 1)).astype(float)
    d, s, t = segment_distances(x - a * u, x + b * u, x - b * v, x + a * v)
    assert d.max() <= 1e-14


def test_validation():
    with pytest.raises(ValueError, match="p0"):
        segment_distances(np.zeros((2, 2)), np.zeros((2, 3)), np.zeros((2, 3)), np.ones((2, 3)))
    with pytest.raises(ValueError, match="q1"):
        segment_distances(np.zeros(3), np.ones(3), np.zeros(3), [np.nan, 0, 0])


_coord = st.floats(-10, 10, allow_nan=False, allow_subnormal=False)
_point = st.tuples(_coord, _coord, _coord)


@settings(max_examples=400, deadline=None)
@given(_point, _point, _point, _point)
def test_hypothesis_segment_segment(p0, p1, q0, q1):
    p0, p1, q0, q1 = (np.array([v]) for v in (p0, p1, q0, q1))
    d, s, t = segment_distances(p0, p1, q0, q1)
    ref = float(naive.segment_segment_mp(p0[0], p1[0], q0[0], q1[0]))
    scale = max(1.0, *(np.abs(v).max() for v in (p0, p1, q0, q1)))
    # hypothesis likes near-degenerate inputs: allow the documented bounds for nearly
    # parallel segments (parallel branch below sin²γ = 1e-14: ≤ |d|·γ, and second order
    # in γ away from a crossing; above it the crossing point cancels like eps/γ)
    gamma = _angle(p1[0] - p0[0], q1[0] - q0[0])
    sin2 = math.sin(gamma) ** 2
    length = max(np.linalg.norm(p1 - p0), np.linalg.norm(q1 - q0))
    if sin2 <= 2e-14:
        extra = min(2 * length * gamma, length**2 * sin2 / max(ref, 1e-300))
    else:
        extra = 4e-16 * scale * length / gamma
    tol = 4e-15 * scale + extra
    assert abs(d[0] - ref) <= tol
    assert 0 <= s[0] <= 1 and 0 <= t[0] <= 1
    d2, _, _ = segment_distances(q0, q1, p0, p1)
    assert abs(d2[0] - ref) <= tol


def _angle(u, v):
    """Angle [rad] between the lines of u and v, in [0, π/2] (0 if either is zero)."""
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    if nu == 0 or nv == 0:
        return 0.0
    a, b = u / nu, v / nv
    return math.atan2(np.linalg.norm(np.cross(a, b)), abs(float(np.dot(a, b))))


# ----------------------------------------------------------------------------------------
# segment–box


def random_boxes(rng, n, degenerate_frac=0.2):
    lo = rng.uniform(-1, 0.5, (n, 3))
    size = rng.uniform(0, 1, (n, 3))
    flat = rng.random((n, 3)) < degenerate_frac / 3  # zero thickness on some axes
    size[flat] = 0.0
    return lo, lo + size


def box_segments(rng, n, lo, hi):
    """Generic, inside, crossing, touching (on faces / edges / corners), axis-parallel
    and zero-length segments."""
    k = n // 6
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    out = []
    out.append(generic(rng, k, 1.5)[:2])
    # inside: both ends in the box
    out.append(tuple(lo[:k] + rng.random((k, 3)) * (hi - lo)[:k] for _ in range(2)))
    # crossing the box through its centre
    u = _unit(rng, k) * 2.0
    out.append((c[:k] - u, c[:k] + u))
    # touching: one end on the surface (a coordinate snapped to a face), going outward
    p = lo[:k] + rng.random((k, 3)) * (hi - lo)[:k]
    ax = rng.integers(0, 3, k)
    side = rng.integers(0, 2, k)
    rows = np.arange(k)
    p[rows, ax] = np.where(side == 1, hi[rows, ax], lo[rows, ax])
    away = rng.uniform(-0.5, 0.5, (k, 3))  # any tangential part, outward normal part
    away[rows, ax] = np.where(side == 1, 1.0, -1.0) * rng.uniform(0.01, 1, k)
    out.append((p, p + away))
    # axis-parallel segments at random offsets
    e = np.eye(3)[rng.integers(0, 3, k)] * rng.uniform(-2, 2, (k, 1))
    q = c[:k] + rng.uniform(-2, 2, (k, 3)) * half[:k] + rng.uniform(-0.2, 0.2, (k, 3))
    out.append((q, q + e))
    # zero-length
    z = rng.uniform(-1.5, 1.5, (k, 3))
    out.append((z, z.copy()))
    p0 = np.concatenate([o[0] for o in out])
    p1 = np.concatenate([o[1] for o in out])
    m = len(p0)
    return p0, p1, lo[:m], hi[:m]


def test_box_against_exact_naive():
    rng = np.random.default_rng(SEED + 8)
    n = 600_000
    lo, hi = random_boxes(rng, n)
    p0, p1, lo, hi = box_segments(rng, n, lo, hi)
    d, t = segment_box_distances(p0, p1, lo, hi)
    dn, _ = naive.segment_box_pieces(p0, p1, lo, hi)
    assert np.abs(d - dn).max() <= TOL
    assert np.all((t >= 0) & (t <= 1))
    # the returned parameter reproduces the distance
    assert np.abs(naive.point_box(p0 + t[:, None] * (p1 - p0), lo, hi) - d).max() <= 1e-15 * 4
    # never above the endpoints' distances; symmetric in the endpoints
    assert np.all(d <= naive.point_box(p0, lo, hi) * (1 + 4e-16) + 1e-15)
    assert np.all(d <= naive.point_box(p1, lo, hi) * (1 + 4e-16) + 1e-15)
    d2, _ = segment_box_distances(p1, p0, lo, hi)
    assert np.abs(d2 - d).max() <= TOL


def test_box_against_sampling_and_ternary_search():
    rng = np.random.default_rng(SEED + 9)
    n = 60_000
    lo, hi = random_boxes(rng, n)
    p0, p1, lo, hi = box_segments(rng, n, lo, hi)
    d, _ = segment_box_distances(p0, p1, lo, hi)
    dt, _ = naive.segment_box_ternary(p0, p1, lo, hi)
    assert np.abs(d - dt).max() <= TOL


def test_box_special_cases():
    lo, hi = np.zeros(3), np.ones(3)
    x, y, z = np.eye(3)
    h = np.full(3, 0.5)
    cases = [
        (h, h, 0.0),  # a point inside
        (0.25 * x + 0.5 * (y + z), 0.75 * x + 0.5 * (y + z), 0.0),  # inside
        (h - 2 * x, h + 2 * x, 0.0),  # through the box
        (x + y + z, 2 * (x + y + z), 0.0),  # touching at a corner
        (x + 0.5 * y, x + 0.5 * y + 3 * x, 0.0),  # from a face outward
        (2 * x, 2 * x + y, 1.0),  # parallel to a face, 1 away
        (1.5 * x - 5 * y, 1.5 * x + 5 * y, 0.5),  # axis-parallel, parallel to a face
        (2 * x + 2 * y, 3 * x + 3 * y, np.sqrt(2.0)),  # towards an edge, from outside
        (-z - y, -z + 3 * y, 1.0),  # parallel to an edge below the box
        (x + 2 * z + 2 * y, -x + 2 * z - 2 * y, 1.0),  # crossing over the top face
    ]
    for p0, p1, want in cases:
        d, t = segment_box_distances(p0, p1, lo, hi)
        assert abs(d[0] - want) <= 1e-15, (p0, p1, d[0], want)
    # degenerate boxes: a square, a segment, a point
    sq = (np.zeros(3), np.array([1.0, 1.0, 0.0]))
    d, _ = segment_box_distances(h + z, h + 2 * z, *sq)
    assert abs(d[0] - 1.5) <= 1e-15
    seg_box = (np.zeros(3), np.array([1.0, 0.0, 0.0]))
    d, _ = segment_box_distances(0.5 * x - y + z, 0.5 * x + y + z, *seg_box)
    assert abs(d[0] - 1.0) <= 1e-15  # two crossing segments, 1 apart
    d, _ = segment_box_distances(x + y - z, x + y + z, np.zeros(3), np.zeros(3))
    assert abs(d[0] - np.sqrt(2)) <= 1e-15
    with pytest.raises(ValueError, match="lo"):
        segment_box_distances(x, y, hi, lo)


@pytest.mark.parametrize("scale", [1e-9, 1e-3, 1e3, 1e6])
def test_box_tiny_and_huge(scale):
    rng = np.random.default_rng(SEED + 10)
    lo, hi = random_boxes(rng, 60_000)
    p0, p1, lo, hi = (v * scale for v in box_segments(rng, 60_000, lo, hi))
    d, _ = segment_box_distances(p0, p1, lo, hi)
    dn, _ = naive.segment_box_pieces(p0, p1, lo, hi)
    assert np.abs(d - dn).max() <= 1e-15 * scale * 4


_box = st.tuples(_point, st.tuples(*(st.floats(0, 5, allow_subnormal=False),) * 3))


@settings(max_examples=400, deadline=None)
@given(_point, _point, _box)
def test_hypothesis_segment_box(p0, p1, box):
    lo = np.array([box[0]])
    hi = lo + np.array([box[1]])
    p0, p1 = np.array([p0]), np.array([p1])
    d, t = segment_box_distances(p0, p1, lo, hi)
    dn, _ = naive.segment_box_pieces(p0, p1, lo, hi)
    dt, _ = naive.segment_box_ternary(p0, p1, lo, hi)
    scale = max(1.0, np.abs(np.concatenate([p0, p1, lo, hi])).max())
    assert abs(d[0] - dn[0]) <= 4e-15 * scale
    assert abs(d[0] - dt[0]) <= 4e-15 * scale
    assert 0 <= t[0] <= 1
