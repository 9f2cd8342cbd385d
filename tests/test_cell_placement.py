"""Placement between any two robots of a cell (coverings.cell_placement): the exact box-box
distance against a convex QP, the certified bound against brute force and sampled points,
and the verdicts on tripod_ur5 / two_pandas against an independent sampler."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import minimize

from coverings.cell_placement import (
    PROVEN_INTERSECT,
    PROVEN_SAFE,
    CellPlacement,
    area_lower_bound,
    robot_pairs,
    tripod_area,
    urdf_area_from,
)
from coverings.placement_proof import box_box_distances, cube_square_distances
from coverings.voxels import VoxelSet
from kinematics.cell import Cell, mount_pose, rpy_matrix
from kinematics.params import ConfigError
from tests import naive

SCENES = "assets/scenes"


def _qp_distance(ca, ha, cb, hb, rot) -> float:
    """Distance between the two boxes by a convex QP (L-BFGS-B over both boxes' points)."""

    def f(x):
        d = ca + x[:3] - cb - rot @ x[3:]
        return d @ d, np.r_[2 * d, -2 * rot.T @ d]

    bounds = [(-h, h) for h in ha] + [(-h, h) for h in hb]
    best = np.inf
    for x0 in (np.zeros(6), np.r_[ha, -hb], np.r_[-ha, hb]):
        r = minimize(f, x0, jac=True, bounds=bounds, method="L-BFGS-B",
                     options={"ftol": 1e-16, "gtol": 1e-12, "maxiter": 1000})  # fmt: skip
        best = min(best, float(r.fun))
    return float(np.sqrt(max(best, 0.0)))


def test_box_box_distances_against_qp_and_square_case():
    rng = np.random.default_rng(3)
    for _ in range(200):
        ha, hb = rng.uniform(0.01, 0.1, 3), rng.uniform(0.0, 0.1, 3)
        ca, cb = rng.normal(0, 0.15, 3), rng.normal(0, 0.15, 3)
        rot = rpy_matrix(*rng.uniform(-np.pi, np.pi, 3))
        d = box_box_distances(ca[None], ha, cb[None], hb, rot)[0]
        ref = _qp_distance(ca, ha, cb, hb, rot)
        assert d == pytest.approx(ref, abs=2e-7)
    # the cube / square case of the paper's prover
    delta = 0.02
    c1, c2 = rng.normal(0, 0.05, (100, 3)), rng.normal(0, 0.05, (100, 3))
    rot = rpy_matrix(0.3, -0.7, 1.1)
    a = box_box_distances(c1, np.full(3, delta / 2), c2, [delta / 2, 0, delta / 2], rot)
    np.testing.assert_allclose(a, cube_square_distances(c1, c2, rot, delta), atol=1e-14)


def _blob(rng, n, delta, centre):
    ijk = np.unique(rng.integers(-3, 4, (n, 3)), axis=0) + np.round(centre / delta).astype(int)
    return VoxelSet.from_indices(ijk, delta)


@pytest.mark.parametrize("gap", [0.3, 0.12, 0.0])
def test_area_lower_bound_against_brute_force_and_points(gap):
    rng = np.random.default_rng(int(gap * 100))
    for _ in range(10):
        a = _blob(rng, 60, 0.02, np.zeros(3))
        b = _blob(rng, 60, 0.03, np.zeros(3))
        ma = mount_pose(rng.normal(0, 0.05, 3), rng.uniform(-np.pi, np.pi, 3))
        mb = mount_pose(ma[:, 3] + [gap + 0.12, 0, 0], rng.uniform(-np.pi, np.pi, 3))
        lb, closest, _ = area_lower_bound(a, ma, b, mb)
        # brute force over every voxel pair (in A's frame)
        ca, cb = a.to_points(), b.to_points()
        rel = ma[:, :3].T @ mb[:, :3]
        cb_a = cb @ rel.T + ma[:, :3].T @ (mb[:, 3] - ma[:, 3])
        ia, ib = np.repeat(np.arange(len(ca)), len(cb)), np.tile(np.arange(len(cb)), len(ca))
        brute = box_box_distances(ca[ia], np.full(3, 0.01), cb_a[ib], np.full(3, 0.015), rel)
        assert lb <= brute.min() + 1e-12
        assert lb >= brute.min() - 2e-9  # nothing lost by the pruning
        lb2 = area_lower_bound(a, ma, b, mb, enough=0.05)[0]  # the shortcut above 'enough'
        assert lb2 <= brute.min() + 1e-12
        assert lb2 > 0.05 or lb2 == lb
        # sampled points of both sets (cell frame): never closer than the bound
        pa = ca[rng.integers(0, len(ca), 20000)] + rng.uniform(-0.01, 0.01, (20000, 3))
        pb = cb[rng.integers(0, len(cb), 20000)] + rng.uniform(-0.015, 0.015, (20000, 3))
        pa, pb = pa @ ma[:, :3].T + ma[:, 3], pb @ mb[:, :3].T + mb[:, 3]
        from scipy.spatial import cKDTree

        assert cKDTree(pa).query(pb)[0].min() >= lb


# ---------------------------------------------------------------------------------- cells


@pytest.fixture(scope="module")
def cells():
    from coverings.urdf_layers import urdf_layers
    from kinematics.scene_file import load_cell

    out = {}
    memo: dict = {}
    for name in ("tripod_ur5", "two_pandas"):
        cf = load_cell(f"{SCENES}/{name}.toml")
        areas = {}
        for i, r in enumerate(cf.cell.robots):
            if hasattr(r, "limits"):
                key = r.name.split("_")[0]
                if key not in memo:
                    # coarse (the Panda's 7-joint paving is loose at any small budget)
                    delta = 0.05 if key == "ur5" else 0.1
                    memo[key] = urdf_layers(r, delta, budget=4000, n_random=2000,
                                            n_area_configs=500).area_possible  # fmt: skip
                areas[i] = memo[key]
        out[name] = (cf.cell, areas)
    return out


def _moved(cell: Cell, index: int, position, rpy=(0.0, 0.0, 0.0)) -> Cell:
    mounts = list(cell.mounts)
    mounts[index] = mount_pose(position, rpy)
    return Cell(cell.robots, tuple(mounts), cell.obstacles, cell.allowed_pairs)


def _areas(cell, areas):
    from kinematics.robots.tripod import TripodRobot

    out = []
    for i, r in enumerate(cell.robots):
        if isinstance(r, TripodRobot):
            out.append(tripod_area(cell, i))
        else:
            out.append(urdf_area_from(cell, i, areas[i], "test"))
    return out


def _tripod_feasible(robot, q):
    """Independent of the prover's sampler: the constraints and the fused kernel's check."""
    from dataclasses import replace

    from coverings.tripod_constraints import TripodConstraints, point_feasible
    from kinematics.config import load_scene
    from kinematics.interference import check_batch
    from kinematics.model import CellModel

    scene = replace(load_scene(), tripod=robot.params, turntable=robot.turntable)
    cons = TripodConstraints(robot.params, det_sign=robot.params.det_sign)
    ok = point_feasible(cons, q[:, :3])
    full = np.zeros((len(q), 10))
    full[:, :4] = q
    return ok & ~check_batch(CellModel.from_scene(scene, pairs="tripod"), full).collide


def _random_feasible(cell, rng, n):
    """(n, dof) random feasible joint vectors of the whole cell, drawn here."""
    from kinematics.robots.tripod import TripodRobot

    cols = []
    for r in cell.robots:
        lo = np.array([j.lower for j in r.joints])
        hi = np.array([j.upper for j in r.joints])
        if isinstance(r, TripodRobot):
            rows, got = [], 0
            while got < n:
                q = lo + (hi - lo) * rng.random((3 * n, 4))
                q = q[_tripod_feasible(r, q)]
                rows.append(q)
                got += len(q)
            cols.append(np.concatenate(rows)[:n])
        else:
            cols.append(lo + (hi - lo) * rng.random((n, len(lo))))
    return np.concatenate(cols, axis=1)


def _cross_clearance(cell, ia, ib, q):
    """(N,) least capsule clearance over every link pair between robots ia, ib."""
    from kinematics.segments import segment_distances

    seg = cell.link_segments(q)
    offs = np.cumsum([0] + [len(r.link_names) for r in cell.robots])
    ra = np.arange(offs[ia], offs[ia + 1])
    rb = np.arange(offs[ib], offs[ib + 1])
    i, j = np.repeat(ra, len(rb)), np.tile(rb, len(ra))
    d = segment_distances(seg[:, i, 0].reshape(-1, 3), seg[:, i, 1].reshape(-1, 3),
                          seg[:, j, 0].reshape(-1, 3), seg[:, j, 1].reshape(-1, 3))[0]  # fmt: skip
    d = d.reshape(len(q), -1) - cell.radii[i] - cell.radii[j]
    return d.min(1)


def _check_witness(cell, cp, proof):
    """The witness collides: exact distance by the naive reference, feasibility re-checked."""
    from kinematics.robots.tripod import TripodRobot

    w = proof.witness
    q = np.concatenate([np.asarray(w["q"][r.name]) if r.name in w["q"] else
                        np.array([j.lower for j in r.joints]) for r in cell.robots])  # fmt: skip
    for r, qr in zip(cell.robots, cell.split(q[None])):
        if r.name not in w["q"]:
            continue
        lo = np.array([j.lower for j in r.joints])
        hi = np.array([j.upper for j in r.joints])
        assert ((qr[0] >= lo) & (qr[0] <= hi)).all()
        if isinstance(r, TripodRobot):
            assert _tripod_feasible(r, qr)[0]
    seg = cell.link_segments(q[None])[0]
    names = [f"{r.name}/{n}" for r in cell.robots for n in r.link_names]
    a, b = (names.index(n) for n in w["links"])
    d = naive.segment_segment(seg[a, 0][None], seg[a, 1][None], seg[b, 0][None],
                              seg[b, 1][None])[0][0]  # fmt: skip
    assert float(d) < cell.radii[a] + cell.radii[b]


def _cross_box_clearance(cell, ia, ib, q):
    """(N,) least clearance of every link of one robot against every box of the other
    (the tripod's turntable), by the obvious segment–box distance (tests/naive)."""
    offs = np.cumsum([0] + [len(r.link_names) for r in cell.robots])
    nb = [len(getattr(r, "box_names", ())) for r in cell.robots]
    boffs = np.cumsum([0] + nb)
    ext, poses, seg = cell.box_extents, cell.box_poses(q), cell.link_segments(q)
    least = np.full(len(q), np.inf)
    for own, oth in ((ia, ib), (ib, ia)):
        for k in range(boffs[own], boffs[own + 1]):
            lo, hi = ext[k, :3], ext[k, 3:]
            rot, t = poses[:, k, :, :3], poses[:, k, :, 3]
            blo, bhi = np.broadcast_to(lo, (len(q), 3)), np.broadcast_to(hi, (len(q), 3))
            for li in range(offs[oth], offs[oth + 1]):
                a = np.einsum("nij,ni->nj", rot, seg[:, li, 0] - t)  # into the box frame
                b = np.einsum("nij,ni->nj", rot, seg[:, li, 1] - t)
                d = naive.segment_box_pieces(a, b, blo, bhi)[0] - cell.radii[li]
                least = np.minimum(least, d)
    return least


def _sampler_safe(cell, ia, ib, n=100_000):
    rng = np.random.default_rng(11)
    least = np.inf
    for _ in range(n // 25_000):
        q = _random_feasible(cell, rng, 25_000)
        least = min(least, float(_cross_clearance(cell, ia, ib, q).min()))
        least = min(least, float(_cross_box_clearance(cell, ia, ib, q).min()))  # link–box
    assert least > 0.0, least
    return least


def _prove(cell, areas, ia=0, ib=1):
    ra = _areas(cell, areas)
    cp = CellPlacement(cell, ra[ia], ra[ib], n_table=5000)
    return cp, cp.prove()


def test_tripod_ur5_at_scene_mount_and_moved(cells):
    cell, areas = cells["tripod_ur5"]
    # at the scene mount the UR5 reaches into the tripod ("UR5 reaches into the tripod" pose)
    cp, proof = _prove(cell, areas)
    assert proof.verdict == PROVEN_INTERSECT
    _check_witness(cell, cp, proof)
    # on top of the tripod's base: intersect
    over = _moved(cell, 1, [0.0, 0.0, 0.2])
    cp, proof = _prove(over, areas)
    assert proof.verdict == PROVEN_INTERSECT
    _check_witness(over, cp, proof)
    # far away: safe, and 10⁵ random feasible pairs never touch
    far = _moved(cell, 1, [8.0, 0.0, -0.3], (0, 0, np.pi))
    cp, proof = _prove(far, areas)
    assert proof.verdict == PROVEN_SAFE
    assert proof.lower_bound > proof.radii
    _sampler_safe(far, 0, 1)


def test_two_pandas_at_scene_mount_and_moved(cells):
    cell, areas = cells["two_pandas"]
    cp, proof = _prove(cell, areas)
    assert proof.verdict == PROVEN_INTERSECT  # 1 m apart, each reaches 0.85 m
    _check_witness(cell, cp, proof)
    far = _moved(cell, 1, [30.0, 0.0, 0.0])
    cp, proof = _prove(far, areas)
    assert proof.verdict == PROVEN_SAFE
    _sampler_safe(far, 0, 1)
    same = _moved(cell, 1, cell.mounts[0][:, 3] + [0.0, 0.0, 0.3])
    cp, proof = _prove(same, areas)
    assert proof.verdict == PROVEN_INTERSECT
    _check_witness(same, cp, proof)


def test_safe_near_the_bound_is_sound(cells):
    """The closest mount the bound proves safe along a line: the sampler still finds no contact."""
    cell, areas = cells["tripod_ur5"]
    ra = _areas(cell, areas)
    for x in np.arange(2.0, 10.0, 0.25):
        moved = _moved(cell, 1, [x, 0.0, -0.3], (0, 0, np.pi))
        cp = CellPlacement(moved, ra[0], ra[1], n_table=1000)
        proof = cp.prove(search=False)
        if proof.verdict == PROVEN_SAFE:
            assert proof.lower_bound - proof.radii < 0.3  # the first safe step is near the bound
            _sampler_safe(moved, 0, 1)
            break
    else:
        pytest.fail("no safe mount found up to 10 m")


def test_robot_pairs_and_bad_names(cells):
    cell, _ = cells["two_pandas"]
    assert robot_pairs(cell, None) == [(0, 1)]
    assert robot_pairs(cell, ["panda_right", "panda_left"]) == [(1, 0)]
    for bad in (["panda_left"], ["panda_left", "panda_left"], ["panda_left", "nobody"]):
        with pytest.raises(ConfigError, match="--robots"):
            robot_pairs(cell, bad)


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "commands.cli", "placement", *args],
                          capture_output=True, text=True, cwd=cwd)  # fmt: skip


