"""Outward-rounded interval arithmetic as a Numba extension type.

The same ``@njit`` formula, written with ordinary operators and ``math.*`` calls, compiles
both for ``float64`` arguments (point evaluation) and for :class:`Interval` arguments (a
guaranteed enclosure of the formula's range over a box)::

    @njit(cache=True)
    def f(psi, theta):
        return math.atan2(math.sin(psi) * math.sin(theta), math.cos(psi) + math.cos(theta))

    f(0.1, 0.2)                                   # float
    f(Interval(0.1, 0.2), Interval(-0.3, 0.4))    # Interval enclosing f over the box

Representation
    ``Interval`` is the closed real interval ``[lo, hi]`` with float64 bounds. In compiled
    code it is a value type (an LLVM struct of two doubles, no heap allocation); it is boxed
    to / unboxed from the Python class :class:`Interval` (``__slots__ = ("lo", "hi")``) when
    it crosses the Python boundary. Infinite bounds mean "unbounded"; the set is always a set
    of reals. Mixed operands (``Interval op float/int`` and ``float/int op Interval``) treat
    the scalar as the degenerate interval ``[c, c]``; float constants are taken as exact
    (integers beyond 2**53 are widened by one ulp).

Supported in compiled code
    ``+ - * /``, unary ``- +``, in-place variants, ``x ** n`` for integer ``n`` (``n >= 0``
    exact-range powers, ``x ** 2`` is the true square, ``[0, max**2]`` when ``0 in x``;
    negative ``n`` as ``1 / x**|n|``), ``abs``, ``min``/``max`` of two operands,
    ``math.sqrt, exp, log, sin, cos, atan, asin, acos, atan2, fabs``. Comparisons are not
    defined (they are ambiguous for intervals): write constraint code with :func:`lower` /
    :func:`upper`, which also accept floats.

Rounding guarantee
    Every result encloses the exact real range over the box. It also encloses the float64
    point evaluation of the same formula at any point of the box (rounding is monotone;
    for libm functions this needs libm errors below ``LIBM_ULPS - 1`` ulp).
    * ``+ - * /``, integer powers and ``sqrt`` are correctly rounded in IEEE 754, so one
      float step outward on each bound (per multiplication for powers) is enough. It is
      taken branch-free as v ∓ (|v|·2⁻⁵² + 1e-300) (:func:`_dn` / :func:`_up`): at least
      one step, at most two, plus 1e-300 absolute (so an exact 0 never becomes a
      subnormal; it matters only for bounds below ~1e-284). All-finite operands take a
      fast path without NaN/infinity tests. Negation, ``abs``, ``min``, ``max`` are exact
      and not widened.
    * ``sin cos atan asin acos atan2 exp log`` come from the platform libm, which is not
      correctly rounded (glibc documents errors up to 1-2 ulp); their endpoint values are
      widened by ``LIBM_ULPS`` (= 4) ulp per side by :func:`_widen_lo` / :func:`_widen_hi` and
      then clipped to the function's true range (e.g. ``[-1, 1]``, ``[-pi, pi]``, where the
      ``pi`` bound is ``math.pi`` rounded *up*, since ``math.pi < pi``).
    * sin/cos: an extreme +-1 is included when a critical point ``k*pi/2`` *may* lie in the
      box; the test works on an outward enclosure of ``x / pi`` so it errs on the side of
      including the extreme. Boxes of width ``>= 2 pi``, with infinite bounds or with
      ``|x| > 1e15`` give ``[-1, 1]``.
    * atan2(y, x): if the box contains the origin or meets the branch cut
      ``{x < 0, y = 0}`` (either sign of zero) the result is ``[-pi, pi]`` (outward);
      otherwise the range is attained at the four corners.
    * ``x / y`` with ``0 in y`` is ``(-inf, inf)``. Products ``0 * inf`` of bounds are taken
      as 0 (sound: the bounds describe sets of reals); ``inf - inf`` and ``inf / inf`` of
      bounds give the outward infinity, never NaN.
    No ``fastmath`` is used anywhere (it would allow reassociation and break the rounding
    argument). Every jitted function is ``cache=True``.

NaN / empty convention
    A NaN in any input bound makes the result ``Interval(nan, nan)``. Functions whose domain
    does not meet the box (``sqrt`` or ``log`` of an interval entirely ``< 0``,
    ``acos``/``asin`` entirely outside ``[-1, 1]``) also return
    ``Interval(nan, nan)``, the "empty / undecided" marker. Classification code must treat
    any NaN bound as *undecided*; see :func:`has_nan`. Partially out-of-domain boxes are
    clipped to the domain (``sqrt([-1, 4]) = [0, 2]``, ``log([-1, 0]) = [-inf, -inf]`` as
    ``log(0) = -inf`` in float64): the enclosure holds where the formula is defined, the
    caller has to check the domain condition itself if it matters.

Performance
    Everything is inlined value code (no allocation): the tripod-like test formula (7 sin/cos,
    1 atan2, ~14 arithmetic operations) takes ~0.3 us per Interval evaluation vs ~0.05 us
    for floats.

Limitations
    * Extension types do not exist without the JIT: ``NUMBA_DISABLE_JIT=1`` is not supported
      for code using :class:`Interval`.
    * Plain-Python ``+ - * / ** abs`` and unary ``- +`` on :class:`Interval` objects work by
      calling small jitted functions (slow, for interactive use); ``math.sin(Interval(...))``
      in plain Python does not work, call it from an ``@njit`` function.
    * Numba's on-disk cache of a ``cache=True`` function in *another* module that was
      compiled against ``Interval`` only tracks that module's source file, not this one,
      so stale (possibly unsound) machine code can be loaded after this file is edited.
      Mitigation: the Numba type name carries a hash of this file (``Interval[<hash>]``), so
      functions with an ``Interval`` in their *signature* are recompiled automatically;
      functions that only build Interval values internally from float arguments are not.
      After editing this file, clear the ``__pycache__`` directories (``*.nbi``/``*.nbc``).
"""

