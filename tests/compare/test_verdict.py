"""The verdict estimator (brdfkit.compare.noise.noise_verdict) on synthetic data whose truth is known.

Gaussian samples give the rule's own rates in closed form; heavy-tailed samples (a rare, large
component, like a path tracer's rare bright paths) show why a render's own variance is needed: the
variance borrowed from the reference and scaled by the spp ratio fails two unbiased estimates, the
render's own per-sample moments do not.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.compare.noise import AGREES, DIFFERS, noise_verdict, sidak_level
from brdfkit.errors import UserError

H, W = 24, 24
N_REF = 2048


def _mu():
    x = np.linspace(0.0, 1.0, W)[None, :, None]
    return np.broadcast_to(0.3 + 0.5 * x * np.array([1.0, 0.8, 0.6]), (H, W, 3)).copy()


def _gaussian_estimate(rng, mu, sigma, n):
    """The pixel mean of n Gaussian samples and its moment variance, drawn exactly (mean ~ N(μ, σ²/n),
    variance ~ σ²·χ²(n−1)/((n−1)·n), independent)."""
    mean = mu + rng.normal(size=mu.shape) * sigma / np.sqrt(n)
    var = sigma**2 * rng.chisquare(n - 1, size=mu.shape) / ((n - 1) * n)
    return mean, var


def test_gaussian_false_positive_rate_is_its_level():
    """With pass_fraction 1 (any pixel-channel fails the image), the verdict's false-positive rate on
    pure Gaussian noise is 1 − (1 − α_s)^(3N) = 1 − (1 − α)³ exactly when the t threshold matches the
    statistic's distribution: 0.271 at α = 0.1.  Without the sample counts (normal threshold) the
    16-sample variance estimates' own tails fail nearly every image."""
    rng = np.random.default_rng(3)
    mu, sigma, n, trials, alpha = _mu(), 0.05, 16, 400, 0.1
    expected = 1.0 - (1.0 - sidak_level(alpha, H * W)) ** (3 * H * W)
    assert expected == pytest.approx(1 - (1 - alpha) ** 3, rel=1e-3)
    with_t = normal = 0
    for _ in range(trials):
        r, vr = _gaussian_estimate(rng, mu, sigma, N_REF)
        t, vt = _gaussian_estimate(rng, mu, sigma, n)
        # pool_radius=0: each pixel's own variance, so the statistic's distribution is Student's t.
        common = dict(reference_variance=vr, test_variance=vt, alpha=alpha, pass_fraction=1.0, pool_radius=0)
        with_t += not noise_verdict(r, t, reference_spp=N_REF, test_spp=n, **common).passed
        normal += not noise_verdict(r, t, **common).passed
    se = np.sqrt(expected * (1 - expected) / trials)
    assert abs(with_t / trials - expected) < 4 * se, (with_t / trials, expected)
    assert normal / trials > 0.8


def test_gaussian_defaults_agree_and_a_one_percent_bias_is_caught():
    """Mitsuba's rule (α = 0.01, 99.75 %): two unbiased estimates agree in every one of 100 trials; a
    test 1 % too bright (about 2.4 σ per pixel-channel at this noise) is caught in every one."""
    rng = np.random.default_rng(4)
    mu, n = _mu(), 64
    sigma = 0.0033 * mu * np.sqrt(n)  # σ of the test's mean: 0.33 % of the radiance
    agreed = caught = 0
    for _ in range(100):
        r, vr = _gaussian_estimate(rng, mu, sigma, N_REF)
        t, vt = _gaussian_estimate(rng, mu, sigma, n)
        v = noise_verdict(r, t, reference_variance=vr, test_variance=vt, reference_spp=N_REF, test_spp=n)
        agreed += v.passed and v.text == AGREES
        b = noise_verdict(r, 1.01 * t, reference_variance=vr, test_variance=vt, reference_spp=N_REF, test_spp=n)
        caught += (not b.passed) and b.text == DIFFERS
    assert agreed == 100 and caught == 100


def _heavy(rng, mu, n, *, share, jitter):
    """n samples per pixel-channel: a bounded part (uniform, ±jitter) plus a rare large one (Pareto,
    tail index 2.5: finite variance, infinite third moment) carrying ``share`` of the mean; returns the
    pixel mean and its per-sample-moment variance."""
    a = 2.5
    s1 = np.zeros(mu.shape)
    s2 = np.zeros(mu.shape)
    for k in range(0, n, 256):
        m = min(256, n - k)
        x = mu * ((1 - share) * (1 + jitter * (2 * rng.random((m,) + mu.shape) - 1))
                  + share * (rng.pareto(a, (m,) + mu.shape) + 1) * (a - 1) / a)
        s1 += x.sum(axis=0)
        s2 += (x * x).sum(axis=0)
    mean = s1 / n
    return mean, np.maximum(s2 / n - mean**2, 0.0) / (n - 1)


