"""Workspace / technological-area mapping (coverings.workspace, serial_workspace, layers,
store) checked by dense sampling of configurations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coverings.layers import compute_layers, phi_values, sweep_certain, sweep_possible
from coverings.serial_workspace import serial_workspace
from coverings.store import (
    CoveringFileError,
    Layer,
    load_layer,
    load_layers,
    save_layer,
)
from coverings.tripod_constraints import TripodConstraints, point_feasible
from coverings.voxels import VoxelSet
from coverings.workspace import covering_box, lattice_nodes, tripod_workspace
from kinematics.config import load_scene
from kinematics.interference import check_batch
from kinematics.model import CellModel
from kinematics.params import DEG, MM
from kinematics.serial import planar_points
from kinematics.tripod import frame1_transform, tripod_points


def coarse_scene(delta_mm=20.0):
    s = load_scene()
    return dataclasses.replace(s, covering=dataclasses.replace(s.covering, delta=delta_mm * MM))


@pytest.fixture(scope="module")
def scene():
    return coarse_scene()


@pytest.fixture(scope="module")
def ws(scene):
    return tripod_workspace(scene)


def random_feasible(scene, n, seed=0):
    """Configurations proven feasible (margins) and free of tripod-link intersections."""
    lo, hi, _ = covering_box(scene)
    rng = np.random.default_rng(seed)
    x = lo + (hi - lo) * rng.random((n, 3))
    cons = TripodConstraints(scene.tripod, det_sign=scene.tripod.det_sign)
    x = x[point_feasible(cons, x)]
    q = np.zeros((len(x), 10))
    q[:, :3] = x
    free = ~check_batch(CellModel.from_scene(scene, pairs="tripod"), q).collide
    return x[free]


def test_lattice_nodes_partition():
    lo = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    hi = np.array([[0.5, 1.0, 1.0], [1.0, 1.0, 1.0]])
    step = np.array([0.1, 0.25, 0.5])
    nodes, box_of = lattice_nodes(lo, hi, np.zeros(3), step, np.ones(3))
    # the lattice of the unit box: 11 x 5 x 3 nodes, each in exactly one box
    assert len(nodes) == 11 * 5 * 3
    assert len(np.unique(np.round(nodes / step).astype(int), axis=0)) == len(nodes)
    assert (nodes[box_of == 0, 0] < 0.5).all() and (nodes[box_of == 1, 0] >= 0.5 - 1e-12).all()


def test_end_effector_of_feasible_configurations_is_covered(scene, ws):
    x = random_feasible(scene, 40_000)
    assert len(x) > 1000
    t = scene.tripod
    q = np.c_[x, np.zeros(len(x))]
    op = tripod_points(q, t.platform_radius, t.base_radius, t.tool_offset)[:, 0, 7]
    possible = ws.inner | ws.boundary
    assert possible.contains(op).all(), "a reachable O' lies outside the possible set"
    # the sampled (certain) set catches nearly all of them
    assert ws.inner.contains(op).mean() > 0.97
    # every certain voxel is also possible, and certain ⊂ possible is strict somewhere
    assert (ws.inner - possible).is_empty
    assert ws.figures()["workspace_possible_m3"] >= ws.figures()["workspace_certain_m3"]


def test_technological_area_contains_link_points(scene, ws):
    x = random_feasible(scene, 20_000, seed=3)
    t = scene.tripod
    q = np.c_[x, np.zeros(len(x))]
    pts = tripod_points(q, t.platform_radius, t.base_radius, t.tool_offset)[:, 0]
    # points along legs, platform edges and the tool axis
    s = np.linspace(0, 1, 9)[None, :, None]
    segs = [(0, 3), (1, 4), (2, 5), (3, 4), (4, 5), (5, 3), (6, 7)]
    p = np.concatenate([(pts[:, a, None] * (1 - s) + pts[:, b, None] * s).reshape(-1, 3)
                        for a, b in segs])  # fmt: skip
    area = ws.area_inner | ws.area_boundary
    assert area.contains(p).all()  # the certified possible area holds every link point
    # the paper's sampled area (link points of the lattice nodes) nearly does
    sampled = tripod_workspace(scene, area_method="sampled", paving=ws.paving)
    s_area = sampled.area_inner | sampled.area_boundary
    assert s_area.contains(p).mean() > 0.99
    assert s_area.dilated(scene.covering.delta * 1.8).contains(p).all()
    assert sampled.area_inner == ws.area_inner and (ws.area_inner - area).is_empty
    # the base triangle is part of the area
    D = pts[0, :3]
    assert area.contains(D).all()


def test_boundary_constraints_are_counted(ws):
    counts = ws.stats["boundary_undecided"]
    assert counts and all(v > 0 for v in counts.values())
    assert max(counts.values()) <= ws.paving.n_boundary
    assert "det J sign" in counts  # the paper scene keeps det J < 0


def test_link_intersections_are_reported_apart(scene, ws):
    # low platform poses hit the turntable: the nodes are kept apart from the workspace
    assert ws.stats["nodes_with_link_intersections"] > 0
    assert ws.stats["colliding_pairs"]
    assert all("–" in k for k in ws.stats["colliding_pairs"])


def test_serial_workspace_guarantees(scene):
    sw = serial_workspace(scene)
    ss = scene.serial
    rng = np.random.default_rng(1)
    lo, hi = np.array(ss.joint_min), np.array(ss.joint_max)
    th = lo + (hi - lo) * rng.random((20_000, 3))
    pts = np.array([planar_points(*t, *ss.link_lengths) for t in th])  # (n, 4, 2)
    tip = np.c_[pts[:, 3, 0], np.zeros(len(th)), pts[:, 3, 1]]
    possible = sw.inner | sw.boundary
    assert possible.contains(tip).all()
    assert sw.inner.contains(tip).mean() > 0.97
    s = rng.random((len(th), 1))
    k = rng.integers(0, 3, len(th))
    a, b = pts[np.arange(len(th)), k], pts[np.arange(len(th)), k + 1]
    lp = a * (1 - s) + b * s
    lp3 = np.c_[lp[:, 0], np.zeros(len(th)), lp[:, 1]]
    assert (sw.area_inner | sw.area_boundary).contains(lp3).all()
    f = sw.figures()
    assert 0 < f["workspace_certain_m2"] <= f["workspace_possible_m2"] < f["area_possible_m2"]


def test_phi_sweep_contains_every_tilt(scene, ws):
    phis = phi_values(scene)
    assert (
        phis[0] == scene.tripod.phi_range[0] and abs(phis[-1] - scene.tripod.phi_range[1]) < 1e-12
    )
    assert np.allclose(np.diff(phis)[:-1], scene.covering.phi_step)
    swept = sweep_certain(scene, ws.inner_points)
    possible = sweep_possible(scene, ws.inner | ws.boundary)
    x = random_feasible(scene, 5000, seed=5)
    t = scene.tripod
    for phi in phis[::9]:
        q = np.c_[x, np.full(len(x), phi)]
        op = tripod_points(q, t.platform_radius, t.base_radius, t.tool_offset)[:, 1, 7]
        assert possible.contains(op).all()
        near = swept.dilated(scene.covering.delta * 1.8).contains(op)
        assert near.mean() > 0.999
    # one tilt alone: the moved proven points, and the moved cells cover them
    rot, tr = frame1_transform(float(phis[3]))
    moved = VoxelSet.from_points(ws.inner_points @ rot.T + tr, ws.inner.delta)
    assert (moved - swept).is_empty
    assert (swept - possible).is_empty


def test_store_round_trip_stale_and_damaged(tmp_path, scene):
    layers = compute_layers(scene, ["serial_workspace"])
    lay = layers["serial_workspace"]
    path = tmp_path / "serial_workspace.npz"
    save_layer(lay, path, scene)
    back = load_layer(path, scene)
    assert back.inner == lay.inner and back.boundary == lay.boundary and back.frame == "serial"
    # another link length: stale
    other = dataclasses.replace(
        scene, serial=dataclasses.replace(scene.serial, link_lengths=(0.41, 0.265, 0.035))
    )
    with pytest.raises(CoveringFileError, match="stale"):
        load_layer(path, other)
    # tripod changes do not make a serial layer stale
    moved = dataclasses.replace(scene, tripod=dataclasses.replace(scene.tripod, leg_max=0.61))
    load_layer(path, moved)
    # damaged
    data = path.read_bytes()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(CoveringFileError, match="damaged"):
        load_layer(bad, scene)
    with pytest.raises(CoveringFileError, match="missing"):
        load_layer(tmp_path / "nope.npz", scene)
    np.savez(tmp_path / "foreign.npz", meta=np.array('{"schema": "x"}'))
    with pytest.raises(CoveringFileError, match="not a layer"):
        load_layer(tmp_path / "foreign.npz", scene)
    found, problems = load_layers(scene, tmp_path)
    assert "serial_workspace" in found and "tripod_workspace" in problems
    # a file made by another version of the computation is stale too
    import coverings.store as store

    old = store.ALGORITHM_VERSION
    try:
        store.ALGORITHM_VERSION = old + 1
        with pytest.raises(CoveringFileError, match="algorithm version"):
            load_layer(path, scene)
    finally:
        store.ALGORITHM_VERSION = old


def test_layer_figures_units():
    v = VoxelSet.from_indices(np.array([[0, 0, 0], [1, 0, 0]]), 0.01)
    lay = Layer("serial_workspace", "serial", v, VoxelSet.empty(0.01))
    f = lay.figures()
    assert f["inner_voxels"] == 2 and abs(f["volume_certain_m3"] - 2e-6) < 1e-18


def test_angle_limit_increases_workspace_slightly():
    s = coarse_scene(20.0)
    a = 95 * DEG
    s95 = dataclasses.replace(
        s, tripod=dataclasses.replace(s.tripod, psi_range=(-a, a), theta_range=(-a, a))
    )
    cons90 = TripodConstraints(s.tripod, det_sign=0, joint_angles=False)
    cons95 = TripodConstraints(s95.tripod, det_sign=0, joint_angles=False)
    w90 = tripod_workspace(s, cons90, area=False, check_links=False)
    w95 = tripod_workspace(s95, cons95, area=False, check_links=False)
    v90 = w90.figures()["workspace_certain_m3"]
    v95 = w95.figures()["workspace_certain_m3"]
    assert v90 < v95 < 1.1 * v90


@pytest.mark.parametrize("n", [0, 1, 50, 5000])
def test_first_per_key_keeps_the_first_row_of_each_key(n):
    """coverings.workspace._first_per_key against a dictionary of first occurrences."""
    from coverings.workspace import _first_per_key

    rng = np.random.default_rng(n)
    keys = rng.integers(-40, 40, size=(n, 3)) * np.array([1, 3, 1000])
    pts = rng.random((n, 3))
    first: dict[tuple, int] = {}
    for i, k in enumerate(map(tuple, keys)):
        first.setdefault(k, i)
    assert np.array_equal(_first_per_key(pts, keys), pts[sorted(first.values())])
