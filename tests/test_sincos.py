"""Tests of ``kinematics.sincos``: ≤ 1 ulp against 50-digit mpmath values on random
x in [-100, 100] and on special points (0, ±0, k·π/4 and their float neighbours, where
sin or cos is near zero and the argument reduction must not cancel), plus identities."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.sincos import sincos, sincos_array

SEED = 31415
MP_DPS = 50


def ulp_errors(x: np.ndarray, got: np.ndarray, fn) -> np.ndarray:
    """|got - fn(x)| in units of the last place of the correctly rounded fn(x)."""
    out = np.empty(len(x))
    with mpmath.workdps(MP_DPS):
        for i, (xi, gi) in enumerate(zip(x.tolist(), got.tolist())):
            exact = fn(mpmath.mpf(xi))
            ulp = np.spacing(abs(float(exact))) if float(exact) != 0 else 2.0**-1074
            out[i] = float(abs(mpmath.mpf(gi) - exact) / mpmath.mpf(ulp))
    return out


def special_points() -> np.ndarray:
    k = np.arange(-127, 128)
    base = k * (math.pi / 4)  # |x| <= 99.7
    pts = [base, np.nextafter(base, np.inf), np.nextafter(base, -np.inf)]
    half = np.arange(-63, 64) * (math.pi / 2)
    pts += [half, np.array([0.0, -0.0, 100.0, -100.0, 1e-300, -1e-300, 5e-324, 1e-8])]
    return np.unique(np.concatenate(pts))


def test_random_within_one_ulp():
    x = np.random.default_rng(SEED).uniform(-100, 100, 50_000)
    s, c = sincos_array(x)
    assert ulp_errors(x, s, mpmath.sin).max() <= 1.0
    assert ulp_errors(x, c, mpmath.cos).max() <= 1.0


def test_small_arguments_within_one_ulp():
    rng = np.random.default_rng(SEED + 1)
    x = rng.choice([-1, 1], 3000) * 10.0 ** rng.uniform(-12, 0.3, 3000)
    s, c = sincos_array(x)
    assert ulp_errors(x, s, mpmath.sin).max() <= 1.0
    assert ulp_errors(x, c, mpmath.cos).max() <= 1.0


def test_special_points_within_one_ulp():
    """Next to the zeros k·π/2 the result is tiny: a reduction by π/2 to only ~86 bits
    would be off by ~10⁹ ulp there."""
    x = special_points()
    s, c = sincos_array(x)
    assert ulp_errors(x, s, mpmath.sin).max() <= 1.0
    assert ulp_errors(x, c, mpmath.cos).max() <= 1.0
    s0, c0 = sincos_array(np.array([0.0, -0.0]))
    assert s0[0] == 0.0 and c0[0] == 1.0
    assert math.copysign(1.0, s0[1]) == -1.0  # sin(-0) = -0


def test_identities_and_numpy():
    x = np.random.default_rng(SEED + 2).uniform(-100, 100, 200_000)
    s, c = sincos_array(x)
    assert np.abs(s * s + c * c - 1).max() <= 4e-16
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16  # both ≤ 1 ulp of values ≤ 1
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16
    sm, cm = sincos_array(-x)
    assert np.array_equal(sm, -s) and np.array_equal(cm, c)  # odd / even exactly


def test_scalar_and_array_agree():
    x = np.random.default_rng(SEED + 3).uniform(-100, 100, 200)
    s, c = sincos_array(x)
    for xi, si, ci in zip(x, s, c):
        assert sincos(xi) == (si, ci)
    s2, c2 = sincos_array(x.reshape(20, 10))  # any shape, flattened
    assert np.array_equal(s2, s) and np.array_equal(c2, c)


@settings(max_examples=300, deadline=None)
@given(st.floats(-100, 100, allow_nan=False))
def test_hypothesis_one_ulp(x):
    s, c = sincos_array(np.array([x]))
    assert ulp_errors(np.array([x]), s, mpmath.sin)[0] <= 1.0
    assert ulp_errors(np.array([x]), c, mpmath.cos)[0] <= 1.0


@pytest.mark.slow
def test_random_within_one_ulp_many():
    x = np.random.default_rng(SEED + 4).uniform(-100, 100, 200_000)
    s, c = sincos_array(x)
    assert ulp_errors(x, s, mpmath.sin).max() <= 1.0
    assert ulp_errors(x, c, mpmath.cos).max() <= 1.0
