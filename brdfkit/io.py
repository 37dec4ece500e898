"""Files: atomic writes, OpenEXR radiance and PNG display images.

Everything brdfkit writes goes through :func:`atomic_write`: the bytes land in
a temporary file beside the target and are renamed over it, so a killed
process leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import UserError


@contextlib.contextmanager
def atomic_write(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it over ``path`` if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    # mkstemp makes the file private (0600); give it the mode a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def file_sha256(path, *, cached: bool = True) -> str:
    """The SHA-256 hex digest of a file's bytes.

    ``cached``: reuse the digest while the path, modification time and size are unchanged (mesh
    files hashed for every scene hash); an integrity check passes ``cached=False``.
    """
    p = Path(path)
    if not cached:
        return _sha256_cached.__wrapped__(str(p), 0, 0)
    st = p.stat()
    return _sha256_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=256)
def _sha256_cached(path: str, _mtime: int, _size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_text(path, text: str) -> None:
    with atomic_write(path) as tmp:
        tmp.write_text(text)


def write_exr(path, image: np.ndarray, *, half: bool = False, channels: list[str] | None = None) -> None:
    """Write an ``(H, W, C)`` float image as OpenEXR (``half`` for float16 storage)."""
    from .backend import mitsuba

    mi = mitsuba()
    img = np.ascontiguousarray(np.asarray(image, dtype=np.float32))
    if img.ndim == 2:
        img = img[..., None]
    c = img.shape[2]
    if channels is None:
        channels = {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}.get(c) or [f"C{i}" for i in range(c)]
    fmt = {1: mi.Bitmap.PixelFormat.Y, 3: mi.Bitmap.PixelFormat.RGB,
           4: mi.Bitmap.PixelFormat.RGBA}.get(c, mi.Bitmap.PixelFormat.MultiChannel)
    bmp = mi.Bitmap(img, fmt, channels) if fmt == mi.Bitmap.PixelFormat.MultiChannel else mi.Bitmap(img, fmt)
    if half:
        bmp = bmp.convert(fmt, mi.Struct.Type.Float16, False)
    with atomic_write(path, ".exr") as tmp:
        bmp.write(str(tmp), mi.Bitmap.FileFormat.OpenEXR)


def read_exr(path) -> np.ndarray:
    """Read an OpenEXR file as float32 ``(H, W, C)``; a clear error if it is missing or unreadable."""
    from .backend import mitsuba

    mi = mitsuba()
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file (expected an OpenEXR image)")
    try:
        bmp = mi.Bitmap(str(path))
    except Exception as err:  # Mitsuba raises RuntimeError with its own text
        raise UserError(f"{path}: not a readable OpenEXR image ({str(err).splitlines()[0][:120]})") from None
    bmp = bmp.convert(bmp.pixel_format(), mi.Struct.Type.Float32, False)
    arr = np.array(bmp, dtype=np.float32)
    return arr if arr.ndim == 3 else arr[..., None]


def write_png(path, image_u8: np.ndarray) -> None:
    """Write an 8-bit ``(H, W, 3|4)`` image as PNG."""
    import matplotlib.image

    with atomic_write(path, ".png") as tmp:
        matplotlib.image.imsave(tmp, np.asarray(image_u8, dtype=np.uint8), format="png")
