"""Forward-mode automatic differentiation with 3 partials, as a Numba extension type.

``Dual(v, d0, d1, d2)`` is a value with its gradient w.r.t. three variables. It is generic
over its component type: ``Dual`` of float64 gives point gradients, ``Dual`` of
:class:`~coverings.interval.Interval` gives enclosures of value *and* gradient over a box.
The generic kinematics formulas compile unchanged for both::

    @njit(cache=True)
    def f(z, psi, theta):
        return det3(jacobian_rows(psi, theta, z, r, R))

    z, p, t = variables(0.3, 0.1, 0.2)            # Dual[float64], seeds e0, e1, e2
    f(z, p, t).d1                                 # d f / d psi at the point
    z, p, t = variables(Interval(0.3, 0.31), Interval(0.1, 0.15), Interval(0.2, 0.25))
    f(z, p, t).d1                                 # Interval enclosing d f / d psi on the box

Representation
    :class:`DualType` is parametrised by the component type (``float64`` or the Interval
    type); its model is a struct of four members ``val, d0, d1, d2`` of that type (a value
    type, no allocation). It is boxed to / unboxed from the Python class :class:`Dual`.

Supported in compiled code
    ``+ - * /`` (and in-place forms) for Dual∘Dual (same component type), Dual∘scalar and
    scalar∘Dual, where a scalar is an int/float, or an Interval when the components are
    Intervals; unary ``- +``; ``x ** n`` for integer ``n``; ``abs``, ``math.fabs, sqrt,
    exp, log, sin, cos, atan, atan2``. Comparisons are not defined.

Derivative rules
    They are written with the component type's own operations, so for Interval components
    every partial is rounded outward by Interval arithmetic and encloses the partials (and
    the float64 Dual partials) at every point of the box where the formula is
    differentiable. Non-differentiable points never yield a wrong finite value:

    * ``sqrt`` at 0: float partials ``±inf`` (or NaN when the seed is 0); Interval
      partials ``(-inf, inf)`` when the box meets 0 (``[0, 0]`` seeds stay ``~[0, 0]``:
      the function is then constant along that variable).
    * ``atan2`` at the origin: float partials NaN/inf; Interval partials ``(-inf, inf)``
      when the box contains the origin *or meets the branch cut* ``{x < 0, y = 0}``
      (the function jumps there, so a finite gradient would break mean-value forms).
    * ``abs`` at 0: float partials NaN; Interval partials ``[-1, 1] * d`` when 0 is
      interior (Clarke gradient; the mean-value inclusion holds for Lipschitz functions).
    * division by a value containing 0 gives ``(-inf, inf)`` partials (float: inf/NaN).

Performance
    det3(jacobian_rows(...)): float 0.05 µs, Dual[float] 0.2 µs; Interval 1.9 µs,
    Dual[Interval] 15 µs. For Interval components structural zeros stay exact ``[0, 0]``
    (no widening by each operation) and bounds of magnitude below 1e-300 are moved
    outward to ±1e-300 or 0: both sound, and they keep subnormal numbers (x86 slow path,
    ~100 cycles per operation) out of the arithmetic, a factor ~4 in speed.

Cache note
    As for Interval, the Numba type name carries a hash of this file, so cached code of
    functions whose *signature* contains a Dual is recompiled when this file changes;
    functions that only build Duals internally (e.g. :mod:`coverings.centred`) are not:
    clear ``__pycache__`` after editing this file. JIT only (no ``NUMBA_DISABLE_JIT``).
"""

from __future__ import annotations

import hashlib
import math
import operator

from numba import njit, types
from numba.core import cgutils
from numba.extending import (
    NativeValue,
    box,
    lower_builtin,
    make_attribute_wrapper,
    models,
    overload,
    register_model,
    type_callable,
    typeof_impl,
    unbox,
)

from .interval import Interval, IntervalType, has_nan, hull, interval_type, lower, upper

__all__ = [
    "Dual",
    "DualType",
    "dual_float",
    "dual_interval",
    "constant",
    "variables",
    "value",
    "partials",
]