from __future__ import annotations

import hashlib
import logging
import math
import operator

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import (
    NativeValue,
    as_numba_type,
    box,
    intrinsic,
    lower_builtin,
    make_attribute_wrapper,
    models,
    overload,
    register_model,
    type_callable,
    typeof_impl,
    unbox,
)

__all__ = [
    "Interval",
    "IntervalType",
    "interval_type",
    "LIBM_ULPS",
    "interval_from_bounds",
    "lower",
    "upper",
    "width",
    "mid",
    "hull",
    "intersects",
    "contains",
    "sq",
    "has_nan",
]

logger = logging.getLogger(__name__)

#: Outward widening (ulp per side) applied to libm results (sin, cos, atan, atan2, ...).
LIBM_ULPS = 4

_INF = math.inf
_NAN = math.nan
_PI_UP = float(np.nextafter(math.pi, math.inf))  # > pi  (math.pi < pi)
_HALF_PI_UP = 0.5 * _PI_UP  # > pi/2, exact halving
_TWO53 = 9007199254740992.0
_TRIG_MAX_ARG = 1e15


# ----------------------------------------------------------------------------------------
# Python class
# ----------------------------------------------------------------------------------------
class Interval:
    """Closed interval ``[lo, hi]`` of reals with float64 bounds.

    ``Interval(v)`` is the degenerate interval ``[v, v]``. The constructor does not validate
    (``Interval(nan, nan)`` is the empty/undecided marker); use :func:`interval_from_bounds`
    for a checked construction. Arithmetic in plain Python is forwarded to jitted code.
    """

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi=None):
        self.lo = float(lo)
        self.hi = self.lo if hi is None else float(hi)

    def __repr__(self):
        return f"Interval({self.lo!r}, {self.hi!r})"

    def __eq__(self, other):
        if not isinstance(other, Interval):
            return NotImplemented
        return _same(self.lo, other.lo) and _same(self.hi, other.hi)

    def __hash__(self):
        return hash((self.lo, self.hi))

    def __reduce__(self):
        return (Interval, (self.lo, self.hi))

    # -- plain-Python arithmetic, forwarded to jitted code (slow; for interactive use) --
    def __add__(self, o):
        return _py_add(self, o) if _operand_ok(o) else NotImplemented

    def __radd__(self, o):
        return _py_add(o, self) if _operand_ok(o) else NotImplemented

    def __sub__(self, o):
        return _py_sub(self, o) if _operand_ok(o) else NotImplemented

    def __rsub__(self, o):
        return _py_sub(o, self) if _operand_ok(o) else NotImplemented

    def __mul__(self, o):
        return _py_mul(self, o) if _operand_ok(o) else NotImplemented

    def __rmul__(self, o):
        return _py_mul(o, self) if _operand_ok(o) else NotImplemented

    def __truediv__(self, o):
        return _py_div(self, o) if _operand_ok(o) else NotImplemented

    def __rtruediv__(self, o):
        return _py_div(o, self) if _operand_ok(o) else NotImplemented

    def __pow__(self, n):
        if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
            return _py_pow(self, int(n))
        return NotImplemented

    def __neg__(self):
        return _py_neg(self)

    def __pos__(self):
        return _py_pos(self)

    def __abs__(self):
        return _py_abs(self)


def _same(a: float, b: float) -> bool:
    return a == b or (a != a and b != b)


def _operand_ok(o) -> bool:
    if isinstance(o, bool):
        return False
    return isinstance(o, (Interval, int, float, np.integer, np.floating))


