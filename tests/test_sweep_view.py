"""The sweep heat map of the viewer (sweep.view), without a browser: the cells show
the store's values, picking a point moves the sliders or rebuilds the scene, and a store
that cannot be shown is an error message, never a crash."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from kinematics.config import ASSETS
from kinematics.params import DEG, MM
from sweep.design import design_points
from sweep.spec import spec_from_dict
from sweep.store import ResultStore, read_table
from sweep.view import SweepView, SweepViewError, heat_grid, load_sweep
from viewer import meshes, palette
from viewer.cell_view import CellView
from viewer.placement_view import COLORS

SCENE = str(ASSETS / "scenes" / "paper.toml")
DIST = "placement.current.distance_mm"
VERDICT = "placement.current.verdict"


def placement_spec():
    return spec_from_dict({
        "scene": SCENE,
        "parameters": {
            "placement.x_mm": {"min": -400, "max": -100, "steps": 4},
            "placement.y_mm": {"values": [-300, -200, -100]},
            "placement.lambda_deg": {"values": [100, 150]},
        },
        "outputs": {"placement": {"sets": {"current": ["current"]}}},
    })  # fmt: skip


def design_spec():
    return spec_from_dict({
        "scene": SCENE,
        "parameters": {
            "tripod.base_radius_mm": {"values": [300, 400]},
            "tripod.leg_max_mm": {"values": [600, 700]},
            "covering.delta_mm": {"values": [20]},
        },
        "outputs": {"volumes": ["tripod_workspace"]},
    })  # fmt: skip


def fake_distance(x, y, lam):
    return 2000.0 + x + 10 * y + lam  # [mm], distinct on every cell of a slice


def write_placement_store(path, *, error_at=None, inf_at=None):
    spec = placement_spec()
    rows = []
    for p in design_points(spec):
        x, y, lam = (p.params[k] for k in spec.keys)
        d = fake_distance(x, y, lam)
        if p.index == inf_at:
            d = math.inf
        err = "serial base inside the turntable" if p.index == error_at else None
        rows.append({
            "key": p.key, "index": p.index, **p.params, "seconds": 0.01, "error": err,
            DIST: None if err else d,
            VERDICT: None if err else ("intersect" if d < 0 else "possible" if d < 500
                                       else "safe"),
            "placement.current.pose": None if err else "current", "footprint_m2": 1.0,
        })  # fmt: skip
    st = ResultStore(path, spec)
    st.write(rows[:10])  # two parts, as two tasks write them
    st.write(rows[10:])
    return spec


@pytest.fixture()
def view(tmp_path):
    v = CellView(port=0, load_layers=False, out_dir=tmp_path)
    yield v
    v.server.stop()


def test_cells_show_the_stores_values(tmp_path):
    write_placement_store(tmp_path / "s", error_at=4, inf_at=6)  # λ = 100°
    data = load_sweep(tmp_path / "s")
    assert data.axes == ("placement.x_mm", "placement.y_mm", "placement.lambda_deg")
    table = read_table(tmp_path / "s").to_pylist()
    g = heat_grid(data, "placement.x_mm", "placement.y_mm", DIST, {"placement.lambda_deg": 100.0})
    assert len(g.rows) == 12
    for i, r in enumerate(g.rows):
        row = table[r]
        assert row["placement.lambda_deg"] == 100.0
        assert (g.x[i], g.y[i]) == (row["placement.x_mm"], row["placement.y_mm"])
        if row["error"]:
            assert math.isnan(g.value[i]) and tuple(g.colors[i]) == palette.HEAT_ERROR
        elif row[DIST] == math.inf:
            assert tuple(g.colors[i]) == palette.HEAT_BEYOND
        else:
            assert g.value[i] == row[DIST]
    fin = np.isfinite(g.value) & (g.value < math.inf)
    assert g.legend.lo == g.value[fin].min() and g.legend.hi == g.value[fin].max()
    assert g.legend.unit == "mm"
    assert {lab.split(":")[0] for lab, _ in g.legend.extra} == {"+inf", "recorded with an error"}
    # the colour follows the value: the smallest is the scale's first stop, the largest its last
    assert tuple(g.colors[np.argmin(np.where(fin, g.value, np.inf))]) == palette.VIRIDIS[0]
    assert tuple(g.colors[np.argmax(np.where(fin, g.value, -np.inf))]) == palette.VIRIDIS[-1]
    assert len({tuple(c) for c in g.colors[fin]}) == fin.sum()  # distinct values, colours
    html = g.legend.html()
    assert "[mm]" in html and "linear-gradient" in html


def test_verdicts_are_categories_with_the_placement_maps_colours(tmp_path):
    write_placement_store(tmp_path / "s")
    data = load_sweep(tmp_path / "s")
    g = heat_grid(data, "placement.x_mm", "placement.lambda_deg", VERDICT,
                  {"placement.y_mm": -200.0})  # fmt: skip
    cols = {v: tuple(int(c) for c in COLORS[i]) for i, v in enumerate(("intersect", "possible",
                                                                        "safe"))}  # fmt: skip
    verdicts = [data.columns[VERDICT][r] for r in g.rows]
    assert len(set(verdicts)) > 1
    for v, c in zip(verdicts, g.colors, strict=True):
        assert tuple(c) == cols[v]
    assert [lab for lab, _ in g.legend.categories] == sorted(
        set(verdicts), key=("intersect", "possible", "safe").index
    )


def test_picking_a_placement_point_moves_the_sliders(tmp_path, view):
    write_placement_store(tmp_path / "s")
    sv = SweepView(view, tmp_path / "s")
    assert sv.layout_.spatial and sv.grid.column == DIST
    for row in (int(sv.grid.rows[0]), int(sv.grid.rows[-1])):
        p = sv.data.point(row)
        assert sv.pick(row)
        assert sv.view is view and sv.rebuilds == 0  # same geometry: only the sliders move
        s = view.gui.sliders
        assert s["x_s"].value == p["placement.x_mm"] and s["y_s"].value == p["placement.y_mm"]
        assert s["lam"].value == pytest.approx(p["placement.lambda_deg"])
        c = view.config
        assert (c.x_s, c.y_s) == pytest.approx((p["placement.x_mm"] * MM,
                                                p["placement.y_mm"] * MM))  # fmt: skip
        assert c.lam == pytest.approx(p["placement.lambda_deg"] * DEG)
        assert sv.marker is not None and sv.marker.visible
    # a click: the ray through a cell's centre picks that cell's point
    i = 5
    cx, cy = sv.layout_.centres[i]
    row = sv.pick_at((cx + 0.01, cy - 0.01, 3.0), (0.0, 0.0, -1.0))
    assert row == int(sv.grid.rows[i]) and sv.picked == row
    assert view.config.x_s == pytest.approx(sv.data.point(row)["placement.x_mm"] * MM)
    assert sv.pick_at((5.0, 5.0, 3.0), (0.0, 0.0, -1.0)) is None  # off the map
    # the dropdown lists the slice's points
    assert len(sv.points.options) == 1 + len(sv.grid.rows)


def test_axes_and_fixed_values_from_the_gui_state(tmp_path, view):
    write_placement_store(tmp_path / "s")
    sv = SweepView(view, tmp_path / "s")
    assert set(sv.fixed) == {"placement.lambda_deg"}
    sv.set_axes("placement.x_mm", "placement.lambda_deg")
    assert set(sv.fixed) == {"placement.y_mm"} and not sv.layout_.spatial
    assert len(sv.grid.rows) == 8
    assert set(sv.data.params[sv.grid.rows, 1]) == {-300.0}
    sv.set_fixed("placement.y_mm", -100.0)
    assert set(sv.data.params[sv.grid.rows, 1]) == {-100.0}
    sv.set_fixed("placement.y_mm", None)  # "(any)": cells hold several points
    assert len(sv.grid.rows) == 8 and sv.grid.overlaps == 16
    assert "hidden" in sv.status.content
    sv.set_column(VERDICT)
    assert sv.grid.legend.categories


def write_design_store(path, *, with_error=True):
    spec = design_spec()
    rows = []
    for p in design_points(spec):
        r, lmax = p.params["tripod.base_radius_mm"], p.params["tripod.leg_max_mm"]
        err = "a point recorded with an error" if with_error and (r, lmax) == (400, 700) else None
        rows.append({"key": p.key, "index": p.index, **p.params, "seconds": 0.1, "error": err,
                     "tripod_workspace.certain_m3": None if err else r * lmax * 1e-7,
                     "tripod_workspace.possible_m3": None if err else r * lmax * 2e-7})  # fmt: skip
    ResultStore(path, spec).write(rows)
    return spec


def test_picking_a_design_point_rebuilds_the_scene(tmp_path, view):
    write_design_store(tmp_path / "d")
    sv = SweepView(view, tmp_path / "d")
    assert sv.data.axes == ("tripod.base_radius_mm", "tripod.leg_max_mm")
    assert "covering.delta_mm" in sv.info.content  # constant: listed, not an axis
    row = next(i for i in range(sv.data.n)
               if sv.data.point(i) == {"tripod.base_radius_mm": 300.0,
                                       "tripod.leg_max_mm": 600.0,
                                       "covering.delta_mm": 20.0})  # fmt: skip
    assert sv.pick(row)
    assert sv.rebuilds == 1 and sv.view is not view and sv.view.server is view.server
    tp = sv.view.scene.tripod
    assert tp.base_radius == pytest.approx(0.3) and tp.leg_max == pytest.approx(0.6)
    assert sv.view.scene.covering.delta == pytest.approx(0.02)
    # the panel and the heat map are back, the picked cell outlined
    assert sv.cells is not None and sv.grid is not None and len(sv.grid.rows) == 4
    assert sv.marker.visible and "Design point" in sv.status.content

    # the drawn legs follow the new geometry (the scene was rebuilt, not only re-posed)
    def plate_radius(v):
        verts = meshes.mesh_arrays(v.parts["base_plate"].solid)[0]
        return float(np.linalg.norm(verts[:, :2], axis=1).max())

    assert plate_radius(sv.view) == pytest.approx(0.3, abs=0.02)
    assert plate_radius(view) == pytest.approx(view.scene.tripod.base_radius, abs=0.02)
    # a point recorded with an error: shown as such, the cell stays
    bad = next(i for i in range(sv.data.n) if sv.data.errors[i])
    current = sv.view
    assert not sv.pick(bad)
    assert sv.view is current and "recorded with an error" in sv.status.content
    g = sv.grid
    assert tuple(g.colors[list(g.rows).index(bad)]) == palette.HEAT_ERROR


def test_stores_that_cannot_be_shown(tmp_path, view):
    with pytest.raises(SweepViewError, match="no sweep.json"):
        load_sweep(tmp_path / "missing")
    # one parameter varied
    spec = spec_from_dict({"scene": SCENE, "parameters": {"placement.x_mm": {"values": [-300,
                           -200]}}, "outputs": {"placement": {}}})  # fmt: skip
    rows = [{"key": p.key, "index": p.index, **p.params, "error": None, DIST: 1.0}
            for p in design_points(spec)]  # fmt: skip
    ResultStore(tmp_path / "one", spec).write(rows)
    with pytest.raises(SweepViewError, match="two parameters"):
        load_sweep(tmp_path / "one")
    # no results yet
    ResultStore(tmp_path / "empty", placement_spec())
    with pytest.raises(SweepViewError, match="no results"):
        load_sweep(tmp_path / "empty")
    # damaged sweep.json, damaged part
    write_placement_store(tmp_path / "s")
    meta = tmp_path / "s" / "sweep.json"
    good = meta.read_text()
    meta.write_text(good[: len(good) // 2])
    with pytest.raises(SweepViewError, match="damaged"):
        load_sweep(tmp_path / "s")
    meta.write_text(good)
    part = sorted((tmp_path / "s" / "parts").glob("*.parquet"))[0]
    raw = part.read_bytes()
    part.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(SweepViewError, match="damaged"):
        load_sweep(tmp_path / "s")
    # in the GUI: the panel says why and the viewer keeps running
    sv = SweepView(view, tmp_path / "s")
    assert sv.data is None and "unavailable" in sv.info.content and "damaged" in sv.info.content
    assert sv.load(tmp_path / "one") is False and "two parameters" in sv.info.content
    write_design_store(tmp_path / "d")
    assert sv.load(tmp_path / "d") and sv.data is not None and sv.cells is not None


def test_meta_without_scene_is_damaged(tmp_path):
    write_placement_store(tmp_path / "s")
    meta_path = tmp_path / "s" / "sweep.json"
    meta = json.loads(meta_path.read_text())
    del meta["scene_text"]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(SweepViewError, match="scene_text"):
        load_sweep(tmp_path / "s")


def view_args(store, **over):
    import argparse

    d = dict(sweep=str(store), scene=None, pose=None, host="127.0.0.1", port=0, layers=None,
             once=True, range_check=True)  # fmt: skip
    d.update(over)
    return argparse.Namespace(**d)


def test_view_sweep_once_prints_the_slice(tmp_path, capsys):
    from sweep.view import run_from_args

    write_placement_store(tmp_path / "s", error_at=4)
    assert run_from_args(view_args(tmp_path / "s"), port=0) == 0
    out = capsys.readouterr().out
    assert "24 points, 1 with an error" in out
    assert "placement.x_mm [mm] x placement.y_mm [mm]" in out
    assert "slice: 12 points, placement.lambda_deg [°] = 100" in out
    lo = fake_distance(-400, -300, 100)  # the slice's smallest and largest distances
    hi = fake_distance(-100, -100, 100)
    assert f"colour scale: {lo:g} … {hi:g} mm" in out


def test_view_sweep_bad_input_is_a_config_error(tmp_path):
    """SweepViewError is a ConfigError: the command line's exit code 2, before any start-up."""
    from kinematics.params import ConfigError
    from sweep.view import run_from_args

    with pytest.raises(ConfigError, match="no sweep.json"):
        run_from_args(view_args(tmp_path / "nothing"), port=0)
    write_placement_store(tmp_path / "s")
    with pytest.raises(ConfigError, match="give no scene file"):
        run_from_args(view_args(tmp_path / "s", scene="x.toml"), port=0)


