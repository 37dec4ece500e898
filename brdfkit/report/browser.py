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

#: the page as it opens (scenes and sections folded): the number of folds and the page's height; then an
#: anchor to the first fold's id must open it; then every fold is opened for the checks below, and the
#: open page's height measured
_FOLDS_JS = """
const folds = Array.from(document.querySelectorAll('details.fold'));
const out = {folds: folds.length, folded: document.documentElement.scrollHeight,
             closed: folds.every(d => !d.open)};
if (folds.length) { location.hash = folds[0].id; window.dispatchEvent(new HashChangeEvent('hashchange')); }
out.anchor_opens = folds.length > 0 && folds[0].open;
folds.forEach(d => { d.open = true; });
out.open = document.documentElement.scrollHeight;
window.scrollTo(0, 0);
return out;
"""

#: counts images whose decode finished with a real size (a broken data URI gives naturalWidth 0)
_IMAGES_JS = """
const imgs = Array.from(document.images).filter(i => !i.closest('#zoom'));  // the zoom overlay is empty until used
return [imgs.length, imgs.filter(i => i.complete && i.naturalWidth > 0).length];
"""


#: the smallest computed font size of any visible text, and the smallest shown text of a chart or drawn
#: figure: its smallest text at natural size (the figure's data-text-px) × shown width / natural width
_SIZES_JS = """
let least = 1e9;
const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
while (walker.nextNode()) {
  const el = walker.currentNode.parentElement;
  if (!el || !walker.currentNode.textContent.trim() || el.offsetParent === null) continue;
  least = Math.min(least, parseFloat(getComputedStyle(el).fontSize));
}
const charts = Array.from(document.querySelectorAll('figure.wide img')).filter(i => i.naturalWidth > 0);
const text = charts.length ? Math.min(...charts.map(i => parseFloat(i.closest('figure').dataset.textPx)
                                                         * i.clientWidth / i.naturalWidth)) : 1e9;
return [least, text];
"""

#: clicks the first figure's image, reads the zoom overlay, closes it with Escape; in the first flip
#: view, clicks its second button and "side by side", and counts the images shown each time
_INTERACT_JS = """
const out = {};
const img = document.querySelector('.grid figure img');
img.click();
const zoom = document.getElementById('zoom');
out.zoom_open = zoom.classList.contains('on') && zoom.querySelector('img').src === img.src;
out.zoom_width = zoom.querySelector('img').getBoundingClientRect().width;
out.thumb_width = img.getBoundingClientRect().width;
document.dispatchEvent(new KeyboardEvent('keydown', {key: 'Escape'}));
out.zoom_closed = !zoom.classList.contains('on');
const box = document.querySelector('.flip');
out.flip_views = box ? box.querySelectorAll('.views img').length : 0;
if (box) {
  const visible = () => Array.from(box.querySelectorAll('.views img')).filter(i => i.offsetParent !== null);
  out.shown_first = visible().map(i => i.alt);
  box.querySelectorAll('button[data-i]')[1].click();
  out.shown_second = visible().map(i => i.alt);
  box.querySelector('button.flip-next').click();
  out.shown_after_flip = visible().map(i => i.alt);
  box.querySelector('button.side-by-side').click();
  out.shown_side = visible().length;
  out.side_loaded = visible().every(i => i.complete && i.naturalWidth > 0);
}
return out;
"""


@dataclass
class PageCheck:
    images: int
    loaded: int
    console_errors: list[str]
    #: the smallest font size (px) of visible text
    min_font_px: float = 0.0
    #: the smallest shown/natural width ratio of a chart image
    min_chart_text_px: float = 0.0
    #: what the zoom and the flip view did when clicked (see _INTERACT_JS), and whether an anchor opened its fold
    interactions: dict | None = None
    #: folded sections (``details.fold``), and the page's height with all folded (as it opens) and all open
    folds: int = 0
    folded_height_px: float = 0.0
    open_height_px: float = 0.0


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
        folds = drv.execute_script(_FOLDS_JS)
        images, loaded = drv.execute_script(_IMAGES_JS)
        least, scale = drv.execute_script(_SIZES_JS)
        interactions = drv.execute_script(_INTERACT_JS)
        errors = [e["message"] for e in drv.get_log("browser") if e.get("level") in ("SEVERE", "ERROR")]
        interactions["anchor_opens"] = bool(folds["anchor_opens"]) and bool(folds["closed"])
        return PageCheck(images=int(images), loaded=int(loaded), console_errors=errors, min_font_px=float(least),
                         min_chart_text_px=float(scale), interactions=interactions, folds=int(folds["folds"]),
                         folded_height_px=float(folds["folded"]), open_height_px=float(folds["open"]))
    finally:
        drv.quit()


def screenshot(path: Path, out_png: Path, *, width: int = 1400, height: int = 900) -> None:
    """A PNG of the top of the page (what a reader sees first)."""
    from brdfkit.io import atomic_write

    drv = _driver(width, height)
    try:
        drv.get(Path(path).resolve().as_uri())
        with atomic_write(out_png, ".png") as tmp:
            drv.save_screenshot(str(tmp))
    finally:
        drv.quit()
