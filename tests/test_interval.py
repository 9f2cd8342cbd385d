"""Tests of ``coverings.interval``.

Soundness on >= 1e5 sampled points per operation (float64 point values from the same
generic jitted code and from numpy, exact values from mpmath on a few thousand points),
special values (infinite, zero, NaN bounds), the generic-formula use (tripod-like atan2),
tightness against ``mpmath.iv`` and hypothesis properties.

The module runs JIT only: the ``Interval`` extension type does not exist with
``NUMBA_DISABLE_JIT=1``.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit

from coverings.interval import (
    LIBM_ULPS,
    Interval,
    _dn,
    _step,
    _up,
    contains,
    has_nan,
    hull,
    intersects,
    interval_from_bounds,
    interval_type,
    lower,
    mid,
    sq,
    upper,
    width,
)

try:
    import naive_interval as ref
except ImportError:  # tests/ made a package
    from tests import naive_interval as ref

EPS = np.finfo(np.float64).eps
DBL_MAX = np.finfo(np.float64).max
HALF_PI = math.pi / 2
N_BOXES = 15_000  # x 8 points = 1.2e5 points per operation
SEED = 20240611

# ----------------------------------------------------------------------------------------
# Generic jitted dispatchers: the same code compiles for floats and for Interval.
# ----------------------------------------------------------------------------------------
UNARY = (
    "neg",
    "pos",
    "abs",
    "fabs",
    "sq",
    "pow0",
    "pow1",
    "pow2",
    "pow3",
    "pow4",
    "pow5",
    "powm1",
    "powm2",
    "sqrt",
    "exp",
    "log",
    "sin",
    "cos",
    "atan",
    "asin",
    "acos",
)
U = {name: i for i, name in enumerate(UNARY)}
BINARY = ("add", "sub", "mul", "div", "min", "max", "atan2")
B = {name: i for i, name in enumerate(BINARY)}
# modes of the binary kernel: Interval/Interval, Interval/float, float/Interval,
# Interval/int, int/Interval
MODES = ("II", "IF", "FI", "IN", "NI")


@njit(cache=True, error_model="numpy")
def _unary(code, x):
    if code == 0:
        return -x
    if code == 1:
        return +x
    if code == 2:
        return abs(x)
    if code == 3:
        return math.fabs(x)
    if code == 4:
        return sq(x)
    if code == 5:
        return x**0
    if code == 6:
        return x**1
    if code == 7:
        return x**2
    if code == 8:
        return x**3
    if code == 9:
        return x**4
    if code == 10:
        return x**5
    if code == 11:
        return x**-1
    if code == 12:
        return x**-2
    if code == 13:
        return math.sqrt(x)
    if code == 14:
        return math.exp(x)
    if code == 15:
        return math.log(x)
    if code == 16:
        return math.sin(x)
    if code == 17:
        return math.cos(x)
    if code == 18:
        return math.atan(x)
    if code == 19:
        return math.asin(x)
    return math.acos(x)


@njit(cache=True, error_model="numpy")
def _binary(code, a, b):
    if code == 0:
        return a + b
    if code == 1:
        return a - b
    if code == 2:
        return a * b
    if code == 3:
        return a / b
    if code == 4:
        return min(a, b)
    if code == 5:
        return max(a, b)
    return math.atan2(a, b)


@njit(cache=True)
def _iv_unary(code, lo, hi):
    out_lo = np.empty(lo.size)
    out_hi = np.empty(lo.size)
    for i in range(lo.size):
        r = _unary(code, Interval(lo[i], hi[i]))
        out_lo[i] = r.lo
        out_hi[i] = r.hi
    return out_lo, out_hi


@njit(cache=True, error_model="numpy")
def _pt_unary(code, x):
    out = np.empty(x.size)
    xf = x.ravel()
    for i in range(xf.size):
        out[i] = _unary(code, xf[i])
    return out.reshape(x.shape)


@njit(cache=True)
def _iv_binary(code, mode, alo, ahi, blo, bhi):
    out_lo = np.empty(alo.size)
    out_hi = np.empty(alo.size)
    for i in range(alo.size):
        a = Interval(alo[i], ahi[i])
        b = Interval(blo[i], bhi[i])
        if mode == 0:
            r = _binary(code, a, b)
        elif mode == 1:
            r = _binary(code, a, blo[i])
        elif mode == 2:
            r = _binary(code, alo[i], b)
        elif mode == 3:
            r = _binary(code, a, int(blo[i]))
        else:
            r = _binary(code, int(alo[i]), b)
        out_lo[i] = r.lo
        out_hi[i] = r.hi
    return out_lo, out_hi


@njit(cache=True, error_model="numpy")
def _pt_binary(code, x, y):
    out = np.empty(x.size)
    xf = x.ravel()
    yf = y.ravel()
    for i in range(xf.size):
        out[i] = _binary(code, xf[i], yf[i])
    return out.reshape(x.shape)


# ----------------------------------------------------------------------------------------
# Checking helpers
# ----------------------------------------------------------------------------------------
def assert_inside(lo, hi, v, what):
    """Every non-NaN ``v[i, j]`` lies in ``[lo[i], hi[i]]``; enclosures are proper."""
    ok = np.isnan(v) | ((lo[:, None] <= v) & (v <= hi[:, None]))
    if not ok.all():
        i, j = np.argwhere(~ok)[0]
        raise AssertionError(
            f"{what}: {int((~ok).sum())} values outside; e.g. row {i}: "
            f"[{lo[i]!r}, {hi[i]!r}] value {v[i, j]!r}"
        )
    defined = ~np.isnan(v).all(axis=1)
    nan_encl = np.isnan(lo) | np.isnan(hi)
    assert not (defined & nan_encl).any(), f"{what}: NaN enclosure where values are defined"
    assert (lo[~nan_encl] <= hi[~nan_encl]).all(), f"{what}: lo > hi"


def widened(lo, hi, n):
    for _ in range(n):
        lo = np.nextafter(lo, -np.inf)
        hi = np.nextafter(hi, np.inf)
    return lo, hi


UNARY_KINDS = {
    "sqrt": ("positive", "zero", "wide"),
    "log": ("positive", "zero", "wide"),
    "exp": ("wide", "zero", "halfpi"),
    "asin": ("unit", "zero"),
    "acos": ("unit", "zero"),
    "sin": ("halfpi", "wide", "zero", "large", "hugehalfpi"),
    "cos": ("halfpi", "wide", "zero", "large", "hugehalfpi"),
}
DEFAULT_KINDS = ("wide", "zero", "halfpi", "large")

NUMPY_UNARY = {
    "neg": np.negative,
    "pos": np.positive,
    "abs": np.abs,
    "fabs": np.fabs,
    "sq": np.square,
    "pow2": np.square,
    "sqrt": np.sqrt,
    "exp": np.exp,
    "log": np.log,
    "sin": np.sin,
    "cos": np.cos,
    "atan": np.arctan,
    "asin": np.arcsin,
    "acos": np.arccos,
}
NUMPY_BINARY = {
    "add": np.add,
    "sub": np.subtract,
    "mul": np.multiply,
    "div": np.divide,
    "min": np.minimum,
    "max": np.maximum,
    "atan2": np.arctan2,
}


def _point_unary(name, p):
    """Float point values; numba's float ``x ** -n`` raises at 0, so use numpy there."""
    if name == "powm1":
        return 1.0 / p
    if name == "powm2":
        return 1.0 / np.square(p)
    return _pt_unary(U[name], p)


