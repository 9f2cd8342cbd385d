"""Voxel-union surface meshes (watertight, exact volume), STL and PLY exports."""

from __future__ import annotations

import logging

import manifold3d
import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coverings.export as ex
from coverings.export import export_ply_points, export_stl, voxel_mesh
from coverings.voxels import VoxelSet

HYP = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def exposed_faces(ijk: np.ndarray) -> int:
    s = {tuple(v) for v in ijk}
    n = 0
    for i, j, k in s:
        for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
            n += (i + d[0], j + d[1], k + d[2]) not in s
    return n


def n_duplicated_positions(mesh: trimesh.Trimesh) -> int:
    _, counts = np.unique(np.round(mesh.vertices, 12), axis=0, return_counts=True)
    return int(counts[counts > 1].sum())


def manifold_ok(vertices: np.ndarray, faces: np.ndarray) -> bool:
    m = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
            tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
        )
    )
    return m.status() == manifold3d.Error.NoError


def check_mesh(v: VoxelSet) -> trimesh.Trimesh:
    """voxel_mesh: closed, oriented, manifold, exact volume and area."""
    m = voxel_mesh(v)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(v.count * v.delta**3, rel=1e-12, abs=1e-18)
    assert m.area == pytest.approx(exposed_faces(v.to_indices()) * v.delta**2, rel=1e-12)
    assert manifold_ok(m.vertices, m.faces)
    return m


def check_stl(v: VoxelSet, path, units: str = "mm") -> trimesh.Trimesh:
    """The STL file, re-read with position-based vertex merging, is still watertight."""
    scale = {"mm": 1e3, "m": 1.0}[units]
    n = export_stl(v, path, units=units)
    r = trimesh.load(path, file_type="stl")
    assert len(r.faces) == n
    assert r.is_watertight and r.is_winding_consistent
    assert manifold_ok(r.vertices, r.faces)
    # each separated pinch vertex moves by eps and changes the volume by < eps·4δ²
    eps = ex._pinch_eps(v)
    n_dup = n_duplicated_positions(voxel_mesh(v))
    exact = v.count * v.delta**3
    tol = n_dup * eps * 4 * v.delta**2 + 1e-6 * exact
    assert abs(r.volume / scale**3 - exact) <= tol
    lo, hi = v.bounds()
    np.testing.assert_allclose(r.bounds / scale, [lo, hi], atol=1e-6 * (1 + np.abs(hi).max()))
    return r


def test_single_and_touching_voxels(tmp_path):
    cases = {
        "single": [(0, 0, 0)],
        "face": [(0, 0, 0), (1, 0, 0)],
        "edge": [(0, 0, 0), (1, 1, 0)],
        "corner": [(0, 0, 0), (1, 1, 1)],
        "edge_column": [(0, 0, 0), (1, 1, 0), (0, 0, 1), (1, 1, 1)],
        "checker2": [(0, 0, 0), (1, 1, 0), (1, 0, 1), (0, 1, 1)],
        "empty_corners": [(1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)],
    }
    for name, vs in cases.items():
        v = VoxelSet.from_indices(vs, 0.01)
        m = check_mesh(v)
        check_stl(v, tmp_path / f"{name}.stl")
        if name in ("edge", "corner"):
            # two separate solids (cubes touching only along an edge / at a corner)
            assert len(m.split(only_watertight=False)) == 2


def test_edge_contact_with_single_sheet_at_both_ends(tmp_path):
    """Two diagonal cubes around a lattice edge, joined around both edge endpoints.

    Each endpoint has one surface sheet, yet the edge carries four faces: only the per-solid
    midpoint vertices keep every mesh edge at exactly two triangles.
    """
    vs = [(0, 0, 1), (1, 1, 1), (0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 0, 2), (1, 0, 2), (1, 1, 2)]
    occupied = set(vs)
    _, nsheet, _, diag = ex._tables()

    def cfg(p):
        bits = [(b & 1, (b >> 1) & 1, (b >> 2) & 1) for b in range(8)]
        return sum(1 << b for b, d in enumerate(bits) if tuple(np.add(p, d) - 1) in occupied)

    assert diag[cfg((1, 1, 1)), 2] and nsheet[cfg((1, 1, 1))] == 1 == nsheet[cfg((1, 1, 2))]
    v = VoxelSet.from_indices(vs, 0.01)
    check_mesh(v)
    check_stl(v, tmp_path / "bridge.stl")


def test_all_2x2x2_configurations(tmp_path):
    """Every occupancy of the 8 voxels around a lattice vertex (incl. all pinch cases)."""
    bits = np.array([[b & 1, (b >> 1) & 1, (b >> 2) & 1] for b in range(8)])
    for cfg in range(1, 256):
        vs = bits[[(cfg >> b) & 1 == 1 for b in range(8)]] - 3
        v = VoxelSet.from_indices(vs, 0.02)
        check_mesh(v)
        check_stl(v, tmp_path / "c.stl")


def test_checkerboard(tmp_path):
    g = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    v = VoxelSet.from_indices(g[g.sum(1) % 2 == 0], 0.005)  # only edge/corner contacts
    m = check_mesh(v)
    assert len(m.split(only_watertight=False)) == v.count
    check_stl(v, tmp_path / "checker.stl")


