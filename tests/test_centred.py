"""Tests of ``coverings.centred`` (mean-value enclosures of det J, legs, joint cosines).

* Soundness: the enclosures (natural, midpoint-centred, Baumann-centred ``det_enclosure``,
  ``det_sign_enclosure``, ``leg_enclosures``, ``cosine_enclosures``) contain the float
  values at >= 1e5 points sampled in random boxes (angle widths 1e-4 to 0.2 rad, z in
  [0, 0.7] m), including boxes where det changes sign, boxes touching ψ = θ = ±90° and
  degenerate boxes.
* Tightness: median of (enclosure width / sampled range) over random boxes of angle width
  0.05, 0.025, 0.0125 rad (z width = 0.1 m/rad × angle width): the centred forms are
  markedly tighter than the natural extension and tend to 1 as the boxes shrink; the
  fraction of single-signed boxes whose det sign is proven. The table is logged (run with
  ``-o log_cli=true --log-cli-level=INFO`` to see it) and attached as a junit property.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from numba import njit

from coverings.centred import (
    _legs_midpoint,
    centred_frame,
    cosine_enclosures,
    cosine_natural,
    cosines_in_frame,
    det_centred,
    det_enclosure,
    det_natural,
    det_sign_enclosure,
    det_signed_test,
    leg_enclosures,
    leg_natural,
)
from coverings.interval import Interval, lower, upper
from coverings.paving import INNER, OUTSIDE, UNDECIDED

logger = logging.getLogger(__name__)

SEED = 2718
r, R = 0.1, 0.4  # the paper's tripod (m)
HALF_PI = 0.5 * math.pi
DET_METHODS = ("natural", "midpoint", "baumann", "sign")
LEG_METHODS = ("natural", "midpoint", "baumann")
COS_METHODS = ("natural", "baumann")


# ----------------------------------------------------------------------------------------
# Jitted drivers
# ----------------------------------------------------------------------------------------
@njit(cache=True)
def _det_boxes(lo, hi, out):
    """out[b, method, (lo, hi)] for the methods of DET_METHODS."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        encs = (
            det_natural(z, p, t, r, R),
            det_centred(z, p, t, r, R),
            det_enclosure(z, p, t, r, R),
            det_sign_enclosure(z, p, t, r, R),
        )
        for k in range(4):
            out[b, k, 0] = encs[k].lo
            out[b, k, 1] = encs[k].hi


@njit(cache=True)
def _leg_boxes(lo, hi, out):
    """out[b, method, leg, (lo, hi)] for the methods of LEG_METHODS."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        encs = (
            leg_natural(z, p, t, r, R),
            _legs_midpoint(z, p, t, r, R),
            leg_enclosures(z, p, t, r, R),
        )
        for k in range(3):
            for i in range(3):
                out[b, k, i, 0] = encs[k][i].lo
                out[b, k, i, 1] = encs[k][i].hi


@njit(cache=True)
def _cos_boxes(lo, hi, out):
    """out[b, method, joint, angle, (lo, hi)] for the methods of COS_METHODS."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        for i in range(3):
            encs = (cosine_natural(z, p, t, r, R, i), cosine_enclosures(z, p, t, r, R, i))
            for k in range(2):
                for j in range(3):
                    out[b, k, i, j, 0] = encs[k][j].lo
                    out[b, k, i, j, 1] = encs[k][j].hi


