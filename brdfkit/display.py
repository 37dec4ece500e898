"""THE display transform: linear radiance → an sRGB-encoded image in [0, 1].

Every LDR metric (SSIM, PSNR, LDR-FLIP, ΔE2000), every PNG, plot and report
goes through :func:`display`; nothing else in brdfkit encodes radiance for a
screen.  The transform, in the words the report quotes
(:data:`DISPLAY_TRANSFORM_TEXT`):

1. exposure: multiply linear radiance by ``2**exposure`` (``exposure`` in stops, 0 = unchanged);
2. clip each channel to [0, 1] (no tone curve: values above 1 saturate);
3. encode with the sRGB transfer function (IEC 61966-2-1's inverse EOTF, loosely "the sRGB
   OETF") through colour-science, ``colour.cctf_encoding(x, function="sRGB")``.

Its inverse on [0, 1], :func:`decode_display`, is only used where a metric is
defined on the displayed colour (ΔE2000: display → linear sRGB → XYZ → Lab).
"""

from __future__ import annotations

import contextlib

import numpy as np

from .errors import UserError, quote

#: One sentence the report and ``brdfkit compare`` print to state how images were displayed.
DISPLAY_TRANSFORM_TEXT = (
    "Display transform: linear RGB radiance (sRGB/Rec.709 primaries) × 2^exposure "
    "(exposure in stops), clipped to [0, 1] per channel, then encoded with the sRGB transfer "
    "function (IEC 61966-2-1 inverse EOTF, colour-science cctf_encoding 'sRGB'); no tone curve."
)

#: Largest exposure magnitude accepted, in stops: ±64 stops already spans 2^±64 ≈ 1.8e19,
#: far beyond any radiance scale; larger values are a typo and would overflow float32.
MAX_ABS_EXPOSURE = 64.0


def check_exposure(exposure: float, *, name: str = "exposure") -> float:
    """Return ``exposure`` as a float after checking it is finite and within ±:data:`MAX_ABS_EXPOSURE`."""
    try:
        e = float(exposure)
    except (TypeError, ValueError):
        raise UserError(f"{name}={quote(exposure)}: expected a number of stops (e.g. 0, -1.5, 2)") from None
    if not np.isfinite(e) or abs(e) > MAX_ABS_EXPOSURE:
        raise UserError(f"{name}={quote(exposure)}: expected a finite number of stops in "
                        f"[-{MAX_ABS_EXPOSURE:g}, {MAX_ABS_EXPOSURE:g}]")
    return e


#: The active caches of :func:`reuse_displays` (outermost first); empty: nothing is cached.
_CACHES: list[dict] = []


@contextlib.contextmanager
def reuse_displays():
    """Within this block each array object's display image at one exposure (and its L*a*b*, for
    ΔE2000) is computed once and shared, read-only: comparing many renders with one reference computes
    the reference's once, if the same array object is passed each time.  Nested blocks share the
    outermost one's cache."""
    if _CACHES:
        yield
        return
    _CACHES.append({})
    try:
        yield
    finally:
        _CACHES.pop()


def memo(kind: str, source, key, compute):
    """``compute()``, or what it gave for the same ``kind``, ``source`` object and ``key`` inside the
    current :func:`reuse_displays` block (the value is made read-only, since it is shared)."""
    if not _CACHES or not isinstance(source, np.ndarray):
        return compute()
    cache = _CACHES[-1]
    k = (kind, id(source), key)
    hit = cache.get(k)
    if hit is not None and hit[0] is source:  # the same object, not a later one at a reused address
        return hit[1]
    value = compute()
    value.setflags(write=False)
    cache[k] = (source, value)
    return value


def display(radiance: np.ndarray, *, exposure: float = 0.0) -> np.ndarray:
    """Apply the display transform to linear radiance.

    Parameters
    ----------
    radiance
        Linear RGB radiance, W/(m²·sr) (or any consistent linear scale), shape ``(..., 3)``,
        finite (NaN/Inf raise :class:`UserError`); negative values display as 0 — the metrics
        reject them earlier (:mod:`brdfkit.compare.checks`).
    exposure
        Exposure in stops; the radiance is multiplied by ``2**exposure`` before clipping.

    Returns
    -------
    np.ndarray
        float32 sRGB-encoded values in [0, 1], same shape as ``radiance``.
    """
    e = check_exposure(exposure)
    return memo("display", radiance, e, lambda: _display(radiance, e))


