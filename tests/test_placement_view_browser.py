"""The placement map in a real browser (headless chromium): seen from above, the map's
squares are drawn in the verdicts' colours and the current placement is a dark ring around
the arm's column (a disc would hide under it); the legend names the three verdicts and the
marker in the panel (DOM)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coverings.placement import save_map
from viewer.cell_view import CellView
from viewer.placement_view import COLORS, PlacementMapView

pytestmark = pytest.mark.browser

H, W = 480, 640
FOV = 0.9


def pixel_of(p, cam) -> tuple[int, int]:
    """(row, col) of world point p for a top-down camera at ``cam`` (wxyz (0, 1, 0, 0))."""
    f = 0.5 * H / math.tan(0.5 * FOV)
    depth = cam[2] - p[2]
    return (int(round(0.5 * H - f * (p[1] - cam[1]) / depth)),
            int(round(0.5 * W + f * (p[0] - cam[0]) / depth)))  # fmt: skip


def test_map_ring_and_legend_in_the_browser(page, tmp_path):
    view = CellView(port=0, load_layers=False, out_dir=tmp_path)
    try:
        sc = view.scene
        xs, ys = np.linspace(-0.6, 0.0, 13), np.linspace(-0.5, 0.1, 13)
        d = np.full((1, 13, 13), np.inf)  # safe everywhere ...
        d[0, :, :4] = 0.0  # ... but intersecting at the lowest y
        save_map(tmp_path / f"placement_map_{sc.name}.npz", sc, xs, ys, np.array([view.config.lam]),
                 d, 0.037)  # fmt: skip
        pm = PlacementMapView(view)
        view.set_pose(x_s=-0.3, y_s=-0.2)
        pm.toggle.value = True
        page.goto(view.url)
        page.wait_for_selector('canvas[data-engine^="three.js"]', timeout=60_000)
        client = next(iter(view.server.get_clients().values()))
        z = view.floor_z
        cam = (-0.3, -0.2, z + 1.2)
        img = client.get_render(H, W, position=cam, wxyz=(0.0, 1.0, 0.0, 0.0), fov=FOV,
                                timeout=60).astype(np.int32)  # fmt: skip
        # the ring: dark pixels all around (x_s, y_s) at its radius
        r = pm.marker_radius
        dark = 0
        for a in np.linspace(0, 2 * math.pi, 24, endpoint=False):
            row, col = pixel_of((-0.3 + r * math.cos(a), -0.2 + r * math.sin(a), z), cam)
            patch = img[row - 2 : row + 3, col - 2 : col + 3, :3].sum(axis=2)
            dark += patch.min() < 3 * 90
        assert dark >= 20, f"ring visible at only {dark} of 24 points"
        # the squares: green where safe, red where the areas intersect (well off the ring)
        for (x, y), k in (((-0.55, 0.05), 2), ((-0.55, -0.45), 0)):
            row, col = pixel_of((x, y, z), cam)
            got = np.median(img[row - 2 : row + 3, col - 2 : col + 3, :3].reshape(-1, 3), 0)
            assert np.abs(got - COLORS[k]).max() < 40, f"({x}, {y}): {got} != {COLORS[k]}"
        # the legend in the panel
        headers = page.get_by_text("Placement map", exact=True)
        legend = page.get_by_text("current placement (ring)")
        for i in range(headers.count()):  # open the folder (collapsed by default)
            headers.nth(i).click()
            try:
                legend.wait_for(state="visible", timeout=5_000)
                break
            except Exception:  # noqa: BLE001 - not this header: try the next one
                continue
        assert legend.is_visible(), "the legend is not shown with the map"
        text = page.locator("body").inner_text(timeout=30_000)
        for label in ("safe", "collision possible", "intersect", "current placement"):
            assert label in text
    finally:
        view.server.stop()
