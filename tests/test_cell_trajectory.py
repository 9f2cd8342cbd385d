"""kinematics.cell_trajectory, kinematics.cell_planner and ``multirobot trajectory`` on any
cell: files over all robots' joints, bad input (exit 2 naming key, unit and range), the
certified check against an independent dense sampler, the planner's paths re-checked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from commands.cli import main
from kinematics.cell_planner import CellEdgeChecker, plan_cell
from kinematics.cell_trajectory import (
    check_cell_trajectory,
    load_cell_trajectory,
    save_cell_trajectory,
)
from kinematics.config import load_scene
from kinematics.params import DEG, ConfigError
from kinematics.scene_file import load_cell
from kinematics.trajectory import Trajectory, load_trajectory
from kinematics.trajectory_check import check_trajectory

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "assets" / "scenes"
UR5 = str(SCENES / "tripod_ur5.toml")
PANDAS = str(SCENES / "two_pandas.toml")
REACH = str(ROOT / "assets" / "trajectories" / "tripod_ur5_reach.toml")


@pytest.fixture(scope="module")
def ur5():
    return load_cell(UR5)


@pytest.fixture(scope="module")
def pandas():
    return load_cell(PANDAS)


def _write(tmp_path, text: str, name: str = "t.toml") -> str:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


def _dense_min(cf, traj: Trajectory, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(traj.times[0], traj.times[-1], n)
    return t, cf.cell.check(traj.at(t)).clearance


def test_shipped_reach_collides_where_the_dense_sampler_says(ur5):
    traj = load_cell_trajectory(REACH, ur5)
    assert traj.q.shape == (3, ur5.cell.dof)
    assert set(traj.columns) == {"tripod.phi", "ur5.shoulder_lift_joint", "ur5.elbow_joint"}
    rep = check_cell_trajectory(ur5, traj)
    t, c = _dense_min(ur5, traj)
    fc = rep.first_collision
    assert fc is not None and fc.free_until is not None
    # the dense sampler: free before the certified-free stretch ends, colliding at fc.first
    assert (c[t <= fc.free_until] > 0).all()
    assert ur5.cell.check(traj.at([fc.first])).collide[0]
    assert fc.first - fc.free_until <= 1e-3
    assert rep.lower_bound <= c.min() + 1e-9


def test_free_motion_is_proven_and_the_bound_holds(ur5, tmp_path):
    path = _write(
        tmp_path,
        """schema_version = 2
