"""The data-driven capsule kernel: against naive pairwise distances, the fused kernel on the
paper's cell, and coal on random capsules and oriented boxes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.capsule_kernel import (
    LEAD_PAIRS,
    PLAN_ALWAYS,
    PLAN_LEAD,
    PLAN_MIN_N,
    PLAN_TEST,
    check_capsules,
    paper_cell_inputs,
    plan_pairs,
)
from kinematics.config import load_scene
from kinematics.interference import check_batch, check_detail
from kinematics.model import CellModel
from tests import naive


def _random_rotations(rng, shape):
    q = rng.normal(size=(*shape, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _random_cell(rng, n, n_links=6, n_boxes=3, oriented=True):
    segs = rng.uniform(-0.5, 0.5, (n, n_links, 2, 3))
    segs[:, 0, 1] = segs[:, 0, 0]  # a sphere (zero-length segment)
    radii = rng.uniform(0.01, 0.1, n_links)
    cap_pairs = np.array([(a, b) for a in range(n_links) for b in range(a + 1, n_links)])
    centre = rng.uniform(-0.3, 0.3, (n_boxes, 3))
    half = rng.uniform(0.02, 0.2, (n_boxes, 3))
    boxes = np.concatenate([centre - half, centre + half], axis=1)
    box_pairs = np.array([(a, k) for a in range(n_links) for k in range(n_boxes)])
    poses = None
    if oriented:
        poses = np.empty((n, n_boxes, 3, 4))
        poses[..., :3] = _random_rotations(rng, (n, n_boxes))
        poses[..., 3] = rng.uniform(-0.2, 0.2, (n, n_boxes, 3))
    return segs, radii, cap_pairs, box_pairs, boxes, poses


def _naive_clearances(segs, radii, cap_pairs, box_pairs, boxes, poses):
    """(N, P + Q) clearances from the naive distance functions, boxes in their frames."""
    n = segs.shape[0]
    out = []
    for a, b in cap_pairs:
        d, _, _ = naive.segment_segment(segs[:, a, 0], segs[:, a, 1], segs[:, b, 0], segs[:, b, 1])
        out.append(d - radii[a] - radii[b])
    for a, k in box_pairs:
        ends = segs[:, a]
        if poses is not None:
            rot, t = poses[:, k, :, :3], poses[:, k, :, 3]
            ends = np.einsum("nji,nej->nei", rot, ends - t[:, None, :])
        lo = np.broadcast_to(boxes[k, :3], (n, 3))
        hi = np.broadcast_to(boxes[k, 3:], (n, 3))
        d, _ = naive.segment_box_pieces(ends[:, 0], ends[:, 1], lo, hi)
        out.append(d - radii[a])
    return np.stack(out, axis=1)


@pytest.mark.parametrize("oriented", [False, True])
def test_against_naive(oriented):
    rng = np.random.default_rng(11)
    cell = _random_cell(rng, 3000, oriented=oriented)
    res = check_capsules(*cell)
    ref = _naive_clearances(*cell)
    np.testing.assert_allclose(res.clearance, ref.min(axis=1), atol=1e-12)
    assert (res.collide == (ref <= 0).any(axis=1)).all()
    chosen = ref[np.arange(len(ref)), res.min_pair]
    np.testing.assert_allclose(chosen, ref.min(axis=1), atol=1e-12)
    assert 0.05 < res.collide.mean() < 0.999  # both verdicts occur


def test_paper_cell_matches_fused_kernel():
    scene = load_scene()
    model = CellModel.from_scene(scene)
    rng = np.random.default_rng(2)
    n = 5000
    q = np.tile(scene.pose.as_array(), (n, 1))
    q[:, 0] = rng.uniform(0.0, 0.7, n)
    q[:, 1:3] = rng.uniform(-1.6, 1.6, (n, 2))
    q[:, 3] = rng.uniform(0.0, 1.57, n)
    q[:, 4:7] = rng.uniform(scene.serial.joint_min, scene.serial.joint_max, (n, 3))
    q[:, 7:9] = rng.uniform(-0.6, 0.6, (n, 2))
    q[:, 9] = rng.uniform(-np.pi, np.pi, n)
    fused = check_batch(model, q)
    segs, radii, cp, bp, boxes, poses, order = paper_cell_inputs(model, q)
    ours = check_capsules(segs, radii, cp, bp, boxes, poses)
    assert (ours.collide == fused.collide).all()
    np.testing.assert_allclose(ours.clearance, fused.clearance, atol=1e-12)
    assert 0.05 < fused.collide.mean() < 0.95
    # the pair we name attains the minimum (ties may name another pair than the fused one)
    for i in range(0, n, 97):
        rep = check_detail(model, q[i])[0]
        assert abs(rep.clearance[order[ours.min_pair[i]]] - rep.clearance.min()) <= 1e-12


def test_agrees_with_coal():
    coal = pytest.importorskip("coal", reason="coal is in the bench extra")
    rng = np.random.default_rng(4)
    n = 400
    segs, radii, cap_pairs, box_pairs, boxes, poses = _random_cell(rng, n, 4, 2)
    res = check_capsules(segs, radii, cap_pairs, box_pairs, boxes, poses)
    ours = _naive_clearances(segs, radii, cap_pairs, box_pairs, boxes, poses)  # per pair

    def capsule(i, a):
        p0, p1 = segs[i, a]
        length = float(np.linalg.norm(p1 - p0))
        u = (p1 - p0) / length if length > 0 else np.array([0.0, 0.0, 1.0])
        e = np.linalg.svd(u[None])[2][1:]
        rot = np.stack([e[0], np.cross(u, e[0]), u], axis=1)  # local z along the axis
        tf = coal.Transform3s(rot, 0.5 * (p0 + p1))
        return coal.Capsule(float(radii[a]), length), tf

    req, worst, bad = coal.DistanceRequest(), 0.0, 0
    for i in range(n):
        got = []
        for a, b in cap_pairs:
            (sa, ta), (sb, tb) = capsule(i, a), capsule(i, b)
            r = coal.DistanceResult()
            got.append(coal.distance(sa, ta, sb, tb, req, r))
        for a, k in box_pairs:
            sa, ta = capsule(i, a)
            lo, hi = boxes[k, :3], boxes[k, 3:]
            rot, t = poses[i, k, :, :3], poses[i, k, :, 3]
            tb = coal.Transform3s(rot, rot @ (0.5 * (lo + hi)) + t)
            r = coal.DistanceResult()
            got.append(coal.distance(sa, ta, coal.Box(*(hi - lo)), tb, req, r))
        got = np.array(got)
        pos = got > 0  # coal reports penetration only as <= 0 depth
        worst = max(worst, float(np.abs(got[pos] - ours[i][pos]).max(initial=0.0)))
        far = np.abs(ours[i]) > 1e-6
        bad += int(((got <= 0) != (ours[i] <= 0))[far].sum())
        assert (ours[i].min() <= 0) == res.collide[i] or abs(ours[i].min()) <= 1e-6
    assert bad == 0
    assert worst <= 1e-6, worst  # [m] coal's GJK tolerance


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    codes=st.lists(st.sampled_from([PLAN_TEST, PLAN_LEAD, PLAN_ALWAYS]), min_size=15, max_size=15),
    spread=st.sampled_from([0.5, 2.0]),
)
def test_any_plan_gives_the_same_results(seed, codes, spread):
    """The plan is speed only: any plan (lead pairs anywhere or none, tested pairs
    anywhere) gives bit-identical results to computing every pair in every lane — pruning
    never drops a colliding or the nearest pair."""
    rng = np.random.default_rng(seed)
    segs, radii, cap_pairs, box_pairs, boxes, poses = _random_cell(rng, 200, oriented=True)
    segs *= spread  # spread 2: far-apart capsules, most pairs prunable
    plan = np.array(codes, dtype=np.int8)
    ref = check_capsules(segs, radii, cap_pairs, box_pairs, boxes, poses,
                         plan=np.full(len(cap_pairs), PLAN_ALWAYS))  # fmt: skip
    got = check_capsules(segs, radii, cap_pairs, box_pairs, boxes, poses, plan=plan)
    np.testing.assert_array_equal(got.collide, ref.collide)
    np.testing.assert_array_equal(got.clearance, ref.clearance)
    np.testing.assert_array_equal(got.min_pair, ref.min_pair)
    np.testing.assert_array_equal(got.mask, ref.mask)


def test_plan_leads_with_the_most_frequent_nearest_pairs():
    rng = np.random.default_rng(7)
    segs, radii, cap_pairs, *_ = _random_cell(rng, PLAN_MIN_N, oriented=False)
    segs[:, 3:, :, 0] += 5.0  # two groups of links 5 m apart: pairs across are never needed
    clear = np.stack([naive.segment_segment(segs[:, a, 0], segs[:, a, 1], segs[:, b, 0],
                                            segs[:, b, 1])[0] - radii[a] - radii[b]
                      for a, b in cap_pairs], axis=1)  # fmt: skip
    plan = plan_pairs(segs, radii, cap_pairs, clear)
    counts = np.bincount(clear.argmin(axis=1), minlength=len(cap_pairs))
    lead = np.flatnonzero(plan == PLAN_LEAD)
    assert 0 < len(lead) <= LEAD_PAIRS
    assert counts[lead].min() >= np.sort(counts)[::-1][len(lead) - 1]
    across = (cap_pairs[:, 0] < 3) & (cap_pairs[:, 1] >= 3)
    assert (plan[across] == PLAN_TEST).all()
    # a large batch makes its own plan and still equals the every-pair result
    big = check_capsules(segs, radii, cap_pairs)
    every = check_capsules(segs, radii, cap_pairs, plan=np.full(len(cap_pairs), PLAN_ALWAYS))
    np.testing.assert_array_equal(big.clearance, every.clearance)
    np.testing.assert_array_equal(big.min_pair, every.min_pair)
    np.testing.assert_array_equal(big.mask, every.mask)


def test_bad_plan_is_refused():
    rng = np.random.default_rng(8)
    segs, radii, cap_pairs, *_ = _random_cell(rng, 10, oriented=False)
    with pytest.raises(ValueError, match="plan"):
        check_capsules(segs, radii, cap_pairs, plan=np.full(len(cap_pairs), 3))
    with pytest.raises(ValueError, match="plan"):
        check_capsules(segs, radii, cap_pairs, plan=np.zeros(2))


def test_box_poses_that_are_not_rotations_are_refused():
    rng = np.random.default_rng(9)
    segs, radii, cap_pairs, box_pairs, boxes, poses = _random_cell(rng, 10, oriented=True)
    bad = poses.copy()
    bad[3, 1, :, :3] *= 1 - 4e-6
    with pytest.raises(ValueError, match="box_poses: not rotations"):
        check_capsules(segs, radii, cap_pairs, box_pairs, boxes, bad)
    bad = poses.copy()
    bad[0, 0, 2, :3] *= -1  # a mirror
    with pytest.raises(ValueError, match="box_poses: not rotations"):
        check_capsules(segs, radii, cap_pairs, box_pairs, boxes, bad)
