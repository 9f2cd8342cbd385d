"""The GUI panel (viewer.gui) in a real browser (headless chromium): every slider's min / max
labels are readable (font size, contrast on white) and overlap neither each other, nor the
number box, nor the panel's edges (DOM geometry)."""

from __future__ import annotations

import pytest

from viewer.cell_view import CellView
from viewer.gui import slider_label

pytestmark = pytest.mark.browser


def contrast_on_white(rgb: str) -> float:
    """WCAG contrast ratio of a CSS 'rgb(r, g, b)' colour against white."""
    r, g, b = (int(v) / 255 for v in rgb[rgb.index("(") + 1 : rgb.index(")")].split(",")[:3])

    def lin(c):
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4

    lum = 0.2126 * lin(r) + 0.7152 * lin(g) + 0.0722 * lin(b)
    return 1.05 / (lum + 0.05)


def test_slider_end_labels_readable_and_apart(page, tmp_path):
    view = CellView(port=0, load_layers=False, out_dir=tmp_path)
    try:
        page.goto(view.url)
        page.wait_for_selector(f"label:text-is('{slider_label('lam')}')", timeout=60_000)
        rows = page.evaluate("""() => [...document.querySelectorAll('.mantine-Slider-root')]
          .filter(r => r.getBoundingClientRect().width > 0).map(r => {
            const box = r.parentElement.querySelector('.mantine-NumberInput-input');
            const rb = r.getBoundingClientRect();
            return {id: r.id, left: rb.left, right: rb.right,
                    input: box ? box.getBoundingClientRect().left : null,
                    labels: [...r.querySelectorAll('.mantine-Slider-markLabel')].map(e => {
                      const b = e.getBoundingClientRect(); const cs = getComputedStyle(e);
                      return {text: e.textContent, left: b.left, right: b.right,
                              top: b.top, bottom: b.bottom,
                              size: parseFloat(cs.fontSize), color: cs.color}; })}; })""")
        by_id = {r["id"]: r for r in rows}
        labels = dict(
            page.evaluate(
                "() => [...document.querySelectorAll('label')].map(l => [l.textContent.trim(), "
                "l.htmlFor])"
            )
        )
        for f, s in view.gui.sliders.items():
            uuid = labels.get(slider_label(f))
            assert uuid in by_id, f"slider {slider_label(f)} not drawn"
            r = by_id[uuid]
            lo, hi = r["labels"]
            assert (float(lo["text"]), float(hi["text"])) == (s.min, s.max)
            for lab in (lo, hi):
                assert lab["size"] >= 10.0, f"{lab['text']}: {lab['size']} px is too small"
                assert contrast_on_white(lab["color"]) >= 4.5, f"{lab['text']}: {lab['color']}"
                assert r["left"] - 0.5 <= lab["left"] and lab["right"] <= r["right"] + 0.5
                if r["input"] is not None:
                    assert lab["right"] <= r["input"], "label under the number box"
            assert lo["right"] + 4 <= hi["left"], f"{lo['text']} and {hi['text']} overlap"
    finally:
        view.server.stop()
