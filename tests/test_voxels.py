"""VoxelSet against the naive Python-set reference, plus structure, transform and I/O checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coverings.voxels as vx
from coverings.npz_file import CoveringFileError, write_verified
from coverings.voxels import INDEX_MAX, INDEX_MIN, VoxelSet

try:
    from . import naive_voxels as nv
except ImportError:  # tests/ is not a package: pytest puts it on sys.path
    import naive_voxels as nv

HYP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
DELTAS = [0.01, 0.005, 0.0125, 0.1, 1.0 / 3.0]


# ---------------------------------------------------------------------------- strategies


coord = st.integers(-7, 7)
scattered = st.lists(st.tuples(coord, coord, coord), max_size=60)


@st.composite
def run_sets(draw) -> list[tuple[int, int, int]]:
    """Voxels given as z runs in a few columns, incl. long, negative and adjacent runs."""
    out: list[tuple[int, int, int]] = []
    for _ in range(draw(st.integers(0, 6))):
        i, j = draw(st.integers(-3, 3)), draw(st.integers(-3, 3))
        k0 = draw(st.integers(-40, 40))
        n = draw(st.integers(1, 30))
        out += [(i, j, k) for k in range(k0, k0 + n)]
        if draw(st.booleans()):  # an adjacent run that must merge
            out += [(i, j, k) for k in range(k0 + n, k0 + n + draw(st.integers(1, 5)))]
    return out


voxel_lists = st.one_of(
    scattered, run_sets(), st.just([]), st.tuples(coord, coord, coord).map(lambda v: [v])
)


def make(vs: list[tuple[int, int, int]], delta: float = 0.01) -> VoxelSet:
    return VoxelSet.from_indices(np.array(vs, dtype=np.int64).reshape(-1, 3), delta)


def check_invariants(v: VoxelSet) -> None:
    xs, x_ptr, ys, y_ptr, runs = v.xs, v.x_ptr, v.ys, v.y_ptr, v.runs
    for a in (xs, x_ptr, ys, y_ptr, runs):
        assert a.dtype == np.int64 and a.flags.c_contiguous and not a.flags.writeable
    assert runs.ndim == 2 and runs.shape[1] == 2
    assert len(x_ptr) == len(xs) + 1 and len(y_ptr) == len(ys) + 1
    assert x_ptr[0] == 0 and x_ptr[-1] == len(ys) and y_ptr[0] == 0 and y_ptr[-1] == len(runs)
    assert np.all(np.diff(xs) > 0), "x ascending"
    assert np.all(np.diff(x_ptr) > 0) and np.all(np.diff(y_ptr) > 0), "no empty rows/columns"
    for a in range(len(xs)):
        assert np.all(np.diff(ys[x_ptr[a] : x_ptr[a + 1]]) > 0), "y ascending per x"
    assert np.all(runs[:, 1] >= runs[:, 0])
    for c in range(len(ys)):
        r = runs[y_ptr[c] : y_ptr[c + 1]]
        assert np.all(r[1:, 0] > r[:-1, 1] + 1), "runs sorted, disjoint and maximal"
    assert v.count == int((runs[:, 1] - runs[:, 0] + 1).sum())
    assert v.n_runs == len(runs)


def assert_matches(v: VoxelSet, s: set) -> None:
    check_invariants(v)
    assert v.count == len(s)
    np.testing.assert_array_equal(v.to_indices(), nv.sorted_indices(s))
    np.testing.assert_array_equal(v.runs_table(), np.array(nv.runs(s), np.int64).reshape(-1, 4))
    assert v.is_empty == (not s)


# ---------------------------------------------------------------------------- construction


@HYP
@given(voxel_lists)
def test_from_indices_matches_naive(vs):
    s = nv.from_indices(vs)
    v = make(vs)
    assert_matches(v, s)
    # duplicates and order do not matter
    assert make(vs[::-1] + vs) == v


@HYP
@given(
    st.lists(st.tuples(*[st.floats(-0.2, 0.2, allow_nan=False)] * 3), max_size=80),
    st.sampled_from(DELTAS),
)
def test_from_points_matches_naive(pts, delta):
    p = np.array(pts, np.float64).reshape(-1, 3)
    v = VoxelSet.from_points(p, delta)
    assert_matches(v, nv.from_points(p, delta))
    assert v.delta == delta
    assert np.all(v.contains(p))


def test_rounding_convention():
    d = 0.01
    v = VoxelSet.from_points([[0.0, 0.0049, -0.0049], [0.0051, -0.0051, 0.0149]], d)
    np.testing.assert_array_equal(v.to_indices(), [[0, 0, 0], [1, -1, 1]])
    np.testing.assert_allclose(v.to_points(), v.to_indices() * d)
    # centres round-trip exactly, including far from the origin
    ijk = np.array([[0, 0, 0], [-1, 5, 7], [INDEX_MAX, INDEX_MIN, 12345]])
    w = VoxelSet.from_indices(ijk, d)
    assert VoxelSet.from_points(w.to_points(), d) == w


def test_range_and_value_errors():
    with pytest.raises(ValueError, match="outside"):
        VoxelSet.from_indices([[INDEX_MAX + 1, 0, 0]], 0.01)
    with pytest.raises(ValueError, match="outside"):
        VoxelSet.from_indices([[0, INDEX_MIN - 1, 0]], 0.01)
    with pytest.raises(ValueError, match="outside"):
        VoxelSet.from_points([[0.0, 0.0, 1e5]], 0.01)
    with pytest.raises(ValueError, match="non-finite"):
        VoxelSet.from_points([[0.0, np.nan, 0.0]], 0.01)
    with pytest.raises(ValueError, match="delta"):
        VoxelSet.from_points([[0.0, 0.0, 0.0]], 0.0)
    with pytest.raises(ValueError, match="delta"):
        VoxelSet.empty(float("nan"))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        VoxelSet.from_points(np.zeros((4, 2)), 0.01)
    with pytest.raises(ValueError, match="integer"):
        VoxelSet.from_indices(np.zeros((2, 3)), 0.01)
    with pytest.raises(TypeError):
        VoxelSet()


def test_empty():
    e = VoxelSet.empty(0.02, frame="world")
    check_invariants(e)
    assert e.is_empty and e.count == 0 and e.n_runs == 0 and e.volume == 0.0 and not e
    assert e.to_indices().shape == (0, 3) and e.to_points().shape == (0, 3)
    assert e.runs_table().shape == (0, 4)
    assert VoxelSet.from_points(np.zeros((0, 3)), 0.02) == e
    assert VoxelSet.from_indices([], 0.02) == e
    assert not e.contains([[0.0, 0.0, 0.0]]).any()
    mask, org = e.to_dense()
    assert mask.shape == (0, 0, 0) and VoxelSet.from_dense(mask, org, 0.02) == e
    with pytest.raises(ValueError, match="empty"):
        e.bounds()


def test_immutable():
    v = make([(0, 0, 0), (0, 0, 1)])
    with pytest.raises(AttributeError):
        v.delta = 1.0
    with pytest.raises(AttributeError):
        v._runs = None
    with pytest.raises(ValueError):
        v.runs[0, 0] = 5
    assert v.frame is None and v.with_frame("base").frame == "base"


def test_eq_hash_repr():
    a = make([(0, 0, 0), (1, 2, 3)], 0.005)
    b = make([(1, 2, 3), (0, 0, 0)], 0.005)
    assert a == b and hash(a) == hash(b)
    assert a != make([(0, 0, 0), (1, 2, 3)], 0.01)
    assert a != make([(0, 0, 0)], 0.005)
    assert a == a.with_frame("base")  # frame label is not compared
    r = repr(a.with_frame("base"))
    assert "count=2" in r and "runs=2" in r and "5 mm" in r and "base" in r
    import pickle

    assert pickle.loads(pickle.dumps(a)) == a


# ---------------------------------------------------------------------------- set algebra


@HYP
@given(voxel_lists, voxel_lists)
def test_set_operations_match_naive(va, vb):
    a, b = make(va), make(vb)
    sa, sb = nv.from_indices(va), nv.from_indices(vb)
    assert_matches(a | b, sa | sb)
    assert_matches(a & b, sa & sb)
    assert_matches(a - b, sa - sb)
    assert_matches(b - a, sb - sa)
    assert a.union(b) == b.union(a) and a.intersection(b) == b.intersection(a)
    assert (a - b).issubset(a) and (a & b).issubset(b)


def test_set_operations_need_same_delta_and_frame():
    a = make([(0, 0, 0)], 0.01)
    b = make([(0, 0, 0)], 0.02)
    with pytest.raises(ValueError, match=r"0\.01.*0\.02"):
        _ = a | b
    with pytest.raises(ValueError, match="10 mm.*20 mm"):
        a.intersection(b)
    with pytest.raises(ValueError, match="frames"):
        a.with_frame("base").difference(a.with_frame("tool"))
    assert (a.with_frame("base") | a).frame == "base"
    with pytest.raises(TypeError):
        a.union({(0, 0, 0)})


def test_adjacent_runs_merge_across_operations():
    a = make([(0, 0, k) for k in range(0, 5)])
    b = make([(0, 0, k) for k in range(5, 9)])
    u = a | b
    np.testing.assert_array_equal(u.runs, [[0, 8]])
    d = u - make([(0, 0, 4)])
    np.testing.assert_array_equal(d.runs, [[0, 3], [5, 8]])
    assert (d | make([(0, 0, 4)])).n_runs == 1


# ---------------------------------------------------------------------------- queries


@HYP
@given(voxel_lists, st.sampled_from(DELTAS), st.integers(0, 2**31))
def test_contains_matches_naive(vs, delta, seed):
    s = nv.from_indices(vs)
    v = make(vs, delta)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-9 * delta, 9 * delta, size=(200, 3))
    if vs:  # points near known voxels, including the cell faces
        c = np.array(vs, float)[rng.integers(0, len(vs), 100)] * delta
        q = np.concatenate([q, c + rng.uniform(-0.5, 0.5, (100, 3)) * delta, c - 0.5 * delta])
    q = np.concatenate([q, [[np.nan, 0, 0], [np.inf, 0, 0], [1e30, 0, 0]]])
    np.testing.assert_array_equal(v.contains(q), nv.contains(s, q, delta))
    ijk = rng.integers(-8, 8, size=(300, 3))
    np.testing.assert_array_equal(v.contains_indices(ijk), [tuple(r) in s for r in ijk])


@HYP
@given(voxel_lists.filter(bool), st.sampled_from(DELTAS))
def test_count_volume_bounds(vs, delta):
    s = nv.from_indices(vs)
    v = make(vs, delta)
    assert v.count == len(s) == len(v)
    assert v.volume == pytest.approx(len(s) * delta**3, rel=1e-12)
    lo, hi = v.bounds()
    nlo, nhi = nv.bounds(s, delta)
    np.testing.assert_allclose(lo, nlo, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, nhi, rtol=0, atol=1e-12)


@HYP
@given(voxel_lists)
def test_dense_round_trip(vs):
    v = make(vs)
    mask, org = v.to_dense()
    if vs:
        nmask, norg = nv.dense(nv.from_indices(vs))
        np.testing.assert_array_equal(mask, nmask)
        np.testing.assert_array_equal(org, norg)
    assert VoxelSet.from_dense(mask, org, v.delta) == v


@HYP
@given(
    st.tuples(st.integers(1, 6), st.integers(1, 6), st.integers(1, 9)),
    st.tuples(*[st.integers(-20, 20)] * 3),
    st.floats(0.0, 1.0),
    st.integers(0, 2**31),
)
def test_from_dense_matches_naive(shape, origin, p, seed):
    mask = np.random.default_rng(seed).random(shape) < p
    org = np.array(origin, np.int64)
    v = VoxelSet.from_dense(mask, org, 0.01)
    assert_matches(v, nv.from_dense(mask, org))
    # non-contiguous input is fine
    v2 = VoxelSet.from_dense(np.asfortranarray(mask), org, 0.01)
    assert v2 == v


def test_from_dense_errors():
    with pytest.raises(ValueError, match="boolean"):
        VoxelSet.from_dense(np.zeros((2, 2, 2), np.uint8), [0, 0, 0], 0.01)
    with pytest.raises(ValueError, match="3-D"):
        VoxelSet.from_dense(np.zeros((2, 2), bool), [0, 0, 0], 0.01)
    with pytest.raises(ValueError, match="origin"):
        VoxelSet.from_dense(np.zeros((2, 2, 2), bool), [0, 0], 0.01)
    with pytest.raises(ValueError, match="outside"):
        VoxelSet.from_dense(np.zeros((2, 2, 2), bool), [INDEX_MAX, 0, 0], 0.01)


@HYP
@given(voxel_lists, st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 2.3]))
def test_dilated_matches_naive(vs, q):
    delta = 0.01
    v = make(vs, delta)
    r = q * delta
    assert_matches(v.dilated(r), nv.dilated(nv.from_indices(vs), r / delta))


def test_from_arrays_validation():
    v = make([(0, 0, 0), (0, 0, 1), (0, 0, 5), (2, 1, 0)])
    args = [np.array(a) for a in (v.xs, v.x_ptr, v.ys, v.y_ptr, v.runs)]
    assert VoxelSet.from_arrays(*args, v.delta) == v
    bad = [a.copy() for a in args]
    bad[4][1, 0] = 2  # run [2,5] adjacent to [0,1]
    with pytest.raises(ValueError, match="maximal"):
        VoxelSet.from_arrays(*bad, v.delta)
    bad = [a.copy() for a in args]
    bad[1][-1] = 7
    with pytest.raises(ValueError, match="pointers"):
        VoxelSet.from_arrays(*bad, v.delta)
    bad = [a.copy() for a in args]
    bad[0] = bad[0][::-1].copy()
    with pytest.raises(ValueError, match="ascending"):
        VoxelSet.from_arrays(*bad, v.delta)


# ---------------------------------------------------------------------------- transformed()


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def block(lo, hi, delta=0.01) -> VoxelSet:
    lo, hi = np.array(lo), np.array(hi)
    mask = np.ones(hi - lo + 1, bool)
    return VoxelSet.from_dense(mask, lo, delta)


@HYP
@given(voxel_lists, st.integers(1, 3))
def test_transformed_identity(vs, n):
    v = make(vs)
    assert v.transformed(np.eye(3), np.zeros(3), subsample=n) == v
    # a translation by whole voxels is exact too
    t = np.array([3, -2, 5]) * v.delta
    assert v.transformed(np.eye(3), t, subsample=n) == make(
        [(i + 3, j - 2, k + 5) for i, j, k in vs]
    )


def test_transformed_rot90_block_exact():
    v = block((2, -3, 1), (5, 0, 2))
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    w = v.transformed(rz, np.zeros(3), frame="base")
    expect = VoxelSet.from_indices([(-j, i, k) for i, j, k in v.to_indices()], v.delta)
    assert w == expect and w.frame == "base"
    # with a translation and about another axis
    rx = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    t = np.array([0.1, -0.2, 0.05])
    w = v.transformed(rx, t, subsample=3)
    shift = np.round(t / v.delta).astype(int)
    expect = VoxelSet.from_indices([(i, -k, j) for i, j, k in v.to_indices()] + shift, v.delta)
    assert w == expect


def sub_points(v: VoxelSet, n: int) -> np.ndarray:
    g = ((np.arange(n) + 0.5) / n - 0.5) * v.delta
    offs = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return (v.to_points()[:, None, :] + offs[None]).reshape(-1, 3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_transformed_random_rotation(seed):
    """Samples covered; rigorous inclusion bounds; volume excess within the surface-layer band.

    Inclusions: every result voxel contains a transformed sample, so its centre lies within
    √3δ/2 of the rotated block; conversely, with subsample ≥ 2 the sample covering radius
    √3δ/4 is < δ/2, so every voxel whose inscribed ball lies in the rotated block is hit.

    Volume: to first order the excess is S·δ·w, S the block surface and w the mean inclusion
    depth (in δ) beyond a face: w = 1/2 - 1/(2n) = 0.25 for faces aligned with the grid and
    n = 2, up to |ν|₁/2 ≤ √3/2 for dense sampling of a face with normal ν. Measured over 20
    random rotations: w = 0.32-0.40 (edges add a little), so we require 0.2 < ΔV/(Sδ) < √3/2.
    """
    rng = np.random.default_rng(seed)
    d = 0.01
    L = np.array([14, 10, 8])
    v = block((0, 0, 0), L - 1, d)
    R = random_rotation(rng)
    t = rng.uniform(-0.3, 0.3, 3)
    n = 2
    w = v.transformed(R, t, subsample=n)
    check_invariants(w)
    # 1. every transformed sub-cell sample lies in the result (same arithmetic as the kernel)
    p = sub_points(v, n)
    y = np.stack(
        [R[a, 0] * p[:, 0] + R[a, 1] * p[:, 1] + R[a, 2] * p[:, 2] + t[a] for a in range(3)], 1
    )
    assert w.contains(y).all()
    # 2. rigorous inclusions, checked on voxel centres mapped back into the block frame
    half = L * d / 2
    c_block = R @ ((L - 1) * d / 2) + t  # block cells span [-d/2, (L - 1/2) d]
    lo, hi = w.index_bounds()
    g = [np.arange(lo[a] - 3, hi[a] + 4) for a in range(3)]
    cand = np.stack(np.meshgrid(*g, indexing="ij"), -1).reshape(-1, 3)
    local = np.abs((cand * d - c_block) @ R)  # block-frame offsets from the block centre
    inner = cand[(local <= half - d / 2).all(1)]
    dist_out = np.linalg.norm(np.maximum(local - half, 0.0), axis=1)
    outer = cand[dist_out <= np.sqrt(3) * d / 2 + 1e-12]
    assert w.contains_indices(inner).all(), "holes inside the rotated block"
    assert w.issubset(VoxelSet.from_indices(outer, d)), "voxel farther than √3δ/2 from block"
    # 3. volume excess within the surface-layer band
    area = 2 * (L[0] * L[1] + L[1] * L[2] + L[0] * L[2]) * d * d
    ratio = (w.volume - v.volume) / (area * d)
    assert 0.2 < ratio < np.sqrt(3) / 2, ratio


def test_transformed_chunked_equals_single(monkeypatch):
    rng = np.random.default_rng(5)
    v = make([tuple(r) for r in rng.integers(-6, 6, (300, 3))])
    R, t = random_rotation(rng), rng.normal(size=3) * 0.01
    ref = v.transformed(R, t, subsample=2)
    monkeypatch.setattr(vx, "_CHUNK_KEYS", 64)
    assert v.transformed(R, t, subsample=2) == ref


def test_transformed_errors():
    v = make([(0, 0, 0)])
    with pytest.raises(ValueError, match="rotation"):
        v.transformed(np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="rotation"):
        v.transformed(2 * np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"\(3,3\)"):
        v.transformed(np.eye(2), np.zeros(3))
    with pytest.raises(ValueError, match="subsample"):
        v.transformed(np.eye(3), np.zeros(3), subsample=0)
    with pytest.raises(ValueError, match="outside"):
        v.transformed(np.eye(3), np.array([1e5, 0.0, 0.0]))
    assert VoxelSet.empty(0.01).transformed(np.eye(3), np.ones(3)).is_empty


# ---------------------------------------------------------------------------- persistence


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    v = make([tuple(r) for r in rng.integers(-30, 30, (500, 3))], 0.005).with_frame("tripod_base")
    path = tmp_path / "ws.npz"
    v.save(path, robot="tripod", delta_q=[0.1, 0.2], note="é")
    w, meta = VoxelSet.load(path, return_metadata=True)
    assert w == v and w.frame == "tripod_base" and w.delta == 0.005
    assert meta == {"robot": "tripod", "delta_q": [0.1, 0.2], "note": "é"}
    full = VoxelSet.read_metadata(path)
    assert full["schema_version"] == vx.SCHEMA_VERSION and full["units"] == "m"
    assert full["delta"] == 0.005 and full["count"] == v.count
    check_invariants(VoxelSet.load(path))
    e = VoxelSet.empty(0.01)
    e.save(tmp_path / "e.voxels")  # the exact path is used, no suffix appended
    assert VoxelSet.load(tmp_path / "e.voxels") == e
    with pytest.raises(ValueError, match="JSON"):
        v.save(tmp_path / "x.npz", bad=object())


def _arrays(v: VoxelSet) -> dict:
    return {k: np.array(getattr(v, k)) for k in ("xs", "x_ptr", "ys", "y_ptr", "runs")}


def _meta(v: VoxelSet, **over) -> dict:
    m = {
        "schema": "multirobot.voxelset",
        "schema_version": vx.SCHEMA_VERSION,
        "units": "m",
        "delta": v.delta,
        "frame": None,
        "count": v.count,
        "n_runs": v.n_runs,
        "user": {},
    }
    m.update(over)
    return m


def test_load_damaged_files(tmp_path):
    """Corrupted bytes and edits are caught by the content hash (fuzzed in
    tests/test_npz_file.py); files re-hashed after an edit (``write_verified``, a forger's
    file) still meet the structural checks. Every problem is a CoveringFileError."""
    v = make([(0, 0, 0), (0, 0, 1), (0, 0, 5), (2, 1, 0), (2, 3, 3)])
    good = tmp_path / "good.npz"
    v.save(good)
    data = good.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(CoveringFileError, match="trunc.npz: damaged"):
        VoxelSet.load(tmp_path / "trunc.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(CoveringFileError, match="damaged"):
        VoxelSet.load(tmp_path / "text.npz")
    # unhashed (older format or hand-made)
    np.savez_compressed(tmp_path / "old.npz", meta=np.array(json.dumps(_meta(v, schema_version=1))),
                        **_arrays(v))  # fmt: skip
    with pytest.raises(CoveringFileError, match="stale — voxel file format version 1"):
        VoxelSet.load(tmp_path / "old.npz")
    # missing key
    arrs = _arrays(v)
    del arrs["runs"]
    write_verified(tmp_path / "miss.npz", _meta(v), arrs)
    with pytest.raises(CoveringFileError, match=r"members missing.*runs"):
        VoxelSet.load(tmp_path / "miss.npz")
    # wrong schema version / name / units / delta / count
    for name, over, msg in [
        ("ver", {"schema_version": 99}, "stale — voxel file format version 99"),
        ("name", {"schema": "other"}, "not a voxel file"),
        ("units", {"units": "mm"}, "units"),
        ("delta", {"delta": -1.0}, "delta"),
        ("count", {"count": 999}, "count"),
        ("user", {"user": [1]}, "user"),
        ("frame", {"frame": 3}, "frame"),
    ]:
        write_verified(tmp_path / f"{name}.npz", _meta(v, **over), _arrays(v))
        with pytest.raises(CoveringFileError, match=msg):
            VoxelSet.load(tmp_path / f"{name}.npz")
    # corrupted pointer arrays and runs
    for key, fix, msg in [
        ("x_ptr", lambda a: a.__setitem__(-1, a[-1] + 1), "pointers"),
        ("y_ptr", lambda a: a.__setitem__(1, 0), "y_ptr|pointers"),
        ("x_ptr", lambda a: np.delete(a, 0), "x_ptr"),
        ("runs", lambda a: a.__setitem__((0, 1), 7), "maximal|sorted"),
        ("ys", lambda a: a.astype(np.float64), "integer"),
    ]:
        arrs = _arrays(v)
        out = fix(arrs[key])
        if out is not None:
            arrs[key] = out
        write_verified(tmp_path / "bad.npz", _meta(v), arrs)
        with pytest.raises(CoveringFileError, match=msg):
            VoxelSet.load(tmp_path / "bad.npz")
    # metadata that is not JSON
    np.savez_compressed(tmp_path / "js.npz", meta=np.array("{not json"), **_arrays(v))
    with pytest.raises(CoveringFileError, match="JSON|metadata"):
        VoxelSet.load(tmp_path / "js.npz")
    with pytest.raises(CoveringFileError, match="missing"):
        VoxelSet.load(tmp_path / "nope.npz")


def test_load_refuses_pickle(tmp_path):
    v = make([(0, 0, 0)])
    arrs = _arrays(v)
    np.savez(tmp_path / "p.npz", meta=np.array([{"evil": 1}], dtype=object), **arrs)
    with pytest.raises(CoveringFileError, match="damaged"):
        VoxelSet.load(tmp_path / "p.npz")


# ---------------------------------------------------------------------------- large sets


@pytest.mark.slow
def test_large_from_points_and_union():
    """10^7 points and 10^6-voxel unions (sizes, not times: speed is measured in bench/)."""
    rng = np.random.default_rng(0)
    p = rng.normal(size=(10**7, 3)) * 0.3
    v = VoxelSet.from_points(p, 0.005)
    assert v.count > 6e6
    assert v.contains(p[::1000]).all()
    a = VoxelSet.from_indices(rng.integers(-100, 100, (10**6, 3)), 0.01)
    b = VoxelSet.from_indices(rng.integers(-100, 100, (10**6, 3)), 0.01)
    u = a | b
    assert u.count == len(np.unique(np.concatenate([a.to_indices(), b.to_indices()]), axis=0))
