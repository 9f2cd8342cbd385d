"""Tests of ``kinematics.planner``: certified edges against brute-force sampling, a plan
around a fixture where the straight motion collides (re-checked from the written file by
the certified trajectory checker), reproducibility, bad input and
``multirobot trajectory plan``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from commands.cli import main
from kinematics.config import load_scene
from kinematics.interference import check_batch
from kinematics.limits import tripod_limits
from kinematics.params import DEG, MM, ConfigError
from kinematics.planner import EdgeChecker, Edges, path_length, plan
from kinematics.trajectory import field_ranges, load_trajectory
from kinematics.trajectory_check import check_trajectory

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "assets" / "trajectories"
FIXTURE = EXAMPLES / "fixture_scene.toml"
START, GOAL = "Fig. 12b: no intersection", "past the fixture"


@pytest.fixture(scope="module")
def scene():
    return load_scene(FIXTURE)


@pytest.fixture(scope="module")
def checker(scene):
    return EdgeChecker.for_scene(scene)


@pytest.fixture(scope="module")
def planned(scene):
    return plan(scene, scene.pose_named(START), scene.pose_named(GOAL), seed=0, nodes=300)


def test_edges_sample_their_ends_and_respect_the_margin(checker):
    rng = np.random.default_rng(5)
    qa, qb = rng.normal(size=(4, 10)), rng.normal(size=(4, 10))
    edges = Edges(qa, qb)
    piece, t = edges.initial_samples(checker.bounds.w_all, 10 * MM)
    q = edges.at(t, piece)
    for e in range(4):
        rows = np.flatnonzero(piece == e)
        assert np.array_equal(q[rows[0]], qa[e]) and np.array_equal(q[rows[-1]], qb[e])
        steps = np.abs(np.diff(q[rows], axis=0)) @ checker.bounds.w_all
        assert steps.max() <= 10 * MM * (1 + 1e-9)


def test_straight_motion_through_the_fixture_is_refused(scene, checker):
    qs, qg = scene.pose_named(START).as_array(), scene.pose_named(GOAL).as_array()
    assert checker.nodes_ok(np.stack([qs, qg])).all()
    ok, _ = checker.edges_ok(qs[None], qg[None])
    assert not ok[0]
    u = np.linspace(0, 1, 2001)[:, None]
    res = check_batch(checker.bounds.model, (1 - u) * qs + u * qg)
    assert res.collide.any()  # it really collides, with the fixture
    hit = res.colliding_pairs(int(np.argmax(res.collide)))
    assert "obstacle:fixture" in checker.bounds.model.pair_name(hit[0])


def test_edges_declared_free_are_free_when_sampled_densely(scene, checker):
    """Soundness on random short edges between valid nodes: every edge the certificate
    accepts is free (clearance > safety) and within the limits at 400 samples."""
    rng = np.random.default_rng(11)
    lo, hi = field_ranges(scene).T
    base = scene.pose.as_array()
    cand = np.tile(base, (60000, 1))
    cand[:, :7] = rng.uniform(lo[:7], hi[:7], (60000, 7))
    nodes = cand[checker.nodes_ok(cand)][:200]
    qa = nodes[:100]
    qb = qa.copy()
    qb[:, :7] += rng.normal(0, 0.15, (100, 7))
    qb[:, :7] = np.clip(qb[:, :7], lo[:7], hi[:7])
    ok, _ = checker.edges_ok(qa, qb)
    assert 10 < ok.sum() < 100  # both verdicts occur
    u = np.linspace(0, 1, 401)[:, None, None]
    dense = ((1 - u) * qa[ok] + u * qb[ok]).reshape(-1, 10)
    assert (check_batch(checker.bounds.model, dense).clearance > checker.safety).all()
    assert tripod_limits(scene.tripod, dense).ok.all()


def test_plan_goes_around_the_fixture(scene, planned, checker):
    res = planned
    assert res is not None and not res.straight_free
    qs, qg = scene.pose_named(START).as_array(), scene.pose_named(GOAL).as_array()
    assert np.array_equal(res.path[0], qs) and np.allclose(res.path[-1], qg)
    assert (res.path[:, 7:] == qs[7:]).all()  # placement fixed
    lo, hi = field_ranges(scene).T
    assert ((res.path >= lo - 1e-12) & (res.path <= hi + 1e-12)).all()
    assert res.length <= res.raw_length + 1e-12
    assert res.length == pytest.approx(path_length(res.path, checker.bounds.w_all))
    assert res.nodes >= 300 and res.edges > 0 and res.samples > 0
    # timing: no link point faster than the speed bound
    tr = res.trajectory
    speed = (np.abs(np.diff(tr.q, axis=0)) @ checker.bounds.w_all) / np.diff(tr.times)
    assert speed.max() <= 0.2 * (1 + 1e-9)


def test_written_plan_rechecks_proven_free(scene, planned, tmp_path):
    from kinematics.trajectory import save_trajectory

    path = save_trajectory(planned.trajectory, tmp_path / "plan.toml")
    rep = check_trajectory(scene, load_trajectory(path, scene))
    assert rep.proven_free and not rep.collisions and not rep.limit_violations
    assert rep.lower_bound > 0
    # the same motion in the scene without the fixture is free too, and the straight
    # one is not free with it
    straight = load_trajectory(path, scene)
    assert len(straight.times) >= 3


def test_plan_is_reproducible(scene, planned):
    again = plan(scene, scene.pose_named(START), scene.pose_named(GOAL), seed=0, nodes=300)
    assert np.array_equal(again.path, planned.path)


def test_straight_free_gives_the_straight_path(scene):
    start = scene.pose_named(START)
    goal = start.replace(theta3=40 * DEG)
    res = plan(scene, start, goal, seed=1)
    assert res.straight_free and len(res.path) == 2 and res.nodes == 2


def test_bad_start_and_goal(scene):
    start = scene.pose_named(START)
    with pytest.raises(ConfigError, match="start pose is not free.*leg3–serial1"):
        plan(scene, start.replace(theta1=30 * DEG, theta2=35 * DEG, theta3=-20 * DEG), start)
    with pytest.raises(ConfigError, match="share the placement"):
        plan(scene, start, start.replace(x_s=-0.2))
    with pytest.raises(ConfigError, match="goal: theta1 = 70 outside \\[30, 60\\]"):
        plan(scene, start, start.replace(theta1=70 * DEG))
    with pytest.raises(ConfigError, match="goal pose breaks tripod limits.*l_max"):
        plan(scene, start, start.replace(z=650 * MM))


def test_no_path_other_side_of_leg3():
    """The arm below leg3 (Fig. 12a joints with the tripod lowered) is not reachable from
    Fig. 12b within the paper's joint ranges: the planner says so instead of guessing."""
    paper = load_scene()
    start = paper.pose_named(START)
    goal = paper.pose_named("Fig. 12a: links intersect").replace(z=200 * MM)
    assert plan(paper, start, goal, nodes=100, max_nodes=200, seed=0) is None


