"""Tests of ``kinematics.interference`` (paper Sections 4 and 8, problem 1).

``check_batch`` (vectorised, pruned, parallel) against ``check_detail`` (every pair, no
pruning) against the naive per-pair loop of ``tests/naive.py`` on 10⁵ random
configurations of the paper's scene (z 0-700 mm, ψ/θ ±95°, φ 0-90°, serial joints in
their limits, x_s/y_s ±600 mm, λ ±180°), on scenes with obstacles and with different
link radii; partial chunks, N = 1, N = 0; the paper's three Fig. 12 cases; bad input.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

from kinematics.config import DEFAULT_SCENE, load_scene, scene_from_dict
from kinematics.interference import check_batch, check_detail, link_segments
from kinematics.model import KIND_CAPSULE, LINK_NAMES, SERIAL_LINKS, TRIPOD_LINKS, CellModel
from kinematics.params import DEG, MM, Q_FIELDS, Box
from kinematics.scene_file import to_schema1

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

try:
    import naive
except ImportError:  # tests/ made a package
    from tests import naive

SEED = 4961
TOL = 1e-12  # m
N_MAIN = 100_000


def random_configurations(rng, n, scene=None):
    """q (n, 10) in the ranges of the brief; serial joints within the scene's limits."""
    ss = (scene or load_scene()).serial
    q = np.empty((n, 10))
    q[:, 0] = rng.uniform(0.0, 0.7, n)
    q[:, 1:3] = rng.uniform(-95 * DEG, 95 * DEG, (n, 2))
    q[:, 3] = rng.uniform(0.0, 90 * DEG, n)
    q[:, 4:7] = rng.uniform(ss.joint_min, ss.joint_max, (n, 3))
    q[:, 7:9] = rng.uniform(-0.6, 0.6, (n, 2))
    q[:, 9] = rng.uniform(-math.pi, math.pi, n)
    return q


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def model(scene):
    return CellModel.from_scene(scene)


def _mask_bits(mask, n_pairs):
    """(N, W) uint64 -> (N, P) bool."""
    bits = np.unpackbits(mask.view(np.uint8), axis=1, bitorder="little").astype(bool)
    return bits[:, :n_pairs]


def _detail_clearances(model, q):
    reps = check_detail(model, q)
    return np.array([rep.clearance for rep in reps]).reshape(len(q), model.n_pairs)


def assert_consistent(model, q, *, with_naive=True, band=TOL):
    """check_batch == check_detail (== naive): verdicts, mask bits, clearance, min pair."""
    res = check_batch(model, q)
    det = _detail_clearances(model, q)
    n = len(q)
    assert res.collide.shape == (n,) and res.clearance.shape == (n,)
    bits = _mask_bits(res.mask, model.n_pairs)
    refs = [det]
    if with_naive:
        nv = naive.interference_batch(model, q)
        assert np.abs(nv - det).max() <= TOL
        refs.append(nv)
    for ref in refs:
        hit = ref <= 0.0
        unsure = np.abs(ref) <= band  # verdicts may differ only this close to touching
        assert unsure.sum() <= 5
        assert np.array_equal(bits[~unsure], hit[~unsure])
        row_unsure = unsure.any(axis=1)
        assert np.array_equal(res.collide[~row_unsure], hit.any(axis=1)[~row_unsure])
        assert np.abs(res.clearance - ref.min(axis=1)).max() <= TOL
    # the reported pair attains the minimum (ties allowed)
    rows = np.arange(n)
    assert np.all(res.min_pair >= 0) and np.all(res.min_pair < model.n_pairs)
    assert np.abs(det[rows, res.min_pair] - det.min(axis=1)).max() <= TOL
    # colliding_pairs() decodes the mask
    for i in np.flatnonzero(res.collide)[:50]:
        assert res.colliding_pairs(i) == list(np.flatnonzero(bits[i]))
    return res, det


# ----------------------------------------------------------------------------------------
# random configurations


def test_batch_detail_naive_1e5(model):
    rng = np.random.default_rng(SEED)
    q = random_configurations(rng, N_MAIN)
    res, det = assert_consistent(model, q)
    # the sample exercises both outcomes and every pair kind
    assert 0.2 < res.collide.mean() < 0.8
    hit_pairs = (det <= 0).any(axis=0)
    assert hit_pairs.sum() >= 30
    assert hit_pairs[model.pair_kind != KIND_CAPSULE].any()


