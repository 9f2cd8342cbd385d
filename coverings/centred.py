"""Mean-value (centred) enclosures of the tripod's det J, leg lengths and joint-angle
cosines over a box (z, ψ, θ).

For f differentiable on the box B and c ∈ B: f(B) ⊆ f(c) + Σ_k ∂_k f(B)·(B_k - c_k). The
gradient enclosure ∂_k f(B) comes from one evaluation of the unchanged kinematics formula
with :class:`~coverings.dual.Dual` of Interval arguments (unit seeds), f(c) from an
Interval evaluation at the degenerate box {c}. The Dual's value part is the natural
interval extension, so results are intersected with it for free. The centred form
overestimates by O(w²) in the box width w (the natural extension by O(w)), so its
width / range ratio tends to 1 as boxes shrink.

Centres (Baumann 1988): per variable with gradient enclosure [L, U] over [a, b], the lower
bound is best for c⁻ = (U a - L b)/(U - L) and the upper bound for c⁺ = (U b - L a)/(U - L)
when L < 0 < U; when f is monotone in the variable the matching end points (then that
bound is exact up to rounding). One more point evaluation than the midpoint form
(:func:`det_centred`), markedly tighter: see ``tests/test_centred.py``.

The formulas are the closed forms of :mod:`kinematics.tripod` (``det_k``, ``leg_length``,
``joint_angle_cosines``). Measured (tests/test_centred.py, boxes of angle width w, z width
0.1 m/rad · w): median width / sampled-range ratio of det K for w = 0.05, 0.025,
0.0125 rad: natural 2.8, 2.75, 2.6; midpoint 1.6, 1.3, 1.14; Baumann 1.01, 1.00, 1.00.
Legs: natural 1.6, Baumann 1.00; cos β: natural 2.8, Baumann 1.00. Cost per box (µs, one
thread, w = 0.025): det natural 0.34, midpoint 2.4, Baumann 3.0; legs (all three) 0.39 vs
3.9; cos β (one joint, all three angles) 0.41 vs 5.0. About half of a Baumann form is the
Dual evaluation, so only the undecided quantities get one (a Dual per leg, one for a
joint's single undecided angle), and ``classify_box`` shares one :func:`centred_frame`.

All public functions are ``@njit``; the ``*_enclosure`` ones also accept floats (a point)
and then return the float values, so generic code (``classify_box``) can call them for boxes
and for points. ``det_signed_test`` returns the decision for the sign condition on det J
directly (OUTSIDE / INNER / UNDECIDED), computing the Baumann bound that can prove OUTSIDE
first and the other only if needed. NaN bounds mean "undecided", as for Interval.
Soundness needs f smooth on the box: det K, the legs and the cosines are, away from
cos ψ cos θ = -1 (ψ = 0, θ = ±180° or the reverse: α undefined), where the Dual partials
become infinite and the result falls back to the natural extension.

Cache note: Numba caches these functions by this file only; after editing
``coverings/dual.py`` or ``coverings/interval.py`` clear ``coverings/__pycache__``.
"""

from __future__ import annotations

import math

from numba import njit
from numba.extending import overload

from kinematics.tripod import (
    det_k,
    joint_angle_cosine,
    joint_angle_cosines,
    leg_length,
)

from .dual import variables
from .interval import Interval, IntervalType, has_nan, hull, lower, mid, upper
from .paving import INNER, OUTSIDE, UNDECIDED

__all__ = [
    "det_natural",
    "det_centred",
    "det_enclosure",
    "det_sign_enclosure",
    "det_signed_test",
    "leg_natural",
    "centred_frame",
    "leg_enclosures",
    "legs_in_frame",
    "cosine_natural",
    "cosine_enclosures",
    "cosines_in_frame",
    "meet",
]


