"""The tripod's constraints in (z, ψ, θ), evaluated over boxes by interval arithmetic.

Proven on each box (interval enclosures of the kinematics formulas of
:mod:`kinematics.tripod`, compiled for :class:`~coverings.interval.Interval`):

* leg lengths, eq. (8): l_min ≤ l_i ≤ l_max, i = 1..3 (flag bits 0-2);
* the joint angles at E_i, eqs (29)-(32): β ∈ [β_min, β_max] as
  cos β_max ≤ cos β ≤ cos β_min (bits 3-11);
* the singularity condition, eqs (27)-(28): sign(det J) = the required sign, strictly
  (det J = 0 is singular) (bit 12).

The formulas are the closed forms of :mod:`kinematics.tripod` (:func:`det_k`, and
:func:`leg_length` / :func:`joint_angle_cosines` built on :func:`leg_plane`), in which each
angle enters through a few sines and cosines, so their natural interval extensions are
tight (det K on δ-sized boxes: ~2.7x the sampled range, where the determinant of the
Jacobian rows gave ~10x). Each constraint is first enclosed by its natural extension; on
small boxes (angle widths ≤ ``centred_width``) a constraint it leaves undecided is
enclosed again by a mean-value (centred) form (:mod:`coverings.centred`), whose
overestimation vanishes as the box shrinks — 3.5x fewer boundary boxes at δ = 5 mm. On
large boxes the centred forms cost more than they help. For det J, the centred form is
not tried where the natural enclosure [a, b] has |a + b| / (b - a) < ``det_hopeless``
(it never decided there, measured), and its bound that can prove "outside" is computed
first. These choices change only the work done, never what a decision means.

Link intersections are *not* proven on boxes: like the paper, they are checked at the
grid nodes of each box (:mod:`coverings.workspace`), and reported apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from kinematics.params import TripodParams
from kinematics.tripod import det_k, joint_angle_cosines, leg_length

from .centred import (
    centred_frame,
    cosines_in_frame,
    det_signed_test,
    legs_in_frame,
)
from .interval import Interval, lower, upper, width
from .paving import INNER, OUTSIDE, UNDECIDED

BIT_LEG = 1  # << i
BIT_BETA = 1 << 3  # << (3 i + j)
BIT_DET = 1 << 12
LEG_BITS = 7
JOINT_BITS = 7 * BIT_BETA  # the three angles at one joint, shifted by 3 i
BETA_BITS = ((1 << 9) - 1) * BIT_BETA
CONSTRAINT_NAMES = (
    [f"leg{i + 1}" for i in range(3)]
    + [f"beta{i + 1}^({j + 1})" for i in range(3) for j in range(3)]
    + ["det J sign"]
)

# packed parameters
(
    P_r,
    P_R,
    P_LMIN,
    P_LMAX,
    P_SIGN,
    P_CBMIN,
    P_CBMAX,
    P_USE_BETA,
    P_DET_MARGIN,
    P_CENTRED,
    P_CENTRED_GROUPS,
    P_DET_HOPELESS,
) = range(12)
CENTRED_GROUPS = {"legs": 1, "joint_angles": 2, "det": 4}

#: Margins of the float point test (:func:`point_feasible`): far above the rounding error of
#: the formulas (~1e-15 relative), so a point passing them is feasible for certain.
LEG_MARGIN = 1e-9  # m
COS_MARGIN = 1e-9
DET_MARGIN = 1e-12  # det K [m^3]


@dataclass(frozen=True)
class TripodConstraints:
    """Which constraints a covering proves. det_sign: -1 / +1, or 0 to ignore det J."""

    tripod: TripodParams
    det_sign: int = -1
    joint_angles: bool = True
    # rad: use centred forms on boxes at most this wide in ψ, θ; None = the width of the
    # covering's final boxes (1.25·δ / angle_scale, set by coverings.workspace.cover_tripod)
    centred_width: float | None = None
    centred: tuple[str, ...] = ("legs", "joint_angles", "det")  # which constraints get them
    # the centred det J form is skipped where the natural enclosure [a, b] of det K has
    # |a + b| / (b - a) < det_hopeless (see classify_box; only speed depends on it)
    det_hopeless: float = 0.2

    def packed(self, margins: bool = False) -> np.ndarray:
        """Parameter vector for the kernels; ``margins`` shrinks the feasible set by the
        point-test margins (for float evaluation at nodes)."""
        t = self.tripod
        p = np.zeros(12)
        p[P_r], p[P_R] = t.platform_radius, t.base_radius
        p[P_LMIN], p[P_LMAX] = t.leg_min, t.leg_max
        p[P_SIGN] = float(self.det_sign)
        p[P_CBMIN], p[P_CBMAX] = math.cos(t.joint_angle_min), math.cos(t.joint_angle_max)
        p[P_USE_BETA] = 1.0 if self.joint_angles else 0.0
        p[P_CENTRED] = 0.06 if self.centred_width is None else self.centred_width
        unknown = set(self.centred) - set(CENTRED_GROUPS)
        if unknown:
            raise ValueError(f"centred: unknown group(s) {sorted(unknown)}")
        p[P_CENTRED_GROUPS] = float(sum(CENTRED_GROUPS[g] for g in set(self.centred)))
        if not 0.0 <= self.det_hopeless <= 1.0:
            raise ValueError(f"det_hopeless = {self.det_hopeless} (allowed: 0 to 1)")
        p[P_DET_HOPELESS] = self.det_hopeless
        if margins:
            p[P_LMIN] += LEG_MARGIN
            p[P_LMAX] -= LEG_MARGIN
            p[P_CBMIN] -= COS_MARGIN
            p[P_CBMAX] += COS_MARGIN
            p[P_DET_MARGIN] = DET_MARGIN
        return p

    def classifier(self):
        """A :data:`coverings.paving.Classifier` for :func:`coverings.paving.pave`."""
        p = self.packed()

        def classify(lo, hi, todo, codes, flags):
            _classify_kernel(lo, hi, todo, p, codes, flags)

        return classify


@njit(cache=True, inline="always")
def _test(v, lo_ok, hi_ok):
    """(definitely out, undecided) for v ⊆ [lo_ok, hi_ok] (an Interval or a float)."""
    a = lower(v)
    b = upper(v)
    return (a > hi_ok or b < lo_ok), not (a >= lo_ok and b <= hi_ok)


@njit(cache=True)
def classify_box(z, psi, theta, p, todo):
    """(code, undecided bits) of one box given as Intervals z [m], ψ, θ [rad] (or floats: a
    point). Only the constraints whose bit is set in ``todo`` are evaluated.

    Order (cheap and decisive first): natural extensions of legs, joint angles, det J; then,
    on small boxes, the centred forms of det J, legs, joint angles. A box whose det J stays
    undecided cannot be inner but may still be proven outside by the others (at δ = 5 mm
    that is 30 % of the boundary boxes an early exit would leave).
    """
    r = p[P_r]
    R = p[P_R]
    lmin = p[P_LMIN]
    lmax = p[P_LMAX]
    cbmin = p[P_CBMIN]
    cbmax = p[P_CBMAX]
    small = width(psi) <= p[P_CENTRED] and width(theta) <= p[P_CENTRED] and width(psi) > 0.0
    groups = np.int64(p[P_CENTRED_GROUPS]) if small else 0
    sp = math.sin(psi)
    cp = math.cos(psi)
    st = math.sin(theta)
    ct = math.cos(theta)
    undecided = 0
    for i in range(3):
        if todo & (BIT_LEG << i):
            out, und = _test(leg_length(z, sp, cp, st, ct, r, R, i), lmin, lmax)
            if out:
                return OUTSIDE, BIT_LEG << i
            if und:
                undecided |= BIT_LEG << i
    use_beta = p[P_USE_BETA] != 0.0
    if use_beta and todo & BETA_BITS:
        for i in range(3):
            if not todo & (JOINT_BITS << (3 * i)):
                continue
            cb = joint_angle_cosines(z, sp, cp, st, ct, r, R, i)
            for j in range(3):
                bit = BIT_BETA << (3 * i + j)
                if todo & bit:
                    out, und = _test(cb[j], cbmax, cbmin)
                    if out:
                        return OUTSIDE, bit
                    if und:
                        undecided |= bit
    sign = p[P_SIGN]
    if sign != 0.0 and todo & BIT_DET:
        d = det_k(z, cp, ct, st, r, R) * sign
        if upper(d) <= 0.0:
            return OUTSIDE, BIT_DET
        if not lower(d) > p[P_DET_MARGIN]:
            if groups & 4:
                # |a + b| / (b - a) of the natural enclosure [a, b]: below det_hopeless the
                # centred form (~2.7x tighter here) practically never decides (measured at
                # δ = 5 mm: none of the 11.6 k such boxes of the last two levels), so det J
                # stays undecided either way
                near = abs(lower(d) + upper(d))
                c = UNDECIDED
                if near >= p[P_DET_HOPELESS] * (upper(d) - lower(d)):
                    c = det_signed_test(z, psi, theta, r, R, sign, p[P_DET_MARGIN])
                if c == OUTSIDE:
                    return OUTSIDE, BIT_DET
                if c != INNER:
                    undecided |= BIT_DET
            else:
                undecided |= BIT_DET
    if (groups & 1 and undecided & LEG_BITS) or (groups & 2 and undecided & BETA_BITS):
        frame = centred_frame(z, psi, theta)  # shared by the legs and the three joints
        if groups & 1 and undecided & LEG_BITS:
            le = legs_in_frame(frame, r, R, undecided & LEG_BITS)
            for i in range(3):
                if undecided & (BIT_LEG << i):
                    out, und = _test(le[i], lmin, lmax)
                    if out:
                        return OUTSIDE, BIT_LEG << i
                    if not und:
                        undecided &= ~(BIT_LEG << i)
        if groups & 2 and undecided & BETA_BITS:
            for i in range(3):
                bits = JOINT_BITS << (3 * i)
                if not undecided & bits:
                    continue
                cc = cosines_in_frame(frame, r, R, i, (undecided & bits) >> (3 * i + 3))
                for j in range(3):
                    bit = BIT_BETA << (3 * i + j)
                    if undecided & bit:
                        out, und = _test(cc[j], cbmax, cbmin)
                        if out:
                            return OUTSIDE, bit
                        if not und:
                            undecided &= ~bit
    return (INNER if undecided == 0 else UNDECIDED), undecided


@njit(cache=True, parallel=True)
def _classify_kernel(lo, hi, todo, p, codes, flags):
    for b in prange(lo.shape[0]):
        c, f = classify_box(
            Interval(lo[b, 0], hi[b, 0]),
            Interval(lo[b, 1], hi[b, 1]),
            Interval(lo[b, 2], hi[b, 2]),
            p,
            todo[b],
        )
        codes[b] = c
        flags[b] = f


@njit(cache=True, parallel=True)
def _classify_points_kernel(x, p, codes, flags):
    for b in prange(x.shape[0]):
        c, f = classify_box(x[b, 0], x[b, 1], x[b, 2], p, np.int64(-1))
        codes[b] = c
        flags[b] = f


def classify_points(
    constraints: TripodConstraints, x, *, margins: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Point feasibility by float evaluation of the same formulas: codes (N,) — INNER =
    feasible, OUTSIDE = infeasible, UNDECIDED = within the margins of a bound (only with
    ``margins``, or exactly on a bound) — and flags (N,)."""
    x = np.ascontiguousarray(np.atleast_2d(x), dtype=np.float64)
    codes = np.empty(x.shape[0], dtype=np.int8)
    flags = np.empty(x.shape[0], dtype=np.int64)
    _classify_points_kernel(x, constraints.packed(margins), codes, flags)
    return codes, flags


def point_feasible(constraints: TripodConstraints, x) -> np.ndarray:
    """(N,) bool: points (N, 3) feasible with the margins (so feasible for certain)."""
    return classify_points(constraints, x, margins=True)[0] == INNER
