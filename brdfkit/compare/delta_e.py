"""CIEDE2000 colour difference of the displayed images (colour-science).

Path: display image (sRGB-encoded, [0, 1]) → undo the sRGB encoding → linear sRGB →
CIE XYZ (sRGB matrix, D65, Y of white = 1) → CIE L*a*b* (D65 white, L* in [0, 100])
→ ``colour.delta_E(..., method="CIE 2000")``. ΔE00 ≈ 1 is about a just-noticeable
difference; 0 = identical.
"""

from __future__ import annotations

import numpy as np

from .checks import check_mask, check_pair
from ..display import check_exposure, decode_display, display, memo
from .result import MetricResult, masked_mean


def display_to_lab(display_image: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (D65; L* in [0, 100]) of an sRGB-encoded display image in [0, 1], float64 (computed
    once per image inside :func:`brdfkit.display.reuse_displays`)."""
    return memo("lab", display_image, None, lambda: _display_to_lab(display_image))


def _display_to_lab(display_image: np.ndarray) -> np.ndarray:
    import colour

    srgb = colour.RGB_COLOURSPACES["sRGB"]
    xyz = colour.RGB_to_XYZ(decode_display(display_image), srgb)  # no adaptation: sRGB white is D65
    return np.asarray(colour.XYZ_to_Lab(xyz, srgb.whitepoint), dtype=np.float64)


def delta_e2000_lab(lab_reference: np.ndarray, lab_test: np.ndarray) -> np.ndarray:
    """CIEDE2000 between L*a*b* arrays of shape ``(..., 3)`` (L* in [0, 100]); shape ``(...)``."""
    import colour

    return np.asarray(colour.delta_E(lab_reference, lab_test, method="CIE 2000"), dtype=np.float64)


def delta_e2000(reference: np.ndarray, test: np.ndarray, *, exposure: float = 0.0,
                mask: np.ndarray | None = None) -> MetricResult:
    """Mean CIEDE2000 (ΔE00 units, >= 0) between the display images of two linear radiance images.

    The map is the per-pixel ΔE00 ``(H, W)``; the value is its (masked) mean.
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    e = check_exposure(exposure)
    de = delta_e2000_lab(display_to_lab(display(r, exposure=e)), display_to_lab(display(t, exposure=e)))
    return MetricResult("delta_e2000", masked_mean(de, m), de.astype(np.float32),
                        {"space": "display", "exposure": e, "colour_space": "CIE L*a*b* (D65)"})