def test_a_real_sweeps_store(tmp_path, view):
    """A store written by ``run_sweep`` (serially): the heat map shows its values, and a
    picked point's sliders are the point's placement."""
    from sweep.run import make_executor, run_sweep

    spec = spec_from_dict({
        "scene": SCENE,
        "parameters": {
            "placement.x_mm": {"values": [-600, -300, 0]},
            "placement.y_mm": {"values": [-300, 100]},
            "placement.lambda_deg": {"values": [120]},
        },
        "outputs": {"placement": {"sets": {"current": ["current"]}}},
    })  # fmt: skip
    with make_executor("synchronous") as ex:
        run_sweep(spec, tmp_path / "r", ex, progress=False)
    table = read_table(tmp_path / "r").to_pylist()
    sv = SweepView(view, tmp_path / "r")
    g = sv.grid
    assert (g.x_key, g.y_key, g.column) == ("placement.x_mm", "placement.y_mm", DIST)
    assert len(g.rows) == len(table) == 6
    for i, r in enumerate(g.rows):
        want = table[r][DIST]
        if want == math.inf:
            assert tuple(g.colors[i]) == palette.HEAT_BEYOND
        else:
            assert g.value[i] == want
    sv.set_column(VERDICT)
    shown = [sv.data.columns[VERDICT][r] for r in sv.grid.rows]
    assert shown == [table[r][VERDICT] for r in sv.grid.rows]
    row = int(sv.grid.rows[-1])
    assert sv.pick(row)
    assert view.gui.sliders["x_s"].value == table[row]["placement.x_mm"]
    assert view.gui.sliders["y_s"].value == table[row]["placement.y_mm"]


