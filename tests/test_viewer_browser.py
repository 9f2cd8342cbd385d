"""viewer in a real browser (headless chromium, software WebGL): the page renders the
robots, a slider moved *in the browser* reaches Python, and the picture shows a colliding
link red (Fig. 12a) and no red when nothing collides (Fig. 12b)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from kinematics.config import load_scene
from viewer.cell_view import CellView

pytestmark = pytest.mark.browser

H, W = 384, 512


def red_fraction(img: np.ndarray) -> float:
    rgb = img[..., :3].astype(np.int32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return float(((r > 110) & (r > 2.2 * g) & (r > 2.2 * b)).mean())


def link_fraction(img: np.ndarray) -> float:
    """Pixels of the blue tripod links (not the grey grid, not the white background)."""
    rgb = img[..., :3].astype(np.int32)
    return float((rgb[..., 2] > rgb[..., 0] + 40).mean())


def wait_until(cond, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


@pytest.fixture
def cell(tmp_path):
    scene = load_scene()
    view = CellView(scene, port=0, pose=scene.poses[1].name, out_dir=tmp_path,
                    load_layers=False)  # fmt: skip
    yield view
    view.close()


def open_page(page, view):
    page.goto(view.url)
    wait_until(lambda: view.server.get_clients(), 30, "the websocket client")
    page.wait_for_selector('canvas[data-engine^="three.js"]', timeout=30_000)
    page.add_style_tag(content=".mantine-Notifications-root{display:none!important}")
    return next(iter(view.server.get_clients().values()))


def slider_uuid(page, label: str) -> str:
    return page.locator(f"label:text-is('{label}')").get_attribute("for", timeout=30_000)


def test_page_renders_robots_no_red_when_free(page, cell):
    """Fig. 12b: the robots are drawn, and nothing is red."""
    client = open_page(page, cell)
    assert not cell.last.collides
    img = client.get_render(H, W, timeout=60)
    assert link_fraction(img) > 3e-3, "robots not rendered"
    assert red_fraction(img) < 1e-4, "red pixels although nothing collides"


def test_browser_slider_turns_colliding_link_red(page, cell):
    """Fig. 12a reached by typing into the sliders' number boxes in the browser."""
    client = open_page(page, cell)
    for label, value in (("θ1 [°]", 30), ("θ2 [°]", 35), ("θ3 [°]", -20)):
        box = page.locator(f"[id='{slider_uuid(page, label)}'] ~ div input")
        box.fill(str(value))
        box.press("Enter")
    wait_until(lambda: cell.last.collides and abs(np.degrees(cell.config.theta3) + 20) < 1e-6,
               10, "the slider callbacks")  # fmt: skip
    assert {"leg3", "serial1"} <= set(cell.last.red)
    img = client.get_render(H, W, timeout=60)
    assert red_fraction(img) > 1e-3, "colliding links not red in the picture"

    # keyboard on a slider thumb reaches Python too (one 0.5° step)
    thumb = page.locator(f"[id='{slider_uuid(page, 'θ1 [°]')}'] [role='slider']")
    thumb.focus()
    thumb.press("ArrowRight")
    wait_until(lambda: np.degrees(cell.config.theta1) > 30.25, 10, "the keyboard callback")
    assert np.degrees(cell.config.theta1) == pytest.approx(30.5)

    # the screenshot button's path: server-side render of this client to PNG
    png = cell.screenshot(client=client, height=H, width=W)
    assert png.exists() and png.stat().st_size > 1000
