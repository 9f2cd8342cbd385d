"""Tripod kinematics, paper eqs (1)-(25), (27), (29)-(32): one function per formula.

All functions are *generic* ``@njit`` scalar code written with plain operators and
``math`` calls: they compile for float64 arguments (the batched kernels) and, unchanged,
for :class:`coverings.interval.Interval` arguments (the covering engine), so each formula
exists exactly once. Keep them free of comparisons and branches on their arguments.

Two forms exist for E_i and O': the paper's, through the rotation matrix M (eqs 6, 10-12;
the points that are drawn and checked for interference), and closed forms in z and the
sines / cosines of ψ, θ with α eliminated (:func:`leg_plane`, :func:`tool_point_closed`,
and on them :func:`leg_length`, :func:`joint_angle_cosines`; :func:`det_k` for det K),
which are what limits and coverings evaluate: equal to rounding (tests/test_tripod.py),
far tighter in interval arithmetic.

Conventions: SI; points are 3-tuples; frame 1 = tripod base frame (D_i in its z = 0
plane), frame 2 = platform frame, frame 0 = cell frame (eq. 18). Corrections of the
printed formulas are noted where they are made (see also README "Notes on the paper").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SQRT3 = math.sqrt(3.0)
#: Unit radial directions of the three legs' planes (0°, 120°, 240°) in frame 1.
LEG_DIRS = ((1.0, 0.0), (-0.5, 0.5 * SQRT3), (-0.5, -0.5 * SQRT3))


@njit(cache=True, error_model="numpy", fastmath=False)
def alpha_sincos(sp, cp, st, ct):
    """(sin α, cos α) of eq. (1) from sin/cos of ψ and θ:
    (sinψ sinθ, cosψ + cosθ) / (1 + cosψ cosθ).

    Eq. (1) prints α = Tan⁻¹(u/v), u = sinψ sinθ, v = cosψ + cosθ. M_2_1 needs only sin α
    and cos α, and u² + v² = (1 + cosψ cosθ)² identically, so (u, v)/(1 + cosψ cosθ) is the
    atan2 branch of eq. (1): identical where v > 0 (|ψ|, |θ| < 90°), continuous where v
    changes sign (the printed quotient is 1/0 at ψ = θ = ±90° and jumps by 180° there),
    free of square roots and transcendental calls, and tight in interval arithmetic.
    Undefined only where cosψ cosθ = -1 (ψ = 0, θ = ±180° or the reverse).
    """
    rho = 1.0 + cp * ct
    return (sp * st / rho, (cp + ct) / rho)


@njit(cache=True, error_model="numpy", fastmath=False)
def platform_alpha(psi, theta):
    """α [rad] of eq. (1) (atan2 branch, see :func:`alpha_sincos`), for display."""
    sa, ca = alpha_sincos(math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta))
    return math.atan2(sa, ca)


@njit(cache=True, error_model="numpy", fastmath=False)
def rotation_from_sincos(sp, cp, st, ct, sa, ca):
    """Rotation part of M_2_1 (eq. 6) = Ry(θ)·Rx(ψ)·Rz(α) from sines and cosines.

    Typo fixed: M31 = -sinθ cosα + sinψ cosθ sin**α** (printed: sin φ).
    Returns (m11, m12, m13, m21, m22, m23, m31, m32, m33).
    """
    return (
        ct * ca + sp * st * sa,
        sp * st * ca - ct * sa,
        st * cp,
        cp * sa,
        cp * ca,
        -sp,
        sp * ct * sa - st * ca,
        st * sa + sp * ct * ca,
        ct * cp,
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def platform_rotation(psi, theta):
    """M_2_1 rotation (eq. 6) for platform angles ψ, θ [rad], with α from eq. (1)."""
    sp = math.sin(psi)
    cp = math.cos(psi)
    st = math.sin(theta)
    ct = math.cos(theta)
    sa, ca = alpha_sincos(sp, cp, st, ct)
    return rotation_from_sincos(sp, cp, st, ct, sa, ca)


@njit(cache=True, error_model="numpy", fastmath=False)
def platform_centre(m, z, r):
    """O = (x1, y1, z1) in frame 1, eqs (2)-(3): x1 = r/2 (M11 - M22), y1 = -r M21.

    (Eq. 2 as printed, r/2 (cosθ cosα + sinψ sinθ sinα - cosψ cosα), is r/2 (M11 - M22).)
    """
    return (0.5 * r * (m[0] - m[4]), m[3] * (-r), z)


@njit(cache=True, error_model="numpy", fastmath=False)
def platform_joint(m, o, r, i):
    """E_i in frame 1, eqs (10)-(12): O + M·E_i^(2), E_i^(2) = r (cos 120°i, sin 120°i, 0)."""
    ex = r * LEG_DIRS[i][0]
    ey = r * LEG_DIRS[i][1]
    if i == 0:  # structural zero: e_y = 0 exactly
        return (o[0] + ex * m[0], o[1] + ex * m[3], o[2] + ex * m[6])
    return (
        o[0] + ex * m[0] + ey * m[1],
        o[1] + ex * m[3] + ey * m[4],
        o[2] + ex * m[6] + ey * m[7],
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def base_joint(R, i):
    """D_i in frame 1, eq. (13)."""
    return (R * LEG_DIRS[i][0], R * LEG_DIRS[i][1], 0.0)


@njit(cache=True, error_model="numpy", fastmath=False)
def tool_point(m, o, h):
    """O' in frame 1, eqs (4)-(7): O + h·(M13, M23, M33)."""
    return (o[0] + h * m[2], o[1] + h * m[5], o[2] + h * m[8])