def wait_for(cond, what: str, timeout: float = 20.0) -> None:
    import time

    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_gui_dropdowns_drive_the_panel(tmp_path, view):
    """The dropdowns' callbacks (as a browser fires them): pick a point, change an axis,
    fix a parameter, colour by another output."""
    write_placement_store(tmp_path / "s")
    sv = SweepView(view, tmp_path / "s")
    label = sv.points.options[3]
    sv.points.value = label
    row = int(sv.grid.rows[2])
    wait_for(lambda: sv.picked == row, "the picked point")
    wait_for(lambda: view.config.x_s == pytest.approx(sv.data.point(row)["placement.x_mm"] * MM),
             "the sliders")  # fmt: skip
    sv.y_axis.value = "placement.lambda_deg"
    wait_for(lambda: sv.grid is not None and sv.grid.y_key == "placement.lambda_deg", "the axis")
    assert set(sv.fixed) == {"placement.y_mm"}
    sv.fixed["placement.y_mm"].value = "-100"
    wait_for(lambda: set(sv.data.params[sv.grid.rows, 1]) == {-100.0}, "the fixed value")
    sv.color_by.value = VERDICT
    wait_for(lambda: sv.grid.column == VERDICT, "the column")
    assert "safe" in sv.legend.content or "possible" in sv.legend.content


