"""Scene schema 2: the paper's scene in schema 2 equals the schema-1 file, other cells load
to a Cell, shipped URDF scenes' named poses give their expected outcome."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import tomllib

from kinematics.cell import Cell
from kinematics.config import ASSETS, DEFAULT_SCENE, load_scene
from kinematics.params import ConfigError
from kinematics.scene_file import PAPER_CELL_ONLY, cell_from_dict, load_cell, to_schema1
from tests.urdf_fixtures import needs_robots

SCHEMA1 = Path(__file__).parent / "data" / "paper_schema1.toml"
SCENES = ASSETS / "scenes"


def test_paper_schema2_equals_schema1():
    new, old = load_scene(DEFAULT_SCENE), load_scene(SCHEMA1)
    assert new == old
    assert new.geometry_hash() == old.geometry_hash()
    assert tomllib.loads(DEFAULT_SCENE.read_text())["schema_version"] == 2


def test_shipped_layers_accept_the_schema2_scene():
    from coverings.store import load_layers

    layers, problems = load_layers(load_scene())
    assert layers and not problems, problems


def test_paper_cell_file_matches_the_scene():
    sc = load_scene()
    for path in (DEFAULT_SCENE, SCHEMA1):
        cf = load_cell(path)
        assert cf.scene == sc
        np.testing.assert_array_equal(cf.pose, sc.pose.as_array())
        assert [p.name for p in cf.poses] == [p.name for p in sc.poses]
        for p, ref in zip(cf.poses, sc.poses):
            np.testing.assert_array_equal(p.q, ref.config.as_array())
            assert p.expect == ref.expect
        ref_cell = Cell.from_scene(sc)
        q = np.stack([p.q for p in cf.poses])
        np.testing.assert_array_equal(cf.cell.check(q).clearance, ref_cell.check(q).clearance)
        assert cf.cell.joint_names == ref_cell.joint_names


def test_schema1_file_logs_one_info_line(caplog, tmp_path):
    path = tmp_path / "old.toml"
    path.write_text(SCHEMA1.read_text())
    with caplog.at_level(logging.INFO):
        load_cell(path)
        load_scene(path)
    lines = [r for r in caplog.records if "schema 1" in r.getMessage()]
    assert len(lines) == 1 and lines[0].levelno == logging.INFO


def test_to_schema1_round_trip():
    data = tomllib.loads(DEFAULT_SCENE.read_text())
    old = tomllib.loads(SCHEMA1.read_text())
    assert to_schema1(data)["placement"] == old["placement"]
    assert to_schema1(data)["pose"] == old["pose"]


def _two_tripods() -> dict:
    """A cell of the paper's kinds that is not the paper's cell: a second tripod, mounted."""
    data = tomllib.loads(DEFAULT_SCENE.read_text())
    second = dict(data["robots"][0], name="tripod2",
                  mount={"position_mm": [1500, 0, 0], "rpy_deg": [0, 0, 180]})  # fmt: skip
    data["robots"].insert(1, second)
    data["pose"]["tripod2"] = {"z_mm": 450, "phi_deg": 10}
    return data


def test_other_cell_loads_as_cell_and_is_refused_as_scene():
    data = _two_tripods()
    cf = cell_from_dict(data, source="two.toml")
    assert cf.scene is None
    assert cf.cell.dof == 14
    assert cf.cell.joint_names[4:8] == tuple(f"tripod2.{j}" for j in ("z", "psi", "theta", "phi"))
    assert cf.pose[4] == pytest.approx(0.45)
    # the second tripod is the first one moved by its mount
    q = np.tile(cf.pose, (3, 1))
    q[:, 4:8] = q[:, 0:4]
    segs = cf.cell.link_segments(q)
    m = cf.cell.mounts[1]
    np.testing.assert_allclose(segs[:, 10:20], segs[:, 0:10] @ m[:, :3].T + m[:, 3], atol=1e-12)
    from kinematics.config import scene_from_dict

    with pytest.raises(ConfigError, match="works on the paper's cell only") as e:
        scene_from_dict(data, source="two.toml")
    assert "'tripod2' (tripod)" in str(e.value) and PAPER_CELL_ONLY in str(e.value)


def test_a_mounted_arm_is_not_the_papers_cell():
    data = tomllib.loads(DEFAULT_SCENE.read_text())
    data["robots"][1]["mount"] = {"position_mm": [0, 0, 10]}
    assert cell_from_dict(data, source="m.toml").scene is None


def test_pose_outside_a_joint_range():
    data = _two_tripods()
    data["poses"][0]["tripod2"] = {"z_mm": 900}
    with pytest.raises(ConfigError, match=r"poses\[0\].*tripod2.z_mm = 900 mm: outside"):
        cell_from_dict(data, source="two.toml")
    assert cell_from_dict(data, source="two.toml", range_check=False).poses[0].q[4] == 0.9


@needs_robots
@pytest.mark.parametrize("scene", ["tripod_ur5", "two_pandas"])
def test_shipped_urdf_scenes_named_poses(scene):
    cf = load_cell(SCENES / f"{scene}.toml")
    assert cf.scene is None
    expects = {p.expect for p in cf.poses}
    assert {"links", "free"} <= expects
    q = np.stack([p.q for p in cf.poses])
    res = cf.cell.check(q)
    slow = cf.cell.pair_clearances(q)
    for p, hit, clear, per_pair in zip(cf.poses, res.collide, res.clearance, slow):
        assert hit == (p.expect == "links"), p.name
        assert abs(clear) > 1e-3, p.name  # the verdicts are not borderline
        assert per_pair.min() == pytest.approx(clear, abs=1e-12)
    with pytest.raises(ConfigError, match="paper's cell only"):
        load_scene(SCENES / f"{scene}.toml")
