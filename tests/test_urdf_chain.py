"""URDF chains: forward kinematics against pinocchio and a naive reference, capsules, the
capsule cache, the example-robot-data locator and bad input."""

from __future__ import annotations

import importlib.metadata
import json
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.params import ConfigError
from kinematics.robots import RobotKind, check_joint_batch
from kinematics.robots import example_robots as er
from kinematics.robots import urdf_chain as uc
from kinematics.robots.capsule_fit import (
    Capsule,
    capsule_excess,
    capsule_gap,
    capsule_surface_points,
    distances_to_triangles,
    fit_capsule,
    max_distance_to_triangles,
)
from tests import naive_urdf as nv
from tests.urdf_fixtures import needs_robots, panda, random_chains, robot_cache, ur5  # noqa: F401


def _random_q(chain, n, seed):
    lo, hi = chain.limits()
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, len(lo)))


# ----------------------------------------------------------------------------------------
# a synthetic tree: every joint type, mimic, every primitive, a mesh

_TREE = """<?xml version="1.0"?>
<robot name="tree">
  <link name="base"><collision><geometry><cylinder radius="0.05" length="0.2"/></geometry>
    <origin xyz="0 0 0.1" rpy="0 0 0"/></collision></link>
  <link name="arm"><collision><geometry><mesh filename="part.stl" scale="1 1 2"/></geometry>
    <origin xyz="0.1 0 0" rpy="0.3 0.2 0.1"/></collision></link>
  <link name="slider"><collision><geometry><box size="0.1 0.02 0.03"/></geometry></collision>
    <collision><origin xyz="0.05 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <link name="ball"><collision><origin xyz="0 0.01 0"/><geometry><sphere radius="0.03"/>
    </geometry></collision></link>
  <link name="twin"><collision><geometry><box size="0.01 0.02 0.04"/></geometry></collision>
  </link>
  <link name="tip"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.2" rpy="0.1 -0.2 0.3"/><axis xyz="0.3 0.4 1"/></joint>
  <joint name="slide" type="prismatic"><parent link="arm"/><child link="slider"/>
    <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.2" effort="1" velocity="1"/></joint>
  <joint name="hinge" type="revolute"><parent link="slider"/><child link="ball"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="2" effort="1" velocity="1"/></joint>
  <joint name="copy" type="revolute"><parent link="arm"/><child link="twin"/>
    <origin xyz="0 0.2 0"/><axis xyz="0 0 1"/><mimic joint="hinge" multiplier="-2" offset="0.5"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="weld" type="fixed"><parent link="ball"/><child link="tip"/>
    <origin xyz="0.05 0 0" rpy="1 0 0"/></joint>
</robot>
"""


def _write_tree(folder: Path, text: str = _TREE) -> Path:
    mesh = trimesh.creation.capsule(height=0.2, radius=0.03, count=[8, 8])
    mesh.apply_translation((0.01, 0.02, 0.0))
    mesh.export(folder / "part.stl")
    p = folder / "tree.urdf"
    p.write_text(text)
    return p


@pytest.fixture
def tree(tmp_path):
    return uc.load_urdf_chain(_write_tree(tmp_path), cache_dir=tmp_path)


def test_tree_structure(tree):
    assert isinstance(tree, RobotKind)
    assert [j.name for j in tree.joints] == ["spin", "slide", "hinge"]  # copy is a mimic
    assert [j.unit for j in tree.joints] == ["rad", "m", "rad"]
    assert tree.joints[0].lower == -math.pi and tree.joints[0].upper == math.pi
    assert (tree.joints[1].lower, tree.joints[1].upper) == (-0.1, 0.2)
    assert tree.link_names == ("base", "arm", "slider", "ball", "twin")  # tip: no geometry
    assert dict(zip(tree.link_names, tree.link_joint_paths)) == {
        "base": (),
        "arm": ("spin",),
        "slider": ("spin", "slide"),
        "ball": ("spin", "slide", "hinge"),
        "twin": ("spin", "copy"),
    }
    src = {c.link: c.source for c in tree.capsules}
    assert src == {"base": "cylinder", "arm": "fitted", "slider": "fitted", "ball": "sphere",
                   "twin": "fitted"}  # fmt: skip