def test_cli_any_cell(tmp_path):
    r = _cli(f"{SCENES}/tripod_ur5.toml", "--json", "--urdf-delta-mm", "100", "--urdf-budget",
             "2000", "--layers", str(tmp_path))  # fmt: skip
    assert r.returncode == 1, r.stderr  # not proven safe
    out = json.loads(r.stdout)
    (pair,) = out["robot_pairs"]
    assert pair["robots"] == ["tripod", "ur5"]
    assert pair["verdict"] == PROVEN_INTERSECT and pair["witness"]["links"]
    assert pair["paper"]["verdict"] == "intersect"
    assert "computed" in out["areas"]["ur5"]["source"]
    assert (tmp_path / "ur5_area_possible.npz").exists()
    # the second run reads the cache
    r = _cli(f"{SCENES}/tripod_ur5.toml", "--json", "--urdf-delta-mm", "100", "--urdf-budget",
             "2000", "--layers", str(tmp_path), "--robots", "ur5,tripod")  # fmt: skip
    out = json.loads(r.stdout)
    assert out["areas"]["ur5"]["source"].endswith("ur5_area_possible.npz")
    assert out["robot_pairs"][0]["robots"] == ["ur5", "tripod"]
    # bad input: exit 2 naming the option
    for extra in (["--robots", "ur5,nobody"], ["--x-mm", "100"], ["--criterion", "paper"]):
        r = _cli(f"{SCENES}/tripod_ur5.toml", *extra, "--layers", str(tmp_path))
        assert r.returncode == 2, (extra, r.stderr)
        assert extra[0] in r.stderr


