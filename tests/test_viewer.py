"""viewer (no browser): the GUI handles driven from Python, exports, layers, `view --once`.

Setting a slider's ``.value`` from Python runs its ``on_update`` callback synchronously —
the same code a browser slider runs — so the callback logic is tested without a browser.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import re
import subprocess
import sys
import threading
import types
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from coverings.store import LAYERS, Layer, layer_path, save_layer
from coverings.voxels import VoxelSet
from kinematics.config import load_scene
from kinematics.interference import check_detail
from kinematics.model import LINK_NAMES
from kinematics.params import DEG, MM, Q_FIELDS, ConfigError, from_edge_units, to_edge_units
from kinematics.tripod import frame1_transform
from viewer import palette
from viewer.cell_view import CellView
from viewer.gui import SCENE_POSE, slider_label
from viewer.layers_view import problem_detail, problem_kind, run_boxes
from viewer.poses import matrix_from_wxyz

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture
def view(scene, tmp_path):
    v = CellView(
        scene, port=0, out_dir=tmp_path / "out", layers_dir=tmp_path / "layers",
        background_layers=False,
    )  # fmt: skip
    yield v
    v.close()


def red_parts(view) -> set[str]:
    return {n for n, p in view.parts.items() if tuple(p.handle.color) == palette.COLLIDING}


def red_bodies(view) -> set[str]:
    return {
        body
        for body, parts in view.bodies.items()
        if any(tuple(p.handle.color) == palette.COLLIDING for p in parts)
    }


# ----------------------------------------------------------------------------- Section 8


@pytest.mark.parametrize("index", [0, 1, 2])
def test_section8_poses_from_dropdown(view, scene, index):
    """Fig. 12a/b/c: red links, listed pairs and clearance text match the kernel."""
    named = scene.poses[index]
    view.gui.poses.value = named.name  # fires the dropdown callback
    assert view.config == named.config
    rep = check_detail(view.model, named.config.as_array())[0]
    expected_pairs = [rep.names[p] for p in rep.colliding]
    expected_bodies = {view.model.body_names[b] for p in rep.colliding for b in rep.pairs[p]}
    assert red_bodies(view) == expected_bodies
    status = view.gui.status.content
    for name in expected_pairs:
        assert name in status
    imin = rep.min_index
    assert f"Minimum clearance: **{rep.clearance[imin] / MM:.1f} mm** ({rep.names[imin]})" in status
    # the paper's outcome (Section 8)
    serial = {"serial1", "serial2", "serial3"}
    tripod = set(LINK_NAMES) - serial
    if named.expect == "links":
        assert "Collision" in status
        assert expected_bodies & serial and expected_bodies & tripod
        assert red_parts(view) >= {"links/leg3_outer", "links/leg3_inner"}
    elif named.expect == "free":
        assert "No collision" in status and not red_parts(view)
    elif named.expect == "turntable":
        assert "turntable" in red_bodies(view) and red_bodies(view) & serial
        assert any("turntable" in n for n in expected_pairs)
        # see-through and outlined, not a red slab hiding the arm
        assert view.bodies["turntable"][0].handle.opacity == palette.COLLIDING_OPACITY
        assert view.outlines["turntable"].visible
    if named.expect != "turntable":
        assert view.bodies["turntable"][0].handle.opacity is None
        assert not view.outlines["turntable"].visible
    # clearance marker between the kernel's closest points
    a, b = rep.closest[imin]
    line = view.clearance_line
    assert np.allclose(line.position, a, atol=1e-9)
    assert line.scale[2] == pytest.approx(max(np.linalg.norm(b - a), 1e-6))
    assert np.allclose(matrix_from_wxyz(line.wxyz) @ [0, 0, line.scale[2]], b - a, atol=1e-6)
    assert np.allclose([e.position for e in view.clearance_ends], rep.closest[imin])
    screen = view.clearance_screen_line
    assert np.allclose(screen.position, a) and np.allclose(screen.wxyz, line.wxyz)
    assert screen.scale[2] == line.scale[2]
    assert view.clearance_label.text == f"{rep.clearance[imin] / MM:.1f} mm"
    assert np.allclose(view.clearance_label.position, 0.5 * (a + b))


def test_obstacle_turns_red(scene, tmp_path):
    from kinematics.interference import link_segments
    from kinematics.model import LINK_NAMES, CellModel
    from kinematics.params import Box

    serial1 = scene.poses[1].config  # Fig. 12b, a box around the middle of serial1
    seg = link_segments(CellModel.from_scene(scene), serial1.as_array())[0]
    a, b = seg[LINK_NAMES.index("serial1")]
    c = 0.8 * a + 0.2 * b  # near the arm's base, away from the tripod
    wall = Box("wall", tuple(v - 0.02 for v in c), tuple(v + 0.02 for v in c))
    sc = dataclasses.replace(scene, obstacles=(wall,))
    view = CellView(sc, port=0, pose=serial1, out_dir=tmp_path, load_layers=False)
    try:
        assert "obstacle:wall" in view.last.red
        assert tuple(view.bodies["obstacle:wall"][0].handle.color) == palette.COLLIDING
        assert "serial1–obstacle:wall" in view.gui.status.content
        view.set_pose(x_s=0.5)  # arm moved away: the box is back to its colour
        assert tuple(view.bodies["obstacle:wall"][0].handle.color) == palette.OBSTACLE
    finally:
        view.close()


def test_sliders_from_python_move_between_12b_and_12a(view, scene):
    view.set_named_pose(1)
    assert not red_parts(view)
    target = scene.poses[0].config
    for f in ("theta1", "theta2", "theta3"):
        view.gui.sliders[f].value = to_edge_units(f, getattr(target, f))
    for f in Q_FIELDS:
        assert getattr(view.config, f) == pytest.approx(getattr(target, f))
    assert red_bodies(view) >= {"leg3", "serial1"}
    assert "leg3–serial1" in view.gui.status.content
    view.gui.reset.value = True  # press Reset
    assert view.config == view.home
    assert view.gui.poses.value in (SCENE_POSE, scene.poses[0].name)


def test_slider_labels_units_and_ranges(view, scene):
    s = view.gui.sliders
    assert s["z"].label == "z [mm]" and s["psi"].label == "ψ [°]" and s["lam"].label == "λ [°]"
    assert {k: v.label for k, v in s.items()} == {f: slider_label(f) for f in Q_FIELDS}
    assert s["phi"].min == 0 and s["phi"].max == pytest.approx(90)
    assert s["theta1"].min == pytest.approx(30) and s["theta1"].max == pytest.approx(60)
    assert s["x_s"].min == pytest.approx(-1000) and s["z"].max == pytest.approx(700)
    assert s["phi"].value == pytest.approx(78)


def test_unreachable_pose_is_explained(view, scene):
    view.gui.sliders["z"].value = 700.0  # legs ≈ 762 mm > l_max = 600 mm
    status = view.gui.status.content
    assert "cannot take this pose" in status
    assert "> l_max = 600 mm" in status
    assert "761.6" in view.gui.readout.content
    # over-long legs are amber and drawn as one strained leg: both parts stretched along
    # the axis to meet at its middle (no gap, no floating pieces)
    from kinematics.interference import link_segments

    d, e = link_segments(view.model, view.config.as_array())[0][0]
    assert tuple(view.bodies["leg1"][0].handle.color) == palette.LIMIT
    outer, inner = (p.handle for p in view.bodies["leg1"])
    stretch = np.linalg.norm(e - d) / (2 * view.leg_part_length)
    assert stretch > 1.2 and outer.scale[2] == inner.scale[2] == pytest.approx(stretch)
    tip = outer.position + matrix_from_wxyz(outer.wxyz) @ [0, 0, view.leg_part_length * stretch]
    assert np.allclose(outer.position, d) and np.allclose(tip, 0.5 * (d + e))
    assert np.allclose(inner.position, 0.5 * (d + e))
    s = view.last
    assert not s.limits_ok and s.legs.max() > scene.tripod.leg_max
    # and back to a reachable pose
    view.gui.sliders["z"].value = 500.0
    assert "Tripod limits: ok" in view.gui.status.content
    assert outer.scale[2] == inner.scale[2] == 1.0


def test_undefined_kinematics_do_not_break_the_view(view):
    before = view.bodies["leg1"][0].handle.position.copy()
    # θ = 180° lies outside the scene's range: a study (range_check=False)
    s = view.set_pose(psi=0.0, theta=np.pi, range_check=False)  # α of eq. (1) is 0/0 there
    assert not s.limits_ok and "undefined" in view.gui.status.content
    assert np.isfinite(view.bodies["leg1"][0].handle.position).all()
    assert np.allclose(view.bodies["leg1"][0].handle.position, before)
    view.reset()
    assert view.last.limits_ok


def test_out_of_range_pose_raises_and_changes_nothing(view, scene):
    before = view.config
    sent = view.last
    for fields, expect in [
        (dict(theta1=500 * DEG), "pose.theta1 = 500 deg: outside the scene's range [30, 60] deg"),
        (dict(psi=170 * DEG), "pose.psi = 170 deg: outside the scene's range [-90, 90] deg"),
        (dict(lam=1e308), "pose.lam = "),  # outside the domain, with or without the check
    ]:
        with pytest.raises(ConfigError, match=re.escape(expect)):
            view.set_pose(**fields)
        assert view.config == before and view.last is sent
    with pytest.raises(ConfigError, match="outside"):
        view.set_pose(scene.pose.replace(z=0.8))
    # a study beyond the limits, explicitly
    s = view.set_pose(psi=170 * DEG, range_check=False)
    assert s.config.psi == pytest.approx(170 * DEG)
    with pytest.raises(ConfigError):
        view.set_pose(lam=1e308, range_check=False)
    view.reset()


def test_view_without_range_check(scene, tmp_path):
    start = scene.pose.replace(theta1=500 * DEG)
    with pytest.raises(ConfigError, match=re.escape("start pose.theta1 = 500 deg")):
        CellView(scene, port=0, pose=start, load_layers=False)
    v = CellView(scene, port=0, pose=start, load_layers=False, range_check=False)
    try:
        assert v.config.theta1 == pytest.approx(500 * DEG)
        assert v.set_pose(psi=170 * DEG).config.psi == pytest.approx(170 * DEG)
        # the sliders widen to the start pose (and clamp back into it)
        assert v.gui.sliders["theta1"].max == pytest.approx(500)
    finally:
        v.close()


def test_scripted_api_syncs_sliders_and_frames(view, scene):
    s = view.set_pose(theta1=from_edge_units("theta1", 40), phi=from_edge_units("phi", 30))
    assert view.gui.sliders["theta1"].value == pytest.approx(40)
    assert view.gui.sliders["phi"].value == pytest.approx(30)
    assert s.config.theta1 == pytest.approx(np.radians(40))
    # frame 1 turned by φ about Y0; the serial plane frame sits at A'
    rot, _ = frame1_transform(np.radians(30))
    assert np.allclose(matrix_from_wxyz(view.frames["frame1"].wxyz), rot, atol=1e-9)
    c = view.config
    assert np.allclose(view.frames["serial"].position, [c.x_s, c.y_s, scene.serial.base_height])
    # legs: outer tube starts at D_i, inner rod ends at E_i
    from kinematics.interference import link_segments

    seg = link_segments(view.model, c.as_array())[0]
    for i in range(3):
        outer, inner = view.bodies[f"leg{i + 1}"]
        u = (seg[i, 1] - seg[i, 0]) / np.linalg.norm(seg[i, 1] - seg[i, 0])
        assert np.allclose(outer.handle.position, seg[i, 0])
        assert np.allclose(inner.handle.position + view.leg_part_length * u, seg[i, 1])
    # beyond the scene's range: an error, or (a study, range_check=False) the slider widens
    with pytest.raises(ConfigError, match=re.escape("pose.x_s = -1500 mm: outside")):
        view.set_pose(x_s=-1.5)
    view.set_pose(x_s=-1.5, range_check=False)
    assert view.gui.sliders["x_s"].min <= -1500
    with pytest.raises(KeyError):
        view.set_named_pose("no such pose")


def test_update_listener_and_summary(view):
    seen = []
    view.add_update_listener(seen.append)
    s = view.set_named_pose(2)
    assert seen and seen[-1].config == s.config
    assert s.collides and "serial1–turntable" in s.colliding
    assert "colliding pairs (2)" in s.text() and s.seconds > 0


# ----------------------------------------------------------------------------- exports


def test_exports_glb_metres_stl_millimetres(view):
    view.set_named_pose(0)
    view.gui.export_glb.value = True  # press the buttons
    view.gui.export_stl.value = True
    files = sorted((view.out_dir).iterdir())
    glb = next(p for p in files if p.suffix == ".glb")
    stl = next(p for p in files if p.suffix == ".stl")
    assert "Wrote" in view.gui.export_status.content
    g = trimesh.load(glb)
    m = trimesh.load(stl)
    assert isinstance(g, trimesh.Scene) and len(g.geometry) >= 13 + 3 + 3
    gb, mb = np.asarray(g.bounds), np.asarray(m.bounds)
    assert np.allclose(mb, 1000.0 * gb, rtol=1e-3, atol=0.5)
    assert 0.5 < np.ptp(gb, axis=0).max() < 3.0  # metres: a cell about a metre across
    # red colliding link in the GLB colours
    colours = {tuple(geom.visual.face_colors[0][:3]) for geom in g.geometry.values()}
    assert palette.COLLIDING in colours


def test_screenshot_without_browser_is_reported(view):
    view.gui.screenshot.value = True
    assert "PNG failed" in view.gui.export_status.content
    with pytest.raises(RuntimeError, match="no browser"):
        view.screenshot()


# ----------------------------------------------------------------------------- layers


def _layer(name: str, frame: str, centre, n: int = 6, delta: float = 0.005) -> Layer:
    g = np.arange(n) * delta
    pts = np.array([(x, y, z) for x in g for y in g for z in g]) + np.asarray(centre)
    inner = VoxelSet.from_points(pts[: len(pts) // 2], delta, frame=frame)
    boundary = VoxelSet.from_points(pts[len(pts) // 2 :], delta, frame=frame)
    return Layer(name, frame, inner, boundary, {})


@pytest.fixture
def layers_dir(scene, tmp_path):
    d = tmp_path / "layers"
    save_layer(
        _layer("tripod_workspace", "frame1", (0, 0, 0.5)),
        layer_path(scene, "tripod_workspace", d),
        scene,
    )
    save_layer(
        _layer("serial_workspace", "serial", (0.3, 0, 0.2)),
        layer_path(scene, "serial_workspace", d),
        scene,
    )
    other = dataclasses.replace(scene, tripod=dataclasses.replace(scene.tripod, base_radius=0.41))
    save_layer(
        _layer("tripod_area", "frame1", (0, 0, 0.5)), layer_path(scene, "tripod_area", d), other
    )
    return d


def test_layers_load_toggle_and_report_missing(scene, layers_dir, tmp_path):
    view = CellView(scene, port=0, out_dir=tmp_path / "out", layers_dir=layers_dir,
                    background_layers=False)  # fmt: skip
    try:
        lv = view.layers
        assert set(lv.layers) == {"tripod_workspace", "serial_workspace"}
        status = lv.status.content
        assert "**Stale:** tripod_area" in status
        assert "**Missing:**" in status and "serial_area" in status
        assert "tripod_workspace_swept" in status
        assert not lv.recompute.disabled
        # off by default; toggles enabled only for loaded layers
        assert all(not h.visible for h in lv.clouds["tripod_workspace"])
        assert not lv.toggles["tripod_workspace"].disabled
        assert lv.toggles["tripod_area"].disabled
        lv.toggles["tripod_workspace"].value = True
        assert all(h.visible for h in lv.clouds["tripod_workspace"])
        lv.toggles["tripod_workspace"].value = False
        assert not any(h.visible for h in lv.clouds["tripod_workspace"])
        # clouds hang from the frame of their layer: they move with φ / the placement
        assert lv.clouds["tripod_workspace"][0].name.startswith("/frame1/layers/")
        assert lv.clouds["serial_workspace"][1].name.startswith("/serial_frame/layers/")
        row = lv.rows["tripod_workspace"].content  # its legend line, under its toggle
        lay = lv.layers["tripod_workspace"]
        assert f"{lay.inner.count:,} inner" in row and "boundary · 5 mm" in row
        assert lv.rows["tripod_area"].content == ""  # not loaded: no line
        lv.opacity.value = 40
        assert all(h.opacity == pytest.approx(0.4) for hs in lv.clouds.values() for h in hs)
        lv.opacity.value = 100
        assert all(h.opacity is None for hs in lv.clouds.values() for h in hs)
        # --once style summary names them
        from viewer.app import once_summary

        text = once_summary(view)
        assert "layers loaded: serial_workspace, tripod_workspace" in text
        assert "tripod_area (stale)" in text and "serial_area (missing)" in text
    finally:
        view.close()


def test_view_starts_without_layer_files(view):
    lv = view.layers
    assert not lv.layers and set(lv.problems) == set(LAYERS)
    assert "**Missing:**" in lv.status.content
    assert all(t.disabled for t in lv.toggles.values())


def _flip_compressed(path: Path, member: str = "inner_runs.npy") -> None:
    """XOR 0xFF four bytes in the middle of a member's deflated data (the issue's damage)."""
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo(member)
    raw = bytearray(path.read_bytes())
    name_len, extra_len = (int.from_bytes(raw[info.header_offset + o : info.header_offset + o + 2],
                                          "little") for o in (26, 28))  # fmt: skip
    start = info.header_offset + 30 + name_len + extra_len + info.compress_size // 2
    for i in range(start, start + 4):
        raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))


def test_broken_layer_files_are_unavailable_with_the_reason(scene, layers_dir, tmp_path):
    """A damaged file (flipped compressed bytes: a zlib error inside), a hand-edited one and
    a stale one: the viewer starts, the three entries say unavailable and why, the rest
    loads and shows, and the panel offers the recompute."""
    _flip_compressed(layer_path(scene, "tripod_workspace", layers_dir))
    edited = layer_path(scene, "serial_workspace", layers_dir)
    with zipfile.ZipFile(edited) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
    meta["delta"] = 0.004
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.array(json.dumps(meta)))
    members["meta.npy"] = buf.getvalue()
    with zipfile.ZipFile(edited, "w", zipfile.ZIP_DEFLATED) as zf:
        for n, b in members.items():
            zf.writestr(n, b)
    save_layer(_layer("serial_area", "serial", (0.3, 0, 0.2)),
               layer_path(scene, "serial_area", layers_dir), scene)  # fmt: skip
    for background in (False, True):
        view = CellView(scene, port=0, out_dir=tmp_path / "out", layers_dir=layers_dir,
                        background_layers=background)  # fmt: skip
        try:
            lv = view.layers
            if background:
                for t in threading.enumerate():
                    if t.name == "layers-load":
                        t.join(60)
            assert set(lv.layers) == {"serial_area"}
            kinds = {n: problem_kind(r) for n, r in lv.problems.items()}
            assert kinds["tripod_workspace"] == "damaged"
            assert kinds["serial_workspace"] == "edited"
            assert kinds["tripod_area"] == "stale"
            tw, sw = lv.toggles["tripod_workspace"], lv.toggles["serial_workspace"]
            assert tw.disabled and tw.label == "tripod workspace — unavailable (damaged)"
            assert "tripod_workspace.npz: damaged — cannot be decoded" in tw.hint
            assert "zlib" in tw.hint or "decompress" in tw.hint
            assert sw.disabled and sw.label == "serial workspace — unavailable (edited or damaged)"
            assert "content hash" in sw.hint
            assert lv.toggles["tripod_area"].label == "tripod area — unavailable (stale)"
            assert lv.toggles["serial_area"].label == "serial area"
            assert not lv.toggles["serial_area"].disabled
            status = lv.status.content
            assert "**Damaged:** tripod_workspace" in status
            assert "**Edited or damaged:** serial_workspace" in status
            assert "**Stale:** tripod_area" in status
            assert "- tripod_workspace: tripod_workspace.npz: damaged — cannot be decoded" in status
            assert str(layers_dir) not in status  # reasons name the file, not the directory
            assert not lv.recompute.disabled
            lv.toggles["serial_area"].value = True
            assert all(h.visible for h in lv.clouds["serial_area"])
            from viewer.app import once_summary

            text = once_summary(view)
            assert "tripod_workspace (damaged)" in text and "serial_workspace (edited)" in text
        finally:
            view.close()


def test_problem_kind_reads_the_word_after_the_file_name():
    assert problem_kind("/x/stale_dir/missing/a.npz: damaged — zip members missing") == "damaged"
    assert problem_kind("/x/damaged/a.npz: stale — computed by ...") == "stale"
    assert problem_kind("/x/a.npz: edited or damaged — content hash") == "edited"
    assert problem_kind("/x/a.npz: missing") == "missing"
    assert problem_kind("/x/a.npz: not a layer file (schema 'x')") == "damaged"
    assert problem_detail("/x/y/a.npz: stale — z") == "a.npz: stale — z"


def test_recompute_button_with_progress(view, scene, monkeypatch):
    """The button computes the missing layers (coverings.layers.compute_layers, replaced
    here), reports progress, saves and shows them."""
    calls, progress_seen = [], []

    def compute_layers(sc, names=None, *, progress=None):
        calls.append(list(names))
        out = {}
        for k, name in enumerate(names):
            progress(k / len(names), f"computing {name}")
            progress_seen.append(view.layers.progress.value)
            out[name] = _layer(name, LAYERS[name][0], (0, 0, 0.3))
        progress(1.0, "done")
        return out

    fake = types.ModuleType("coverings.layers")
    fake.compute_layers = compute_layers
    monkeypatch.setitem(sys.modules, "coverings.layers", fake)
    missing = set(view.layers.problems)
    assert missing == set(LAYERS) and not view.layers.recompute.disabled
    view.layers.recompute.value = True  # press: runs in a worker thread
    worker = view.layers._worker
    assert worker is not None
    worker.join(30)
    assert calls == [sorted(missing)]
    assert progress_seen and max(progress_seen) > 0
    assert set(view.layers.layers) == set(calls[0]) and not view.layers.problems
    assert "Recomputed" in view.layers.status.content
    assert not view.layers.progress.visible
    for name in calls[0]:
        assert layer_path(scene, name, view.layers.directory).exists()
    assert view.layers.clouds["tripod_area_swept"][0].name.startswith("/layers/")


def test_recompute_failure_is_shown(view, monkeypatch):
    fake = types.ModuleType("coverings.layers")

    def broken(*a, **k):
        raise RuntimeError("boom")

    fake.compute_layers = broken
    monkeypatch.setitem(sys.modules, "coverings.layers", fake)
    view.layers.recompute_layers(["tripod_area"], background=False)
    assert "Recompute failed" in view.layers.status.content and "boom" in view.layers.status.content


def test_layers_are_drawn_whole_as_z_run_boxes(view):
    """Every voxel is drawn: the boxes (one per z run) cover exactly the voxel cubes, and
    the legend's count is the number drawn."""
    rng = np.random.default_rng(5)
    d = 0.005
    pts = rng.integers(-15, 15, (4000, 3)) * d
    vox = VoxelSet.from_points(pts, d, frame="frame1")
    centres, sizes = run_boxes(vox)
    assert len(centres) == vox.n_runs < vox.count
    assert np.prod(sizes, axis=1).sum() == pytest.approx(vox.count * d**3)
    c = vox.to_points()  # every voxel centre is inside exactly one box
    inside = (np.abs(c[:, None, :] - centres[None]) <= sizes[None] / 2 + 1e-9).all(-1)
    assert (inside.sum(1) == 1).all()
    # the empty set (a layer part with no voxel) draws no box
    assert len(run_boxes(VoxelSet.empty(d))[0]) == 0
    big = Layer("tripod_workspace", "frame1", vox, VoxelSet.empty(d, frame="frame1"), {})
    view.attach_layer(big, visible=True)
    inner, boundary = view.layers.clouds["tripod_workspace"]
    assert len(inner.batched_positions) == vox.n_runs and len(boundary.batched_positions) == 0
    assert np.allclose(inner.batched_scales, sizes, atol=1e-7)
    assert view.layers.shown["tripod_workspace"] == (vox.count, vox.n_runs)
    assert f"{vox.count:,} inner" in view.layers.rows["tripod_workspace"].content
    assert f"{vox.n_runs:,} boxes" in view.layers.rows["tripod_workspace"].content