_FIELDS = ("val", "d0", "d1", "d2")
_INF = math.inf
_NAN = math.nan


# ----------------------------------------------------------------------------------------
# Python class
# ----------------------------------------------------------------------------------------
class Dual:
    """Value ``val`` with partials ``d0, d1, d2`` (all floats, or all Intervals).

    If any component is an :class:`Interval` the others are converted to Intervals.
    Plain-Python arithmetic is not provided: compute inside ``@njit`` code.
    """

    __slots__ = _FIELDS

    def __init__(self, val, d0=0.0, d1=0.0, d2=0.0):
        comps = (val, d0, d1, d2)
        if any(isinstance(c, Interval) for c in comps):
            comps = tuple(c if isinstance(c, Interval) else Interval(c) for c in comps)
        else:
            comps = tuple(float(c) for c in comps)
        self.val, self.d0, self.d1, self.d2 = comps

    @property
    def grad(self):
        """``(d0, d1, d2)``."""
        return (self.d0, self.d1, self.d2)

    def __repr__(self):
        return f"Dual({self.val!r}, {self.d0!r}, {self.d1!r}, {self.d2!r})"

    def __eq__(self, other):
        if not isinstance(other, Dual):
            return NotImplemented
        return all(_same(getattr(self, f), getattr(other, f)) for f in _FIELDS)

    def __hash__(self):
        return hash((self.val, self.d0, self.d1, self.d2))

    def __reduce__(self):
        return (Dual, (self.val, self.d0, self.d1, self.d2))


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    return a == b


# ----------------------------------------------------------------------------------------
# Numba type, model, constructor, boxing
# ----------------------------------------------------------------------------------------
def _source_tag() -> str:
    """Short hash of this file, part of the Numba type name (cache invalidation)."""
    try:
        with open(__file__, "rb") as fh:
            return hashlib.sha1(fh.read()).hexdigest()[:10]
    except OSError:  # pragma: no cover - no source available
        return "nosource"


_TAG = _source_tag()


class DualType(types.Type):
    """Numba type of :class:`Dual` with components of type ``comp`` (float64 or Interval)."""

    def __init__(self, comp):
        self.comp = comp
        super().__init__(name=f"Dual[{comp}|{_TAG}]")


dual_float = DualType(types.float64)
dual_interval = DualType(interval_type)


def _comp_of(t):
    """Component type a constructor argument of Numba type ``t`` asks for (or None)."""
    if isinstance(t, IntervalType):
        return interval_type
    if isinstance(t, (types.Integer, types.Float)):
        return types.float64
    return None


@typeof_impl.register(Dual)
def _typeof_dual(val, c):
    return dual_interval if isinstance(val.val, Interval) else dual_float


@type_callable(Dual)
def _type_dual(context):
    def typer(val, d0, d1, d2):
        comps = [_comp_of(t) for t in (val, d0, d1, d2)]
        if any(t is None for t in comps):
            return None
        return dual_interval if interval_type in comps else dual_float

    return typer


@register_model(DualType)
class _DualModel(models.StructModel):
    def __init__(self, dmm, fe_type):
        members = [(f, fe_type.comp) for f in _FIELDS]
        models.StructModel.__init__(self, dmm, fe_type, members)


for _f in _FIELDS:
    make_attribute_wrapper(DualType, _f, _f)


def _scalar_to_iv(x):
    return hull(x, x)  # exact for floats, widened for ints beyond 2**53


@lower_builtin(Dual, types.Any, types.Any, types.Any, types.Any)
def _impl_dual(context, builder, sig, args):
    typ = sig.return_type
    d = cgutils.create_struct_proxy(typ)(context, builder)
    for name, argty, arg in zip(_FIELDS, sig.args, args):
        if typ.comp == interval_type:
            if not isinstance(argty, IntervalType):
                arg = context.compile_internal(builder, _scalar_to_iv, interval_type(argty), [arg])
        else:
            arg = context.cast(builder, arg, argty, types.float64)
        setattr(d, name, arg)
    return d._getvalue()


