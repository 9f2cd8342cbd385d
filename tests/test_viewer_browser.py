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


# ----------------------------------------------------------------------------- no desync

BURST_SLIDERS = ("θ1 [°]", "θ2 [°]", "θ3 [°]", "λ [°]", "z [mm]")

_READ_SLIDERS_JS = """labels => labels.map(text => {
    const label = [...document.querySelectorAll('label')].find(l => l.textContent === text);
    const root = document.getElementById(label.getAttribute('for'));
    const thumb = root.querySelector('[role=slider]');
    const box = root.parentElement.querySelector('input.mantine-NumberInput-input');
    return [parseFloat(thumb.getAttribute('aria-valuenow')), parseFloat(box.value)];
})"""


def shown_sliders(page) -> dict[str, tuple[float, float]]:
    """label -> (thumb value, number-box value) as the page displays them."""
    vals = page.evaluate(_READ_SLIDERS_JS, list(BURST_SLIDERS))
    return {lab: (a, b) for lab, (a, b) in zip(BURST_SLIDERS, vals)}


def shown_readout(page) -> str:
    return page.get_by_text("Checked pose:").inner_text(timeout=10_000)


def test_input_bursts_from_two_clients_end_in_one_configuration(browser, cell):
    """≥ 500 key presses over five sliders from two browsers (in turns, and both on the
    same slider interleaved): afterwards both pages' thumbs and number boxes, the server's
    sliders and configuration, each page's read-out and the red links agree."""
    from kinematics.interference import check_detail
    from kinematics.params import from_edge_units
    from viewer.gui import pose_text

    pages = []
    for _ in range(2):
        ctx = browser.new_context(viewport={"width": 800, "height": 700})
        pages.append(ctx.new_page())
    try:
        for pg in pages:
            pg.goto(cell.url)
        wait_until(lambda: len(cell.server.get_clients()) == 2, 60, "two websocket clients")
        thumbs = []
        for pg in pages:
            pg.wait_for_selector('canvas[data-engine^="three.js"]', timeout=60_000)
            thumbs.append({lab: pg.locator(f"[id='{slider_uuid(pg, lab)}'] [role='slider']")
                           for lab in BURST_SLIDERS})  # fmt: skip
        rng = np.random.default_rng(7)
        presses = 0

        def burst(k: int, label: str, n: int) -> None:
            nonlocal presses
            thumbs[k][label].focus()
            for key in rng.choice(["ArrowRight", "ArrowLeft"], size=n, p=[0.6, 0.4]):
                pages[k].keyboard.press(str(key))
                presses += 1

        for r in range(6):  # in turns: client A on one slider, then B on another
            for k in (0, 1):
                burst(k, BURST_SLIDERS[(2 * r + k) % len(BURST_SLIDERS)], 25)
        for label in ("θ2 [°]", "λ [°]"):  # both clients on the same slider, interleaved
            for t in thumbs:
                t[label].focus()
            for key in rng.choice(["ArrowRight", "ArrowLeft"], size=60, p=[0.6, 0.4]):
                for pg in pages:
                    pg.keyboard.press(str(key))
                    presses += 1
        assert presses >= 500

        server = {lab: cell.gui.sliders[f] for lab, f in zip(
            BURST_SLIDERS, ("theta1", "theta2", "theta3", "lam", "z"))}  # fmt: skip
        state = {}

        def settled() -> bool:
            state["pages"] = [shown_sliders(pg) for pg in pages]
            state["server"] = {lab: float(s.value) for lab, s in server.items()}
            return all(v == (state["server"][lab],) * 2 for shown in state["pages"]
                       for lab, v in shown.items())  # fmt: skip

        try:
            wait_until(settled, 30, "all displayed sliders to equal the server's")
        except AssertionError:
            raise AssertionError(f"desync after {presses} presses: {state}") from None
        cfg = cell.config
        for s in server.values():
            f = next(f for f, h in cell.gui.sliders.items() if h is s)
            assert getattr(cfg, f) == pytest.approx(from_edge_units(f, float(s.value)), abs=1e-12)
        # the read-out (server text and what each page shows) is for that configuration
        wait_until(lambda: cell.last.config == cfg, 10, "the last update")
        expected = f"Checked pose: {pose_text(cfg)}"
        assert expected in cell.gui.readout.content
        for pg in pages:
            wait_until(lambda pg=pg: shown_readout(pg) == expected, 15, "the page's read-out")
        rep = check_detail(cell.model, cfg.as_array())[0]
        red = {cell.model.body_names[b] for p in rep.colliding for b in rep.pairs[p]}
        assert set(cell.last.red) == red
        for name, parts in cell.bodies.items():
            is_red = any(tuple(p.handle.color) == (230, 25, 25) for p in parts)
            assert is_red == (name in red), name
    finally:
        for pg in pages:
            pg.context.close()