@njit(cache=True)
def _points(q, det, legs, cosb, det2, legs2, cosb2):
    """Float det K, legs and cos β at points q (n, 3); also via the ``*_enclosure(s)`` float
    paths (``*2``)."""
    for n in range(q.shape[0]):
        det[n] = det_natural(q[n, 0], q[n, 1], q[n, 2], r, R)
        det2[n, 0] = det_enclosure(q[n, 0], q[n, 1], q[n, 2], r, R)
        det2[n, 1] = det_sign_enclosure(q[n, 0], q[n, 1], q[n, 2], r, R)
        lg = leg_natural(q[n, 0], q[n, 1], q[n, 2], r, R)
        lg2 = leg_enclosures(q[n, 0], q[n, 1], q[n, 2], r, R)
        for i in range(3):
            legs[n, i] = lg[i]
            legs2[n, i] = lg2[i]
            cb = cosine_natural(q[n, 0], q[n, 1], q[n, 2], r, R, i)
            cb2 = cosine_enclosures(q[n, 0], q[n, 1], q[n, 2], r, R, i)
            for j in range(3):
                cosb[n, i, j] = cb[j]
                cosb2[n, i, j] = cb2[j]


@njit(cache=True)
def _grid_ranges(lo, hi, k, out_det, out_legs, out_cos):
    """Sampled ranges of det K, the legs and cos β on a k × k × k grid of each box."""
    for b in range(lo.shape[0]):
        dmin = math.inf
        dmax = -math.inf
        lmin = np.full(3, math.inf)
        lmax = np.full(3, -math.inf)
        cmin = np.full((3, 3), math.inf)
        cmax = np.full((3, 3), -math.inf)
        for i in range(k):
            z = lo[b, 0] + (hi[b, 0] - lo[b, 0]) * (i / (k - 1))
            for j in range(k):
                p = lo[b, 1] + (hi[b, 1] - lo[b, 1]) * (j / (k - 1))
                for m in range(k):
                    t = lo[b, 2] + (hi[b, 2] - lo[b, 2]) * (m / (k - 1))
                    d = det_natural(z, p, t, r, R)
                    dmin = min(dmin, d)
                    dmax = max(dmax, d)
                    lg = leg_natural(z, p, t, r, R)
                    for q in range(3):
                        lmin[q] = min(lmin[q], lg[q])
                        lmax[q] = max(lmax[q], lg[q])
                        cb = cosine_natural(z, p, t, r, R, q)
                        for s in range(3):
                            cmin[q, s] = min(cmin[q, s], cb[s])
                            cmax[q, s] = max(cmax[q, s], cb[s])
        out_det[b, 0] = dmin
        out_det[b, 1] = dmax
        for q in range(3):
            out_legs[b, q, 0] = lmin[q]
            out_legs[b, q, 1] = lmax[q]
            for s in range(3):
                out_cos[b, q, s, 0] = cmin[q, s]
                out_cos[b, q, s, 1] = cmax[q, s]


def _det(lo, hi):
    out = np.empty((lo.shape[0], len(DET_METHODS), 2))
    _det_boxes(lo, hi, out)
    return out


def _legs(lo, hi):
    out = np.empty((lo.shape[0], len(LEG_METHODS), 3, 2))
    _leg_boxes(lo, hi, out)
    return out


def _cos(lo, hi):
    out = np.empty((lo.shape[0], len(COS_METHODS), 3, 3, 2))
    _cos_boxes(lo, hi, out)
    return out


# ----------------------------------------------------------------------------------------
# Boxes
# ----------------------------------------------------------------------------------------
def _soundness_boxes(rng, n):
    """Random boxes: angle widths log-uniform in [1e-4, 0.2] rad, z width 0.02-0.5 m/rad of
    it, inside z ∈ [0, 0.7] m, ψ, θ ∈ [-90°, 90°]; 15 % touch ψ = θ = ±90°, 10 % have
    z_lo = 0, 2 % are degenerate (points)."""
    w = np.exp(rng.uniform(math.log(1e-4), math.log(0.2), (n, 2)))
    wz = w.min(axis=1) * rng.uniform(0.02, 0.5, n)
    width = np.column_stack([wz, w])
    c = np.column_stack([rng.uniform(0.0, 0.7, n), rng.uniform(-HALF_PI, HALF_PI, (n, 2))])
    lo = np.clip(c - width / 2, [0.0, -HALF_PI, -HALF_PI], [0.7, HALF_PI, HALF_PI])
    hi = np.clip(c + width / 2, [0.0, -HALF_PI, -HALF_PI], [0.7, HALF_PI, HALF_PI])
    kind = rng.random(n)
    touch = kind < 0.15
    s = np.where(rng.random((n, 2)) < 0.5, -1.0, 1.0)[touch]  # ψ, θ at +90° or -90°
    lo[touch, 1:] = np.where(s > 0, HALF_PI - w[touch], -HALF_PI)
    hi[touch, 1:] = np.where(s > 0, HALF_PI, -HALF_PI + w[touch])
    zlo = (kind >= 0.15) & (kind < 0.25)
    lo[zlo, 0] = 0.0
    point = (kind >= 0.25) & (kind < 0.27)
    hi[point] = lo[point]
    return lo, hi, touch


