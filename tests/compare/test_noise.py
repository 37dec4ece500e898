"""The per-pixel z-test and the noise floor, on synthetic noisy renders with known noise."""

import math

import numpy as np
import pytest

from brdfkit.compare import METRICS, compare, is_below_noise, noise_floor, summary, z_test
from brdfkit.errors import UserError


def truth_image(h=48, w=48):
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    return (0.3 + 0.4 * x[..., None] * np.array([1.0, 0.8, 0.6]) + 0.1 * np.sin(9 * y)[..., None])


def noisy(truth, sigma, rng):
    """A synthetic 'render': truth plus Gaussian noise of standard deviation sigma (per pixel/channel)."""
    return np.clip(truth + rng.normal(size=truth.shape) * sigma, 0.0, None)


# --- z-test -------------------------------------------------------------------------

def test_per_pixel_false_positive_rate_on_pure_noise():
    rng = np.random.default_rng(11)
    truth = truth_image(200, 200)
    # heteroscedastic noise: the variance differs per pixel and channel, as in a render
    sd_r = 0.01 + 0.04 * rng.random(truth.shape)
    sd_t = 0.01 + 0.04 * rng.random(truth.shape)
    r = truth + rng.normal(size=truth.shape) * sd_r
    t = truth + rng.normal(size=truth.shape) * sd_t
    alpha = 0.05
    res = z_test(r, t, reference_variance=sd_r ** 2, test_variance=sd_t ** 2, alpha=alpha, correction="per-pixel")
    n = truth.shape[0] * truth.shape[1]
    expected = 1 - (1 - alpha / 3) ** 3  # three independent channel tests at α/3
    assert res.null_fraction == alpha and expected <= alpha
    assert abs(res.fraction - expected) < 5 * math.sqrt(expected * (1 - expected) / n), res.fraction
    assert res.significant.shape == truth.shape[:2] and res.z.shape == truth.shape


def test_bonferroni_family_wise_rate_on_pure_noise():
    rng = np.random.default_rng(12)
    truth = truth_image(16, 16)
    var = np.full(truth.shape, 0.02 ** 2)
    alpha, trials = 0.2, 3000
    hits = 0
    for _ in range(trials):
        r = truth + rng.normal(size=truth.shape) * 0.02
        t = truth + rng.normal(size=truth.shape) * 0.02
        hits += z_test(r, t, reference_variance=var, test_variance=var, alpha=alpha).significant.any()
    m = 3 * truth.shape[0] * truth.shape[1]
    expected = 1 - (1 - alpha / m) ** m  # ≈ 1 − e^−α, just under α
    rate = hits / trials
    assert abs(rate - expected) < 4 * math.sqrt(expected * (1 - expected) / trials), rate


def test_real_difference_is_marked_where_it_is():
    rng = np.random.default_rng(13)
    truth = truth_image()
    sd = 0.01
    r = truth + rng.normal(size=truth.shape) * sd
    t = truth.copy()
    t[10:20, 10:20] += 10 * sd  # a 10σ model error in one block; the test is noise-free
    res = z_test(r, t, reference_variance=np.full(truth.shape, sd ** 2))
    assert res.significant[10:20, 10:20].mean() > 0.95
    outside = np.ones(truth.shape[:2], bool)
    outside[10:20, 10:20] = False
    assert not res.significant[outside].any()
    assert res.fraction == pytest.approx(res.significant.sum() / res.significant.size)
    assert (res.z[10:20, 10:20] > 0).all()  # test brighter → positive z


def test_zero_variance_pixels():
    r = np.zeros((4, 4, 3))
    r[0, 0] = 1.0  # e.g. an emitter seen directly: zero variance
    zero = np.zeros_like(r)
    rounding = r.copy()
    rounding[0, 0] += 1e-7  # float32-level difference: not significant
    res = z_test(r, rounding, reference_variance=zero)
    assert not res.significant.any() and np.isfinite(res.z).all()
    real = r.copy()
    real[0, 0] += 0.01
    assert z_test(r, real, reference_variance=zero).significant[0, 0]
    assert z_test(zero, zero, reference_variance=zero).fraction == 0.0


def test_mask_limits_the_test():
    rng = np.random.default_rng(14)
    truth = truth_image()
    r = truth + rng.normal(size=truth.shape) * 0.01
    t = truth + 0.5
    mask = np.zeros(truth.shape[:2], bool)
    mask[:4] = True
    res = z_test(r, t, reference_variance=np.full(truth.shape, 1e-4), mask=mask)
    assert res.significant[mask].all() and not res.significant[~mask].any()
    assert res.fraction == 1.0


def test_z_test_input_checks():
    r = truth_image(8, 8)
    v = np.full(r.shape, 1e-4)
    for alpha in (0.0, 1.0, "often", float("nan")):
        with pytest.raises(UserError, match="alpha"):
            z_test(r, r, reference_variance=v, alpha=alpha)
    with pytest.raises(UserError, match="correction='sidak'"):
        z_test(r, r, reference_variance=v, correction="sidak")
    with pytest.raises(UserError, match=r"reference_variance: shape \(8, 7, 3\) does not match"):
        z_test(r, r, reference_variance=v[:, :7])
    with pytest.raises(UserError, match="test_variance: contains negative variance"):
        z_test(r, r, reference_variance=v, test_variance=-v)
    with pytest.raises(UserError, match="reference_variance: contains NaN"):
        z_test(r, r, reference_variance=v * np.nan)