def _unary_data(name):
    rng = np.random.default_rng([SEED, U[name]])
    lo, hi = ref.boxes(rng, N_BOXES, UNARY_KINDS.get(name, DEFAULT_KINDS))
    return lo, hi, ref.sample_points(rng, lo, hi)


def corner_points(rng, alo, ahi, blo, bhi, k=8):
    """Point pairs in boxes a x b, shape (n, k) each: the 4 corners, the floats just inside
    the lower corner, then uniform points."""
    px = ref.sample_points(rng, alo, ahi, k)
    py = ref.sample_points(rng, blo, bhi, k)
    px[:, :5] = np.stack([alo, ahi, alo, ahi, px[:, 2]], axis=1)
    py[:, :5] = np.stack([blo, bhi, bhi, blo, py[:, 2]], axis=1)
    return px, py


def _binary_boxes(name, rng, n):
    if name == "atan2":
        # y: around 0 (branch cut / origin), x: around 0 and negative
        ylo, yhi = ref.boxes(rng, n, ("zero", "wide", "halfpi"), width_exp=(-300, 0.5))
        xlo, xhi = ref.boxes(rng, n, ("zero", "wide", "large"), width_exp=(-300, 0.5))
        return ylo, yhi, xlo, xhi
    alo, ahi = ref.boxes(rng, n, DEFAULT_KINDS)
    blo, bhi = ref.boxes(rng, n, ("zero", "wide", "large", "halfpi"))
    return alo, ahi, blo, bhi


# ----------------------------------------------------------------------------------------
# Sampled soundness
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", UNARY)
def test_unary_sampled(name):
    lo, hi, p = _unary_data(name)
    rlo, rhi = _iv_unary(U[name], lo, hi)
    with np.errstate(all="ignore"):
        v = _point_unary(name, p)
        assert_inside(rlo, rhi, v, f"{name} (jitted float)")
        if name in NUMPY_UNARY:
            assert_inside(rlo, rhi, NUMPY_UNARY[name](p), f"{name} (numpy)")
    assert p.size >= 100_000


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", BINARY)
def test_binary_sampled(name, mode):
    rng = np.random.default_rng([SEED, 100 + B[name], MODES.index(mode)])
    n = N_BOXES
    alo, ahi, blo, bhi = _binary_boxes(name, rng, n)
    if mode in ("IN", "NI"):  # integer scalars, also beyond 2**53
        ints = rng.integers(-5, 6, n).astype(np.float64)
        big = rng.random(n) < 0.05
        ints[big] = np.ldexp(1.0, 60) * np.sign(ints[big] + 0.5)
        if mode == "IN":
            blo = bhi = ints
        else:
            alo = ahi = ints
    px, py = corner_points(rng, alo, ahi, blo, bhi)
    if mode in ("IF", "IN"):
        py = np.repeat(blo[:, None], px.shape[1], axis=1)
    if mode in ("FI", "NI"):
        px = np.repeat(alo[:, None], py.shape[1], axis=1)
    rlo, rhi = _iv_binary(B[name], MODES.index(mode), alo, ahi, blo, bhi)
    with np.errstate(all="ignore"):
        v = _pt_binary(B[name], px, py)
        assert_inside(rlo, rhi, v, f"{name}/{mode} (jitted float)")
        assert_inside(rlo, rhi, NUMPY_BINARY[name](px, py), f"{name}/{mode} (numpy)")
    assert px.size >= 100_000