@unbox(DualType)
def _unbox_dual(typ, obj, c):
    d = cgutils.create_struct_proxy(typ)(c.context, c.builder)
    for name in _FIELDS:
        o = c.pyapi.object_getattr_string(obj, name)
        setattr(d, name, c.unbox(typ.comp, o).value)
        c.pyapi.decref(o)
    is_error = cgutils.is_not_null(c.builder, c.pyapi.err_occurred())
    return NativeValue(d._getvalue(), is_error=is_error)


@box(DualType)
def _box_dual(typ, val, c):
    d = cgutils.create_struct_proxy(typ)(c.context, c.builder, value=val)
    objs = [c.box(typ.comp, getattr(d, name)) for name in _FIELDS]
    class_obj = c.pyapi.unserialize(c.pyapi.serialize_object(Dual))
    res = c.pyapi.call_function_objargs(class_obj, objs)
    for o in objs:
        c.pyapi.decref(o)
    c.pyapi.decref(class_obj)
    return res


def _is_dual(t) -> bool:
    return isinstance(t, DualType)


def _is_scalar_for(dual_t, s) -> bool:
    """``s`` may be combined with a Dual of type ``dual_t``: int/float, or an Interval when
    the components are Intervals."""
    if isinstance(s, (types.Integer, types.Float)):
        return True
    return isinstance(s, IntervalType) and dual_t.comp == interval_type


# ----------------------------------------------------------------------------------------
# Component operations (dispatch on float vs Interval)
#
# For Interval components two things keep Dual[Interval] fast and tight: (1) exact-zero
# shortcuts, so structural zeros (e.g. ∂z/∂ψ of the seeds) stay [0, 0] instead of being
# widened to [-5e-324, 5e-324] by each operation; (2) bounds of magnitude below _TINY are
# moved outward to ±_TINY or 0, so no subnormal numbers enter the arithmetic (subnormal
# operands cost ~100 cycles per operation on x86). Both are exact or outward: sound.
# ----------------------------------------------------------------------------------------
_TINY = 1e-300  # far above the subnormal range (< 2.2e-308), far below any used magnitude


def _cl(x):  # pragma: no cover - typing stubs, only usable in jitted code
    raise NotImplementedError


def _m(a, b):  # pragma: no cover
    raise NotImplementedError


def _a(a, b):  # pragma: no cover
    raise NotImplementedError


def _s(a, b):  # pragma: no cover
    raise NotImplementedError


def _d(a, b):  # pragma: no cover
    raise NotImplementedError


def _zero_like(x):  # pragma: no cover
    raise NotImplementedError


def _like(s, x):  # pragma: no cover
    raise NotImplementedError


def _abs_slope(v):  # pragma: no cover
    raise NotImplementedError


def _atan2_guard(y, x, g):  # pragma: no cover
    raise NotImplementedError


@njit(cache=True)
def _clean(x):
    """``x`` with bounds of magnitude in (0, _TINY) moved outward to ±_TINY or 0."""
    lo = x.lo
    hi = x.hi
    if -_TINY < lo < _TINY and lo != 0.0:
        lo = -_TINY if lo < 0.0 else 0.0
    if -_TINY < hi < _TINY and hi != 0.0:
        hi = _TINY if hi > 0.0 else 0.0
    return Interval(lo, hi)


@njit(cache=True)
def _is_zero(x):
    """True if ``x`` (Interval or number) is exactly 0 / [0, 0]."""
    return lower(x) == 0.0 and upper(x) == 0.0


@njit(cache=True)
def _has_zero(x):
    """True unless ``x`` (Interval or number) is certainly nonzero (NaN -> True)."""
    return not (lower(x) > 0.0 or upper(x) < 0.0)


def _iv_and_iv(a, b) -> bool:
    return isinstance(a, IntervalType) and isinstance(b, IntervalType)


@overload(_cl)
def _ol_cl(x):
    if isinstance(x, IntervalType):
        return lambda x: _clean(x)
    return lambda x: x