interpolation = "pchip"
[[waypoints]]
t_s = 0
ur5.shoulder_pan_joint_deg = 0
tripod.z_mm = 500
[[waypoints]]
t_s = 1
ur5.shoulder_pan_joint_deg = 45
tripod.z_mm = 450
[[waypoints]]
t_s = 3
ur5.shoulder_pan_joint_deg = 90
tripod.z_mm = 400
""",
    )
    traj = load_cell_trajectory(path, ur5)
    rep = check_cell_trajectory(ur5, traj)
    assert rep.proven_free and not rep.collisions
    _, c = _dense_min(ur5, traj, 20000)
    assert c.min() > 0
    assert 0 < rep.lower_bound <= c.min() + 1e-9


def test_save_load_round_trip(ur5, tmp_path):
    traj = load_cell_trajectory(REACH, ur5)
    for suffix in (".toml", ".csv"):
        p = save_cell_trajectory(ur5, traj, tmp_path / f"r{suffix}", comment="round trip")
        back = load_cell_trajectory(p, ur5)
        np.testing.assert_allclose(back.q, traj.q, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(back.times, traj.times)
        assert back.interpolation == traj.interpolation


BAD = [
    ("nobody.z_mm = 1", "no robot named 'nobody'"),
    ("ur5.knee_deg = 1", "unknown joint of ur5"),
    ("ur5.elbow_joint_deg = 200", "ur5.elbow_joint_deg = 200 deg outside the allowed range "
     "[-160, 160] deg"),
    ("tripod.z_mm = 800", "tripod.z_mm = 800 mm outside the allowed range [0, 700] mm"),
    ("ur5.elbow_joint_deg = nan", "ur5.elbow_joint_deg = nan: must be a finite number"),
    ("ur5.elbow_joint_deg = \"x\"", "expected a number"),
]  # fmt: skip


@pytest.mark.parametrize(("line", "message"), BAD)
def test_bad_toml_exits_2_naming_the_key(tmp_path, capsys, line, message):
    key = line.partition(" = ")[0]
    path = _write(tmp_path, f"schema_version = 2\n[[waypoints]]\nt_s = 0\n{key} = 0\n"
                  f"[[waypoints]]\nt_s = 1\n{line}\n")  # fmt: skip
    assert main(["trajectory", "check", path, "--scene", UR5, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "waypoints[" in err


def test_bad_csv_exits_2(tmp_path, capsys):
    ok = "t_s,ur5.elbow_joint_deg\n0,0\n1,10\n"
    assert main(["trajectory", "check", _write(tmp_path, ok, "a.csv"), "--scene", UR5,
                 "--quiet"]) == 0  # fmt: skip
    nan = "t_s,ur5.elbow_joint_deg\n0,0\n1,nan\n"
    assert main(["trajectory", "check", _write(tmp_path, nan, "b.csv"), "--scene", UR5]) == 2
    assert "line 3: ur5.elbow_joint_deg = nan: must be a finite number" in capsys.readouterr().err
    unknown = "t_s,ur5.elbow_deg\n0,0\n1,1\n"
    assert main(["trajectory", "check", _write(tmp_path, unknown, "c.csv"), "--scene", UR5]) == 2
    assert "unknown joint of ur5 (keys: ur5.shoulder_pan_joint_deg" in capsys.readouterr().err


def test_schema1_file_on_another_cell_is_refused(tmp_path, capsys):
    path = ROOT / "assets" / "trajectories" / "free_motion.toml"
    assert main(["trajectory", "check", str(path), "--scene", UR5]) == 2
    assert "schema 2" in capsys.readouterr().err


def test_cli_check_json(capsys):
    assert main(["trajectory", "check", REACH, "--scene", UR5, "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["scene"] == "tripod_ur5" and d["collides"] and d["tripod_limits_ok"]
    assert "ur5/forearm_link" in " ".join(d["first_collision"]["pairs"])


def test_paper_cell_through_the_cell_path_agrees_with_the_paper_path():
    """The paper's cell as a generic Cell (per-kind weights, pair_clearances) gives the same
    verdict and first collision (to the floor) as the paper's own check."""
    scene = load_scene(SCENES / "paper.toml")
    cf = load_cell(SCENES / "paper.toml")
    for name in ("through_fig12a.toml", "free_motion.toml"):
        traj = load_trajectory(ROOT / "assets" / "trajectories" / name, scene)
        a = check_trajectory(scene, traj)
        b = check_cell_trajectory(cf, traj)
        assert bool(a.collisions) == bool(b.collisions)
        assert a.proven_free == b.proven_free
        assert a.min_clearance == pytest.approx(b.min_clearance, abs=1e-9)
        if a.first_collision:
            assert b.first_collision.first == pytest.approx(a.first_collision.first, abs=1e-3)


def test_cell_planner_finds_a_certified_path(ur5, tmp_path):
    start = ur5.pose_named("UR5 upright, tripod level").q
    goal = start.copy()
    goal[4:7] = np.array([-27, -68, 153]) * DEG
    checker = CellEdgeChecker.for_cell(ur5)
    assert not checker.edges_ok(start[None], goal[None])[0][0]  # straight motion collides
    res = plan_cell(ur5, start, goal, nodes=60, max_nodes=480, margin=0.02, shortcut_rounds=2)
    assert res is not None and not res.straight_free
    np.testing.assert_array_equal(res.path[0], start)
    np.testing.assert_array_equal(res.path[-1], goal)
    p = save_cell_trajectory(ur5, res.trajectory, tmp_path / "plan.toml")
    traj = load_cell_trajectory(p, ur5)
    rep = check_cell_trajectory(ur5, traj, safety=0.0)
    assert rep.proven_free and not rep.limit_violations
    _, c = _dense_min(ur5, traj, 20000)
    assert c.min() > 0


