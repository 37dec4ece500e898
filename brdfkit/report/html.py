"""Self-contained HTML: images embedded as data URIs, every string from a scene file escaped."""

from __future__ import annotations

import base64
import io
from collections.abc import Iterable, Sequence
from html import escape

import numpy as np

CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1em auto; max-width: 1360px; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; } h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: .6em 0; font-size: 12.5px; }
th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: right; } th { background: #f3f3f3; }
td.l, th.l { text-align: left; }
.grid { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; width: 256px; break-inside: avoid; }
figure img { width: 100%; image-rendering: pixelated; border: 1px solid #ccc; cursor: zoom-in; }
figure.wide { width: auto; max-width: 100%; } figure.wide img { width: auto; max-width: 100%; image-rendering: auto; border: none; }
figcaption { font-size: 12px; color: #444; }
.note { color: #555; font-size: 12.5px; }
.fail { color: #b00; font-weight: 600; } .below { color: #777; }
td.good { background: #d9f2d9; } td.ok { background: #f4f8e4; border-left: 3px solid #b5cf6b; } td.warn { background: #fdf0c8; }
td.bad { background: #f9d2cc; } td.na { color: #666; font-style: italic; }
table.summary { font-size: 12.5px; } table.summary td { white-space: nowrap; padding: 2px 6px; }
table.summary td.cont { color: #999; }
table.standins { font-size: 12.5px; } table.standins td { padding: 2px 6px; }
.cbar { height: 10px; border: 1px solid #bbb; margin-top: 3px; }
.cbar-labels { display: flex; justify-content: space-between; font-size: 11px; color: #333; }
.flip { margin: .8em 0; } .flip .views { display: flex; gap: 8px; flex-wrap: wrap; }
.flip .views img { width: 480px; max-width: 100%; image-rendering: pixelated; border: 1px solid #ccc; cursor: zoom-in; }
.flip:not(.side) .views img:not(.on) { display: none; }
.flip button { font: inherit; font-size: 12.5px; margin: 0 4px 4px 0; padding: 2px 8px; cursor: pointer; }
.flip button.on { background: #333; color: #fff; }
#zoom { position: fixed; inset: 0; background: rgba(0, 0, 0, .85); display: none; align-items: center;
        justify-content: center; z-index: 10; cursor: zoom-out; }
#zoom.on { display: flex; } #zoom img { max-width: 96vw; max-height: 92vh; image-rendering: pixelated;
        min-width: min(80vw, 80vh); object-fit: contain; background: #000; }
#zoom .cap { position: fixed; bottom: 8px; left: 0; right: 0; text-align: center; color: #eee; font-size: 13px; }
details.fold > summary { cursor: pointer; margin-top: 1.2em; border-bottom: 1px solid #ccc; }
details.fold > summary h2 { display: inline; margin: 0; border: none; font-size: 1.3em; }
details.fold > summary .note { margin-left: .8em; }
.fold-all { font: inherit; font-size: 12.5px; padding: 2px 8px; cursor: pointer; }
.overview { display: flex; flex-wrap: wrap; gap: 14px; align-items: flex-start; }
@media print { body { max-width: none; } figure { width: 23%; } figure.wide { width: 48%; } h2 { break-before: page; }
               #zoom { display: none; } }
"""

#: The page's only script: click any image to enlarge it (Escape or a click closes it); the flip views
#: show one image at a time (buttons, or the f key over the view to step) or all side by side.  Images
#: of a flip view copy their data URI from the figure they name (``data-from``), so no image is
#: embedded twice.
JS = """
(function () {
  function ready(fn) { if (document.readyState !== 'loading') fn(); else document.addEventListener('DOMContentLoaded', fn); }
  ready(function () {
    document.querySelectorAll('img[data-from]').forEach(function (img) {
      var src = document.getElementById(img.getAttribute('data-from'));
      if (src) img.src = src.src;
    });
    var zoom = document.createElement('div'); zoom.id = 'zoom';
    var big = document.createElement('img'); big.alt = 'enlarged image';
    var cap = document.createElement('div'); cap.className = 'cap';
    zoom.appendChild(big); zoom.appendChild(cap); document.body.appendChild(zoom);
    function close() { zoom.classList.remove('on'); big.removeAttribute('src'); }
    zoom.addEventListener('click', close);
    document.addEventListener('keydown', function (e) { if (e.key === 'Escape') close(); });
    document.querySelectorAll('figure img, .flip .views img').forEach(function (img) {
      img.addEventListener('click', function () {
        big.src = img.src; cap.textContent = img.alt; zoom.classList.add('on');
      });
    });
    // Scenes and sections are folded: an anchor (#scene-name, from the links at the top or a shared URL)
    // opens the fold it points into; "open all" / "fold all" does every fold at once.
    function openTarget() {
      var id = decodeURIComponent(location.hash.slice(1)), el = id && document.getElementById(id);
      for (var d = el && el.closest('details'); d; d = d.parentElement && d.parentElement.closest('details')) d.open = true;
      if (el) el.scrollIntoView();
    }
    window.addEventListener('hashchange', openTarget); openTarget();
    document.querySelectorAll('button.fold-all').forEach(function (b) {
      b.addEventListener('click', function () {
        var open = b.getAttribute('data-open') === '1';
        document.querySelectorAll('details.fold').forEach(function (d) { d.open = open; });
      });
    });
    document.querySelectorAll('.flip').forEach(function (box) {
      var imgs = box.querySelectorAll('.views img'), btns = box.querySelectorAll('button[data-i]');
      function show(i) {
        imgs.forEach(function (im, k) { im.classList.toggle('on', k === i); });
        btns.forEach(function (b, k) { b.classList.toggle('on', k === i); });
        box.setAttribute('data-shown', String(i));
      }
      btns.forEach(function (b) { b.addEventListener('click', function () { box.classList.remove('side'); show(+b.getAttribute('data-i')); }); });
      var side = box.querySelector('button.side-by-side');
      if (side) side.addEventListener('click', function () { box.classList.toggle('side'); side.classList.toggle('on'); });
      var flip = box.querySelector('button.flip-next');
      if (flip) flip.addEventListener('click', function () { box.classList.remove('side'); show(((+box.getAttribute('data-shown')) + 1) % imgs.length); });
      show(0);
    });
  });
})();
"""


def folded(id_: str, title: str, inner: str, *, line: str = "", cls: str = "") -> str:
    """A section folded under its heading (``<details>``): the page's first screen stays short and a
    reader opens the scene they want; ``#id`` in the URL opens it (the page's script). ``line``: a
    sentence shown beside the heading while folded."""
    note = f' <span class="note">{escape(line)}</span>' if line else ""
    return (f'<details class="fold{" " + cls if cls else ""}" id="{escape(id_)}"><summary><h2>{escape(title)}</h2>'
            f"{note}</summary>\n{inner}</details>")


#: Buttons that open or fold every section of the page at once.
FOLD_BUTTONS = ('<p><button class="fold-all" data-open="1" type="button">open all sections</button> '
                '<button class="fold-all" data-open="0" type="button">fold all</button></p>')


def data_uri_png(image_u8: np.ndarray) -> str:
    """An 8-bit (H, W, 3|4) image as a PNG data URI."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(image_u8, dtype=np.uint8), format="png")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


#: Colours a plot's PNG is reduced to: line art and text keep their look, and the file shrinks about
#: threefold (the page stays near 5 MB for the default suite).
PLOT_COLOURS = 256


def data_uri_figure(fig, *, dpi: int = 110, tight: bool | str = True) -> str:
    """A matplotlib figure as a PNG data URI (the figure is closed), reduced to a palette of
    :data:`PLOT_COLOURS` colours.

    ``tight``: True crops the figure to what it draws, by matplotlib's tight bounding box (which costs
    one more drawing of the figure, and takes in artists placed outside it, such as a legend beside the
    axes); ``"crop"`` draws once and crops the white border of the pixels (:data:`CROP_PAD_IN` left
    round), for figures that keep everything inside; False keeps the whole figure."""
    import matplotlib.pyplot as plt
    from PIL import Image

    if tight == "crop":
        fig.patch.set_facecolor("white")
        fig.set_dpi(dpi)
        fig.canvas.draw()
        rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        plt.close(fig)
        img = Image.fromarray(_crop_white(rgb, pad=int(round(CROP_PAD_IN * dpi))))
    else:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight" if tight else None, facecolor="white")
        plt.close(fig)
        buf.seek(0)
        img = Image.open(buf).convert("RGB")
    img = img.quantize(colors=PLOT_COLOURS, method=Image.Quantize.FASTOCTREE)
    out = io.BytesIO()
    img.save(out, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(out.getvalue()).decode("ascii")


#: The white margin (inches) ``data_uri_figure(tight="crop")`` leaves round what a figure draws, as
#: matplotlib's tight bounding box does (``savefig.pad_inches``).
CROP_PAD_IN = 0.1


def _crop_white(rgb: np.ndarray, *, pad: int) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 without its white border, ``pad`` pixels of it kept (an all-white image whole)."""
    ink = np.any(rgb < 255, axis=2)
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if rows.size == 0:
        return np.ascontiguousarray(rgb)
    top, bottom = max(0, rows[0] - pad), min(rgb.shape[0], rows[-1] + 1 + pad)
    left, right = max(0, cols[0] - pad), min(rgb.shape[1], cols[-1] + 1 + pad)
    return np.ascontiguousarray(rgb[top:bottom, left:right])


#: Pixel height of the smallest text in a chart the report draws (figures.CHART_FONT_PT at CHART_DPI:
#: 9 pt at 100 dpi), at the chart's natural size.
CHART_TEXT_PX = 12.5


def figure(uri: str, caption_lines: Sequence[str], *, alt: str, wide: bool = False, id: str | None = None,
           extra: str = "", text_px: float = CHART_TEXT_PX) -> str:
    """A figure with an escaped caption; ``extra`` is HTML placed under the image (a colour bar).

    A wide figure is a chart or a drawn figure: ``text_px`` is the height of its smallest text at its
    natural size, so the page check can tell the text's shown size (:mod:`brdfkit.report.browser`)."""
    cls = f' class="wide" data-text-px="{float(text_px):g}"' if wide else ""
    ident = f' id="{escape(id)}"' if id else ""
    caption = "<br>".join(escape(line) for line in caption_lines)
    return (f'<figure{cls}><img{ident} src="{uri}" alt="{escape(alt)}">{extra}'
            f'<figcaption>{caption}</figcaption></figure>')


def colour_bar(cmap: str, vmin: float, vmax: float, *, unit: str = "", stops: int = 11) -> str:
    """A colour bar for an error map drawn with ``cmap`` over [vmin, vmax] (CSS gradient and labels)."""
    import matplotlib

    cm = matplotlib.colormaps[cmap]
    colours = ", ".join("#%02x%02x%02x" % tuple(int(round(255 * c)) for c in cm(k / (stops - 1))[:3])
                        for k in range(stops))
    mid = (vmin + vmax) / 2.0
    u = f" {escape(unit)}" if unit else ""
    return (f'<div class="cbar" style="background: linear-gradient(to right, {colours})"></div>'
            f'<div class="cbar-labels"><span>{format_cell(float(vmin))}{u}</span><span>{format_cell(float(mid))}</span>'
            f'<span>{format_cell(float(vmax))}{u}</span></div>')


def flip_view(views: Sequence[tuple[str, str]], *, title: str) -> str:
    """A flip / side-by-side view of images already on the page: ``views`` are (label, image id)."""
    buttons = "".join(f'<button data-i="{i}">{escape(label)}</button>' for i, (label, _) in enumerate(views))
    imgs = "".join(f'<img data-from="{escape(ident)}" alt="{escape(title)}: {escape(label)}">' for label, ident in views)
    return (f'<div class="flip"><div>{escape(title)}: {buttons}<button class="flip-next">flip ▸</button>'
            f'<button class="side-by-side">side by side</button></div><div class="views">{imgs}</div></div>')


def table(headers: Sequence[str], rows: Iterable[Sequence[object]], *, left: int = 1,
          classes: Sequence[Sequence[str]] | None = None, css: str = "") -> str:
    """An HTML table; the first ``left`` columns are left-aligned text; every cell is escaped."""
    head = "".join(f'<th class="l">{escape(str(h))}</th>' if i < left else f"<th>{escape(str(h))}</th>"
                   for i, h in enumerate(headers))
    body = []
    for r, row in enumerate(rows):
        cells = []
        for i, cell in enumerate(row):
            cls = ["l"] if i < left else []
            if classes is not None and classes[r][i]:
                cls.append(classes[r][i])
            attr = f' class="{" ".join(cls)}"' if cls else ""
            cells.append(f"<td{attr}>{escape(format_cell(cell))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    attr = f' class="{escape(css)}"' if css else ""
    return f"<table{attr}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def format_cell(value: object) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        if value != value:
            return "–"
        if value == float("inf"):
            return "∞"
        a = abs(value)
        return f"{value:.3g}" if a == 0 or 1e-3 <= a < 1e5 else f"{value:.2e}"
    return str(value)


def page(title: str, body_parts: Sequence[str]) -> str:
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{escape(title)}</title><style>{CSS}</style></head>\n<body>\n"
            + "\n".join(body_parts) + f"\n<script>{JS}</script>\n</body></html>\n")