# The kernels pass both operands in the component type (scalars converted by _like).
@overload(_m)
def _ol_m(a, b):
    if not _iv_and_iv(a, b):
        return lambda a, b: a * b

    def impl(a, b):
        if (_is_zero(a) and not has_nan(b)) or (_is_zero(b) and not has_nan(a)):
            return Interval(0.0, 0.0)  # 0 * x = 0 for every real x
        return _clean(a * b)

    return impl


@overload(_a)
def _ol_a(a, b):
    if not _iv_and_iv(a, b):
        return lambda a, b: a + b

    def impl(a, b):
        if _is_zero(a):
            return b
        if _is_zero(b):
            return a
        return _clean(a + b)

    return impl


@overload(_s)
def _ol_s(a, b):
    if not _iv_and_iv(a, b):
        return lambda a, b: a - b

    def impl(a, b):
        if _is_zero(b):
            return a
        if _is_zero(a):
            return -b
        return _clean(a - b)

    return impl


@overload(_d)
def _ol_d(a, b):
    if not _iv_and_iv(a, b):
        return lambda a, b: a / b

    def impl(a, b):
        if _is_zero(a) and not _has_zero(b):
            return Interval(0.0, 0.0)
        return _clean(a / b)

    return impl


@overload(_like)
def _ol_like(s, x):
    """Scalar ``s`` in the component type of ``x``: an Interval (ints beyond 2**53 widened)
    if ``x`` is one, else a float64."""
    if isinstance(x, IntervalType):
        if isinstance(s, IntervalType):
            return lambda s, x: s
        return lambda s, x: hull(s, s)
    return lambda s, x: float(s)


@overload(_zero_like)
def _ol_zero_like(x):
    if isinstance(x, IntervalType):
        return lambda x: Interval(0.0, 0.0)
    return lambda x: 0.0


@overload(_abs_slope)
def _ol_abs_slope(v):
    """Derivative of ``abs`` at ``v``: sign for floats (NaN at 0), enclosure for Intervals."""
    if isinstance(v, IntervalType):

        def impl(v):
            if has_nan(v):
                return Interval(_NAN, _NAN)
            if v.lo >= 0.0:
                return Interval(1.0, 1.0)
            if v.hi <= 0.0:
                return Interval(-1.0, -1.0)
            return Interval(-1.0, 1.0)

        return impl

    def impl_f(v):
        if v > 0.0:
            return 1.0
        if v < 0.0:
            return -1.0
        return _NAN

    return impl_f


@overload(_atan2_guard)
def _ol_atan2_guard(y, x, g):
    """Interval partial ``g`` of atan2, or ``(-inf, inf)`` if the box meets the branch cut
    ``{x < 0, y = 0}`` (atan2 is discontinuous there). Floats: ``g`` unchanged."""
    if isinstance(g, IntervalType):

        def impl(y, x, g):
            if lower(y) <= 0.0 <= upper(y) and lower(x) < 0.0:
                return Interval(-_INF, _INF)
            return g

        return impl
    return lambda y, x, g: g


# ----------------------------------------------------------------------------------------
# Kernels: value and partials with the component operations above
# ----------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _add(a, b):
    return Dual(_a(a.val, b.val), _a(a.d0, b.d0), _a(a.d1, b.d1), _a(a.d2, b.d2))


@njit(cache=True, error_model="numpy")
def _add_ds(a, s):
    return Dual(_a(a.val, s), a.d0, a.d1, a.d2)


@njit(cache=True, error_model="numpy")
def _add_sd(s, b):
    return Dual(_a(s, b.val), b.d0, b.d1, b.d2)


@njit(cache=True, error_model="numpy")
def _sub(a, b):
    return Dual(_s(a.val, b.val), _s(a.d0, b.d0), _s(a.d1, b.d1), _s(a.d2, b.d2))


@njit(cache=True, error_model="numpy")
def _sub_ds(a, s):
    return Dual(_s(a.val, s), a.d0, a.d1, a.d2)


@njit(cache=True, error_model="numpy")
def _sub_sd(s, b):
    return Dual(_s(s, b.val), -b.d0, -b.d1, -b.d2)