@njit(cache=True)
def meet(a, b):
    """Intersection of two enclosures of the same quantity; a NaN one is ignored (both NaN
    -> NaN). Disjoint enclosures (impossible for sound inputs) give NaN."""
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
def _baumann(x, g):
    """Baumann's centres (c⁻, c⁺) in the Interval ``x`` for a partial enclosed by ``g``."""
    lo = x.lo
    hi = x.hi
    dlo = g.lo
    dhi = g.hi
    if math.isnan(dlo) or math.isnan(dhi):
        m = mid(x)
        return m, m
    if dlo >= 0.0:
        return lo, hi
    if dhi <= 0.0:
        return hi, lo
    if math.isinf(dlo) or math.isinf(dhi):
        m = mid(x)
        return m, m
    s = dhi - dlo
    cm = (dhi * lo - dlo * hi) / s  # any point of x is valid: rounding is harmless
    cp = (dhi * hi - dlo * lo) / s
    return min(max(cm, lo), hi), min(max(cp, lo), hi)


@njit(cache=True)
def _mean_value(fc, d, z, psi, theta, cz, cp, ct):
    """f(c) + Σ_k ∂_k f(B) (B_k - c_k) in Interval arithmetic (``d``: Dual[Interval])."""
    return fc + d.d0 * (z - cz) + d.d1 * (psi - cp) + d.d2 * (theta - ct)


@njit(cache=True)
def _bounds_meet(d, flo, fhi):
    """[lower(flo), upper(fhi)] ∩ d.val, or d.val if a bound is NaN."""
    lo = lower(flo)
    hi = upper(fhi)
    if not lo <= hi:
        return d.val
    return meet(d.val, Interval(lo, hi))


# ----------------------------------------------------------------------------------------
# det J
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def det_natural(z, psi, theta, r, R):
    """Natural extension of det K (:func:`kinematics.tripod.det_k`; sign(det K) =
    sign(det J)); the float value for float arguments."""
    return det_k(z, math.cos(psi), math.cos(theta), math.sin(theta), r, R)


@njit(cache=True, error_model="numpy")
def _det_point(z, psi, theta, r, R):
    """det K at the exact point (z, ψ, θ) (floats), enclosed by Interval arithmetic."""
    return det_natural(Interval(z), Interval(psi), Interval(theta), r, R)


@njit(cache=True, error_model="numpy")
def _det_dual(z, psi, theta, r, R):
    """det K as a Dual[Interval] over the box: natural extension and gradient enclosure."""
    dz, dp, dt = variables(z, psi, theta)
    return det_natural(dz, dp, dt, r, R)


@njit(cache=True, error_model="numpy")
def det_centred(z, psi, theta, r, R):
    """Midpoint mean-value form of det K over the box of Intervals (z, ψ, θ), intersected
    with the natural extension (for comparison; :func:`det_enclosure` is tighter)."""
    d = _det_dual(z, psi, theta, r, R)
    cz = mid(z)
    cp = mid(psi)
    ct = mid(theta)
    return meet(d.val, _mean_value(_det_point(cz, cp, ct, r, R), d, z, psi, theta, cz, cp, ct))


@njit(cache=True, error_model="numpy")
def _det_baumann(z, psi, theta, r, R):
    """The box as Intervals, det K as Dual[Interval] over it, and Baumann's centres (for
    the lower bound, for the upper bound), each a (z, ψ, θ) tuple of floats."""
    z = hull(z, z)
    psi = hull(psi, psi)
    theta = hull(theta, theta)
    d = _det_dual(z, psi, theta, r, R)
    z0, z1 = _baumann(z, d.d0)
    p0, p1 = _baumann(psi, d.d1)
    t0, t1 = _baumann(theta, d.d2)
    return z, psi, theta, d, (z0, p0, t0), (z1, p1, t1)


@njit(cache=True, error_model="numpy")
def _det_form(d, z, psi, theta, c, r, R):
    """Mean-value form of det K over the box, centred at c = (z, ψ, θ)."""
    return _mean_value(_det_point(c[0], c[1], c[2], r, R), d, z, psi, theta, c[0], c[1], c[2])


def _det_impl(z, psi, theta, r, R):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_det_impl, inline="always")
def _ol_det_impl(z, psi, theta, r, R):
    if not any(isinstance(t, IntervalType) for t in (z, psi, theta)):
        return lambda z, psi, theta, r, R: det_natural(z, psi, theta, r, R)

    def impl(z, psi, theta, r, R):
        z, psi, theta, d, c_lo, c_hi = _det_baumann(z, psi, theta, r, R)
        flo = _det_form(d, z, psi, theta, c_lo, r, R)
        fhi = _det_form(d, z, psi, theta, c_hi, r, R)
        return _bounds_meet(d, flo, fhi)

    return impl


