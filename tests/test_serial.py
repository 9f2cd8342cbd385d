"""Tests of ``kinematics.serial``: eqs (54)-(55) and the arm's placement in the cell.

Against the printed sums (``tests/naive.py``), link lengths preserved, all points in the
vertical plane through A' at angle lambda_sign·λ + plane_offset, θ1 measured from the
horizontal, and :func:`serial_frame_transform` / :func:`serial_frame_pose` consistent
with :func:`serial_points`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.config import load_scene
from kinematics.params import DEG, MM
from kinematics.serial import (
    planar_points,
    serial_frame_pose,
    serial_frame_transform,
    serial_points,
)

try:
    import naive
except ImportError:  # tests/ made a package
    from tests import naive

SEED = 5455
S = (400 * MM, 265 * MM, 35 * MM)  # Section 7
BASE_H = -300 * MM


def random_q(rng, n, full_circle=False):
    """q (n, 10) with the serial joints in the paper's limits (θ1, θ2 ∈ [30°, 60°],
    θ3 ∈ ±180°) or anywhere (full_circle), x_s, y_s ±600 mm, λ ±180°."""
    q = np.zeros((n, 10))
    if full_circle:
        q[:, 4:7] = rng.uniform(-math.pi, math.pi, (n, 3))
    else:
        q[:, 4:6] = rng.uniform(30 * DEG, 60 * DEG, (n, 2))
        q[:, 6] = rng.uniform(-math.pi, math.pi, n)
    q[:, 7:9] = rng.uniform(-0.6, 0.6, (n, 2))
    q[:, 9] = rng.uniform(-math.pi, math.pi, n)
    return q


def test_against_printed_sums():
    rng = np.random.default_rng(SEED)
    for full in (False, True):
        q = random_q(rng, 100_000, full)
        for offset, sign in ((0.0, 1.0), (0.3, 1.0), (0.3, -1.0)):
            got = serial_points(q, S, BASE_H, offset, sign)
            want = naive.serial_frame0(q, S, BASE_H, offset, sign)
            assert np.abs(got - want).max() <= 4e-16


def test_planar_points_literal():
    """f1, f2 of eqs (54)-(55) for k = 1, 2, 3 links at a few exact angles."""
    t1, t2, t3 = 30 * DEG, 35 * DEG, -20 * DEG
    pts = planar_points(t1, t2, t3, *S)
    assert pts[0] == (0.0, 0.0)
    want = [
        (S[0] * math.cos(t1), S[0] * math.sin(t1)),
        (S[0] * math.cos(t1) + S[1] * math.cos(t1 + t2),
         S[0] * math.sin(t1) + S[1] * math.sin(t1 + t2)),
        (S[0] * math.cos(t1) + S[1] * math.cos(t1 + t2) + S[2] * math.cos(t1 + t2 + t3),
         S[0] * math.sin(t1) + S[1] * math.sin(t1 + t2) + S[2] * math.sin(t1 + t2 + t3)),
    ]  # fmt: skip
    for k in range(3):
        assert pts[k + 1][0] == pytest.approx(want[k][0], abs=1e-16)
        assert pts[k + 1][1] == pytest.approx(want[k][1], abs=1e-16)
    # straight up: θ1 = 90°, θ2 = θ3 = 0 -> G = (0, Σ s)
    up = planar_points(math.pi / 2, 0.0, 0.0, *S)
    assert abs(up[3][0]) <= 1e-16 and abs(up[3][1] - sum(S)) <= 1e-15


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_link_lengths_and_plane(sign):
    rng = np.random.default_rng(SEED + 1)
    q = random_q(rng, 100_000, full_circle=True)
    offset = -0.7
    pts = serial_points(q, S, BASE_H, offset, sign)
    a = pts[:, 0]
    # A' at (x_s, y_s, base_height)
    assert np.abs(a - np.column_stack([q[:, 7], q[:, 8], 0 * q[:, 7] + BASE_H])).max() == 0.0
    for k in range(3):
        length = np.linalg.norm(pts[:, k + 1] - pts[:, k], axis=1)
        assert np.abs(length - S[k]).max() <= 4e-16
    # every point in the vertical plane through A' with horizontal direction
    # u(sign·λ + offset)
    ang = sign * q[:, 9] + offset
    normal = np.column_stack([-np.sin(ang), np.cos(ang), 0 * ang])
    for k in range(4):
        assert np.abs(np.sum((pts[:, k] - a) * normal, axis=1)).max() <= 4e-16
    # θ1 from the horizontal: A'B' = s1 (cos θ1 u + sin θ1 Z0)
    u = np.column_stack([np.cos(ang), np.sin(ang), 0 * ang])
    ab = pts[:, 1] - a
    assert np.abs(np.sum(ab * u, axis=1) - S[0] * np.cos(q[:, 4])).max() <= 4e-16
    assert np.abs(ab[:, 2] - S[0] * np.sin(q[:, 4])).max() <= 4e-16
    # the relative link angles are θ2 and θ3 (signed, in the plane)
    for k, col in ((1, 5), (2, 6)):
        v1 = pts[:, k] - pts[:, k - 1]
        v2 = pts[:, k + 1] - pts[:, k]
        c1 = np.column_stack([np.sum(v1 * u, axis=1), v1[:, 2]])
        c2 = np.column_stack([np.sum(v2 * u, axis=1), v2[:, 2]])
        rel = np.arctan2(c1[:, 0] * c2[:, 1] - c1[:, 1] * c2[:, 0], np.sum(c1 * c2, axis=1))
        diff = np.angle(np.exp(1j * (rel - q[:, col])))
        assert np.abs(diff).max() <= 1e-13


def test_frame_transform_matches_points():
    rng = np.random.default_rng(SEED + 2)
    q = random_q(rng, 500)
    offset, sign = 0.25, -1.0
    pts = serial_points(q, S, BASE_H, offset, sign)
    for i in range(len(q)):
        rot, t = serial_frame_transform(q[i, 7], q[i, 8], q[i, 9], BASE_H, offset, sign)
        f = planar_points(q[i, 4], q[i, 5], q[i, 6], *S)
        for k in range(4):
            p = rot @ np.array([f[k][0], 0.0, f[k][1]]) + t
            assert np.abs(p - pts[i, k]).max() <= 4e-16
        assert np.abs(rot @ rot.T - np.eye(3)).max() <= 1e-15


def test_scene_mounting():
    """serial_frame_pose uses the scene's mounting (base height, offset, λ sign)."""
    ss = load_scene().serial
    q = random_q(np.random.default_rng(SEED + 4), 200)
    pts = serial_points(q, ss.link_lengths, ss.base_height, ss.plane_offset, ss.lambda_sign)
    for i in range(len(q)):
        rot, t = serial_frame_pose(ss, q[i, 7], q[i, 8], q[i, 9])
        f = planar_points(q[i, 4], q[i, 5], q[i, 6], *ss.link_lengths)
        p = np.array([rot @ np.array([fk[0], 0.0, fk[1]]) + t for fk in f])
        assert np.abs(p - pts[i]).max() <= 4e-16
    # λ -> -λ mirrors the arm's direction when lambda_sign flips
    flipped = q.copy()
    flipped[:, 9] *= -1
    other = serial_points(flipped, ss.link_lengths, ss.base_height, ss.plane_offset,
                          -ss.lambda_sign)  # fmt: skip
    assert np.abs(other - pts).max() <= 4e-16


def test_invariant_under_full_turns_of_lambda():
    rng = np.random.default_rng(SEED + 3)
    q = random_q(rng, 10_000)
    q2 = q.copy()
    q2[:, 9] += 2 * math.pi
    assert np.abs(serial_points(q, S, BASE_H) - serial_points(q2, S, BASE_H)).max() <= 1e-14


_ang = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(
    _ang, _ang, _ang, st.floats(-1, 1), st.floats(-1, 1), _ang, st.floats(-1, 1),
    st.sampled_from([-1.0, 1.0]),
)  # fmt: skip
def test_hypothesis_serial(t1, t2, t3, xs, ys, lam, off, sign):
    q = np.array([[0, 0, 0, 0, t1, t2, t3, xs, ys, lam]], dtype=float)
    got = serial_points(q, S, BASE_H, off, sign)
    assert np.abs(got - naive.serial_frame0(q, S, BASE_H, off, sign)).max() <= 1e-15
    reach = np.linalg.norm(got[0, 3] - got[0, 0])
    assert reach <= sum(S) + 1e-15