def _tightness_boxes(rng, n, w):
    c = np.column_stack([rng.uniform(0.0, 0.7, n), rng.uniform(-HALF_PI, HALF_PI, (n, 2))])
    half = np.array([0.1 * w, w, w]) / 2
    lo = c - half
    hi = c + half
    lo[:, 0] = np.maximum(lo[:, 0], 0.0)
    return lo, hi


def _sample(rng, lo, hi, k):
    """k points per box: the 8 corners, the centre and random points (n, k, 3)."""
    t = rng.random((lo.shape[0], k, 3))
    corners = np.array([[(c >> j) & 1 for j in range(3)] for c in range(8)], dtype=float)
    t[:, :8] = corners
    t[:, 8] = 0.5
    p = lo[:, None, :] + t * (hi - lo)[:, None, :]
    return np.clip(p, lo[:, None, :], hi[:, None, :])


# ----------------------------------------------------------------------------------------
# Soundness
# ----------------------------------------------------------------------------------------
N_BOXES = 4000
K_POINTS = 27  # 4000 x 27 = 108_000 points


@pytest.fixture(scope="module")
def sampled():
    rng = np.random.default_rng(SEED)
    lo, hi, touch = _soundness_boxes(rng, N_BOXES)
    pts = _sample(rng, lo, hi, K_POINTS)
    q = pts.reshape(-1, 3)
    det = np.empty(q.shape[0])
    legs = np.empty((q.shape[0], 3))
    cosb = np.empty((q.shape[0], 3, 3))
    det2 = np.empty((q.shape[0], 2))
    legs2 = np.empty((q.shape[0], 3))
    cosb2 = np.empty((q.shape[0], 3, 3))
    _points(q, det, legs, cosb, det2, legs2, cosb2)
    return {
        "lo": lo,
        "hi": hi,
        "touch": touch,
        "det": det.reshape(N_BOXES, K_POINTS),
        "legs": legs.reshape(N_BOXES, K_POINTS, 3),
        "cosb": cosb.reshape(N_BOXES, K_POINTS, 3, 3),
        "det2": det2,
        "legs2": legs2,
        "cosb2": cosb2,
        "q": q,
    }


def _assert_inside(enc, v, what):
    """enc (n, 2) contains v[b, :] for each box b."""
    ok = (enc[:, None, 0] <= v) & (v <= enc[:, None, 1])
    bad = np.argwhere(~ok)
    assert bad.size == 0, (
        f"{what}: {bad.shape[0]} points outside, e.g. box {bad[0][0]}: "
        f"{enc[bad[0][0]].tolist()} !∋ {v[tuple(bad[0])]!r}"
    )


def test_det_enclosures_contain_sampled_points(sampled):
    enc = _det(sampled["lo"], sampled["hi"])
    v = sampled["det"]
    assert v.size >= 100_000
    for k, name in enumerate(DET_METHODS):
        _assert_inside(enc[:, k], v, f"det {name}")
    changes = (v.min(axis=1) < 0.0) & (v.max(axis=1) > 0.0)
    assert changes.sum() >= 50  # boxes where det changes sign are covered
    assert sampled["touch"].sum() >= 400
    # a centred enclosure is never wider than the natural extension
    width = enc[:, :, 1] - enc[:, :, 0]
    assert np.all(width[:, 1:3] <= width[:, :1])


