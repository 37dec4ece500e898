"""FLIP (Andersson et al. 2020, 2021) through NVIDIA's ``flip_evaluator``.

LDR-FLIP compares the two display images (:func:`brdfkit.display.display`);
HDR-FLIP compares linear radiance, tone-mapping both over a range of exposures that
it derives from the reference. Both give a per-pixel error in [0, 1] (0 = identical)
and its mean.

``flip_evaluator.evaluate`` calls ``sys.exit`` (Python side) or ``exit`` (C++ side)
on arguments it dislikes, which would kill the caller's process. So everything it
could reject is checked here first: both images finite, non-negative, same
``(H, W, 3)`` shape, LDR inputs in [0, 1], a positive ``ppd``, and — for HDR — a
reference bright enough for its exposure range to exist (see
:data:`HDR_FLIP_MIN_PEAK_LUMINANCE`). Only numpy arrays are passed, never paths.

A property of HDR-FLIP to know when reading its numbers: where more than half of the reference
is black (an empty background), its median luminance is 0, FLIP clamps it to float32 ε and the
exposure range reaches ~+24 stops (~25 exposures, several times slower than LDR-FLIP), so the
darkest lit pixels weigh heavily. The mask changes only the pooling, not that range.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..colour import REC709_LUMINANCE
from ..errors import UserError, quote
from .checks import check_mask, check_pair
from ..display import check_exposure, display
from .result import MetricResult, masked_mean

#: FLIP's default observer: 0.7 m from a 0.7 m wide, 3840-pixel monitor ≈ 67 pixels per degree.
DEFAULT_PPD = 67.02064514160156

# flip-evaluator runs on OpenMP (its own libgomp, read when it is first imported).  OpenMP threads
# that spin while they wait compete with Dr.Jit's thread pool: one FLIP of 160×120 took 0.12 s
# beside a render and 0.03 s with passive waiting (both threads kept) — so waiting is passive
# unless the user chose otherwise.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: HDR-FLIP takes its exposure range from the reference: start = log2(x_max / Y_max) and
#: stop = log2(x_max / max(Y_median, float32 ε ≈ 1.2e-7)); a reference whose peak luminance is
#: below that ε gives start > stop, which flip_evaluator answers with exit(). 1e-6 leaves a margin.
HDR_FLIP_MIN_PEAK_LUMINANCE = 1e-6


def _peak_luminance(radiance: np.ndarray) -> float:
    """Largest luminance Y of linear sRGB radiance."""
    return float((radiance @ np.asarray(REC709_LUMINANCE)).max())


def _check_ppd(ppd: float) -> float:
    try:
        p = float(ppd)
    except (TypeError, ValueError):
        raise UserError(f"ppd={quote(ppd)}: expected pixels per degree of visual angle, a number > 0") from None
    if not (math.isfinite(p) and p > 0):
        raise UserError(f"ppd={quote(ppd)}: expected pixels per degree of visual angle, a finite number > 0")
    return p


def _evaluate(reference: np.ndarray, test: np.ndarray, dynamic_range: str, ppd: float) -> np.ndarray:
    """Call flip_evaluator on checked float32 arrays; return the (H, W) error map."""
    import flip_evaluator

    # flip_evaluator takes writable C-contiguous float32 arrays only (a shared display image is read-only)
    ref = np.require(reference, dtype=np.float32, requirements=["C", "W"])
    tst = np.require(test, dtype=np.float32, requirements=["C", "W"])
    fmap, _mean, _params = flip_evaluator.evaluate(ref, tst, dynamic_range, inputsRGB=True, applyMagma=False,
                                                   computeMeanError=True, parameters={"ppd": ppd})
    return np.asarray(fmap, dtype=np.float32).reshape(ref.shape[:2])


def flip_ldr(reference: np.ndarray, test: np.ndarray, *, exposure: float = 0.0,
             mask: np.ndarray | None = None, ppd: float = DEFAULT_PPD) -> MetricResult:
    """LDR-FLIP of the display images: mean per-pixel error in [0, 1], 0 = identical.

    ``reference``/``test`` are linear radiance ``(H, W, 3)``; both go through the display
    transform at ``exposure`` (stops) first. ``ppd`` is the observer's pixels per degree.
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    e = check_exposure(exposure)
    p = _check_ppd(ppd)
    fmap = _evaluate(display(r, exposure=e), display(t, exposure=e), "LDR", p)
    return MetricResult("flip_ldr", masked_mean(fmap, m), fmap,
                        {"space": "display", "exposure": e, "ppd": p})


def flip_hdr(reference: np.ndarray, test: np.ndarray, *, mask: np.ndarray | None = None,
             ppd: float = DEFAULT_PPD) -> MetricResult:
    """HDR-FLIP of linear radiance: mean per-pixel error in [0, 1], 0 = identical.

    The exposure range (ACES tone mapper, FLIP's default) is derived by FLIP from the
    reference, so the display exposure does not enter. Raises :class:`UserError` for a
    reference whose peak luminance is below :data:`HDR_FLIP_MIN_PEAK_LUMINANCE` (black).
    """
    r, t = check_pair(reference, test)
    m = check_mask(mask, r.shape)
    p = _check_ppd(ppd)
    peak = _peak_luminance(r)
    if peak < HDR_FLIP_MIN_PEAK_LUMINANCE:
        raise UserError(f"reference: peak luminance {peak:.3g} is below {HDR_FLIP_MIN_PEAK_LUMINANCE:g}; "
                        "HDR-FLIP takes its exposure range from the reference and is undefined for a "
                        "black image (use flip_ldr, or scale both images)")
    fmap = _evaluate(r, t, "HDR", p)
    return MetricResult("flip_hdr", masked_mean(fmap, m), fmap, {"space": "linear", "ppd": p})
