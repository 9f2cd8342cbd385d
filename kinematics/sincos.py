"""A vectorisable sin/cos pair for the batched float kernels.

libm's ``sin``/``cos`` are opaque calls that LLVM cannot vectorise (~10 ns each here);
this branch-free version (fdlibm's medium-size Cody–Waite reduction by π/2 into a
head and a tail, its ``__kernel_sin``/``__kernel_cos`` minimax polynomials on
[-π/4, π/4] with the tail correction, quadrant selection by selects) vectorises inside
numba loops. Accuracy: ≤ 1 ulp against 50-digit references for |x| ≤ 100 rad, also next
to the zeros k·π/2 (tests/test_sincos.py); the reduction uses π/2 to 118 bits (fdlibm's
third round, needed only when the remainder cancels by more than 49 bits, never happens
for |x| ≤ 100 and is left out: it cost 30 % of the kernel's sin/cos time). Beyond that
the absolute error grows like 1e-16·|x|/100. Interval code never uses it (it needs libm
plus outward widening, see :mod:`coverings.interval`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2
_PIO2_2 = 6.07710050630396597660e-11  # second 33 bits of π/2
_PIO2_2T = 2.02226624879595063154e-21  # π/2 - (_PIO2_1 + _PIO2_2)
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(cache=True, error_model="numpy", inline="always")
def sincos(x):
    """(sin x, cos x) for a float64 x [rad], branch-free."""
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    # x - k·π/2 = r + y (head + tail), fdlibm __ieee754_rem_pio2 (medium case)
    t = x - k * _PIO2_1  # exact
    w = k * _PIO2_2
    u = t - w
    w = k * _PIO2_2T - ((t - u) - w)
    r = u - w
    y = (u - r) - w
    z = r * r
    v = z * r
    p = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    s = r - ((z * (0.5 * y - v * p) - y) - v * _S1)
    hz = 0.5 * z
    w = 1.0 - hz
    cp = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    c = w + (((1.0 - w) - hz) + (z * cp - r * y))
    n = np.int64(k)
    odd = (n & 1) == 1
    s1 = c if odd else s
    c1 = s if odd else c
    sn = -s1 if (n & 2) == 2 else s1
    cn = -c1 if ((n + 1) & 2) == 2 else c1
    return sn, cn


@njit(cache=True, error_model="numpy", fastmath=False)
def _sincos_kernel(x, s, c):
    for i in range(x.shape[0]):
        a, b = sincos(x[i])
        s[i] = a
        c[i] = b


def sincos_array(x) -> tuple[np.ndarray, np.ndarray]:
    """(sin x, cos x) of a 1-D float64 array (tests and benchmarks)."""
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    s = np.empty_like(x)
    c = np.empty_like(x)
    _sincos_kernel(x, s, c)
    return s, c
