"""Tests of ``kinematics.limits``: leg lengths (eq. 8), the sign of det J (eqs 27-28) and
the joint angles at E_i (eqs 29-32), against flags recomputed from ``tests/naive.py``, on
hand-made poses with known violations, and the unit-bearing ``explain()`` text."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from kinematics.limits import (
    DET_SIGN,
    FLAG_NAMES,
    JOINT_ANGLE,
    LEG_LONG,
    LEG_SHORT,
    tripod_limits,
)
from kinematics.params import DEG, MM, TripodParams
from kinematics.tripod import legs_and_jacobian

try:
    import naive
except ImportError:  # tests/ made a package
    from tests import naive

SEED = 2958
PAPER = TripodParams()


def _poses(rng, n):
    return np.column_stack([rng.uniform(0, 0.7, n), *rng.uniform(-95 * DEG, 95 * DEG, (2, n))])


def naive_flags(tp, q):
    """Flags from the naive legs, FD det J and arccos joint angles; plus a mask of the
    rows too close to a threshold to be decided in floating point."""
    z, psi, theta = q[:, 0], q[:, 1], q[:, 2]
    legs = naive.legs(z, psi, theta, tp.platform_radius, tp.base_radius, "atan2")
    jac = naive.jacobian_fd(z, psi, theta, tp.platform_radius, tp.base_radius)
    det = np.linalg.det(jac)
    beta = naive.joint_angles(z, psi, theta, tp.platform_radius, tp.base_radius)
    flags = np.zeros(len(q), dtype=np.int64)
    for i in range(3):
        flags |= np.where(legs[:, i] < tp.leg_min, LEG_SHORT << i, 0)
        flags |= np.where(legs[:, i] > tp.leg_max, LEG_LONG << i, 0)
        for j in range(3):
            out = (beta[:, i, j] < tp.joint_angle_min) | (beta[:, i, j] > tp.joint_angle_max)
            flags |= np.where(out, JOINT_ANGLE << (3 * i + j), 0)
    flags |= np.where(det * tp.det_sign > 0, 0, DET_SIGN)
    scale = np.prod(np.linalg.norm(jac, axis=2), axis=1)
    close = (
        (np.abs(legs - tp.leg_min) < 1e-12).any(axis=1)
        | (np.abs(legs - tp.leg_max) < 1e-12).any(axis=1)
        | (np.abs(beta - tp.joint_angle_min) < 1e-7).any(axis=(1, 2))
        | (np.abs(beta - tp.joint_angle_max) < 1e-7).any(axis=(1, 2))
        | (np.abs(det) < 1e-8 * scale)
    )
    return flags, close, legs, det, beta


@pytest.mark.parametrize(
    "tp",
    [PAPER, TripodParams(joint_angle_min=60 * DEG, joint_angle_max=120 * DEG, det_sign=1)],
    ids=["paper", "tight-angles-positive-det"],
)
def test_flags_against_naive(tp):
    q = _poses(np.random.default_rng(SEED), 60_000)
    rep = tripod_limits(tp, q)
    flags, close, legs, det, beta = naive_flags(tp, q)
    assert close.sum() < 20
    assert np.array_equal(rep.flags[~close], flags[~close])
    assert np.abs(rep.legs - legs).max() <= 1e-15
    assert np.abs(rep.beta - beta).max() <= 1e-7  # arccos near 0 and π is ill-conditioned
    _, det_k, _ = legs_and_jacobian(q, tp.platform_radius, tp.base_radius)
    assert np.abs(rep.det - det_k).max() <= 1e-16  # same formula, another compiled kernel
    # every flag occurs in the sample
    seen = np.bitwise_or.reduce(rep.flags)
    for bit in range(len(FLAG_NAMES)):
        if tp is PAPER and bit >= 7:
            continue  # β limits of 10°-170° are rarely hit; covered below
        assert seen & (1 << bit), FLAG_NAMES[bit]
    assert np.array_equal(rep.ok, rep.flags == 0)


def test_home_pose_is_within_limits():
    rep = tripod_limits(PAPER, [0.5, 0.0, 0.0])
    assert rep.ok[0] and rep.flags[0] == 0
    assert rep.legs[0] == pytest.approx([math.sqrt(0.34)] * 3, abs=1e-15)
    assert rep.det[0] < 0
    assert rep.explain(0, PAPER) == []


def test_legs_too_long():
    rep = tripod_limits(PAPER, [[0.6, 0.0, 0.0]])
    assert rep.flags[0] == (LEG_LONG | LEG_LONG << 1 | LEG_LONG << 2)
    text = rep.explain(0, PAPER)
    assert text[0] == "leg1 = 670.8 mm > l_max = 600 mm"
    assert len(text) == 3 and all(t.endswith("600 mm") for t in text)


def test_legs_too_short_one_leg():
    tp = dataclasses.replace(PAPER, leg_min=355 * MM)
    # tilting about X1 by ψ < 0 lowers E2 and raises E3
    rep = tripod_limits(tp, [[0.2, -20 * DEG, 0.0]])
    legs = rep.legs[0]
    assert legs[1] < 0.355 < min(legs[0], legs[2])
    assert rep.flags[0] & LEG_SHORT << 1
    assert not rep.flags[0] & (LEG_SHORT | LEG_SHORT << 2)
    (line,) = [t for t in rep.explain(0, tp) if t.startswith("leg")]
    assert line == f"leg2 = {legs[1] / MM:.1f} mm < l_min = 355 mm"


def test_det_sign():
    plus = dataclasses.replace(PAPER, det_sign=1)
    rep = tripod_limits(plus, [[0.5, 0.0, 0.0]])
    assert rep.flags[0] == DET_SIGN
    assert rep.explain(0, plus) == [f"det J = {rep.det[0]:.4g} (required > 0: singularity branch)"]
    # and a pose on the positive branch violates the paper's det J < 0
    q = _poses(np.random.default_rng(SEED + 1), 20_000)
    rep = tripod_limits(PAPER, q)
    pos = np.flatnonzero(rep.det > 0)
    assert len(pos) > 0
    assert np.all(rep.flags[pos] & DET_SIGN)
    assert any("det J" in t and "required < 0" in t for t in rep.explain(int(pos[0]), PAPER))
    # exactly singular (det = 0) is flagged whatever the required sign: z = 0
    for tp in (PAPER, plus):
        assert tripod_limits(tp, [[0.0, 0.0, 0.0]]).flags[0] & DET_SIGN


def test_joint_angle_out_of_range():
    """z = 20 mm at ψ = θ = 0: β^(2) = arccos(-(R - r)/l) ≈ 176° > 170° at every joint."""
    rep = tripod_limits(PAPER, [[0.02, 0.0, 0.0]])
    want_beta2 = math.degrees(math.acos(-0.3 / math.sqrt(0.3**2 + 0.02**2)))
    assert rep.beta[0, :, 1] == pytest.approx([want_beta2 * DEG] * 3, abs=1e-12)
    expect = 0
    for i in range(3):
        expect |= JOINT_ANGLE << (3 * i + 1)
    assert rep.flags[0] == expect
    text = rep.explain(0, PAPER)
    assert len(text) == 3
    assert text[0] == f"beta1^(2) = {want_beta2:.1f} deg outside [10, 170] deg"
    # the same angle is fine with wider limits
    wide = dataclasses.replace(PAPER, joint_angle_max=179 * DEG)
    assert tripod_limits(wide, [[0.02, 0.0, 0.0]]).flags[0] == 0


def test_explain_names_units():
    tp = TripodParams(joint_angle_min=60 * DEG, joint_angle_max=120 * DEG, leg_min=0.35)
    q = _poses(np.random.default_rng(SEED + 2), 5000)
    rep = tripod_limits(tp, q)
    for i in np.flatnonzero(rep.flags)[:500]:
        text = rep.explain(int(i), tp)
        assert len(text) == bin(int(rep.flags[i])).count("1")
        for t in text:
            if t.startswith("leg"):
                assert t.count(" mm") == 2
            elif t.startswith("beta"):
                assert t.endswith("] deg") and " deg outside [" in t
            else:
                assert t.startswith("det J = ")


def test_bad_input():
    with pytest.raises(ValueError, match="finite"):
        tripod_limits(PAPER, [[0.5, np.nan, 0.0]])
    with pytest.raises(ValueError, match=r"\(N, >=3\)"):
        tripod_limits(PAPER, [[0.5, 0.0]])
    rep = tripod_limits(PAPER, np.zeros((0, 10)))
    assert rep.flags.shape == (0,) and rep.beta.shape == (0, 3, 3)