def test_a_sampled_design_is_drawn_by_value(tmp_path, view):
    """Random / Sobol designs: every point a square placed linearly by its values, the
    other parameters at "(any)"; a click finds each point."""
    spec = spec_from_dict({
        "scene": SCENE, "design": {"kind": "random", "n": 9, "seed": 3},
        "parameters": {"placement.x_mm": {"min": -500, "max": -100},
                       "placement.lambda_deg": {"min": 90, "max": 180},
                       "placement.y_mm": {"min": -300, "max": 0}},
        "outputs": {"placement": {}},
    })  # fmt: skip
    rows = [{"key": p.key, "index": p.index, **p.params, "error": None,
             DIST: p.params["placement.x_mm"]} for p in design_points(spec)]  # fmt: skip
    ResultStore(tmp_path / "r", spec).write(rows)
    sv = SweepView(view, tmp_path / "r")
    sv.set_axes("placement.x_mm", "placement.lambda_deg")
    assert sv._fixed == {"placement.y_mm": None} and len(sv.grid.rows) == 9
    lay = sv.layout_
    x0, y0, x1, y1 = lay.box
    assert (lay.centres[:, 0] >= x0).all() and (lay.centres[:, 1] <= y1).all()
    order = np.argsort(sv.grid.x)  # linear in the values: the x order is kept
    assert (np.diff(lay.centres[order, 0]) >= 0).all()
    for cx, cy in lay.centres:  # each point's centre is in a square (its own, or one over it)
        hit = lay.cell_at((cx, cy))
        assert hit is not None
        assert (np.abs(lay.centres[hit] - (cx, cy)) <= np.array(lay.half) * 1.0001).all()