def test_threads_do_not_change_results(model):
    q = random_configurations(np.random.default_rng(SEED + 1), 20_001)
    a = check_batch(model, q, threads=1)
    b = check_batch(model, q)
    for f in ("collide", "mask", "clearance", "min_pair"):
        assert np.array_equal(getattr(a, f), getattr(b, f))


@pytest.mark.parametrize("n", [0, 1, 2, 63, 64, 65, 127, 129, 64 * 64 + 1, 64 * 64 * 3 - 7])
def test_chunk_sizes(model, n):
    """Partial last chunks, fewer chunks than blocks, more chunks than blocks."""
    q = random_configurations(np.random.default_rng(SEED + n), n)
    res = check_batch(model, q)
    assert res.collide.shape == (n,) and res.mask.shape == (n, 1)
    if n == 0:
        assert check_detail(model, q) == []
        return
    assert_consistent(model, q, with_naive=n < 1000)
    # every row is checked on its own: the result does not depend on its neighbours
    single = [check_batch(model, q[i]) for i in range(0, n, max(1, n // 7))]
    for i, s in zip(range(0, n, max(1, n // 7)), single):
        assert s.clearance[0] == res.clearance[i] and s.collide[0] == res.collide[i]


def test_one_dimensional_and_noncontiguous_input(model):
    q = random_configurations(np.random.default_rng(SEED + 2), 300)
    ref = check_batch(model, q)
    one = check_batch(model, q[5])
    assert one.clearance.shape == (1,) and one.clearance[0] == ref.clearance[5]
    wide = np.zeros((300, 20))
    wide[:, ::2] = q
    strided = check_batch(model, wide[:, ::2])
    assert np.array_equal(strided.clearance, ref.clearance)
    fortran = check_batch(model, np.asfortranarray(q))
    assert np.array_equal(fortran.mask, ref.mask)


def test_different_radii(scene):
    """Three radius classes (30, 40, 50 mm sums): the per-class square roots."""
    sc = dataclasses.replace(scene, serial=dataclasses.replace(scene.serial, link_diameter=50 * MM))
    m = CellModel.from_scene(sc)
    assert len(m.class_rsum) == 3
    assert_consistent(m, random_configurations(np.random.default_rng(SEED + 3), 20_000, sc))


# ----------------------------------------------------------------------------------------
# obstacles


def _scene_with_obstacles_from_dict():
    data = to_schema1(tomllib.loads(DEFAULT_SCENE.read_text(encoding="utf-8")))
    data["obstacles"] = [
        {"name": "pillar", "min_mm": [-300, -300, -100], "max_mm": [0, 300, 200]},
        {"name": "shelf", "min_mm": [300, 200, 300], "max_mm": [800, 900, 320]},
    ]
    return scene_from_dict(data)


def test_obstacles_from_dict_and_replace(scene):
    sc = _scene_with_obstacles_from_dict()
    assert [b.name for b in sc.obstacles] == ["pillar", "shelf"]
    assert sc.obstacles[0].lo == pytest.approx((-0.3, -0.3, -0.1))
    m = CellModel.from_scene(sc)
    assert m.n_pairs == 62 + 26
    q = random_configurations(np.random.default_rng(SEED + 4), 200_000)
    res = check_batch(m, q)
    det = _detail_clearances(m, q)
    bits = _mask_bits(res.mask, m.n_pairs)
    assert np.array_equal(bits, det <= 0)
    assert np.abs(res.clearance - det.min(axis=1)).max() <= TOL
    ob = np.array(["obstacle:" in p for p in m.pair_names()])
    assert (det[:, ob] <= 0).any(axis=0).sum() >= 13  # obstacles are hit
    assert_consistent(m, q[:20_000])
    # the same scene built with dataclasses.replace gives the same verdicts
    boxes = (
        Box("pillar", (-0.3, -0.3, -0.1), (0.0, 0.3, 0.2)),
        Box("shelf", (0.3, 0.2, 0.3), (0.8, 0.9, 0.32)),
    )
    m2 = CellModel.from_scene(dataclasses.replace(scene, obstacles=boxes))
    res2 = check_batch(m2, q[:20_000])
    assert np.array_equal(res2.mask, res.mask[:20_000])
    assert np.abs(res2.clearance - res.clearance[:20_000]).max() <= TOL


def test_obstacle_only_collision(scene):
    """A box around the tool: the only colliding pairs are with it, clearance = -radius."""
    q = scene.pose_named("Fig. 12b: no intersection").as_array()
    seg = link_segments(CellModel.from_scene(scene), q)[0]
    tool = seg[LINK_NAMES.index("tool")]
    mid = tool.mean(axis=0)
    box = Box("cap", tuple(mid - 0.02), tuple(mid + 0.02))
    m = CellModel.from_scene(dataclasses.replace(scene, obstacles=(box,)))
    res = check_batch(m, q)
    rep = check_detail(m, q)[0]
    names = [rep.names[p] for p in rep.colliding]
    assert "tool–obstacle:cap" in names and all("obstacle:cap" in n for n in names)
    assert res.collide[0] and res.clearance[0] == pytest.approx(-15 * MM, abs=1e-15)


# ----------------------------------------------------------------------------------------
# details: closest points, link segments


def test_detail_closest_points(model):
    q = random_configurations(np.random.default_rng(SEED + 5), 3000)
    reps = check_detail(model, q)
    seg = link_segments(model, q)
    _, p0 = naive.cell_points(model.scene, q)
    ref = np.stack([p0[:, list(ab)] for ab in naive.LINK_POINTS], axis=1)
    assert np.abs(seg - ref).max() <= 4e-16
    caps = model.pair_kind == KIND_CAPSULE
    rsum = model.radii[model.pairs[:, 0]] + model.radii[model.pairs[:, 1]]
    for i, rep in enumerate(reps):
        gap = np.linalg.norm(rep.closest[:, 1] - rep.closest[:, 0], axis=1)
        assert np.abs(gap[caps] - rsum[caps] - rep.clearance[caps]).max() <= 1e-14
        ra = model.radii[model.pairs[~caps, 0]]
        assert np.abs(gap[~caps] - ra - rep.clearance[~caps]).max() <= 1e-14
        # closest points lie on their segments
        for p in range(0, model.n_pairs, 5):
            a = model.pairs[p, 0]
            s0, s1 = seg[i, a]
            d, _ = naive.point_segment(rep.closest[None, p, 0], s0[None], s1[None])
            assert d[0] <= 1e-15
        assert rep.min_index == int(np.argmin(rep.clearance))
        assert rep.colliding == list(np.flatnonzero(rep.clearance <= 0))


# ----------------------------------------------------------------------------------------
# the paper's Section 8 problem 1


def _by_expect(scene, expect):
    (pose,) = [p for p in scene.poses[:3] if p.expect == expect]
    return pose


def test_fig12a_links_intersect(scene, model):
    pose = _by_expect(scene, "links")
    assert pose is scene.poses[0]
    q = pose.config.as_array()
    assert q == pytest.approx([0.5, 0, 0, 78 * DEG, 30 * DEG, 35 * DEG, -20 * DEG, -0.1, -0.1,
                               110 * DEG])  # fmt: skip
    res = check_batch(model, q)
    rep = check_detail(model, q)[0]
    assert res.collide[0] and rep.colliding
    pairs = [tuple(rep.names[p].split("–")) for p in rep.colliding]
    assert all(a in TRIPOD_LINKS and b in SERIAL_LINKS for a, b in pairs), pairs
    assert not any("turntable" in rep.names[p] for p in rep.colliding)
    assert_consistent(model, q[None, :])


def test_fig12b_no_intersection(scene, model):
    pose = _by_expect(scene, "free")
    assert pose is scene.poses[1]
    res = check_batch(model, pose.config.as_array())
    rep = check_detail(model, pose.config.as_array())[0]
    assert not res.collide[0] and rep.colliding == []
    assert res.clearance[0] > 0 and np.all(rep.clearance > 0)
    assert res.mask[0, 0] == 0


def test_fig12c_serial_hits_turntable(scene, model):
    pose = _by_expect(scene, "turntable")
    assert pose is scene.poses[2]
    q = pose.config.as_array()
    res = check_batch(model, q)
    rep = check_detail(model, q)[0]
    names = [rep.names[p] for p in rep.colliding]
    assert res.collide[0]
    assert any(n.startswith("serial") and n.endswith("–turntable") for n in names), names
    assert_consistent(model, q[None, :])


# ----------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize("col", range(10))
def test_nan_names_the_field(model, col):
    q = random_configurations(np.random.default_rng(SEED + 6), 5)
    q[3, col] = np.nan
    with pytest.raises(ValueError, match=rf"row 3, field '{Q_FIELDS[col]}'"):
        check_batch(model, q)
    with pytest.raises(ValueError, match=Q_FIELDS[col]):
        check_detail(model, q)
    q[3, col] = np.inf
    with pytest.raises(ValueError, match=Q_FIELDS[col]):
        link_segments(model, q)


@pytest.mark.parametrize("shape", [(5, 9), (5, 11), (2, 5, 10), (0,), (9,)])
def test_wrong_shape(model, shape):
    with pytest.raises(ValueError, match=r"\(N, 10\).*lam"):
        check_batch(model, np.zeros(shape))
    with pytest.raises(ValueError, match=r"\(N, 10\)"):
        check_detail(model, np.zeros(shape))


def test_block_kernel_asks_for_wide_vectors():
    """``_prefer_wide_vectors()`` gives the calling function LLVM's
    "prefer-vector-width"="512" (AVX-512 CPUs then use 512-bit vectors there and only
    there), and the batched block kernel calls it."""
    import inspect

    import llvmlite.binding as llvm
    from numba import njit

    from kinematics.interference import _check_block, _prefer_wide_vectors

    def axpy(a, b, out):
        _prefer_wide_vectors()
        for i in range(a.shape[0]):
            out[i] = 2.0 * a[i] + b[i]

    def plain(a, b, out):
        for i in range(a.shape[0]):
            out[i] = 2.0 * a[i] + b[i]

    x = np.arange(1000.0)
    wide, base = njit(error_model="numpy")(axpy), njit(error_model="numpy")(plain)
    out_w, out_b = np.empty_like(x), np.empty_like(x)
    wide(x, x, out_w)
    base(x, x, out_b)
    assert np.array_equal(out_w, out_b)
    assert '"prefer-vector-width"="512"' in "".join(wide.inspect_llvm().values())
    assert '"prefer-vector-width"' not in "".join(base.inspect_llvm().values())
    if "+avx512f" in llvm.get_host_cpu_features().flatten().split(","):
        assert "zmm" in "".join(wide.inspect_asm().values())
    assert "_prefer_wide_vectors()" in inspect.getsource(_check_block.py_func)


def test_box_clearance_stops_at_minus_radius(scene):
    """A link against a box: axis-to-box distance minus the radius — a true gap outside,
    exactly −radius however deep the link lies inside (not a penetration depth, as the
    module docstring and the README say)."""
    q = scene.pose_named("Fig. 12b: no intersection").as_array()[None, :]
    seg = link_segments(CellModel.from_scene(scene), q)[0]
    k = LINK_NAMES.index("serial2")
    a, b = seg[k]
    r = scene.serial.link_diameter / 2
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for depth in (0.0, 0.05, 0.2):  # the box swallows the link with this much to spare
        sc = dataclasses.replace(
            scene, obstacles=(Box("b", tuple(lo - depth - 1e-3), tuple(hi + depth + 1e-3)),)
        )
        rep = check_detail(CellModel.from_scene(sc), q)[0]
        assert rep.clearance[rep.names.index("serial2–obstacle:b")] == -r
    for gap in (0.0005, 0.01, 0.3):  # a box beside the link, `gap` beyond its largest x
        x0 = hi[0] + gap
        sc = dataclasses.replace(
            scene, obstacles=(Box("b", (x0, lo[1] - 1, lo[2] - 1), (x0 + 1, hi[1] + 1, hi[2] + 1)),)
        )
        rep = check_detail(CellModel.from_scene(sc), q)[0]
        assert rep.clearance[rep.names.index("serial2–obstacle:b")] == pytest.approx(
            gap - r, abs=1e-12
        )