def test_planner_bad_end_pose(ur5):
    start = ur5.pose_named("UR5 upright, tripod level").q
    bad = ur5.pose_named("UR5 reaches into the tripod").q
    with pytest.raises(ConfigError, match="goal pose is not free"):
        plan_cell(ur5, start, bad)


def test_cli_plan_bad_key_and_range(capsys, tmp_path):
    out = str(tmp_path / "p.toml")
    base = ["trajectory", "plan", "--scene", UR5, "--out", out]
    assert main([*base, "--goal", "ur5.elbow_joint_deg=170"]) == 2
    assert "--goal ur5.elbow_joint_deg = 170 deg: outside the joint's range [-160, 160] deg" in (
        capsys.readouterr().err
    )
    assert main([*base, "--goal", "ur5.knee_deg=1"]) == 2
    assert "expected KEY=VALUE with KEY one of" in capsys.readouterr().err


def test_two_pandas_trajectory(pandas, tmp_path):
    """A motion of both Pandas towards each other: the certificate's free stretches are free
    under the dense sampler, its collisions are real."""
    keys = [pandas.joint_key(k) for k in range(pandas.cell.dof)]
    assert "panda_left.panda_joint1_deg" in keys and "panda_right.panda_finger_joint1_mm" in keys
    pose = pandas.pose_named("both reach to the middle").q
    traj = Trajectory(np.array([0.0, 2.0]), np.stack([pandas.pose, pose]), "linear", "meet",
                      tuple(j.name for j in pandas.cell.joints))  # fmt: skip
    p = save_cell_trajectory(pandas, traj, tmp_path / "meet.csv")
    rep = check_cell_trajectory(pandas, load_cell_trajectory(p, pandas))
    t, c = _dense_min(pandas, traj)
    assert rep.collisions and rep.first_collision is not None
    assert (c[t <= rep.first_collision.free_until] > 0).all()
    assert main(["trajectory", "check", str(p), "--scene", PANDAS, "--quiet"]) == 1


def test_cli_view_once(capsys):
    assert main(["trajectory", "view", REACH, "--scene", UR5, "--once", "--port", "0"]) == 0
    out = capsys.readouterr().out
    assert "COLLISION at t =" in out and "pose at t = 1.46" in out


def test_player_poses_the_cell_at_the_slider_time(ur5):
    from viewer.any_cell import AnyCellView
    from viewer.any_cell_player import CellPlayer

    rep = check_cell_trajectory(ur5, load_cell_trajectory(REACH, ur5))
    view = AnyCellView(ur5, port=0, urdf_meshes=False)
    player = CellPlayer(view, rep)
    try:
        s = player.seek(0.5)
        np.testing.assert_array_equal(view.q, rep.trajectory.at([0.5])[0])
        assert not s.collides and player.slider.value == 0.5
        s = player.seek_first_collision()
        assert s.collides and player.t == rep.first_collision.first
        assert player.seek(99.0) is not None and player.t == rep.trajectory.times[-1]
        player.toggle()  # at the end: restarts from the beginning
        assert player.t == rep.trajectory.times[0]
        player.toggle()
    finally:
        player.close()
        view.close()


def test_tripod_limits_of_a_tripod_robot_are_reported(ur5, tmp_path):
    """The tripod of tripod_ur5 rises beyond its legs' reach: the limit interval starts where
    the legs' lengths (tripod_limits at dense samples) first break a limit."""
    from kinematics.limits import tripod_limits

    path = _write(tmp_path, "schema_version = 2\n[[waypoints]]\nt_s = 0\ntripod.z_mm = 500\n"
                  "[[waypoints]]\nt_s = 1\ntripod.z_mm = 700\n")  # fmt: skip
    traj = load_cell_trajectory(path, ur5)
    rep = check_cell_trajectory(ur5, traj)
    assert rep.limit_violations
    v = rep.limit_violations[0]
    assert v.detail and all(d.startswith("tripod: ") for d in v.detail)
    t = np.linspace(0, 1, 20001)
    ok = tripod_limits(ur5.cell.robots[0].params, traj.at(t)[:, :4]).ok
    first_bad = t[np.argmax(~ok)]
    assert abs(v.t0 - first_bad) <= 1e-4
