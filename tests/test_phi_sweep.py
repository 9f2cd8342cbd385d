"""coverings.phi_sweep against obvious references: moved points voxelised one by one; moved cells
against a linear-programming test of "some point of the cell lands in the voxel"."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from coverings.phi_sweep import sweep_cells_outer, sweep_points
from coverings.voxels import VoxelSet

DELTA = 0.01


def motions(seed, k):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(k, random_state=seed).as_matrix()
    if k > 1:  # include rotations about y (the tilt) and the identity
        c, s = np.cos(0.3), np.sin(0.3)
        rot[0] = np.eye(3)
        rot[1] = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
    return rot, rng.normal(scale=0.05, size=(k, 3))


def lp_meets(ijk_cell, ijk_vox, rot, tr, delta, tol):
    """Is there x in the cell with R x + t in the voxel, both widened by tol (shrunk if < 0)?"""
    lo_c, hi_c = (ijk_cell - 0.5) * delta - tol, (ijk_cell + 0.5) * delta + tol
    lo_v, hi_v = (ijk_vox - 0.5) * delta - tol, (ijk_vox + 0.5) * delta + tol
    a_ub = np.vstack([rot, -rot])
    b_ub = np.concatenate([hi_v - tr, tr - lo_v])
    res = linprog(np.zeros(3), A_ub=a_ub, b_ub=b_ub, bounds=list(zip(lo_c, hi_c, strict=True)))
    return res.status == 0


def deepest_common_point_margin(ijk_cell, ijk_vox, rot, tr, delta):
    """How deep [m] the LP's deepest common point x (x in the cell, R x + t in the voxel)
    lies inside both, recomputed from x in floating point: > 0 means a point of both
    interiors exists. (The LP's own feasibility tolerance, ~1e-7, cannot decide slivers
    thinner than that; a margin recomputed from the point can.)"""
    lo_c, hi_c = (ijk_cell - 0.5) * delta, (ijk_cell + 0.5) * delta
    lo_v, hi_v = (ijk_vox - 0.5) * delta, (ijk_vox + 0.5) * delta
    one = np.ones((3, 1))
    a_ub = np.vstack([np.hstack([np.eye(3), one]), np.hstack([-np.eye(3), one]),
                      np.hstack([rot, one]), np.hstack([-rot, one])])  # fmt: skip
    b_ub = np.concatenate([hi_c, -lo_c, hi_v - tr, tr - lo_v])
    res = linprog([0, 0, 0, -1], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * 3 + [(None, 1)])
    x = res.x[:3]
    y = rot @ x + tr
    return float(np.min(np.concatenate([x - lo_c, hi_c - x, y - lo_v, hi_v - y])))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 4))
def test_sweep_points_is_the_union_of_moved_points(seed, k):
    rng = np.random.default_rng(seed)
    pts = rng.normal(scale=0.1, size=(200, 3))
    rot, tr = motions(seed, k)
    ref = VoxelSet.from_points(
        np.concatenate([pts @ r.T + t for r, t in zip(rot, tr, strict=True)]), DELTA
    )
    assert sweep_points(pts, rot, tr, DELTA) == ref


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 2))
def test_sweep_cells_outer_is_exact(seed, k):
    rng = np.random.default_rng(seed)
    ijk = np.unique(rng.integers(-2, 3, size=(3, 3)), axis=0)
    vox = VoxelSet.from_indices(ijk, DELTA)
    rot, tr = motions(seed, k)
    got = sweep_cells_outer(vox, rot, tr)
    # every voxel meeting a moved cell (LP, tolerance below the kernel's) is in the result ...
    lo, hi = got.index_bounds()
    span = np.stack(np.meshgrid(*[np.arange(a - 1, b + 2) for a, b in zip(lo, hi, strict=True)],
                                indexing="ij"), -1).reshape(-1, 3)  # fmt: skip
    inside = got.contains_indices(span)
    for v, isin in zip(span, inside, strict=True):
        pairs = [(c, r, t) for c in ijk for r, t in zip(rot, tr, strict=True)]
        if not isin:  # no cell's interior may reach a missing voxel's interior ...
            for c, r, t in pairs:
                if lp_meets(c, v, r, t, DELTA, -1e-9):  # LP says yes: check its point
                    assert deepest_common_point_margin(c, v, r, t, DELTA) <= 0.0, (v, c)
        else:  # ... and every result voxel meets a moved cell
            assert any(lp_meets(c, v, r, t, DELTA, 1e-9) for c, r, t in pairs), v
    # the moved sample points of every cell are inside
    g = (np.arange(5) / 4 - 0.5) * DELTA
    offs = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pts = (ijk[:, None, :] * DELTA + offs[None]).reshape(-1, 3)
    for r, t in zip(rot, tr, strict=True):
        assert got.contains(pts @ r.T + t).all()


def test_bad_motions_are_refused():
    vox = VoxelSet.from_indices([[0, 0, 0]], DELTA)
    with pytest.raises(ValueError, match="proper rotation"):
        sweep_cells_outer(vox, -np.eye(3)[None], np.zeros((1, 3)))
    with pytest.raises(ValueError, match="translations"):
        sweep_points(np.zeros((1, 3)), np.eye(3)[None], np.zeros((2, 3)), DELTA)
    with pytest.raises(ValueError, match="at least one"):
        sweep_points(np.zeros((1, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), DELTA)
    with pytest.raises(ValueError, match="finite"):
        sweep_points(np.full((1, 3), np.nan), np.eye(3)[None], np.zeros((1, 3)), DELTA)
    assert sweep_cells_outer(VoxelSet.empty(DELTA), np.eye(3)[None], np.zeros((1, 3))).is_empty


def test_the_identity_maps_a_set_onto_itself():
    rng = np.random.default_rng(3)
    vox = VoxelSet.from_indices(rng.integers(-5, 6, size=(40, 3)), DELTA)
    assert sweep_cells_outer(vox, np.eye(3)[None], np.zeros((1, 3))) == vox
    shift = np.array([[2 * DELTA, -DELTA, 0.0]])
    moved = sweep_cells_outer(vox, np.eye(3)[None], shift)
    assert moved == VoxelSet.from_indices(vox.to_indices() + [2, -1, 0], DELTA)


def rot_y(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.floats(-1.5, 1.5), st.floats(1e-4, 0.3))
def test_grown_cells_hold_every_rotation_of_the_interval(seed, a, w):
    """Cells rotated about an axis parallel to y by every angle of [a, a + w]: with the
    chord bound grow = 2 sin(w/4) at the middle angle, every moved point is inside (random
    points of the cells and their corners, 200 random angles and both ends)."""
    rng = np.random.default_rng(seed)
    ijk = rng.integers(-30, 31, size=(6, 3))
    vox = VoxelSet.from_indices(ijk, DELTA)
    c = np.array([rng.normal(scale=0.1), 0.0, rng.normal(scale=0.1)])  # an axis point
    mid = a + 0.5 * w
    y_axis = (c, np.array([0.0, 1.0, 0.0]))
    got = sweep_cells_outer(vox, rot_y(mid)[None], np.zeros((1, 3)), grow=[2 * np.sin(w / 4)],
                            axis=y_axis)  # fmt: skip
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    offs = np.concatenate([corners * (1 - 1e-9), rng.random((50, 3)) - 0.5])
    pts = (ijk[:, None, :] + offs[None]).reshape(-1, 3) * DELTA
    for phi in np.r_[a, a + w, a + w * rng.random(200)]:
        # R_mid·(Rot(φ - mid) about the axis through c): R_φ (p - c) + R_mid c
        moved = (pts - c) @ rot_y(phi).T + rot_y(mid) @ c
        assert got.contains(moved).all(), phi


def test_grow_is_refused_without_an_axis_or_when_negative():
    vox = VoxelSet.from_indices([[0, 0, 0]], DELTA)
    with pytest.raises(ValueError, match="axis"):
        sweep_cells_outer(vox, np.eye(3)[None], np.zeros((1, 3)), grow=[0.1])
    with pytest.raises(ValueError, match="grow"):
        sweep_cells_outer(vox, np.eye(3)[None], np.zeros((1, 3)), grow=[-0.1],
                          axis=(np.zeros(3), np.array([0.0, 1.0, 0.0])))  # fmt: skip
    # zero growth is the plain motion
    rng = np.random.default_rng(4)
    v = VoxelSet.from_indices(rng.integers(-5, 6, size=(30, 3)), DELTA)
    r = rot_y(0.4)[None]
    assert sweep_cells_outer(v, r, np.zeros((1, 3)), grow=[0.0],
                             axis=(np.zeros(3), np.array([0.0, 1.0, 0.0]))) == \
        sweep_cells_outer(v, r, np.zeros((1, 3)))  # fmt: skip


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 5), st.booleans())
def test_columns_give_the_cell_by_cell_result(seed, k, grown):
    """Motions keeping the y axis (the tilt's) take the column kernel: the same voxels as the
    cell-by-cell test, for sets with runs along y, gaps and a y translation."""
    rng = np.random.default_rng(seed)
    ijk = rng.integers(-6, 7, size=(300, 3))
    ijk = np.concatenate([ijk, ijk[:40] + [0, 1, 0], ijk[:40] + [0, 2, 0]])
    vox = VoxelSet.from_indices(ijk, DELTA)
    rot = np.array([rot_y(a) for a in rng.uniform(-1.6, 1.6, k)])
    rot[0] = rot_y(0.0) if seed % 3 == 0 else rot[0]
    tr = rng.normal(scale=0.03, size=(k, 3))
    tr[:, 1] = tr[0, 1] if seed % 2 else 0.0
    kw = {}
    if grown:
        axis = (np.array([rng.normal(scale=0.05), 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        kw = {"grow": rng.uniform(0, 0.02, k), "axis": axis}
    fast = sweep_cells_outer(vox, rot, tr, **kw)
    assert fast == sweep_cells_outer(vox, rot, tr, by_columns=False, **kw)
