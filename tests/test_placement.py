"""Distance between technological areas and condition (56) (coverings.placement, edt)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coverings.edt import squared_edt
from coverings.placement import (
    PlacementChecker,
    classify_map,
    index_area,
    load_map,
    obstacle_distances,
    placement_areas,
    render_map_png,
    save_map,
    surface_indices,
    threshold,
    verdict_of,
)
from coverings.store import load_layers
from coverings.voxels import VoxelSet
from kinematics.config import load_scene
from kinematics.params import DEG, MM, Box


def brute_min_distance(a: VoxelSet, b: VoxelSet) -> float:
    pa, pb = a.to_points(), b.to_points()
    best = math.inf
    for s in range(0, len(pa), 2000):
        d2 = ((pa[s : s + 2000, None, :] - pb[None]) ** 2).sum(-1)
        best = min(best, float(d2.min()))
    return math.sqrt(best)


def test_edt_matches_brute_force():
    rng = np.random.default_rng(0)
    for density in (0.001, 0.02, 0.3):
        m = rng.random((14, 9, 17)) < density
        m[3, 4, 5] = True
        d = squared_edt(m)
        pts = np.argwhere(m)
        grid = np.stack(np.meshgrid(*map(np.arange, m.shape), indexing="ij"), -1).reshape(-1, 3)
        ref = ((grid[:, None, :] - pts[None]) ** 2).sum(-1).min(1).reshape(m.shape)
        assert np.array_equal(d, ref)


def test_surface_voxels():
    v = VoxelSet.from_indices(np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1)
                              .reshape(-1, 3), 0.01)  # fmt: skip
    s = surface_indices(v)
    assert len(s) == 5**3 - 3**3
    assert not ((s > 0) & (s < 4)).all(axis=1).any()


@pytest.fixture(scope="module")
def small_scene():
    s = load_scene()
    return dataclasses.replace(s, covering=dataclasses.replace(s.covering, delta=0.01))


def random_blob(rng, n, centre, spread, delta):
    pts = centre + spread * rng.standard_normal((n, 3))
    return VoxelSet.from_points(pts, delta)


@pytest.mark.parametrize("seed", range(6))
def test_checker_is_exact_against_brute_force(small_scene, seed):
    rng = np.random.default_rng(seed)
    d = small_scene.covering.delta
    tri = random_blob(rng, 400, np.array([0.0, 0.0, 0.2]), 0.08, d)
    # a flat "serial area" in its plane frame (y = 0)
    pl = rng.uniform(-1, 1, (300, 3)) * [0.2, 0, 0.2] + [0.25, 0, 0.2]
    ser = VoxelSet.from_points(pl, d)
    pc = PlacementChecker(small_scene, tri, ser, margin=0.15)
    for _ in range(8):
        x, y, lam = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)
        r = pc.check(x, y, lam)
        sv = pc.serial_voxels(x, y, lam)
        ref = brute_min_distance(tri, sv)
        assert r.distance == pytest.approx(ref, abs=1e-12)
        assert r.verdict == verdict_of(ref, pc.threshold)
        # the two closest voxels are members of their sets and attain the distance
        assert tri.contains(r.closest[:1]).all() and sv.contains(r.closest[1:]).all()
        assert np.linalg.norm(r.closest[0] - r.closest[1]) == pytest.approx(ref, abs=1e-12)


def test_far_placement_uses_exact_fallback(small_scene):
    d = small_scene.covering.delta
    tri = VoxelSet.from_points(np.array([[0.0, 0.0, 0.0], [0.05, 0, 0]]), d)
    ser = VoxelSet.from_points(np.array([[0.0, 0.0, 0.0], [0.02, 0, 0.1]]), d)
    pc = PlacementChecker(small_scene, tri, ser, margin=0.1)
    r = pc.check(1.2, 0.3, 0.4)
    assert r.stats.get("brute_force")
    assert r.distance == pytest.approx(brute_min_distance(tri, pc.serial_voxels(1.2, 0.3, 0.4)))
    assert r.verdict == "safe"


def test_threshold_and_verdicts(small_scene):
    s = small_scene
    d = s.covering.delta
    assert threshold(s, d) == pytest.approx(0.03 + math.sqrt(2) * d)
    assert threshold(s, d, "cube") == pytest.approx(0.03 + math.sqrt(3) * d)
    with pytest.raises(ValueError):
        threshold(s, d, "sphere")
    assert verdict_of(0.0, 0.04) == "intersect"
    assert verdict_of(0.04, 0.04) == "possible"
    assert verdict_of(0.0401, 0.04) == "safe"
    assert classify_map(np.array([0.0, 0.01, np.inf]), 0.02).tolist() == [0, 1, 2]


def test_mismatched_delta_is_refused(small_scene):
    a = VoxelSet.from_points(np.zeros((1, 3)), 0.01)
    b = VoxelSet.from_points(np.zeros((1, 3)), 0.005)
    with pytest.raises(ValueError, match="share δ"):
        PlacementChecker(small_scene, a, b)
    with pytest.raises(ValueError, match="empty"):
        index_area(VoxelSet.empty(0.01))


def test_map_equals_single_checks(small_scene, tmp_path):
    rng = np.random.default_rng(3)
    d = small_scene.covering.delta
    tri = random_blob(rng, 500, np.array([0.0, 0.0, 0.2]), 0.1, d)
    ser = VoxelSet.from_points(rng.uniform(-1, 1, (200, 3)) * [0.2, 0, 0.2] + [0.25, 0, 0.2], d)
    pc = PlacementChecker(small_scene, tri, ser, margin=0.2)
    xs = np.linspace(-0.6, 0.6, 7)
    ys = np.linspace(-0.5, 0.5, 5)
    lams = np.array([0.0, 1.0])
    dist = pc.map(xs, ys, lams)
    for a, lam in enumerate(lams):
        for i, x in enumerate(xs):
            for j, y in enumerate(ys):
                r = pc.check(x, y, lam)
                if r.distance <= 0.2:
                    assert dist[a, i, j] == pytest.approx(r.distance, abs=1e-12)
                else:
                    assert dist[a, i, j] == np.inf
    path = tmp_path / "map.npz"
    save_map(path, small_scene, xs, ys, lams, dist, pc.threshold)
    data = load_map(path)
    assert np.array_equal(data["distance"], dist)
    assert data["verdict"].shape == (2, 7, 5)
    render_map_png(tmp_path / "map.png", data)
    assert (tmp_path / "map.png").stat().st_size > 5000
    (tmp_path / "junk.npz").write_bytes(b"no")
    with pytest.raises(ValueError):
        load_map(tmp_path / "junk.npz")


def test_obstacle_distances():
    v = VoxelSet.from_points(np.array([[0.0, 0, 0], [0.1, 0, 0]]), 0.01)
    boxes = (Box("a", (0.3, -0.1, -0.1), (0.4, 0.1, 0.1)), Box("b", (-0.01, -1, -1), (0.01, 1, 1)))
    out = obstacle_distances(v, boxes)
    assert out[0]["distance"] == pytest.approx(0.2)
    assert out[1]["distance"] == 0.0


def test_paper_problem2_cases_with_shipped_layers():
    """Section 8, problem 2 (Fig. 13) with the precomputed coverings in assets/."""
    scene = load_scene()
    layers, problems = load_layers(scene, names=["tripod_area", "serial_area"])
    assert not problems, problems
    tri, ser = placement_areas(scene, layers)
    pc = PlacementChecker(scene, tri, ser)
    expect = {"safe": "safe", "possible": "possible", "intersect": "intersect"}
    for p in scene.poses:
        if p.expect in expect:
            r = pc.check(p.config.x_s, p.config.y_s, p.config.lam)
            assert r.verdict == p.expect, (p.name, r.distance / MM)
    assert abs(scene.pose.phi - 78 * DEG) < 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pruned_map_equals_full_scan(small_scene, seed):
    """The map's branch and bound over blocks of serial points returns exactly the full
    scan's Δ for every placement (near, touching, overlapping and far ones)."""
    rng = np.random.default_rng(10 + seed)
    d = small_scene.covering.delta
    tri = random_blob(rng, 800, np.array([0.0, 0.0, 0.2]), 0.12, d)
    ser = random_blob(rng, 400, np.array([0.25, 0.0, 0.15]), 0.12, d)
    pc = PlacementChecker(small_scene, tri, ser, margin=rng.uniform(0.05, 0.25))
    xs = np.linspace(-0.7, 0.7, 15)
    ys = np.linspace(-0.6, 0.6, 11)
    lams = rng.uniform(-np.pi, np.pi, 3)
    fast = pc.map(xs, ys, lams)
    full = pc.map(xs, ys, lams, prune=False)
    assert np.array_equal(fast, full)
    codes = classify_map(full, pc.threshold)
    assert (codes == 0).any() and np.isfinite(full).any() and np.isinf(full).any()  # mixed
