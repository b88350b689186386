"""Pages in headless Chromium (Debian's chromium and chromium-driver, which `make browser`
installs): how a page's images loaded, how a live page changes."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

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


@contextlib.contextmanager
def chromium(timeout_s: float = 120.0) -> Iterator[Any]:
    """A headless Chromium WebDriver that keeps the page's console log. Skips when Chromium is
    not installed, unless ``HEATFLEET_REQUIRE_BROWSER`` is set (CI sets it), then fails."""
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
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        driver.set_script_timeout(timeout_s)
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def browser_images(page: Path, timeout_s: float = 120.0) -> list[tuple[str, bool, int]]:
    """``(src, complete, naturalWidth)`` of every ``<img>`` of ``page`` once all have loaded
    or failed (a broken image has width 0)."""
    with chromium(timeout_s) as driver:
        driver.get(page.resolve().as_uri())
        return [tuple(row) for row in driver.execute_async_script(_WAIT_FOR_IMAGES)]


def live_page(url: str, seconds: float, timeout_s: float = 300.0) -> tuple[str, str, list[str]]:
    """Open a live page, take its canvas once drawn and again ``seconds`` later; the two
    pictures (data URLs) and the console's errors (warnings and below are left out)."""
    with chromium(timeout_s) as driver:
        driver.get(url)
        deadline = time.monotonic() + timeout_s
        drawn = "return document.getElementById('clock').textContent.startsWith('second')"
        while not driver.execute_script(drawn):
            assert time.monotonic() < deadline, "the live page drew no frame"
            time.sleep(0.2)
        grab = "return document.getElementById('map').toDataURL()"
        before = driver.execute_script(grab)
        time.sleep(seconds)
        after = driver.execute_script(grab)
        errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        return before, after, errors