# ----------------------------------------------------- tripods and planar arms of any params

AREA_DELTA = 0.04  # coarse: each computed area takes ~1 s once compiled


def _scaled_tripod(name="tripod"):
    from kinematics.params import TripodParams
    from kinematics.robots.tripod import TripodRobot

    return TripodRobot(name, TripodParams(base_radius=0.48, leg_max=0.65))


def _narrow_arm(name="arm"):
    from kinematics.params import DEG, PlacementRanges, SerialParams
    from kinematics.robots.planar_arm import PlanarArmRobot

    ranges = PlacementRanges((-0.05, 0.1), (-0.08, 0.02), (-30 * DEG, 40 * DEG))
    return PlanarArmRobot(name, SerialParams(), ranges)


@pytest.fixture(scope="module")
def tripod_arm():
    """A non-paper tripod and a planar arm with narrow platform ranges, 3 m apart, and their
    computed areas (RobotArea keeps the robot's index, not its mount: reusable when moved)."""
    from coverings.cell_placement import planar_area

    mounts = (mount_pose([0, 0, 0], [0, 0, 0]), mount_pose([3.0, 0, 0], [0, 0, 0.5]))
    cell = Cell((_scaled_tripod(), _narrow_arm()), mounts)
    return cell, [tripod_area(cell, 0, delta=AREA_DELTA), planar_area(cell, 1, delta=AREA_DELTA)]