def test_atan2_branch_cut_and_origin():
    """Boxes on the cut {x < 0, y = 0} and at the origin give [-pi, pi] (outward)."""
    pi_up = np.nextafter(math.pi, np.inf)
    for y, x in [
        (Interval(0.0, 1e-300), Interval(-2.0, -1.0)),
        (Interval(-0.0, 0.0), Interval(-1.0, -1.0)),
        (Interval(-1e-300, 0.0), Interval(-2.0, 3.0)),
        (Interval(-1.0, 1.0), Interval(0.0, 1.0)),
        (Interval(0.0, 0.0), Interval(0.0, 0.0)),
    ]:
        r = _binary(B["atan2"], y, x)
        assert r.lo <= -math.pi and r.hi >= math.pi
        assert r.lo >= -pi_up * (1 + 4 * EPS) and r.hi <= pi_up * (1 + 4 * EPS)
    # just above the cut: continuous piece, attained at corners, near pi
    r = _binary(B["atan2"], Interval(1e-300, 1e-200), Interval(-2.0, -1.0))
    assert r.hi >= math.pi and r.hi <= pi_up and r.lo > 3.14
    # x >= 0 touching origin only on x = 0 but y > 0: fine
    r = _binary(B["atan2"], Interval(1.0, 2.0), Interval(0.0, 0.0))
    assert contains(r, math.pi / 2)


def test_sin_cos_extremes_exact():
    r = _unary(U["sin"], Interval(1.5, 1.6))
    assert r.hi == 1.0 and r.lo < math.sin(1.5)
    r = _unary(U["cos"], Interval(3.0, 3.3))
    assert r.lo == -1.0
    r = _unary(U["sin"], Interval(0.1, 0.2))
    assert r.hi < 1.0 and r.lo > 0.09
    r = _unary(U["cos"], Interval(-0.1, 0.1))
    assert r.hi == 1.0
    # touching the float pi/2 (which is below the true pi/2): extreme included conservatively
    r = _unary(U["sin"], Interval(1.0, HALF_PI))
    assert r.hi == 1.0
    r = _unary(U["sin"], Interval(-HALF_PI, -HALF_PI))
    assert r.lo == -1.0 and width(r) < 1e-15
    r = _unary(U["cos"], Interval(0.0, 7.0))
    assert (r.lo, r.hi) == (-1.0, 1.0)
    r = _unary(U["sin"], Interval(1e16, 1e16 + 2))
    assert (r.lo, r.hi) == (-1.0, 1.0)


def test_square_is_true_square():
    r = _unary(U["pow2"], Interval(-1.0, 2.0))
    assert r.lo == 0.0 and 4.0 <= r.hi <= 4.0 * (1 + 2 * EPS)
    assert sq(Interval(-3.0, -2.0)).lo >= 4.0 * (1 - 2 * EPS)
    assert sq(3.0) == 9.0
    x = Interval(-1.0, 2.0)
    assert lower(_binary(B["mul"], x, x)) < 0.0 <= lower(sq(x))
    r = _unary(U["pow3"], Interval(-2.0, 3.0))
    assert r.lo <= -8.0 and r.hi >= 27.0 and r.lo > -8.0001 and r.hi < 27.0001
    r = _unary(U["pow4"], Interval(-2.0, 1.0))
    assert r.lo == 0.0 and 16.0 <= r.hi < 16.0001


@njit(cache=True)
def _runtime_pow(x, n):
    return x**n


def test_runtime_integer_power():
    for n in range(-3, 8):
        r = _runtime_pow(Interval(-1.5, 0.5), n)
        for t in np.linspace(-1.5, 0.5, 101):
            if t == 0.0 and n < 0:
                continue
            assert contains(r, float(t) ** n), (n, t, r)


# ----------------------------------------------------------------------------------------
# mpmath (50 digits) on a few thousand points
# ----------------------------------------------------------------------------------------
MP_CASES = {
    "sin": ("u", "sin"),
    "cos": ("u", "cos"),
    "sqrt": ("u", "sqrt"),
    "atan": ("u", "atan"),
    "acos": ("u", "acos"),
    "exp": ("u", "exp"),
    "log": ("u", "log"),
    "atan2": ("b", "atan2"),
    "div": ("b", "div"),
}


