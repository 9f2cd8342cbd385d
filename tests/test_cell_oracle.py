"""The Cell's verdicts (Cell.check: kinematics.cell_kernel) against coal on random poses of every
shipped scene (10⁴ each; bench/cell_oracle.py runs 10⁶)."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics.config import ASSETS
from kinematics.scene_file import load_cell
from tests.coal_oracle import coal_verdicts, random_poses, sphere_prune
from tests.urdf_fixtures import have_robots

TOL = 1e-12  # [m] = 1e-9 mm: verdicts may differ only for clearances within ±TOL
SCENES = ["paper", "tripod_ur5", "two_pandas"]


def _cell(scene):
    if scene != "paper" and not have_robots():
        pytest.skip('example-robot-data missing: pip install -e ".[robots]"')
    return load_cell(ASSETS / "scenes" / f"{scene}.toml").cell


@pytest.mark.parametrize("scene", SCENES)
def test_verdicts_agree_with_coal(scene):
    pytest.importorskip("coal", reason='coal (pip install -e ".[bench]") is the oracle')
    cell = _cell(scene)
    q = random_poses(cell, 10_000, seed=15)
    ours = cell.check(q)
    theirs, _ = coal_verdicts(cell, q)
    assert 0.05 < ours.collide.mean() < 0.95  # both verdicts occur
    bad = (ours.collide != theirs) & (np.abs(ours.clearance) > TOL)
    assert not bad.any(), np.flatnonzero(bad)[:10]


@pytest.mark.parametrize("scene", SCENES)
def test_clearances_agree_with_coal_distances(scene):
    pytest.importorskip("coal", reason='coal (pip install -e ".[bench]") is the oracle')
    cell = _cell(scene)
    q = random_poses(cell, 300, seed=16)
    ours = cell.check(q)
    hit, dmin = coal_verdicts(cell, q, distances=True)
    np.testing.assert_array_equal(hit, ours.collide)
    free = ~ours.collide
    assert free.any()
    np.testing.assert_allclose(dmin[free], ours.clearance[free], rtol=0, atol=1e-9)


def test_sphere_prune_is_a_bound():
    cell = _cell("paper")
    q = random_poses(cell, 2000, seed=17)
    maybe = sphere_prune(cell, cell.link_segments(q), cell.box_poses(q))
    per_pair = cell.pair_clearances(q)
    assert not (per_pair[~maybe] <= 0).any()
    assert 0.05 < maybe.mean() < 0.95
