"""Browser fixtures for ``@pytest.mark.browser`` tests: headless Debian chromium driven by
playwright with the flags of ../shared/notes/viser-headless.md (SwiftShader WebGL; the path is
relative to the repository root)."""

from __future__ import annotations

import os

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--disable-dev-shm-usage",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
]  # never --disable-gpu together with swiftshader (hangs)
VIEWPORT = {"width": 1024, "height": 768}


@pytest.fixture(scope="session")
def browser():
    """A headless chromium shared by the session (skipped only if chromium is absent)."""
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="python playwright missing")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    """A fresh page in its own browser context."""
    ctx = browser.new_context(viewport=VIEWPORT)
    yield ctx.new_page()
    ctx.close()


def pytest_collection_modifyitems(config, items):
    """Tests marked ``suite_cache`` run last: they use the Numba cache the suite leaves."""
    items.sort(key=lambda item: item.get_closest_marker("suite_cache") is not None)
