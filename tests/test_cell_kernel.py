"""The fused any-cell kernel (kinematics.cell_kernel, behind Cell.check / pair_clearances /
closest_points) against the slow per-pose reference tests/naive_cell.py on random poses of
every shipped scene and hypothesis cases, and against the paper's fused kernel
(check_batch) on the paper cell."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.cell import Cell, mount_pose
from kinematics.config import ASSETS, load_scene
from kinematics.interference import check_batch, mask_bits
from kinematics.model import CellModel
from kinematics.params import Box
from kinematics.scene_file import load_cell
from tests.coal_oracle import random_poses
from tests.naive_cell import pair_clearances_one
from tests.urdf_fixtures import have_robots, random_chains

SCENES = sorted(p.stem for p in (ASSETS / "scenes").glob("*.toml"))
TOL = 1e-9  # [m] kernel vs numpy reference (different rounding of the same geometry)


def _cell(scene) -> Cell:
    if scene != "paper" and not have_robots():
        pytest.skip('example-robot-data missing: pip install -e ".[robots]"')
    return load_cell(ASSETS / "scenes" / f"{scene}.toml").cell


def _mask_pairs(res, i) -> set[int]:
    return set(mask_bits(res.mask[i]))


def _agrees_with_reference(cell: Cell, q: np.ndarray) -> None:
    res = cell.check(q)
    per_pair = cell.pair_clearances(q)
    closest = cell.closest_points(q)
    r = cell.radii
    n_cap = len(cell._pair_arrays()[0])
    for i in range(q.shape[0]):
        ref = pair_clearances_one(cell, q[i])
        np.testing.assert_allclose(per_pair[i], ref, rtol=0, atol=TOL)
        assert res.clearance[i] == pytest.approx(ref.min(), abs=TOL)
        # the reported pair attains the minimum; the mask holds exactly the colliding pairs
        assert ref[res.min_pair[i]] == pytest.approx(ref.min(), abs=TOL)
        sure = {p for p in range(len(ref)) if abs(ref[p]) > TOL}  # outside the rounding band
        assert _mask_pairs(res, i) & sure == {p for p in sure if ref[p] <= 0}
        if len(sure) == len(ref):
            assert bool(res.collide[i]) == bool((ref <= 0).any())
        # closest points: their distance minus the radii is the clearance
        gap = np.linalg.norm(closest[i, :, 0] - closest[i, :, 1], axis=1)
        cap, box = cell._pair_arrays()
        a, b = cap.T
        rad = np.concatenate([r[a] + r[b], r[box[:, 0]]])
        ok = per_pair[i] > 0  # inside a box the distance is 0, not the clearance
        np.testing.assert_allclose((gap - rad)[ok], per_pair[i][ok], rtol=0, atol=1e-12)
        assert n_cap == len(a)


@pytest.mark.parametrize("scene", SCENES)
def test_random_poses_agree_with_the_slow_reference(scene):
    cell = _cell(scene)
    q = random_poses(cell, 150, seed=151)
    res = cell.check(q)
    assert res.collide.any() and not res.collide.all()
    _agrees_with_reference(cell, q)


@pytest.mark.parametrize("scene", SCENES)
def test_batches_equal_single_poses_and_the_detail_kernel(scene):
    cell = _cell(scene)
    q = random_poses(cell, 1000, seed=152)  # 15 full chunks and a short one
    res = cell.check(q)
    per_pair = cell.pair_clearances(q)
    np.testing.assert_allclose(res.clearance, per_pair.min(axis=1), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.collide, (per_pair <= 0).any(axis=1))
    one = cell.check(q[7:8])
    assert one.clearance[0] == res.clearance[7] and one.min_pair[0] == res.min_pair[7]
    np.testing.assert_allclose(cell.link_segments(q[:50]), _segments(cell, q[:50]), atol=1e-12)


def _segments(cell: Cell, q):
    from kinematics.cell_kernel import pair_details

    return pair_details(cell._kernel_data, q)[0]


def test_paper_cell_equals_check_batch():
    sc = load_scene()
    cell = Cell.from_scene(sc)
    model = CellModel.from_scene(sc)
    q = random_poses(cell, 20_000, seed=153)
    ours, ref = cell.check(q), check_batch(model, q)
    assert ours.collide.mean() not in (0.0, 1.0)
    np.testing.assert_array_equal(ours.collide, ref.collide)
    np.testing.assert_allclose(ours.clearance, ref.clearance, rtol=0, atol=1e-12)
    # the colliding pairs by name (the model orders its pairs otherwise)
    for i in range(2000):
        ours_set = {cell.pair_names[p] for p in mask_bits(ours.mask[i])}
        ref_set = {_model_pair(model, p) for p in ref.colliding_pairs(i)}
        assert {_short(n) for n in ours_set} == ref_set


def _short(name: str) -> frozenset[str]:
    return frozenset(
        ("obstacle:" + n if "/" not in n else n.split("/", 1)[1]) for n in name.split(" -- ")
    )


def _model_pair(model, p) -> frozenset[str]:
    a, b = model.pairs[p]
    return frozenset((model.body_names[a], model.body_names[b]))


def test_nonfinite_and_wrong_shape_are_refused():
    cell = Cell.from_scene(load_scene())
    q = random_poses(cell, 200, seed=154)
    q[130, 5] = np.nan
    with pytest.raises(ValueError, match=r"row 130, joint 'arm\.theta2'"):
        cell.check(q)
    with pytest.raises(ValueError, match="expected shape"):
        cell.check(q[:, :9])


@pytest.mark.parametrize("rot", [np.eye(3) * (1 + 4e-6), np.diag([1.0, 1.0, -1.0]),
                                 np.eye(3) + 1e-9 * np.ones((3, 3))])  # fmt: skip
def test_a_mount_that_is_not_a_rotation_is_refused(rot):
    """Scaled, sheared or mirrored mounts are refused (the pair loop's bounds assume
    rotations; a 4e-6 scale once passed a relative tolerance)."""
    from kinematics.params import ConfigError

    base = Cell.from_scene(load_scene())
    m = np.hstack([rot, np.zeros((3, 1))])
    with pytest.raises(ConfigError, match=r"mount: not a rotation"):
        Cell(base.robots, (base.mounts[0], m))
    Cell(base.robots, (base.mounts[0], mount_pose((0.1, 0.2, 0.3), (1.0, -2.0, 3.0))))


@settings(max_examples=25, deadline=None)
@given(
    pos=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    rpy=st.tuples(*[st.floats(-3.2, 3.2)] * 3),
    seed=st.integers(0, 2**31),
    obstacle=st.booleans(),
)
def test_any_mounts_and_obstacles_agree_with_the_slow_reference(pos, rpy, seed, obstacle):
    base = Cell.from_scene(load_scene())
    tripod, arm = base.robots
    obstacles = (Box("crate", (-0.2, 0.1, -0.1), (0.3, 0.5, 0.4)),) if obstacle else ()
    cell = Cell((tripod, arm), (mount_pose((0.1, -0.2, 0.05), (0.3, 0.0, -0.7)),
                                mount_pose(pos, rpy)), obstacles)  # fmt: skip
    _agrees_with_reference(cell, random_poses(cell, 3, seed))


@pytest.mark.skipif(not have_robots(), reason="example-robot-data missing")
@settings(max_examples=10, deadline=None)
@given(pos=st.tuples(*[st.floats(-0.8, 0.8)] * 3), yaw=st.floats(-3.2, 3.2),
       seed=st.integers(0, 2**31))  # fmt: skip
def test_urdf_mounts_agree_with_the_slow_reference(pos, yaw, seed):
    cf = load_cell(ASSETS / "scenes" / "tripod_ur5.toml").cell
    cell = Cell(cf.robots, (cf.mounts[0], mount_pose(pos, (0.2, -0.1, yaw))), cf.obstacles,
                cf.allowed_pairs)  # fmt: skip
    _agrees_with_reference(cell, random_poses(cell, 3, seed))


@pytest.mark.parametrize("scene", SCENES)
def test_the_pair_plan_changes_no_result(scene):
    """The cell's pair plan (lead pairs, ball-bound tests) only prunes: bit-identical to
    computing every pair, on random poses and on named poses."""
    import dataclasses

    from kinematics.capsule_kernel import PLAN_ALWAYS, PLAN_LEAD, PLAN_TEST
    from kinematics.cell_kernel import check_cell

    cell = _cell(scene)
    data = cell._kernel_data
    assert (data.plan == PLAN_LEAD).any() and (data.plan == PLAN_TEST).any()
    every = dataclasses.replace(data, plan=np.full_like(data.plan, PLAN_ALWAYS))
    q = random_poses(cell, 5000, seed=154)
    a, b = check_cell(data, q), check_cell(every, q)
    for got, ref in ((a.collide, b.collide), (a.clearance, b.clearance),
                     (a.min_pair, b.min_pair), (a.mask, b.mask)):  # fmt: skip
        np.testing.assert_array_equal(got, ref)


@settings(max_examples=40, deadline=None)
@given(chain=random_chains(), pos=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
       rpy=st.tuples(*[st.floats(-3.2, 3.2)] * 3), seed=st.integers(0, 2**31))  # fmt: skip
def test_reduced_urdf_tables_give_the_chains_segments(chain, pos, rpy, seed):
    """The kernel runs the reduced tables (fixed joints merged, axes turned to z): its
    segments equal the chain's own FK, mounted, beside the paper's tripod."""
    tripod = Cell.from_scene(load_scene()).robots[0]
    cell = Cell((tripod, chain), (mount_pose((0.1, -0.2, 0.05), (0.3, 0.0, -0.7)),
                                  mount_pose(pos, rpy)))  # fmt: skip
    q = random_poses(cell, 300, seed)
    np.testing.assert_allclose(_segments(cell, q), cell.link_segments(q), rtol=0, atol=1e-12)
    res, per_pair = cell.check(q), cell.pair_clearances(q)
    np.testing.assert_allclose(res.clearance, per_pair.min(axis=1), rtol=0, atol=1e-12)


@pytest.mark.parametrize("scene", ["tripod_ur5", "two_pandas"])
def test_urdf_scenes_segments_on_many_poses(scene):
    cell = _cell(scene)
    q = random_poses(cell, 10_000, seed=155)
    np.testing.assert_allclose(_segments(cell, q), cell.link_segments(q), rtol=0, atol=1e-12)
