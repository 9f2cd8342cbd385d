"""Tests of ``coverings.dual`` (forward-mode AD, Dual of float64 and of Interval).

* Dual[float] partials of every operation against complex-step derivatives (finite
  differences of 4th order for ``abs`` and ``atan2``), in every operand mode (Dual∘Dual,
  Dual∘float, float∘Dual, Dual∘int, int∘Dual, Dual∘Interval, Interval∘Dual);
* the tripod formulas of ``kinematics.tripod`` (det3(jacobian_rows), det_k, jacobian_rows,
  platform_rotation, leg_length, joint_angle_cosines, tool_point) compiled unchanged for
  Dual: values identical to the float evaluation, partials against 4th-order central
  differences (relative error < 1e-6);
* Dual[Interval] values and partials enclose the Dual[float] ones at >= 1e4 sampled points
  of random boxes (operations and tripod formulas);
* non-differentiable points (sqrt at 0, atan2 at the origin and across its branch cut,
  abs at 0, division by 0) never give a wrong finite partial; boxing, pickling, typing.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from coverings.dual import Dual, constant, dual_float, dual_interval, partials, value, variables
from coverings.interval import Interval
from kinematics.tripod import (
    det3,
    det_k,
    jacobian_rows,
    joint_angle_cosines,
    leg_length,
    platform_centre,
    platform_rotation,
    tool_point,
)

SEED = 31415
r, R, H = 0.1, 0.4, 0.1  # the paper's tripod (m)
HALF_PI = 0.5 * math.pi

UNARY = (
    "neg",
    "pos",
    "abs",
    "fabs",
    "sqrt",
    "exp",
    "log",
    "sin",
    "cos",
    "atan",
    "pow0",
    "pow1",
    "pow2",
    "pow3",
    "pow5",
    "powm1",
    "powm2",
    "pown",
)
U = {n: i for i, n in enumerate(UNARY)}
BINARY = ("add", "sub", "mul", "div", "atan2", "iadd", "isub", "imul", "idiv")
B = {n: i for i, n in enumerate(BINARY)}
# operand modes: D = Dual, F = float, N = int, I = Interval (Dual[Interval] only)
MODES = ("DD", "DF", "FD", "DN", "ND")
IV_MODES = ("DI", "ID")
INPLACE = ("iadd", "isub", "imul", "idiv")
FLOAT_CASES = [(n, m) for n in BINARY for m in MODES if n not in INPLACE or m in ("DD", "DF")]
IV_CASES = [
    (n, m) for n in BINARY for m in MODES + IV_MODES if n not in INPLACE or m in ("DD", "DF")
]
RUNTIME_N = 4  # exponent of "pown" (a runtime integer)


# ----------------------------------------------------------------------------------------
# Generic jitted dispatchers (compile for Dual[float] and Dual[Interval])
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _unary(x, op, n):
    if op == 0:
        return -x
    if op == 1:
        return +x
    if op == 2:
        return abs(x)
    if op == 3:
        return math.fabs(x)
    if op == 4:
        return math.sqrt(x)
    if op == 5:
        return math.exp(x)
    if op == 6:
        return math.log(x)
    if op == 7:
        return math.sin(x)
    if op == 8:
        return math.cos(x)
    if op == 9:
        return math.atan(x)
    if op == 10:
        return x**0
    if op == 11:
        return x**1
    if op == 12:
        return x**2
    if op == 13:
        return x**3
    if op == 14:
        return x**5
    if op == 15:
        return x**-1
    if op == 16:
        return x**-2
    return x**n


@njit(cache=True, error_model="numpy")
def _binary(a, b, op):
    if op == 0:
        return a + b
    if op == 1:
        return a - b
    if op == 2:
        return a * b
    if op == 3:
        return a / b
    return math.atan2(a, b)


@njit(cache=True, error_model="numpy")
def _inplace(a, b, op):
    c = a
    if op == 5:
        c += b
    elif op == 6:
        c -= b
    elif op == 7:
        c *= b
    else:
        c /= b
    return c


@njit(cache=True, error_model="numpy")
def _binary_modes(x, y, sf, si, op, mode):
    """``x``, ``y`` Duals; scalars ``sf`` (float) and ``si`` (int) replace one operand.
    In-place operators (op >= 5) only in modes DD and DF (they share the kernels)."""
    if op >= 5:
        if mode == 0:
            return _inplace(x, y, op)
        return _inplace(x, sf, op)
    if mode == 0:
        return _binary(x, y, op)
    if mode == 1:
        return _binary(x, sf, op)
    if mode == 2:
        return _binary(sf, y, op)
    if mode == 3:
        return _binary(x, si, op)
    return _binary(si, y, op)


@njit(cache=True, error_model="numpy")
def _binary_iv_modes(x, y, s, op, mode):
    """Dual[Interval] with an Interval scalar ``s``: mode 0 = Dual∘s, 1 = s∘Dual."""
    if mode == 0:
        return _binary(x, s, op)
    return _binary(s, y, op)


@njit(cache=True, error_model="numpy")
def _store_f(d, out, k):
    out[k, 0] = d.val
    out[k, 1] = d.d0
    out[k, 2] = d.d1
    out[k, 3] = d.d2


@njit(cache=True, error_model="numpy")
def _store_iv(d, lo, hi, k):
    lo[k, 0] = d.val.lo
    hi[k, 0] = d.val.hi
    lo[k, 1] = d.d0.lo
    hi[k, 1] = d.d0.hi
    lo[k, 2] = d.d1.lo
    hi[k, 2] = d.d1.hi
    lo[k, 3] = d.d2.lo
    hi[k, 3] = d.d2.hi


@njit(cache=True, error_model="numpy")
def _unary_f(x, op, out):
    for k in range(x.shape[0]):
        _store_f(_unary(Dual(x[k], 1.0, 0.0, 0.0), op, RUNTIME_N), out, k)


@njit(cache=True, error_model="numpy")
def _unary_iv(xlo, xhi, op, lo, hi):
    for k in range(xlo.shape[0]):
        one = Interval(1.0)
        zero = Interval(0.0)
        d = _unary(Dual(Interval(xlo[k], xhi[k]), one, zero, zero), op, RUNTIME_N)
        _store_iv(d, lo, hi, k)


@njit(cache=True, error_model="numpy")
def _binary_f(x, y, sf, si, op, mode, out):
    for k in range(x.shape[0]):
        a = Dual(x[k], 1.0, 0.0, 0.0)
        b = Dual(y[k], 0.0, 1.0, 0.0)
        _store_f(_binary_modes(a, b, sf[k], si[k], op, mode), out, k)


@njit(cache=True, error_model="numpy")
def _binary_iv(xlo, xhi, ylo, yhi, sf, si, op, mode, lo, hi):
    """Modes 0-4 as :func:`_binary_modes`; 5, 6: the scalar is the Interval [sf, sf]."""
    one = Interval(1.0)
    zero = Interval(0.0)
    for k in range(xlo.shape[0]):
        a = Dual(Interval(xlo[k], xhi[k]), one, zero, zero)
        b = Dual(Interval(ylo[k], yhi[k]), zero, one, zero)
        if mode < 5:
            d = _binary_modes(a, b, sf[k], si[k], op, mode)
        else:
            d = _binary_iv_modes(a, b, Interval(sf[k]), op, mode - 5)
        _store_iv(d, lo, hi, k)


# ----------------------------------------------------------------------------------------
# Reference derivatives
# ----------------------------------------------------------------------------------------
CS_H = 1e-30  # complex step


def _cs(f, x):
    """d f / d x by complex step (f analytic, numpy complex arithmetic)."""
    return np.imag(f(x + 1j * CS_H)) / CS_H


def _fd4(f, x, h):
    """4th-order central difference."""
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)


UNARY_REF = {
    "neg": lambda x: -x,
    "pos": lambda x: +x,
    "sqrt": np.sqrt,
    "exp": np.exp,
    "log": np.log,
    "sin": np.sin,
    "cos": np.cos,
    "atan": np.arctan,
    "pow0": lambda x: x**0,
    "pow1": lambda x: x**1,
    "pow2": lambda x: x**2,
    "pow3": lambda x: x**3,
    "pow5": lambda x: x**5,
    "powm1": lambda x: 1 / x,
    "powm2": lambda x: 1 / x**2,
    "pown": lambda x: x**RUNTIME_N,
}
BINARY_REF = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b,
}


def _unary_domain(name, rng, n):
    if name in ("sqrt", "log"):
        return rng.uniform(0.05, 4.0, n)
    x = rng.uniform(-3.0, 3.0, n)
    if name in ("abs", "fabs", "powm1", "powm2"):
        x = np.where(np.abs(x) < 0.1, x + np.sign(x + 1e-300) * 0.1, x)
    return x


def _unary_ref(name, x):
    if name in ("abs", "fabs"):
        return np.sign(x)
    return _cs(UNARY_REF[name], x.astype(complex))


def _binary_ref(base, a, b):
    """(d/da, d/db) of the operation ``base`` (add, sub, mul, div, atan2)."""
    if base == "atan2":
        h = 1e-4
        return (
            _fd4(lambda t: np.arctan2(t, b), a, h),
            _fd4(lambda t: np.arctan2(a, t), b, h),
        )
    f = BINARY_REF[base]
    return _cs(lambda t: f(t, b), a.astype(complex)), _cs(lambda t: f(a, t), b.astype(complex))


def _binary_base(name):
    return {"iadd": "add", "isub": "sub", "imul": "mul", "idiv": "div"}.get(name, name)


def _binary_data(name, rng, n):
    x = rng.uniform(-3.0, 3.0, n)
    y = rng.uniform(-3.0, 3.0, n)
    base = _binary_base(name)
    if base == "div":  # denominators away from 0
        y = np.where(np.abs(y) < 0.2, y + np.sign(y + 1e-300) * 0.2, y)
        x = np.where(np.abs(x) < 0.2, x + np.sign(x + 1e-300) * 0.2, x)
    if base == "atan2":  # away from the origin and the branch cut {x < 0, y = 0}
        y = np.where(np.abs(y) < 0.2, y + np.sign(y + 1e-300) * 0.2, y)
        x = np.where(np.abs(x) < 0.2, x + np.sign(x + 1e-300) * 0.2, x)
    sf = np.where(rng.random(n) < 0.5, -1.0, 1.0) * rng.uniform(0.2, 3.0, n)
    si = rng.choice(np.array([-3, -2, -1, 1, 2, 3], dtype=np.int64), n)
    return x, y, sf, si


def _assert_close(got, want, what, tol=1e-9):
    scale = np.maximum(np.abs(want), 1.0)
    err = np.abs(got - want) / scale
    worst = int(np.argmax(err))
    assert err[worst] < tol, f"{what}: got {got[worst]!r}, want {want[worst]!r}"


# ----------------------------------------------------------------------------------------
# Dual[float]: operations
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", UNARY)
def test_unary_float_partials(name):
    rng = np.random.default_rng([SEED, U[name]])
    x = _unary_domain(name, rng, 2000)
    out = np.empty((x.size, 4))
    _unary_f(x, U[name], out)
    _assert_close(out[:, 1], _unary_ref(name, x), f"d {name}")
    assert np.all(out[:, 2:] == 0.0)
    if name in UNARY_REF:
        _assert_close(out[:, 0], UNARY_REF[name](x), f"{name} value", tol=1e-15)


@pytest.mark.parametrize(("name", "mode"), FLOAT_CASES)
def test_binary_float_partials(name, mode):
    rng = np.random.default_rng([SEED, 50 + B[name], MODES.index(mode)])
    x, y, sf, si = _binary_data(name, rng, 2000)
    out = np.empty((x.size, 4))
    _binary_f(x, y, sf, si, B[name], MODES.index(mode), out)
    a = {"DD": x, "DF": x, "FD": sf, "DN": x, "ND": si.astype(float)}[mode]
    b = {"DD": y, "DF": sf, "FD": y, "DN": si.astype(float), "ND": y}[mode]
    da, db = _binary_ref(_binary_base(name), a, b)
    # the first operand is seeded e0, the second e1; a scalar operand has no partials
    want0 = da if mode[0] == "D" else np.zeros_like(da)
    want1 = db if mode[1] == "D" else np.zeros_like(db)
    _assert_close(out[:, 1], want0, f"d0 {name}/{mode}")
    _assert_close(out[:, 2], want1, f"d1 {name}/{mode}")
    assert np.all(out[:, 3] == 0.0)


# ----------------------------------------------------------------------------------------
# Dual[Interval]: operations enclose Dual[float] at sampled points
# ----------------------------------------------------------------------------------------
def _random_boxes(rng, x, max_width=0.5):
    w = max_width * rng.random(x.size) ** 2
    t = rng.random(x.size)
    return x - t * w, x + (1 - t) * w


def _sample(rng, lo, hi, k):
    t = rng.random((lo.size, k))
    t[:, 0], t[:, 1] = 0.0, 1.0
    return np.clip(lo[:, None] + t * (hi - lo)[:, None], lo[:, None], hi[:, None])


def _assert_inside(lo, hi, v, what):
    """lo[b] <= v[b, j] <= hi[b] for all points j of box b (NaN bounds fail)."""
    ok = (lo[:, None] <= v) & (v <= hi[:, None])
    bad = np.argwhere(~ok)
    assert bad.size == 0, (
        f"{what}: {bad.shape[0]} points outside, e.g. box {bad[0][0]}: "
        f"[{lo[bad[0][0]]!r}, {hi[bad[0][0]]!r}] !∋ {v[tuple(bad[0])]!r}"
    )


K_POINTS = 6  # points per box (2 end points + random)


@pytest.mark.parametrize("name", UNARY)
def test_unary_interval_encloses(name):
    rng = np.random.default_rng([SEED, 200 + U[name]])
    n = 2000
    x = _unary_domain(name, rng, n)
    lo, hi = _random_boxes(rng, x)
    if name in ("sqrt", "log"):
        lo = np.maximum(lo, 1e-3)
    if name in ("abs", "fabs", "powm1", "powm2"):  # keep 0 out (tested separately)
        lo = np.where(x > 0, np.maximum(lo, 1e-3), lo)
        hi = np.where(x < 0, np.minimum(hi, -1e-3), hi)
    rlo = np.empty((n, 4))
    rhi = np.empty((n, 4))
    _unary_iv(lo, hi, U[name], rlo, rhi)
    p = _sample(rng, lo, hi, K_POINTS)
    out = np.empty((p.size, 4))
    _unary_f(p.ravel(), U[name], out)
    out = out.reshape(n, K_POINTS, 4)
    for c in range(4):
        _assert_inside(rlo[:, c], rhi[:, c], out[:, :, c], f"{name} component {c}")
    assert p.size >= 10_000


@pytest.mark.parametrize(("name", "mode"), IV_CASES)
def test_binary_interval_encloses(name, mode):
    rng = np.random.default_rng([SEED, 300 + B[name], (MODES + IV_MODES).index(mode)])
    n = 2000
    x, y, sf, si = _binary_data(name, rng, n)
    xlo, xhi = _random_boxes(rng, x)
    ylo, yhi = _random_boxes(rng, y)
    base = _binary_base(name)
    if base in ("div", "atan2"):  # keep y (denominator / atan2's y) away from 0
        ylo = np.where(y > 0, np.maximum(ylo, 0.05), ylo)
        yhi = np.where(y < 0, np.minimum(yhi, -0.05), yhi)
    if base == "div":
        xlo = np.where(x > 0, np.maximum(xlo, 0.05), xlo)
        xhi = np.where(x < 0, np.minimum(xhi, -0.05), xhi)
    m = (MODES + IV_MODES).index(mode)
    rlo = np.empty((n, 4))
    rhi = np.empty((n, 4))
    _binary_iv(xlo, xhi, ylo, yhi, sf, si, B[name], m, rlo, rhi)
    px = _sample(rng, xlo, xhi, K_POINTS).ravel()
    py = _sample(rng, ylo, yhi, K_POINTS).ravel()
    out = np.empty((px.size, 4))
    fmode = {"DI": 1, "ID": 2}.get(mode, m)  # Interval scalar [s, s] <-> float s
    _binary_f(px, py, np.repeat(sf, K_POINTS), np.repeat(si, K_POINTS), B[name], fmode, out)
    out = out.reshape(n, K_POINTS, 4)
    for c in range(4):
        _assert_inside(rlo[:, c], rhi[:, c], out[:, :, c], f"{name}/{mode} component {c}")
    assert px.size >= 10_000


# ----------------------------------------------------------------------------------------
# Non-differentiable points and special cases
# ----------------------------------------------------------------------------------------
def _iv_partial(lo, hi, op):
    rlo = np.empty((1, 4))
    rhi = np.empty((1, 4))
    _unary_iv(np.array([lo]), np.array([hi]), U[op], rlo, rhi)
    return rlo[0], rhi[0]


def _f_partial(x, op):
    out = np.empty((1, 4))
    _unary_f(np.array([x]), U[op], out)
    return out[0]


def test_sqrt_at_zero_never_finite():
    d = _f_partial(0.0, "sqrt")
    assert d[0] == 0.0 and d[1] == math.inf and math.isnan(d[2])  # seed 0 -> inf * 0
    for lo, hi in ((0.0, 1.0), (-1.0, 1.0), (0.0, 0.0)):
        plo, phi = _iv_partial(lo, hi, "sqrt")
        assert plo[1] == -math.inf and phi[1] == math.inf, (lo, hi)
        assert plo[2] <= 0.0 <= phi[2]  # zero seed: still an enclosure of 0
    plo, phi = _iv_partial(1e-6, 1.0, "sqrt")  # positive box: finite
    assert math.isfinite(plo[1]) and math.isfinite(phi[1]) and plo[1] > 0.0


def test_abs_at_zero():
    assert math.isnan(_f_partial(0.0, "abs")[1])
    plo, phi = _iv_partial(-1.0, 2.0, "abs")  # Clarke gradient [-1, 1] (rounded outward)
    assert -1.0 - 1e-15 < plo[1] <= -1.0 and 1.0 <= phi[1] < 1.0 + 1e-15
    plo, phi = _iv_partial(0.0, 2.0, "abs")  # abs = identity on the box
    assert 1.0 - 1e-15 < plo[1] <= 1.0 <= phi[1] < 1.0 + 1e-15


def test_pow_zero_and_negative_at_zero():
    plo, phi = _iv_partial(-1.0, 1.0, "pow0")
    assert plo.tolist() == [1.0, 0.0, 0.0, 0.0] and phi.tolist() == [1.0, 0.0, 0.0, 0.0]
    plo, phi = _iv_partial(-1.0, 1.0, "powm1")
    assert plo[1] == -math.inf and phi[1] == math.inf
    with pytest.raises(ZeroDivisionError):  # as the float code 0.0 ** -2 itself
        _f_partial(0.0, "powm2")


def _atan2_iv(ylo, yhi, xlo, xhi):
    rlo = np.empty((1, 4))
    rhi = np.empty((1, 4))
    a = np.array
    _binary_iv(a([ylo]), a([yhi]), a([xlo]), a([xhi]), a([1.0]), a([1]), B["atan2"], 0, rlo, rhi)
    return rlo[0], rhi[0]


def test_atan2_origin_and_branch_cut():
    out = np.empty((1, 4))
    _binary_f(np.array([0.0]), np.array([0.0]), np.ones(1), np.ones(1, np.int64), 4, 0, out)
    assert math.isnan(out[0, 1]) and math.isnan(out[0, 2])
    for box in ((-0.1, 0.1, -0.1, 0.1), (-0.1, 0.1, -2.0, -1.0), (0.0, 0.5, -2.0, -1.0)):
        lo, hi = _atan2_iv(*box)  # origin, branch cut (either side touching)
        assert lo[1] == -math.inf and hi[1] == math.inf and lo[2] == -math.inf, box
    lo, hi = _atan2_iv(-0.1, 0.1, 1.0, 2.0)  # crossing y = 0 on the x > 0 side: smooth
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    lo, hi = _atan2_iv(0.1, 0.2, -2.0, -1.0)  # x < 0 but off the cut: smooth
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))


def test_division_by_zero_box():
    rlo = np.empty((1, 4))
    rhi = np.empty((1, 4))
    a = np.array
    _binary_iv(a([1.0]), a([2.0]), a([-1.0]), a([1.0]), a([1.0]), a([1]), B["div"], 0, rlo, rhi)
    assert np.all(rlo[0, :3] == -math.inf) and np.all(rhi[0, :3] == math.inf)


# ----------------------------------------------------------------------------------------
# The tripod formulas
# ----------------------------------------------------------------------------------------
N_OUT = 2 + 3 + 9 + 9 + 3 + 9  # det (rows, closed form), legs, rotation, cos beta, tool, K


@njit(cache=True, error_model="numpy")
def _tripod_outputs(z, psi, theta):
    """All tested formulas at (z, ψ, θ); generic (float, Dual[float], Dual[Interval])."""
    m = platform_rotation(psi, theta)
    o = platform_centre(m, z, r)
    k = jacobian_rows(psi, theta, z, r, R)
    sp, cp, st, ct = math.sin(psi), math.cos(psi), math.sin(theta), math.cos(theta)
    c0 = joint_angle_cosines(z, sp, cp, st, ct, r, R, 0)
    c1 = joint_angle_cosines(z, sp, cp, st, ct, r, R, 1)
    c2 = joint_angle_cosines(z, sp, cp, st, ct, r, R, 2)
    t = tool_point(m, o, H)
    return (
        (det3(k), det_k(z, cp, ct, st, r, R), leg_length(z, sp, cp, st, ct, r, R, 0))
        + (leg_length(z, sp, cp, st, ct, r, R, 1), leg_length(z, sp, cp, st, ct, r, R, 2))
        + m
        + c0
        + c1
        + c2
        + t
        + k
    )


@njit(cache=True, error_model="numpy")
def _tripod_f(q, out):
    for n in range(q.shape[0]):
        v = _tripod_outputs(q[n, 0], q[n, 1], q[n, 2])
        for j in range(N_OUT):
            out[n, j] = v[j]


@njit(cache=True, error_model="numpy")
def _tripod_dual_f(q, out):
    for n in range(q.shape[0]):
        z, p, t = variables(q[n, 0], q[n, 1], q[n, 2])
        v = _tripod_outputs(z, p, t)
        for j in range(N_OUT):
            out[n, j, 0] = v[j].val
            out[n, j, 1] = v[j].d0
            out[n, j, 2] = v[j].d1
            out[n, j, 3] = v[j].d2


@njit(cache=True, error_model="numpy")
def _tripod_dual_iv(lo, hi, rlo, rhi):
    for n in range(lo.shape[0]):
        z, p, t = variables(
            Interval(lo[n, 0], hi[n, 0]), Interval(lo[n, 1], hi[n, 1]), Interval(lo[n, 2], hi[n, 2])
        )
        v = _tripod_outputs(z, p, t)
        for j in range(N_OUT):
            comps = (v[j].val, v[j].d0, v[j].d1, v[j].d2)
            for c in range(4):
                rlo[n, j, c] = comps[c].lo
                rhi[n, j, c] = comps[c].hi


MAX_ANGLE = math.radians(95)


def _random_poses(rng, n, max_angle=MAX_ANGLE):
    return np.column_stack(
        [
            rng.uniform(0.0, 0.7, n),
            rng.uniform(-max_angle, max_angle, n),
            rng.uniform(-max_angle, max_angle, n),
        ]
    )


def test_tripod_dual_float_against_finite_differences():
    rng = np.random.default_rng([SEED, 1])
    q = _random_poses(rng, 3000)
    dual = np.empty((q.shape[0], N_OUT, 4))
    _tripod_dual_f(q, dual)
    f0 = np.empty((q.shape[0], N_OUT))
    _tripod_f(q, f0)
    assert np.array_equal(dual[:, :, 0], f0)  # same operations on the values: bit-identical
    h = 1e-3
    fd = np.empty((q.shape[0], N_OUT, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h

        def f(qq):
            out = np.empty((qq.shape[0], N_OUT))
            _tripod_f(qq, out)
            return out

        fd[:, :, k] = (-f(q + 2 * e) + 8 * f(q + e) - 8 * f(q - e) + f(q - 2 * e)) / (12 * h)
    grad = dual[:, :, 1:]
    # relative to the gradient's size per output and point; the floor 1e-5 |f| stays far
    # above the differences' rounding noise (~1e-13 |f| / h-scale) where the gradient ~ 0
    scale = np.maximum(np.max(np.abs(fd), axis=2), 1e-5 * np.abs(f0))[:, :, None]
    rel = np.abs(grad - fd) / scale
    worst = np.unravel_index(np.argmax(rel), rel.shape)
    assert rel[worst] < 1e-6, f"output {worst[1]} at q={q[worst[0]]}: rel. error {rel[worst]:.2e}"
    # partials w.r.t. z of the rotation vanish exactly (structural zeros)
    assert np.all(grad[:, 5:14, 0] == 0.0)


def test_tripod_dual_interval_encloses_dual_float():
    rng = np.random.default_rng([SEED, 2])
    nb, k = 1000, 12  # 12_000 points
    c = _random_poses(rng, nb, max_angle=HALF_PI)
    w = np.exp(rng.uniform(np.log(1e-4), np.log(0.2), nb))
    half = np.column_stack([0.05 * w, w, w]) * rng.uniform(0.2, 1.0, (nb, 3)) / 2
    lo = c - half
    hi = c + half
    lo[:, 0] = np.maximum(lo[:, 0], 0.0)
    touch = rng.random(nb) < 0.2  # boxes touching psi = theta = +-90 deg
    s = np.where(rng.random(nb) < 0.5, -1.0, 1.0)
    lo[touch, 1:] = np.where(s[touch, None] > 0, HALF_PI - 2 * half[touch, 1:], -HALF_PI)
    hi[touch, 1:] = lo[touch, 1:] + 2 * half[touch, 1:]
    rlo = np.empty((nb, N_OUT, 4))
    rhi = np.empty((nb, N_OUT, 4))
    _tripod_dual_iv(lo, hi, rlo, rhi)
    t = rng.random((nb, k, 3))
    t[:, 0], t[:, 1] = 0.0, 1.0  # two opposite corners
    pts = np.clip(lo[:, None, :] + t * (hi - lo)[:, None, :], lo[:, None, :], hi[:, None, :])
    dual = np.empty((nb * k, N_OUT, 4))
    _tripod_dual_f(pts.reshape(-1, 3), dual)
    dual = dual.reshape(nb, k, N_OUT, 4)
    for j in range(N_OUT):
        for comp in range(4):
            _assert_inside(rlo[:, j, comp], rhi[:, j, comp], dual[:, :, j, comp], f"out {j}/{comp}")
    assert nb * k >= 10_000
    # the partials are finite and (for small boxes) narrow
    small = w < 1e-3
    assert np.all(np.isfinite(rlo)) and np.all(np.isfinite(rhi))
    assert np.median((rhi - rlo)[small, 0, 1:]) < 1e-3


# ----------------------------------------------------------------------------------------
# Type, boxing, helpers
# ----------------------------------------------------------------------------------------
@njit(cache=True)
def _identity(d):
    return d


@njit(cache=True)
def _helpers(x):
    a, b, c = variables(x, 2.0, 3.0)
    k = constant(x)
    return value(a * b), partials(a * b * c), k.d0


@njit(cache=True)
def _mixed_ctor(x):
    return Dual(x, 1.0, 0, 0)


@njit(cache=True)
def _dual_float_times_interval(d, x):
    return d * x


def test_boxing_and_typing():
    d = Dual(1.5, 2.0, -3.0, 4)
    assert _identity(d) == d and d.grad == (2.0, -3.0, 4.0)
    di = Dual(Interval(1.0, 2.0), 1.0)
    assert isinstance(di.d1, Interval) and di.d1 == Interval(0.0)
    assert _identity(di) == di
    assert pickle.loads(pickle.dumps(di)) == di
    assert _mixed_ctor(Interval(1.0, 2.0)) == Dual(Interval(1.0, 2.0), 1.0, 0.0, 0.0)
    assert _mixed_ctor(1.0) == Dual(1.0, 1.0, 0.0, 0.0)
    assert dual_float.name.startswith("Dual[float64|") and "Interval[" in dual_interval.name
    assert _helpers(2.0) == (4.0, (6.0, 6.0, 4.0), 0.0)
    v, g, k0 = _helpers(Interval(2.0))
    assert v.lo <= 4.0 <= v.hi and g[0].lo <= 6.0 <= g[0].hi and k0 == Interval(0.0)
    assert v.hi - v.lo < 1e-14
    with pytest.raises(TypingError):
        _dual_float_times_interval(Dual(1.0), Interval(1.0, 2.0))
