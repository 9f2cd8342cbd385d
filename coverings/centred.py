"""Mean-value (centred) enclosures of the tripod's det J and leg lengths over a box.

For f smooth on the box B and c ∈ B, f(B) ⊆ f(c) + Σ_k ∂_k f(B)·(B_k - c_k) (mean-value
theorem). ∂_k f(B) comes from one evaluation of the generic kinematics formula with
:class:`~coverings.dual.Dual` of Interval arguments (unit seeds), f(c) from an Interval
evaluation at the degenerate box {c}. The Dual's value part *is* the natural interval
extension, so the result is returned intersected with it at no extra cost. The
overestimation of the centred form is O(w²) in the box width w (natural extension: O(w)),
so its width / true-range ratio tends to 1 as boxes shrink.

Centres: per variable, Baumann's optimal centres c⁻ (best lower bound) and c⁺ (best
upper bound) from the gradient enclosure [L, U] over [a, b]: c⁻ = (U a - L b)/(U - L),
c⁺ = (U b - L a)/(U - L) when L < 0 < U, the matching end point when f is monotone in the
variable (then that bound is exact up to rounding). This costs one more point evaluation
than the midpoint form and is tighter (see ``tests/test_centred.py``).

Every function also accepts floats (a point box) and then returns the float point value,
so generic code such as ``classify_box`` can call it for boxes and for points. Results
with a NaN bound follow the Interval convention (undecided).
"""

from __future__ import annotations

import math

from numba import njit
from numba.extending import overload

from kinematics.tripod import det3, jacobian_rows, leg_length, platform_centre, platform_rotation

from .dual import variables
from .interval import Interval, IntervalType, has_nan, hull, lower, mid, upper

__all__ = [
    "det_natural",
    "det_centred",
    "det_enclosure",
    "leg_natural",
    "leg_enclosures",
    "meet",
]


@njit(cache=True)
def meet(a, b):
    """Intersection of two enclosures of the same quantity; a NaN enclosure is ignored
    (both NaN -> NaN). Disjoint enclosures (impossible for sound inputs) give NaN."""
    if has_nan(a):
        return b
    if has_nan(b):
        return a
    lo = max(a.lo, b.lo)
    hi = min(a.hi, b.hi)
    if not lo <= hi:
        return Interval(math.nan, math.nan)
    return Interval(lo, hi)


@njit(cache=True)
def _baumann(lo, hi, dlo, dhi):
    """Baumann's centres (c⁻, c⁺) in [lo, hi] for a partial enclosed by [dlo, dhi]."""
    m = mid(Interval(lo, hi))
    if math.isnan(dlo) or math.isnan(dhi):
        return m, m
    if dlo >= 0.0:
        return lo, hi
    if dhi <= 0.0:
        return hi, lo
    if math.isinf(dlo) or math.isinf(dhi):
        return m, m
    s = dhi - dlo
    cm = (dhi * lo - dlo * hi) / s
    cp = (dhi * hi - dlo * lo) / s
    return min(max(cm, lo), hi), min(max(cp, lo), hi)


@njit(cache=True)
def _mean_value(fc, g0, g1, g2, x0, x1, x2, c0, c1, c2):
    """f(c) + Σ g_k (x_k - c_k) in Interval arithmetic."""
    return fc + g0 * (x0 - c0) + g1 * (x1 - c1) + g2 * (x2 - c2)


# ----------------------------------------------------------------------------------------
# det J
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def det_natural(z, psi, theta, r, R):
    """Natural extension of det K = det3(jacobian_rows) (same sign as det J), or its
    float value at a point."""
    return det3(jacobian_rows(psi, theta, z, r, R))


@njit(cache=True, error_model="numpy")
def _det_point(z, psi, theta, r, R):
    """det K at the exact point (z, ψ, θ) (floats), enclosed in Interval arithmetic."""
    return det3(jacobian_rows(Interval(psi), Interval(theta), Interval(z), r, R))


@njit(cache=True, error_model="numpy")
def _det_dual(z, psi, theta, r, R):
    dz, dp, dt = variables(z, psi, theta)
    return det3(jacobian_rows(dp, dt, dz, r, R))


@njit(cache=True, error_model="numpy")
def det_centred(z, psi, theta, r, R):
    """Midpoint mean-value form of det K over the box of Intervals (z, ψ, θ), intersected
    with the natural extension."""
    d = _det_dual(z, psi, theta, r, R)
    cz = mid(z)
    cp = mid(psi)
    ct = mid(theta)
    fc = _det_point(cz, cp, ct, r, R)
    t = _mean_value(fc, d.d0, d.d1, d.d2, z, psi, theta, cz, cp, ct)
    return meet(d.val, t)


@njit(cache=True, error_model="numpy")
def _det_baumann(z, psi, theta, r, R):
    d = _det_dual(z, psi, theta, r, R)
    z0, z1 = _baumann(z.lo, z.hi, d.d0.lo, d.d0.hi)
    p0, p1 = _baumann(psi.lo, psi.hi, d.d1.lo, d.d1.hi)
    t0, t1 = _baumann(theta.lo, theta.hi, d.d2.lo, d.d2.hi)
    lo = lower(
        _mean_value(_det_point(z0, p0, t0, r, R), d.d0, d.d1, d.d2, z, psi, theta, z0, p0, t0)
    )
    hi = upper(
        _mean_value(_det_point(z1, p1, t1, r, R), d.d0, d.d1, d.d2, z, psi, theta, z1, p1, t1)
    )
    if not lo <= hi:  # NaN
        return d.val
    return meet(d.val, Interval(lo, hi))


