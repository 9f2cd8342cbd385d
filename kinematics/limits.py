"""Tripod limits of a pose: leg lengths (eq. 8), sign of det J (eqs 27-28), joint angles
at E_i (eqs 29-32). Batched, numba; the viewer, the CLI and the trajectory checker use it.

A pose violating a limit is still geometrically defined (the kinematics are inverse:
pose -> legs), so it can be drawn and checked for interference; the flags say what is
wrong with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .params import DEG, MM, TripodParams
from .tripod import (
    det_k,
    joint_angle_cosines,
    leg_length,
)

# flag bits
LEG_SHORT = 1 << 0  # bit i+0: leg i shorter than l_min (i = 0..2) -> bits 0-2
LEG_LONG = 1 << 3  # bits 3-5
DET_SIGN = 1 << 6  # det J has the wrong sign (or is 0: singular)
JOINT_ANGLE = 1 << 7  # bits 7-15: beta_i^(j) out of [beta_min, beta_max], 9 bits

FLAG_NAMES = (
    [f"leg{i + 1} < l_min" for i in range(3)]
    + [f"leg{i + 1} > l_max" for i in range(3)]
    + ["det J sign (singularity)"]
    + [f"beta{i + 1}^({j + 1}) out of range" for i in range(3) for j in range(3)]
)


@njit(cache=True, error_model="numpy", parallel=True)
def _limits_kernel(q, r, R, lmin, lmax, cbmin, cbmax, sign, flags, legs, det, beta):
    for n in prange(q.shape[0]):
        z = q[n, 0]
        psi = q[n, 1]
        theta = q[n, 2]
        sp = math.sin(psi)
        cp = math.cos(psi)
        st = math.sin(theta)
        ct = math.cos(theta)
        f = 0
        prod = 1.0
        for i in range(3):
            li = leg_length(z, sp, cp, st, ct, r, R, i)
            legs[n, i] = li
            prod *= li
            if li < lmin:
                f |= LEG_SHORT << i
            if li > lmax:
                f |= LEG_LONG << i
            cb = joint_angle_cosines(z, sp, cp, st, ct, r, R, i)
            for j in range(3):
                c = min(max(cb[j], -1.0), 1.0)
                beta[n, i, j] = math.acos(c)
                # beta in [bmin, bmax]  <=>  cos(bmax) <= cos(beta) <= cos(bmin)
                if not (cbmax <= cb[j] <= cbmin):
                    f |= JOINT_ANGLE << (3 * i + j)
        d = det_k(z, cp, ct, st, r, R) / prod
        det[n] = d
        if not d * sign > 0.0:
            f |= DET_SIGN
        flags[n] = f


@dataclass(frozen=True)
class LimitReport:
    """Limits of N tripod poses."""

    flags: np.ndarray  # (N,) int64 bit set, see FLAG_NAMES
    legs: np.ndarray  # (N, 3) leg lengths [m]
    det: np.ndarray  # (N,) det J (eq. 27, columns z, θ, ψ) [m²/rad²]
    beta: np.ndarray  # (N, 3, 3) joint angles [rad]

    @property
    def ok(self) -> np.ndarray:
        return self.flags == 0

    def explain(self, i: int, tripod: TripodParams) -> list[str]:
        """Human-readable reasons why pose i breaks a limit (units mm / deg)."""
        f = int(self.flags[i])
        out = []
        for k in range(3):
            if f & (LEG_SHORT << k):
                out.append(
                    f"leg{k + 1} = {self.legs[i, k] / MM:.1f} mm < l_min = "
                    f"{tripod.leg_min / MM:g} mm"
                )
            if f & (LEG_LONG << k):
                out.append(
                    f"leg{k + 1} = {self.legs[i, k] / MM:.1f} mm > l_max = "
                    f"{tripod.leg_max / MM:g} mm"
                )
        if f & DET_SIGN:
            want = "< 0" if tripod.det_sign < 0 else "> 0"
            out.append(f"det J = {self.det[i]:.4g} (required {want}: singularity branch)")
        for k in range(3):
            for j in range(3):
                if f & (JOINT_ANGLE << (3 * k + j)):
                    out.append(
                        f"beta{k + 1}^({j + 1}) = {self.beta[i, k, j] / DEG:.1f} deg outside "
                        f"[{tripod.joint_angle_min / DEG:g}, {tripod.joint_angle_max / DEG:g}] deg"
                    )
        return out


def tripod_limits(tripod: TripodParams, q) -> LimitReport:
    """Check poses q (N, ≥3) [z, ψ, θ, ...] (SI) against the tripod's limits."""
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=np.float64)))
    if q.shape[1] < 3 or not np.isfinite(q[:, :3]).all():
        raise ValueError("tripod_limits: q must be (N, >=3) finite [z, psi, theta, ...]")
    n = q.shape[0]
    flags = np.empty(n, dtype=np.int64)
    legs = np.empty((n, 3))
    det = np.empty(n)
    beta = np.empty((n, 3, 3))
    _limits_kernel(
        q, tripod.platform_radius, tripod.base_radius, tripod.leg_min, tripod.leg_max,
        math.cos(tripod.joint_angle_min), math.cos(tripod.joint_angle_max),
        float(tripod.det_sign), flags, legs, det, beta,
    )  # fmt: skip
    return LimitReport(flags, legs, det, beta)