def _display(radiance, e: float) -> np.ndarray:
    import colour

    lin = np.asarray(radiance, dtype=np.float64)
    if lin.ndim < 1 or lin.shape[-1] != 3:
        raise UserError(f"radiance: expected shape (..., 3) linear RGB, got shape {lin.shape}")
    if not np.isfinite(lin).all():
        raise UserError("radiance: contains NaN or Inf; the display transform needs finite radiance")
    scaled = np.clip(lin * (2.0 ** e), 0.0, 1.0)
    encoded = colour.cctf_encoding(scaled, function="sRGB")
    # The encoding maps [0, 1] onto [0, 1]; clip again only to absorb float rounding at the ends.
    return np.clip(encoded, 0.0, 1.0).astype(np.float32)


def decode_display(display_image: np.ndarray) -> np.ndarray:
    """Invert the sRGB encoding of a display image in [0, 1]: linear sRGB in [0, 1], float64.

    This undoes step 3 only; clipping and exposure are not invertible and are not undone.
    """
    import colour

    return np.asarray(colour.cctf_decoding(np.asarray(display_image, dtype=np.float64),
                                           function="sRGB"), dtype=np.float64)


def to_uint8(display_image: np.ndarray) -> np.ndarray:
    """Quantise a display image in [0, 1] to uint8 (round to nearest) for a PNG."""
    d = np.clip(np.asarray(display_image, dtype=np.float64), 0.0, 1.0)
    return np.rint(d * 255.0).astype(np.uint8)


def display_u8(radiance: np.ndarray, *, exposure: float = 0.0) -> np.ndarray:
    """Linear radiance → uint8 sRGB image ready for :func:`brdfkit.io.write_png`."""
    return to_uint8(display(radiance, exposure=exposure))


def colormap_u8(values: np.ndarray, *, vmin: float, vmax: float, cmap: str = "magma") -> np.ndarray:
    """Map a scalar ``(H, W)`` error map to a uint8 RGB image with a Matplotlib colour map.

    ``values`` are scaled linearly so ``vmin`` → the map's first colour and ``vmax`` → its
    last; values outside are clipped; NaN (e.g. pixels outside a mask) is drawn black.
    ``magma`` is FLIP's own colour map; use a diverging map (``RdBu_r``) with a symmetric
    range for signed differences.
    """
    import matplotlib

    if not (np.isfinite(vmin) and np.isfinite(vmax) and vmax > vmin):
        raise UserError(f"colour map range vmin={quote(vmin)}, vmax={quote(vmax)}: expected finite vmin < vmax")
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2:
        raise UserError(f"values: expected an (H, W) map, got shape {v.shape}")
    t = np.clip((v - vmin) / (vmax - vmin), 0.0, 1.0)
    rgba = matplotlib.colormaps[cmap](np.nan_to_num(t, nan=0.0))
    rgb = np.rint(rgba[..., :3] * 255.0).astype(np.uint8)
    rgb[~np.isfinite(v)] = 0
    return rgb


#: Automatic display exposure: the median covered pixel is shown at most this bright, so a scene whose
#: typical radiance sits at the clip point (the white furnace's 1.0) is not half clipped, which would
#: make every LDR metric compare clipped noise.  Darker scenes keep exposure 0.
AUTO_EXPOSURE_MEDIAN = 0.5


def auto_exposure(radiance: np.ndarray, mask: np.ndarray | None = None) -> float:
    """min(0, log2(AUTO_EXPOSURE_MEDIAN / median luminance of the covered pixels)), in stops: the one
    rule the report and the planner display a scene by."""
    from .colour import REC709_LUMINANCE

    px = radiance[mask] if mask is not None else radiance.reshape(-1, 3)
    median = float(np.median(px @ np.array(REC709_LUMINANCE))) if len(px) else 0.0
    return min(0.0, float(np.log2(AUTO_EXPOSURE_MEDIAN / median))) if median > 0 else 0.0
