"""Exact minimum distances: segment–segment and segment–box (float64, ``@njit``).

Segment–segment uses the closed-form closest-points method for the convex quadratic
|P(s) - Q(t)|², (s, t) ∈ [0, 1]² (Lumelsky 1985, in the form of Ericson, *Real-Time
Collision Detection* §5.1.9): the unconstrained minimiser along s, clamped, then the
optimal t for it, clamped, then s re-optimised for a clamped t. It is not the paper's
rotate-and-project method (Section 4), which divides by coordinate differences and fails
for axis-parallel, parallel and zero-length segments.

Robustness: zero-length segments are points; parallel or nearly parallel segments
(ac - b² ≤ 1e-14·a·c, i.e. angle below ~1e-7 rad) take s = 0 or 1, the end on the side
of the unconstrained minimiser (the sign of its numerator stays reliable long after the
quotient does), and then the same clamping steps. For any s the optimal-t/clamping steps
give a feasible pair whose distance exceeds the minimum by at most the variation of the
distance along the near-flat valley, ≤ a·sin²γ/(2d); at the threshold that is < 1e-9 mm
for metre-long links at the collision distance. (Always taking s = 0 instead errs by up
to |d1|·γ, 1e-4 mm at 1e-7 rad, when the valley's bottom lies beyond the segments.)
The distance is always recomputed from the two closest points, never from the
quadratic's coefficients (which cancel catastrophically).

Segment–box: the squared distance from P(t) to an axis-aligned box is a convex
piecewise-quadratic function of t with at most 6 breakpoints (where a coordinate crosses
a slab face); the piece holding the minimiser is found from the slope's sign at the
breakpoints and minimised in closed form.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_PARALLEL_EPS = 1e-14  # relative threshold on a·c - b² (sin²γ)
_DEGENERATE = 1e-30  # squared length [m²] below which a segment is a point


@njit(cache=True, error_model="numpy", inline="always")
def _clamp01(x):
    return min(max(x, 0.0), 1.0)


@njit(cache=True, error_model="numpy", inline="always")
def inverse_or_zero(a):
    """1/a for a squared length a [m²], 0 for a degenerate (point) segment."""
    return 1.0 / a if a > _DEGENERATE else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def closest_parameters(rx, ry, rz, d1x, d1y, d1z, d2x, d2y, d2z, a, e, inv_a, inv_e):
    """Closest-point parameters (s, t) of P(s) = p0 + s·d1, Q(t) = q0 + t·d2.

    r = p0 - q0, a = |d1|², e = |d2|² and their guarded inverses (precomputed per link by
    the batched kernel). Branch-free (selects only) so that loops over configurations
    vectorise.
    """
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    ae = a * e
    denom = ae - b * b
    num = b * f - c * e
    s_int = _clamp01(num / denom)  # computed unconditionally: selects vectorise, branches not
    s_par = 1.0 if num > 0.0 else 0.0
    s0 = s_int if denom > _PARALLEL_EPS * ae else s_par
    tn = b * s0 + f
    t = _clamp01(tn * inv_e)
    s_lo = _clamp01(-c * inv_a)
    s_hi = _clamp01((b - c) * inv_a)
    s = s_lo if (tn < 0.0 or inv_e == 0.0) else (s_hi if tn > e else s0)
    return s, t


@njit(cache=True, error_model="numpy", fastmath=False)
def segment_segment(p0, p1, q0, q1):
    """Minimum distance between segments p0p1 and q0q1 (3-tuples, metres).

    Returns (distance, s, t): the closest points are p0 + s(p1 - p0) and q0 + t(q1 - q0).
    """
    d1x = p1[0] - p0[0]
    d1y = p1[1] - p0[1]
    d1z = p1[2] - p0[2]
    d2x = q1[0] - q0[0]
    d2y = q1[1] - q0[1]
    d2z = q1[2] - q0[2]
    rx = p0[0] - q0[0]
    ry = p0[1] - q0[1]
    rz = p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    s, t = closest_parameters(
        rx, ry, rz, d1x, d1y, d1z, d2x, d2y, d2z, a, e, inverse_or_zero(a), inverse_or_zero(e)
    )
    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    return math.sqrt(dx * dx + dy * dy + dz * dz), s, t


@njit(cache=True, error_model="numpy", inline="always")
def point_box_distance(p, lo, hi):
    """Distance from point p to the axis-aligned box [lo, hi] (3-tuples)."""
    gx = p[0] - min(max(p[0], lo[0]), hi[0])
    gy = p[1] - min(max(p[1], lo[1]), hi[1])
    gz = p[2] - min(max(p[2], lo[2]), hi[2])
    return math.sqrt(gx * gx + gy * gy + gz * gz)


@njit(cache=True, error_model="numpy", inline="always")
def _clamp(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True, error_model="numpy", inline="always")
def _axis_slope(p, d, lo, hi, t):
    """One axis's part of ½ d/dt of the squared distance from p + t·d to the slab [lo, hi]."""
    x = p + t * d
    return (x - _clamp(x, lo, hi)) * d


@njit(cache=True, error_model="numpy", inline="always")
def _narrow(p0, d, lo, hi, k, face, inv, t_lo, t_hi):
    """Shrink the bracket [t_lo, t_hi] of the minimiser with axis k's breakpoint where
    x_k(t) = face. There axis k's own slope term is exactly 0 (x_k is on the face), so only
    the other two axes are summed. Bitwise & (not `and`) keeps it branch-free."""
    tb = (face - p0[k]) * inv
    valid = (tb >= 0.0) & (tb <= 1.0)  # False for the NaN/inf of an axis with d_k = 0
    j1 = 1 if k == 0 else 0
    j2 = 1 if k == 2 else 2
    slope = _axis_slope(p0[j1], d[j1], lo[j1], hi[j1], tb) + _axis_slope(
        p0[j2], d[j2], lo[j2], hi[j2], tb
    )
    t_lo = max(t_lo, tb) if (valid & (slope < 0.0)) else t_lo
    t_hi = min(t_hi, tb) if (valid & (slope >= 0.0)) else t_hi
    return t_lo, t_hi