def test_tree_fk_against_naive(tree):
    robot = uc._parse(tree.urdf_path)
    q = _random_q(tree, 50, 1)
    frames = tree.frames(q)
    for n in range(len(q)):
        vals = dict(zip([j.name for j in tree.joints], q[n]))
        vals["copy"] = -2 * vals["hinge"] + 0.5
        ref = nv.urdf_frames_one(robot, vals)
        for k, b in enumerate(tree.body_names):
            np.testing.assert_allclose(frames[n, k], ref[b][:3, :4], atol=1e-12)


def test_segments_are_frames_times_capsule_ends(tree):
    q = _random_q(tree, 20, 2)
    f = tree.frames(q)
    seg = tree.link_segments(q)
    assert seg.shape == (20, len(tree.link_names), 2, 3) and seg.dtype == np.float64
    for c, lc in enumerate(tree.capsules):
        b = tree.body_names.index(lc.link)
        for e, p in enumerate((lc.capsule.p0, lc.capsule.p1)):
            ref = np.einsum("nij,j->ni", f[:, b, :, :3], p) + f[:, b, :, 3]
            np.testing.assert_allclose(seg[:, c, e], ref, atol=1e-14)


def test_primitive_capsules_exact(tree):
    caps = {c.link: c for c in tree.capsules}
    base = caps["base"]
    assert base.capsule.radius == 0.05 and base.gap == 0.05
    np.testing.assert_allclose(base.capsule.p0, (0, 0, 0), atol=1e-15)
    np.testing.assert_allclose(base.capsule.p1, (0, 0, 0.2), atol=1e-15)
    ball = caps["ball"]
    assert ball.capsule.radius == 0.03 and ball.gap == 0.0
    np.testing.assert_allclose(ball.capsule.p0, (0, 0.01, 0))
    np.testing.assert_allclose(ball.capsule.p1, (0, 0.01, 0))


def test_fitted_capsules_contain_their_geometry(tree):
    robot = uc._parse(tree.urdf_path)
    links = {lk.name: lk for lk in robot.links}
    for lc in tree.capsules:
        if lc.source != "fitted":
            continue
        el = uc._elements(tree.urdf_path, links[lc.link], None)
        assert el is not None
        pts, rad = np.concatenate(el.points), np.concatenate(el.radii)
        assert capsule_excess(lc.capsule, pts, rad) <= 1e-12
        tris = np.concatenate(el.triangles).reshape(-1, 3)
        assert capsule_excess(lc.capsule, tris) <= 1e-12  # the triangles' vertices too
        assert lc.gap > 0


def test_a_non_unit_axis_is_refused(tree):
    from dataclasses import replace

    k = int(np.flatnonzero(tree.jtype != uc.FIXED)[0])
    axis = tree.axis.copy()
    axis[k] *= 2.0
    with pytest.raises(ConfigError, match="not a unit vector"):
        replace(tree, axis=axis)


def test_input_shapes(tree):
    assert tree.link_segments(np.zeros(3)).shape == (1, 5, 2, 3)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        tree.link_segments(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="NaN"):
        check_joint_batch(tree, [[0.0, math.nan, 0.0]])


def test_limits_override_and_errors(tmp_path):
    p = _write_tree(tmp_path)
    c = uc.load_urdf_chain(p, limits={"spin": (-1.0, 1.0), "slide": (0.0, 0.05)})
    assert (c.joints[0].lower, c.joints[0].upper, c.joints[1].upper) == (-1.0, 1.0, 0.05)
    with pytest.raises(ConfigError, match=r"limits\['nope'\].*no such moving joint"):
        uc.load_urdf_chain(p, limits={"nope": (0, 1)})
    with pytest.raises(ConfigError, match=r"joint spin.*lower.*<= upper"):
        uc.load_urdf_chain(p, limits={"spin": (1.0, -1.0)})


def test_declared_capsule(tmp_path):
    p = _write_tree(tmp_path)
    cap = Capsule((0, 0, 0), (0.3, 0, 0), 0.04)
    c = uc.load_urdf_chain(p, capsules={"arm": cap, "tip": Capsule((0, 0, 0), (0, 0, 0), 0.01)})
    caps = {x.link: x for x in c.capsules}
    assert caps["arm"].capsule == cap and caps["arm"].source == "declared"
    assert math.isnan(caps["arm"].gap)
    assert "tip" in caps  # a link without geometry may be given a capsule
    with pytest.raises(ConfigError, match=r"capsules\['hand'\]: no such link"):
        uc.load_urdf_chain(p, capsules={"hand": cap})
    with pytest.raises(ConfigError, match="radius must be > 0"):
        uc.load_urdf_chain(p, capsules={"arm": Capsule((0, 0, 0), (0, 0, 0), 0.0)})