def test_leg_enclosures_contain_sampled_points(sampled):
    enc = _legs(sampled["lo"], sampled["hi"])
    v = sampled["legs"]
    for k, name in enumerate(LEG_METHODS):
        for i in range(3):
            _assert_inside(enc[:, k, i], v[:, :, i], f"leg {i + 1} {name}")


def test_cosine_enclosures_contain_sampled_points(sampled):
    enc = _cos(sampled["lo"], sampled["hi"])
    v = sampled["cosb"]
    for k, name in enumerate(COS_METHODS):
        for i in range(3):
            for j in range(3):
                _assert_inside(enc[:, k, i, j], v[:, :, i, j], f"cos beta {i + 1}^{j + 1} {name}")


def test_float_arguments_give_point_values(sampled):
    q = sampled["q"]
    det = sampled["det"].ravel()
    assert np.array_equal(sampled["det2"][:, 0], det)
    assert np.array_equal(sampled["det2"][:, 1], det)
    assert np.array_equal(sampled["legs2"], sampled["legs"].reshape(-1, 3))
    assert np.array_equal(sampled["cosb2"], sampled["cosb"].reshape(-1, 3, 3))
    assert q.shape[0] == det.size


def test_degenerate_box_encloses_point():
    q = np.array([[0.35, 0.2, -0.3]])
    det = np.empty(1)
    legs = np.empty((1, 3))
    e = np.empty
    _points(q, det, legs, e((1, 3, 3)), e((1, 2)), e((1, 3)), e((1, 3, 3)))
    enc = _det(q, q)
    assert np.all(enc[0, :, 0] <= det[0]) and np.all(det[0] <= enc[0, :, 1])
    assert np.all(enc[0, :, 1] - enc[0, :, 0] < 1e-15)


@njit(cache=True)
def _signed_tests(lo, hi, sign, margin, out):
    """out[b] = (det_signed_test, the same decision from det_enclosure(...) * sign)."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        out[b, 0] = det_signed_test(z, p, t, r, R, sign, margin)
        d = det_enclosure(z, p, t, r, R) * sign
        out[b, 1] = OUTSIDE if upper(d) <= 0.0 else (INNER if lower(d) > margin else UNDECIDED)


@njit(cache=True)
def _signed_points(q, sign, margin, out):
    for n in range(q.shape[0]):
        out[n] = det_signed_test(q[n, 0], q[n, 1], q[n, 2], r, R, sign, margin)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_det_signed_test_decides_as_the_enclosure(sampled, sign):
    """The lazy one-sided test makes exactly the decisions of det_enclosure(...) * sign,
    on boxes and at points (float path: the sign of the value)."""
    lo, hi = sampled["lo"], sampled["hi"]
    out = np.empty((lo.shape[0], 2), dtype=np.int64)
    _signed_tests(lo, hi, sign, 1e-12, out)
    assert np.array_equal(out[:, 0], out[:, 1])
    assert all((out[:, 0] == c).sum() >= 100 for c in (OUTSIDE, INNER, UNDECIDED))
    q = sampled["q"]
    pts = np.empty(q.shape[0], dtype=np.int64)
    _signed_points(q, sign, 1e-12, pts)
    v = sampled["det"].ravel() * sign
    expect = np.where(v <= 0.0, OUTSIDE, np.where(v > 1e-12, INNER, UNDECIDED))
    assert np.array_equal(pts, expect)


@njit(cache=True)
def _selected(lo, hi, need, out_legs, out_cos):
    """Selective enclosures: [b, 0] with mask ``need``, [b, 1] all centred, [b, 2] natural."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        encs = (leg_enclosures(z, p, t, r, R, need), leg_enclosures(z, p, t, r, R),
                leg_natural(z, p, t, r, R))  # fmt: skip
        for k in range(3):
            for i in range(3):
                out_legs[b, k, i, 0] = encs[k][i].lo
                out_legs[b, k, i, 1] = encs[k][i].hi
        for i in range(3):
            cenc = (
                cosine_enclosures(z, p, t, r, R, i, need),
                cosine_enclosures(z, p, t, r, R, i),
                cosine_natural(z, p, t, r, R, i),
            )
            for k in range(3):
                for j in range(3):
                    out_cos[b, k, i, j, 0] = cenc[k][j].lo
                    out_cos[b, k, i, j, 1] = cenc[k][j].hi