def _det_impl(z, psi, theta, r, R):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_det_impl)
def _ol_det_impl(z, psi, theta, r, R):
    if any(isinstance(t, IntervalType) for t in (z, psi, theta)):

        def impl(z, psi, theta, r, R):
            return _det_baumann(hull(z, z), hull(psi, psi), hull(theta, theta), r, R)

        return impl
    return lambda z, psi, theta, r, R: det_natural(z, psi, theta, r, R)


@njit(cache=True, error_model="numpy")
def det_enclosure(z, psi, theta, r, R):
    """Enclosure of det K = det3(jacobian_rows(ψ, θ, z, r, R)) over the box z [m], ψ, θ
    [rad] (Intervals; floats allowed): Baumann-centred mean-value form ∩ natural
    extension. For floats: the float value at the point. sign(det K) = sign(det J)."""
    return _det_impl(z, psi, theta, r, R)


# ----------------------------------------------------------------------------------------
# leg lengths
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _legs(z, psi, theta, r, R):
    m = platform_rotation(psi, theta)
    o = platform_centre(m, z, r)
    return (leg_length(m, o, r, R, 0), leg_length(m, o, r, R, 1), leg_length(m, o, r, R, 2))


@njit(cache=True, error_model="numpy")
def leg_natural(z, psi, theta, r, R):
    """Natural extensions (or float values) of the three leg lengths l_1..l_3."""
    return _legs(z, psi, theta, r, R)


@njit(cache=True, error_model="numpy")
def _legs_point(z, psi, theta, r, R):
    return _legs(Interval(z), Interval(psi), Interval(theta), r, R)


@njit(cache=True, error_model="numpy")
def _leg_mv(d, fc, z, psi, theta, cz, cp, ct):
    return meet(d.val, _mean_value(fc, d.d0, d.d1, d.d2, z, psi, theta, cz, cp, ct))


@njit(cache=True, error_model="numpy")
def _legs_centred(z, psi, theta, r, R):
    dz, dp, dt = variables(z, psi, theta)
    d = _legs(dz, dp, dt, r, R)
    cz = mid(z)
    cp = mid(psi)
    ct = mid(theta)
    fc = _legs_point(cz, cp, ct, r, R)
    return (
        _leg_mv(d[0], fc[0], z, psi, theta, cz, cp, ct),
        _leg_mv(d[1], fc[1], z, psi, theta, cz, cp, ct),
        _leg_mv(d[2], fc[2], z, psi, theta, cz, cp, ct),
    )


@njit(cache=True, error_model="numpy")
def _leg_point(z, psi, theta, r, R, i):
    m = platform_rotation(Interval(psi), Interval(theta))
    return leg_length(m, platform_centre(m, Interval(z), r), r, R, i)


@njit(cache=True, error_model="numpy")
def _leg_baumann(d, z, psi, theta, r, R, i):
    z0, z1 = _baumann(z.lo, z.hi, d.d0.lo, d.d0.hi)
    p0, p1 = _baumann(psi.lo, psi.hi, d.d1.lo, d.d1.hi)
    t0, t1 = _baumann(theta.lo, theta.hi, d.d2.lo, d.d2.hi)
    lo = lower(
        _mean_value(_leg_point(z0, p0, t0, r, R, i), d.d0, d.d1, d.d2, z, psi, theta, z0, p0, t0)
    )
    hi = upper(
        _mean_value(_leg_point(z1, p1, t1, r, R, i), d.d0, d.d1, d.d2, z, psi, theta, z1, p1, t1)
    )
    if not lo <= hi:  # NaN
        return d.val
    return meet(d.val, Interval(lo, hi))


@njit(cache=True, error_model="numpy")
def _legs_baumann(z, psi, theta, r, R):
    dz, dp, dt = variables(z, psi, theta)
    d = _legs(dz, dp, dt, r, R)
    return (
        _leg_baumann(d[0], z, psi, theta, r, R, 0),
        _leg_baumann(d[1], z, psi, theta, r, R, 1),
        _leg_baumann(d[2], z, psi, theta, r, R, 2),
    )


def _legs_impl(z, psi, theta, r, R):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_legs_impl)
def _ol_legs_impl(z, psi, theta, r, R):
    if any(isinstance(t, IntervalType) for t in (z, psi, theta)):

        def impl(z, psi, theta, r, R):
            return _legs_centred(hull(z, z), hull(psi, psi), hull(theta, theta), r, R)

        return impl
    return lambda z, psi, theta, r, R: _legs(z, psi, theta, r, R)


@njit(cache=True, error_model="numpy")
def leg_enclosures(z, psi, theta, r, R):
    """Enclosures of the leg lengths (l_1, l_2, l_3) over the box: midpoint mean-value
    form ∩ natural extension (floats: the point values)."""
    return _legs_impl(z, psi, theta, r, R)