@pytest.mark.parametrize("name", sorted(MP_CASES))
def test_mpmath_points(name):
    pytest.importorskip("mpmath")
    kind, mp_name = MP_CASES[name]
    rng = np.random.default_rng([SEED, 7, len(name)])
    n_pts = 2500
    if kind == "u":
        lo, hi, p = _unary_data(name)
        rlo, rhi = _iv_unary(U[name], lo, hi)
        rows = rng.integers(0, lo.size, n_pts)
        cols = np.where(
            rng.random(n_pts) < 0.5, rng.integers(0, 2, n_pts), rng.integers(0, p.shape[1], n_pts)
        )
        pts = [(p[i, j],) for i, j in zip(rows, cols)]
    else:
        alo, ahi, blo, bhi = _binary_boxes(name, rng, 4000)
        rlo, rhi = _iv_binary(B[name], 0, alo, ahi, blo, bhi)
        px = ref.sample_points(rng, alo, ahi)
        py = ref.sample_points(rng, blo, bhi)
        rows = rng.integers(0, alo.size, n_pts)
        cx = rng.integers(0, px.shape[1], n_pts)
        cy = rng.integers(0, py.shape[1], n_pts)
        pts = [(px[i, a], py[i, b]) for i, a, b in zip(rows, cx, cy)]
    checked = 0
    for i, args in zip(rows, pts):
        val = ref.mp_value(mp_name, *args)
        if val is None:
            continue
        assert ref.mp_inside(val, rlo[i], rhi[i]), (name, args, rlo[i], rhi[i])
        checked += 1
    assert checked > 1000


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_trig_of_points(name):
    """Degenerate intervals (the Baumann centres of the centred forms) take a one-call path:
    the widened libm value, clipped to [-1, 1]. It contains the exact value (mpmath) at
    random points, at the floats next to k·π/2 (where the value is within an ulp of 0 or
    ±1) and at large arguments, and is at most 2·LIBM_ULPS + 1 float steps wide."""
    pytest.importorskip("mpmath")
    rng = np.random.default_rng([SEED, 17, len(name)])
    k = np.concatenate([np.arange(-8, 9), rng.integers(-(10**6), 10**6, 200)]).astype(float)
    near = k * (math.pi / 2)
    x = np.concatenate([
        rng.uniform(-10, 10, 600), near, np.nextafter(near, np.inf), np.nextafter(near, -np.inf),
        rng.uniform(-1e15, 1e15, 200), [0.0, -0.0, 1e-300, -5e-324],
    ])  # fmt: skip
    rlo, rhi = _iv_unary(U[name], x, x)
    for v, lo, hi in zip(x, rlo, rhi):
        assert ref.mp_inside(ref.mp_value(name, v), lo, hi), (name, v, lo, hi)
        assert -1.0 <= lo <= hi <= 1.0
        steps = 0
        t = lo
        while t < hi and steps <= 2 * LIBM_ULPS + 1:
            t = np.nextafter(t, np.inf)
            steps += 1
        assert steps <= 2 * LIBM_ULPS + 1 or hi - lo <= 2e-300, (name, v, lo, hi)