# ----------------------------------------------------------------------------- named poses


def pick_pose(page, name: str) -> None:
    """Choose ``name`` in the "Named pose" dropdown (Mantine Select) with the mouse."""
    page.locator(f"[id='{slider_uuid(page, 'Named pose')}']").click()
    page.get_by_role("option", name=name, exact=True).click()


def test_re_picking_a_named_pose_in_the_browser_re_applies_it(page, cell):
    """Fig. 12a picked, a slider moved (the dropdown shows "(custom)"), Fig. 12a picked
    again: the server is back on the pose and the page's sliders show it."""
    from viewer.gui import CUSTOM

    target = cell.scene.poses[0]
    open_page(page, cell)
    pick_pose(page, target.name)
    wait_until(lambda: cell.config == target.config, 15, "the first pick")
    thumb = page.locator(f"[id='{slider_uuid(page, 'θ3 [°]')}'] [role='slider']")
    thumb.focus()
    for _ in range(4):
        thumb.press("ArrowRight")
    wait_until(lambda: cell.config.theta3 > target.config.theta3 + np.radians(1.9), 15,
               "the slider move")  # fmt: skip
    dropdown = page.locator(f"[id='{slider_uuid(page, 'Named pose')}']")
    wait_until(lambda: dropdown.input_value() == CUSTOM, 15, "the dropdown to say (custom)")
    pick_pose(page, target.name)
    wait_until(lambda: cell.config == target.config, 15, "the pose re-applied")
    want = float(np.degrees(target.config.theta3))
    wait_until(lambda: float(thumb.get_attribute("aria-valuenow")) == pytest.approx(want), 15,
               "the page's θ3 slider back on the pose")  # fmt: skip
    assert dropdown.input_value() == target.name
    assert cell.last.collides and {"leg3", "serial1"} <= set(cell.last.red)


# ----------------------------------------------------------------------------- screenshots


@pytest.fixture(scope="module")
def shot(browser, tmp_path_factory):
    """One view and one page for the screenshot tests below (each sets its own pose)."""
    scene = load_scene()
    view = CellView(scene, port=0, pose=scene.poses[1].name,
                    out_dir=tmp_path_factory.mktemp("shots"), load_layers=False)  # fmt: skip
    ctx = browser.new_context(viewport={"width": 1024, "height": 768})
    page = ctx.new_page()
    client = open_page(page, view)
    yield view, page, client
    ctx.close()
    view.close()


def look_at(target, eye):
    """(wxyz, position) of a viser render camera (OpenCV axes: x right, y down, z ahead)
    at ``eye`` looking at ``target``, z up in the picture."""
    from viewer.poses import wxyz_from_matrix

    eye = np.asarray(eye, float)
    fwd = np.asarray(target, float) - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    return wxyz_from_matrix(np.column_stack([right, down, fwd])), eye


def project(points, wxyz, eye, fov, h, w):
    """Pixel (row, col) of world points (N, 3) in a get_render(h, w, fov=) picture."""
    from viewer.poses import matrix_from_wxyz

    pc = (np.asarray(points, float) - eye) @ matrix_from_wxyz(wxyz)
    f = 0.5 * h / np.tan(0.5 * fov)
    return np.stack([f * pc[:, 1] / pc[:, 2] + h / 2, f * pc[:, 0] / pc[:, 2] + w / 2], -1)