def _points_in_area(robot, area: VoxelSet, q) -> np.ndarray:
    """(N·L·11,) bool: points along every link axis of ``robot`` at ``q`` lie in ``area``."""
    seg = robot.link_segments(q)
    t = np.linspace(0, 1, 11)[:, None]
    pts = (seg[:, :, None, 0] * (1 - t) + seg[:, :, None, 1] * t).reshape(-1, 3)
    return area.contains_indices(np.floor(pts / area.delta + 0.5).astype(np.int64))


def test_computed_areas_hold_every_sampled_configuration(tripod_arm):
    """Independent sampler: random feasible configurations (drawn here) of the scaled tripod
    (φ over its whole range) and of the planar arm (θ and platform x, y, λ over their ranges,
    joint-box corners included) put every link axis point inside the computed areas."""
    cell, (ta, pa) = tripod_arm
    rng = np.random.default_rng(5)
    q = _random_feasible(cell, rng, 20_000)
    qt, qp = cell.split(q)
    assert _points_in_area(cell.robots[0], ta.area, qt).all()
    lo, hi = pa.lo, pa.hi
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    assert _points_in_area(cell.robots[1], pa.area, np.r_[qp, corners]).all()
    assert "computed" in ta.source or "earlier" in ta.source


def test_planar_swept_area_is_not_loose_beyond_its_dilation(tripod_arm):
    """Every area voxel lies within the sweep's margins of a sampled link point: the sweep
    is a bounded outer set, not an arbitrary slab."""
    from scipy.spatial import cKDTree

    cell, (_, pa) = tripod_arm
    rng = np.random.default_rng(8)
    q = pa.sample(rng, 40_000)
    seg = cell.robots[1].link_segments(q)
    t = np.linspace(0, 1, 21)[:, None]
    pts = (seg[:, :, None, 0] * (1 - t) + seg[:, :, None, 1] * t).reshape(-1, 3)
    d, _ = cKDTree(pts).query(pa.area.to_indices() * pa.area.delta, k=1)
    # plane area's own margin (~δ) + ball (g + √3δ ≈ 2.7δ) + translation step (δ) + sampling
    assert d.max() < 8 * AREA_DELTA