@njit(cache=True, error_model="numpy")
def det_enclosure(z, psi, theta, r, R):
    """Enclosure of det K (:func:`kinematics.tripod.det_k`) over the box z [m], ψ, θ
    [rad] (Intervals or floats): Baumann-centred mean-value form ∩ natural extension.
    All floats: the float value. sign(det K) = sign(det J)."""
    return _det_impl(z, psi, theta, r, R)


@njit(cache=True, error_model="numpy")
def det_sign_enclosure(z, psi, theta, r, R):
    """As :func:`det_enclosure` where it matters for the sign: the natural extension if it
    excludes 0 (cost ~1/10), otherwise the centred enclosure."""
    d = det_natural(z, psi, theta, r, R)
    if lower(d) > 0.0 or upper(d) < 0.0:
        return d
    return det_enclosure(z, psi, theta, r, R)


@njit(cache=True)
def _lower_meet(f, v):
    """max(lower(f), v.lo), or v.lo if lower(f) is NaN: the lower bound of f ∩ v."""
    a = lower(f)
    return max(a, v.lo) if a == a else v.lo


@njit(cache=True)
def _upper_meet(f, v):
    """min(upper(f), v.hi), or v.hi if upper(f) is NaN: the upper bound of f ∩ v."""
    b = upper(f)
    return min(b, v.hi) if b == b else v.hi


def _det_signed_impl(z, psi, theta, r, R, sign, margin):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_det_signed_impl, inline="always")
def _ol_det_signed_impl(z, psi, theta, r, R, sign, margin):
    if not any(isinstance(t, IntervalType) for t in (z, psi, theta)):

        def impl_f(z, psi, theta, r, R, sign, margin):
            v = det_natural(z, psi, theta, r, R) * sign
            return OUTSIDE if v <= 0.0 else (INNER if v > margin else UNDECIDED)

        return impl_f

    def impl(z, psi, theta, r, R, sign, margin):
        z, psi, theta, d, c_lo, c_hi = _det_baumann(z, psi, theta, r, R)
        lo = d.val.lo
        hi = d.val.hi
        # first the bound that can prove sign·det K <= 0 (the outside test), then the other
        if sign > 0.0:
            hi = _upper_meet(_det_form(d, z, psi, theta, c_hi, r, R), d.val)
        else:
            lo = _lower_meet(_det_form(d, z, psi, theta, c_lo, r, R), d.val)
        if upper(Interval(lo, hi) * sign) <= 0.0:
            return OUTSIDE
        if sign > 0.0:
            lo = _lower_meet(_det_form(d, z, psi, theta, c_lo, r, R), d.val)
        else:
            hi = _upper_meet(_det_form(d, z, psi, theta, c_hi, r, R), d.val)
        if lower(Interval(lo, hi) * sign) > margin:
            return INNER
        return UNDECIDED

    return impl


@njit(cache=True, error_model="numpy")
def det_signed_test(z, psi, theta, r, R, sign, margin):
    """OUTSIDE if sign·det K <= 0 on the whole box, INNER if sign·det K > margin on it,
    else UNDECIDED (sign = ±1; z [m], ψ, θ [rad] Intervals, or floats: the point).

    The same decision as testing ``det_enclosure(...) * sign``, but the Baumann bound that
    can prove OUTSIDE is computed first and the other only if it does not (one point
    evaluation less on boxes that are outside, most of the boxes tested at δ = 5 mm).
    """
    return _det_signed_impl(z, psi, theta, r, R, sign, margin)


# ----------------------------------------------------------------------------------------
# leg lengths
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def leg_natural(z, psi, theta, r, R):
    """Natural extensions (float values for floats) of the leg lengths (l_1, l_2, l_3)."""
    sp = math.sin(psi)
    cp = math.cos(psi)
    st = math.sin(theta)
    ct = math.cos(theta)
    return (
        leg_length(z, sp, cp, st, ct, r, R, 0),
        leg_length(z, sp, cp, st, ct, r, R, 1),
        leg_length(z, sp, cp, st, ct, r, R, 2),
    )