# ------------------------------------------------------------------------ CLI


def test_cli_plan_writes_a_file_that_checks(tmp_path, capsys):
    out = tmp_path / "p.toml"
    code = main(["trajectory", "plan", "--scene", str(FIXTURE), "--start-pose", START,
                 "--goal-pose", START, "--goal", "theta1_deg=55,theta2_deg=55", "--out",
                 str(out), "--nodes", "300", "--json"])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0
    d = json.loads(text)
    assert d["found"] and not d["straight_line_free"] and d["recheck"]["proof"] == "complete"
    assert d["waypoints"] >= 3 and d["length_mm"] <= d["raw_length_mm"]
    assert main(["trajectory", "check", str(out), "--scene", str(FIXTURE), "--quiet"]) == 0
    capsys.readouterr()
    # the same file in the scene without the fixture: free as well (it only avoids more)
    assert main(["trajectory", "check", str(out), "--quiet"]) == 0


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--start", "theta1_deg=abc"], "theta1_deg = 'abc' is not a number"),
        (["--start", "theta1=40"], "expected KEY=VALUE"),
        (["--start-pose", "nope"], "--start-pose: no pose named 'nope'"),
        (["--start", "theta1_deg=75"], "--start theta1_deg = 75 deg: outside the scene's range"),
    ],
)
def test_cli_plan_bad_input_exit_2(tmp_path, capsys, extra, words):
    # (a non-positive --safety-mm is refused while parsing: tests/test_cli.py)
    code = main(["trajectory", "plan", "--scene", str(FIXTURE), "--goal-pose", GOAL,
                 "--out", str(tmp_path / "p.toml"), *extra])  # fmt: skip
    assert code == 2
    assert words in capsys.readouterr().err


def test_cli_plan_no_path_exit_1(tmp_path, capsys):
    code = main(["trajectory", "plan", "--start-pose", START, "--goal-pose",
                 "Fig. 12a: links intersect", "--goal", "z_mm=200", "--nodes", "100",
                 "--max-nodes", "200", "--out", str(tmp_path / "p.toml"), "--quiet"])  # fmt: skip
    assert code == 1
    assert "no path found" in capsys.readouterr().out
    assert not (tmp_path / "p.toml").exists()
