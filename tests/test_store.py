"""Layer files (coverings.store): every damaged, edited or stale file is refused with a
:class:`CoveringFileError` naming the file and saying which, and a file that loads holds
exactly what was saved. Fuzzed with hypothesis: truncations, byte flips and insertions
anywhere, edited metadata fields, shifted/edited arrays, zip members removed/added."""

from __future__ import annotations

import copy
import dataclasses
import io
import json
import shutil
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coverings.store as store
from coverings.store import (
    HASH_KEY,
    LAYERS,
    CoveringFileError,
    Layer,
    content_hash,
    default_directory,
    layer_path,
    load_layer,
    load_layers,
    save_layer,
)
from coverings.voxels import VoxelSet
from kinematics.config import load_scene

HYP = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
KINDS = ("damaged", "edited", "stale")


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def small_layer(name: str = "tripod_workspace", seed: int = 0) -> Layer:
    """A few hundred voxels in two parts, with metadata like the tool writes."""
    rng = np.random.default_rng(seed)
    frame = LAYERS[name][0]
    pts = rng.uniform(-0.1, 0.1, (400, 3)) + (0.0, 0.0, 0.5)
    inner = VoxelSet.from_points(pts[:250], 0.01, frame=frame)
    boundary = VoxelSet.from_points(pts[250:], 0.01, frame=frame) - inner
    meta = {"constraints": {"det_sign": 1, "joint_angles": True}, "figures": {"n": 3}}
    return Layer(name, frame, inner, boundary, meta)


