"""Comparison of a test image with a reference: metrics, the display transform, the noise floor.

Reference first everywhere; images are linear RGB radiance ``(H, W, 3)``.

- :mod:`.display` — THE display transform every LDR metric, PNG and plot uses.
- :mod:`.pixel`, :mod:`.flip`, :mod:`.delta_e` — the metric families; :mod:`.metrics` — the
  registry :data:`METRICS` and the dispatcher :func:`compare`.
- :mod:`.noise` — per-pixel z-test against the reference's variance, noise floors.
- :mod:`.cli` — ``brdfkit compare``.
"""

from .delta_e import delta_e2000
from ..display import DISPLAY_TRANSFORM_TEXT, display, display_u8
from .flip import flip_hdr, flip_ldr
from .metrics import METRICS, compare
from .noise import ZTest, is_below_noise, noise_floor, summary, z_test
from .pixel import psnr, relmse, rmse, ssim
from .result import MetricResult

__all__ = [
    "DISPLAY_TRANSFORM_TEXT", "METRICS", "MetricResult", "ZTest", "compare", "delta_e2000", "display",
    "display_u8", "flip_hdr", "flip_ldr", "is_below_noise", "noise_floor", "psnr", "relmse", "rmse",
    "ssim", "summary", "z_test",
]