@njit(cache=True, error_model="numpy", fastmath=False)
def tool_point_closed(z, sp, cp, st, ct, r, h):
    """O' in frame 1 (:func:`tool_point`) in closed form from z [m] and the sines / cosines
    of ψ, θ (α eliminated as in :func:`leg_plane`; equal to rounding, tests/test_tripod.py):
    (r (1 - 2cos²ψ + u²) / (2v) + h cosψ sinθ, -r cosψ sinψ sinθ / v - h sinψ, z + h u),
    u = cosψ cosθ, v = 1 + u. Tighter over boxes than through M: the covering's O' voxels."""
    u = cp * ct
    v = 1.0 + u
    return (
        r * (1.0 - 2.0 * cp**2 + u**2) / (2.0 * v) + h * (cp * st),
        -(r * cp * (sp * st)) / v - h * sp,
        z + h * u,
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def leg_plane(z, sp, cp, st, ct, r, i):
    """(ρ_i, z_Ei): E_i in the vertical plane of leg i, in closed form from z [m] and the
    sines / cosines of ψ, θ.

    E_i always lies in the vertical plane through D_i and the Z1 axis (that is what eqs
    (1)-(3) enforce), so E_i = ρ_i u_i + z_Ei Z1 with u_i the leg's radial direction. With
    α eliminated (:func:`alpha_sincos`) and sin² = 1 - cos² reduced (computer algebra from
    :func:`platform_joint`; equal to rounding, tests/test_tripod.py), u = cos ψ cos θ,
    v = 1 + u, s = sin ψ sin θ:

        ρ_1 = r (3u² - 4cos²ψ + 2u + 3) / (2v),   z_E1 = z - r cosψ sinθ,
        ρ_2,3 = r cosψ (cosψ + cosθ ∓ √3 s) / v,   z_E2,3 = z + r/2 (cosψ sinθ ± √3 sinψ).

    Each angle enters a few times instead of through every entry of M and O, so interval
    extensions over a box are much tighter.
    """
    u = cp * ct
    v = 1.0 + u
    cs = cp * st
    if i == 0:
        return (r * (3.0 * u**2 - 4.0 * cp**2 + 2.0 * u + 3.0) / (2.0 * v), z - r * cs)
    sg = -1.0 if i == 1 else 1.0  # the ∓ / ± of legs 2 and 3
    return (
        r * cp * (cp + ct + (sg * SQRT3) * (sp * st)) / v,
        z + (0.5 * r) * (cs - (sg * SQRT3) * sp),
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def leg_length(z, sp, cp, st, ct, r, R, i):
    """l_i, eqs (9), (14)-(16), written in the leg's own plane: l_i² = (ρ_i - R)² + z_Ei²
    (:func:`leg_plane`), equal to the 3-D distance |E_i D_i| of eq. (9).

    Typo fixed: eq. (16) prints the y term of l3 with "- √3/2 R"; D3 has y = -√3/2 R, so
    it is "+ √3/2 R" (eq. 14 already drops l1's y term, which vanishes).
    """
    e = leg_plane(z, sp, cp, st, ct, r, i)
    return math.sqrt((e[0] - R) ** 2 + e[1] ** 2)


@njit(cache=True, error_model="numpy", fastmath=False)
def to_frame0(p, cphi, sphi, x0, y0):
    """Frame 1 -> frame 0, eqs (17)-(18): (cφ(x+x0) - sφ z, y + y0, sφ(x+x0) + cφ z)."""
    x = p[0] + x0
    return (cphi * x - sphi * p[2], p[1] + y0, sphi * x + cphi * p[2])


@njit(cache=True, error_model="numpy", fastmath=False)
def to_frame1(p, cphi, sphi, x0, y0):
    """Frame 0 -> frame 1: the inverse of :func:`to_frame0`."""
    y = p[1] - y0
    return (cphi * p[0] + sphi * p[2] - x0, y, cphi * p[2] - sphi * p[0])


@njit(cache=True, error_model="numpy", fastmath=False)
def alpha_derivatives(sp, cp, st, ct):
    """(∂α/∂ψ, ∂α/∂θ) of eq. (1): (sinθ, sinψ) / (1 + cosψ cosθ)."""
    k = 1.0 / (1.0 + cp * ct)
    return (st * k, sp * k)


@njit(cache=True, error_model="numpy", fastmath=False)
def jacobian_rows(psi, theta, z, r, R):
    """Rows K_i = (E_i - D_i)·∂E_i/∂(z, θ, ψ), i = 1..3, so that ∂l_i/∂q = K_i / l_i.

    det J (eq. 27) = det K / (l1 l2 l3); the lengths are positive, so sign(det J) =
    sign(det K). Derived analytically from M = Ry(θ)Rx(ψ)Rz(α(ψ, θ)) with the chain rule
    through α (the paper prints only one cumbersome entry). Returns a 9-tuple row-major.

    Column order: eq. (27) prints the columns as ∂/∂(z, ψ, θ), but with that order det J
    is *positive* at the home pose (ψ = θ = 0: det = (z/l)³ r² 3√3/2), while the paper
    says the inner part of the workspace has det J < 0 (Fig. 8). Its abbreviations
    Ca = cos θ, Cb = cos ψ suggest its code ordered the angles (θ, ψ); with columns
    (z, θ, ψ) the home pose has det J < 0, as the paper states. We use that order, so the
    paper's choice "det J < 0" keeps the branch containing the home pose.
    """
    return jacobian_rows_from_sincos(
        math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta), z, r, R
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def jacobian_rows_from_sincos(sp, cp, st, ct, z, r, R):
    """:func:`jacobian_rows` from sin/cos of ψ and θ (callers that already have them)."""
    sa, ca = alpha_sincos(sp, cp, st, ct)
    m = rotation_from_sincos(sp, cp, st, ct, sa, ca)
    o = platform_centre(m, z, r)
    da = alpha_derivatives(sp, cp, st, ct)  # ∂M below reuses the entries of m
    ap = da[0]
    at = da[1]
    # ∂M/∂ψ, first two columns (the platform joints have no z component in frame 2)
    p11 = cp * st * sa + m[1] * ap
    p12 = cp * st * ca - m[0] * ap
    p21 = cp * ca * ap - sp * sa
    p22 = -(sp * ca) - cp * sa * ap
    p31 = cp * ct * sa + m[7] * ap
    p32 = cp * ct * ca - m[6] * ap
    # ∂M/∂θ
    t11 = m[6] + m[1] * at
    t12 = m[7] - m[0] * at
    t21 = cp * ca * at
    t22 = -(cp * sa * at)
    t31 = -m[0] + m[7] * at
    t32 = -m[1] - m[6] * at
    # ∂O/∂ψ, ∂O/∂θ from eqs (2)-(3)
    dox_p = 0.5 * r * (p11 - p22)
    doy_p = p21 * (-r)
    dox_t = 0.5 * r * (t11 - t22)
    doy_t = t21 * (-r)
    dm = (p11, p12, p21, p22, p31, p32, t11, t12, t21, t22, t31, t32)
    do = (dox_p, doy_p, dox_t, doy_t)
    k1 = _jacobian_row(m, o, dm, do, r, R, 0)
    k2 = _jacobian_row(m, o, dm, do, r, R, 1)
    k3 = _jacobian_row(m, o, dm, do, r, R, 2)
    # column order (z, θ, ψ), see the docstring
    return (k1[0], k1[2], k1[1], k2[0], k2[2], k2[1], k3[0], k3[2], k3[1])


@njit(cache=True, error_model="numpy", fastmath=False)
def _jacobian_row(m, o, dm, do, r, R, i):
    """Row i of K (see :func:`jacobian_rows`): dm = ∂M/∂ψ, ∂M/∂θ entries, do = ∂O."""
    ex = r * LEG_DIRS[i][0]
    ey = r * LEG_DIRS[i][1]
    e = platform_joint(m, o, r, i)
    d = base_joint(R, i)
    wx = e[0] - d[0]
    wy = e[1] - d[1]
    wz = e[2]
    dpx = do[0] + ex * dm[0] + ey * dm[1]
    dpy = do[1] + ex * dm[2] + ey * dm[3]
    dpz = ex * dm[4] + ey * dm[5]
    dtx = do[2] + ex * dm[6] + ey * dm[7]
    dty = do[3] + ex * dm[8] + ey * dm[9]
    dtz = ex * dm[10] + ey * dm[11]
    return (wz, wx * dpx + wy * dpy + wz * dpz, wx * dtx + wy * dty + wz * dtz)


@njit(cache=True, error_model="numpy", fastmath=False)
def det3(k):
    """Determinant of a row-major 3×3 9-tuple."""
    return (
        k[0] * (k[4] * k[8] - k[5] * k[7])
        - k[1] * (k[3] * k[8] - k[5] * k[6])
        + k[2] * (k[3] * k[7] - k[4] * k[6])
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def det_k(z, cp, ct, st, r, R):
    """det K = det3(jacobian_rows(ψ, θ, z, r, R)) in closed form, from z [m], cos ψ, cos θ,
    sin θ (sign(det K) = sign(det J); det J = det K / (l1 l2 l3)).

    Derived by computer algebra from :func:`jacobian_rows` (α eliminated through
    :func:`alpha_sincos`, sin² = 1 - cos² reduced; sin ψ drops out):
    det K = 3√3 r²/16 · cos ψ · Q / v³ with u = cos ψ cos θ, v = 1 + u,
    W = u² - 4 cos² ψ + 3 and the cubic in z

        Q = -8 u v³ z³ - 4 cosψ sinθ v (2R + r + 3ru) W z² + 2 P z
            + r cosψ sinθ v² (ru - 2R - r)(ru + 4R - 3r) W,
        P = 4R v³ (1 - u)(2R - ru) + r²/2 (W³ + 3 W² (u² - 1) + 2u (u - 3)(u - 1) v³).

    Equal to the determinant of the rows to rounding (tests/test_tripod.py). Each angle
    enters through 3 quantities instead of the ~60 of the rows' determinant, so the
    interval extension over a box is far tighter (and ~5x cheaper): the covering's det J
    test. Singular where cos ψ = 0 (det K = 0) and undefined where v = 0.
    """
    u = cp * ct
    v = 1.0 + u
    w = u**2 - 4.0 * cp**2 + 3.0
    v3 = v**3
    p = 4.0 * R * v3 * (1.0 - u) * (2.0 * R - r * u) + (0.5 * r * r) * (
        w**3 + 3.0 * w**2 * (u**2 - 1.0) + 2.0 * u * (u - 3.0) * (u - 1.0) * v3
    )
    cs = cp * st
    q = (
        -8.0 * u * v3 * z**3
        - 4.0 * cs * v * (2.0 * R + r + 3.0 * r * u) * w * z**2
        + 2.0 * p * z
        + r * cs * v**2 * (r * u - 2.0 * R - r) * (r * u + 4.0 * R - 3.0 * r) * w
    )
    return (3.0 * SQRT3 / 16.0 * r * r) * cp * q / v3


@njit(cache=True, error_model="numpy", fastmath=False)
def _leg_vector(z, sp, cp, st, ct, r, R, i):
    """(R - ρ_i, z_Ei, l_i): E_i→D_i = (R - ρ_i) u_i - z_Ei Z1 in leg i's plane, its length."""
    e = leg_plane(z, sp, cp, st, ct, r, i)
    dr = R - e[0]
    return dr, e[1], math.sqrt(dr**2 + e[1] ** 2)


@njit(cache=True, error_model="numpy", fastmath=False, inline="always")
def _platform_direction(sp, cp, ct, u, v, cs, s3, i, j):
    """(h, g) = (u_i, Z1)·M w_j of the platform vector w_j = e_k - e_i (k = i+1, j = 0),
    -e_i (j = 1), e_k - e_i (k = i+2, j = 2) over r, in closed form (computer algebra from
    eq. 6); u = cosψ cosθ, v = 1 + u, cs = cosψ sinθ, s3 = √3 sinψ sinθ."""
    if i == 0:
        if j == 1:
            return (cp**2 - u**2 - u - 1.0) / v, cs
        k = 3.0 * cp**2 - 3.0 * u**2 - 3.0 * u - 3.0
        if j == 0:
            return (k + cp * s3) / (2.0 * v), 0.5 * (3.0 * cs + SQRT3 * sp)
        return (k - cp * s3) / (2.0 * v), 0.5 * (3.0 * cs - SQRT3 * sp)
    sg = -1.0 if i == 1 else 1.0  # as in leg_plane
    if j == 1:
        return (
            -(u**2 + 2.0 * cp**2 + 4.0 * u + 1.0 + (2.0 * sg) * cp * s3) / (4.0 * v),
            -0.5 * (cs - (sg * SQRT3) * sp),
        )
    # toward the joint at the lower / higher angle (E_{i+1}, E_{i+2} swap between legs)
    if (j == 0) == (i == 1):
        return -cp * (3.0 * cp + 3.0 * ct + sg * s3) / (2.0 * v), (sg * SQRT3) * sp
    return -(3.0 * v**2 + (4.0 * sg) * cp * s3) / (4.0 * v), -0.5 * (3.0 * cs - (sg * SQRT3) * sp)


@njit(cache=True, error_model="numpy", fastmath=False)
def joint_angle_cosine(z, sp, cp, st, ct, r, R, i, j):
    """cos β_i^(j+1) alone (j = 0..2), as in :func:`joint_angle_cosines`."""
    u = cp * ct
    dr, ze, li = _leg_vector(z, sp, cp, st, ct, r, R, i)
    h, g = _platform_direction(sp, cp, ct, u, 1.0 + u, cp * st, SQRT3 * (sp * st), i, j)
    return (dr * h - ze * g) / (li if j == 1 else li * SQRT3)


@njit(cache=True, error_model="numpy", fastmath=False)
def joint_angle_cosines(z, sp, cp, st, ct, r, R, i):
    """cos β_i^(1..3), eqs (29)-(32): angles at E_i between the leg E_i→D_i and
    E_i→E_{i+1}, E_i→O, E_i→E_{i+2}, from z [m] and the sines / cosines of ψ, θ.

    Typos fixed: the printed denominators are √3·R·l_i and R·l_i; the platform edge
    |E_iE_j| is √3·r and |E_iO| is r, so they are √3·r·l_i and r·l_i.
    In the leg's plane (:func:`leg_plane`) E_i→D_i = (R - ρ_i) u_i - z_Ei Z1, so
    cos β = ((R - ρ_i) h - z_Ei g) / (l_i |w|) with w = e_j - e_i, -e_i, e_k - e_i the
    platform vectors in frame 2 over r (|w| = √3, 1, √3) and (h, g) = (u_i, Z1)·M w, in
    closed form (:func:`_platform_direction`; tests/test_tripod.py checks the cosines
    against the 3-D vectors).
    """
    u = cp * ct
    v = 1.0 + u
    cs = cp * st
    s3 = SQRT3 * (sp * st)
    dr, ze, li = _leg_vector(z, sp, cp, st, ct, r, R, i)
    ha, ga = _platform_direction(sp, cp, ct, u, v, cs, s3, i, 0)
    hb, gb = _platform_direction(sp, cp, ct, u, v, cs, s3, i, 1)
    hc, gc = _platform_direction(sp, cp, ct, u, v, cs, s3, i, 2)
    c1 = (dr * ha - ze * ga) / (li * SQRT3)
    c2 = (dr * hb - ze * gb) / li
    c3 = (dr * hc - ze * gc) / (li * SQRT3)
    return (c1, c2, c3)


# ----------------------------------------------------------------------------------------
# Float-only conveniences built from the formulas above (numpy in, numpy out).


@njit(cache=True, error_model="numpy", fastmath=False)
def tripod_points_frame1(z, psi, theta, r, R, h):
    """(D1, D2, D3, E1, E2, E3, O, O') in frame 1, each a 3-tuple."""
    return tripod_points_from_sincos(
        z, math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta), r, R, h
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def tripod_points_from_sincos(z, sp, cp, st, ct, r, R, h):
    """As :func:`tripod_points_frame1`, from sin/cos of ψ and θ (batched kernels)."""
    sa, ca = alpha_sincos(sp, cp, st, ct)
    m = rotation_from_sincos(sp, cp, st, ct, sa, ca)
    o = platform_centre(m, z, r)
    return (
        base_joint(R, 0),
        base_joint(R, 1),
        base_joint(R, 2),
        platform_joint(m, o, r, 0),
        platform_joint(m, o, r, 1),
        platform_joint(m, o, r, 2),
        o,
        tool_point(m, o, h),
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def _points_kernel(q, r, R, h, x0, y0, out):
    for n in range(q.shape[0]):
        pts = tripod_points_frame1(q[n, 0], q[n, 1], q[n, 2], r, R, h)
        c = math.cos(q[n, 3])
        s = math.sin(q[n, 3])
        for k in range(8):
            p = pts[k]
            for j in range(3):
                out[n, 0, k, j] = p[j]
            p0 = to_frame0(p, c, s, x0, y0)
            for j in range(3):
                out[n, 1, k, j] = p0[j]


@njit(cache=True, error_model="numpy", fastmath=False)
def _legs_det_kernel(q, r, R, legs, det, cosb):
    for n in range(q.shape[0]):
        z = q[n, 0]
        psi = q[n, 1]
        theta = q[n, 2]
        sp = math.sin(psi)
        cp = math.cos(psi)
        st = math.sin(theta)
        ct = math.cos(theta)
        prod = 1.0
        for i in range(3):
            li = leg_length(z, sp, cp, st, ct, r, R, i)
            legs[n, i] = li
            prod *= li
            cb = joint_angle_cosines(z, sp, cp, st, ct, r, R, i)
            for j in range(3):
                cosb[n, i, j] = cb[j]
        det[n] = det_k(z, cp, ct, st, r, R) / prod


POINT_NAMES = ("D1", "D2", "D3", "E1", "E2", "E3", "O", "O'")


def tripod_points(q: np.ndarray, r: float, R: float, h: float, x0=0.0, y0=0.0) -> np.ndarray:
    """Joint points for configurations q (N, ≥4) [z, ψ, θ, φ, ...] (SI).

    Returns (N, 2, 8, 3): [:, 0] in frame 1, [:, 1] in frame 0; points in
    :data:`POINT_NAMES` order.
    """
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    out = np.empty((q.shape[0], 2, 8, 3))
    _points_kernel(q, float(r), float(R), float(h), float(x0), float(y0), out)
    return out


def legs_and_jacobian(q: np.ndarray, r: float, R: float):
    """Leg lengths (N, 3) [m], det J (N,) [m²/rad²] (eq. 27, columns ∂/∂(z, θ, ψ): rows
    ∂l_i/∂(z, θ, ψ) in [1, m/rad, m/rad], so det K [m⁵/rad²] / (l1 l2 l3) [m³]) and
    cos β (N, 3, 3) (eqs 29-32, [i, j] = joint E_{i+1}, angle j+1) for q (N, ≥3)."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    n = q.shape[0]
    legs = np.empty((n, 3))
    det = np.empty(n)
    cosb = np.empty((n, 3, 3))
    _legs_det_kernel(q, float(r), float(R), legs, det, cosb)
    return legs, det, cosb


def frame1_transform(phi: float, x0: float = 0.0, y0: float = 0.0):
    """Pose of frame 1 in frame 0 (eq. 18): (R (3, 3), t (3,)) with p0 = R @ p1 + t."""
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    return rot, rot @ np.array([x0, 0.0, 0.0]) + np.array([0.0, y0, 0.0])


def alpha_rate_bound(psi_range, theta_range) -> float:
    """max |∂α/∂ψ|, |∂α/∂θ| over a box of platform angles [rad]: max|sin| / (1 + min cosψ cosθ).

    Raises ValueError if the box reaches cosψ cosθ = -1, where α is undefined.
    """

    def extremes(lo, hi):
        pts = [lo, hi] + [k * math.pi for k in range(-3, 4) if lo < k * math.pi < hi]
        cs = [math.cos(p) for p in pts]
        sm = (
            1.0
            if any(lo < (k + 0.5) * math.pi < hi for k in range(-4, 4))
            else max(abs(math.sin(lo)), abs(math.sin(hi)))
        )
        return min(cs), max(cs), sm

    cp_lo, cp_hi, sp_max = extremes(*psi_range)
    ct_lo, ct_hi, st_max = extremes(*theta_range)
    prod_min = min(cp_lo * ct_lo, cp_lo * ct_hi, cp_hi * ct_lo, cp_hi * ct_hi)
    if 1.0 + prod_min <= 1e-9:
        raise ValueError("platform angles reach cosψ·cosθ = -1, where α (eq. 1) is undefined")
    return max(sp_max, st_max) / (1.0 + prod_min)


def point_speed_bounds(tripod) -> np.ndarray:
    """(L_z, L_ψ, L_θ): bounds on how far any point of any tripod link (legs, platform edges,
    tool axis) moves in frame 1 per unit change of z [m/m] and ψ, θ [m/rad], over the
    tripod's angle ranges.

    The platform turns with angular rate ≤ 1 + a per unit ψ or θ, a = :func:`alpha_rate_bound`
    (M = Ry(θ)Rx(ψ)Rz(α)); O = (r/2 (M11 - M22), -r M21, z) moves by ≤ 2r(1 + a); E_i = O + M e_i
    by ≤ 3r(1 + a); O' = O + h·n by ≤ 2r(1 + a) + h (Rz leaves the normal n fixed). Leg and
    edge points are convex combinations of these and of the fixed D_i. z moves every
    platform point by exactly 1.
    """
    a = alpha_rate_bound(tripod.psi_range, tripod.theta_range)
    r, h = tripod.platform_radius, tripod.tool_offset
    lang = max(3.0 * r * (1.0 + a), 2.0 * r * (1.0 + a) + h)
    return np.array([1.0, lang, lang])