def test_scaled_tripod_and_planar_arm_verdicts(tripod_arm):
    cell, areas = tripod_arm
    # 3 m apart: proven safe, and 10⁵ random feasible pairs never touch
    cp = CellPlacement(cell, areas[0], areas[1], n_table=5000)
    proof = cp.prove()
    assert proof.verdict == PROVEN_SAFE and proof.lower_bound > proof.radii
    _sampler_safe(cell, 0, 1)
    # the arm's base joint inside the tripod, between its legs: they meet
    near = _moved(cell, 1, [0.0, 0.0, 0.6])
    cp = CellPlacement(near, areas[0], areas[1], n_table=5000)
    proof = cp.prove()
    assert proof.verdict == PROVEN_INTERSECT
    _check_witness(near, cp, proof)


def test_scaled_tripod_next_to_ur5(cells, tripod_arm):
    from kinematics.robots.tripod import TripodRobot

    cell, areas = cells["tripod_ur5"]
    assert isinstance(cell.robots[0], TripodRobot)
    robots = (_scaled_tripod(), cell.robots[1])
    scaled = Cell(robots, cell.mounts, cell.obstacles, cell.allowed_pairs)
    ta = tripod_area(scaled, 0, delta=AREA_DELTA)  # the fixture's, from this process's memo
    assert ta.source == "computed earlier in this run"
    ua = urdf_area_from(scaled, 1, areas[1], "test")
    proof = CellPlacement(scaled, ta, ua, n_table=5000).prove()
    assert proof.verdict == PROVEN_INTERSECT
    far = _moved(scaled, 1, [8.0, 0.0, -0.3], (0, 0, np.pi))
    cp = CellPlacement(far, ta, ua, n_table=5000)
    proof = cp.prove()
    assert proof.verdict == PROVEN_SAFE
    _sampler_safe(far, 0, 1)


