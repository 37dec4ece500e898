"""The decision of brdfkit.testing on synthetic images whose truth is known (no rendering)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.errors import UserError
from brdfkit.testing import (DEFAULT_ALPHA, DEFAULT_PASS_FRACTION, match_reference, sidak_level, sidak_threshold)

H, W = 40, 50


def _truth():
    y, x = np.mgrid[0:H, 0:W]
    return (0.2 + 0.6 * (x / W)[..., None] * np.array([1.0, 0.7, 0.4]) + 0.1 * np.sin(y / 5)[..., None]).astype(
        np.float32)


def _noisy(rng, truth, sigma):
    return np.clip(truth + rng.normal(size=truth.shape) * sigma, 0, None).astype(np.float32)


def test_sidak_level_is_mitsubas_formula():
    # Mitsuba 3, src/render/tests/test_renders.py: alpha = 1 - (1 - 0.01) ** (1 / pixel_count)
    for n in (1, 100, 16384, 10**6):
        assert sidak_level(0.01, n) == pytest.approx(1.0 - (1.0 - 0.01) ** (1.0 / n), rel=1e-9)
    from scipy.stats import norm

    assert sidak_threshold(0.01, 16384) == pytest.approx(norm.isf(sidak_level(0.01, 16384) / 2))
    assert DEFAULT_ALPHA == 0.01 and DEFAULT_PASS_FRACTION == 0.9975


def test_pure_noise_passes_and_a_small_bias_fails():
    """Gaussian noise of known variance on both sides: 200 independent trials never fail; a bias of
    3 σ everywhere always does (the truth is known here, so these are the rule's own rates)."""
    rng = np.random.default_rng(11)
    truth = _truth()
    sigma_r, sigma_t = 0.01, 0.02
    var_r = np.full(truth.shape, sigma_r**2, np.float32)
    var_t = np.full(truth.shape, sigma_t**2, np.float32)
    sigma = math.hypot(sigma_r, sigma_t)
    failed = 0
    for _ in range(200):
        v = match_reference(_noisy(rng, truth, sigma_t), _noisy(rng, truth, sigma_r), variance=var_r,
                            test_variance=var_t)
        failed += not v.passed
    assert failed == 0
    assert v.rule == "z-test" and "Šidák α = 0.01 over 2000 pixels" in v.rule_text and "99.75 %" in v.rule_text
    caught = sum(not match_reference(_noisy(rng, truth, sigma_t) + 3.0 * sigma, _noisy(rng, truth, sigma_r),
                                     variance=var_r, test_variance=var_t).passed for _ in range(50))
    assert caught == 50


def test_the_pass_fraction_is_counted_over_pixel_channels():
    truth = _truth()
    var = np.full(truth.shape, 1e-4, np.float32)
    n = H * W * 3
    allowed = 15  # 0.25 % of 6000 pixel-channels
    test = truth.copy()
    flat = test.reshape(-1)
    flat[:allowed] += 0.5  # 50 σ: certainly beyond the threshold
    ok = match_reference(test, truth, variance=var)
    assert ok.passed and int(ok.failing.sum()) == allowed
    flat[allowed] += 0.5
    bad = match_reference(test, truth, variance=var)
    assert not bad.passed
    [line] = bad.failures()
    assert line.startswith(f"z-test: 0.2667 % of pixel-channels ({allowed + 1} of {n}) beyond |z| > ")
    assert "allowed ≤ 0.25 % (15)" in line


def test_a_deterministic_image_gets_the_plain_tolerance():
    truth = _truth()
    v = match_reference(truth.copy(), truth)
    assert v.passed and v.rule == "tolerance" and "plain tolerance" in v.rule_text
    off = truth.copy()
    off[3, 4, 1] *= 1.001  # 10x the default rtol 1e-4, one pixel-channel
    v = match_reference(off, truth)
    assert not v.passed
    [line] = v.failures()
    assert "1 of 6000 pixel-channels" in line and "(x=4, y=3) channel G" in line
    assert match_reference(off, truth, rtol=2e-3).passed


def test_metric_bounds_and_the_closed_form_mean():
    truth = _truth()
    var = np.full(truth.shape, 1e-6, np.float32)
    brighter = truth * 1.2
    v = match_reference(brighter, truth, variance=var, metrics={"flip": 0.5, "psnr": 100.0})
    names = {c.name: c for c in v.criteria}
    assert set(names) == {"z-test", "flip_ldr", "psnr"}
    assert names["flip_ldr"].passed and not names["psnr"].passed and "required ≥ 100" in names["psnr"].line
    mean = float(truth.mean())
    assert match_reference(truth, None, expected_mean=mean).passed
    v = match_reference(truth * 1.02, None, expected_mean=mean)
    assert not v.passed and v.rule == "bounds" and "within 1 %" in v.failures()[0]
    assert match_reference(truth, None, expected_mean=truth.reshape(-1, 3).mean(axis=0), mean_rtol=1e-5).passed


@pytest.mark.parametrize("kwargs,message", [
    ({"reference": np.zeros((4, 4, 3))}, "does not match the reference"),
    ({"alpha": 1.5}, r"alpha=1.5: expected a number in \(0, 1\)"),
    ({"pass_fraction": 2}, "pass_fraction"),
    ({"metrics": {"lpips": 0.1}}, "unknown"),
    ({"reference": None}, "no expected_mean"),
    ({"variance": -np.ones((H, W, 3))}, "negative"),
])
def test_bad_arguments_are_named(kwargs, message):
    truth = _truth()
    args = {"reference": truth} | kwargs
    with pytest.raises(UserError, match=message):
        match_reference(truth, **args)