# ----------------------------------------------------------------------------------------
# capsule cache


def test_cache_hit_stale_and_garbage(tmp_path, monkeypatch):
    p = _write_tree(tmp_path)
    first = uc.load_urdf_chain(p, cache_dir=tmp_path)
    file = uc.cache_file(tmp_path, "tree")
    assert file.is_file()

    calls = []
    real_fit = uc.fit_capsule

    def counting_fit(*a, **k):
        calls.append(1)
        return real_fit(*a, **k)

    monkeypatch.setattr(uc, "fit_capsule", counting_fit)
    again = uc.load_urdf_chain(p, cache_dir=tmp_path)
    assert calls == []  # every fitted capsule came from the cache
    assert again.capsules == first.capsules

    # the mesh changes: its hash goes stale, only that link is refitted
    mesh = trimesh.creation.box(extents=(0.05, 0.05, 0.3))
    mesh.export(tmp_path / "part.stl")
    changed = uc.load_urdf_chain(p, cache_dir=tmp_path)
    assert len(calls) == 1
    arm = {c.link: c for c in changed.capsules}["arm"]
    assert arm.capsule != {c.link: c for c in first.capsules}["arm"].capsule
    assert arm.capsule.length > 0.5  # the box is 0.6 m long after the z scale of 2

    file.write_text("{not json")
    calls.clear()
    uc.load_urdf_chain(p, cache_dir=tmp_path)
    assert len(calls) == 3  # arm, slider, twin refitted; file rewritten
    assert file.read_text().startswith("{")

    # an edited entry (a shrunk radius would break "the capsule contains the link") and a
    # malformed one are not trusted: those links are refitted, the others come from the cache
    data = json.loads(file.read_text())
    data["links"]["arm"]["radius"] *= 0.5
    del data["links"]["slider"]["p0"]
    file.write_text(json.dumps(data))
    calls.clear()
    fixed = uc.load_urdf_chain(p, cache_dir=tmp_path)
    assert len(calls) == 2
    assert {c.link: c.capsule for c in fixed.capsules} == {
        c.link: c.capsule for c in uc.load_urdf_chain(p).capsules
    }


# ----------------------------------------------------------------------------------------
# capsule fit and gap


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 40),
    seed=st.integers(0, 2**31),
    stretch=st.floats(0.05, 20.0),
    with_radii=st.booleans(),
)
def test_fit_contains_points_and_beats_the_simple_capsule(n, seed, stretch, with_radii):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 3)) * (1.0, 1.0, stretch) @ _rotation(rng)
    rad = rng.uniform(0, 0.3, n) if with_radii else np.zeros(n)
    cap = fit_capsule(pts, rad)
    assert capsule_excess(cap, pts, rad) <= 1e-9 * (1 + np.abs(pts).max())
    # the simple capsule: principal axis through the centroid, R = max radial + ball radius
    c = pts.mean(axis=0)
    u = np.linalg.svd(pts - c)[2][0] if n > 1 else np.array([0.0, 0.0, 1.0])
    t = (pts - c) @ u
    rho = np.linalg.norm(pts - c - t[:, None] * u, axis=1)
    big_r = float(np.max(rho + rad))
    h = np.sqrt(np.maximum((big_r - rad) ** 2 - rho**2, 0))
    length = max(float(np.max(t - h) - np.min(t + h)), 0.0)
    simple = math.pi * big_r**2 * length + 4 / 3 * math.pi * big_r**3
    assert cap.volume <= simple * (1 + 1e-9)


def _rotation(rng):
    qr = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return qr


def test_fit_of_a_sphere_and_a_segment():
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.5).vertices + (1, 2, 3)
    cap = fit_capsule(s)
    assert cap.length < 1e-6 and abs(cap.radius - 0.5) < 1e-6
    seg = np.linspace((0, 0, 0), (1, 1, 0), 11)
    cap = fit_capsule(seg, np.full(11, 0.1))
    assert abs(cap.radius - 0.1) < 1e-6 and abs(cap.length - math.sqrt(2)) < 1e-6


