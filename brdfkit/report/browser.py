"""Open a report in headless Chromium: do all images load, does the page log errors? Screenshots.

Uses Debian's ``chromium`` and ``chromedriver`` through Selenium with an explicit driver path, so
nothing is downloaded.  Flags as this machine needs them (no sandbox as root, no GPU, no network
chatter).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage"]

#: counts images whose decode finished with a real size (a broken data URI gives naturalWidth 0)
_IMAGES_JS = """
const imgs = Array.from(document.images);
return [imgs.length, imgs.filter(i => i.complete && i.naturalWidth > 0).length];
"""


@dataclass
class PageCheck:
    images: int
    loaded: int
    console_errors: list[str]


def find_chromium() -> tuple[str, str] | None:
    """(chromium, chromedriver) paths, or None where either is missing."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


def _driver(width: int, height: int):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    found = find_chromium()
    if found is None:
        raise RuntimeError("headless Chromium not found: install Debian's chromium and chromium-driver")
    browser, driver = found
    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for flag in CHROMIUM_FLAGS + [f"--window-size={width},{height}",
                                  f"--user-data-dir={tempfile.mkdtemp(prefix='brdfkit-chromium-')}"]:
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(executable_path=driver), options=opts)


def check_page(path: Path, *, width: int = 1280, height: int = 900) -> PageCheck:
    drv = _driver(width, height)
    try:
        drv.get(Path(path).resolve().as_uri())
        images, loaded = drv.execute_script(_IMAGES_JS)
        errors = [e["message"] for e in drv.get_log("browser") if e.get("level") in ("SEVERE", "ERROR")]
        return PageCheck(images=int(images), loaded=int(loaded), console_errors=errors)
    finally:
        drv.quit()


def screenshot(path: Path, out_png: Path, *, width: int = 1280, height: int = 1600) -> None:
    """A PNG of the top of the page (what a reader sees first)."""
    from brdfkit.io import atomic_write

    drv = _driver(width, height)
    try:
        drv.get(Path(path).resolve().as_uri())
        with atomic_write(out_png, ".png") as tmp:
            drv.save_screenshot(str(tmp))
    finally:
        drv.quit()
