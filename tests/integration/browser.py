"""Open a page from disk in headless Chromium (Debian's chromium and chromium-driver, which
`make browser` installs) and report how its images loaded."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
FLAGS = (
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip
"""Chromium offline: without the background-networking flags it tries Google's hosts."""

_WAIT_FOR_IMAGES = """
const done = arguments[arguments.length - 1];
const images = Array.from(document.images);
Promise.all(images.map(img => img.complete ? Promise.resolve() : new Promise(r => {
  img.addEventListener('load', r); img.addEventListener('error', r);
}))).then(() => done(images.map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])));
"""


def browser_images(page: Path, timeout_s: float = 120.0) -> list[tuple[str, bool, int]]:
    """``(src, complete, naturalWidth)`` of every ``<img>`` of ``page`` once all have loaded
    or failed (a broken image has width 0). Skips when Chromium is not installed, unless
    ``HEATFLEET_REQUIRE_BROWSER`` is set (CI sets it), then fails."""
    if not (Path(CHROMIUM).is_file() and Path(CHROMEDRIVER).is_file()):
        message = f"{CHROMIUM} and {CHROMEDRIVER} are needed (`make browser` installs them)"
        if os.environ.get("HEATFLEET_REQUIRE_BROWSER"):
            pytest.fail(message)
        pytest.skip(message)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="heatfleet-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        driver.set_script_timeout(timeout_s)
        driver.get(page.resolve().as_uri())
        return [tuple(row) for row in driver.execute_async_script(_WAIT_FOR_IMAGES)]
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
