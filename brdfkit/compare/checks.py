"""Input checks shared by every metric, done up front (scikit-image style).

Each error is a :class:`brdfkit.errors.UserError` naming the parameter, what
was found and what is allowed, so the CLI can print it as one line.
"""

from __future__ import annotations

import numpy as np

from ..errors import UserError


def _describe_bad(a: np.ndarray, bad: np.ndarray) -> str:
    idx = np.argwhere(bad)
    first = tuple(int(i) for i in idx[0])
    return f"{int(bad.sum())} value(s), first at index {first} = {float(a[first]):.6g}"


def check_image(name: str, image, *, allow_negative: bool = False, quantity: str = "radiance") -> np.ndarray:
    """Check an ``(H, W, 3)`` linear RGB image; return it as a float64 array.

    Raises :class:`UserError` for a non-numeric array, wrong ndim or channel count, an empty
    image, NaN/Inf, or (unless ``allow_negative``) negative radiance.
    """
    a = np.asarray(image)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise UserError(f"{name}: expected a real-valued float array, got dtype {a.dtype}")
    if a.ndim != 3 or a.shape[2] != 3:
        raise UserError(f"{name}: expected shape (H, W, 3) linear RGB, got shape {a.shape}"
                        + (" (drop the alpha channel first)" if a.ndim == 3 and a.shape[2] == 4 else ""))
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise UserError(f"{name}: the image is empty (shape {a.shape})")
    a = a.astype(np.float64, copy=False)
    bad = ~np.isfinite(a)
    if bad.any():
        raise UserError(f"{name}: contains NaN or Inf ({_describe_bad(a, bad)}); "
                        f"{quantity} must be finite")
    if not allow_negative:
        neg = a < 0
        if neg.any():
            raise UserError(f"{name}: contains negative {quantity} ({_describe_bad(a, neg)}); "
                            f"{quantity} must be >= 0")
    return a


def check_pair(reference, test) -> tuple[np.ndarray, np.ndarray]:
    """Check a reference and a test image, each as :func:`check_image`, and that their shapes agree."""
    r = check_image("reference", reference)
    t = check_image("test", test)
    if r.shape != t.shape:
        raise UserError(f"test: shape {t.shape} does not match reference shape {r.shape}; "
                        "render both at the same resolution")
    return r, t


def check_mask(mask, shape: tuple[int, ...]) -> np.ndarray | None:
    """Check an optional ``(H, W)`` boolean mask of covered pixels for images of ``shape``."""
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.dtype != bool:
        if np.issubdtype(m.dtype, np.number) and np.isin(m, (0, 1)).all():
            m = m.astype(bool)
        else:
            raise UserError(f"mask: expected a boolean (H, W) array (True = pixel counts), got dtype {m.dtype}")
    if m.shape != tuple(shape[:2]):
        raise UserError(f"mask: shape {m.shape} does not match the image's (H, W) = {tuple(shape[:2])}")
    if not m.any():
        raise UserError("mask: selects no pixel; at least one pixel must be True")
    return m


def check_variance(name: str, variance, shape: tuple[int, ...]) -> np.ndarray:
    """Check a per-pixel variance-of-the-mean image: same shape as the radiance, finite, >= 0."""
    v = check_image(name, variance, quantity="variance")  # the same rules: (H, W, 3), finite, non-negative
    if v.shape != tuple(shape):
        raise UserError(f"{name}: shape {v.shape} does not match the image shape {tuple(shape)}")
    return v