@HYP
@given(
    st.tuples(st.integers(1, 5), st.integers(1, 5), st.integers(1, 6)),
    st.floats(0.2, 0.8),
    st.integers(0, 2**31),
    st.sampled_from([0.01, 0.0035, 0.05]),
)
def test_random_sets_watertight(tmp_path_factory, shape, p, seed, delta):
    rng = np.random.default_rng(seed)
    mask = rng.random(shape) < p
    if not mask.any():
        mask[0, 0, 0] = True
    v = VoxelSet.from_dense(mask, rng.integers(-50, 50, 3), delta)
    check_mesh(v)
    check_stl(v, tmp_path_factory.mktemp("stl") / "r.stl")


def test_far_from_origin_and_units(tmp_path):
    rng = np.random.default_rng(1)
    v = VoxelSet.from_dense(rng.random((6, 6, 6)) < 0.5, np.array([300, -250, 120]), 0.005)
    check_stl(v, tmp_path / "mm.stl", units="mm")
    check_stl(v, tmp_path / "m.stl", units="m")
    with pytest.raises(ValueError, match="units"):
        export_stl(v, tmp_path / "x.stl", units="inch")


def test_empty_and_type_errors(tmp_path):
    e = VoxelSet.empty(0.01)
    m = voxel_mesh(e)
    assert len(m.faces) == 0
    with pytest.raises(ValueError, match="empty"):
        export_stl(e, tmp_path / "e.stl")
    with pytest.raises(TypeError):
        voxel_mesh(np.zeros((3, 3)))


def test_long_runs_and_triangle_count():
    v = VoxelSet.from_indices([(0, 0, k) for k in range(50)] + [(1, 0, 10)], 0.01)
    m = check_mesh(v)
    assert len(m.faces) == 2 * exposed_faces(v.to_indices())  # no pinches: 2 per unit face


def test_simplify_option(tmp_path):
    rng = np.random.default_rng(2)
    g = np.arange(-8, 9)
    ball = (g[:, None, None] ** 2 + g[None, :, None] ** 2 + g[None, None, :] ** 2) <= 64
    v = VoxelSet.from_dense(ball & (rng.random(ball.shape) < 0.97), np.array([-8, -8, -8]), 0.01)
    full = voxel_mesh(v)
    s = voxel_mesh(v, simplify=True)
    assert len(s.faces) < len(full.faces)
    assert s.is_watertight and s.is_winding_consistent
    assert s.volume == pytest.approx(v.volume, rel=1e-12)
    n = export_stl(v, tmp_path / "s.stl", simplify=True)
    r = trimesh.load(tmp_path / "s.stl")
    assert len(r.faces) == n and r.is_watertight
    assert r.volume == pytest.approx(v.volume * 1e9, rel=1e-4)


def test_logging(tmp_path, caplog, monkeypatch):
    v = VoxelSet.from_indices([(0, 0, 0), (2, 0, 0)], 0.01)
    with caplog.at_level(logging.INFO, logger="coverings.export"):
        export_stl(v, tmp_path / "a.stl")
    assert "24 triangles" in caplog.text
    monkeypatch.setattr(ex, "_LARGE_RUNS", 1)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="coverings.export"):
        voxel_mesh(v)
    assert any(r.levelno == logging.WARNING and "large" in r.message for r in caplog.records)


def test_ply_points(tmp_path):
    v = VoxelSet.from_indices([(0, 0, 0), (1, 2, 3), (-4, 0, 2)], 0.01)
    n = export_ply_points(v, tmp_path / "v.ply")
    assert n == 3
    pc = trimesh.load(tmp_path / "v.ply")
    assert len(pc.vertices) == 3
    np.testing.assert_allclose(np.sort(pc.vertices, 0), np.sort(v.to_points() * 1e3, 0), atol=1e-3)
    pts = np.random.default_rng(0).normal(size=(100, 3))
    cols = np.random.default_rng(1).random((100, 3))
    assert export_ply_points(pts, tmp_path / "p.ply", units="m", colors=cols) == 100
    pc = trimesh.load(tmp_path / "p.ply")
    assert len(pc.vertices) == 100
    np.testing.assert_allclose(pc.vertices, pts, atol=1e-6)
    np.testing.assert_array_equal(pc.colors[:, :3], np.round(cols * 255).astype(np.uint8))
    export_ply_points(pts, tmp_path / "q.ply", colors=[255, 0, 0])
    with pytest.raises(ValueError, match="colors"):
        export_ply_points(pts, tmp_path / "x.ply", colors=np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        export_ply_points(np.zeros((4, 2)), tmp_path / "x.ply")


@pytest.mark.slow
def test_stl_of_50k_runs(tmp_path):
    rng = np.random.default_rng(0)
    R = 48
    g = np.arange(-R, R + 1)
    ball = (g[:, None, None] ** 2 + g[None, :, None] ** 2 + g[None, None, :] ** 2) <= R * R
    v = VoxelSet.from_dense(ball & (rng.random(ball.shape) < 0.9), np.array([-R] * 3), 0.01)
    assert 40_000 < v.n_runs < 60_000
    n = export_stl(v, tmp_path / "big.stl")
    r = trimesh.load(tmp_path / "big.stl")
    assert len(r.faces) == n and r.is_watertight and r.is_winding_consistent
    assert r.volume == pytest.approx(v.volume * 1e9, rel=1e-5)
