"""The paper's robots as robot kinds and the Cell: the same segments, pairs and verdicts as
the fused kernel of kinematics.interference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinematics import model as M
from kinematics.cell import IDENTITY, Cell, mount_pose
from kinematics.config import load_scene
from kinematics.interference import check_batch, link_segments
from kinematics.model import CellModel
from kinematics.params import MM, Box, TripodParams
from kinematics.robots import RobotKind
from kinematics.robots.planar_arm import PlanarArmRobot
from kinematics.robots.tripod import TripodRobot


def _scene():
    sc = load_scene()
    tp = dataclasses.replace(sc.tripod, base_offset_x=40 * MM, base_offset_y=-25 * MM)
    boxes = (Box("post", (0.3, 0.2, -0.6), (0.45, 0.35, 0.4)),
             Box("wall", (-1.0, 0.6, -0.6), (1.0, 0.7, 0.8)))  # fmt: skip
    return dataclasses.replace(sc, tripod=tp, obstacles=boxes)


def _random_q(cell, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([j.lower for j in cell.joints])
    hi = np.array([j.upper for j in cell.joints])
    return lo + (hi - lo) * rng.random((n, len(lo)))


def test_kinds_follow_the_protocol():
    assert isinstance(TripodRobot("t"), RobotKind)
    assert isinstance(PlanarArmRobot("a"), RobotKind)


def test_link_segments_equal_the_fused_kernels():
    sc = _scene()
    cell = Cell.from_scene(sc)
    q = _random_q(cell, 3000, 1)
    ref = link_segments(CellModel.from_scene(sc), q)
    tri, arm = cell.robots
    np.testing.assert_allclose(tri.link_segments(q[:, :4]), ref[:, : len(M.TRIPOD_LINKS)],
                               rtol=0, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(arm.link_segments(q[:, 4:]), ref[:, len(M.TRIPOD_LINKS) :],
                               rtol=0, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(cell.link_segments(q), ref, rtol=0, atol=1e-15)
    assert cell.joint_names[:4] == ("tripod.z", "tripod.psi", "tripod.theta", "tripod.phi")


def test_pair_table_equals_the_models():
    sc = _scene()
    cell = Cell.from_scene(sc)
    model = CellModel.from_scene(sc)

    def model_name(n):
        return n.split("/", 1)[1] if "/" in n else f"obstacle:{n}"

    got = {frozenset(map(model_name, cell.pairs.names(p))) for p in cell.pairs.checked}
    ref = {frozenset((model.body_names[a], model.body_names[b])) for a, b in model.pairs}
    assert got == ref
    excl = {frozenset(map(model_name, cell.pairs.names(e))) for e in cell.pairs.excluded}
    assert excl == {frozenset(e[:2]) for e in model.excluded_pairs()}


def test_verdicts_equal_the_fused_kernels():
    sc = _scene()
    cell = Cell.from_scene(sc)
    model = CellModel.from_scene(sc)
    q = _random_q(cell, 20000, 2)
    ours, ref = cell.check(q), check_batch(model, q)
    assert ours.collide.mean() not in (0.0, 1.0)
    np.testing.assert_array_equal(ours.collide, ref.collide)
    np.testing.assert_allclose(ours.clearance, ref.clearance, rtol=0, atol=1e-12)
    per_pair = cell.pair_clearances(q[:500])  # the pair-by-pair slow path
    np.testing.assert_allclose(per_pair.min(axis=1), ours.clearance[:500], rtol=0, atol=1e-12)


def test_a_common_mount_moves_nothing_relative():
    sc = load_scene()  # no obstacles: a rigid motion of both robots keeps every distance
    base = Cell.from_scene(sc)
    m = mount_pose((0.3, -1.2, 0.5), (0.2, -0.4, 1.1))
    moved = Cell(base.robots, (m, m))
    q = _random_q(base, 2000, 3)
    np.testing.assert_allclose(moved.check(q).clearance, base.check(q).clearance, atol=1e-12)
    segs = moved.link_segments(q)
    ref = base.link_segments(q) @ m[:, :3].T + m[:, 3]
    np.testing.assert_allclose(segs, ref, atol=1e-14)


def test_tripod_ranges_are_its_joints():
    p = TripodParams(z_range=(0.1, 0.5))
    j = TripodRobot("t", p).joints
    assert [x.name for x in j] == ["z", "psi", "theta", "phi"]
    assert (j[0].lower, j[0].upper) == (0.1, 0.5)
    with pytest.raises(ValueError, match="expected shape"):
        TripodRobot("t").link_segments(np.zeros((2, 3)))
    assert Cell(Cell.from_scene(load_scene()).robots, (IDENTITY, IDENTITY)).dof == 10