# ----------------------------------------------------------------------------------------
# Numba type, model, constructor, boxing
# ----------------------------------------------------------------------------------------
def _source_tag() -> str:
    """Short hash of this file; part of the Numba type name so that cached machine code of
    functions whose *signature* contains ``Interval`` is invalidated when this file changes."""
    try:
        with open(__file__, "rb") as fh:
            return hashlib.sha1(fh.read()).hexdigest()[:10]
    except OSError:  # pragma: no cover - no source available
        return "nosource"


class IntervalType(types.Type):
    """Numba type of :class:`Interval` (a struct of two float64)."""

    def __init__(self):
        super().__init__(name=f"Interval[{_source_tag()}]")


interval_type = IntervalType()


@typeof_impl.register(Interval)
def _typeof_interval(val, c):
    return interval_type


as_numba_type.register(Interval, interval_type)


@type_callable(Interval)
def _type_interval(context):
    def typer(lo, hi=None):
        if isinstance(lo, (types.Float, types.Integer)):
            if hi is None or isinstance(hi, (types.Float, types.Integer, types.NoneType)):
                return interval_type
        return None

    return typer


@register_model(IntervalType)
class _IntervalModel(models.StructModel):
    def __init__(self, dmm, fe_type):
        members = [("lo", types.float64), ("hi", types.float64)]
        models.StructModel.__init__(self, dmm, fe_type, members)


make_attribute_wrapper(IntervalType, "lo", "lo")
make_attribute_wrapper(IntervalType, "hi", "hi")


def _make_struct(context, builder, lo, hi):
    iv = cgutils.create_struct_proxy(interval_type)(context, builder)
    iv.lo = lo
    iv.hi = hi
    return iv._getvalue()


@lower_builtin(Interval, types.Number, types.Number)
def _impl_interval2(context, builder, sig, args):
    lo = context.cast(builder, args[0], sig.args[0], types.float64)
    hi = context.cast(builder, args[1], sig.args[1], types.float64)
    return _make_struct(context, builder, lo, hi)


@lower_builtin(Interval, types.Number)
def _impl_interval1(context, builder, sig, args):
    v = context.cast(builder, args[0], sig.args[0], types.float64)
    return _make_struct(context, builder, v, v)


@lower_builtin(Interval, types.Number, types.NoneType)
def _impl_interval1n(context, builder, sig, args):
    v = context.cast(builder, args[0], sig.args[0], types.float64)
    return _make_struct(context, builder, v, v)


@unbox(IntervalType)
def _unbox_interval(typ, obj, c):
    lo_obj = c.pyapi.object_getattr_string(obj, "lo")
    hi_obj = c.pyapi.object_getattr_string(obj, "hi")
    iv = cgutils.create_struct_proxy(typ)(c.context, c.builder)
    iv.lo = c.pyapi.float_as_double(lo_obj)
    iv.hi = c.pyapi.float_as_double(hi_obj)
    c.pyapi.decref(lo_obj)
    c.pyapi.decref(hi_obj)
    is_error = cgutils.is_not_null(c.builder, c.pyapi.err_occurred())
    return NativeValue(iv._getvalue(), is_error=is_error)


@box(IntervalType)
def _box_interval(typ, val, c):
    iv = cgutils.create_struct_proxy(typ)(c.context, c.builder, value=val)
    lo_obj = c.pyapi.float_from_double(iv.lo)
    hi_obj = c.pyapi.float_from_double(iv.hi)
    class_obj = c.pyapi.unserialize(c.pyapi.serialize_object(Interval))
    res = c.pyapi.call_function_objargs(class_obj, (lo_obj, hi_obj))
    c.pyapi.decref(lo_obj)
    c.pyapi.decref(hi_obj)
    c.pyapi.decref(class_obj)
    return res


def _is_iv(t) -> bool:
    return isinstance(t, IntervalType)


def _is_int(t) -> bool:
    return isinstance(t, types.Integer)


def _is_flt(t) -> bool:
    return isinstance(t, types.Float)


def _is_num(t) -> bool:
    return _is_int(t) or _is_flt(t)


# ----------------------------------------------------------------------------------------
# Rounding primitives (bounds)
# ----------------------------------------------------------------------------------------
@intrinsic
def _f2i(typingctx, x):
    """Bit pattern of a float64 as int64."""
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, sig, args):
        v = context.cast(builder, args[0], sig.args[0], types.float64)
        return builder.bitcast(v, ir.IntType(64))

    return types.int64(x), codegen