@njit(cache=True, error_model="numpy")
def _mul(a, b):
    u = a.val
    v = b.val
    return Dual(
        _m(u, v),
        _a(_m(u, b.d0), _m(a.d0, v)),
        _a(_m(u, b.d1), _m(a.d1, v)),
        _a(_m(u, b.d2), _m(a.d2, v)),
    )


@njit(cache=True, error_model="numpy")
def _mul_ds(a, s):
    return Dual(_m(a.val, s), _m(a.d0, s), _m(a.d1, s), _m(a.d2, s))


@njit(cache=True, error_model="numpy")
def _mul_sd(s, b):
    return Dual(_m(s, b.val), _m(s, b.d0), _m(s, b.d1), _m(s, b.d2))


@njit(cache=True, error_model="numpy")
def _div(a, b):
    v = b.val
    q = _d(a.val, v)
    return Dual(
        q,
        _d(_s(a.d0, _m(q, b.d0)), v),
        _d(_s(a.d1, _m(q, b.d1)), v),
        _d(_s(a.d2, _m(q, b.d2)), v),
    )


@njit(cache=True, error_model="numpy")
def _div_ds(a, s):
    return Dual(_d(a.val, s), _d(a.d0, s), _d(a.d1, s), _d(a.d2, s))


@njit(cache=True, error_model="numpy")
def _div_sd(s, b):
    g = -_d(s, _cl(b.val**2))
    return Dual(_d(s, b.val), _m(g, b.d0), _m(g, b.d1), _m(g, b.d2))


@njit(cache=True, error_model="numpy")
def _neg(a):
    return Dual(-a.val, -a.d0, -a.d1, -a.d2)


@njit(cache=True, error_model="numpy")
def _pos(a):
    return a


@njit(cache=True, error_model="numpy")
def _chain(a, v, g):
    """Dual with value ``v`` and partials ``g * a.d_k`` (unary chain rule)."""
    return Dual(_cl(v), _m(g, a.d0), _m(g, a.d1), _m(g, a.d2))


@njit(cache=True, error_model="numpy")
def _pown(a, n):
    v = a.val**n
    if n == 0:
        z = _zero_like(a.val)
        return Dual(v, z, z, z)
    return _chain(a, v, _m(_like(n, v), _cl(a.val ** (n - 1))))


@njit(cache=True, error_model="numpy")
def _abs(a):
    return _chain(a, abs(a.val), _abs_slope(a.val))


@njit(cache=True, error_model="numpy")
def _sqrt(a):
    s = _cl(math.sqrt(a.val))
    return _chain(a, s, _d(_like(0.5, s), s))


@njit(cache=True, error_model="numpy")
def _exp(a):
    e = _cl(math.exp(a.val))
    return _chain(a, e, e)


@njit(cache=True, error_model="numpy")
def _log(a):
    return _chain(a, math.log(a.val), _d(_like(1.0, a.val), a.val))


@njit(cache=True, error_model="numpy")
def _sin(a):
    return _chain(a, math.sin(a.val), _cl(math.cos(a.val)))


@njit(cache=True, error_model="numpy")
def _cos(a):
    return _chain(a, math.cos(a.val), -_cl(math.sin(a.val)))


@njit(cache=True, error_model="numpy")
def _atan(a):
    one = _like(1.0, a.val)
    return _chain(a, math.atan(a.val), _d(one, _a(one, _cl(a.val**2))))


@njit(cache=True, error_model="numpy")
def _atan2_part(y, x, dy, dx, r2):
    return _atan2_guard(y, x, _d(_s(_m(x, dy), _m(y, dx)), r2))


@njit(cache=True, error_model="numpy")
def _atan2(a, b):
    """atan2(y = a, x = b): partials (x dy - y dx) / (x² + y²)."""
    y = a.val
    x = b.val
    r2 = _a(_cl(y**2), _cl(x**2))
    return Dual(
        _cl(math.atan2(y, x)),
        _atan2_part(y, x, a.d0, b.d0, r2),
        _atan2_part(y, x, a.d1, b.d1, r2),
        _atan2_part(y, x, a.d2, b.d2, r2),
    )


