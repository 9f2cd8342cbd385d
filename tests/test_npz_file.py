"""Verified npz files (coverings.npz_file) beyond the layer files (tests/test_store.py): saved
voxel sets (VoxelSet.save / load) and placement maps (save_map / load_map). Every damaged,
edited or stale file is refused with a CoveringFileError naming the file and saying which,
and a file that loads holds exactly what was saved. Fuzzed with hypothesis: truncations,
byte flips and insertions anywhere, edited metadata fields, edited arrays, zip members."""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coverings.npz_file import HASH_KEY, CoveringFileError, content_hash
from coverings.placement import MAP_SCHEMA_VERSION, load_map, save_map
from coverings.voxels import SCHEMA_VERSION, VoxelSet
from kinematics.config import load_scene
from tests.test_store import edited_meta, members, mutate_members, npy, rezip

HYP = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
KINDS = ("damaged", "edited", "stale")


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def workdir():
    d = Path(tempfile.mkdtemp(prefix="test_npz_file_"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def small_voxels() -> VoxelSet:
    rng = np.random.default_rng(1)
    return VoxelSet.from_points(rng.uniform(-0.1, 0.1, (300, 3)), 0.01, frame="frame1")


def small_map(scene):
    xs = np.linspace(-0.5, 0.5, 5)
    ys = np.linspace(-0.4, 0.4, 3)
    lams = np.array([0.0, 1.5])
    d = np.full((2, 5, 3), np.inf)
    d[:, 2, 1] = 0.0
    d[:, 1, 1] = 0.01
    d[1, 3, 2] = 0.2
    return xs, ys, lams, d


class Voxels:
    """A saved voxel set: write, load, compare."""

    name = "voxels"

    def write(self, path, scene):
        small_voxels().save(path, robot="tripod", delta_q=[0.1, 0.2])

    def load(self, path, scene):
        return VoxelSet.load(path, return_metadata=True)

    def same(self, a, b) -> bool:
        return a[0] == b[0] and a[0].frame == b[0].frame and a[1] == b[1]


class Map:
    """A saved placement map: write, load (with the scene's parameter check), compare."""

    name = "map"

    def write(self, path, scene):
        save_map(path, scene, *small_map(scene), 0.037, voxels="possible")

    def load(self, path, scene):
        return load_map(path, scene)

    def same(self, a, b) -> bool:
        return a["meta"] == b["meta"] and all(
            np.array_equal(a[k], b[k]) and a[k].dtype == b[k].dtype
            for k in ("x", "y", "lam", "distance", "verdict")
        )


FILES = {"voxels": Voxels(), "map": Map()}


@pytest.fixture(scope="module", params=sorted(FILES))
def saved(request, scene, workdir):
    """(kind, bytes of a saved file, its content as loaded back)."""
    kind = FILES[request.param]
    path = workdir / f"original_{kind.name}.npz"
    kind.write(path, scene)
    return kind, path.read_bytes(), kind.load(path, scene)


def meta_of(raw: bytes) -> dict:
    return json.loads(str(np.load(io.BytesIO(members(raw)["meta.npy"]))))


def with_meta(raw: bytes, meta: dict) -> bytes:
    mem = members(raw)
    mem["meta.npy"] = npy(np.array(json.dumps(meta)))
    return rezip(mem)


def arrays_of(raw: bytes) -> dict[str, np.ndarray]:
    return {n[:-4]: np.load(io.BytesIO(b)) for n, b in members(raw).items() if n != "meta.npy"}


def outcome(kind, raw: bytes, workdir: Path, scene):
    """Load ``raw``: the content, or the CoveringFileError (any other exception propagates
    and fails the test)."""
    path = workdir / f"{kind.name}.npz"
    path.write_bytes(raw)
    try:
        return kind.load(path, scene)
    except CoveringFileError as exc:
        msg = str(exc)
        assert str(path) in msg, msg  # names the file
        assert any(k in msg for k in KINDS), msg  # says damaged / edited / stale
        return exc


def assert_never_wrong(saved, raw: bytes, workdir: Path, scene) -> None:
    kind, _, original = saved
    got = outcome(kind, raw, workdir, scene)
    if not isinstance(got, CoveringFileError):
        assert kind.same(got, original), "a corrupted file loaded as different content"


def refused(saved, raw: bytes, workdir: Path, scene, what: str) -> str:
    got = outcome(saved[0], raw, workdir, scene)
    assert isinstance(got, CoveringFileError), "a corrupted file loaded"
    assert what in str(got), str(got)
    return str(got)


# ----------------------------------------------------------------------------- cases


def test_round_trip_carries_the_content_hash(saved, scene, workdir):
    kind, raw, content = saved
    meta = meta_of(raw)
    assert meta[HASH_KEY] == content_hash(meta, arrays_of(raw))
    assert kind.same(outcome(kind, raw, workdir, scene), content)
    want = MAP_SCHEMA_VERSION if kind.name == "map" else SCHEMA_VERSION
    assert meta["schema_version"] == want == 2


def test_flipped_compressed_bytes_are_damage_not_a_zlib_error(saved, scene, workdir):
    _, raw, _ = saved
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        info = max(zf.infolist(), key=lambda i: i.compress_size)
    off = info.header_offset
    name_len, extra_len = (int.from_bytes(raw[off + o : off + o + 2], "little") for o in (26, 28))
    start = off + 30 + name_len + extra_len + info.compress_size // 2
    bad = bytearray(raw)
    for i in range(start, start + 4):
        bad[i] ^= 0xFF
    refused(saved, bytes(bad), workdir, scene, "damaged")


def test_hand_edited_metadata_and_arrays_are_caught(saved, scene, workdir):
    kind, raw, _ = saved
    for key, value in [("delta", 0.004), ("frame", "frame0"), ("threshold", 0.05)]:
        meta = meta_of(raw)
        meta[key] = value
        refused(saved, with_meta(raw, meta), workdir, scene, "edited or damaged")
    name = "runs" if kind.name == "voxels" else "distance"
    mem = members(raw)
    a = arrays_of(raw)[name].copy()
    a.reshape(-1)[-1] += 1 if a.dtype.kind == "i" else 0.001
    mem[f"{name}.npy"] = npy(a)
    refused(saved, rezip(mem), workdir, scene, "edited or damaged")


def test_old_format_without_hash_is_stale(saved, scene, workdir):
    _, raw, _ = saved
    meta = meta_of(raw)
    del meta[HASH_KEY]
    meta["schema_version"] = 1
    msg = refused(saved, with_meta(raw, meta), workdir, scene, "stale")
    assert "version 1" in msg
    meta["schema_version"] = 2  # a current-version file that lost its hash was edited
    refused(saved, with_meta(raw, meta), workdir, scene, "edited or damaged")


def test_missing_and_foreign_files(saved, scene, workdir):
    kind = saved[0]
    with pytest.raises(CoveringFileError, match="missing"):
        kind.load(workdir / "nope.npz", scene)
    refused(saved, b"hello", workdir, scene, "damaged")
    np.savez_compressed(workdir / "other.npz", meta=np.array('{"schema": "x"}'))
    with pytest.raises(CoveringFileError, match="not a"):
        kind.load(workdir / "other.npz", scene)
    arrs = arrays_of(saved[1])  # a pickled object array is never unpickled
    np.savez(workdir / "p.npz", meta=np.array([{"evil": 1}], dtype=object), **arrs)
    with pytest.raises(CoveringFileError, match="damaged"):
        kind.load(workdir / "p.npz", scene)


def test_stale_map_names_the_parameters(scene, workdir):
    other = dataclasses.replace(scene, serial=dataclasses.replace(scene.serial, base_height=-0.4))
    path = workdir / "stale_map.npz"
    save_map(path, other, *small_map(other), 0.037)
    with pytest.raises(CoveringFileError, match=r"stale — computed from other tripod/serial"):
        load_map(path, scene)
    assert load_map(path)["meta"]["scene"] == other.name  # without a scene: no parameter check


def test_forged_map_structure_is_damage(scene, workdir):
    """Re-hashed edits (a forger's file): the structural checks still refuse them."""
    path = workdir / "forged.npz"
    save_map(path, scene, *small_map(scene), 0.037)
    raw = path.read_bytes()
    for name, edit in [
        ("verdict", lambda a: np.where(a == 2, 1, a).astype(np.int8)),
        ("distance", lambda a: a[:, :-1]),
        ("x", lambda a: a.astype(np.float32)),
        ("lam", lambda a: np.where(a > 1, np.nan, a)),
        ("distance", lambda a: np.where(a > 0.1, -0.5, a)),
    ]:
        arrs = arrays_of(raw)
        arrs[name] = edit(arrs[name])
        meta = meta_of(raw)
        meta[HASH_KEY] = content_hash(meta, arrs)
        mem = {f"{k}.npy": npy(v) for k, v in arrs.items()} | {
            "meta.npy": npy(np.array(json.dumps(meta)))
        }
        path.write_bytes(rezip(mem))
        with pytest.raises(CoveringFileError, match="damaged"):
            load_map(path, scene)


# ----------------------------------------------------------------------------- fuzz


@HYP
@given(data=st.data())
def test_fuzz_truncations(saved, scene, workdir, data):
    raw = saved[1]
    a = data.draw(st.integers(0, len(raw) - 1), label="start")
    b = data.draw(st.integers(a, len(raw)), label="end")
    how = data.draw(st.sampled_from(["prefix", "suffix", "cut"]))
    cut = {"prefix": raw[:b], "suffix": raw[a:], "cut": raw[:a] + raw[b:]}[how]
    if cut != raw:
        assert_never_wrong(saved, cut, workdir, scene)


@HYP
@given(data=st.data())
def test_fuzz_byte_flips_anywhere(saved, scene, workdir, data):
    raw = saved[1]
    bad = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 8), label="flips")):
        bad[data.draw(st.integers(0, len(raw) - 1))] ^= data.draw(st.integers(1, 255))
    assert_never_wrong(saved, bytes(bad), workdir, scene)