def test_computed_area_cache(tmp_path, tripod_arm):
    """Written once with its parameter hash, read back (same voxels) by a new process'
    call; other parameters do not take the cached file."""
    from coverings import cell_placement as cpm

    cell, (_, pa) = tripod_arm
    cpm._MEMO.clear()
    a = cpm.planar_area(cell, 1, delta=AREA_DELTA, cache=tmp_path)
    assert "computed" in a.source and (tmp_path / "arm_planar_area.npz").exists()
    cpm._MEMO.clear()
    b = cpm.planar_area(cell, 1, delta=AREA_DELTA, cache=tmp_path)
    assert b.source == str(tmp_path / "arm_planar_area.npz")
    assert b.area == a.area == pa.area
    cpm._MEMO.clear()
    c = cpm.planar_area(cell, 1, delta=0.05, cache=tmp_path)  # other δ: stale, recomputed
    assert "computed" in c.source and c.area.delta == 0.05


def test_cli_scaled_tripod(tmp_path):
    text = open(f"{SCENES}/tripod_ur5.toml").read()
    assert "base_radius_mm = 400" in text
    scene = tmp_path / "scaled.toml"
    scene.write_text(text.replace("base_radius_mm = 400", "base_radius_mm = 480")
                     .replace('name = "tripod_ur5"', 'name = "scaled"'))  # fmt: skip
    args = (str(scene), "--json", "--urdf-delta-mm", "100", "--urdf-budget", "2000",
            "--area-delta-mm", "40", "--layers", str(tmp_path))  # fmt: skip
    r = _cli(*args, cwd=".")
    assert r.returncode == 1, r.stderr
    out = json.loads(r.stdout)
    assert out["robot_pairs"][0]["verdict"] == PROVEN_INTERSECT
    assert out["areas"]["tripod"]["source"].startswith("computed in")
    assert out["areas"]["tripod"]["delta_mm"] == pytest.approx(40)
    r = _cli(*args, cwd=".")
    out = json.loads(r.stdout)
    assert out["areas"]["tripod"]["source"].endswith("tripod_tripod_area_swept.npz")


