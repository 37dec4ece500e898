"""Pixel-statistics metrics: RMSE and relMSE on linear radiance, PSNR and SSIM on the display image.

All take the reference first, then the test, as linear RGB radiance ``(H, W, 3)``
(non-negative, finite); the LDR metrics apply :func:`brdfkit.display.display`
themselves, so they can never be fed an image encoded some other way.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UserError, quote
from .checks import check_mask, check_pair
from ..display import check_exposure, display
from .result import MetricResult, masked_mean

#: relMSE denominator offset, in (radiance units)²: keeps near-black reference pixels from
#: dominating the mean (0.01 is the customary choice in the Monte Carlo denoising literature).
RELMSE_EPSILON = 1e-2

#: Peak value of the display image the PSNR and SSIM are computed on (display images lie in [0, 1]).
DISPLAY_DATA_RANGE = 1.0

#: SSIM settings of Wang et al. 2004 (IEEE TIP 13(4)): an 11×11 Gaussian window of σ = 1.5 px,
#: population (not sample) covariance, K1 = 0.01, K2 = 0.03.
SSIM_SIGMA = 1.5
SSIM_K1 = 0.01
SSIM_K2 = 0.03
#: Width of scikit-image's Gaussian window for SSIM_SIGMA (2·int(3.5σ + 0.5) + 1); images must be at least this size.
SSIM_WINDOW = 2 * int(3.5 * SSIM_SIGMA + 0.5) + 1


def rmse(reference: np.ndarray, test: np.ndarray, *, mask: np.ndarray | None = None) -> MetricResult:
    """Root-mean-square error of linear radiance (units of the radiance), pooled over pixels and channels.

    The map is the per-pixel squared error averaged over channels; ``value = sqrt(masked mean of map)``.
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    se = ((t - r) ** 2).mean(axis=2)
    return MetricResult("rmse", math.sqrt(masked_mean(se, m)), se.astype(np.float32), {"space": "linear"})


def relmse(reference: np.ndarray, test: np.ndarray, *, mask: np.ndarray | None = None,
           epsilon: float = RELMSE_EPSILON) -> MetricResult:
    """Relative MSE of linear radiance, ``mean((t − r)² / (r² + ε))`` (dimensionless).

    ``epsilon`` is :data:`RELMSE_EPSILON` by default, in squared radiance units.
    The map is the per-pixel value averaged over channels.
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    if not (math.isfinite(epsilon) and epsilon > 0):
        raise UserError(f"epsilon={quote(epsilon)}: expected a finite number > 0 (squared radiance units)")
    rel = ((t - r) ** 2 / (r ** 2 + epsilon)).mean(axis=2)
    return MetricResult("relmse", masked_mean(rel, m), rel.astype(np.float32),
                        {"space": "linear", "epsilon": epsilon})


def psnr(reference: np.ndarray, test: np.ndarray, *, exposure: float = 0.0,
         mask: np.ndarray | None = None) -> MetricResult:
    """Peak signal-to-noise ratio of the display images, in dB, peak :data:`DISPLAY_DATA_RANGE`.

    Identical display images give ``math.inf`` (MSE 0). No per-pixel map.
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    e = check_exposure(exposure)
    dr, dt = display(r, exposure=e).astype(np.float64), display(t, exposure=e).astype(np.float64)
    mse = masked_mean(((dt - dr) ** 2).mean(axis=2), m)
    value = math.inf if mse == 0.0 else 10.0 * math.log10(DISPLAY_DATA_RANGE ** 2 / mse)
    return MetricResult("psnr", value, None,
                        {"space": "display", "exposure": e, "data_range": DISPLAY_DATA_RANGE})


def ssim(reference: np.ndarray, test: np.ndarray, *, exposure: float = 0.0,
         mask: np.ndarray | None = None) -> MetricResult:
    """Structural similarity (Wang et al. 2004) of the display images, in [-1, 1], 1 = identical.

    Computed by ``skimage.metrics.structural_similarity`` per channel with an explicit
    ``data_range`` of 1; the map is the per-pixel SSIM averaged over channels. As scikit-image
    does, the pooled value leaves out a border of half a window, where the window leaves the
    image; with a mask, the value is the mean of the map over masked pixels inside that border.
    """
    from skimage.metrics import structural_similarity

    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    e = check_exposure(exposure)
    if min(r.shape[:2]) < SSIM_WINDOW:
        raise UserError(f"reference: SSIM needs images of at least {SSIM_WINDOW}×{SSIM_WINDOW} pixels "
                        f"(its Gaussian window), got {r.shape[1]}×{r.shape[0]}")
    dr, dt = display(r, exposure=e), display(t, exposure=e)
    _, full = structural_similarity(dr, dt, data_range=DISPLAY_DATA_RANGE, channel_axis=2, full=True,
                                    gaussian_weights=True, sigma=SSIM_SIGMA, use_sample_covariance=False,
                                    K1=SSIM_K1, K2=SSIM_K2)
    smap = full.mean(axis=2)
    pad = (SSIM_WINDOW - 1) // 2
    interior = np.zeros(smap.shape, dtype=bool)
    interior[pad:smap.shape[0] - pad, pad:smap.shape[1] - pad] = True
    pool = interior if m is None else (interior & m)
    if not pool.any():
        raise UserError(f"mask: selects no pixel farther than {pad} px from the border, where SSIM is pooled")
    return MetricResult("ssim", masked_mean(smap, pool), smap.astype(np.float32),
                        {"space": "display", "exposure": e, "data_range": DISPLAY_DATA_RANGE,
                         "window": f"gaussian sigma={SSIM_SIGMA} ({SSIM_WINDOW}x{SSIM_WINDOW})"})