# ----------------------------------------------------------------------------- CLI


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _multirobot() -> list[str]:
    """The installed ``multirobot`` script next to this interpreter, else the module."""
    exe = Path(sys.executable).with_name("multirobot")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "commands.cli"]


def test_view_once_subprocess(tmp_path):
    r = subprocess.run(
        [*_multirobot(), "view", "--once", "--port", "0",
         "--layers", str(tmp_path), "--pose", "Fig. 12b: no intersection"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path, env=_env(),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "http://127.0.0.1:" in out
    assert "pose: z=500" in out and "theta1=40" in out
    assert "colliding pairs: none" in out
    assert "layers loaded: none" in out and "(missing)" in out


def test_view_once_bad_pose_exit_2(tmp_path):
    r = subprocess.run(
        [*_multirobot(), "view", "--once", "--port", "0", "--pose", "nope"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path, env=_env(),
    )  # fmt: skip
    assert r.returncode == 2 and "no pose named" in r.stderr


def test_example_script_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, str(ROOT / "viewer" / "examples" / "scripted_scene.py"), "--once",
         "--port", "0", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path, env=_env(),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "minimum clearance" in r.stdout
    assert any(p.suffix == ".glb" for p in tmp_path.iterdir())


def test_only_collisions_are_red():
    """The browser test counts red pixels: no other colour of the viewer may look red."""

    def reddish(rgb) -> bool:
        r, g, b = rgb
        return r > 110 and r > 2.2 * g and r > 2.2 * b

    others = [
        v for k, v in vars(palette).items()
        if k.isupper() and k != "COLLIDING" and isinstance(v, tuple) and len(v) == 3
    ]  # fmt: skip
    others += [c for pair in palette.LAYERS.values() for c in pair]
    assert reddish(palette.COLLIDING)
    assert others and not any(reddish(c) for c in others)
    for name in LAYERS:
        assert name in palette.LAYERS, f"no colours for layer {name}"


def test_late_slider_callback_applies_the_newest_values_and_writes_no_slider(view):
    """viser stores a browser's slider value, then runs the callback in a thread pool: a
    burst's callbacks may run late and out of order. Any of them must apply the values
    the sliders hold *now*, and never write a slider back (that overwrote newer input)."""
    s = view.gui.sliders
    sent = []
    for h in s.values():  # record every value the server would send to the clients
        h.on_update(lambda e: sent.append(e.target.label))
    # two values arrive (stored by viser's event loop) before any callback has run
    s["theta2"]._impl.value = 44.0
    s["lam"]._impl.value = 123.0
    before = {f: h.value for f, h in s.items()}
    s["theta2"]._impl.update_cb[0](types.SimpleNamespace(client_id=None, target=s["theta2"]))
    c = view.config
    assert to_edge_units("theta2", c.theta2) == pytest.approx(44.0)
    assert to_edge_units("lam", c.lam) == pytest.approx(123.0)
    assert {f: h.value for f, h in s.items()} == before and not sent
    assert view.last.config == c and "θ2 44°" in view.gui.readout.content
    # the older callback of the same burst, running last, changes nothing
    n = len(view._listeners)
    assert view.follow_sliders() is None and len(view._listeners) == n
    # untouched fields keep their exact SI value (not the slider's rounded one)
    assert c.phi == view.home.phi and c.z == view.home.z


def test_named_pose_re_picked_after_a_slider_move_and_custom(view, scene):
    """The dropdown says "(custom)" once a slider leaves a named pose, so picking the
    same pose again is a change and re-applies it; back on the pose's values it names it."""
    from viewer.gui import CUSTOM

    name = scene.poses[0].name
    view.gui.poses.value = name
    assert view.config == scene.poses[0].config and view.gui.poses.value == name
    view.gui.sliders["theta2"].value += 1.0
    assert view.gui.poses.value == CUSTOM and view.config != scene.poses[0].config
    view.gui.poses.value = name  # the same pose again
    assert view.config == scene.poses[0].config and view.gui.poses.value == name
    assert view.gui.sliders["theta2"].value == pytest.approx(
        to_edge_units("theta2", scene.poses[0].config.theta2)
    )
    # back onto the pose by a slider: named again (compared in the sliders' rounding)
    view.gui.sliders["lam"].value += 0.5
    assert view.gui.poses.value == CUSTOM
    view.gui.sliders["lam"].value -= 0.5
    assert view.gui.poses.value == name
    # choosing "(custom)" by hand goes nowhere and shows the real name again
    view.gui.poses.value = CUSTOM
    assert view.gui.poses.value == name and view.config == scene.poses[0].config
    view.reset()
    assert view.gui.poses.value == view.gui.pose_name(view.home)


def test_camera_presets_frame_the_cell(view):
    from viewer.cell_view import CAMERA_PRESETS

    seen = {}
    for name in CAMERA_PRESETS:
        pos, at = view.camera_pose(name)
        d = (pos - at) / np.linalg.norm(pos - at)
        seen[name] = d
        assert np.linalg.norm(pos - at) > 0.5  # metres: outside a cell about a metre across
    assert seen["top"][2] > 0.97 and abs(seen["front"][0]) > 0.99 and abs(seen["side"][1]) > 0.99
    assert view.gui.cameras.options == ("Fit", "Top", "Front", "Side")
    view.set_camera("top")  # no client connected: nothing to move, no error
    with pytest.raises(ValueError, match="camera preset"):
        view.camera_pose("bottom")


def test_exports_include_visible_layers_and_never_overwrite(scene, layers_dir, tmp_path):
    view = CellView(scene, port=0, out_dir=tmp_path / "out", layers_dir=layers_dir,
                    background_layers=False)  # fmt: skip
    try:
        view.layers.set_visible("tripod_workspace", True)  # serial_workspace stays hidden
        paths = [view.export_glb() for _ in range(3)]  # same second: three files
        assert len(set(paths)) == 3 and all(p.stat().st_size > 1000 for p in paths)
        g = trimesh.load(paths[-1])
        names = set(g.geometry)
        assert {"layers_tripod_workspace_inner", "layers_tripod_workspace_boundary"} <= names
        assert not any("serial_workspace" in n for n in names)
        inner = g.geometry["layers_tripod_workspace_inner"]
        lay = view.layers.layers["tripod_workspace"]
        assert inner.volume == pytest.approx(lay.inner.count * lay.delta**3, rel=1e-3)
        colours = tuple(inner.visual.face_colors[0][:3])
        assert colours == palette.layer_colors("tripod_workspace")[0]
        # in frame 0: the layer's voxel centres moved by frame 1's pose
        rot, t = frame1_transform(view.config.phi, scene.tripod.base_offset_x,
                                  scene.tripod.base_offset_y)  # fmt: skip
        c = lay.inner.to_points() @ rot.T + t
        assert np.allclose(np.asarray(inner.bounds).mean(0), 0.5 * (c.min(0) + c.max(0)),
                           atol=lay.delta)  # fmt: skip
        stl = trimesh.load(view.export_stl())
        assert len(stl.faces) == sum(len(m.faces) for m in g.geometry.values())
        # the notice names the whole file
        view.gui.export_stl.value = True
        newest = max((view.out_dir).glob("*.stl"), key=lambda p: p.stat().st_mtime_ns)
        assert f"**{newest.name}**" in view.gui.export_status.content
    finally:
        view.close()


def test_clicking_a_body_shows_its_name(view):
    from kinematics.interference import link_segments

    a, b = link_segments(view.model, view.config.as_array())[0][LINK_NAMES.index("serial2")]
    mid = 0.5 * (a + b)
    eye = mid + np.array([0.0, -1.0, 0.3])
    view.pick("serial2", eye, mid - eye)  # what a click on the link in the browser calls
    lab = view.picked_label
    assert lab.visible and lab.text == "serial2"
    assert np.linalg.norm(lab.position - mid) < 0.05
    view.pick("serial2", eye, mid - eye)  # a second click hides it
    assert not lab.visible
    view.pick("turntable", eye, mid - eye)
    assert lab.visible and lab.text == "turntable"