def test_a_link_in_the_turntable_is_never_proven_safe(cells):
    """The turntable is not part of the tripod's area: a planar arm whose base sits in the
    plate near its corner, far from every tripod link's area, must not be proven safe (it
    was: L = 310 mm between the areas), and a feasible configuration really collides."""
    from coverings.cell_placement import planar_area
    from kinematics.params import DEG, PlacementRanges, SerialParams
    from kinematics.robots.planar_arm import PlanarArmRobot

    cell, _ = cells["tripod_ur5"]
    lam = -45 * DEG
    arm = PlanarArmRobot(
        "arm", SerialParams(), PlacementRanges((0.0, 0.001), (0.0, 0.001), (lam - 0.01, lam + 0.01))
    )
    mounts = (cell.mounts[0], mount_pose([0.43, 0.43, 0.215], [0, 0, 0]))
    near = Cell((cell.robots[0], arm), mounts)
    ta, pa = tripod_area(near, 0), planar_area(near, 1, delta=AREA_DELTA)
    cp = CellPlacement(near, ta, pa, n_table=2000)
    proof = cp.prove()
    assert proof.verdict != PROVEN_SAFE
    (box,) = proof.stats["box_pairs"]
    assert box["lower_bound_mm"] <= box["radius_mm"]
    # the collision is real: a feasible tripod pose (the tables' first, at φ = 0) and the arm
    qt = cp.table_a[:1].copy()
    qt[:, 3] = 0.0
    q = np.c_[qt, [[0.7, 0.7, 0.0, 0.0, 0.0, lam]]]
    assert _tripod_feasible(near.robots[0], qt)[0]
    assert _cross_box_clearance(near, 0, 1, q)[0] < 0
    # and far away the turntable's bound proves it safe
    far = _moved(near, 1, [3.0, 0.0, 0.215])
    proof = CellPlacement(far, ta, pa, n_table=2000).prove()
    assert proof.verdict == PROVEN_SAFE
    assert proof.stats["box_pairs"][0]["lower_bound_mm"] > proof.stats["box_pairs"][0]["radius_mm"]


def test_tripod_area_cache_tells_turntables_apart(tripod_arm):
    """The area leaves out configurations with a platform joint on the plate: two tripods
    that differ only in their turntable get their own areas, never one reused."""
    from kinematics.params import MM, TurntableParams
    from kinematics.robots.tripod import TripodRobot

    cell, (ta, _) = tripod_arm
    t = cell.robots[0]
    small = TripodRobot(t.name, t.params, TurntableParams(size_x=50 * MM, size_y=50 * MM))
    other = Cell((small, cell.robots[1]), cell.mounts)
    tb = tripod_area(other, 0, delta=AREA_DELTA)
    assert tb.source != "computed earlier in this run"
    assert tb.area.count >= ta.area.count  # a smaller plate blocks no more configurations


def test_paper_tripod_never_reuses_a_layer_of_another_turntable(tmp_path, monkeypatch):
    """The paper's tripod takes the paper scene's ``tripod_area_swept`` from ``layers_dir``
    only when it was computed for the same tripod *and turntable*: a file written for the
    paper's tripod on another plate (here 200 mm thick) is stale, not reused. (The paper
    scene is taken at δ = 40 mm, so that its layers compute in a second.)"""
    import dataclasses

    import kinematics.config
    from coverings.layers import compute_layers
    from coverings.store import layer_path, save_layer
    from kinematics.robots.tripod import TripodRobot

    paper = kinematics.config.load_scene()
    paper = dataclasses.replace(paper, covering=dataclasses.replace(paper.covering,
                                                                    delta=AREA_DELTA))  # fmt: skip
    monkeypatch.setattr(kinematics.config, "load_scene", lambda *a, **k: paper)
    other = dataclasses.replace(
        paper, turntable=dataclasses.replace(paper.turntable, thickness=0.2)
    )
    lay = compute_layers(other, ["tripod_area_swept"])["tripod_area_swept"]
    path = layer_path(other, "tripod_area_swept", tmp_path)
    save_layer(lay, path, other)
    mounts = (mount_pose([0, 0, 0], [0, 0, 0]), mount_pose([3.0, 0, 0], [0, 0, 0.5]))
    cell = Cell((TripodRobot("tripod", paper.tripod, paper.turntable), _narrow_arm()), mounts)
    got = tripod_area(cell, 0, tmp_path, delta=AREA_DELTA)
    assert got.source != str(path) and "computed" in got.source
    # the paper's plate blocks fewer configurations than the thick one: its own, larger area
    own = compute_layers(dataclasses.replace(other, turntable=paper.turntable),
                         ["tripod_area_swept"])["tripod_area_swept"].possible  # fmt: skip
    assert got.area == own and own.count > lay.possible.count
    # the same tripod on that other plate: not the paper's layer either (its own computation)
    moved = Cell((TripodRobot("tripod", paper.tripod, other.turntable), _narrow_arm()), mounts)
    assert tripod_area(moved, 0, tmp_path, delta=AREA_DELTA).source != str(path)