@njit(cache=True, error_model="numpy", inline="always")
def _piece_terms(p, d, lo, hi, tm):
    """One axis's (numerator, denominator) of the quadratic piece's minimiser at tm."""
    x = p + tm * d
    c = _clamp(x, lo, hi)
    active = x != c
    return ((c - p) * d if active else 0.0), (d * d if active else 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def segment_box(p0, p1, lo, hi):
    """Minimum distance between segment p0p1 and the axis-aligned box [lo, hi].

    f(t) = dist²(p0 + t·d, box) is convex, C¹ and piecewise quadratic, its pieces
    separated by the (≤ 6) parameters where a coordinate crosses a slab face. Its slope
    f' is non-decreasing, so the minimiser over [0, 1] lies between the last breakpoint
    with f' < 0 (or 0) and the first with f' ≥ 0 (or 1) — one quadratic piece, minimised
    in closed form and clamped to that bracket. Branch-free (selects, constant indices),
    so that loops over configurations vectorise; no sorting, no allocation. Returns
    (distance, t): the closest segment point is p0 + t·d; the closest box point is that
    point clamped to the box.
    """
    d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    t_lo = 0.0
    t_hi = 1.0
    inv0 = 1.0 / d[0]
    inv1 = 1.0 / d[1]
    inv2 = 1.0 / d[2]
    t_lo, t_hi = _narrow(p0, d, lo, hi, 0, lo[0], inv0, t_lo, t_hi)
    t_lo, t_hi = _narrow(p0, d, lo, hi, 0, hi[0], inv0, t_lo, t_hi)
    t_lo, t_hi = _narrow(p0, d, lo, hi, 1, lo[1], inv1, t_lo, t_hi)
    t_lo, t_hi = _narrow(p0, d, lo, hi, 1, hi[1], inv1, t_lo, t_hi)
    t_lo, t_hi = _narrow(p0, d, lo, hi, 2, lo[2], inv2, t_lo, t_hi)
    t_lo, t_hi = _narrow(p0, d, lo, hi, 2, hi[2], inv2, t_lo, t_hi)
    tm = 0.5 * (t_lo + t_hi)
    n0, e0 = _piece_terms(p0[0], d[0], lo[0], hi[0], tm)
    n1, e1 = _piece_terms(p0[1], d[1], lo[1], hi[1], tm)
    n2, e2 = _piece_terms(p0[2], d[2], lo[2], hi[2], tm)
    den = e0 + e1 + e2
    t = _clamp((n0 + n1 + n2) / den, t_lo, t_hi) if den > 0.0 else tm
    p = (p0[0] + t * d[0], p0[1] + t * d[1], p0[2] + t * d[2])
    return point_box_distance(p, lo, hi), t


# ----------------------------------------------------------------------------------------
# numpy-facing wrappers (validated), used by tests, the CLI and the viewer


@njit(cache=True, error_model="numpy", fastmath=False)
def _seg_seg_kernel(p0, p1, q0, q1, out):
    for n in range(p0.shape[0]):
        d, s, t = segment_segment(
            (p0[n, 0], p0[n, 1], p0[n, 2]),
            (p1[n, 0], p1[n, 1], p1[n, 2]),
            (q0[n, 0], q0[n, 1], q0[n, 2]),
            (q1[n, 0], q1[n, 1], q1[n, 2]),
        )
        out[n, 0] = d
        out[n, 1] = s
        out[n, 2] = t


@njit(cache=True, error_model="numpy", fastmath=False)
def _seg_box_kernel(p0, p1, lo, hi, out):
    for n in range(p0.shape[0]):
        d, t = segment_box(
            (p0[n, 0], p0[n, 1], p0[n, 2]),
            (p1[n, 0], p1[n, 1], p1[n, 2]),
            (lo[n, 0], lo[n, 1], lo[n, 2]),
            (hi[n, 0], hi[n, 1], hi[n, 2]),
        )
        out[n, 0] = d
        out[n, 1] = t


def _as_points(name: str, a, n: int | None = None) -> np.ndarray:
    a = np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=np.float64)))
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        a = np.ascontiguousarray(np.broadcast_to(a, (n, 3)))
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: contains NaN or infinite coordinates")
    return a


def segment_distances(p0, p1, q0, q1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances between N pairs of segments (arrays (N, 3), metres): (d, s, t), each (N,)."""
    p0 = _as_points("p0", p0)
    n = p0.shape[0]
    p1, q0, q1 = (_as_points(k, v, n) for k, v in (("p1", p1), ("q0", q0), ("q1", q1)))
    out = np.empty((n, 3))
    _seg_seg_kernel(p0, p1, q0, q1, out)
    return out[:, 0], out[:, 1], out[:, 2]


def segment_box_distances(p0, p1, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Distances from N segments to N axis-aligned boxes [lo, hi]: (d, t), each (N,)."""
    p0 = _as_points("p0", p0)
    n = p0.shape[0]
    p1, lo, hi = (_as_points(k, v, n) for k, v in (("p1", p1), ("lo", lo), ("hi", hi)))
    if (lo > hi).any():
        raise ValueError("box: lo must be <= hi on every axis")
    out = np.empty((n, 2))
    _seg_box_kernel(p0, p1, lo, hi, out)
    return out[:, 0], out[:, 1]