@pytest.fixture(scope="module")
def workdir():
    d = Path(tempfile.mkdtemp(prefix="test_store_"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="module")
def saved(scene, workdir):
    """(bytes of a saved small layer, the layer as loaded back)."""
    path = workdir / "original.npz"
    save_layer(small_layer(), path, scene)
    return path.read_bytes(), load_layer(path, scene, name="tripod_workspace")


@pytest.fixture(scope="module")
def shipped(scene):
    """(bytes, loaded layer) of the shipped tripod_workspace.npz (the issue's example)."""
    path = layer_path(scene, "tripod_workspace", default_directory(scene))
    return path.read_bytes(), load_layer(path, scene, name="tripod_workspace")


# ----------------------------------------------------------------------------- helpers


def members(raw: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def rezip(items) -> bytes:
    """A zip of (name, bytes) items (a dict or a list, duplicates allowed), deflated."""
    buf = io.BytesIO()
    pairs = items.items() if isinstance(items, dict) else items
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Duplicate name": wanted here
        for n, b in pairs:
            zf.writestr(n, b)
    return buf.getvalue()


def npy(a) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(a), allow_pickle=False)
    return buf.getvalue()


def meta_of(raw: bytes) -> dict:
    return json.loads(str(np.load(io.BytesIO(members(raw)["meta.npy"]))))


def with_meta(raw: bytes, meta: dict) -> bytes:
    mem = members(raw)
    mem["meta.npy"] = npy(np.array(json.dumps(meta)))
    return rezip(mem)


def with_array(raw: bytes, name: str, a) -> bytes:
    mem = members(raw)
    mem[f"{name}.npy"] = npy(a)
    return rezip(mem)


def arrays_of(raw: bytes) -> dict[str, np.ndarray]:
    return {n[:-4]: np.load(io.BytesIO(b)) for n, b in members(raw).items() if n != "meta.npy"}


def outcome(raw: bytes, workdir: Path, scene, name: str = "tripod_workspace"):
    """Load ``raw`` as a layer file: the Layer, or the CoveringFileError (any other exception
    propagates and fails the test)."""
    path = workdir / f"{name}.npz"
    path.write_bytes(raw)
    try:
        return load_layer(path, scene, name=name)
    except CoveringFileError as exc:
        msg = str(exc)
        assert str(path) in msg, msg  # names the file
        assert any(k in msg for k in KINDS), msg  # says damaged / edited / stale
        return exc


def same_layer(a: Layer, b: Layer) -> bool:
    return (
        a.name == b.name
        and a.frame == b.frame
        and a.delta == b.delta
        and a.inner == b.inner
        and a.boundary == b.boundary
        and a.meta == b.meta
    )


def assert_never_wrong(raw: bytes, original: Layer, workdir: Path, scene) -> Layer | None:
    got = outcome(raw, workdir, scene, original.name)
    if isinstance(got, Layer):
        assert same_layer(got, original), "a corrupted file loaded as a different layer"
        return got
    return None


def refused(raw: bytes, workdir: Path, scene, kind: str) -> str:
    got = outcome(raw, workdir, scene)
    assert isinstance(got, CoveringFileError), "a corrupted file loaded"
    assert kind in str(got), str(got)
    return str(got)


# ----------------------------------------------------------------------------- round trip


def test_round_trip_carries_the_content_hash(saved, scene, workdir):
    raw, lay = saved
    orig = small_layer()
    assert lay.inner == orig.inner and lay.boundary == orig.boundary
    meta = meta_of(raw)
    assert meta["schema_version"] == store.SCHEMA_VERSION == 2
    assert meta[HASH_KEY] == content_hash(meta, arrays_of(raw))
    # the hash sees every part: metadata value, array bytes, dtype, shape, name
    arrs = arrays_of(raw)
    base = content_hash(meta, arrs)
    assert content_hash({**meta, "delta": 0.004}, arrs) != base
    assert content_hash({k: v for k, v in meta.items() if k != "scene"}, arrs) != base
    runs = arrs["inner_runs"].copy()
    runs[0, 0] -= 1
    assert content_hash(meta, {**arrs, "inner_runs": runs}) != base
    assert content_hash(meta, {**arrs, "inner_xs": arrs["inner_xs"].astype("<i4")}) != base
    assert content_hash(meta, {**arrs, "inner_runs": arrs["inner_runs"].reshape(-1)}) != base
    swapped = {**arrs, "inner_ys": arrs["boundary_ys"], "boundary_ys": arrs["inner_ys"]}
    assert not np.array_equal(arrs["inner_ys"], arrs["boundary_ys"])
    assert content_hash(meta, swapped) != base
    # the hash key itself is not hashed; key order does not matter
    assert content_hash({**meta, HASH_KEY: "x"}, arrs) == base
    assert content_hash(dict(reversed(list(meta.items()))), arrs) == base
    # re-saving a loaded layer writes this program's fields, not the loaded ones
    old = Layer(lay.name, lay.frame, lay.inner, lay.boundary, {**lay.meta, "algorithm": -1})
    save_layer(old, workdir / "resaved.npz", scene)
    again = load_layer(workdir / "resaved.npz", scene)
    assert again.meta["algorithm"] == store.ALGORITHM_VERSION and again.inner == lay.inner


def test_save_refuses_a_layer_in_the_wrong_frame(scene, workdir):
    lay = small_layer()
    wrong = Layer(lay.name, "frame0", lay.inner, lay.boundary, {})
    with pytest.raises(ValueError, match="frame1"):
        save_layer(wrong, workdir / "wrong.npz", scene)


# ----------------------------------------------------------------------------- the cases


def test_flipped_compressed_bytes_of_the_shipped_file_are_damage(shipped, scene, workdir):
    """XOR 0xFF of the 4 bytes at offset 184 raised a raw zlib.error."""
    raw, _ = shipped
    bad = bytearray(raw)
    for i in range(184, 188):
        bad[i] ^= 0xFF
    msg = refused(bytes(bad), workdir, scene, "damaged")
    assert "multirobot covering" in msg


@pytest.mark.parametrize(
    "edit",
    [
        lambda m: m.update(delta=0.004),
        lambda m: m.update(frame="frame0"),
        lambda m: m.update(layer="tripod_area"),
        lambda m: m["constraints"].update(det_sign=-m["constraints"]["det_sign"]),
        lambda m: m.update(counts=[m["counts"][0] + 1, m["counts"][1]]),
        lambda m: m.pop("figures"),
        lambda m: m.update(extra_field=1),
    ],
    ids=["delta", "frame", "layer", "det_sign", "counts", "removed", "added"],
)
def test_hand_edited_metadata_is_caught(shipped, scene, workdir, edit):
    raw, _ = shipped
    meta = meta_of(raw)
    edit(meta)
    refused(with_meta(raw, meta), workdir, scene, "edited or damaged")


@pytest.mark.parametrize("shift", [1, -1])
def test_shifted_runs_are_caught(shipped, scene, workdir, shift):
    raw, lay = shipped
    arrs = arrays_of(raw)
    runs = arrs["inner_runs"] + shift  # still a valid voxel set, of the same count
    xs, x_ptr, ys, y_ptr = (arrs[f"inner_{k}"] for k in ("xs", "x_ptr", "ys", "y_ptr"))
    assert VoxelSet.from_arrays(xs, x_ptr, ys, y_ptr, runs, lay.delta).count == lay.inner.count
    refused(with_array(raw, "inner_runs", runs), workdir, scene, "edited or damaged")


def test_old_format_without_hash_is_stale(saved, scene, workdir):
    raw, _ = saved
    meta = meta_of(raw)
    del meta[HASH_KEY]
    meta["schema_version"] = 1
    msg = refused(with_meta(raw, meta), workdir, scene, "stale")
    assert "multirobot covering" in msg and "version 1" in msg
    # a current-version file that lost its hash was edited
    meta["schema_version"] = store.SCHEMA_VERSION
    refused(with_meta(raw, meta), workdir, scene, "edited or damaged")


def test_stale_intact_files_still_say_stale(saved, scene, workdir):
    raw, _ = saved
    other = dataclasses.replace(scene, tripod=dataclasses.replace(scene.tripod, leg_max=0.61))
    got = outcome(raw, workdir, other)
    assert isinstance(got, CoveringFileError) and "stale" in str(got)
    old = store.ALGORITHM_VERSION
    try:
        store.ALGORITHM_VERSION = old + 1
        refused(raw, workdir, scene, "stale")
    finally:
        store.ALGORITHM_VERSION = old


#: Turntables other than the paper's (900 × 900 × 40 mm under the base): the plate moved out
#: from under the tripod (no link–plate contact left) and a small thick one.
OTHER_TURNTABLES = ({"centre_x": 3.0}, {"size_x": 0.05, "size_y": 0.05, "thickness": 0.2})


@pytest.fixture(scope="module")
def turntable_layers(scene):
    """Every layer computed at δ = 40 mm with the paper's turntable and with each of
    :data:`OTHER_TURNTABLES`: [(scene, {name: Layer})]."""
    from coverings.layers import compute_layers

    coarse = dataclasses.replace(scene, covering=dataclasses.replace(scene.covering, delta=0.04))
    out = []
    for change in ({}, *OTHER_TURNTABLES):
        sc = dataclasses.replace(coarse, turntable=dataclasses.replace(scene.turntable, **change))
        out.append((sc, compute_layers(sc)))
    return out


def test_layers_list_the_turntable_exactly_when_their_voxels_depend_on_it(turntable_layers):
    """A layer whose voxels change with the turntable must hash it (else a file computed for
    another plate loads as current); one that never changes need not."""
    (_, base), *others = turntable_layers
    for name, lay in base.items():
        differs = any(
            (o[name].inner, o[name].boundary) != (lay.inner, lay.boundary) for _, o in others
        )
        assert differs == ("turntable" in LAYERS[name][1]), name
    assert {n for n in LAYERS if "turntable" in LAYERS[n][1]} == {
        n for n in LAYERS if n.startswith("tripod")
    }
    # the plate moved away removes every link–plate contact of the paper's tripod
    assert base["tripod_link_collisions"].inner.count > 0
    assert others[0][1]["tripod_link_collisions"].inner.count == 0


def test_a_layer_of_another_turntable_is_stale(turntable_layers, workdir):
    (sc, base), (other, _), _ = turntable_layers
    d = workdir / "turntable"
    for name, lay in base.items():
        save_layer(lay, layer_path(sc, name, d), sc)
    layers, problems = load_layers(sc, d)
    assert not problems and set(layers) == set(LAYERS)
    layers, problems = load_layers(other, d)
    assert set(problems) == {n for n in LAYERS if n.startswith("tripod")}
    assert set(layers) == {"serial_workspace", "serial_area"}
    for msg in problems.values():
        assert "stale" in msg and "tripod/turntable/covering" in msg


def test_a_file_under_another_layers_name_is_refused(scene, workdir):
    d = workdir / "misplaced"
    save_layer(small_layer("tripod_area"), layer_path(scene, "tripod_workspace", d), scene)
    layers, problems = load_layers(scene, d, names=["tripod_workspace"])
    assert not layers and "edited" in problems["tripod_workspace"]
    assert "holds layer 'tripod_area'" in problems["tripod_workspace"]


def test_every_shipped_layer_loads_and_verifies(scene):
    layers, problems = load_layers(scene)
    assert not problems and set(layers) == set(LAYERS)
    for lay in layers.values():
        assert lay.meta["schema_version"] == store.SCHEMA_VERSION and HASH_KEY in lay.meta


# ----------------------------------------------------------------------------- fuzz: bytes


@HYP
@given(data=st.data())
def test_fuzz_truncations(saved, scene, workdir, data):
    raw, lay = saved
    n = len(raw)
    a = data.draw(st.integers(0, n - 1), label="start")
    b = data.draw(st.integers(a, n), label="end")
    how = data.draw(st.sampled_from(["prefix", "suffix", "cut"]))
    cut = {"prefix": raw[:b], "suffix": raw[a:], "cut": raw[:a] + raw[b:]}[how]
    if cut != raw:
        assert_never_wrong(cut, lay, workdir, scene)


@HYP
@given(data=st.data())
def test_fuzz_byte_flips_anywhere(saved, scene, workdir, data):
    raw, lay = saved
    bad = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 8), label="flips")):
        i = data.draw(st.integers(0, len(raw) - 1))
        bad[i] ^= data.draw(st.integers(1, 255))
    assert_never_wrong(bytes(bad), lay, workdir, scene)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_byte_flips_in_the_shipped_file(shipped, scene, workdir, data):
    raw, lay = shipped
    bad = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 4), label="flips")):
        i = data.draw(st.integers(0, len(raw) - 1))
        bad[i] ^= data.draw(st.integers(1, 255))
    assert_never_wrong(bytes(bad), lay, workdir, scene)


