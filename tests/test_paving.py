"""The covering engine (coverings.paving) on constraint sets with known answers, and the
tripod covering by dense sampling: inner boxes hold no infeasible point, inner ∪ boundary
holds every feasible one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numba import njit, prange

from coverings.interval import Interval, lower, upper
from coverings.paving import INNER, OUTSIDE, UNDECIDED, pave
from coverings.tripod_constraints import TripodConstraints, classify_points
from coverings.workspace import cover_tripod, covering_box
from kinematics.config import load_scene
from kinematics.params import DEG, MM


@njit(cache=True)
def _disc_box(x, y):
    # g = x² + y² - 1 ≤ 0
    g = x**2 + y**2 - 1.0
    if lower(g) > 0.0:
        return OUTSIDE
    if upper(g) <= 0.0:
        return INNER
    return UNDECIDED


@njit(cache=True, parallel=True)
def _disc_kernel(lo, hi, todo, codes, flags):
    for b in prange(lo.shape[0]):
        codes[b] = _disc_box(Interval(lo[b, 0], hi[b, 0]), Interval(lo[b, 1], hi[b, 1]))
        flags[b] = 1 if codes[b] == UNDECIDED else 0


def test_disc_area_converges_and_is_sound():
    res = []
    for delta in (0.1, 0.05, 0.025):
        p = pave(_disc_kernel, [-2, -2], [2, 2], scale=[1, 1], delta=delta)
        inner, bnd = p.volume("inner"), p.volume("boundary")
        assert inner <= np.pi <= inner + bnd
        # boundary boxes are smaller than delta and hug the circle
        c = 0.5 * (p.boundary_lo + p.boundary_hi)
        assert (np.abs(np.hypot(c[:, 0], c[:, 1]) - 1) < 2 * delta).all()
        assert ((p.boundary_hi - p.boundary_lo).max(axis=0) < delta).all()
        res.append(bnd)
    assert res[0] > res[1] > res[2]  # the boundary layer shrinks with delta


def test_scaling_decides_which_edge_is_split():
    # scale 10 on y: boxes must end 10x narrower in y than in x
    p = pave(_disc_kernel, [-2, -2], [2, 2], scale=[1, 10], delta=0.1)
    w = p.boundary_hi - p.boundary_lo
    assert w[:, 1].max() < 0.1 / 10 + 1e-12
    assert w[:, 0].max() < 0.1 + 1e-12
    assert w[:, 0].max() > 4 * w[:, 1].max()


def test_bad_arguments():
    with pytest.raises(ValueError):
        pave(_disc_kernel, [0, 0], [0, 1], scale=[1, 1], delta=0.1)
    with pytest.raises(ValueError):
        pave(_disc_kernel, [0, 0], [1, 1], scale=[1, 1], delta=0.0)
    with pytest.raises(ValueError):
        pave(_disc_kernel, [0, np.nan], [1, 1], scale=[1, 1], delta=0.1)


def _coarse(scene, delta_mm=20.0, angle_deg=None):
    tp = scene.tripod
    if angle_deg is not None:
        a = angle_deg * DEG
        tp = dataclasses.replace(tp, psi_range=(-a, a), theta_range=(-a, a))
    cov = dataclasses.replace(scene.covering, delta=delta_mm * MM)
    return dataclasses.replace(scene, tripod=tp, covering=cov)


@pytest.mark.parametrize(
    "det_sign,beta,angle", [(0, False, 90), (-1, False, 90), (-1, True, 95), (1, True, 90)]
)
def test_tripod_covering_dense_sampling(det_sign, beta, angle):
    scene = _coarse(load_scene(), 20.0, angle)
    cons = TripodConstraints(scene.tripod, det_sign=det_sign, joint_angles=beta)
    p = cover_tripod(scene, cons)
    lo, hi, _ = covering_box(scene)
    rng = np.random.default_rng(det_sign + 7)
    x = lo + (hi - lo) * rng.random((60_000, 3))
    # include box corners: the hardest points
    x = np.concatenate([x, p.inner_lo[:2000], p.inner_hi[:2000]])
    codes, _ = classify_points(cons, x)
    feasible = codes == INNER
    infeasible = codes == OUTSIDE
    in_inner = p.contains(x, "inner")
    in_bnd = p.contains(x, "boundary")
    assert not (in_inner & infeasible).any(), "an inner box holds an infeasible point"
    assert not (feasible & ~(in_inner | in_bnd)).any(), "a feasible point is not covered"
    assert feasible.any() and p.n_boundary > 0
    if det_sign <= 0:
        assert p.n_inner > 0


def test_paving_is_a_partition_of_what_it_keeps():
    scene = _coarse(load_scene(), 40.0)
    p = cover_tripod(scene)
    boxes_lo = np.concatenate([p.inner_lo, p.boundary_lo])
    boxes_hi = np.concatenate([p.inner_hi, p.boundary_hi])
    assert (boxes_hi > boxes_lo).all()
    # midpoints of boxes lie in exactly one box (no overlap)
    mids = 0.5 * (boxes_lo + boxes_hi)[:300]
    for m in mids:
        inside = np.all((boxes_lo <= m) & (m <= boxes_hi), axis=1)
        assert inside.sum() == 1


def test_centred_forms_are_sound_and_tighter():
    """At δ = 5 mm on a sub-box the final boxes get the centred (mean-value) forms."""
    scene = load_scene()
    tp = dataclasses.replace(
        load_scene().tripod, z_range=(0.30, 0.45), psi_range=(0.2, 0.7), theta_range=(-0.6, -0.1)
    )
    scene = dataclasses.replace(scene, tripod=tp)
    natural = TripodConstraints(tp, det_sign=-1, joint_angles=True, centred=())
    centred = TripodConstraints(tp, det_sign=-1, joint_angles=True)
    pn = cover_tripod(scene, natural)
    pc = cover_tripod(scene, centred)
    assert pc.n_boundary < 0.6 * pn.n_boundary
    assert pc.volume("inner") > pn.volume("inner")
    lo, hi, _ = covering_box(scene)
    x = lo + (hi - lo) * np.random.default_rng(11).random((60_000, 3))
    x = np.concatenate([x, pc.inner_lo, pc.inner_hi, pc.boundary_lo[:3000]])
    codes, _ = classify_points(centred, x)
    in_inner = pc.contains(x, "inner")
    in_bnd = pc.contains(x, "boundary")
    assert not (in_inner & (codes == OUTSIDE)).any()
    assert not ((codes == INNER) & ~(in_inner | in_bnd)).any()


def test_det_test_choice_changes_work_not_meaning():
    """det_hopeless only changes which enclosure is computed: with the shortcut off
    (det_hopeless = 0), with the default and with 1 (no centred det form) the coverings are
    sound on the same sample, and det_hopeless outside [0, 1] is refused."""
    scene = load_scene()
    tp = dataclasses.replace(
        scene.tripod, z_range=(0.30, 0.45), psi_range=(0.3, 0.9), theta_range=(0.1, 0.7)
    )
    scene = dataclasses.replace(scene, tripod=tp)
    lo, hi, _ = covering_box(scene)
    x = lo + (hi - lo) * np.random.default_rng(12).random((60_000, 3))
    results = []
    for h in (0.0, 0.2, 1.0):
        cons = TripodConstraints(tp, det_sign=-1, det_hopeless=h)
        p = cover_tripod(scene, cons)
        codes, _ = classify_points(cons, x)
        in_inner = p.contains(x, "inner")
        assert not (in_inner & (codes == OUTSIDE)).any()
        assert not ((codes == INNER) & ~(in_inner | p.contains(x, "boundary"))).any()
        results.append(p)
    # 1.0: the centred det form is never tried on small boxes: more boundary
    assert results[2].volume("boundary") > results[1].volume("boundary")
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="det_hopeless"):
            TripodConstraints(tp, det_hopeless=bad).packed()