@pytest.mark.parametrize("need", [0, 1, 2, 4, 5, 6, 7])
def test_selective_enclosures(sampled, need):
    """Selected constraints (bit j of ``need``) get exactly the centred enclosure, the others
    the natural extension (the Dual's value part: equal to the Interval one up to rounding)."""
    lo, hi = sampled["lo"][:500], sampled["hi"][:500]
    legs = np.empty((lo.shape[0], 3, 3, 2))
    cos = np.empty((lo.shape[0], 3, 3, 3, 2))
    _selected(lo, hi, need, legs, cos)
    for j in range(3):
        for got, full, nat in ((legs[:, 0, j], legs[:, 1, j], legs[:, 2, j]),
                               (cos[:, 0, :, j], cos[:, 1, :, j], cos[:, 2, :, j])):  # fmt: skip
            if need >> j & 1:
                assert np.array_equal(got, full, equal_nan=True)
            else:  # contains the centred one, and is the natural one up to rounding
                assert np.all(got[..., 0] <= full[..., 0]) and np.all(full[..., 1] <= got[..., 1])
                np.testing.assert_allclose(got, nat, rtol=1e-12, atol=1e-15)


@njit(cache=True)
def _single_cosines(lo, hi, out):
    """out[b, i, j] = (cosines_in_frame with only bit j - cosine_enclosures)[j] on box b."""
    for b in range(lo.shape[0]):
        z = Interval(lo[b, 0], hi[b, 0])
        p = Interval(lo[b, 1], hi[b, 1])
        t = Interval(lo[b, 2], hi[b, 2])
        f = centred_frame(z, p, t)
        for i in range(3):
            full = cosine_enclosures(z, p, t, r, R, i)
            for j in range(3):
                one = cosines_in_frame(f, r, R, i, 1 << j)[j]
                out[b, i, j, 0] = one.lo - full[j].lo
                out[b, i, j, 1] = one.hi - full[j].hi


@njit(cache=True)
def _single_cosine_points(q, out):
    for n in range(q.shape[0]):
        f = centred_frame(q[n, 0], q[n, 1], q[n, 2])
        for i in range(3):
            full = cosine_natural(q[n, 0], q[n, 1], q[n, 2], r, R, i)
            for j in range(3):
                out[n, i, j] = cosines_in_frame(f, r, R, i, 1 << j)[j] - full[j]


def test_single_cosine_equals_the_joint_form(sampled):
    """The one-angle form the covering uses when a single angle of a joint is undecided
    (the Dual of that cosine alone) gives bit for bit the enclosure of the three-angle form,
    and at points the float value."""
    lo, hi = sampled["lo"][:2000], sampled["hi"][:2000]
    out = np.empty((lo.shape[0], 3, 3, 2))
    _single_cosines(lo, hi, out)
    assert np.all(out == 0.0)
    q = sampled["q"][:2000]
    pts = np.empty((q.shape[0], 3, 3))
    _single_cosine_points(q, pts)
    assert np.all(pts == 0.0)


# ----------------------------------------------------------------------------------------
# Tightness
# ----------------------------------------------------------------------------------------
WIDTHS = (0.05, 0.025, 0.0125)
N_TIGHT = 400
GRID = 9