# --- noise floor ---------------------------------------------------------------------

def test_noise_floor_of_two_synthetic_references():
    rng = np.random.default_rng(21)
    truth = truth_image()
    sigma = 0.02
    a, b = noisy(truth, sigma, rng), noisy(truth, sigma, rng)
    floor = noise_floor(a, b)
    assert list(floor) == list(METRICS)
    # two independent estimates: the difference has standard deviation √2·σ
    assert floor["rmse"].value == pytest.approx(math.sqrt(2) * sigma, rel=0.05)
    # more noise, a higher floor — for every metric, in its own direction
    louder = noise_floor(noisy(truth, 3 * sigma, rng), noisy(truth, 3 * sigma, rng))
    for name, spec in METRICS.items():
        worse = louder[name].value < floor[name].value if spec.higher_is_better else louder[name].value > floor[name].value
        assert worse, (name, floor[name].value, louder[name].value)


def test_below_noise_verdicts_against_the_floor():
    rng = np.random.default_rng(22)
    truth = truth_image()
    sigma = 0.02
    ref, ref_b = noisy(truth, sigma, rng), noisy(truth, sigma, rng)
    names = ["rmse", "relmse", "flip_ldr", "delta_e2000", "psnr", "ssim"]
    floor = noise_floor(ref, ref_b, metrics=names)
    tiny_bias = compare(ref, truth + 0.1 * sigma, metrics=names)  # far below the noise
    # far above it: a structural error (4-px checkerboard), which SSIM sees too — a pure gain
    # barely moves SSIM on a smooth image, whose floor two noisy references already pull down
    yy, xx = np.mgrid[0:truth.shape[0], 0:truth.shape[1]]
    checker = (((yy // 4) + (xx // 4)) % 2)[..., None]
    model_error = compare(ref, truth + 0.2 * checker, metrics=names)
    for name in names:
        assert is_below_noise(name, tiny_bias[name].value, floor[name].value), name
        assert not is_below_noise(name, model_error[name].value, floor[name].value), name


def test_is_below_noise_directions_and_checks():
    assert is_below_noise("flip_ldr", 0.01, 0.02) and not is_below_noise("flip_ldr", 0.03, 0.02)
    assert is_below_noise("ssim", 0.99, 0.98) and not is_below_noise("ssim", 0.90, 0.98)
    assert is_below_noise("psnr", math.inf, 40.0)
    with pytest.raises(UserError, match="unknown metric 'mse'"):
        is_below_noise("mse", 0.1, 0.2)
    with pytest.raises(UserError, match="NaN"):
        is_below_noise("rmse", float("nan"), 0.2)


def test_noise_floor_needs_two_different_references():
    r = truth_image(16, 16)
    with pytest.raises(UserError, match="reference_b: identical"):
        noise_floor(r, r.copy())
    with pytest.raises(UserError, match="does not match reference"):
        noise_floor(r, r[:8])


def test_summary_rows():
    rng = np.random.default_rng(23)
    truth = truth_image(16, 16)
    a, b = noisy(truth, 0.02, rng), noisy(truth, 0.02, rng)
    res = compare(a, truth + 0.5, metrics=["rmse", "psnr"])
    rows = summary(res, noise_floor(a, b, metrics=["rmse", "psnr"]))
    assert list(rows) == ["rmse", "psnr"]
    assert rows["rmse"]["value"] == res["rmse"].value and rows["rmse"]["below_noise"] is False
    assert rows["psnr"]["higher_is_better"] is True and rows["psnr"]["unit"] == "dB"
    assert "floor" not in summary(res)["rmse"]
    with pytest.raises(UserError, match="no noise floor for metric 'psnr'"):
        summary(res, noise_floor(a, b, metrics=["rmse"]))


def test_noise_free_floor_is_what_a_test_equal_to_the_truth_scores():
    """A noise-free test equal to the truth scores against a reference about the noise-free floor; the
    two-reference floor is larger (two references' noise): √2× in RMSE, 2× in relMSE-like squared terms."""
    from brdfkit.compare import compare
    from brdfkit.compare.noise import noise_floor, noise_free_floor

    rng = np.random.default_rng(4)
    truth = np.tile(np.linspace(0.2, 0.8, 64, dtype=np.float32)[None, :, None], (48, 1, 3))
    refs = [truth + rng.normal(0, 0.02, truth.shape).astype(np.float32) for _ in range(2)]
    free = noise_free_floor(refs[0], refs[1], metrics=["rmse", "flip_ldr"])
    both = noise_floor(refs[0], refs[1], metrics=["rmse", "flip_ldr"])
    truth_vs_ref = compare(refs[0], truth, metrics=["rmse", "flip_ldr"])
    assert free["rmse"].value == pytest.approx(truth_vs_ref["rmse"].value, rel=0.05)
    assert both["rmse"].value == pytest.approx(np.sqrt(2) * free["rmse"].value, rel=0.05)
    assert free["flip_ldr"].value == pytest.approx(truth_vs_ref["flip_ldr"].value, rel=0.15)
    assert free["flip_ldr"].value < both["flip_ldr"].value
