"""Interval forward kinematics of URDF chains over boxes of joint values.

The step formulas of :mod:`kinematics.robots.urdf_chain` (:func:`joint_motion`,
:func:`compose`, :func:`apply`) compiled with :class:`coverings.interval.Interval`
arguments: every entry of every body frame, and every coordinate of both ends of every link
capsule's axis, is enclosed over the whole joint box — for the exact real-valued chain and for
its float64 evaluation by :meth:`UrdfChain.link_segments` (outward rounding; the float kernel
evaluates the same formulas in the same order). Frames are composed from the root
(W_child = W_parent · (O · M(q))), so the enclosures widen along the chain (wrapping); they
shrink linearly with the box.

:func:`interval_link_segments` has the signature of
:class:`kinematics.robots.IntervalLinkSegments`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from kinematics.robots import check_joint_batch
from kinematics.robots.urdf_chain import (
    UrdfChain,
    apply,
    compose,
    joint_motion,
    origin_tuple,
)

from .interval import Interval, lower, upper


@njit(cache=True, error_model="numpy", inline="always")
def _itup(lo, hi, k):
    """Stored frame k (lo, hi (n, 12)) as a 12-tuple of Intervals."""
    return (
        Interval(lo[k, 0], hi[k, 0]), Interval(lo[k, 1], hi[k, 1]),
        Interval(lo[k, 2], hi[k, 2]), Interval(lo[k, 3], hi[k, 3]),
        Interval(lo[k, 4], hi[k, 4]), Interval(lo[k, 5], hi[k, 5]),
        Interval(lo[k, 6], hi[k, 6]), Interval(lo[k, 7], hi[k, 7]),
        Interval(lo[k, 8], hi[k, 8]), Interval(lo[k, 9], hi[k, 9]),
        Interval(lo[k, 10], hi[k, 10]), Interval(lo[k, 11], hi[k, 11]),
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _interval_kernel(
    qlo, qhi, parent, origin, jtype, axis, qidx, mult, offset, cap_body, cap_ends,
    f_lo, f_hi, s_lo, s_hi,
):  # fmt: skip
    """Frame enclosures f_lo/f_hi (B, n_bodies, 12) (R row-major, t) and capsule end
    enclosures s_lo/s_hi (B, n_links, 2, 3) for the boxes [qlo, qhi] (B, dof)."""
    for n in range(qlo.shape[0]):
        flo = f_lo[n]
        fhi = f_hi[n]
        for k in range(parent.shape[0]):
            i = qidx[k]
            if i < 0:
                value = Interval(0.0, 0.0)
            elif mult[k] == 1.0 and offset[k] == 0.0:
                value = Interval(qlo[n, i], qhi[n, i])
            else:
                value = mult[k] * Interval(qlo[n, i], qhi[n, i]) + offset[k]
            m = joint_motion(jtype[k], value, axis[k, 0], axis[k, 1], axis[k, 2])
            w = compose(origin_tuple(origin, k), m)
            p = parent[k]
            if p >= 0:
                w = compose(_itup(flo, fhi, p), w)
            for j in range(12):
                flo[k, j] = lower(w[j])
                fhi[k, j] = upper(w[j])
        for c in range(cap_body.shape[0]):
            w = _itup(flo, fhi, cap_body[c])
            for e in range(2):
                pt = apply(w, cap_ends[c, e, 0], cap_ends[c, e, 1], cap_ends[c, e, 2])
                for j in range(3):
                    s_lo[n, c, e, j] = lower(pt[j])
                    s_hi[n, c, e, j] = upper(pt[j])


def _boxes(chain: UrdfChain, q_lo, q_hi) -> tuple[np.ndarray, np.ndarray]:
    lo = check_joint_batch(chain, q_lo, "q_lo")
    hi = check_joint_batch(chain, q_hi, "q_hi")
    if lo.shape != hi.shape:
        raise ValueError(f"q_lo {lo.shape} and q_hi {hi.shape} must have the same shape")
    bad = np.argwhere(lo > hi)
    if len(bad):
        n, j = bad[0]
        raise ValueError(
            f"box {n}: joint {chain.joints[j].name} lower {lo[n, j]} > upper {hi[n, j]}"
            f" {chain.joints[j].unit}"
        )
    return lo, hi


def _run(chain: UrdfChain, q_lo, q_hi):
    lo, hi = _boxes(chain, q_lo, q_hi)
    b, nb, nc = lo.shape[0], len(chain.body_names), len(chain.capsules)
    f_lo, f_hi = np.empty((b, nb, 12)), np.empty((b, nb, 12))
    s_lo, s_hi = np.empty((b, nc, 2, 3)), np.empty((b, nc, 2, 3))
    _interval_kernel(
        lo, hi, chain.parent, chain.origin, chain.jtype, chain.axis, chain.qidx, chain.mult,
        chain.offset, chain.cap_body, chain.cap_ends, f_lo, f_hi, s_lo, s_hi,
    )  # fmt: skip
    return f_lo, f_hi, s_lo, s_hi


def _frames34(f: np.ndarray) -> np.ndarray:
    """(B, n, 12) (R row-major, t) -> (B, n, 3, 4)."""
    out = np.empty((*f.shape[:2], 3, 4))
    out[..., :3] = f[..., :9].reshape(*f.shape[:2], 3, 3)
    out[..., 3] = f[..., 9:]
    return out


def interval_frames(chain: UrdfChain, q_lo, q_hi) -> tuple[np.ndarray, np.ndarray]:
    """Enclosures (lo, hi), each (B, n_bodies, 3, 4), of the body frames of
    :meth:`UrdfChain.frames` over the joint boxes [q_lo, q_hi] (B, dof) [SI]."""
    f_lo, f_hi, _, _ = _run(chain, q_lo, q_hi)
    return _frames34(f_lo), _frames34(f_hi)


def interval_link_segments(chain: UrdfChain, q_lo, q_hi) -> tuple[np.ndarray, np.ndarray]:
    """Enclosures (lo, hi), each (B, n_links, 2, 3) [m], of the capsule axis ends of
    :meth:`UrdfChain.link_segments` over the joint boxes [q_lo, q_hi] (B, dof) [SI]."""
    _, _, s_lo, s_hi = _run(chain, q_lo, q_hi)
    return s_lo, s_hi