def outward_normal(view, d, e) -> np.ndarray:
    """A unit vector perpendicular to the segment d-e pointing away from the cell."""
    from kinematics.interference import link_segments

    u = (e - d) / np.linalg.norm(e - d)
    n1 = np.cross(u, [0.0, 0.0, 1.0])
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(u, n1)
    centre = link_segments(view.model, view.config.as_array())[0].reshape(-1, 3).mean(axis=0)
    away = 0.5 * (d + e) - centre
    return max((n1, -n1, n2, -n2), key=lambda n: float(n @ away))


def amber(rgb: np.ndarray) -> np.ndarray:
    r, g, b = (rgb[..., k].astype(np.int32) for k in range(3))
    return (r > 120) & (g > 0.4 * r) & (g < 0.9 * r) & (b < 0.45 * r)


def test_over_long_leg_is_one_strained_leg_in_the_picture(shot):
    """z = 700 mm: legs ≈ 762 mm > l_max. Along leg 1 (seen from outside the cell) the
    picture is amber from near D to near E — no gap between the two parts."""
    from kinematics.interference import link_segments
    from kinematics.params import MM

    view, _, client = shot
    view.set_pose(view.home, z=700 * MM)
    d, e = link_segments(view.model, view.config.as_array())[0][0]
    mid = 0.5 * (d + e)
    eye = mid + 0.9 * outward_normal(view, d, e)
    wxyz, eye = look_at(mid, eye)
    fov = 0.9
    img = client.get_render(H, W, wxyz=wxyz, position=eye, fov=fov, timeout=60)
    t = np.linspace(0.15, 0.85, 15)[:, None]
    px = np.round(project(d + t * (e - d), wxyz, eye, fov, H, W)).astype(int)
    assert ((px >= 2) & (px < [H - 2, W - 2])).all(), "leg outside the picture"
    hits = [amber(img[r - 2 : r + 3, c - 2 : c + 3]).any() for r, c in px]
    assert all(hits), f"leg not drawn whole along its axis: {hits}"
    view.reset()


def test_colliding_turntable_is_see_through_not_a_red_slab(shot):
    """Fig. 12c (serial arm into the turntable): the colliding links are red, and the
    turntable is a light see-through red with an outline — far fewer pixels of solid
    (shaded) red than an opaque red slab would cover."""
    view, _, client = shot
    view.set_named_pose(2)
    assert "turntable" in view.last.red
    table = view.bodies["turntable"][0].handle
    wxyz, eye = look_at(view.last.closest.mean(axis=0), view.camera_pose("fit")[0])
    slab, red = [], []
    for opacity in (None, table.opacity):  # an opaque red slab (as before), then as drawn
        table.opacity = opacity
        view.outlines["turntable"].visible = opacity is not None
        img = client.get_render(H, W, wxyz=wxyz, position=eye, fov=0.9, timeout=60)
        r, g, b = (img[..., k].astype(np.int32) for k in range(3))
        slab.append(float(((r > 90) & (g < 45) & (b < 45)).mean()))
        red.append(red_fraction(img))
    assert slab[0] > 0.05, "the opaque slab was not in the picture"
    assert slab[1] < 0.25 * slab[0], slab
    assert red[1] > 1e-3, "colliding links not red"
    view.reset()


def test_camera_preset_buttons_move_the_browser_camera(shot):
    """The Top and Front buttons clicked in the page move that client's camera to the
    presets; both pictures show the robots and differ."""
    view, page, client = shot
    imgs = {}
    for name in ("Top", "Front"):
        page.get_by_role("button", name=name, exact=True).click()
        want, at = view.camera_pose(name.lower())
        wait_until(lambda w=want: np.allclose(client.camera.position, w, atol=1e-3), 20,
                   f"the {name} camera")  # fmt: skip
        imgs[name] = client.get_render(H, W, timeout=60)
        assert link_fraction(imgs[name]) > 3e-3, f"robots not in the {name} picture"
    top, front = (imgs[k].astype(np.int32) for k in ("Top", "Front"))
    assert np.abs(top - front).mean() > 5.0