@njit(cache=True, error_model="numpy")
def _leg_point(z, psi, theta, r, R, i):
    """l_i at the exact point (z, ψ, θ) (floats), enclosed by Interval arithmetic."""
    p = Interval(psi)
    t = Interval(theta)
    return leg_length(Interval(z), math.sin(p), math.cos(p), math.sin(t), math.cos(t), r, R, i)


@njit(cache=True, error_model="numpy")
def _leg_baumann(d, z, psi, theta, r, R, i):
    z0, z1 = _baumann(z, d.d0)
    p0, p1 = _baumann(psi, d.d1)
    t0, t1 = _baumann(theta, d.d2)
    flo = _mean_value(_leg_point(z0, p0, t0, r, R, i), d, z, psi, theta, z0, p0, t0)
    fhi = _mean_value(_leg_point(z1, p1, t1, r, R, i), d, z, psi, theta, z1, p1, t1)
    return _bounds_meet(d, flo, fhi)


@njit(cache=True, error_model="numpy")
def _legs_midpoint(z, psi, theta, r, R):
    """Midpoint mean-value forms of the legs ∩ natural extensions (for comparison)."""
    dz, dp, dt = variables(z, psi, theta)
    d = leg_natural(dz, dp, dt, r, R)
    cz = mid(z)
    cp = mid(psi)
    ct = mid(theta)
    fc = leg_natural(Interval(cz), Interval(cp), Interval(ct), r, R)
    return (
        meet(d[0].val, _mean_value(fc[0], d[0], z, psi, theta, cz, cp, ct)),
        meet(d[1].val, _mean_value(fc[1], d[1], z, psi, theta, cz, cp, ct)),
        meet(d[2].val, _mean_value(fc[2], d[2], z, psi, theta, cz, cp, ct)),
    )


def _frame_impl(z, psi, theta):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_frame_impl, inline="always")
def _ol_frame_impl(z, psi, theta):
    if not any(isinstance(t, IntervalType) for t in (z, psi, theta)):
        return lambda z, psi, theta: (
            z, psi, theta, z, math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta)
        )  # fmt: skip

    def impl(z, psi, theta):
        z = hull(z, z)
        psi = hull(psi, psi)
        theta = hull(theta, theta)
        dz, dp, dt = variables(z, psi, theta)
        return (z, psi, theta, dz, math.sin(dp), math.cos(dp), math.sin(dt), math.cos(dt))

    return impl


@njit(cache=True, error_model="numpy")
def centred_frame(z, psi, theta):
    """What the centred forms of one box share: the box (z [m], ψ, θ [rad] Intervals) and
    the Dual[Interval] seed z with sin/cos of ψ, θ over it, as (z, ψ, θ, z, sin ψ, cos ψ,
    sin θ, cos θ); for floats (a point) the floats. Computed once per box for the legs and
    the three joints (:func:`legs_in_frame`, :func:`cosines_in_frame`)."""
    return _frame_impl(z, psi, theta)


@njit(cache=True, error_model="numpy")
def _leg_in_frame(f, r, R, need, i):
    """Leg i over the box of the frame f (Intervals): Baumann ∩ natural if bit i of
    ``need`` is set (a Dual of this leg alone), else the natural extension."""
    if need & (1 << i):
        d = leg_length(f[3], f[4], f[5], f[6], f[7], r, R, i)
        return _leg_baumann(d, f[0], f[1], f[2], r, R, i)
    return leg_length(f[3].val, f[4].val, f[5].val, f[6].val, f[7].val, r, R, i)


def _legs_impl(f, r, R, need):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_legs_impl, inline="always")
def _ol_legs_impl(f, r, R, need):
    if not isinstance(f[0], IntervalType):
        return lambda f, r, R, need: (
            leg_length(f[3], f[4], f[5], f[6], f[7], r, R, 0),
            leg_length(f[3], f[4], f[5], f[6], f[7], r, R, 1),
            leg_length(f[3], f[4], f[5], f[6], f[7], r, R, 2),
        )  # fmt: skip

    def impl(f, r, R, need):
        return (_leg_in_frame(f, r, R, need, 0), _leg_in_frame(f, r, R, need, 1),
                _leg_in_frame(f, r, R, need, 2))  # fmt: skip

    return impl


@njit(cache=True, error_model="numpy")
def legs_in_frame(frame, r, R, need=7):
    """:func:`leg_enclosures` of the box of ``frame`` (:func:`centred_frame`)."""
    return _legs_impl(frame, r, R, need)