def test_a_scene_that_cannot_be_drawn_leaves_the_previous_one(tmp_path, view, monkeypatch):
    import viewer.cell_view as cv

    write_design_store(tmp_path / "d")
    sv = SweepView(view, tmp_path / "d")
    real = cv.CellView.__init__

    def failing(self, scene=None, **kw):
        if scene is not None and abs(scene.tripod.base_radius - 0.3) < 1e-9:
            raise RuntimeError("no mesh for this")
        real(self, scene, **kw)

    monkeypatch.setattr(cv.CellView, "__init__", failing)
    row = next(i for i in range(sv.data.n) if sv.data.point(i)["tripod.base_radius_mm"] == 300)
    assert not sv.pick(row)
    assert "cannot be drawn: no mesh for this" in sv.status.content
    assert sv.view.scene.tripod.base_radius == view.scene.tripod.base_radius  # the old scene
    assert sv.cells is not None and len(sv.grid.rows) == 4  # and the heat map, redrawn


def test_command_line_view_sweep(tmp_path, capsys):
    """``multirobot view --sweep STORE``: exit code 2 naming the store when it cannot be
    shown; ``--once`` prints the slice and exits 0."""
    from commands.cli import main

    assert main(["view", "--sweep", str(tmp_path / "nothing"), "--once", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert f"--sweep: {tmp_path / 'nothing'}: not a sweep store (no sweep.json)" in err
    write_placement_store(tmp_path / "s")
    (tmp_path / "s" / "sweep.json").write_text("{ half")
    assert main(["view", "--sweep", str(tmp_path / "s"), "--once", "--port", "0"]) == 2
    assert "damaged" in capsys.readouterr().err
    write_placement_store(tmp_path / "t")
    assert main(["view", "--sweep", str(tmp_path / "t"), "--once", "--port", "0"]) == 0
    assert "slice: 12 points" in capsys.readouterr().out
