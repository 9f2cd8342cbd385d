"""Planar 3-link serial arm, paper eqs (54)-(55), and its placement in the cell.

Generic ``@njit`` scalar formulas (float64 or :class:`coverings.interval.Interval`).
Mounting convention (the paper leaves it open; see :class:`kinematics.params.SerialParams`
and the README): the base joint A' is at (x_s, y_s, base_height) in frame 0 and the arm
moves in the vertical plane through A' with horizontal unit vector
u = (cos a, sin a, 0) with a = :func:`arm_angle` (s_λ·λ + plane_offset, s_λ = ±1); θ1 is
measured from the horizontal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Names of the planar joint points returned by :func:`planar_points`.
SERIAL_POINT_NAMES = ("A'", "B'", "C'", "G")  # base joint, elbow, wrist, gripper tip


@njit(cache=True, error_model="numpy", fastmath=False)
def planar_points(t1, t2, t3, s1, s2, s3):
    """Joint points in the arm's plane, eqs (54)-(55): partial sums of
    s_i (cos Σθ_j, sin Σθ_j). Returns ((0,0), (f1,f2) after link 1, 2, 3) [m]."""
    a2 = t1 + t2
    a3 = a2 + t3
    return planar_points_from_sincos(
        math.cos(t1), math.sin(t1), math.cos(a2), math.sin(a2), math.cos(a3), math.sin(a3),
        s1, s2, s3,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath=False)
def planar_points_from_sincos(c1, s_1, c12, s12, c123, s123, s1, s2, s3):
    """Eqs (54)-(55) from cos/sin of the absolute link angles θ1, θ1+θ2, θ1+θ2+θ3."""
    bx = s1 * c1
    by = s1 * s_1
    cx = bx + s2 * c12
    cy = by + s2 * s12
    gx = cx + s3 * c123
    gy = cy + s3 * s123
    zero = 0.0 * c1  # A' = (0, 0), typed like the other points (float or Interval)
    return ((zero, zero), (bx, by), (cx, cy), (gx, gy))


@njit(cache=True, error_model="numpy", fastmath=False)
def place_point(f, x_s, y_s, base_height, cu, su):
    """Planar point f = (f1, f2) -> frame 0: A' + f1·u + f2·Z0, u = (cu, su, 0)."""
    return (x_s + f[0] * cu, y_s + f[0] * su, base_height + f[1])


@njit(cache=True, error_model="numpy", fastmath=False)
def arm_angle(lam, plane_offset, lambda_sign):
    """Angle [rad] of the arm's horizontal direction u in frame 0: s_λ·λ + plane_offset."""
    return lambda_sign * lam + plane_offset


@njit(cache=True, error_model="numpy", fastmath=False)
def serial_points_frame0(
    t1, t2, t3, x_s, y_s, lam, s1, s2, s3, base_height, plane_offset, lambda_sign=1.0
):
    """The four joint points (A', B', C', G) of the placed arm in frame 0 (3-tuples)."""
    f = planar_points(t1, t2, t3, s1, s2, s3)
    a = arm_angle(lam, plane_offset, lambda_sign)
    return place_planar(f, x_s, y_s, base_height, math.cos(a), math.sin(a))


@njit(cache=True, error_model="numpy", fastmath=False)
def place_planar(f, x_s, y_s, base_height, cu, su):
    """All four planar points -> frame 0 (see :func:`place_point`)."""
    return (
        place_point(f[0], x_s, y_s, base_height, cu, su),
        place_point(f[1], x_s, y_s, base_height, cu, su),
        place_point(f[2], x_s, y_s, base_height, cu, su),
        place_point(f[3], x_s, y_s, base_height, cu, su),
    )


@njit(cache=True, error_model="numpy", fastmath=False)
def _serial_kernel(q, s, base_height, plane_offset, lambda_sign, out):
    for n in range(q.shape[0]):
        pts = serial_points_frame0(
            q[n, 4], q[n, 5], q[n, 6], q[n, 7], q[n, 8], q[n, 9],
            s[0], s[1], s[2], base_height, plane_offset, lambda_sign,
        )  # fmt: skip
        for k in range(4):
            for j in range(3):
                out[n, k, j] = pts[k][j]


def serial_points(
    q: np.ndarray, link_lengths, base_height: float, plane_offset: float = 0.0,
    lambda_sign: float = 1.0,
):  # fmt: skip
    """Joint points (N, 4, 3) in frame 0 for configurations q (N, 10) (SI)."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
    out = np.empty((q.shape[0], 4, 3))
    s = np.ascontiguousarray(link_lengths, dtype=np.float64)
    _serial_kernel(q, s, float(base_height), float(plane_offset), float(lambda_sign), out)
    return out


def serial_frame_transform(
    x_s: float,
    y_s: float,
    lam: float,
    base_height: float,
    plane_offset: float = 0.0,
    lambda_sign: float = 1.0,
):
    """Pose of the arm's plane frame in frame 0: (R (3, 3), t (3,)), p0 = R @ (f1, 0, f2) + t.

    The plane frame has x along u (the arm's horizontal direction), z up, origin at A'.
    """
    a = arm_angle(lam, plane_offset, lambda_sign)
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rot, np.array([x_s, y_s, base_height])


def serial_frame_pose(serial, x_s: float, y_s: float, lam: float):
    """:func:`serial_frame_transform` with the mounting of ``serial`` (SerialParams)."""
    return serial_frame_transform(
        x_s, y_s, lam, serial.base_height, serial.plane_offset, serial.lambda_sign
    )
