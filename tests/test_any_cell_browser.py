"""viewer for any cell in a real browser (headless chromium, software WebGL): tripod_ur5 and
two_pandas render (with their URDF visual meshes), nothing is red in a free named pose, the
colliding named pose shows red links, and hiding the capsule overlay changes
the picture (the URDF meshes stay)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.test_viewer_browser import H, W, open_page, red_fraction, wait_until
from viewer.any_cell import AnyCellView

pytestmark = pytest.mark.browser


def drawn_fraction(img: np.ndarray) -> float:
    """Pixels that are neither the near-white background nor grey grid lines."""
    rgb = img[..., :3].astype(np.int32)
    spread = rgb.max(axis=-1) - rgb.min(axis=-1)
    return float(((spread > 30) | (rgb.max(axis=-1) < 120)).mean())


@pytest.fixture(params=["tripod_ur5", "two_pandas"])
def view(request):
    v = AnyCellView(f"assets/scenes/{request.param}.toml", port=0)
    yield v
    v.close()


def test_renders_and_colliding_pose_is_red(page, view):
    assert view.urdf, view.problems
    free = next(p for p in view.cf.poses if p.expect == "free")
    hit = next(p for p in view.cf.poses if p.expect == "links")
    view.set_named_pose(free.name)
    client = open_page(page, view)
    img = client.get_render(H, W, timeout=60)
    assert drawn_fraction(img) > 0.01, "page blank: robots not rendered"
    assert red_fraction(img) < 1e-4, "red pixels although nothing collides"

    view.gui.poses.value = hit.name  # as the dropdown does
    wait_until(lambda: view.last.collides, 10, "the colliding pose")
    img = client.get_render(H, W, timeout=60)
    red = red_fraction(img)
    assert red > 1e-3, "colliding links not red in the picture"

    view.gui.show_capsules.value = False  # the overlay toggle: visual meshes (+ boxes)
    assert not any(h.visible for h in view.links)
    after = client.get_render(H, W, timeout=60)
    changed = (np.abs(after[..., :3].astype(int) - img[..., :3].astype(int)).max(-1) > 40).mean()
    assert changed > 2e-3 and drawn_fraction(after) > 0.01
    view.gui.show_capsules.value = True