@HYP
@given(data=st.data())
def test_fuzz_inserted_bytes(saved, scene, workdir, data):
    raw = saved[1]
    i = data.draw(st.integers(0, len(raw)))
    junk = data.draw(st.binary(min_size=1, max_size=64))
    assert_never_wrong(saved, raw[:i] + junk + raw[i:], workdir, scene)


@HYP
@given(data=st.data())
def test_fuzz_edited_metadata_fields(saved, scene, workdir, data):
    kind, raw, content = saved
    meta = meta_of(raw)
    new = edited_meta(data, meta)
    got = outcome(kind, with_meta(raw, new), workdir, scene)
    if json.dumps(new, sort_keys=True) == json.dumps(meta, sort_keys=True):
        assert kind.same(got, content)
    else:
        assert isinstance(got, CoveringFileError) and "edited or damaged" in str(got), got


@HYP
@given(data=st.data())
def test_fuzz_edited_arrays(saved, scene, workdir, data):
    kind, raw, _ = saved
    arrs = arrays_of(raw)
    name = data.draw(st.sampled_from(sorted(arrs)), label="array")
    old = arrs[name]
    how = data.draw(st.sampled_from(["shift", "element", "drop", "append", "dtype", "flatten"]))
    a = old.copy()
    if how == "shift":
        a = a + data.draw(st.integers(-3, 3).filter(bool))
    elif how == "element" and a.size:
        a.reshape(-1)[data.draw(st.integers(0, a.size - 1))] += data.draw(
            st.integers(-5, 5).filter(bool)
        )
    elif how == "drop" and a.shape and a.shape[0]:
        a = np.delete(a, data.draw(st.integers(0, a.shape[0] - 1)), axis=0)
    elif how == "append" and a.shape:
        a = np.concatenate([a, a[-1:] if a.shape[0] else np.zeros((1, *a.shape[1:]), a.dtype)])
    elif how == "dtype":
        a = a.astype(data.draw(st.sampled_from(["<i4", ">i8", "<f8", "<f4", "i1"])))
    elif how == "flatten":
        a = a.reshape(-1)
    if np.array_equal(a, old, equal_nan=True) and a.dtype == old.dtype and a.shape == old.shape:
        return
    mem = members(raw)
    mem[f"{name}.npy"] = npy(a)
    got = outcome(kind, rezip(mem), workdir, scene)
    assert isinstance(got, CoveringFileError), "an edited array loaded"
    assert "damaged" in str(got), str(got)


@HYP
@given(data=st.data())
def test_fuzz_zip_members_removed_added(saved, scene, workdir, data):
    kind, raw, content = saved
    how, mutated = mutate_members(raw, data, "runs2.npy")
    got = outcome(kind, mutated, workdir, scene)
    if how == "reorder":  # the same content in another member order is the same file
        assert kind.same(got, content)
    else:
        assert isinstance(got, CoveringFileError), "a file with other members loaded"


@HYP
@given(data=st.data())
def test_fuzz_forged_metadata_raises_only_covering_file_error(saved, scene, workdir, data):
    """Edits re-hashed (a forger's file, the hash cannot catch it): every malformed field
    still gives a CoveringFileError, never another exception."""
    kind, raw, _ = saved
    meta = edited_meta(data, meta_of(raw))
    meta[HASH_KEY] = content_hash(meta, arrays_of(raw))
    outcome(kind, with_meta(raw, meta), workdir, scene)
