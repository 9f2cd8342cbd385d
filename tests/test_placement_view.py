"""The placement-map layer of the viewer (viewer.placement_view), without a browser."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coverings.npz_file import CoveringFileError
from coverings.placement import load_map, save_map
from kinematics.params import DEG, MM
from viewer.cell_view import CellView
from viewer.placement_view import COLORS, PlacementMapView


@pytest.fixture()
def view(tmp_path):
    v = CellView(port=0, load_layers=False, out_dir=tmp_path)
    yield v
    v.close()


def fake_map(scene, lams):
    xs = np.linspace(-0.5, 0.5, 5)
    ys = np.linspace(-0.4, 0.4, 3)
    d = np.full((len(lams), 5, 3), np.inf)
    d[:, 2, 1] = 0.0  # intersect in the middle
    d[:, 1, 1] = 0.01  # possible
    return xs, ys, np.asarray(lams), d


def test_map_clouds_follow_lambda(view, tmp_path):
    sc = view.scene
    xs, ys, lams, d = fake_map(sc, [0.0, 90 * DEG, 180 * DEG])
    path = tmp_path / f"placement_map_{sc.name}.npz"
    save_map(path, sc, xs, ys, lams, d, 0.037)
    pm = PlacementMapView(view)  # picks the file up from out_dir
    assert pm.data is not None and len(pm.clouds) == 3
    assert view.placement_map.data is None  # built before the file existed
    assert not any(c.visible for c in pm.clouds)  # off until toggled
    pm.toggle.value = True
    view.set_pose(lam=100 * DEG)
    assert [c.visible for c in pm.clouds] == [False, True, False]
    view.set_pose(lam=-175 * DEG)  # wraps around to 180°
    assert [c.visible for c in pm.clouds] == [False, False, True]
    colours = pm.clouds[1].colors
    ver = load_map(path)["verdict"][1].ravel()
    assert (np.asarray(colours) == COLORS[ver]).all()
    assert "intersect 3" in pm.status.content and "possible 3" in pm.status.content


def test_stale_map_is_refused(view, tmp_path):
    import dataclasses

    sc = view.scene
    other = dataclasses.replace(sc, serial=dataclasses.replace(sc.serial, base_height=-0.4))
    xs, ys, lams, d = fake_map(other, [0.0])
    path = tmp_path / "old.npz"
    save_map(path, other, xs, ys, lams, d, 0.037)
    pm = PlacementMapView(view)
    with pytest.raises(CoveringFileError, match="stale"):
        pm.load(path)


@pytest.mark.parametrize("damage", ["flip", "truncate", "edit"])
def test_broken_map_file_is_unavailable_with_the_reason(view, tmp_path, damage):
    """A damaged (flipped compressed bytes, truncated) or hand-edited map file in the output
    directory: the panel starts, says unavailable and why, and still computes a map."""
    import io
    import json
    import zipfile

    sc = view.scene
    path = tmp_path / f"placement_map_{sc.name}.npz"
    save_map(path, sc, *fake_map(sc, [0.0, 90 * DEG])[:4], 0.037)
    raw = bytearray(path.read_bytes())
    if damage == "flip":
        with zipfile.ZipFile(path) as zf:
            info = zf.getinfo("distance.npy")
        off = info.header_offset
        start = off + 30 + int.from_bytes(raw[off + 26 : off + 28], "little")
        start += int.from_bytes(raw[off + 28 : off + 30], "little") + info.compress_size // 2
        for i in range(start, start + 4):
            raw[i] ^= 0xFF
        path.write_bytes(bytes(raw))
    elif damage == "truncate":
        path.write_bytes(bytes(raw[: len(raw) // 2]))
    else:
        with zipfile.ZipFile(path) as zf:
            members = {n: zf.read(n) for n in zf.namelist()}
        meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
        meta["threshold"] = 0.05
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.array(json.dumps(meta)))
        members["meta.npy"] = buf.getvalue()
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            for n, b in members.items():
                zf.writestr(n, b)
    pm = PlacementMapView(view)
    assert pm.data is None and not pm.clouds
    text = pm.status.content
    assert "unavailable" in text and str(path) in text, text
    assert ("edited or damaged" if damage == "edit" else "damaged") in text, text
    pm.toggle.value = True  # the panel still works
    view.set_pose(lam=10 * DEG)


def test_compute_map_from_shipped_layers(view):
    pm = PlacementMapView(view, step_mm=250.0, lambda_step_deg=90.0)
    pm.compute_map()
    assert pm.data is not None, pm.status.content
    assert len(pm.clouds) == len(pm.data["lam"]) == 4
    ver = pm.data["verdict"]
    assert (ver == 0).any() and (ver == 2).any()
    assert pm.toggle.value and sum(c.visible for c in pm.clouds) == 1
    assert math.isclose(pm.data["meta"]["threshold"], 0.03 + math.sqrt(2) * 5 * MM)


def test_gui_map_verdicts_equal_the_full_margin_map(view):
    """The GUI's map (index just past the threshold, pruned scan) has the verdicts of the
    map with the default 0.3 m margin and the full scan, and reports its progress."""
    from coverings.placement import PlacementChecker, classify_map, placement_areas
    from coverings.store import load_layers

    pm = PlacementMapView(view, step_mm=200.0, lambda_step_deg=60.0)

    class Recorder:  # the status markdown, keeping every text it showed
        def __init__(self, md):
            self.md, self.seen = md, []

        @property
        def content(self):
            return self.md.content

        @content.setter
        def content(self, v):
            self.seen.append(v)
            self.md.content = v

    pm.status = rec = Recorder(pm.status)
    pm.compute_map()
    assert pm.data is not None, pm.status.content
    n = pm.data["verdict"].size
    assert any(f"{n:,} of {n:,} placements" in t for t in rec.seen)
    assert any("indexing the tripod area" in t for t in rec.seen)
    assert "Computed in" in pm.status.content and pm.seconds > 0
    layers, _ = load_layers(view.scene, names=["tripod_area", "serial_area"])
    tri, ser = placement_areas(view.scene, layers)
    ref = PlacementChecker(view.scene, tri, ser)
    d = ref.map(pm.data["x"], pm.data["y"], pm.data["lam"], prune=False)
    assert np.array_equal(pm.data["verdict"], classify_map(d, ref.threshold))
    assert pm.progress.value == pytest.approx(100.0) and not pm.progress.visible


def test_map_marks_the_current_placement_and_has_a_legend(view, tmp_path):
    sc = view.scene
    xs, ys, lams, d = fake_map(sc, [0.0])
    save_map(tmp_path / f"placement_map_{sc.name}.npz", sc, xs, ys, lams, d, 0.037)
    pm = PlacementMapView(view)
    assert not pm.marker.visible and not pm.legend.visible
    pm.toggle.value = True
    assert pm.marker.visible and pm.legend.visible
    for label in ("safe", "collision possible", "intersect", "current placement"):
        assert label in pm.legend.content
    view.set_pose(x_s=0.3, y_s=-0.2)
    assert np.allclose(pm.marker.position[:2], (0.3, -0.2))
    pm.toggle.value = False
    assert not pm.marker.visible and not pm.legend.visible


def test_proven_map_layer_has_its_legend(view, tmp_path):
    """A map of `placement --map --criterion certified` loads as the layer: colours by code
    (proven_intersect red, undecided amber, proven_safe green) and a legend with counts."""
    from coverings.placement_proof_map import save_proof_map

    sc = view.scene
    xs, ys = np.linspace(-0.5, 0.5, 5), np.linspace(-0.4, 0.4, 3)
    lams = np.array([0.0, 90 * DEG])
    ver = np.full((2, 5, 3), 2, dtype=np.int8)
    ver[:, 2, 1], ver[:, 1, 1] = 0, 1
    lb = np.where(ver == 2, 0.05, 0.0)
    m = {"x": xs, "y": ys, "lam": lams, "verdict": ver, "lower_bound": lb,
         "counts": {"proven_safe": 26, "proven_intersect": 2, "undecided": 2}}  # fmt: skip
    path = tmp_path / f"placement_proof_map_{sc.name}.npz"
    save_proof_map(path, sc, m, 0.03)
    pm = view.placement_map
    pm.load(path)
    assert len(pm.clouds) == 2
    assert (np.asarray(pm.clouds[0].colors) == COLORS[ver[0].ravel()]).all()
    text = pm.status.content
    assert "proven safe 26" in text and "undecided 2" in text and "proven intersect 2" in text