@HYP
@given(data=st.data())
def test_fuzz_inserted_bytes(saved, scene, workdir, data):
    raw, lay = saved
    i = data.draw(st.integers(0, len(raw)))
    junk = data.draw(st.binary(min_size=1, max_size=64))
    assert_never_wrong(raw[:i] + junk + raw[i:], lay, workdir, scene)


# ----------------------------------------------------------------------------- fuzz: content

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=6,
)


def _paths(obj, prefix=()):
    """Every key path of a nested JSON object."""
    out = []
    for k, v in obj.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out.extend(_paths(v, (*prefix, k)))
    return out


def edited_meta(data, meta: dict) -> dict:
    """``meta`` with one field (at any depth) replaced, removed, or a new one added."""
    meta = copy.deepcopy(meta)
    paths = [p for p in _paths(meta) if p != (HASH_KEY,)]
    path = data.draw(st.sampled_from(paths), label="field")
    parent = meta
    for k in path[:-1]:
        parent = parent[k]
    how = data.draw(st.sampled_from(["replace", "tweak", "remove", "add"]), label="edit")
    old = parent[path[-1]]
    if how == "remove":
        del parent[path[-1]]
    elif how == "add":
        parent[data.draw(st.text(min_size=1, max_size=6), label="new key")] = data.draw(json_values)
    elif how == "tweak" and isinstance(old, (int, float)) and not isinstance(old, bool):
        parent[path[-1]] = old + data.draw(st.sampled_from([1, -1, 0.001, -0.001, 1e-12]))
    elif how == "tweak" and isinstance(old, str):
        parent[path[-1]] = data.draw(
            st.sampled_from(["frame0", "frame1", "serial", "tripod_area", ""])
        )
    else:
        parent[path[-1]] = data.draw(json_values, label="value")
    return meta


