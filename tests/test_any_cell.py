"""viewer for any cell (viewer/any_cell.py): sliders per joint with the scene's ranges, named
poses (re-selecting re-applies), colliding links red exactly as Cell.check /
pair_clearances say, the clearance line, --once and bad input on the command line."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics.params import DEG, MM
from kinematics.scene_file import load_cell
from viewer import palette
from viewer.any_cell import AnyCellView
from viewer.gui import CUSTOM

SCENES = ("assets/scenes/tripod_ur5.toml", "assets/scenes/two_pandas.toml")


@pytest.fixture(scope="module", params=SCENES, ids=["tripod_ur5", "two_pandas"])
def view(request):
    v = AnyCellView(request.param, port=0, urdf_meshes=False)
    yield v
    v.close()


def test_a_slider_per_joint_with_unit_and_range(view):
    cell = view.cell
    assert len(view.gui.sliders) == cell.dof
    for j, s in zip(cell.joints, view.gui.sliders):
        robot, _, name = j.name.partition(".")
        unit, f = ("°", DEG) if j.unit == "rad" else ("mm", MM)
        assert s.label == f"{robot}: {name} [{unit}]"
        assert s.min == pytest.approx(j.lower / f, abs=1e-6)
        assert s.max == pytest.approx(j.upper / f, abs=1e-6)
    assert list(view.gui.folders) == [r.name for r in cell.robots]


def independent_red(view, q) -> set[str]:
    """Bodies of the pairs whose clearance (pair by pair) is <= 0, named by the pair table."""
    cell = view.cell
    clear = cell.pair_clearances(q[None])[0]
    names = [n.split(" -- ") for n in cell.pair_names]
    obstacles = {b.name for b in cell.obstacles}
    return {
        f"obstacle:{b}" if b in obstacles else b
        for k in np.flatnonzero(clear <= 0)
        for b in names[k]
    }


def colliding_pose(view):
    return next(p for p in view.cf.poses if p.expect == "links")


def test_colliding_pose_marks_exactly_the_colliding_links_red(view):
    pose = colliding_pose(view)
    s = view.set_named_pose(pose.name)
    res = view.cell.check(pose.q[None])
    assert s.collides and bool(res.collide[0])
    assert s.min_clearance == pytest.approx(float(res.clearance[0]))
    assert s.min_pair == view.cell.pair_names[int(res.min_pair[0])]
    assert set(s.red) == independent_red(view, pose.q) != set()
    for name, h in zip(view.link_names, view.links):
        want = palette.COLLIDING if name in s.red else view.link_colors[view.link_names.index(name)]
        assert tuple(h.color) == tuple(want), name
    for name, h in view.boxes.items():
        assert (tuple(h.color) == palette.COLLIDING) == (name in s.red)
    # the clearance line joins the closest pair's points: their distance - radii = clearance
    a, b = s.closest
    assert np.allclose(view.clearance_line.position, a)
    assert view.clearance_line.scale[2] == pytest.approx(max(np.linalg.norm(b - a), 1e-6))


def test_free_pose_nothing_red(view):
    pose = next(p for p in view.cf.poses if p.expect == "free")
    s = view.set_named_pose(pose.name)
    assert not s.collides and s.red == ()
    assert all(tuple(h.color) != palette.COLLIDING for h in view.links)
    assert not bool(view.cell.check(pose.q[None]).collide[0])
    assert s.min_clearance == pytest.approx(float(view.cell.pair_clearances(pose.q[None]).min()))


def test_sliders_follow_and_reselecting_a_pose_re_applies_it(view):
    pose = colliding_pose(view)
    view.gui.poses.value = pose.name  # fires the dropdown callback
    assert np.array_equal(view.q, pose.q) and view.gui.poses.value == pose.name
    k = next(i for i, j in enumerate(view.cell.joints) if j.unit == "rad")
    s = view.gui.sliders[k]
    s.value = s.value + 1.0 if s.value + 1.0 <= s.max else s.value - 1.0
    assert view.gui.poses.value == CUSTOM
    assert view.q[k] == pytest.approx(s.value * DEG) and not np.array_equal(view.q, pose.q)
    assert view.last is not None and np.array_equal(view.last.q, view.q)
    view.gui.poses.value = pose.name  # the same pose again
    assert np.array_equal(view.q, pose.q) and view.gui.poses.value == pose.name
    assert s.value == pytest.approx(round(pose.q[k] / DEG, 6))
    view.gui.poses.value = CUSTOM  # by hand: goes nowhere, the real name shows again
    assert view.gui.poses.value == pose.name and np.array_equal(view.q, pose.q)


def test_once_summary_and_bad_input(tmp_path, capsys):
    from commands.cli import main

    assert (
        main(["view", SCENES[1], "--once", "--port", "0", "--pose", "both reach to the middle"])
        == 0
    )
    out = capsys.readouterr().out
    cf = load_cell(SCENES[1])
    q = cf.pose_named("both reach to the middle").q
    n = int((cf.cell.pair_clearances(q[None])[0] <= 0).sum())
    assert f"colliding pairs ({n}):" in out and "URDF visual meshes: panda_left, panda_right" in out
    bad = tmp_path / "bad.toml"
    bad.write_text('schema_version = 2\nname = "x"\n[[robots]]\nname = "a"\nkind = "nope"\n')
    assert main(["view", str(bad), "--once", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "kind" in err and "Traceback" not in err
