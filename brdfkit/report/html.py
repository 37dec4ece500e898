"""Self-contained HTML: images embedded as data URIs, every string from a scene file escaped."""

from __future__ import annotations

import base64
import io
from collections.abc import Iterable, Sequence
from html import escape

import numpy as np

CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; } h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: .6em 0; font-size: 12.5px; }
th, td { border: 1px solid #ddd; padding: 3px 7px; text-align: right; } th { background: #f3f3f3; }
td.l, th.l { text-align: left; }
.grid { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; width: 210px; break-inside: avoid; }
figure img { width: 100%; image-rendering: pixelated; border: 1px solid #ccc; }
figure.wide { width: 560px; } figure.wide img { image-rendering: auto; border: none; }
figcaption { font-size: 11.5px; color: #444; }
.note { color: #555; font-size: 12.5px; }
.fail { color: #b00; font-weight: 600; } .below { color: #777; }
@media print { body { max-width: none; } figure { width: 23%; } figure.wide { width: 48%; } h2 { break-before: page; } }
"""


def data_uri_png(image_u8: np.ndarray) -> str:
    """An 8-bit (H, W, 3|4) image as a PNG data URI."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(image_u8, dtype=np.uint8), format="png")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def data_uri_figure(fig, *, dpi: int = 110) -> str:
    """A matplotlib figure as a PNG data URI (the figure is closed)."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def figure(uri: str, caption_lines: Sequence[str], *, alt: str, wide: bool = False) -> str:
    cls = ' class="wide"' if wide else ""
    caption = "<br>".join(escape(line) for line in caption_lines)
    return f'<figure{cls}><img src="{uri}" alt="{escape(alt)}"><figcaption>{caption}</figcaption></figure>'


def table(headers: Sequence[str], rows: Iterable[Sequence[object]], *, left: int = 1,
          classes: Sequence[Sequence[str]] | None = None) -> str:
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
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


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
            + "\n".join(body_parts) + "\n</body></html>\n")