@njit(cache=True, error_model="numpy")
def _atan2_ds(a, s):
    y = a.val
    g = _atan2_guard(y, s, _d(s, _a(_cl(y**2), _cl(s**2))))
    return _chain(a, math.atan2(y, s), g)


@njit(cache=True, error_model="numpy")
def _atan2_sd(s, b):
    x = b.val
    g = _atan2_guard(s, x, -_d(s, _a(_cl(s**2), _cl(x**2))))
    return _chain(b, math.atan2(s, x), g)


# ----------------------------------------------------------------------------------------
# Overloads of operators and math functions
# ----------------------------------------------------------------------------------------
def _register_binary(fn, dd, ds, sd):
    """Overload ``fn(a, b)`` for Dual∘Dual, Dual∘scalar and scalar∘Dual."""

    @overload(fn)
    def _ol(a, b):
        if _is_dual(a) and _is_dual(b):
            if a.comp == b.comp:
                return lambda a, b: dd(a, b)
            return None
        if _is_dual(a) and _is_scalar_for(a, b):
            return lambda a, b: ds(a, _like(b, a.val))
        if _is_dual(b) and _is_scalar_for(b, a):
            return lambda a, b: sd(_like(a, b.val), b)
        return None

    return _ol


def _register_unary(fn, kernel):
    @overload(fn)
    def _ol(a):
        if _is_dual(a):
            return lambda a: kernel(a)
        return None

    return _ol


for _fn, _kernels in (
    (operator.add, (_add, _add_ds, _add_sd)),
    (operator.iadd, (_add, _add_ds, _add_sd)),
    (operator.sub, (_sub, _sub_ds, _sub_sd)),
    (operator.isub, (_sub, _sub_ds, _sub_sd)),
    (operator.mul, (_mul, _mul_ds, _mul_sd)),
    (operator.imul, (_mul, _mul_ds, _mul_sd)),
    (operator.truediv, (_div, _div_ds, _div_sd)),
    (operator.itruediv, (_div, _div_ds, _div_sd)),
    (math.atan2, (_atan2, _atan2_ds, _atan2_sd)),
):
    _register_binary(_fn, *_kernels)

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
):
    _register_unary(_fn, _kernel)


def _ol_pow_impl(a, n):
    if _is_dual(a) and isinstance(n, types.Integer):
        return lambda a, n: _pown(a, n)
    return None


overload(operator.pow)(_ol_pow_impl)
overload(operator.ipow)(_ol_pow_impl)


# ----------------------------------------------------------------------------------------
# Public helpers
# ----------------------------------------------------------------------------------------
def _variables(x0, x1, x2):  # pragma: no cover - typing stub
    raise NotImplementedError


@overload(_variables)
def _ol_variables(x0, x1, x2):
    comps = [_comp_of(t) for t in (x0, x1, x2)]
    if any(t is None for t in comps):
        return None
    if interval_type in comps:

        def impl_iv(x0, x1, x2):
            o = Interval(1.0, 1.0)
            z = Interval(0.0, 0.0)
            return (Dual(x0, o, z, z), Dual(x1, z, o, z), Dual(x2, z, z, o))

        return impl_iv

    def impl(x0, x1, x2):
        return (Dual(x0, 1.0, 0.0, 0.0), Dual(x1, 0.0, 1.0, 0.0), Dual(x2, 0.0, 0.0, 1.0))

    return impl


@njit(cache=True)
def variables(x0, x1, x2):
    """Three independent variables: Duals seeded with the unit vectors e0, e1, e2
    (Interval components if any argument is an Interval, else float64)."""
    return _variables(x0, x1, x2)


@njit(cache=True)
def constant(x):
    """A Dual with value ``x`` (float or Interval) and zero partials."""
    z = _zero_like(x)
    return Dual(x, z, z, z)


@njit(cache=True)
def value(d):
    """The value component of a Dual."""
    return d.val


@njit(cache=True)
def partials(d):
    """The partials ``(d0, d1, d2)`` of a Dual."""
    return (d.d0, d.d1, d.d2)