@pytest.mark.parametrize("name", ["add", "sub", "mul", "pow2", "pow3"])
def test_mpmath_exact_corners(name):
    """Enclosures contain the exact (mpmath) values at the box corners, where the extremes
    of these monotone-per-orthant operations are attained: catches missing outward rounding."""
    pytest.importorskip("mpmath")
    rng = np.random.default_rng([SEED, 13, len(name), ord(name[-1])])
    n = 3000
    alo, ahi, blo, bhi = _binary_boxes(name, rng, n)
    if name in BINARY:
        rlo, rhi = _iv_binary(B[name], 0, alo, ahi, blo, bhi)
        corners = [(alo, blo), (alo, bhi), (ahi, blo), (ahi, bhi)]
    else:
        rlo, rhi = _iv_unary(U[name], alo, ahi)
        corners = [(alo,), (ahi,)]
    for i in range(n):
        for c in corners:
            val = ref.mp_exact(name, *(v[i] for v in c))
            assert ref.mp_inside(val, rlo[i], rhi[i]), (name, [v[i] for v in c], rlo[i], rhi[i])


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_mpmath_trig_exact_range(name):
    """sin/cos enclosures contain the exact range, including critical points that lie within
    an ulp of an endpoint for arguments up to 1e15 (where an ulp is 0.125)."""
    pytest.importorskip("mpmath")
    rng = np.random.default_rng([SEED, 17, len(name)])
    n = 1500
    c = ref.centers(rng, n, "hugehalfpi")
    c[: n // 3] = ref.centers(rng, n // 3, "halfpi")
    steps = rng.integers(0, 4, (2, n))
    lo = np.array([_step(v, -int(k)) for v, k in zip(c, steps[0])])
    hi = np.array([_step(v, int(k)) for v, k in zip(c, steps[1])])
    rlo, rhi = _iv_unary(U[name], lo, hi)
    for i in range(n):
        tmin, tmax = ref.mp_trig_range(name, lo[i], hi[i])
        assert ref.mp_inside(tmin, rlo[i], rhi[i]), (name, lo[i], hi[i], rlo[i], rhi[i])
        assert ref.mp_inside(tmax, rlo[i], rhi[i]), (name, lo[i], hi[i], rlo[i], rhi[i])


@pytest.mark.parametrize(
    "name", ["add", "sub", "mul", "div", "sq", "sin", "cos", "sqrt", "exp", "log", "atan2"]
)
def test_tightness_vs_mpmath_iv(name):
    """Our enclosure is within a few ulp of mpmath's rigorous 53-bit interval result."""
    pytest.importorskip("mpmath")
    rng = np.random.default_rng([SEED, 9, len(name), ord(name[0])])
    n = 300
    kinds = ("positive",) if name in ("sqrt", "log") else ("wide", "halfpi", "zero")
    if name == "exp":
        kinds = ("wide", "zero")
    alo, ahi = ref.boxes(rng, n, kinds, width_exp=(-12, 0))
    if name in ("sqrt", "log"):
        alo = np.maximum(alo, 1e-300)
        ahi = np.maximum(ahi, alo)
    blo, bhi = ref.boxes(rng, n, ("wide", "halfpi"), width_exp=(-12, 0))
    if name == "atan2":  # keep off the branch cut / origin
        blo, bhi = np.abs(blo) + 0.1, np.abs(bhi) + 0.1
        blo, bhi = np.minimum(blo, bhi), np.maximum(blo, bhi)
    if name in BINARY:
        rlo, rhi = _iv_binary(B[name], 0, alo, ahi, blo, bhi)
    else:
        rlo, rhi = _iv_unary(U[name], alo, ahi)
    tol = LIBM_ULPS + 2
    for i in range(n):
        bounds = (alo[i], ahi[i], blo[i], bhi[i]) if name in BINARY else (alo[i], ahi[i])
        nlo, nhi = ref.naive_range(name, *bounds)
        wlo, whi = widened(np.float64(nlo), np.float64(nhi), tol)
        # outward rounding also moves every bound by 1e-300 absolute (interval._TINY):
        # more than an ulp only for bounds below ~1e-284 in magnitude
        wlo -= 1e-300
        whi += 1e-300
        assert wlo <= rlo[i] and rhi[i] <= whi, (name, bounds, (rlo[i], rhi[i]), (nlo, nhi))


# ----------------------------------------------------------------------------------------
# Special values: infinite, zero and NaN bounds
# ----------------------------------------------------------------------------------------
SPECIAL = np.array(
    [-np.inf, -DBL_MAX, -1e300, -2.0, -1.0, -1e-300, -5e-324, -0.0, 0.0, 5e-324, 1e-300,
     1.0, 2.0, 1e300, DBL_MAX, np.inf]
)  # fmt: skip
_I, _J = np.triu_indices(SPECIAL.size)
SP_LO, SP_HI = SPECIAL[_I], SPECIAL[_J]
FINITE = SPECIAL[np.isfinite(SPECIAL)]
EMPTY_DOMAIN = {
    "sqrt": lambda lo, hi: hi < 0,
    "log": lambda lo, hi: hi < 0,
    "asin": lambda lo, hi: (hi < -1) | (lo > 1),
    "acos": lambda lo, hi: (hi < -1) | (lo > 1),
}


def _special_points(lo, hi):
    """(n, len(FINITE)) finite special points inside each box, NaN elsewhere."""
    p = np.broadcast_to(FINITE, (lo.size, FINITE.size)).copy()
    p[(p < lo[:, None]) | (p > hi[:, None])] = np.nan
    return p


@pytest.mark.parametrize("name", UNARY)
def test_unary_special_values(name):
    rlo, rhi = _iv_unary(U[name], SP_LO, SP_HI)
    empty = EMPTY_DOMAIN.get(name, lambda lo, hi: np.zeros(lo.size, bool))(SP_LO, SP_HI)
    nan_encl = np.isnan(rlo) | np.isnan(rhi)
    assert not (nan_encl & ~empty).any(), (name, SP_LO[nan_encl & ~empty])
    assert (np.isnan(rlo) & np.isnan(rhi))[empty].all()
    with np.errstate(all="ignore"):
        v = _point_unary(name, _special_points(SP_LO, SP_HI))
    assert_inside(rlo, rhi, v, name)


@pytest.mark.parametrize("mode", MODES[:3])
@pytest.mark.parametrize("name", BINARY)
def test_binary_special_values(name, mode):
    ia, ib = np.meshgrid(np.arange(SP_LO.size), np.arange(SP_LO.size), indexing="ij")
    ia, ib = ia.ravel(), ib.ravel()
    alo, ahi, blo, bhi = SP_LO[ia], SP_HI[ia], SP_LO[ib], SP_HI[ib]
    m = MODES.index(mode)
    if mode == "IF":
        bhi = blo = np.where(np.isfinite(blo), blo, bhi)
    if mode == "FI":
        ahi = alo = np.where(np.isfinite(alo), alo, ahi)
    rlo, rhi = _iv_binary(B[name], m, alo, ahi, blo, bhi)
    assert not (np.isnan(rlo) | np.isnan(rhi)).any(), name
    pa = _special_points(alo, ahi)
    pb = _special_points(blo, bhi)
    k = FINITE.size
    px = np.repeat(pa, k, axis=1)
    py = np.tile(pb, (1, k))
    with np.errstate(all="ignore"):
        v = _pt_binary(B[name], px, py)
    v[np.isnan(px) | np.isnan(py)] = np.nan  # min/max drop NaN placeholders
    assert_inside(rlo, rhi, v, f"{name}/{mode}")


def test_infinite_arithmetic_cases():
    inf = math.inf
    r = _binary(B["sub"], Interval(1.0, inf), Interval(1.0, inf))
    assert (r.lo, r.hi) == (-inf, inf)
    r = _binary(B["mul"], Interval(0.0, 0.0), Interval(-inf, inf))
    # zero bounds are rounded outward to ±1e-300, never to subnormals (see interval._TINY);
    # width() is an upper bound, itself rounded up (+1e-300)
    assert r.lo == -1e-300 and r.hi == 1e-300 and width(r) <= 3.0000001e-300
    r = _binary(B["mul"], Interval(0.0, 1.0), Interval(1.0, inf))
    assert r.lo <= 0.0 and r.lo >= -1e-300 and r.hi == inf
    r = _binary(B["div"], Interval(0.0, 0.0), Interval(0.0, 0.0))
    assert (r.lo, r.hi) == (-inf, inf)
    r = _binary(B["div"], Interval(1.0, 2.0), Interval(-1.0, 1.0))
    assert (r.lo, r.hi) == (-inf, inf)
    r = _binary(B["div"], Interval(1.0, inf), Interval(1.0, inf))
    assert r.lo <= 0.0 and r.hi == inf
    r = _unary(U["sqrt"], Interval(-1.0, 4.0))
    assert r.lo == 0.0 and 2.0 <= r.hi <= 2.0 * (1 + 2 * EPS)
    assert has_nan(_unary(U["sqrt"], Interval(-2.0, -1.0)))


@pytest.mark.parametrize("bounds", [(np.nan, 1.0), (0.0, np.nan), (np.nan, np.nan)])
def test_nan_propagates(bounds):
    lo = np.array([bounds[0]])
    hi = np.array([bounds[1]])

    def nan_or_entire(rlo, rhi):
        return (np.isnan(rlo) & np.isnan(rhi)) | ((rlo == -np.inf) & (rhi == np.inf))

    for name in UNARY:
        if name == "pow0":  # x**0 == 1 is a constant
            continue
        assert nan_or_entire(*_iv_unary(U[name], lo, hi)).all(), name
    one = np.array([1.0])
    for name in BINARY:
        for m, a, b in [
            (0, (lo, hi), (one, one)),  # NaN Interval op Interval
            (0, (one, one), (lo, hi)),
            (1, (lo, hi), (one, one)),  # NaN Interval op float
            (2, (one, one), (lo, hi)),  # float op NaN Interval
        ]:
            assert nan_or_entire(*_iv_binary(B[name], m, *a, *b)).all(), (name, m)
        if np.isnan(lo[0]):  # NaN scalars
            assert nan_or_entire(*_iv_binary(B[name], 1, one, one, lo, lo)).all(), name
            assert nan_or_entire(*_iv_binary(B[name], 2, lo, lo, one, one)).all(), name
    x = Interval(*bounds)
    assert has_nan(x) and has_nan(hull(x, 1.0)) and intersects(x, 5.0)
    assert not contains(x, 0.5)


# ----------------------------------------------------------------------------------------
# Generic formulas (tripod-like)
# ----------------------------------------------------------------------------------------
@njit(cache=True)
def f_spec(psi, theta, r):
    a = math.atan2(math.sin(psi) * math.sin(theta), math.cos(psi) + math.cos(theta))
    return (
        0.5 * r * (math.cos(theta) * math.cos(a) - math.cos(psi)) ** 2
        + math.sqrt(r * r + psi * psi) / 3.0
        - 1
    )


F_SPEC_OPS = 22


@njit(cache=True)
def alpha(psi, theta):
    return math.atan2(math.sin(psi) * math.sin(theta), math.cos(psi) + math.cos(theta))


ALPHA_OPS = 7


@njit(cache=True)
def _formula_iv(which, plo, phi, tlo, thi, r):
    out_lo = np.empty(plo.size)
    out_hi = np.empty(plo.size)
    for i in range(plo.size):
        p = Interval(plo[i], phi[i])
        t = Interval(tlo[i], thi[i])
        v = f_spec(p, t, r) if which == 0 else alpha(p, t)
        out_lo[i] = v.lo
        out_hi[i] = v.hi
    return out_lo, out_hi


@njit(cache=True)
def _formula_pt(which, p, t, r):
    out = np.empty(p.size)
    pf = p.ravel()
    tf = t.ravel()
    for i in range(pf.size):
        out[i] = f_spec(pf[i], tf[i], r) if which == 0 else alpha(pf[i], tf[i])
    return out.reshape(p.shape)


def _tripod_boxes(rng, n):
    """Boxes touching / containing psi = +-pi/2, theta = +-pi/2 (same and opposite signs),
    out to +-95 degrees, and random boxes in [-95, 95] degrees."""
    deg95 = math.radians(95.0)
    q = n // 4
    sp = rng.choice(np.array([-1.0, 1.0]), n)
    st_ = np.where(rng.random(n) < 0.5, sp, -sp)
    cp = sp * HALF_PI
    ct = st_ * HALF_PI
    cp[3 * q :] = rng.uniform(-deg95, deg95, n - 3 * q)
    ct[3 * q :] = rng.uniform(-deg95, deg95, n - 3 * q)
    wp = 10.0 ** rng.uniform(-14, -0.5, n)
    wt = 10.0 ** rng.uniform(-14, -0.5, n)
    # first quarter: touching from below/above, second: containing, third: degenerate/offset
    s = rng.choice(np.array([0.0, 1.0]), (2, n))
    s[:, q : 2 * q] = rng.random((2, q))
    plo, phi = cp - s[0] * wp, cp + (1 - s[0]) * wp
    tlo, thi = ct - s[1] * wt, ct + (1 - s[1]) * wt
    deg = rng.random(n) < 0.05
    phi[deg], thi[deg] = plo[deg], tlo[deg]
    full = rng.random(n) < 0.02
    plo[full], phi[full], tlo[full], thi[full] = -deg95, deg95, -deg95, deg95
    plo, phi = np.clip(plo, -deg95, deg95), np.clip(phi, -deg95, deg95)
    tlo, thi = np.clip(tlo, -deg95, deg95), np.clip(thi, -deg95, deg95)
    return plo, phi, tlo, thi


@pytest.mark.parametrize("which", [0, 1], ids=["f_spec", "alpha"])
def test_generic_formula(which):
    rng = np.random.default_rng([SEED, 11, which])
    plo, phi, tlo, thi = _tripod_boxes(rng, 12_000)
    r = 100.0
    rlo, rhi = _formula_iv(which, plo, phi, tlo, thi, r)
    pp, pt = corner_points(rng, plo, phi, tlo, thi, k=10)
    v = _formula_pt(which, pp, pt, r)
    assert_inside(rlo, rhi, v, ["f_spec", "alpha"][which])
    assert v.size >= 100_000

    # tightness on degenerate boxes [v, v]
    n_ops = [F_SPEC_OPS, ALPHA_OPS][which]
    p0, t0 = pp.ravel(), pt.ravel()
    dlo, dhi = _formula_iv(which, p0, p0, t0, t0, r)
    val = _formula_pt(which, p0, t0, r)
    assert ((dlo <= val) & (val <= dhi)).all()
    bound = 4 * EPS * (1.0 + np.abs(val)) * n_ops  # "a few ulp" per operation
    ratio = (dhi - dlo) / bound
    assert ratio.max() <= 1.0, ratio.max()


def test_generic_formula_python_call():
    r = f_spec(Interval(0.1, 0.2), Interval(-0.3, 0.4), 100.0)
    assert isinstance(r, Interval)
    for p in np.linspace(0.1, 0.2, 7):
        for t in np.linspace(-0.3, 0.4, 7):
            assert contains(r, f_spec(float(p), float(t), 100.0))
    a = alpha(Interval(HALF_PI, HALF_PI), Interval(-HALF_PI, -HALF_PI))
    assert contains(a, alpha(HALF_PI, -HALF_PI)) and width(a) < 1e-14
    a = alpha(Interval(1.5, HALF_PI + 0.01), Interval(1.5, HALF_PI + 0.01))
    assert contains(a, HALF_PI)
    # Interval r as well
    r2 = f_spec(Interval(0.1, 0.2), Interval(-0.3, 0.4), Interval(99.0, 101.0))
    assert lower(r2) <= lower(r) and upper(r) <= upper(r2)


# ----------------------------------------------------------------------------------------
# Python class and helpers
# ----------------------------------------------------------------------------------------
def test_python_class_and_helpers():
    x = Interval(1, 2)
    assert (x.lo, x.hi) == (1.0, 2.0) and isinstance(x.lo, float)
    assert repr(x) == "Interval(1.0, 2.0)"
    assert x == Interval(1.0, 2.0) and x != Interval(1.0, 3.0)
    assert Interval(np.nan, np.nan) == Interval(np.nan, np.nan)
    assert hash(x) == hash(Interval(1.0, 2.0))
    assert pickle.loads(pickle.dumps(x)) == x
    assert Interval(3.0) == Interval(3.0, 3.0)
    # plain-Python arithmetic goes through jitted code
    y = (x + 1) * 2 - Interval(0.5, 0.5)
    assert lower(y) <= 3.5 and upper(y) >= 5.5 and width(y) < 2.0 + 1e-12
    assert contains(1 / x, 0.75) and contains(-x, -1.5) and contains(abs(-x), 1.5)
    assert contains(x**2, 4.0) and (+x) == x
    with pytest.raises(TypeError):
        x + "a"  # noqa: B018
    # helpers on floats and intervals
    assert lower(2.5) == 2.5 and upper(2.5) == 2.5 and lower(x) == 1.0 and upper(x) == 2.0
    assert lower(3) == 3.0
    assert width(2.0) == 0.0 and width(x) >= 1.0
    assert mid(x) == 1.5 and mid(4.0) == 4.0
    assert mid(Interval(-math.inf, math.inf)) == 0.0
    assert math.isfinite(mid(Interval(0.0, math.inf)))
    assert hull(x, Interval(5.0, 6.0)) == Interval(1.0, 6.0)
    assert hull(0.5, x) == Interval(0.5, 2.0)
    assert intersects(x, Interval(2.0, 3.0)) and not intersects(x, 2.5)
    assert contains(x, 1.0) and contains(x, Interval(1.2, 1.8)) and not contains(x, 2.5)
    assert sq(3.0) == 9.0 and sq(Interval(-1.0, 1.0)).lo == 0.0
    assert not has_nan(x) and has_nan(math.nan)
    assert interval_from_bounds(1.0, 2.0) == x
    with pytest.raises(ValueError):
        interval_from_bounds(2.0, 1.0)
    with pytest.raises(ValueError):
        interval_from_bounds(math.nan, 1.0)


@njit(cache=True)
def _njit_uses(x):
    y = Interval(1, 2)  # int constructor
    y += x
    y -= 0.5
    y *= 2
    y /= 4
    z = Interval(3.0)
    return (y, z, lower(x), upper(2.0), width(x), mid(x), hull(x, 3.0), sq(x), sq(2.0),
            intersects(x, y), contains(y, 1.0), has_nan(x))  # fmt: skip


def test_helpers_inside_njit():
    out = _njit_uses(Interval(0.0, 1.0))
    y, z = out[0], out[1]
    assert contains(y, 0.25) and contains(y, 1.25) and z == Interval(3.0, 3.0)
    assert out[2] == 0.0 and out[3] == 2.0 and out[4] >= 1.0 and out[5] == 0.5
    assert out[6] == Interval(0.0, 3.0) and out[7].lo == 0.0 and out[8] == 4.0
    assert out[9] and out[10] and not out[11]


# ----------------------------------------------------------------------------------------
# Hypothesis properties
# ----------------------------------------------------------------------------------------
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
unit = st.floats(0.0, 1.0)


@st.composite
def box_and_sub(draw):
    a, b = sorted([draw(finite), draw(finite)])
    t1, t2 = sorted([draw(unit), draw(unit)])
    c = min(max(a + t1 * (b - a), a), b)
    d = min(max(a + t2 * (b - a), c), b)
    return Interval(a, b), Interval(c, d)


@st.composite
def boxes(draw):
    a, b = sorted([draw(finite), draw(finite)])
    return Interval(a, b)


HYP = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TOL = 2 * LIBM_ULPS + 2


def _subset_tol(small, big, n=TOL):
    if has_nan(small):
        return True  # empty / undecided sub-box result
    if has_nan(big):
        return False
    blo, bhi = widened(np.float64(big.lo), np.float64(big.hi), n)
    return blo <= small.lo and small.hi <= bhi


@HYP
@given(box_and_sub(), st.sampled_from(UNARY))
def test_isotonic_unary(xs, name):
    x, s = xs
    assert _subset_tol(_unary(U[name], s), _unary(U[name], x)), name


@HYP
@given(box_and_sub(), box_and_sub(), st.sampled_from(BINARY))
def test_isotonic_binary(xs, ys, name):
    (x, s), (y, t) = xs, ys
    assert _subset_tol(_binary(B[name], s, t), _binary(B[name], x, y)), name


@HYP
@given(box_and_sub(), box_and_sub())
def test_isotonic_formula(xs, ys):
    (x, s), (y, t) = xs, ys
    big = f_spec(x, y, 100.0)
    small = f_spec(s, t, 100.0)
    slack = 1e-12 * (1.0 + abs(big.lo) + abs(big.hi))
    assert big.lo - slack <= small.lo and small.hi <= big.hi + slack


@HYP
@given(boxes(), boxes(), finite)
def test_commutative(x, y, c):
    for name in ("add", "mul", "min", "max"):
        assert _binary(B[name], x, y) == _binary(B[name], y, x), name
        assert _binary(B[name], x, c) == _binary(B[name], c, x), name


@HYP
@given(boxes())
def test_x_minus_x_contains_zero_and_square(x):
    assert contains(_binary(B["sub"], x, x), 0.0)
    s = sq(x)
    assert s.lo >= 0.0
    p = _binary(B["mul"], x, x)
    assert p.lo <= s.lo and s.hi <= p.hi


@HYP
@given(st.floats(allow_nan=False), st.integers(1, 8))
def test_step_matches_nextafter(v, n):
    up, dn = v, v
    with np.errstate(over="ignore"):
        for _ in range(n):
            up = np.nextafter(up, np.inf)
            dn = np.nextafter(dn, -np.inf)
    assert _step(v, n) == up and _step(v, -n) == dn


@HYP
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_outward_step_is_one_or_two_floats_plus_tiny(v):
    """_dn / _up move a finite v strictly outward by at least one float, and by at most
    two floats plus 1e-300 (the absolute part)."""
    dn, up = _dn(v), _up(v)
    assert dn < v < up
    with np.errstate(over="ignore"):  # ±DBL_MAX steps to ±inf
        assert dn <= np.nextafter(v, -np.inf) and up >= np.nextafter(v, np.inf)
        dn2 = np.nextafter(np.nextafter(v, -np.inf), -np.inf)
        up2 = np.nextafter(np.nextafter(v, np.inf), np.inf)
    assert dn >= dn2 - 1e-300 * (1 + 4 * EPS) and up <= up2 + 1e-300 * (1 + 4 * EPS)


def test_outward_step_special_values():
    assert _dn(math.inf) == DBL_MAX and _up(-math.inf) == -DBL_MAX
    assert _dn(-math.inf) == -math.inf and _up(math.inf) == math.inf
    assert math.isnan(_dn(math.nan)) and math.isnan(_up(math.nan))
    assert _dn(0.0) == -1e-300 and _up(0.0) == 1e-300
    assert _dn(DBL_MAX) < DBL_MAX and _up(-DBL_MAX) > -DBL_MAX


def test_type_name_carries_source_hash():
    # functions with Interval in their signature are recompiled when interval.py changes
    assert interval_type.name.startswith("Interval[") and len(interval_type.name) > 10


def test_outward_rounding_never_produces_subnormals():
    """Subnormal bounds slow all later arithmetic ~100x; the tiny-value rule avoids them."""
    tiny = np.finfo(np.float64).tiny  # smallest normal
    cases = [
        _binary(B["add"], Interval(1.0, 2.0), Interval(-1.0, -2.0 + 1.0)),
        _binary(B["mul"], Interval(0.0, 0.0), Interval(-3.0, 5.0)),
        _binary(B["sub"], Interval(0.5, 0.5), Interval(0.5, 0.5)),
        _binary(B["mul"], Interval(1e-200, 2e-200), Interval(1e-150, 1e-140)),
    ]
    for r in cases:
        for v in (r.lo, r.hi):
            assert v == 0.0 or abs(v) >= tiny, (r, v)
        assert r.lo <= r.hi
    r = cases[2]
    assert r.lo <= 0.0 <= r.hi