def test_point_triangle_distance_against_naive():
    rng = np.random.default_rng(5)
    tris = rng.normal(size=(40, 3, 3))
    tris[0] = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]  # degenerate (collinear)
    pts = rng.normal(size=(300, 3)) * 2
    got = np.array([distances_to_triangles(p[None], tris[k : k + 1])[0]
                    for p in pts[:60] for k in range(40)])  # fmt: skip
    ref = np.array([nv.point_triangle_dist(p, tris[k]) for p in pts[:60] for k in range(40)])
    np.testing.assert_allclose(got, ref, atol=1e-12)
    many = distances_to_triangles(pts, tris)
    ref_min = np.array([min(nv.point_triangle_dist(p, t) for t in tris) for p in pts])
    np.testing.assert_allclose(many, ref_min, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_max_distance_with_pruning_is_the_plain_maximum(seed):
    rng = np.random.default_rng(seed)
    tris = rng.normal(size=(int(rng.integers(1, 60)), 3, 3))
    pts = rng.normal(size=(int(rng.integers(1, 3000)), 3)) * 3
    assert max_distance_to_triangles(pts, tris) == distances_to_triangles(pts, tris).max()


def test_gap_is_an_upper_bound_and_nearly_tight():
    mesh = trimesh.creation.box(extents=(0.04, 0.06, 0.3))
    cap = fit_capsule(mesh.vertices)
    spacing = 2e-3
    gap = capsule_gap(cap, mesh.triangles, spacing)
    rng = np.random.default_rng(0)
    probe = nv.random_capsule_surface(cap.p0, cap.p1, cap.radius, 20000, rng)
    # probes are on the surface
    ax = np.array([nv.capsule_axis_distance(p, cap.p0, cap.p1) for p in probe[:200]])
    np.testing.assert_allclose(ax, cap.radius, atol=1e-12)
    d = distances_to_triangles(probe, mesh.triangles)
    assert d.max() <= gap
    assert gap - d.max() <= 2 * spacing + 1e-3  # sampled max within a few mm of the bound
    # the samples really cover the surface at the promised spacing
    dense = capsule_surface_points(cap, spacing)
    from scipy.spatial import cKDTree

    nearest, _ = cKDTree(dense).query(probe)
    assert nearest.max() <= spacing


def test_capsule_of_cylinder_has_gap_r():
    r, h = 0.05, 0.4
    mesh = trimesh.creation.cylinder(radius=r, height=h, sections=128)
    cap = Capsule((0, 0, -h / 2), (0, 0, h / 2), r / math.cos(math.pi / 128))
    gap = capsule_gap(cap, mesh.triangles, 1e-3)
    assert r <= gap <= r + 2e-3


# ----------------------------------------------------------------------------------------
# real robots: pinocchio


def _pin_frames(chain, q):
    """Every body's origin and rotation (N, n_bodies, 3, 4) by pinocchio."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(chain.urdf_path))
    data = model.createData()
    fids = [model.getFrameId(b) for b in chain.body_names]
    # pinocchio's configuration from ours, by joint name (mimic joints set explicitly)
    cols = []
    for jn in model.names[1:]:
        k = chain.body_joint.index(jn)
        cols.append((model.joints[model.getJointId(jn)], chain.qidx[k], chain.mult[k],
                     chain.offset[k]))  # fmt: skip
    out = np.empty((len(q), len(fids), 3, 4))
    for n in range(len(q)):
        qp = np.zeros(model.nq)
        for jm, i, m, o in cols:
            v = m * q[n, i] + o
            if jm.nq == 2:  # continuous: (cos, sin)
                qp[jm.idx_q : jm.idx_q + 2] = (math.cos(v), math.sin(v))
            else:
                qp[jm.idx_q] = v
        pin.framesForwardKinematics(model, data, qp)
        for k, f in enumerate(fids):
            out[n, k, :, :3] = data.oMf[f].rotation
            out[n, k, :, 3] = data.oMf[f].translation
    return out


@needs_robots
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_fk_against_pinocchio(robot, request):  # noqa: F811
    chain = request.getfixturevalue(robot)
    q = _random_q(chain, 10_000, 42)
    ours = chain.frames(q)
    ref = _pin_frames(chain, q)
    err_origin = np.abs(ours[..., 3] - ref[..., 3]).max()
    err_rot = np.abs(ours[..., :3] - ref[..., :3]).max()
    assert err_origin <= 1e-9, err_origin  # [m], every link frame origin
    assert err_rot <= 1e-9, err_rot


# ----------------------------------------------------------------------------------------
# reduced tables (fixed joints merged, axes turned to z) against the chain's own FK


def _reduced_segments(red: uc.ReducedChain, q: np.ndarray) -> np.ndarray:
    """Capsule segments (N, n_links, 2, 3) from the reduced table, plain numpy 4x4."""
    n = len(q)
    w = np.empty((len(red.parent), n, 4, 4))
    for k in range(len(red.parent)):
        v = red.mult[k] * q[:, red.qidx[k]] + red.offset[k] if red.qidx[k] >= 0 else np.zeros(n)
        m = np.tile(np.eye(4), (n, 1, 1))
        if red.jtype[k] == uc.REVOLUTE:
            m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = (
                np.cos(v),
                -np.sin(v),
                np.sin(v),
                np.cos(v),
            )
        elif red.jtype[k] == uc.PRISMATIC:
            m[:, 2, 3] = v
        o = np.vstack([red.origin[k], [0, 0, 0, 1]])
        base = np.eye(4) if red.parent[k] < 0 else w[red.parent[k]]
        w[k] = base @ o @ m
    ends = np.concatenate([red.cap_ends, np.ones((*red.cap_ends.shape[:2], 1))], axis=2)
    return np.einsum("cnij,cej->ncei", w[red.cap_body][..., :3, :], ends)


def _check_reduced(chain: uc.UrdfChain, q: np.ndarray) -> uc.ReducedChain:
    red = chain.reduced_tables()
    nr = len(red.parent)
    assert (red.parent < np.arange(nr)).all()  # depth-first: parents first
    fixed = red.jtype == uc.FIXED
    assert (red.parent[fixed] == -1).all() and (red.qidx[fixed] == -1).all()
    assert fixed.sum() <= 1 and (red.qidx[~fixed] >= 0).all()
    assert nr <= int((chain.jtype != uc.FIXED).sum()) + 1
    used = set(red.cap_body.tolist()) | set(red.parent[red.parent >= 0].tolist())
    assert used == set(range(nr))  # nothing kept without capsules or children
    err = np.abs(_reduced_segments(red, q) - chain.link_segments(q)).max(initial=0.0)
    assert err <= 1e-12, err
    return red


@settings(max_examples=60, deadline=None)
@given(chain=random_chains())
def test_reduced_tables_of_random_chains(chain):
    _check_reduced(chain, _random_q(chain, 2000, 5))


def test_reduced_tables_of_the_tree(tree):
    red = _check_reduced(tree, _random_q(tree, 10_000, 6))
    assert len(red.parent) == 5  # base, spin, slide, hinge, copy; the weld merged into ball


@needs_robots
def test_reduced_tables_of_shipped_robots(ur5, panda):  # noqa: F811
    red = _check_reduced(ur5, _random_q(ur5, 10_000, 7))
    assert red.jtype.tolist() == [uc.FIXED] + [uc.REVOLUTE] * 6  # 11 bodies -> 7
    red = _check_reduced(panda, _random_q(panda, 10_000, 8))
    assert len(red.parent) < len(panda.body_names)
    assert (red.jtype == uc.PRISMATIC).sum() == 2  # the fingers, one a mimic


@needs_robots
def test_shipped_robots(ur5, panda):  # noqa: F811
    assert [j.name for j in ur5.joints] == [
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
        "wrist_2_joint", "wrist_3_joint",
    ]  # fmt: skip
    assert len(panda.joints) == 8  # 7 arm joints + the finger (its twin is a mimic)
    assert panda.joints[-1].unit == "m"
    for chain in (ur5, panda):
        assert all(c.source == "fitted" for c in chain.capsules)
        assert (chain.gaps > 0).all() and (chain.gaps < 0.1).all()
        assert (chain.radii > 0).all() and (chain.radii < 0.15).all()


@needs_robots
def test_mesh_capsules_contain_the_meshes(ur5, panda):  # noqa: F811
    for chain in (ur5, panda):
        robot = uc._parse(chain.urdf_path)
        links = {lk.name: lk for lk in robot.links}
        for lc in chain.capsules:
            el = uc._elements(chain.urdf_path, links[lc.link], None)
            assert el is not None
            assert capsule_excess(lc.capsule, np.concatenate(el.points)) <= 1e-12


# ----------------------------------------------------------------------------------------
# the example-robot-data locator and bad input


def test_without_example_robot_data(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(er.importlib.metadata, "distribution", missing)
    with pytest.raises(ConfigError, match=r'pip install -e "\.\[robots\]"'):
        er.urdf_path("ur5")
    with pytest.raises(ConfigError, match=r'pip install -e "\.\[robots\]"'):
        er.load_robot("panda")


def test_unknown_shipped_robot():
    with pytest.raises(ConfigError, match="not one of the shipped robots"):
        er.urdf_path("kuka")


def test_missing_urdf(tmp_path):
    with pytest.raises(ConfigError, match=r"URDF .*nothere\.urdf: file not found"):
        uc.load_urdf_chain(tmp_path / "nothere.urdf")


def test_malformed_urdf(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(ConfigError, match=r"URDF .*bad\.urdf: cannot be parsed"):
        uc.load_urdf_chain(p)


def _edit(tmp_path, old, new):
    text = _TREE.replace(old, new)
    assert text != _TREE
    return _write_tree(tmp_path, text)


def test_closed_loop(tmp_path):
    extra = (
        '<joint name="loop" type="revolute"><parent link="base"/><child link="ball"/>'
        '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    p = _edit(tmp_path, "</robot>", extra)
    with pytest.raises(ConfigError, match=r"tree\.urdf: joint 'loop': link 'ball' is already"
                       r" the child of joint 'hinge': closed kinematic loop"):  # fmt: skip
        uc.load_urdf_chain(p)


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_unsupported_joint_type(tmp_path, kind):
    p = _edit(tmp_path, 'name="spin" type="continuous"', f'name="spin" type="{kind}"')
    with pytest.raises(ConfigError, match=rf"joint 'spin': type '{kind}' is not supported"):
        uc.load_urdf_chain(p)


def test_missing_limit(tmp_path):
    p = _edit(tmp_path, '<limit lower="-0.1" upper="0.2" effort="1" velocity="1"/>', "")
    with pytest.raises(ConfigError, match=r"joint 'slide': <limit lower upper> missing"):
        uc.load_urdf_chain(p)
    assert uc.load_urdf_chain(p, limits={"slide": (0, 0.1)}).joints[1].upper == 0.1


def test_unreadable_and_missing_mesh(tmp_path):
    p = _write_tree(tmp_path)
    (tmp_path / "part.stl").write_bytes(b"\x00garbage" * 3)
    with pytest.raises(ConfigError, match=r"link 'arm' <collision> #0 <mesh>: mesh .*part\.stl"):
        uc.load_urdf_chain(p)
    (tmp_path / "part.stl").unlink()
    with pytest.raises(ConfigError, match=r"link 'arm' <collision> #0 <mesh>: mesh file .* not"):
        uc.load_urdf_chain(p)


def test_unknown_package(tmp_path):
    p = _edit(tmp_path, 'filename="part.stl"', 'filename="package://nowhere/part.stl"')
    with pytest.raises(ConfigError, match=r"package 'nowhere' unknown"):
        uc.load_urdf_chain(p)
    assert uc.load_urdf_chain(p, package_dirs={"nowhere": tmp_path}).link_names[1] == "arm"


def test_bad_mimic(tmp_path):
    p = _edit(tmp_path, '<mimic joint="hinge"', '<mimic joint="weld"')
    with pytest.raises(ConfigError, match=r"joint 'copy': <mimic joint='weld'>"):
        uc.load_urdf_chain(p)


def test_joint_validation():
    from kinematics.robots import Joint

    with pytest.raises(ConfigError, match=r"joint j: unit 'deg' is not one of"):
        Joint("j", "deg", 0.0, 1.0)
    with pytest.raises(ConfigError, match="must be finite"):
        Joint("j", "rad", -math.inf, 1.0)
    assert Joint("j", "m", 0.0, 0.0).upper == 0.0
