"""Browser tests of the configurator page (issue 17): a real ``gripdb serve`` subprocess with a
fresh data directory (SQLite; the page does not depend on the backend), driven by Debian's
headless Chromium through Playwright for Python. Playwright's own browser downloads are never
used: ``executable_path`` is the system's chromium, which ``.ci/run`` installs when missing. A
missing chromium fails these tests (it is not a skip).

Screenshots of every step go to ``build/screenshots/`` (gitignored), named
``<viewport>-<nn>-<step>.png``, for a person to look at."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bench.server import clean_env, serve

ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = ROOT / "build" / "screenshots"
AXE = Path(__file__).resolve().parent / "vendor" / "axe-core" / "axe.min.js"
CHROMIUM = "/usr/bin/chromium"
#: software WebGL (no GPU on a CI machine): the 3-D view renders with SwiftShader
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]
VIEWPORTS = {"desktop": {"width": 1280, "height": 800}, "phone": {"width": 390, "height": 844}}


@pytest.fixture(scope="session")
def page_server(tmp_path_factory):
    """One server for the browser tests: one Dask worker (2 cores are shared with the suite)."""
    data_dir = tmp_path_factory.mktemp("browser-data")
    log = data_dir.parent / "browser-serve.log"
    with serve(data_dir, env=clean_env(GRIPDB_DASK_WORKERS="1"), log=log) as server:
        yield server


@pytest.fixture(scope="session")
def chromium():
    if shutil.which("chromium") is None and not Path(CHROMIUM).exists():
        pytest.fail("Debian's chromium is not installed (apt-get install -y chromium; .ci/run installs it)")
    from playwright.sync_api import sync_playwright
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


class Shots:
    """Numbered screenshots of one test's steps."""

    def __init__(self, page, viewport: str):
        self.page, self.viewport, self.n = page, viewport, 0
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        for old in SCREENSHOTS.glob(f"{viewport}-*.png"):
            old.unlink()

    def __call__(self, step: str, *, full_page: bool = False, locator=None) -> Path:
        self.n += 1
        path = SCREENSHOTS / f"{self.viewport}-{self.n:02d}-{step}.png"
        (locator or self.page).screenshot(path=str(path), **({} if locator else {"full_page": full_page}))
        return path
