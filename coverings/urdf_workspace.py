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


# ---------------------------------------------------------------------------------------
# The mean-value (centred) form: p(Q) ⊂ p(m) + Σ_k J_k(Q)·(Q_k − m_k), intersected with the
# natural enclosure above. J_k(Q) = mult_k·ω_k × (p − o_k) (revolute) or mult_k·ω_k (prismatic),
# ω_k = R(W_k)·axis_k and o_k = t(W_k) from the natural frame enclosures over Q (the joint's
# axis and origin in the root frame; M(q) fixes its own axis), p the point's natural enclosure.
# All in numpy with outward rounding (np.nextafter after every operation).

_DOWN, _UP = -np.inf, np.inf


def _i_add(a, b):
    return np.nextafter(a[0] + b[0], _DOWN), np.nextafter(a[1] + b[1], _UP)


def _i_sub(a, b):
    return np.nextafter(a[0] - b[1], _DOWN), np.nextafter(a[1] - b[0], _UP)


def _i_mul(a, b):
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
    hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    return np.nextafter(lo, _DOWN), np.nextafter(hi, _UP)


def _i_cross(u, v):
    """Interval cross product of (lo, hi) pairs of (B, 3) arrays."""
    out_lo, out_hi = np.empty_like(u[0]), np.empty_like(u[0])
    for j, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        x = _i_mul((u[0][:, a], u[1][:, a]), (v[0][:, b], v[1][:, b]))
        y = _i_mul((u[0][:, b], u[1][:, b]), (v[0][:, a], v[1][:, a]))
        out_lo[:, j], out_hi[:, j] = _i_sub(x, y)
    return out_lo, out_hi


def _ancestors(chain: UrdfChain, k: int) -> list[int]:
    """Bodies with a moving joint on the path from the root to body k (k included)."""
    out = []
    while k >= 0:
        if chain.qidx[k] >= 0 and int(chain.jtype[k]) != 0:
            out.append(k)
        k = int(chain.parent[k])
    return out


def _run_centred(chain: UrdfChain, q_lo, q_hi):
    """As :func:`_run`, with every body origin (the frames' t) and capsule end enclosure
    intersected with its mean-value form about the box midpoint (rotations as :func:`_run`)."""
    from kinematics.robots.urdf_chain import PRISMATIC

    lo, hi = _boxes(chain, q_lo, q_hi)
    f_lo, f_hi, s_lo, s_hi = _run(chain, lo, hi)
    mid = np.clip(0.5 * (lo + hi), lo, hi)
    m_flo, m_fhi, m_slo, m_shi = _run(chain, mid, mid)
    d = (np.nextafter(lo - mid, _DOWN), np.nextafter(hi - mid, _UP))  # q − m, (B, dof)
    joints = sorted({k for b in range(len(chain.body_names)) for k in _ancestors(chain, b)})
    omega, origin, dq = {}, {}, {}
    for k in joints:
        ax = chain.axis[k]
        w_lo = np.zeros((len(lo), 3))
        w_hi = np.zeros((len(lo), 3))
        for j in range(3):
            acc = (np.zeros(len(lo)), np.zeros(len(lo)))
            for c in range(3):
                r = (f_lo[:, k, 3 * j + c], f_hi[:, k, 3 * j + c])
                acc = _i_add(acc, _i_mul(r, (np.full(len(lo), ax[c]), np.full(len(lo), ax[c]))))
            w_lo[:, j], w_hi[:, j] = acc
        omega[k] = (w_lo, w_hi)
        origin[k] = (f_lo[:, k, 9:], f_hi[:, k, 9:])
        i = int(chain.qidx[k])
        mk = np.full(len(lo), float(chain.mult[k]))
        dq[k] = _i_mul((mk, mk), (d[0][:, i], d[1][:, i]))  # mult·(q − m), (B,)

    def tighten(p, pm, anc):
        acc = (pm[0].copy(), pm[1].copy())
        for k in anc:
            if int(chain.jtype[k]) == PRISMATIC:
                jac = omega[k]
            else:
                jac = _i_cross(omega[k], _i_sub(p, origin[k]))
            step = _i_mul(jac, (dq[k][0][:, None], dq[k][1][:, None]))
            acc = _i_add(acc, step)
        return np.maximum(p[0], acc[0]), np.minimum(p[1], acc[1])

    for b in range(len(chain.body_names)):
        anc = _ancestors(chain, b)
        if anc:
            p = (f_lo[:, b, 9:].copy(), f_hi[:, b, 9:].copy())
            f_lo[:, b, 9:], f_hi[:, b, 9:] = tighten(p, (m_flo[:, b, 9:], m_fhi[:, b, 9:]), anc)
    for c in range(len(chain.cap_body)):
        anc = _ancestors(chain, int(chain.cap_body[c]))
        if anc:
            for e in range(2):
                p = (s_lo[:, c, e].copy(), s_hi[:, c, e].copy())
                pm = (m_slo[:, c, e], m_shi[:, c, e])
                s_lo[:, c, e], s_hi[:, c, e] = tighten(p, pm, anc)
    return f_lo, f_hi, s_lo, s_hi