def test_placement_never_replaces_a_finer_urdf_layer(tmp_path, monkeypatch):
    """`urdf-covering` layers at finer options than a placement's survive it untouched and are
    reused (a finer possible set is still an outer set), which the evidence says; a placement
    at options they do not cover writes its own keyed file beside them and reads it back."""
    import coverings.cell_placement as cpm
    from coverings.urdf_layers import KINDS, save_urdf_layers, saved_options, urdf_layers
    from kinematics.scene_file import load_cell

    cell = load_cell(f"{SCENES}/tripod_ur5.toml").cell
    i = [r.name for r in cell.robots].index("ur5")
    chain = cell.robots[i]
    fine = urdf_layers(chain, 0.08, budget=3000, n_random=2000, n_area_configs=500)
    save_urdf_layers(chain, fine, tmp_path)
    files = [tmp_path / f"ur5_{k}.npz" for k in KINDS]
    before = [p.read_bytes() for p in files]
    # the command line: δ 100 mm, 2000 boxes — the 80 mm / 3000-box layer is finer
    r = _cli(f"{SCENES}/tripod_ur5.toml", "--json", "--urdf-delta-mm", "100", "--urdf-budget",
             "2000", "--layers", str(tmp_path), "--robots", "tripod,ur5")  # fmt: skip
    assert r.returncode in (0, 1), r.stderr
    ev = json.loads(r.stdout)["areas"]["ur5"]
    assert "finer layer reused" in ev["source"] and ev["delta_mm"] == pytest.approx(80)
    assert ev["voxels"] == fine.area_possible.count
    assert [p.read_bytes() for p in files] == before
    # in process: the same reuse; then a δ finer than the file's is computed and kept apart
    monkeypatch.setattr(cpm, "_MEMO", {})
    got = cpm.urdf_area(cell, i, delta=0.1, budget=2000, cache=tmp_path)
    assert "finer layer reused" in got.source and got.area == fine.area_possible
    new = cpm.urdf_area(cell, i, delta=0.07, budget=2000, cache=tmp_path)
    assert "computed" in new.source and new.area.delta == pytest.approx(0.07)
    assert [p.read_bytes() for p in files] == before
    (own,) = tmp_path.glob("ur5_area_possible-*.npz")
    assert str(own) in new.source
    monkeypatch.setattr(cpm, "_MEMO", {})
    again = cpm.urdf_area(cell, i, delta=0.07, budget=2000, cache=tmp_path)
    assert again.source == str(own) and again.area == new.area
    # a layer recognised as finer must be of this very chain
    vox, meta = VoxelSet.load(files[2], return_metadata=True)
    assert saved_options(chain, vox.delta, meta)["delta"] == pytest.approx(0.08)
    panda = load_cell(f"{SCENES}/two_pandas.toml").cell.robots[0]
    assert saved_options(panda, vox.delta, meta) is None
    assert saved_options(chain, 0.1, meta) is None  # a δ other than the file's
