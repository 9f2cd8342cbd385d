"""Reference material for ``tests/test_interval.py``.

* Vectorised samplers of boxes ``(lo, hi)`` (float64 arrays, shape ``(n,)``) and of points
  inside them (shape ``(n, k)``, endpoints included).
* Exact point values with mpmath at ``MP_DPS`` decimal digits (mpmath is imported lazily,
  so the samplers work without it).
* A naive rigorous range reference through ``mpmath.iv`` (53-bit outward-rounded interval
  arithmetic), used only to check that ``coverings.interval`` is not much wider.
"""

from __future__ import annotations

import math

import numpy as np

MP_DPS = 50
HALF_PI = math.pi / 2

# Box-centre families: name -> sampler(rng, n) -> float64 array (n,).


def _log_uniform(rng: np.random.Generator, n: int, lo_exp: float, hi_exp: float) -> np.ndarray:
    return 10.0 ** rng.uniform(lo_exp, hi_exp, n)


def _signs(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.choice(np.array([-1.0, 1.0]), n)


def centers(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """Box centres of one family.

    ``wide``: U(-10, 10); ``zero``: +-10**U(-300, 0) and exact 0; ``halfpi``: ``k pi/2`` (k in
    -8..8) exactly or offset by +-10**U(-17, -1); ``large``: +-10**U(2, 9); ``unit``: around
    [-1, 1] and its ends; ``positive``: 10**U(-300, 8) and 0; ``tripod``: U(-95 deg, 95 deg);
    ``hugehalfpi``: ``fl(k * fl(pi/2))`` for ``|k|`` in [1e6, 6e14].
    """
    if kind == "wide":
        return rng.uniform(-10.0, 10.0, n)
    if kind == "zero":
        c = _signs(rng, n) * _log_uniform(rng, n, -300, 0)
        c[rng.random(n) < 0.1] = 0.0
        return c
    if kind == "halfpi":
        k = rng.integers(-8, 9, n).astype(np.float64)
        off = _signs(rng, n) * _log_uniform(rng, n, -17, -1)
        off[rng.random(n) < 0.25] = 0.0
        return k * HALF_PI + off
    if kind == "large":
        return _signs(rng, n) * _log_uniform(rng, n, 2, 9)
    if kind == "unit":
        c = rng.uniform(-1.2, 1.2, n)
        m = rng.random(n) < 0.5
        c[m] = _signs(rng, int(m.sum())) * (1.0 + rng.normal(0.0, 1e-6, int(m.sum())))
        return c
    if kind == "positive":
        c = _log_uniform(rng, n, -300, 8)
        c[rng.random(n) < 0.1] = 0.0
        return c
    if kind == "tripod":
        return rng.uniform(-math.radians(95.0), math.radians(95.0), n)
    if kind == "hugehalfpi":  # float nearest to k pi/2 for |k| up to 6e14 (ulp up to 0.125)
        k = np.floor(_log_uniform(rng, n, 6, 14.8)) * _signs(rng, n)
        return k * HALF_PI
    raise ValueError(kind)


def boxes(
    rng: np.random.Generator,
    n: int,
    kinds: tuple[str, ...],
    width_exp: tuple[float, float] = (-15.0, 1.0),
    zero_frac: float = 0.05,
    touch_frac: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` boxes whose centres are drawn evenly from ``kinds``.

    Widths are ``10**U(width_exp)`` times ``|c|`` (relative, half the boxes) or times
    ``|c| + 1`` (so several orders of magnitude); a fraction ``zero_frac`` is degenerate and
    a fraction ``touch_frac`` has the centre itself as an endpoint.
    Returns ``(lo, hi)``, float64 arrays of shape (n,).
    """
    parts = np.array_split(np.arange(n), len(kinds))
    c = np.empty(n)
    for kind, idx in zip(kinds, parts):
        c[idx] = centers(rng, idx.size, kind)
    scale = np.abs(c) + (rng.random(n) < 0.5)
    w = scale * _log_uniform(rng, n, *width_exp)
    w[rng.random(n) < zero_frac] = 0.0
    s = rng.random(n)
    t = rng.random(n)
    s[t < touch_frac / 2] = 0.0
    s[(t >= touch_frac / 2) & (t < touch_frac)] = 1.0
    lo = c - s * w
    hi = c + (1.0 - s) * w
    return lo, np.maximum(lo, hi)


def sample_points(rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray, k: int = 8):
    """Points in each box, shape ``(n, k)``: column 0 = lo, 1 = hi, 2 = the float just inside
    lo, the rest uniform (clipped to the box)."""
    n = lo.size
    t = rng.random((n, k))
    p = lo[:, None] + t * (hi - lo)[:, None]
    p[:, 0] = lo
    p[:, 1] = hi
    if k > 2:
        p[:, 2] = np.minimum(np.nextafter(lo, np.inf), hi)
    return np.clip(p, lo[:, None], hi[:, None])


# Exact references ----------------------------------------------------------------------


def mp_value(name: str, *args: float):
    """Exact value of ``name`` at float64 arguments (mpmath, ``MP_DPS`` digits), or None where
    undefined. ``name`` in sin, cos, sqrt, atan2, div, atan, acos, exp, log."""
    import mpmath

    with mpmath.workdps(MP_DPS):
        a = [mpmath.mpf(float(v)) for v in args]
        if name == "sin":
            return mpmath.sin(a[0])
        if name == "cos":
            return mpmath.cos(a[0])
        if name == "sqrt":
            return None if a[0] < 0 else mpmath.sqrt(a[0])
        if name == "atan2":
            if a[0] == 0 and a[1] == 0:
                return None
            return mpmath.atan2(a[0], a[1])
        if name == "div":
            return None if a[1] == 0 else a[0] / a[1]
        if name == "atan":
            return mpmath.atan(a[0])
        if name == "acos":
            return None if abs(a[0]) > 1 else mpmath.acos(a[0])
        if name == "exp":
            return mpmath.exp(a[0])
        if name == "log":
            return None if a[0] <= 0 else mpmath.log(a[0])
    raise ValueError(name)


def mp_exact(name: str, *args: float):
    """Value of ``+ - * sq cube`` at float64 arguments with mpmath (``MP_DPS`` digits)."""
    import mpmath

    with mpmath.workdps(MP_DPS):
        a = [mpmath.mpf(float(v)) for v in args]
        ops = {
            "add": lambda: a[0] + a[1],
            "sub": lambda: a[0] - a[1],
            "mul": lambda: a[0] * a[1],
            "pow2": lambda: a[0] ** 2,
            "pow3": lambda: a[0] ** 3,
        }
        return ops[name]()


def mp_trig_range(name: str, lo: float, hi: float):
    """Exact range ``(min, max)`` (mpf) of sin or cos over ``[lo, hi]`` (finite bounds)."""
    import mpmath

    with mpmath.workdps(MP_DPS):
        f = mpmath.sin if name == "sin" else mpmath.cos
        a, b = mpmath.mpf(float(lo)), mpmath.mpf(float(hi))
        vals = [f(a), f(b)]
        shift = 1 if name == "sin" else 0  # extremes at m pi/2 with (m - shift) % 4 in {0, 2}
        m0 = int(mpmath.ceil(2 * a / mpmath.pi))
        m1 = int(mpmath.floor(2 * b / mpmath.pi))
        for m in range(m0, min(m1, m0 + 4) + 1):
            k = (m - shift) % 4
            if k == 0:
                vals.append(mpmath.mpf(1))
            elif k == 2:
                vals.append(mpmath.mpf(-1))
        return min(vals), max(vals)


def mp_inside(value, lo: float, hi: float) -> bool:
    """``lo <= value <= hi`` compared exactly (value an mpf)."""
    import mpmath

    with mpmath.workdps(MP_DPS):
        return mpmath.mpf(lo) <= value <= mpmath.mpf(hi)


def naive_range(name: str, *bounds: float) -> tuple[float, float]:
    """Rigorous 53-bit enclosure of ``name`` over the box(es) from ``mpmath.iv``.

    ``bounds`` is ``(lo, hi)`` for unary and ``(alo, ahi, blo, bhi)`` for binary names
    (add, sub, mul, div, sq, sin, cos, sqrt, exp, log, atan2).
    """
    import mpmath

    iv = mpmath.iv
    old = iv.prec
    iv.prec = 53
    try:
        a = iv.mpf([bounds[0], bounds[1]])
        b = iv.mpf([bounds[2], bounds[3]]) if len(bounds) == 4 else None
        ops = {
            "add": lambda: a + b,
            "sub": lambda: a - b,
            "mul": lambda: a * b,
            "div": lambda: a / b,
            "sq": lambda: a**2,
            "sin": lambda: iv.sin(a),
            "cos": lambda: iv.cos(a),
            "sqrt": lambda: iv.sqrt(a),
            "exp": lambda: iv.exp(a),
            "log": lambda: iv.log(a),
            "atan2": lambda: iv.atan2(a, b),
        }
        r = ops[name]()
        return float(r.a), float(r.b)
    finally:
        iv.prec = old
