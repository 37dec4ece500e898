"""Noise is measured, not ignored (DESIGN.md, principle 6).

A reference is a Monte Carlo estimate. The reference store keeps, next to its radiance, an
``(H, W, 3)`` float32 image of the *variance of the mean* per pixel and channel. From it:

- :func:`z_test` marks the pixels whose difference from the reference is larger than the
  reference's (and the test's) noise can explain — the test Mitsuba's render tests run;
- :func:`noise_floor` is every metric between two independent references at the reference's
  sample count: a metric value at or below its floor is noise, not model error
  (:func:`is_below_noise`).

Choice of threshold. The default, ``correction="bonferroni"``, tests at α for the *whole
image*: each of the 3·N channel tests (N pixels) is run at α/(3N), so on pure noise the chance
that even one pixel is marked is at most α. The map is meant to be read as "these differences
are real"; with a per-pixel α = 0.01, a 512×512 image of pure noise would show ~2600 marked
pixels, which a reader would take for model error. The price is sensitivity: a difference that
is small per pixel but present everywhere may not be marked — it shows up instead as a metric
above its noise floor. ``correction="per-pixel"`` tests each pixel at α (α/3 per channel), so on
pure noise the marked fraction is at most α; compare :attr:`ZTest.fraction` with
:attr:`ZTest.null_fraction` for a whole-image check that is sensitive to small, widespread bias.

The verdict. :func:`noise_verdict` is THE decision "do two images agree within their noise?" that
the report, ``brdfkit compare`` and :mod:`brdfkit.testing` share: every pixel-channel's z (above,
with both images' own variances, each pooled over the pixel's 3×3 neighbourhood:
:data:`VERDICT_POOL_RADIUS`) is tested two-sided at the Šidák-corrected level
``1 − (1 − α)^(1/N)`` over the N tested pixels — against Student's t with the Welch–Satterthwaite
degrees of freedom where the sample counts behind the variances are known — and the images agree
when at least ``pass_fraction`` (99.75 %) of the pixel-channels pass: Mitsuba 3's render-test rule
(``src/render/tests/test_renders.py``).  Its calibration on the built-in scenes is measured by
``brdfkit bench calibration`` (:mod:`brdfkit.bench.calibration`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from ..errors import UserError, did_you_mean, quote
from .checks import check_mask, check_pair, check_variance
from .metrics import METRICS, compare
from .result import MetricResult

#: Relative precision of a pixel mean accumulated in float32 over many samples: a pixel with zero
#: variance (an emitter seen directly, the empty background) must not turn a rounding-level
#: difference into an infinitely significant one, so σ is never taken below 1e-5·|radiance|.
MEAN_ROUNDING_REL = 1e-5

#: Multiple-testing corrections accepted by :func:`z_test`.
CORRECTIONS = ("bonferroni", "per-pixel")

#: Channels tested per pixel (RGB).
_CHANNELS = 3

#: Family-wise level of the verdict's per-pixel test (Mitsuba's render tests use 0.01).
VERDICT_ALPHA = 0.01
#: Fraction of pixel-channels that must pass the verdict's per-pixel test (Mitsuba's render tests: 99.75 %).
VERDICT_PASS_FRACTION = 0.9975
#: Radius (pixels) of the neighbourhood over which the verdict pools each image's own variance: every
#: pixel-channel's variance of the mean is taken as the larger of its own and the mean over the
#: (2r+1)² window around it.  Why: a render of few samples that missed a pixel's rare bright paths has
#: a low mean *and* a low sample variance, so its own variance alone calls it significantly dark
#: (measured: ``brdfkit bench calibration`` on material-row, cornell-box, ground-shadows and lowpoly
#: at 16 spp failed every trial with r = 0, every failing pixel-channel below the reference with an own
#: variance under a tenth of the reference's per-sample one); the neighbours' samples see those paths.
#: The pooled variance is still the image's own (its samples, not the reference's).
VERDICT_POOL_RADIUS = 1
#: A variance estimated from fewer samples is pooled over a wider window: each image's radius is the
#: smallest r ≥ :data:`VERDICT_POOL_RADIUS` whose (2r+1)² pixels hold at least this many of its samples
#: (:func:`verdict_pool_radius`).  Why: at 2 spp both samples of a pixel on an edge often land on the
#: same side, so its own variance is 0 while its mean is one side's, and a 3×3 window holds only 18
#: samples — often all on that side too.  Measured (``brdfkit bench regression``, the local renderer
#: on cornell-box, 100 seeds): at 2 spp 3 of 100 unbiased renders failed with r = 1, 85–98 % of
#: their failing pixel-channels on edges; with 5×5 (50 samples) none did.  From 4 spp on, 3×3 holds
#: ≥ 36 samples and the radius is unchanged.
VERDICT_MIN_POOLED_SAMPLES = 32
#: What a verdict says, passed or not.
AGREES, DIFFERS = "agrees within noise", "differs"


@dataclass(frozen=True)
class ZTest:
    """Result of :func:`z_test`.

    Attributes
    ----------
    z
        ``(H, W, 3)`` float32 z-scores ``(t − r) / σ`` (sign: test brighter → positive).
    significant
        ``(H, W)`` bool: some channel has ``|z| > threshold`` (False outside the mask).
    fraction
        Fraction of (masked) pixels marked significant.
    alpha, correction
        The chosen significance level and correction (see the module docstring).
    threshold
        The two-sided ``|z|`` threshold every channel was tested against.
    null_fraction
        Upper bound on the expected marked fraction if test and reference differed only by noise.
    """

    z: np.ndarray
    significant: np.ndarray
    fraction: float
    alpha: float
    correction: str
    threshold: float
    null_fraction: float


def z_test(reference: np.ndarray, test: np.ndarray, *, reference_variance: np.ndarray,
           test_variance: np.ndarray | None = None, alpha: float = 0.01, correction: str = "bonferroni",
           mask: np.ndarray | None = None) -> ZTest:
    """Per-pixel, per-channel two-sided z-test of ``test − reference`` against their noise.

    Parameters
    ----------
    reference, test
        Linear RGB radiance ``(H, W, 3)``, finite, non-negative, same shape.
    reference_variance
        Variance of the reference's pixel mean, ``(H, W, 3)``, in radiance².
    test_variance
        The same for the test image if it is a Monte Carlo estimate too; ``None`` for a
        deterministic test (the local renderer), i.e. zero.
    alpha
        Significance level in (0, 1).
    correction
        ``"bonferroni"`` (α for the whole image, default) or ``"per-pixel"`` (α per pixel).
    mask
        Optional ``(H, W)`` boolean array of the pixels tested.

    ``σ² = var_r + var_t + (MEAN_ROUNDING_REL · max(r, t))²`` per channel; see
    :data:`MEAN_ROUNDING_REL`. Where σ = 0 both values are 0 and z = 0.
    """
    from scipy.stats import norm

    r, t = check_pair(reference, test)
    vr = check_variance("reference_variance", reference_variance, r.shape)
    vt = np.zeros_like(r) if test_variance is None else check_variance("test_variance", test_variance, r.shape)
    m = check_mask(mask, r.shape)
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        a = math.nan
    if not 0.0 < a < 1.0:
        raise UserError(f"alpha={quote(alpha)}: expected a significance level strictly between 0 and 1 (e.g. 0.01)")
    if correction not in CORRECTIONS:
        raise UserError(f"correction={quote(correction)}: expected one of {', '.join(CORRECTIONS)}")

    n_pixels = int(r.shape[0] * r.shape[1] if m is None else m.sum())
    if correction == "bonferroni":
        per_test = a / (_CHANNELS * n_pixels)
        null_fraction = a / n_pixels  # P(any false mark) <= α, spread over N pixels
    else:
        per_test = a / _CHANNELS
        null_fraction = a
    threshold = float(norm.isf(per_test / 2.0))

    sigma = np.sqrt(vr + vt + (MEAN_ROUNDING_REL * np.maximum(r, t)) ** 2)
    diff = t - r
    z = np.divide(diff, sigma, out=np.zeros_like(diff), where=sigma > 0)
    significant = (np.abs(z) > threshold).any(axis=2)
    if m is not None:
        significant &= m
    return ZTest(z.astype(np.float32), significant, float(significant.sum()) / n_pixels, a, correction,
                 threshold, null_fraction)


def noise_floor(reference_a: np.ndarray, reference_b: np.ndarray, *, metrics: Iterable[str] | None = None,
                exposure: float = 0.0, mask: np.ndarray | None = None) -> dict[str, MetricResult]:
    """Every metric between two independent references at the same sample count: the noise floor.

    ``reference_a`` and ``reference_b`` must be rendered with different seeds (otherwise the
    floor is 0 and meaningless); options are those of :func:`brdfkit.compare.compare`.

    Interpretation: between two references each of per-pixel variance σ², the squared-error
    metrics see 2σ²; between a reference and a *noise-free* test (the local renderer) they see
    bias² + σ². The floor is therefore conservative (up to 2× in MSE, √2× in RMSE) for a
    deterministic test, and exact for a test with the reference's own noise (a Mitsuba render at
    the same spp). SSIM is the extreme case: on smooth images two noisy references share
    little structure, so a noise-free test with a pure gain error can sit above the SSIM floor
    while every error metric flags it; read SSIM's verdict together with the others.
    """
    a, b = check_pair(reference_a, reference_b)
    if np.array_equal(a, b):
        raise UserError("reference_b: identical to reference_a; the noise floor needs two independent "
                        "renders (different seeds)")
    return compare(a, b, metrics=metrics, exposure=exposure, mask=mask)


def noise_free_floor(reference_a: np.ndarray, reference_b: np.ndarray, *, metrics: Iterable[str] | None = None,
                     exposure: float = 0.0, mask: np.ndarray | None = None) -> dict[str, MetricResult]:
    """The floor that applies to a *noise-free* (deterministic) test image: what a test equal to the truth
    scores against a reference of ``reference_a``'s noise.

    :func:`noise_floor` compares two references, whose difference carries the noise of both (variance
    2σ² per pixel); a noise-free test differs from a reference by that reference's noise alone (σ²).
    ``reference_a + (reference_b − reference_a)/√2`` differs from ``reference_a`` by exactly one
    reference's noise (variance σ², with the noise's own distribution and spatial structure), so every
    metric between the two is measured for the deterministic case rather than scaled by a rule that
    holds only for squared errors."""
    a, b = check_pair(reference_a, reference_b)
    if np.array_equal(a, b):
        raise UserError("reference_b: identical to reference_a; the noise floor needs two independent "
                        "renders (different seeds)")
    one = (a + (b - a) / np.sqrt(2.0)).astype(a.dtype)
    return compare(a, one, metrics=metrics, exposure=exposure, mask=mask)


def is_below_noise(metric: str, value: float, floor: float) -> bool:
    """True when ``value`` is no worse than the metric's noise ``floor`` (respecting its direction).

    For error metrics (FLIP, ΔE, RMSE, relMSE) that is ``value <= floor``; for similarity
    metrics (SSIM, PSNR) ``value >= floor``. PSNR's ``inf`` compares as usual.
    """
    if metric not in METRICS:
        raise UserError(f"metric: unknown metric {quote(metric)}; choose from {', '.join(METRICS)}"
                        f"{did_you_mean(metric, METRICS)}")
    v, f = float(value), float(floor)
    if math.isnan(v) or math.isnan(f):
        raise UserError(f"{metric}: value={quote(value)}, floor={quote(floor)}: expected numbers, not NaN")
    return v >= f if METRICS[metric].higher_is_better else v <= f


def summary(results: dict[str, MetricResult], floors: dict[str, MetricResult] | None = None) -> dict[str, dict]:
    """One row per metric for tables, JSON and CSV: label, value, unit, direction, and — given the
    noise floors of the same metrics — ``floor`` and ``below_noise``. Values stay Python floats
    (PSNR may be ``inf``); JSON writers must encode that themselves.
    """
    rows: dict[str, dict] = {}
    for name, res in results.items():
        spec = METRICS[name]
        row = {"label": spec.label, "value": float(res.value), "unit": spec.unit,
               "higher_is_better": spec.higher_is_better, "space": spec.space}
        if floors is not None:
            if name not in floors:
                raise UserError(f"floors: no noise floor for metric {quote(name)}; compute the floors with the same metrics")
            row["floor"] = float(floors[name].value)
            row["below_noise"] = is_below_noise(name, res.value, floors[name].value)
        rows[name] = row
    return rows


def sidak_level(alpha: float, tests: int) -> float:
    """The per-test level ``1 − (1 − α)^(1/tests)`` (computed without cancellation)."""
    return -math.expm1(math.log1p(-alpha) / tests)


def sidak_threshold(alpha: float, tests: int) -> float:
    """The two-sided ``|z|`` threshold of one test at :func:`sidak_level` (standard normal)."""
    from scipy.stats import norm

    return float(norm.isf(sidak_level(alpha, tests) / 2.0))


def _spp(name: str, n) -> int | None:
    if n is None:
        return None
    try:
        v = int(n)
    except (TypeError, ValueError):
        v = 0
    if isinstance(n, bool) or v != n or v < 2:
        raise UserError(f"{name}={quote(n)}: a variance estimate needs an integer count of at least 2 samples per pixel")
    return v


def welch_dof(reference_variance, test_variance, reference_spp: int | None, test_spp: int | None):
    """Welch–Satterthwaite degrees of freedom of ``(t − r) / sqrt(vr + vt)`` per pixel-channel, from the
    sample counts behind each variance (``None`` count: that variance taken as exact; ``None`` variance:
    that image is deterministic).  Returns None where no count is known (the normal threshold applies)."""
    terms = []
    for v, n in ((reference_variance, reference_spp), (test_variance, test_spp)):
        if v is not None:
            terms.append((v, n))
    if not any(n is not None for _, n in terms):
        return None
    total = sum(v for v, _ in terms)
    denom = sum(v * v / (n - 1) for v, n in terms if n is not None)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denom > 0, total * total / np.where(denom > 0, denom, 1.0), np.inf)


@dataclass(frozen=True)
class NoiseVerdict:
    """Result of :func:`noise_verdict`.

    ``z`` and ``failing`` are ``(H, W, 3)`` (the z-score; which pixel-channels are beyond ``limit``, a
    number or a per-pixel-channel array: the Student-t quantile where ``|z|`` exceeds the normal one,
    the normal one elsewhere); ``threshold`` is the normal quantile at
    the Šidák level; ``failed`` of ``tested`` pixel-channels failed and at most ``allowed`` may.
    """

    passed: bool
    z: np.ndarray
    failing: np.ndarray
    limit: object
    threshold: float
    failed: int
    tested: int
    allowed: int
    alpha: float
    pass_fraction: float
    pixels: int
    dof_min: float | None

    @property
    def text(self) -> str:
        """``"agrees within noise"`` or ``"differs"``."""
        return AGREES if self.passed else DIFFERS

    @property
    def failed_fraction(self) -> float:
        """Fraction of the tested pixel-channels beyond the threshold."""
        return self.failed / self.tested


def verdict_pool_radius(spp: int | None, least: int = VERDICT_POOL_RADIUS) -> int:
    """The pooling radius of a variance estimated from ``spp`` samples per pixel (None: unknown):
    at least ``least``, and wide enough to hold :data:`VERDICT_MIN_POOLED_SAMPLES` of its samples."""
    r = int(least)
    if spp is None or r == 0:
        return r
    while (2 * r + 1) ** 2 * int(spp) < VERDICT_MIN_POOLED_SAMPLES:
        r += 1
    return r


def noise_verdict(reference: np.ndarray, test: np.ndarray, *, reference_variance: np.ndarray | None = None,
                  test_variance: np.ndarray | None = None, reference_spp: int | None = None,
                  test_spp: int | None = None, alpha: float = VERDICT_ALPHA,
                  pass_fraction: float = VERDICT_PASS_FRACTION, mask: np.ndarray | None = None,
                  pool_radius: int = VERDICT_POOL_RADIUS) -> NoiseVerdict:
    """Do ``test`` and ``reference`` agree within their noise?  (The rule: the module docstring.)

    Parameters
    ----------
    reference, test
        Linear RGB radiance ``(H, W, 3)``.
    reference_variance, test_variance
        Each image's own variance of its pixel mean (None: that image is deterministic); at least one.
    reference_spp, test_spp
        Samples behind each variance estimate (per-sample moments: the spp; independent passes: the
        number of passes); None takes that variance as exact (the normal threshold).
    alpha, pass_fraction
        The family-wise level (Šidák over the pixels) and the fraction of pixel-channels that must pass.
    mask
        Optional ``(H, W)`` boolean array of the pixels tested.
    pool_radius
        Each variance is pooled over the ``(2r+1)²`` neighbourhood (:data:`VERDICT_POOL_RADIUS`,
        :func:`pooled_variance`), wider for a variance of few samples (:func:`verdict_pool_radius`);
        0 uses every pixel's variance alone.
    """
    from scipy.stats import t as student

    if reference_variance is None and test_variance is None:
        raise UserError("noise_verdict: needs the variance of at least one image (reference_variance or "
                        "test_variance); without one, compare deterministic images with a tolerance")
    try:
        a, pf = float(alpha), float(pass_fraction)
    except (TypeError, ValueError):
        a = pf = math.nan
    if not 0.0 < a < 1.0:
        raise UserError(f"alpha={quote(alpha)}: expected a significance level strictly between 0 and 1 (e.g. 0.01)")
    if not 0.0 <= pf <= 1.0:
        raise UserError(f"pass_fraction={quote(pass_fraction)}: expected a fraction in [0, 1] (e.g. 0.9975)")
    n_ref, n_test = _spp("reference_spp", reference_spp), _spp("test_spp", test_spp)
    if isinstance(pool_radius, bool) or not isinstance(pool_radius, int) or pool_radius < 0:
        raise UserError(f"pool_radius={quote(pool_radius)}: expected an integer ≥ 0 (pixels)")
    if pool_radius:
        shape = np.shape(test)
        if reference_variance is not None:
            reference_variance = pooled_variance(check_variance("reference_variance", reference_variance, shape),
                                                 verdict_pool_radius(n_ref, pool_radius))
        if test_variance is not None:
            test_variance = pooled_variance(check_variance("test_variance", test_variance, shape),
                                            verdict_pool_radius(n_test, pool_radius))
    zt = z_test(reference, test, reference_variance=(np.zeros(np.shape(reference)) if reference_variance is None
                                                     else reference_variance),
                test_variance=test_variance, alpha=a, correction="per-pixel", mask=mask)
    m = check_mask(mask, zt.z.shape)
    sel = np.ones(zt.z.shape[:2], bool) if m is None else m
    n_pixels = int(sel.sum())
    threshold = sidak_threshold(a, n_pixels)
    vr = None if reference_variance is None else np.asarray(reference_variance, np.float64)
    vt = None if test_variance is None else np.asarray(test_variance, np.float64)
    dof = welch_dof(vr, vt, n_ref if vr is not None else None, n_test if vt is not None else None)
    if dof is None:
        limit, dof_min = threshold, None
    else:
        # Student's quantile is never below the normal's, so only pixel-channels beyond the normal
        # threshold can fail: their quantile alone is computed (scipy's t.isf is slow per element).
        limit = np.full(zt.z.shape, threshold)
        candidates = (np.abs(zt.z) > threshold) & np.isfinite(dof)
        if candidates.any():
            limit[candidates] = student.isf(sidak_level(a, n_pixels) / 2, dof[candidates])
        dof_min = float(np.min(dof[sel]))
    failing = (np.abs(zt.z) > limit) & sel[..., None]
    tested = _CHANNELS * n_pixels
    failed = int(failing.sum())
    # Counted in whole pixel-channels (Mitsuba: passing/3 ≥ 0.9975·pixels), free of float round-off.
    allowed = math.floor((1.0 - pf) * tested + 1e-9)
    return NoiseVerdict(failed <= allowed, zt.z, failing, limit, threshold, failed, tested, allowed, a, pf,
                        n_pixels, dof_min)


def pooled_variance(variance: np.ndarray, radius: int = VERDICT_POOL_RADIUS) -> np.ndarray:
    """Each pixel-channel's variance, or the mean over the ``(2·radius+1)²`` window around it where that
    is larger (edges: the window's pixels inside the image); see :data:`VERDICT_POOL_RADIUS`."""
    from scipy.ndimage import uniform_filter

    v = np.asarray(variance, dtype=np.float64)
    if radius == 0:
        return v
    size = (2 * int(radius) + 1, 2 * int(radius) + 1, 1)
    return np.maximum(v, uniform_filter(v, size=size, mode="nearest"))
