"""The reference store's older layout, made for tests: the mean and its variance as two EXRs beside a
sidecar that records both digests — what brdfkit wrote before the one render layout
(:func:`brdfkit.io.write_render`), and what readers must still accept."""

from __future__ import annotations

import json
from pathlib import Path

from brdfkit.io import file_sha256, write_exr, write_text


def write_two_file_reference(sidecar: Path, image, variance, meta: dict) -> tuple[Path, Path]:
    """Write ``<stem>.exr`` (radiance, half float), ``<stem>-var.exr`` (float32) and the sidecar
    ``<stem>.json`` (``meta`` with their ``files`` table), as the older store did; (image, variance) paths."""
    sidecar = Path(sidecar)
    stem = sidecar.name[:-len(".json")]
    image_path, variance_path = sidecar.with_name(f"{stem}.exr"), sidecar.with_name(f"{stem}-var.exr")
    write_exr(image_path, image, half=True)
    write_exr(variance_path, variance)
    meta = dict(meta)
    meta["files"] = {
        "image": {"name": image_path.name, "sha256": file_sha256(image_path, cached=False), "dtype": "float16",
                  "content": "radiance, linear Rec.709 RGB"},
        "variance": {"name": variance_path.name, "sha256": file_sha256(variance_path, cached=False),
                     "dtype": "float32", "content": "variance of the pixel mean"},
    }
    write_text(sidecar, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return image_path, variance_path


def to_two_file_layout(sidecar: Path) -> tuple[Path, Path]:
    """Rewrite a stored reference of the one layout in the older two-file layout, under the same name."""
    from brdfkit.render.references import load_reference

    ref = load_reference(sidecar)
    meta = {k: v for k, v in ref.meta.items() if k != "files"}
    return write_two_file_reference(sidecar, ref.image, ref.variance, meta)
