"""The files a failed check leaves: the images and maps of each failure, and one HTML page for them all.

``<results>/<check>/`` holds ``obtained.exr`` and ``reference.exr`` (each with its ``variance``
layer when it has one), ``difference.exr`` (signed, obtained − reference), ``z.exr`` (the
z-score; z-test only), ``flip.exr`` (the LDR-FLIP map), a PNG of each for viewing and
``check.json`` (the rule, the failed criteria, the files).  ``<results>/index.html`` lists every
failure in the folder, with the PNGs side by side; it is rewritten after each failure, so a run of
any number of checks (in pytest or not) ends with one page.  Every file is written atomically.
"""

from __future__ import annotations

import html
import json
import shutil
from pathlib import Path

import numpy as np

#: The signed-difference and z PNGs are scaled symmetrically: the difference to ±(this percentile of
#: |difference|), z to ±(this multiple of the test's threshold), so one firefly cannot wash out the rest.
DIFFERENCE_PERCENTILE = 99.5
Z_PNG_THRESHOLDS = 2.0
CHECK_FILE = "check.json"
INDEX = "index.html"


def check_folder(results: Path, name: str) -> Path:
    from brdfkit.io import safe_stem

    return Path(results) / safe_stem(name, fallback="check")


def write_failure(results: Path, name: str, verdict, obtained, reference, *, exposure: float = 0.0,
                  context: list[str] | None = None) -> Path:
    """Write the files of one failed check (see the module docstring); returns its folder."""
    from brdfkit.compare import flip_ldr
    from brdfkit.display import colormap_u8, display_u8
    from brdfkit.io import RenderHeader, write_exr, write_png, write_render, write_text

    folder = check_folder(results, name)
    files: dict[str, str] = {}

    def image(stem: str, rendered, what: str) -> None:
        write_render(folder / f"{stem}.exr", rendered.image, rendered.variance,
                     header=RenderHeader.from_meta(rendered.meta))
        write_png(folder / f"{stem}.png", display_u8(rendered.image, exposure=exposure))
        files[f"{stem}.exr"] = what + (" (with its variance layer)" if rendered.variance is not None else "")

    image("obtained", obtained, "the image under test, linear RGB")
    if reference is not None:
        image("reference", reference, "the reference, linear RGB")
        diff = obtained.image.astype(np.float64) - reference.image
        write_exr(folder / "difference.exr", diff)
        mean = diff.mean(axis=2)
        lim = float(np.percentile(np.abs(mean), DIFFERENCE_PERCENTILE)) or 1.0
        write_png(folder / "difference.png", colormap_u8(mean, vmin=-lim, vmax=lim, cmap="RdBu_r"))
        files["difference.exr"] = f"obtained − reference (PNG: RGB mean, blue −{lim:.3g} … red +{lim:.3g})"
        flip = flip_ldr(reference.image, obtained.image, exposure=exposure).map
        write_exr(folder / "flip.exr", flip)
        write_png(folder / "flip.png", colormap_u8(flip, vmin=0.0, vmax=1.0, cmap="magma"))
        files["flip.exr"] = "LDR-FLIP map (PNG: magma, 0 … 1)"
    if verdict.z is not None:
        threshold = float(verdict.extra.get("threshold", 5.0))
        write_exr(folder / "z.exr", verdict.z)
        zmax = verdict.z[np.arange(verdict.z.shape[0])[:, None], np.arange(verdict.z.shape[1]),
                         np.argmax(np.abs(verdict.z), axis=2)]
        lim = Z_PNG_THRESHOLDS * threshold
        write_png(folder / "z.png", colormap_u8(zmax, vmin=-lim, vmax=lim, cmap="RdBu_r"))
        files["z.exr"] = f"z-score per pixel-channel (PNG: the channel of largest |z|, ±{lim:.3g}; the test's |z| limit {threshold:.3g})"
    record = {"name": name, "rule": verdict.rule, "rule_text": verdict.rule_text, "failures": verdict.failures(),
              "context": list(context or []), "files": files}
    write_text(folder / CHECK_FILE, json.dumps(record, indent=1, ensure_ascii=False) + "\n")
    write_index(results)
    return folder


def clear(results: Path) -> None:
    """Remove the check folders a previous run left in ``results`` (only folders holding a
    ``check.json``, so nothing else in a folder the user named is touched) and its index."""
    results = Path(results)
    if not results.is_dir():
        return
    for sub in results.iterdir():
        if sub.is_dir() and (sub / CHECK_FILE).is_file():
            shutil.rmtree(sub, ignore_errors=True)
    index = results / INDEX
    if index.is_file():
        index.unlink()


def write_index(results: Path) -> Path | None:
    """(Re)write ``results/index.html``: one section per failed check found in the folder."""
    from brdfkit.io import write_text

    results = Path(results)
    records = []
    for f in sorted(results.glob(f"*/{CHECK_FILE}")):
        try:
            records.append((f.parent.name, json.loads(f.read_text())))
        except (OSError, ValueError):
            continue
    if not records:
        return None
    e = html.escape
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>brdfkit: failed reference checks</title>",
             "<style>body{font:14px system-ui,sans-serif;margin:1.5em;max-width:90em}"
             "section{border-top:1px solid #ccc;padding:.5em 0}img{width:192px;image-rendering:pixelated;"
             "border:1px solid #ddd}figure{display:inline-block;margin:.3em;text-align:center}"
             "figcaption{font-size:12px;color:#444}li{font-family:monospace}</style></head><body>",
             f"<h1>{len(records)} failed reference check{'s' if len(records) != 1 else ''}</h1>"]
    for folder, rec in records:
        parts.append(f"<section><h2>{e(rec.get('name', folder))}</h2><p>rule: {e(rec.get('rule_text', ''))}</p><ul>")
        parts += [f"<li>{e(line)}</li>" for line in rec.get("failures", [])]
        parts.append("</ul>")
        parts += [f"<p>{e(line)}</p>" for line in rec.get("context", [])]
        for stem, caption in (("obtained", "obtained"), ("reference", "reference"),
                              ("difference", "obtained − reference"), ("z", "z-score"), ("flip", "LDR-FLIP")):
            if (results / folder / f"{stem}.png").is_file():
                parts.append(f"<figure><a href='{e(folder)}/{stem}.exr'><img src='{e(folder)}/{stem}.png' "
                             f"alt='{e(caption)}'></a><figcaption>{e(caption)}</figcaption></figure>")
        parts.append("<p>" + "; ".join(f"<a href='{e(folder)}/{e(n)}'>{e(n)}</a>: {e(d)}"
                                       for n, d in rec.get("files", {}).items()) + "</p></section>")
    parts.append("</body></html>\n")
    index = results / INDEX
    write_text(index, "\n".join(parts))
    return index