@pytest.fixture(scope="module")
def tightness():
    rng = np.random.default_rng([SEED, 1])
    rows = {}
    for w in WIDTHS:
        lo, hi = _tightness_boxes(rng, N_TIGHT, w)
        rd = np.empty((N_TIGHT, 2))
        rl = np.empty((N_TIGHT, 3, 2))
        rc = np.empty((N_TIGHT, 3, 3, 2))
        _grid_ranges(lo, hi, GRID, rd, rl, rc)
        enc = _det(lo, hi)
        legs = _legs(lo, hi)
        cos = _cos(lo, hi)
        for k in range(len(DET_METHODS)):
            _assert_inside(enc[:, k], rd, "det grid range")
        ratio = (enc[:, :, 1] - enc[:, :, 0]) / (rd[:, 1:] - rd[:, :1])
        one_sign = (rd[:, 0] > 0.0) | (rd[:, 1] < 0.0)
        proven = (enc[:, :, 0] > 0.0) | (enc[:, :, 1] < 0.0)
        lratio = (legs[..., 1] - legs[..., 0]) / (rl[:, None, :, 1] - rl[:, None, :, 0])
        cratio = (cos[..., 1] - cos[..., 0]) / (rc[:, None, ..., 1] - rc[:, None, ..., 0])
        rows[w] = {
            "det": dict(zip(DET_METHODS, np.median(ratio, axis=0))),
            "proven": dict(zip(DET_METHODS, proven[one_sign].mean(axis=0))),
            "legs": dict(zip(LEG_METHODS, np.median(lratio, axis=(0, 2)))),
            "cos": dict(zip(COS_METHODS, np.median(cratio, axis=(0, 2, 3)))),
        }
    return rows


def _table(rows):
    lines = ["median (enclosure width / sampled range); det sign proven on single-signed boxes"]
    for w, row in rows.items():
        d = "  ".join(f"{k} {v:6.3f}" for k, v in row["det"].items() if k != "sign")
        p = "  ".join(f"{k} {v:5.3f}" for k, v in row["proven"].items())
        lg = "  ".join(f"{k} {v:5.3f}" for k, v in row["legs"].items())
        cb = "  ".join(f"{k} {v:5.3f}" for k, v in row["cos"].items())
        lines.append(f"w={w:<7} det: {d} | proven: {p} | legs: {lg} | cos beta: {cb}")
    return "\n".join(lines)


def test_centred_forms_are_tighter(tightness, record_property):
    logger.info("\n%s", _table(tightness))
    record_property("tightness", _table(tightness))
    prev = None
    for w in WIDTHS:
        det = tightness[w]["det"]
        assert det["natural"] > 2.0  # the natural extension does not improve with w
        assert det["midpoint"] < 0.6 * det["natural"]
        assert det["baumann"] < 0.4 * det["natural"]
        assert det["baumann"] <= det["midpoint"]
        assert tightness[w]["proven"]["baumann"] > tightness[w]["proven"]["natural"]
        assert tightness[w]["proven"]["sign"] == tightness[w]["proven"]["baumann"]
        legs = tightness[w]["legs"]
        assert legs["baumann"] < legs["midpoint"] < legs["natural"]
        assert tightness[w]["cos"]["baumann"] < 0.4 * tightness[w]["cos"]["natural"]
        if prev is not None:  # ratios decrease towards 1 as boxes shrink
            assert det["baumann"] <= prev["baumann"] + 1e-9 and det["midpoint"] < prev["midpoint"]
        prev = det
    assert tightness[WIDTHS[-1]]["det"]["baumann"] < 1.25
    assert tightness[WIDTHS[-1]]["det"]["midpoint"] < 2.0
    assert tightness[WIDTHS[-1]]["legs"]["baumann"] < 1.05
    assert tightness[WIDTHS[-1]]["cos"]["baumann"] < 1.05