@HYP
@given(data=st.data())
def test_fuzz_edited_metadata_fields(saved, scene, workdir, data):
    raw, lay = saved
    meta = meta_of(raw)
    new = edited_meta(data, meta)
    got = outcome(with_meta(raw, new), workdir, scene)
    if json.dumps(new, sort_keys=True) == json.dumps(meta, sort_keys=True):
        assert isinstance(got, Layer) and same_layer(got, lay)
    else:
        assert isinstance(got, CoveringFileError) and "edited or damaged" in str(got)


@HYP
@given(data=st.data())
def test_fuzz_shifted_and_edited_arrays(saved, scene, workdir, data):
    raw, lay = saved
    arrs = arrays_of(raw)
    name = data.draw(st.sampled_from(sorted(arrs)), label="array")
    a = arrs[name].copy()
    how = data.draw(
        st.sampled_from(["shift", "element", "drop", "append", "dtype", "flatten", "swap"]),
        label="edit",
    )
    if how == "shift":
        a = a + data.draw(st.integers(-3, 3).filter(bool))
    elif how == "element" and a.size:
        flat = a.reshape(-1)
        flat[data.draw(st.integers(0, flat.size - 1))] += data.draw(st.integers(-5, 5).filter(bool))
    elif how == "drop" and a.shape[0]:
        a = np.delete(a, data.draw(st.integers(0, a.shape[0] - 1)), axis=0)
    elif how == "append":
        a = np.concatenate([a, a[-1:] if a.shape[0] else np.zeros((1, *a.shape[1:]), a.dtype)])
    elif how == "dtype":
        a = a.astype(data.draw(st.sampled_from(["<i4", ">i8", "<u8", "<f8"])))
    elif how == "flatten":
        a = a.reshape(-1)
    else:  # swap with the other part's array of the same kind
        other = (
            name.replace("inner", "boundary")
            if "inner" in name
            else name.replace("boundary", "inner")
        )
        a = arrs[other]
    if (
        np.array_equal(a, arrs[name])
        and a.dtype == arrs[name].dtype
        and a.shape == arrs[name].shape
    ):
        return
    got = outcome(with_array(raw, name, a), workdir, scene)
    assert isinstance(got, CoveringFileError), "an edited array loaded"
    assert "edited or damaged" in str(got) or "damaged" in str(got), str(got)