@pytest.mark.slow
@pytest.mark.parametrize("n", [16, 64])
def test_heavy_tails_own_variance_holds_borrowed_fails(n):
    """Both images are unbiased estimates of one image.  Judged with each one's own variance they agree
    in every trial; with the reference's variance scaled by the spp ratio (the report's former rule)
    the same pairs are called different in a good share of trials: the failure issue 10 measured."""
    rng = np.random.default_rng(5 + n)
    mu, trials = _mu(), 30
    own = borrowed = 0
    for _ in range(trials):
        r, vr = _heavy(rng, mu, N_REF, share=0.1, jitter=0.2)
        t, vt = _heavy(rng, mu, n, share=0.1, jitter=0.2)
        own += noise_verdict(r, t, reference_variance=vr, test_variance=vt, reference_spp=N_REF,
                             test_spp=n).passed
        borrowed += noise_verdict(r, t, reference_variance=vr, test_variance=vr * (N_REF / n),
                                  reference_spp=N_REF, pool_radius=0).passed
    assert own == trials
    assert borrowed <= 0.9 * trials, borrowed


def _rare(rng, mu, n, p):
    """n samples per pixel-channel of a tight part (±2 %) plus a rare path: 5·μ with probability p."""
    x = mu * (0.98 + 0.04 * rng.random((n,) + mu.shape)) + 5 * mu * (rng.random((n,) + mu.shape) < p)
    mean = x.mean(axis=0)
    return mean, np.maximum((x * x).mean(axis=0) - mean**2, 0.0) / (n - 1)


@pytest.mark.slow
def test_rare_paths_missed_by_a_pixel_are_seen_by_its_neighbours():
    """A 16-sample render misses a rare path (p = 1/16) in about a third of its pixels: their mean is
    low and their own variance tiny, so each pixel's variance alone calls two unbiased estimates
    different in every trial (what bench calibration measured on the built-in scenes at 16 spp).
    Pooled over the 3×3 neighbourhood (the verdict's default) the neighbours' samples see the path,
    and the two agree in every trial."""
    rng = np.random.default_rng(12)
    mu, n, p = _mu(), 16, 1 / 16
    alone = pooled = 0
    for _ in range(20):
        r, vr = _rare(rng, mu, N_REF, p)
        t, vt = _rare(rng, mu, n, p)
        kw = dict(reference_variance=vr, test_variance=vt, reference_spp=N_REF, test_spp=n)
        alone += noise_verdict(r, t, pool_radius=0, **kw).passed
        pooled += noise_verdict(r, t, **kw).passed
    assert alone == 0 and pooled == 20


def test_pooled_variance_is_the_larger_of_own_and_window_mean():
    from brdfkit.compare.noise import pooled_variance

    v = np.zeros((5, 5, 3))
    v[2, 2] = 9.0
    out = pooled_variance(v, 1)
    assert out[2, 2, 0] == 9.0 and out[1, 1, 0] == pytest.approx(1.0) and out[0, 0, 0] == 0.0
    np.testing.assert_array_equal(pooled_variance(v, 0), v)


@pytest.mark.slow
def test_heavy_tails_a_one_percent_bias_is_caught():
    """A rarer, smaller heavy part (2 % of the mean) and a tight bounded part: 1 % too bright is caught
    in every trial at 256 spp, while the unbiased render agrees in every one."""
    rng = np.random.default_rng(9)
    mu, n = _mu(), 256
    agreed = caught = 0
    for _ in range(20):
        r, vr = _heavy(rng, mu, N_REF, share=0.02, jitter=0.02)
        t, vt = _heavy(rng, mu, n, share=0.02, jitter=0.02)
        kw = dict(reference_variance=vr, test_variance=vt, reference_spp=N_REF, test_spp=n)
        agreed += noise_verdict(r, t, **kw).passed
        caught += not noise_verdict(r, 1.01 * t, **kw).passed
    assert agreed == 20 and caught == 20


def test_counts_and_mask():
    mu = _mu()
    var = np.full(mu.shape, 1e-4)
    test = mu.copy()
    test[0, :2] += 1.0  # 6 pixel-channels at 100 σ
    v = noise_verdict(mu, test, reference_variance=var)
    assert (v.failed, v.tested, v.allowed, v.pixels) == (6, 3 * H * W, int(0.0025 * 3 * H * W), H * W)
    assert v.passed is (6 <= v.allowed) and v.dof_min is None
    mask = np.zeros((H, W), bool)
    mask[:2] = True  # 48 pixels: 144 pixel-channels, none may fail
    m = noise_verdict(mu, test, reference_variance=var, mask=mask)
    assert (m.failed, m.tested, m.allowed, m.passed) == (6, 144, 0, False)
    assert not m.failing[~mask].any()


@pytest.mark.parametrize("kwargs,message", [
    ({}, "needs the variance of at least one image"),
    ({"reference_variance": 1, "alpha": 0.0}, "alpha=0.0"),
    ({"reference_variance": 1, "pass_fraction": 1.5}, "pass_fraction=1.5"),
    ({"reference_variance": 1, "reference_spp": 1}, "reference_spp=1"),
    ({"reference_variance": 1, "test_spp": 2.5}, "test_spp=2.5"),
    ({"reference_variance": 1, "pool_radius": -1}, "pool_radius=-1"),
])
def test_bad_arguments_name_themselves(kwargs, message):
    mu = _mu()
    if "reference_variance" in kwargs:
        kwargs = dict(kwargs, reference_variance=np.full(mu.shape, 1e-4))
    with pytest.raises(UserError, match=message):
        noise_verdict(mu, mu, **kwargs)
