"""Tests of ``kinematics.tripod`` (paper eqs 1-25, 27, 29-32).

Structural invariants on random poses with |ψ|, |θ| ≤ 95° (E_i in its leg's vertical
plane, platform side √3·r, |OE_i| = r, O' = O + h·normal, legs = |E_i - D_i|), the naive
matrix-product tripod of ``tests/naive.py``, the printed formulas (7), (14)-(16), (19)-(22)
with their documented typo fixes, continuity of α across cosψ + cosθ = 0, det J against
complex-step (|ψ|, |θ| < 89°) and 8th-order central differences (anywhere), its closed
form at the home pose, and the joint-angle cosines (29)-(32).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.params import DEG, MM
from kinematics.tripod import (
    LEG_DIRS,
    alpha_derivatives,
    det3,
    det_k,
    frame1_transform,
    jacobian_rows,
    leg_plane,
    legs_and_jacobian,
    platform_alpha,
    platform_centre,
    platform_joint,
    platform_rotation,
    tool_point,
    tool_point_closed,
    tripod_points,
)

try:
    import naive
except ImportError:  # tests/ made a package
    from tests import naive

SEED = 1105
R, r, H = 400 * MM, 100 * MM, 100 * MM  # the paper's tripod (Section 6)
SQ3 = math.sqrt(3.0)


def random_poses(rng, n, max_angle=95 * DEG):
    """q (n, 4): z in [0, 700] mm, ψ, θ in ±max_angle, φ in [0°, 90°]."""
    return np.column_stack(
        [
            rng.uniform(0, 0.7, n),
            rng.uniform(-max_angle, max_angle, n),
            rng.uniform(-max_angle, max_angle, n),
            rng.uniform(0, math.pi / 2, n),
        ]
    )


@pytest.fixture(scope="module")
def poses():
    return random_poses(np.random.default_rng(SEED), 200_000)


# ----------------------------------------------------------------------------------------
# structure


def test_structural_invariants(poses):
    pts = tripod_points(poses, r, R, H)[:, 0]
    d, e, o, tool = pts[:, 0:3], pts[:, 3:6], pts[:, 6], pts[:, 7]
    u = np.array(LEG_DIRS)
    # D_i on the base circle at 0°, 120°, 240° (eq. 13), in the plane z1 = 0
    assert np.abs(d - np.concatenate([R * u, np.zeros((3, 1))], axis=1)).max() <= 4e-16
    # E_i in the vertical plane through D_i and the Z1 axis: zero component across u_i
    across = e[:, :, 1] * u[:, 0] - e[:, :, 0] * u[:, 1]
    assert np.abs(across).max() <= 4e-16
    # an equilateral platform of side √3·r with centre O, |OE_i| = r
    for i in range(3):
        side = np.linalg.norm(e[:, (i + 1) % 3] - e[:, i], axis=1)
        assert np.abs(side - SQ3 * r).max() <= 1e-15
        assert np.abs(np.linalg.norm(e[:, i] - o, axis=1) - r).max() <= 1e-15
    assert np.abs(e.mean(axis=1) - o).max() <= 4e-16
    assert np.abs(o[:, 2] - poses[:, 0]).max() == 0.0  # z1 is the input z
    # O' at distance h from O along the platform normal (E2 - E1) x (E3 - E1)
    nrm = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    assert np.abs(tool - o - H * nrm).max() <= 4e-16
    # legs are the 3-D distances |E_i - D_i| (eq. 9)
    legs, _, _ = legs_and_jacobian(poses, r, R)
    assert np.abs(legs - np.linalg.norm(e - d, axis=2)).max() <= 1e-15


def test_against_naive_matrix_products(poses):
    x0, y0 = 0.05, -0.12
    pts = tripod_points(poses, r, R, H, x0, y0)
    z, psi, theta, phi = poses.T
    ref1 = naive.tripod_frame1(z, psi, theta, r, R, H, "atan2")
    ref0 = naive.tripod_frame0(z, psi, theta, phi, r, R, H, x0, y0)
    assert np.abs(pts[:, 0] - ref1).max() <= 1e-15
    assert np.abs(pts[:, 1] - ref0).max() <= 1e-15
    # frame 0 = the 4×4 matrix of eq. (18) applied to the kernel's own frame-1 points
    assert np.abs(naive.apply(naive.m_1_0(phi, x0, y0), pts[:, 0]) - pts[:, 1]).max() <= 1e-15
    legs, _, _ = legs_and_jacobian(poses, r, R)
    assert np.abs(legs - naive.legs(z, psi, theta, r, R, "atan2")).max() <= 1e-15
    # inside ±90° the printed arctan branch of eq. (1) gives the same points
    inner = np.all(np.abs(poses[:, 1:3]) < 89 * DEG, axis=1)
    ref_atan = naive.tripod_frame1(z[inner], psi[inner], theta[inner], r, R, H, "atan")
    assert np.abs(pts[inner, 0] - ref_atan).max() <= 1e-15


def test_frame1_transform_is_eq_18():
    rng = np.random.default_rng(SEED + 1)
    for phi, x0, y0 in rng.uniform([-1.6, -1, -1], [1.6, 1, 1], (20, 3)):
        rot, t = frame1_transform(phi, x0, y0)
        m = naive.m_1_0(phi, x0, y0)[0]
        assert np.abs(rot - m[:3, :3]).max() <= 4e-16
        assert np.abs(t - m[:3, 3]).max() <= 4e-16
        assert np.abs(rot @ rot.T - np.eye(3)).max() <= 1e-15


def test_printed_formulas(poses):
    """Eqs (7), (14)-(16), (19)-(22) as printed (with the documented fixes)."""
    q = poses[:50_000]
    z, psi, theta, phi = q.T
    x0 = 0.07
    pts = tripod_points(q, r, R, H, x0, 0.0)
    o = pts[:, 0, 6]
    x1, y1 = o[:, 0], o[:, 1]
    sp, cp, st_, ct = np.sin(psi), np.cos(psi), np.sin(theta), np.cos(theta)
    a = np.arctan2(sp * st_, cp + ct)  # eq. (1), continuous branch
    sa, ca = np.sin(a), np.cos(a)
    # eqs (2)-(3)
    assert np.abs(x1 - r / 2 * (ct * ca + sp * st_ * sa - cp * ca)).max() <= 4e-16
    assert np.abs(y1 + r * cp * sa).max() <= 4e-16
    # eq. (7): O' in frame 1
    tool1 = np.column_stack([x1 + st_ * cp * H, y1 - sp * H, z + ct * cp * H])
    assert np.abs(pts[:, 0, 7] - tool1).max() <= 4e-16
    # eq. (19): O' in frame 0
    c, s = np.cos(phi), np.sin(phi)
    tool0 = np.column_stack(
        [
            c * (x1 + x0 + st_ * cp * H) - s * (z + ct * cp * H),
            y1 - sp * H,
            c * (z + ct * cp * H) + s * (x1 + x0 + st_ * cp * H),
        ]
    )
    assert np.abs(pts[:, 1, 7] - tool0).max() <= 1e-15
    # eqs (20)-(22): D_i in frame 0 (y0 = 0)
    d0 = pts[:, 1, 0:3]
    assert np.abs(d0[:, 0] - np.column_stack([c * (R + x0), 0 * c, s * (R + x0)])).max() <= 4e-16
    for i, yy in ((1, 0.5 * SQ3 * R), (2, -0.5 * SQ3 * R)):
        want = np.column_stack([c * (x0 - 0.5 * R), yy + 0 * c, s * (x0 - 0.5 * R)])
        assert np.abs(d0[:, i] - want).max() <= 4e-16
    # eqs (14)-(16) with M from eq. (6) (M31 with sin α, not the printed sin φ)
    m11, m12 = ct * ca + sp * st_ * sa, -ct * sa + sp * st_ * ca
    m21, m22 = cp * sa, cp * ca
    m31, m32 = -st_ * ca + sp * ct * sa, st_ * sa + sp * ct * ca
    l1 = np.sqrt((x1 + m11 * r - R) ** 2 + (z + m31 * r) ** 2)
    l2 = np.sqrt(
        (x1 - 0.5 * r * (m11 - SQ3 * m12) + 0.5 * R) ** 2
        + (y1 - 0.5 * r * (m21 - SQ3 * m22) - SQ3 / 2 * R) ** 2
        + (z - 0.5 * r * (m31 - SQ3 * m32)) ** 2
    )
    l3_printed_y = y1 - 0.5 * r * (m21 + SQ3 * m22) - SQ3 / 2 * R
    l3_fixed_y = y1 - 0.5 * r * (m21 + SQ3 * m22) + SQ3 / 2 * R
    rest = (x1 - 0.5 * r * (m11 + SQ3 * m12) + 0.5 * R) ** 2 + (
        z - 0.5 * r * (m31 + SQ3 * m32)
    ) ** 2
    legs, _, _ = legs_and_jacobian(q, r, R)
    assert np.abs(legs[:, 0] - l1).max() <= 1e-15
    assert np.abs(legs[:, 1] - l2).max() <= 1e-15
    assert np.abs(legs[:, 2] - np.sqrt(rest + l3_fixed_y**2)).max() <= 1e-15
    # the printed sign of the y term of eq. (16) is a typo: it is not the leg length
    # (the two agree only where E3 crosses the plane y1 = 0)
    assert np.mean(np.abs(legs[:, 2] - np.sqrt(rest + l3_printed_y**2)) > 1e-3) > 0.95


def test_alpha_continuous_across_the_branch_line():
    """cosψ + cosθ = 0 on θ = ±(180° - |ψ|): the printed arctan jumps by 180° there, the
    points (atan2 branch) move continuously."""
    rng = np.random.default_rng(SEED + 2)
    n = 2000
    psi = rng.uniform(85, 95, n) * DEG * rng.choice([-1, 1], n)
    theta = (np.pi - np.abs(psi)) * rng.choice([-1, 1], n)
    step = 1e-7
    pts = []
    for dt in (-step, step):
        q = np.column_stack([rng.uniform(0.2, 0.6, n) * 0 + 0.4, psi, theta + dt, 0 * psi])
        pts.append(tripod_points(q, r, R, H)[:, 0])
    jump = np.abs(pts[1] - pts[0]).max(axis=(1, 2))
    assert jump.max() <= 10 * r * 2 * step  # Lipschitz, no 180° flip
    a_minus = np.array([platform_alpha(p, t - step) for p, t in zip(psi, theta)])
    a_plus = np.array([platform_alpha(p, t + step) for p, t in zip(psi, theta)])
    assert np.abs(a_plus - a_minus).max() <= 10 * 2 * step
    # the printed form does flip (sanity of the test)
    flip = naive.alpha(psi, theta + step, "atan") - naive.alpha(psi, theta - step, "atan")
    assert np.abs(np.abs(flip) - np.pi).max() <= 1e-5
    # a dense sweep through the line: consecutive poses never jump
    t = np.linspace(80, 100, 20001) * DEG
    q = np.column_stack([0.4 + 0 * t, 0 * t + 92 * DEG, t, 0 * t])
    p = tripod_points(q, r, R, H)[:, 0]
    assert np.abs(np.diff(p, axis=0)).max() <= 10 * r * (t[1] - t[0])


# ----------------------------------------------------------------------------------------
# det J (eq. 27)


def _hadamard(j):
    """Product of row norms: |det J| ≤ it; the natural scale of det errors."""
    return np.prod(np.linalg.norm(j, axis=2), axis=1)


def test_det_against_complex_step(poses):
    q = poses[np.all(np.abs(poses[:, 1:3]) < 89 * DEG, axis=1)][:50_000]
    z, psi, theta = q[:, 0], q[:, 1], q[:, 2]
    legs, det, _ = legs_and_jacobian(q, r, R)
    jac = naive.jacobian_complex_step(z, psi, theta, r, R)
    ref = np.linalg.det(jac)
    assert np.max(np.abs(det - ref) / _hadamard(jac)) <= 1e-13
    big = np.abs(ref) > 1e-3 * _hadamard(jac)
    assert np.max(np.abs(det[big] - ref[big]) / np.abs(ref[big])) <= 1e-10
    # the rows themselves: ∂l_i/∂q = K_i / l_i
    k = np.array([jacobian_rows(p, t, zz, r, R) for zz, p, t in q[:2000, :3]]).reshape(-1, 3, 3)
    rows = k / legs[:2000, :, None]
    assert np.abs(rows - jac[:2000]).max() <= 1e-13


def test_det_unit_is_m2_per_rad2(poses):
    """Dimensional analysis of det J: scaling every length (z, r, R) by k scales the rows
    ∂l_i/∂(z, θ, ψ) by (1, k, k), so det J [m²/rad²] by k² — not k (m/rad²) nor k³."""
    q = poses[:5000].copy()
    _, det, _ = legs_and_jacobian(q, r, R)
    for k in (0.5, 2.0, 1000.0):
        qk = q.copy()
        qk[:, 0] *= k
        _, det_k_, _ = legs_and_jacobian(qk, k * r, k * R)
        scale = np.abs(det).max()
        assert np.max(np.abs(det_k_ - k**2 * det)) <= 1e-12 * k**2 * scale
    # the same from the finite-difference Jacobian in mm: 10⁶ times the value in m
    jac_mm = naive.jacobian_fd(q[:200, 0] / MM, q[:200, 1], q[:200, 2], r / MM, R / MM)
    assert np.linalg.det(jac_mm) == pytest.approx(det[:200] / MM**2, rel=1e-6, abs=1e-6)


def test_det_against_finite_differences(poses):
    """Anywhere in |ψ|, |θ| ≤ 95° (atan2 branch), 8th-order central differences."""
    q = poses[:30_000]
    _, det, _ = legs_and_jacobian(q, r, R)
    jac = naive.jacobian_fd(q[:, 0], q[:, 1], q[:, 2], r, R)
    assert np.max(np.abs(det - np.linalg.det(jac)) / _hadamard(jac)) <= 1e-9
    outer = np.any(np.abs(q[:, 1:3]) > 90 * DEG, axis=1)
    assert outer.sum() > 1000  # the region past 90° is covered


def _closed_vs_matrix(q, rr, RR):
    """Largest |det_k - det3(jacobian_rows)| / (Hadamard bound of the rows + 1e-5 m³: both
    round to ~1e-20 m³ where the bound is tiny), and largest |leg_plane - (E_i·u_i, E_i·Z1)|
    with E_i from platform_joint, over poses q (n, >=3)."""
    err_det = err_leg = 0.0
    for z, psi, theta in q[:, :3]:
        k = np.array(jacobian_rows(psi, theta, z, rr, RR)).reshape(3, 3)
        closed = det_k(z, math.cos(psi), math.cos(theta), math.sin(theta), rr, RR)
        scale = _hadamard(k[None])[0] + 1e-5
        err_det = max(err_det, abs(closed - det3(tuple(k.ravel()))) / scale)
        m = platform_rotation(psi, theta)
        o = platform_centre(m, z, rr)
        sc = (math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta))
        for i in range(3):
            e = platform_joint(m, o, rr, i)
            want = (e[0] * LEG_DIRS[i][0] + e[1] * LEG_DIRS[i][1], e[2])
            got = leg_plane(z, *sc, rr, i)
            err_leg = max(err_leg, abs(got[0] - want[0]), abs(got[1] - want[1]))
        # O' (its closed form takes the same h as r here: any length works)
        want, got = tool_point(m, o, rr), tool_point_closed(z, *sc, rr, rr)
        err_leg = max(err_leg, *(abs(g - w) for g, w in zip(got, want, strict=True)))
    return err_det, err_leg


def test_closed_forms_equal_the_matrix_formulas(poses):
    """det_k (det K in closed form), leg_plane (E_i in its leg plane) and tool_point_closed
    against the rows' determinant, platform_joint and tool_point, |ψ|, |θ| <= 95°; the legs
    and cosines built on leg_plane are checked against the naive matrix products above and
    below."""
    err_det, err_leg = _closed_vs_matrix(poses[:20_000], r, R)
    assert err_det <= 1e-14
    assert err_leg <= 1e-15


def test_singular_on_psi_90():
    """det_k's factor cos ψ: the rows' own determinant vanishes on the planes ψ = ±90°
    (every z, θ), and changes sign across them at poses where Q does not vanish."""
    rng = np.random.default_rng(SEED + 9)
    for z, theta in zip(rng.uniform(0.05, 0.7, 300), rng.uniform(-1.6, 1.6, 300)):
        for psi in (math.pi / 2, -math.pi / 2):
            k = np.array(jacobian_rows(psi, theta, z, r, R)).reshape(3, 3)
            assert abs(det3(tuple(k.ravel()))) <= 1e-14 * _hadamard(k[None])[0] + 1e-18
        eps = 1e-4
        below = det3(jacobian_rows(math.pi / 2 - eps, theta, z, r, R))
        above = det3(jacobian_rows(math.pi / 2 + eps, theta, z, r, R))
        q = det_k(z, math.cos(math.pi / 2 - eps), math.cos(theta), math.sin(theta), r, R)
        if abs(q) > 1e-12:
            assert below * above < 0


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 0.7), st.floats(-95 * DEG, 95 * DEG), st.floats(-95 * DEG, 95 * DEG),
       st.floats(0.02, 0.3), st.floats(0.05, 0.8))  # fmt: skip
def test_hypothesis_closed_forms(z, psi, theta, rr, RR):
    err_det, err_leg = _closed_vs_matrix(np.array([[z, psi, theta]]), rr, RR)
    assert err_det <= 1e-14
    assert err_leg <= 1e-15


def test_alpha_derivatives_against_complex_step():
    rng = np.random.default_rng(SEED + 3)
    psi, theta = rng.uniform(-89, 89, (2, 5000)) * DEG
    h = 1e-30
    da_dpsi = naive.alpha(psi + 1j * h, theta + 0j).imag / h
    da_dtheta = naive.alpha(psi + 0j, theta + 1j * h).imag / h
    got = np.array(
        [alpha_derivatives(math.sin(p), math.cos(p), math.sin(t), math.cos(t)) for p, t in
         zip(psi, theta)]
    )  # fmt: skip
    assert np.abs(got[:, 0] - da_dpsi).max() <= 1e-14
    assert np.abs(got[:, 1] - da_dtheta).max() <= 1e-14


@pytest.mark.parametrize(("rr", "RR"), [(r, R), (0.05, 0.3), (0.2, 0.25)])
def test_det_at_home_pose(rr, RR):
    """ψ = θ = 0: J = (z/l)·[1, -r·cos(120°i), r·sin(120°i)] (columns z, θ, ψ), so
    det J = -(z/l)³·r²·3√3/2 with l = √((R - r)² + z²): negative, as Section 6 keeps."""
    z = np.linspace(0.01, 0.7, 70)
    q = np.column_stack([z, 0 * z, 0 * z])
    _, det, _ = legs_and_jacobian(q, rr, RR)
    ell = np.sqrt((RR - rr) ** 2 + z**2)
    want = -((z / ell) ** 3) * rr**2 * 3 * SQ3 / 2
    assert np.all(det < 0)
    assert np.abs(det - want).max() <= 1e-15
    assert abs(det[np.argmin(np.abs(z - 0.5))] - want[np.argmin(np.abs(z - 0.5))]) <= 1e-15
    # the sign convention of jacobian_rows: with eq. (27)'s printed column order (z, ψ, θ)
    # the same determinant is positive (complex-step reference, columns swapped)
    jac = naive.jacobian_complex_step(z, 0 * z, 0 * z, rr, RR)
    assert np.abs(np.linalg.det(jac) - want).max() <= 1e-15
    printed_order = jac[:, :, [0, 2, 1]]
    assert np.abs(np.linalg.det(printed_order) + want).max() <= 1e-15


def test_paper_home_value():
    """z = 500 mm, R = 400, r = 100 mm: det J = -(0.5/√0.34)³·0.01·3√3/2 ≈ -0.0163811."""
    _, det, _ = legs_and_jacobian(np.array([[0.5, 0.0, 0.0]]), r, R)
    assert det[0] == pytest.approx(-((0.5 / math.sqrt(0.34)) ** 3) * 0.01 * 1.5 * SQ3, 1e-14)
    assert det[0] == pytest.approx(-0.0163811, abs=1e-7)


# ----------------------------------------------------------------------------------------
# joint angles (eqs 29-32)


def test_joint_angle_cosines_against_naive(poses):
    q = poses[:100_000]
    _, _, cosb = legs_and_jacobian(q, r, R)
    ref = naive.joint_angle_cosines(q[:, 0], q[:, 1], q[:, 2], r, R)
    assert np.abs(cosb - ref).max() <= 1e-14
    assert np.all(np.abs(cosb) <= 1 + 1e-14)
    # the angles: naive arccos of the printed formulas (denominators √3·r·l_i and r·l_i)
    beta = np.arccos(np.clip(cosb, -1, 1))
    ref_beta = naive.joint_angles(q[:, 0], q[:, 1], q[:, 2], r, R)
    well = np.abs(ref) < 0.999  # away from 0° and 180°, where arccos amplifies rounding
    assert np.abs(beta - ref_beta)[well].max() <= 1e-13
    assert np.abs(beta - ref_beta).max() <= 1e-7


def test_joint_angles_at_home_pose():
    """ψ = θ = 0: cos β^(2) = -(R - r)/l (leg vs E→O), cos β^(1, 3) = -(√3/2)(R - r)/l.
    The printed denominators √3·R·l and R·l would scale these by r/R."""
    z = np.linspace(0.05, 0.7, 14)
    _, _, cosb = legs_and_jacobian(np.column_stack([z, 0 * z, 0 * z]), r, R)
    ell = np.sqrt((R - r) ** 2 + z**2)
    assert np.abs(cosb[:, :, 1] + ((R - r) / ell)[:, None]).max() <= 1e-15
    assert np.abs(cosb[:, :, [0, 2]] + (SQ3 / 2 * (R - r) / ell)[:, None, None]).max() <= 1e-15


_angle = st.floats(-95 * DEG, 95 * DEG)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.0, 0.7), _angle, _angle, st.floats(0.0, math.pi / 2),
    st.floats(0.02, 0.3), st.floats(0.05, 0.8), st.floats(0.0, 0.3),
)  # fmt: skip
def test_hypothesis_tripod(z, psi, theta, phi, rr, RR, hh):
    q = np.array([[z, psi, theta, phi]])
    pts = tripod_points(q, rr, RR, hh)
    ref1 = naive.tripod_frame1(z, psi, theta, rr, RR, hh, "atan2")
    ref0 = naive.tripod_frame0(z, psi, theta, phi, rr, RR, hh)
    assert np.abs(pts[:, 0] - ref1).max() <= 1e-15
    assert np.abs(pts[:, 1] - ref0).max() <= 1e-15
    legs, det, _ = legs_and_jacobian(q, rr, RR)
    e = pts[0, 0, 3:6]
    assert np.abs(np.linalg.norm(e - pts[0, 0, 0:3], axis=1) - legs[0]).max() <= 1e-15
    assert np.all(np.abs(np.linalg.norm(e - pts[0, 0, 6], axis=1) - rr) <= 1e-15)