@njit(cache=True, error_model="numpy")
def leg_enclosures(z, psi, theta, r, R, need=7):
    """Enclosures of the leg lengths (l_1, l_2, l_3) [m] over the box (Intervals or
    floats): Baumann-centred mean-value forms ∩ natural extensions; only for the legs whose
    bit (1 << i) is set in ``need``, the natural extensions for the others. Floats: the
    values."""
    return _legs_impl(centred_frame(z, psi, theta), r, R, need)


# ----------------------------------------------------------------------------------------
# joint-angle cosines
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def cosine_natural(z, psi, theta, r, R, i):
    """Natural extensions (float values for floats) of cos β_i^(1..3) (eqs 29-32) at E_i,
    i = 0..2."""
    return joint_angle_cosines(
        z, math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta), r, R, i
    )


@njit(cache=True, error_model="numpy")
def _cosine_point(z, psi, theta, r, R, i, j):
    """cos β_i^(j) at the exact point (z, ψ, θ) (floats), enclosed by Interval arithmetic."""
    p = Interval(psi)
    t = Interval(theta)
    return joint_angle_cosine(
        Interval(z), math.sin(p), math.cos(p), math.sin(t), math.cos(t), r, R, i, j
    )


@njit(cache=True, error_model="numpy")
def _cosine_baumann(d, z, psi, theta, r, R, i, j):
    z0, z1 = _baumann(z, d.d0)
    p0, p1 = _baumann(psi, d.d1)
    t0, t1 = _baumann(theta, d.d2)
    flo = _mean_value(_cosine_point(z0, p0, t0, r, R, i, j), d, z, psi, theta, z0, p0, t0)
    fhi = _mean_value(_cosine_point(z1, p1, t1, r, R, i, j), d, z, psi, theta, z1, p1, t1)
    return _bounds_meet(d, flo, fhi)


def _cosines_impl(f, r, R, i, need):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_cosines_impl, inline="always")
def _ol_cosines_impl(f, r, R, i, need):
    if not isinstance(f[0], IntervalType):
        return lambda f, r, R, i, need: joint_angle_cosines(
            f[3], f[4], f[5], f[6], f[7], r, R, i
        )  # fmt: skip

    def impl(f, r, R, i, need):
        z, psi, theta = f[0], f[1], f[2]
        if need == 1 or need == 2 or need == 4:  # one angle: the Dual of that cosine alone
            j = 0 if need == 1 else (1 if need == 2 else 2)
            d = joint_angle_cosine(f[3], f[4], f[5], f[6], f[7], r, R, i, j)
            c = _cosine_baumann(d, z, psi, theta, r, R, i, j)
            nat = joint_angle_cosines(f[3].val, f[4].val, f[5].val, f[6].val, f[7].val, r, R, i)
            return (c if j == 0 else nat[0], c if j == 1 else nat[1], c if j == 2 else nat[2])
        d = joint_angle_cosines(f[3], f[4], f[5], f[6], f[7], r, R, i)
        return (
            _cosine_baumann(d[0], z, psi, theta, r, R, i, 0) if need & 1 else d[0].val,
            _cosine_baumann(d[1], z, psi, theta, r, R, i, 1) if need & 2 else d[1].val,
            _cosine_baumann(d[2], z, psi, theta, r, R, i, 2) if need & 4 else d[2].val,
        )

    return impl


@njit(cache=True, error_model="numpy")
def cosines_in_frame(frame, r, R, i, need=7):
    """:func:`cosine_enclosures` of the box of ``frame`` (:func:`centred_frame`). With a
    single bit in ``need`` only that cosine's Dual is evaluated (the others: natural)."""
    return _cosines_impl(frame, r, R, i, need)


@njit(cache=True, error_model="numpy")
def cosine_enclosures(z, psi, theta, r, R, i, need=7):
    """Enclosures of cos β_i^(1..3) at joint E_i (i = 0..2) over the box (Intervals or
    floats): Baumann-centred mean-value forms ∩ natural extensions for the angles whose bit
    (1 << j) is set in ``need``, the natural extensions for the others. Floats: the
    values."""
    return _cosines_impl(centred_frame(z, psi, theta), r, R, i, need)
