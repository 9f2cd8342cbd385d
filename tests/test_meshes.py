"""viewer.meshes: manifold3d capsules and the telescoping legs; viewer.poses."""

from __future__ import annotations

import math

import manifold3d
import numpy as np
import pytest
import trimesh

from viewer import meshes, poses

R = 0.015


def capsule_volume(length: float, radius: float) -> float:
    return math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3


def convex_contains(solid, points: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Points inside a convex solid: behind every face plane."""
    v, f = meshes.mesh_arrays(solid)
    v = v.astype(np.float64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return ((points[:, None, :] - a[None]) * n[None]).sum(-1).max(axis=1) <= tol


@pytest.mark.parametrize("length", [0.0, 0.035, 0.3, 0.6])
def test_capsule_watertight_dimensions(length):
    solid = meshes.capsule(length, R)
    tm = meshes.to_trimesh(solid)
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    lo, hi = tm.bounds
    assert np.allclose(lo, [-R, -R, -R], atol=1e-6)
    assert np.allclose(hi, [R, R, length + R], atol=1e-6)
    # inscribed polyhedron: a little less than the true capsule (24 segments: < 5 %)
    true = capsule_volume(length, R)
    assert 0.95 * true < solid.volume() <= true * (1 + 1e-6)
    assert tm.volume == pytest.approx(solid.volume(), rel=1e-4)


def test_capsule_contains_axis_and_radius():
    solid = meshes.capsule(0.3, R)
    z = np.linspace(-0.95 * R, 0.3 + 0.95 * R, 50)
    axis = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    assert convex_contains(solid, axis).all()
    # 0.95 r off the axis (polygon inscribed: cos(pi/24) = 0.991), around the cylinder
    ang = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    ring = np.column_stack([0.95 * R * np.cos(ang), 0.95 * R * np.sin(ang), np.full(36, 0.15)])
    assert convex_contains(solid, ring).all()
    outside = ring * np.array([1.2 / 0.95, 1.2 / 0.95, 1.0])
    assert not convex_contains(solid, outside).any()


def test_telescope_length_paper_and_warning(caplog):
    assert meshes.telescope_length(0.3, 0.6) == pytest.approx(0.3)  # = l_min in the paper
    with caplog.at_level("WARNING"):
        assert meshes.telescope_length(0.2, 0.6) == pytest.approx(0.3)
    assert "overshooting" in caplog.text
    with pytest.raises(ValueError):
        meshes.telescope_length(0.6, 0.3)


def _placed(seg: np.ndarray, length: float):
    solid = meshes.capsule(length, R)
    q = poses.wxyz_z_to((seg[1] - seg[0])[None])[0]
    m = poses.transform(q, seg[0])
    return solid.transform(m[:3, :].tolist())


@pytest.mark.parametrize("leg", [0.30, 0.37, 0.45, 0.52, 0.60])
def test_telescoping_leg_is_exact_capsule(leg):
    """Union of outer tube + inner rod == capsule D E for l in [l_min, l_max]."""
    l_min, l_max = 0.3, 0.6
    part = meshes.telescope_length(l_min, l_max)
    rng = np.random.default_rng(int(leg * 1000))
    d = rng.normal(size=3) * 0.2
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    e = d + leg * u
    tele = meshes.telescope_segments(d[None], e[None], part)
    outer, inner = (_placed(tele[k, 0], part) for k in range(2))
    union = outer + inner
    whole = _placed(np.array([d, e]), leg)
    assert union.volume() == pytest.approx(whole.volume(), rel=2e-3)
    assert (union - whole).volume() < 1e-4 * whole.volume()  # nothing sticks out
    assert (whole - union).volume() < 1e-4 * whole.volume()  # nothing missing
    # every axis point D..E (and the caps) is inside one of the parts
    t = np.linspace(0, 1, 101)[:, None]
    pts = d + t * (e - d)
    inside = convex_contains(outer, pts) | convex_contains(inner, pts)
    assert inside.all()
    assert len(union.decompose()) == 1


def test_telescoping_leg_shows_gap_beyond_l_max():
    part = meshes.telescope_length(0.3, 0.6)
    d, e = np.zeros(3), np.array([0.0, 0.0, 0.66])
    tele = meshes.telescope_segments(d[None], e[None], part)
    outer, inner = (_placed(tele[k, 0], part) for k in range(2))
    union = outer + inner
    assert len(union.decompose()) == 2  # visibly apart
    mid = np.array([[0.0, 0.0, 0.33]])
    assert not (convex_contains(outer, mid) | convex_contains(inner, mid)).any()


def test_box_and_prism():
    b = meshes.box((0, 0, -0.04), (0.9, 0.9, 0.0))
    assert b.volume() == pytest.approx(0.9 * 0.9 * 0.04)
    tri = np.array([[0.4, 0.0], [-0.2, 0.3464], [-0.2, -0.3464]])
    p = meshes.prism(tri, 0.0, 0.01)
    (ax, ay), (bx, by) = tri[1] - tri[0], tri[2] - tri[0]
    area = 0.5 * abs(ax * by - ay * bx)
    assert p.volume() == pytest.approx(area * 0.01, rel=1e-5)
    assert meshes.to_trimesh(p).is_watertight
    with pytest.raises(ValueError):
        meshes.box((0, 0, 0), (1, -1, 1))


def test_to_trimesh_transform_and_colour():
    m = np.eye(4)
    m[:3, 3] = (1.0, 2.0, 3.0)
    tm = meshes.to_trimesh(meshes.capsule(0.1, R), m, (10, 20, 30))
    assert isinstance(tm, trimesh.Trimesh)
    assert np.allclose(tm.bounds[0], [1 - R, 2 - R, 3 - R], atol=1e-6)
    assert tuple(tm.visual.face_colors[0][:3]) == (10, 20, 30)


def test_quaternions():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(20, 3))
    d = np.vstack([d, [[0, 0, 1], [0, 0, -1], [1e-3, 0, -1]]])
    q = poses.wxyz_z_to(d)
    assert np.allclose(np.linalg.norm(q, axis=1), 1)
    for qi, di in zip(q, d):
        rot = poses.matrix_from_wxyz(qi)
        assert np.allclose(rot @ [0, 0, 1], di / np.linalg.norm(di), atol=1e-9)
        assert np.allclose(poses.matrix_from_wxyz(poses.wxyz_from_matrix(rot)), rot, atol=1e-9)
    q, o = poses.frame_from_points([1, 1, 1], [2, 1, 1], [1, 1, 3])
    assert np.allclose(poses.matrix_from_wxyz(q), np.eye(3)) and np.allclose(o, 1)
    assert isinstance(manifold3d.Manifold, type)