def mutate_members(raw: bytes, data, extra: str) -> tuple[str, bytes]:
    """(how, the zip with its members removed / added / duplicated / renamed / reordered);
    ``extra``: a plausible name for an added member."""
    items = list(members(raw).items())
    how = data.draw(st.sampled_from(["remove", "add", "duplicate", "rename", "reorder"]))
    if how == "remove":
        del items[data.draw(st.integers(0, len(items) - 1))]
    elif how == "add":
        name = data.draw(st.sampled_from(["extra.npy", "x.txt", extra, "meta"]))
        items.insert(data.draw(st.integers(0, len(items))), (name, npy(np.arange(3))))
    elif how == "duplicate":
        i = data.draw(st.integers(0, len(items) - 1))
        items.insert(data.draw(st.integers(0, len(items))), items[i])
    elif how == "rename":
        i = data.draw(st.integers(0, len(items) - 1))
        items[i] = (items[i][0].removesuffix(".npy") + ".bin", items[i][1])
    else:
        items = data.draw(st.permutations(items))
    return how, rezip(items)


@HYP
@given(data=st.data())
def test_fuzz_zip_members_removed_added(saved, scene, workdir, data):
    raw, lay = saved
    how, mutated = mutate_members(raw, data, "inner_xs2.npy")
    got = outcome(mutated, workdir, scene)
    if how == "reorder":  # the same content in another member order is the same file
        assert isinstance(got, Layer) and same_layer(got, lay)
    else:
        assert isinstance(got, CoveringFileError), "a file with other members loaded"


@HYP
@given(data=st.data())
def test_fuzz_forged_metadata_raises_only_covering_file_error(saved, scene, workdir, data):
    """Edits re-hashed (a forger's file, the hash cannot catch it): the structural checks
    still turn every malformed field into a CoveringFileError, never another exception."""
    raw, _ = saved
    meta = edited_meta(data, meta_of(raw))
    meta[HASH_KEY] = content_hash(meta, arrays_of(raw))
    got = outcome(with_meta(raw, meta), workdir, scene)
    if isinstance(got, Layer):
        assert got.inner.count + got.boundary.count == sum(meta["counts"])
