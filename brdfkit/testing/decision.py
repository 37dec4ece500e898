"""The decision of a regression check: does an obtained image match its reference?

Three kinds of criteria, each one line when it fails:

- **noise-aware z-test** (whenever either image has a per-pixel variance of its mean; the one
  estimator the report and ``brdfkit compare`` use too, :func:`brdfkit.compare.noise.noise_verdict`): every
  pixel-channel's ``z = (obtained − reference) / sqrt(var_ref + var_obt + rounding²)``
  (:func:`brdfkit.compare.z_test`) is tested two-sided at the Šidák-corrected level
  ``α_s = 1 − (1 − α)^(1/N)`` over the N tested pixels, and the check passes when at least
  ``pass_fraction`` of the pixel-channels pass — Mitsuba 3's own render-test rule
  (``src/render/tests/test_renders.py``: α = 0.01, N = pixel count, 99.75 %).  Unlike Mitsuba's,
  both variances count (Mitsuba's uses the reference's per-sample variance over the test's spp),
  so a reference with little noise and a test with much are both judged by their own noise; each
  variance is pooled over the pixel's 3×3 neighbourhood (the larger of its own and the window's mean,
  :data:`brdfkit.compare.noise.VERDICT_POOL_RADIUS`, wider for a variance of very few samples:
  :func:`brdfkit.compare.noise.verdict_pool_radius`), so a few-sample render that missed a pixel's
  rare bright paths is not failed for it (measured: ``brdfkit bench calibration``, ``brdfkit bench
  regression`` at 2–64 spp).
  Each variance is itself estimated from the render's samples; where the sample counts are known
  (``reference_spp``/``test_spp``; brdfkit's renders and stored references carry them) the
  threshold is Student's t with the Welch–Satterthwaite degrees of freedom of each pixel-channel
  instead of the normal's, so a test at 16 spp is not failed by the heavy tails of its own
  variance estimate (measured: tests/testing/test_plugin.py renders at 16 spp);
- **plain tolerance** (neither image has a variance, i.e. both are deterministic):
  ``|obtained − reference| ≤ atol + rtol·|reference|`` at every pixel-channel;
- **optional bounds**: metrics from :data:`brdfkit.compare.METRICS` (``{"flip_ldr": 0.05}``:
  at most 0.05; for SSIM and PSNR, at least), and a closed-form image mean in pbrt's style
  (``expected_mean``: ``|mean − expected| ≤ mean_rtol·|expected|``).

:func:`match_reference` returns a :class:`Verdict` saying which rule ran and why it passed or
failed; :func:`brdfkit.testing.assert_matches_reference` raises on failure.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from brdfkit.compare.noise import (VERDICT_ALPHA, VERDICT_PASS_FRACTION, sidak_level,  # noqa: F401 - public here too
                                   sidak_threshold)
from brdfkit.compare.metrics import metric_name
from brdfkit.errors import UserError, quote

#: Family-wise significance level of the per-pixel test (Mitsuba's render tests use 0.01; one home:
#: brdfkit.compare.noise, whose verdict the report and ``brdfkit compare`` use).
DEFAULT_ALPHA = VERDICT_ALPHA
#: Fraction of pixel-channels that must pass the per-pixel test (Mitsuba's render tests: 99.75 %).
DEFAULT_PASS_FRACTION = VERDICT_PASS_FRACTION
#: Plain tolerance for deterministic images: relative, and absolute (radiance) for near-black pixels.
#: float32 renders of the same scene on two machines (LLVM vs CUDA, another CPU) differ by ~1e-6 relative.
DEFAULT_RTOL = 1e-4
DEFAULT_ATOL = 1e-6
#: Relative tolerance of a closed-form image mean, as pbrt's analytic tests state theirs (1 %).
DEFAULT_MEAN_RTOL = 0.01
CHANNELS = 3


class UnknownSampleCount(UserWarning):
    """A variance was given without the number of samples it was estimated from: the check then takes
    it as exact (the normal threshold), which fails few-sample renders too often (a variance from
    N samples is itself noisy, with N − 1 degrees of freedom).  Give ``test_spp=``/``reference_spp=``."""


def _warn_unknown_spp(which: str, option: str) -> None:
    warnings.warn(UnknownSampleCount(
        f"{which}: a variance without its samples per pixel is taken as exact, which fails few-sample renders "
        f"too often; give {option}=N (the spp it was estimated from)"), stacklevel=3)


@dataclass(frozen=True)
class Criterion:
    """One criterion of a :class:`Verdict`: its value, its limit and a one-line account."""

    name: str
    value: float
    limit: float
    passed: bool
    line: str


@dataclass
class Verdict:
    """What :func:`match_reference` found.

    ``rule`` names the rule that decided (``"z-test"`` or ``"tolerance"``, or ``"bounds"`` when only
    bounds or a closed-form mean were checked) and ``rule_text`` states it with its numbers.
    ``z`` and ``failing`` are ``(H, W, 3)`` maps (the z-score, and which pixel-channels failed the
    per-pixel test or tolerance); ``files`` is the results folder written on failure, if any.
    """

    passed: bool
    rule: str
    rule_text: str
    criteria: list[Criterion]
    z: np.ndarray | None = None
    failing: np.ndarray | None = None
    files: object = None
    extra: dict = field(default_factory=dict)

    def failures(self) -> list[str]:
        """One line per failed criterion, with its numbers."""
        return [c.line for c in self.criteria if not c.passed]

    def summary(self) -> str:
        head = "matches its reference" if self.passed else "does not match its reference"
        lines = [f"{head} ({self.rule_text})"]
        lines += [f"  {line}" for line in (self.failures() if not self.passed else [c.line for c in self.criteria])]
        if self.files is not None:
            lines.append(f"  files: {self.files}")
        return "\n".join(lines)


def _number(name: str, x, lo: float, hi: float, *, open_lo=True, open_hi=True) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        v = math.nan
    ok = (v > lo if open_lo else v >= lo) and (v < hi if open_hi else v <= hi)
    if not ok:
        raise UserError(f"{name}={quote(x)}: expected a number in {'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}")
    return v


def _pct(x: float) -> str:
    return f"{100 * x:.4g} %"


def match_reference(image, reference=None, *, variance=None, test_variance=None, alpha: float = DEFAULT_ALPHA,
                    pass_fraction: float = DEFAULT_PASS_FRACTION, rtol: float = DEFAULT_RTOL,
                    atol: float = DEFAULT_ATOL, metrics: dict[str, float] | None = None,
                    expected_mean=None, mean_rtol: float = DEFAULT_MEAN_RTOL, mask=None,
                    exposure: float = 0.0, reference_spp: int | None = None, test_spp: int | None = None,
                    pixel_sampling: str = "box", edges: str = "include", edge_mask=None) -> Verdict:
    """Decide whether ``image`` matches ``reference`` (see the module docstring for the rules).

    Parameters
    ----------
    image, reference
        Linear RGB radiance ``(H, W, 3)`` arrays (already loaded; see
        :func:`brdfkit.testing.load_image` for files); ``reference`` may be None when only
        ``expected_mean`` is checked.
    variance, test_variance
        Per-pixel variance of the reference's and the image's pixel mean (None: that image is
        deterministic).  With neither, the plain tolerance ``rtol``/``atol`` decides.
    alpha, pass_fraction
        The z-test's family-wise level (Šidák-corrected over the pixels) and the fraction of
        pixel-channels that must pass.
    metrics
        Optional bounds, metric name (or alias: ``flip``) → limit.
    expected_mean, mean_rtol
        A closed-form mean of ``image`` (a number, or one per channel) and its relative tolerance.
    mask
        Optional ``(H, W)`` boolean array of the pixels checked.
    reference_spp, test_spp
        Samples per pixel behind each variance estimate; they give the t-test's degrees of freedom.
        A variance given without its count is taken as exact, with an :class:`UnknownSampleCount`
        warning (one line): at a few spp that fails unbiased renders far more often than α.
    pixel_sampling
        What each pixel of both images estimates: ``"box"`` (the pixel's average: a path tracer's box
        filter, a supersampled renderer) or ``"centre"`` (the radiance through the pixel centre: a
        rasterizer).  Stated in the verdict; the reference must be of that sampling
        (:mod:`brdfkit.render.pixels`; :func:`brdfkit.testing.assert_matches_reference` and the
        fixture check a stored reference's).
    edges, edge_mask
        ``"exclude"`` leaves out the pixels of ``edge_mask`` (``(H, W)`` bool: the pixels whose
        footprint covers more than one surface, :func:`brdfkit.render.pixels.edge_pixels`);
        ``"include"`` (default) tests every pixel.
    exposure
        Display exposure (stops) for the display-space metrics.
    """
    from brdfkit.compare.checks import check_image, check_mask, check_variance
    from brdfkit.render.pixels import check_edges, check_pixel_sampling

    check_pixel_sampling(pixel_sampling)
    check_edges(edges)
    t = check_image("image", image)
    r = None if reference is None else check_image("reference", reference)
    if r is not None and r.shape != t.shape:
        raise UserError(f"image: shape {t.shape} does not match the reference's {r.shape}; render both at the "
                        "same resolution")
    if r is None and expected_mean is None:
        raise UserError("reference: None, and no expected_mean to check instead")
    vr = None if variance is None else check_variance("variance", variance, t.shape)
    vt = None if test_variance is None else check_variance("test_variance", test_variance, t.shape)
    a = _number("alpha", alpha, 0.0, 1.0)
    pf = _number("pass_fraction", pass_fraction, 0.0, 1.0, open_lo=False, open_hi=False)
    m = check_mask(mask, t.shape)
    n_edges = 0
    if edges == "exclude":
        if edge_mask is None:
            raise UserError("edges='exclude': needs the reference's coverage (edge_mask=, an (H, W) bool array of "
                            "edge pixels; the fixture and a scene reference compute it from the scene)")
        e = check_mask(edge_mask, t.shape)
        n_edges = int(e.sum() if m is None else (e & m).sum())
        m = ~e if m is None else (m & ~e)
    sel = np.ones(t.shape[:2], bool) if m is None else m
    n_pixels = int(sel.sum())
    if n_pixels == 0:
        raise UserError("mask: selects no pixel" + (" once the edge pixels are left out" if n_edges else ""))
    sampling_text = f"; pixel sampling {pixel_sampling}" + (f", {n_edges} edge pixels left out" if edges == "exclude"
                                                             else "")
    criteria: list[Criterion] = []
    z = failing = None
    extra: dict = {}
    rule, rule_text = "bounds", "bounds only"

    if r is not None and (vr is not None or vt is not None):
        from brdfkit.compare.noise import noise_verdict

        rule = "z-test"
        if vr is not None and reference_spp is None:
            _warn_unknown_spp("variance (the reference's)", "reference_spp")
        if vt is not None and test_spp is None:
            _warn_unknown_spp("test_variance (the image's)", "test_spp")
        nv = noise_verdict(r, t, reference_variance=vr, test_variance=vt,
                           reference_spp=reference_spp if vr is not None else None,
                           test_spp=test_spp if vt is not None else None, alpha=a, pass_fraction=pf, mask=m)
        z, failing, threshold = nv.z, nv.failing, nv.threshold
        extra["threshold"] = threshold
        extra["noise_verdict"] = nv
        if nv.dof_min is None:
            how = "|z| >"
        else:
            how = f"|z| > the Student-t quantile (Welch dof from {reference_spp or '∞'} and {test_spp or '∞'} spp; ≥"
            extra["dof_min"] = nv.dof_min
        noise = {(True, True): "both images' variances", (True, False): "the reference's variance (image "
                 "taken as noise-free)", (False, True): "the image's variance (reference taken as noise-free)"}
        beyond = f"|z| > {threshold:.3g}" if nv.dof_min is None else f"{how} {threshold:.3g})"
        rule_text = (f"noise-aware z-test against {noise[(vr is not None, vt is not None)]}: Šidák α = {a:g} over "
                     f"{n_pixels} pixels, {beyond} per pixel-channel, pass when ≥ {_pct(pf)} of "
                     "pixel-channels pass")
        worst = np.unravel_index(int(np.argmax(np.where(sel[..., None], np.abs(z), 0))), z.shape)
        criteria.append(Criterion(
            "z-test", 1.0 - nv.failed_fraction, pf, nv.passed,
            f"z-test: {_pct(nv.failed_fraction)} of pixel-channels ({nv.failed} of {nv.tested}) beyond "
            f"{'|z| > ' + format(threshold, '.3g') if nv.dof_min is None else 'the t threshold'}, allowed ≤ "
            f"{_pct(1 - pf)} ({nv.allowed}); largest |z| = {abs(float(z[worst])):.3g} at pixel "
            f"(x={worst[1]}, y={worst[0]}) channel {'RGB'[worst[2]]}; mean z = {float(z[sel].mean()):+.3g}"))
    elif r is not None:
        rt = _number("rtol", rtol, 0.0, math.inf, open_lo=False)
        at = _number("atol", atol, 0.0, math.inf, open_lo=False)
        rule = "tolerance"
        rule_text = (f"plain tolerance (no variance: both images taken as deterministic): |image − reference| ≤ "
                     f"{at:g} + {rt:g}·|reference| at every pixel-channel")
        diff = np.abs(t - r)
        failing = (diff > at + rt * np.abs(r)) & sel[..., None]
        worst = np.unravel_index(int(np.argmax(np.where(sel[..., None], diff, 0))), diff.shape)
        n_fail = int(failing.sum())
        criteria.append(Criterion(
            "tolerance", float(n_fail), 0.0, n_fail == 0,
            f"tolerance: {n_fail} of {CHANNELS * n_pixels} pixel-channels ({_pct(n_fail / (CHANNELS * n_pixels))}) "
            f"outside {at:g} + {rt:g}·|reference|; largest |difference| {float(diff[worst]):.4g} at pixel "
            f"(x={worst[1]}, y={worst[0]}) channel {'RGB'[worst[2]]} (reference {float(r[worst]):.4g})"))

    if metrics:
        if r is None:
            raise UserError("metrics: bounds need a reference")
        from brdfkit.compare import METRICS, compare

        bounds = {metric_name(k, option=f"metrics[{k!r}]"): float(_number(f"metrics[{k!r}]", v, -math.inf, math.inf)) for k, v in metrics.items()}
        results = compare(r, t, metrics=list(bounds), exposure=exposure, mask=m)
        for k, limit in bounds.items():
            spec, value = METRICS[k], float(results[k].value)
            ok = value >= limit if spec.higher_is_better else value <= limit
            op = "≥" if spec.higher_is_better else "≤"
            criteria.append(Criterion(k, value, limit, ok, f"{spec.label}: {value:.4g}, required {op} {limit:g}"))

    if expected_mean is not None:
        e = np.asarray(expected_mean, dtype=np.float64)
        if e.shape not in ((), (3,)) or not np.all(np.isfinite(e)):
            raise UserError(f"expected_mean={quote(expected_mean)}: expected a finite number or one per channel (R, G, B)")
        mr = _number("mean_rtol", mean_rtol, 0.0, math.inf, open_lo=False)
        means = t[sel].mean(axis=0)
        got = means if e.shape == (3,) else np.array([means.mean()])
        want = e.reshape(-1)
        err = np.abs(got - want)
        ok = bool(np.all(err <= mr * np.abs(want)))
        se = ""
        if vt is not None:
            se_val = np.sqrt(vt[sel].sum(axis=0)) / n_pixels
            se_val = se_val if e.shape == (3,) else np.array([np.sqrt((se_val**2).sum()) / 3])
            se = f" (its standard error {', '.join(f'{x:.2g}' for x in se_val)})"
        rel = float(np.max(err / np.maximum(np.abs(want), 1e-300)))
        criteria.append(Criterion(
            "mean", float(got.max()), float(want.max()), ok,
            f"mean: {', '.join(f'{x:.6g}' for x in got)}{se}, expected {', '.join(f'{x:.6g}' for x in want)} "
            f"within {_pct(mr)} (off by {_pct(rel)})"))
        if rule == "bounds":
            rule_text = "closed-form mean" + (" and metric bounds" if metrics else "")
    elif rule == "bounds":
        rule_text = "metric bounds"
    rule_text += sampling_text
    extra["pixel_sampling"], extra["edges"] = pixel_sampling, edges
    return Verdict(all(c.passed for c in criteria), rule, rule_text, criteria, z, failing, extra=extra)