@intrinsic
def _i2f(typingctx, k):
    """float64 with the bit pattern of an int64."""
    if not isinstance(k, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        v = context.cast(builder, args[0], sig.args[0], types.int64)
        return builder.bitcast(v, ir.DoubleType())

    return types.float64(k), codegen


_INF_BITS = 0x7FF0000000000000
_MAG_MASK = 0x7FFFFFFFFFFFFFFF


@njit(cache=True)
def _step(v, n):
    """``v`` moved ``n`` float64 steps (``n > 0`` up, ``n < 0`` down), like ``n`` repeated
    ``np.nextafter``: +-0 both count as 0, infinities saturate, NaN stays NaN."""
    if math.isnan(v):
        return v
    i = _f2i(v)
    k = i if i >= 0 else -(i & _MAG_MASK)  # monotone integer key of v
    k += n
    if k > _INF_BITS:
        k = _INF_BITS
    elif k < -_INF_BITS:
        k = -_INF_BITS
    if k >= 0:
        return _i2f(k)
    return -_i2f(-k)


#: Absolute part of the outward rounding of arithmetic (:func:`_dn`, :func:`_up`) and floor
#: of the libm widening (:func:`_widen_lo`): one step from an exact 0 is the subnormal
#: 5e-324, and subnormal operands make every later floating-point operation ~100x slower
#: on x86. (A result within 2e-308 of ±1e-300 could still round to a subnormal: harmless
#: for soundness, and not met in practice.)
_TINY = 1e-300
_ULP_REL = 2.0**-52  # ulp(v) <= |v|·2⁻⁵² for every finite v
_MAX_FLOAT = float(np.finfo(np.float64).max)


@njit(cache=True, inline="always")
def _tiny_lo(w):
    if -_TINY < w < _TINY:
        return -_TINY if w <= 0.0 else 0.0
    return w


@njit(cache=True, inline="always")
def _tiny_hi(w):
    if -_TINY < w < _TINY:
        return _TINY if w >= 0.0 else 0.0
    return w


@njit(cache=True)
def _dn(v):
    """A float64 at least one step below ``v`` (outward rounding of a correctly rounded
    result): v - (|v|·2⁻⁵² + 1e-300). |v|·2⁻⁵² ≥ ulp(v), so the difference rounds to the
    float before v or the one before that (rounding is monotone); the absolute 1e-300
    (:data:`_TINY`) takes an exact 0 to -1e-300, not to a subnormal, and widens only
    bounds below ~1e-284 in magnitude by more than an ulp. Branch-free; +inf gives the
    largest float; -inf and NaN stay."""
    w = v - (abs(v) * _ULP_REL + _TINY)
    return w if v != _INF else _MAX_FLOAT


@njit(cache=True)
def _up(v):
    """A float64 at least one step above ``v`` (mirror of :func:`_dn`)."""
    w = v + (abs(v) * _ULP_REL + _TINY)
    return w if v != -_INF else -_MAX_FLOAT


@njit(cache=True)
def _widen_lo(v, n_ulp):
    """``v`` moved ``n_ulp`` float64 steps down (tiny-value rule of :func:`_dn`)."""
    return _tiny_lo(_step(v, -n_ulp))


@njit(cache=True)
def _widen_hi(v, n_ulp):
    """``v`` moved ``n_ulp`` float64 steps up (tiny-value rule of :func:`_up`)."""
    return _tiny_hi(_step(v, n_ulp))


@njit(cache=True)
def _bad(x):
    return math.isnan(x.lo) or math.isnan(x.hi)


@njit(cache=True)
def _nan_iv():
    return Interval(_NAN, _NAN)


@njit(cache=True)
def _entire():
    return Interval(-_INF, _INF)


@njit(cache=True)
def _from_float(c):
    return Interval(c, c)


@njit(cache=True)
def _from_int(n):
    f = float(n)
    if abs(f) >= _TWO53:  # conversion may have rounded
        return Interval(_dn(f), _up(f))
    return Interval(f, f)


def _scalar_converter(t):
    if _is_flt(t):
        return _from_float
    if _is_int(t):
        return _from_int
    return None


# ----------------------------------------------------------------------------------------
# Interval kernels (Interval -> Interval)
# ----------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _finite4(a, b):
    """All four bounds finite (one test: a sum of finite values is finite unless it
    overflows, which only sends the caller to its general path)."""
    t = (a.lo + a.hi) + (b.lo + b.hi)
    return t - t == 0.0


@njit(cache=True)
def _add(a, b):
    if _finite4(a, b):
        return Interval(_dn(a.lo + b.lo), _up(a.hi + b.hi))
    if _bad(a) or _bad(b):
        return _nan_iv()
    lo = a.lo + b.lo
    hi = a.hi + b.hi
    if math.isnan(lo):  # -inf + inf
        lo = -_INF
    if math.isnan(hi):
        hi = _INF
    return Interval(_dn(lo), _up(hi))


@njit(cache=True)
def _sub(a, b):
    if _finite4(a, b):
        return Interval(_dn(a.lo - b.hi), _up(a.hi - b.lo))
    if _bad(a) or _bad(b):
        return _nan_iv()
    lo = a.lo - b.hi
    hi = a.hi - b.lo
    if math.isnan(lo):
        lo = -_INF
    if math.isnan(hi):
        hi = _INF
    return Interval(_dn(lo), _up(hi))


@njit(cache=True)
def _neg(a):
    if _bad(a):
        return _nan_iv()
    return Interval(-a.hi, -a.lo)


@njit(cache=True)
def _pos(a):
    if _bad(a):
        return _nan_iv()
    return a


@njit(cache=True)
def _bmul(u, v):
    """Product of two bounds; ``0 * inf`` -> 0 (bounds of sets of reals)."""
    p = u * v
    if math.isnan(p):
        return 0.0
    return p


@njit(cache=True)
def _mul(a, b):
    if _finite4(a, b):  # no 0·inf, no NaN: plain products
        p1 = a.lo * b.lo
        p2 = a.lo * b.hi
        p3 = a.hi * b.lo
        p4 = a.hi * b.hi
        return Interval(_dn(min(min(p1, p2), min(p3, p4))), _up(max(max(p1, p2), max(p3, p4))))
    if _bad(a) or _bad(b):
        return _nan_iv()
    p1 = _bmul(a.lo, b.lo)
    p2 = _bmul(a.lo, b.hi)
    p3 = _bmul(a.hi, b.lo)
    p4 = _bmul(a.hi, b.hi)
    lo = min(min(p1, p2), min(p3, p4))
    hi = max(max(p1, p2), max(p3, p4))
    return Interval(_dn(lo), _up(hi))


@njit(cache=True)
def _qlo(u, v):
    """Lower candidate of the quotient of bounds ``u / v`` (``v != 0``)."""
    q = u / v
    if math.isnan(q):  # inf / inf: any magnitude in [0, inf]
        return 0.0 if (u > 0.0) == (v > 0.0) else -_INF
    return q


@njit(cache=True)
def _qhi(u, v):
    q = u / v
    if math.isnan(q):
        return _INF if (u > 0.0) == (v > 0.0) else 0.0
    return q


@njit(cache=True)
def _div(a, b):
    if _finite4(a, b) and (b.lo > 0.0 or b.hi < 0.0):  # no inf/inf, no 0 in b
        q1 = a.lo / b.lo
        q2 = a.lo / b.hi
        q3 = a.hi / b.lo
        q4 = a.hi / b.hi
        return Interval(_dn(min(min(q1, q2), min(q3, q4))), _up(max(max(q1, q2), max(q3, q4))))
    if _bad(a) or _bad(b):
        return _nan_iv()
    if b.lo <= 0.0 <= b.hi:
        return _entire()
    lo = min(min(_qlo(a.lo, b.lo), _qlo(a.lo, b.hi)), min(_qlo(a.hi, b.lo), _qlo(a.hi, b.hi)))
    hi = max(max(_qhi(a.lo, b.lo), _qhi(a.lo, b.hi)), max(_qhi(a.hi, b.lo), _qhi(a.hi, b.hi)))
    return Interval(_dn(lo), _up(hi))


@njit(cache=True)
def _sq(a):
    """True square ``{t**2 : t in a}``."""
    if _bad(a):
        return _nan_iv()
    if a.lo >= 0.0:
        return Interval(max(_dn(a.lo * a.lo), 0.0), _up(a.hi * a.hi))
    if a.hi <= 0.0:
        return Interval(max(_dn(a.hi * a.hi), 0.0), _up(a.lo * a.lo))
    m = max(-a.lo, a.hi)
    return Interval(0.0, _up(m * m))


@njit(cache=True)
def _pow_dn(v, n):
    """Lower bound of ``v**n`` for ``v >= 0``, ``n >= 1`` (square-and-multiply, rounded down)."""
    r = 0.0
    have = False
    while n > 0:
        if n & 1:
            r = max(_dn(r * v), 0.0) if have else v
            have = True
        n >>= 1
        if n > 0:
            v = max(_dn(v * v), 0.0)
    return r


@njit(cache=True)
def _pow_up(v, n):
    """Upper bound of ``v**n`` for ``v >= 0``, ``n >= 1`` (square-and-multiply, rounded up)."""
    r = 0.0
    have = False
    while n > 0:
        if n & 1:
            r = _up(r * v) if have else v
            have = True
        n >>= 1
        if n > 0:
            v = _up(v * v)
    return r


@njit(cache=True)
def _pown_nonneg(a, n):
    """``{t**n : t in a}`` for integer ``n >= 0`` (no NaN bounds)."""
    if n == 2:
        return _sq(a)
    if n == 0:
        return Interval(1.0, 1.0)
    if n == 1:
        return a
    if n % 2 == 1:  # odd: monotone increasing
        lo = _pow_dn(a.lo, n) if a.lo >= 0.0 else -_pow_up(-a.lo, n)
        hi = _pow_up(a.hi, n) if a.hi >= 0.0 else -_pow_dn(-a.hi, n)
        return Interval(lo, hi)
    if a.lo >= 0.0:
        return Interval(_pow_dn(a.lo, n), _pow_up(a.hi, n))
    if a.hi <= 0.0:
        return Interval(_pow_dn(-a.hi, n), _pow_up(-a.lo, n))
    return Interval(0.0, _pow_up(max(-a.lo, a.hi), n))


@njit(cache=True)
def _pown(a, n):
    """``{t**n : t in a}`` for integer ``n`` (negative ``n`` as ``1 / a**|n|``)."""
    if _bad(a):
        return _nan_iv()
    if n >= 0:
        return _pown_nonneg(a, n)
    return _div(Interval(1.0, 1.0), _pown_nonneg(a, -n))


@njit(cache=True)
def _abs(a):
    if _bad(a):
        return _nan_iv()
    if a.lo >= 0.0:
        return a
    if a.hi <= 0.0:
        return Interval(-a.hi, -a.lo)
    return Interval(0.0, max(-a.lo, a.hi))


@njit(cache=True)
def _min(a, b):
    if _bad(a) or _bad(b):
        return _nan_iv()
    return Interval(min(a.lo, b.lo), min(a.hi, b.hi))


@njit(cache=True)
def _max(a, b):
    if _bad(a) or _bad(b):
        return _nan_iv()
    return Interval(max(a.lo, b.lo), max(a.hi, b.hi))


@njit(cache=True)
def _sqrt(a):
    if _bad(a) or a.hi < 0.0:
        return _nan_iv()
    lo = max(a.lo, 0.0)
    return Interval(max(_dn(math.sqrt(lo)), 0.0), _up(math.sqrt(a.hi)))


@njit(cache=True)
def _exp(a):
    if _bad(a):
        return _nan_iv()
    lo = max(_widen_lo(math.exp(a.lo), LIBM_ULPS), 0.0)
    return Interval(lo, _widen_hi(math.exp(a.hi), LIBM_ULPS))


@njit(cache=True)
def _log(a):
    if _bad(a) or a.hi < 0.0:
        return _nan_iv()
    if a.hi == 0.0:  # only the point 0 is left; log(0) = -inf as in float evaluation
        return Interval(-_INF, -_INF)
    lo = -_INF if a.lo <= 0.0 else _widen_lo(math.log(a.lo), LIBM_ULPS)
    return Interval(lo, _widen_hi(math.log(a.hi), LIBM_ULPS))


@njit(cache=True)
def _trig(a, shift):
    """Range of cos (``shift=0``) or sin (``shift=1``) over ``a``.

    Critical points are ``x = m * pi / 2``; with ``k = (m - shift) mod 4`` the function is
    +1 at ``k == 0`` and -1 at ``k == 2``. ``m`` is tested against an outward enclosure
    ``[u_lo, u_hi]`` of ``2 x / pi`` so a critical point that may be inside is included.
    """
    if _bad(a):
        return _nan_iv()
    lo = a.lo
    hi = a.hi
    if not (-_TRIG_MAX_ARG <= lo <= _TRIG_MAX_ARG and -_TRIG_MAX_ARG <= hi <= _TRIG_MAX_ARG):
        return Interval(-1.0, 1.0)
    if lo == hi:  # a point: the widened libm value, within [-1, 1] (no extremum to add)
        v = math.cos(lo) if shift == 0 else math.sin(lo)
        return Interval(max(_widen_lo(v, LIBM_ULPS), -1.0), min(_widen_hi(v, LIBM_ULPS), 1.0))
    # 2 x / pi: error of fl(x / math.pi) < 1.4 ulp (pi/math.pi - 1 < 4e-17 plus rounding);
    # 4 ulp margin each side. Scaling by 2 is exact (|x| <= 1e15).
    u_lo = _widen_lo(2.0 * (lo / math.pi), 4)
    u_hi = _widen_hi(2.0 * (hi / math.pi), 4)
    if u_hi - u_lo >= 4.0:  # a full period
        return Interval(-1.0, 1.0)
    if shift == 0:
        v1 = math.cos(lo)
        v2 = math.cos(hi)
    else:
        v1 = math.sin(lo)
        v2 = math.sin(hi)
    rlo = min(_widen_lo(v1, LIBM_ULPS), _widen_lo(v2, LIBM_ULPS))
    rhi = max(_widen_hi(v1, LIBM_ULPS), _widen_hi(v2, LIBM_ULPS))
    m0 = int(math.floor(u_lo)) - 1
    m1 = int(math.ceil(u_hi)) + 1
    for m in range(m0, m1 + 1):
        c = float(m)  # exact: |m| < 2**53
        if u_lo <= c <= u_hi:
            k = (m - shift) % 4
            if k == 0:
                rhi = 1.0
            elif k == 2:
                rlo = -1.0
    return Interval(max(rlo, -1.0), min(rhi, 1.0))


@njit(cache=True)
def _cos(a):
    return _trig(a, 0)


@njit(cache=True)
def _sin(a):
    return _trig(a, 1)


@njit(cache=True)
def _atan(a):
    if _bad(a):
        return _nan_iv()
    lo = max(_widen_lo(math.atan(a.lo), LIBM_ULPS), -_HALF_PI_UP)
    hi = min(_widen_hi(math.atan(a.hi), LIBM_ULPS), _HALF_PI_UP)
    return Interval(lo, hi)


@njit(cache=True)
def _asin(a):
    if _bad(a) or a.hi < -1.0 or a.lo > 1.0:
        return _nan_iv()
    lo = max(_widen_lo(math.asin(max(a.lo, -1.0)), LIBM_ULPS), -_HALF_PI_UP)
    hi = min(_widen_hi(math.asin(min(a.hi, 1.0)), LIBM_ULPS), _HALF_PI_UP)
    return Interval(lo, hi)


@njit(cache=True)
def _acos(a):
    if _bad(a) or a.hi < -1.0 or a.lo > 1.0:
        return _nan_iv()
    lo = max(_widen_lo(math.acos(min(a.hi, 1.0)), LIBM_ULPS), 0.0)
    hi = min(_widen_hi(math.acos(max(a.lo, -1.0)), LIBM_ULPS), _PI_UP)
    return Interval(lo, hi)


@njit(cache=True)
def _atan2(y, x):
    """Range of ``atan2(y, x)`` over the box ``y x x``."""
    if _bad(y) or _bad(x):
        return _nan_iv()
    if y.lo <= 0.0 <= y.hi and x.lo < 0.0:  # branch cut {x < 0, y = +-0} (or origin)
        return Interval(-_PI_UP, _PI_UP)
    if y.lo <= 0.0 <= y.hi and x.lo <= 0.0 <= x.hi:  # origin
        return Interval(-_PI_UP, _PI_UP)
    c1 = math.atan2(y.lo, x.lo)
    c2 = math.atan2(y.lo, x.hi)
    c3 = math.atan2(y.hi, x.lo)
    c4 = math.atan2(y.hi, x.hi)
    lo = _widen_lo(min(min(c1, c2), min(c3, c4)), LIBM_ULPS)
    hi = _widen_hi(max(max(c1, c2), max(c3, c4)), LIBM_ULPS)
    return Interval(max(lo, -_PI_UP), min(hi, _PI_UP))


# ----------------------------------------------------------------------------------------
# Overloads of operators and math functions
# ----------------------------------------------------------------------------------------
def _register_binary(fn, kernel):
    """Overload ``fn(a, b)`` for Interval/Interval, Interval/scalar and scalar/Interval."""

    @overload(fn)
    def _ol(a, b):
        if _is_iv(a) and _is_iv(b):
            return lambda a, b: kernel(a, b)
        if _is_iv(a) and _is_num(b):
            cb = _scalar_converter(b)
            return lambda a, b: kernel(a, cb(b))
        if _is_num(a) and _is_iv(b):
            ca = _scalar_converter(a)
            return lambda a, b: kernel(ca(a), b)
        return None

    return _ol


def _register_unary(fn, kernel):
    @overload(fn)
    def _ol(a):
        if _is_iv(a):
            return lambda a: kernel(a)
        return None

    return _ol


for _fn, _kernel in (
    (operator.add, _add),
    (operator.iadd, _add),
    (operator.sub, _sub),
    (operator.isub, _sub),
    (operator.mul, _mul),
    (operator.imul, _mul),
    (operator.truediv, _div),
    (operator.itruediv, _div),
    (min, _min),
    (max, _max),
    (math.atan2, _atan2),
):
    _register_binary(_fn, _kernel)

for _fn, _kernel in (  # type: ignore[assignment]
    (operator.neg, _neg),
    (operator.pos, _pos),
    (abs, _abs),
    (math.fabs, _abs),
    (math.sqrt, _sqrt),
    (math.exp, _exp),
    (math.log, _log),
    (math.sin, _sin),
    (math.cos, _cos),
    (math.atan, _atan),
    (math.asin, _asin),
    (math.acos, _acos),
):
    _register_unary(_fn, _kernel)


def _ol_pow_impl(a, n):
    if _is_iv(a) and _is_int(n):
        return lambda a, n: _pown(a, n)
    return None


overload(operator.pow)(_ol_pow_impl)
overload(operator.ipow)(_ol_pow_impl)


# ----------------------------------------------------------------------------------------
# Generic helpers (accept Interval or float/int)
# ----------------------------------------------------------------------------------------
def _lo_of(x):  # pragma: no cover - typing stub, only usable in jitted code
    raise NotImplementedError


def _hi_of(x):  # pragma: no cover
    raise NotImplementedError


def _as_iv(x):  # pragma: no cover
    raise NotImplementedError


@overload(_lo_of)
def _ol_lo_of(x):
    if _is_iv(x):
        return lambda x: x.lo
    if _is_flt(x):
        return lambda x: x
    if _is_int(x):
        return lambda x: _from_int(x).lo
    return None


@overload(_hi_of)
def _ol_hi_of(x):
    if _is_iv(x):
        return lambda x: x.hi
    if _is_flt(x):
        return lambda x: x
    if _is_int(x):
        return lambda x: _from_int(x).hi
    return None


@overload(_as_iv)
def _ol_as_iv(x):
    if _is_iv(x):
        return lambda x: x
    conv = _scalar_converter(x)
    if conv is not None:
        return lambda x: conv(x)
    return None


@njit(cache=True)
def lower(x):
    """Lower bound of an Interval, or the number itself (float64)."""
    return _lo_of(x)


@njit(cache=True)
def upper(x):
    """Upper bound of an Interval, or the number itself (float64)."""
    return _hi_of(x)


@njit(cache=True)
def has_nan(x):
    """True if ``x`` carries a NaN bound (the empty / undecided marker); floats accepted."""
    return math.isnan(_lo_of(x)) or math.isnan(_hi_of(x))


@njit(cache=True)
def width(x):
    """Upper bound of ``hi - lo`` (0 for a float; NaN if a bound is NaN)."""
    w = _hi_of(x) - _lo_of(x)
    if w == 0.0:
        return 0.0
    return _up(w)


@njit(cache=True)
def mid(x):
    """A finite point of ``x`` near its midpoint (0 for the entire line; NaN for NaN)."""
    lo = _lo_of(x)
    hi = _hi_of(x)
    if math.isnan(lo) or math.isnan(hi):
        return _NAN
    m = 0.5 * lo + 0.5 * hi
    if math.isnan(m):  # (-inf, inf)
        return 0.0
    if math.isinf(m):
        m = math.copysign(np.finfo(np.float64).max, m)
    return min(max(m, lo), hi)


@njit(cache=True)
def hull(a, b):
    """Smallest Interval containing ``a`` and ``b`` (Interval or float); NaN propagates."""
    x = _as_iv(a)
    y = _as_iv(b)
    if _bad(x) or _bad(y):
        return _nan_iv()
    return Interval(min(x.lo, y.lo), max(x.hi, y.hi))


@njit(cache=True)
def intersects(a, b):
    """True unless ``a`` and ``b`` are certainly disjoint (NaN -> True, i.e. "maybe")."""
    alo = _lo_of(a)
    ahi = _hi_of(a)
    blo = _lo_of(b)
    bhi = _hi_of(b)
    if math.isnan(alo) or math.isnan(ahi) or math.isnan(blo) or math.isnan(bhi):
        return True
    return alo <= bhi and blo <= ahi


@njit(cache=True)
def contains(x, v):
    """True if ``v`` (float or Interval) lies inside ``x``; False when a bound is NaN."""
    return _lo_of(x) <= _lo_of(v) and _hi_of(v) <= _hi_of(x)


@njit(cache=True)
def sq(x):
    """Square: the true square range for an Interval, ``x * x`` for a float."""
    return x**2


@njit(cache=True)
def interval_from_bounds(lo, hi):
    """``Interval(lo, hi)``; raises ValueError unless ``lo <= hi`` (so also for NaN)."""
    if not (lo <= hi):
        raise ValueError("interval_from_bounds: need lo <= hi")
    return Interval(float(lo), float(hi))


# ----------------------------------------------------------------------------------------
# Jitted entry points backing the plain-Python operators of the class
# ----------------------------------------------------------------------------------------
@njit(cache=True)
def _py_add(a, b):
    return a + b


@njit(cache=True)
def _py_sub(a, b):
    return a - b


@njit(cache=True)
def _py_mul(a, b):
    return a * b


@njit(cache=True)
def _py_div(a, b):
    return a / b


@njit(cache=True)
def _py_pow(a, n):
    return a**n


@njit(cache=True)
def _py_neg(a):
    return -a


@njit(cache=True)
def _py_pos(a):
    return +a


@njit(cache=True)
def _py_abs(a):
    return abs(a)
