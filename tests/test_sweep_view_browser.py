"""The sweep heat map in a real browser (headless chromium, software WebGL): the cells are
drawn on the floor in the colours of their values (the smallest distance purple, the largest
yellow), and a picked point is outlined."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from sweep.view import SweepView
from tests.test_sweep_view import DIST, write_placement_store
from viewer.cell_view import CellView

pytestmark = pytest.mark.browser

H, W = 480, 640
FOV = 0.9  # [rad] vertical field of view of the top-down render


def wait_until(cond, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def pixel_of(p, cam) -> tuple[int, int]:
    """Pixel (row, col) of world point p seen by a top-down camera at ``cam`` (OpenCV
    convention, wxyz = (0, 1, 0, 0): image x along +x0, image y along -y0)."""
    f = 0.5 * H / math.tan(0.5 * FOV)
    depth = cam[2] - p[2]
    u = 0.5 * W + f * (p[0] - cam[0]) / depth
    v = 0.5 * H - f * (p[1] - cam[1]) / depth
    return int(round(v)), int(round(u))


def test_heat_map_is_drawn_in_the_colours_of_its_values(page, tmp_path):
    write_placement_store(tmp_path / "s")
    view = CellView(port=0, load_layers=False, out_dir=tmp_path)
    try:
        sv = SweepView(view, tmp_path / "s")
        # beside the cell (at the placement's x_s, y_s the arm would hide part of it)
        sv.set_axes("placement.x_mm", "placement.lambda_deg")
        g, lay = sv.grid, sv.layout_
        assert g.column == DIST and not lay.spatial
        page.goto(view.url)
        wait_until(lambda: view.server.get_clients(), 30, "the websocket client")
        page.wait_for_selector('canvas[data-engine^="three.js"]', timeout=30_000)
        client = next(iter(view.server.get_clients().values()))
        x0, y0, x1, y1 = lay.box
        cam = (0.5 * (x0 + x1), 0.5 * (y0 + y1), sv._z() + 1.6)
        img = client.get_render(H, W, position=cam, wxyz=(0.0, 1.0, 0.0, 0.0), fov=FOV,
                                timeout=60).astype(np.int32)  # fmt: skip
        fin = np.isfinite(g.value)
        lo, hi = int(np.argmin(np.where(fin, g.value, np.inf))), int(np.argmax(
            np.where(fin, g.value, -np.inf)))  # fmt: skip
        samples = {}
        for name, i in (("lowest", lo), ("highest", hi)):
            r, c = pixel_of((*lay.centres[i], sv._z()), cam)
            patch = img[r - 2 : r + 3, c - 2 : c + 3, :3].reshape(-1, 3)
            samples[name] = np.median(patch, axis=0)
        low, high = samples["lowest"], samples["highest"]
        # viridis: the lowest value is dark purple (blue over green), the highest yellow
        assert low[2] > low[1] + 30 and low.sum() < 450, f"lowest cell shows {low}"
        assert high[0] > high[2] + 60 and high[1] > high[2] + 60, f"highest cell shows {high}"
        assert np.abs(low - high).sum() > 200
        # every cell is drawn: the centre pixel of each is not the white background
        for i in range(len(g.rows)):
            r, c = pixel_of((*lay.centres[i], sv._z()), cam)
            assert img[r, c, :3].min() < 235, f"cell {i} not drawn: {img[r, c, :3]}"
        # the legend in the panel: the column, its unit, the colour bar's ends
        bar = page.locator("div[style*='linear-gradient']").first
        bar.wait_for(state="visible", timeout=30_000)
        legend = bar.locator("xpath=..").inner_text()
        assert f"{DIST} [mm]" in legend
        assert f"{g.legend.lo:g}" in legend and f"{g.legend.hi:g}" in legend
        # picking a point outlines its cell in dark
        sv.pick(int(g.rows[lo]))
        img2 = client.get_render(H, W, position=cam, wxyz=(0.0, 1.0, 0.0, 0.0), fov=FOV,
                                 timeout=60).astype(np.int32)  # fmt: skip
        cx, cy = lay.centres[lo]
        r, c = pixel_of((cx, cy - 1.08 * lay.half[1], sv._z()), cam)
        edge = img2[r - 3 : r + 4, c - 3 : c + 4, :3]
        assert edge.sum(axis=2).min() < 150, "the picked cell is not outlined"
    finally:
        view.server.stop()
