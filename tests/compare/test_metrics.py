"""Metrics on synthetic images with known answers, their monotonicity, masks and input checks."""

import math

import numpy as np
import pytest

from brdfkit.compare import METRICS, compare
from brdfkit.compare.delta_e import delta_e2000, delta_e2000_lab
from brdfkit.display import decode_display, display
from brdfkit.compare.flip import DEFAULT_PPD, flip_hdr, flip_ldr
from brdfkit.compare.pixel import RELMSE_EPSILON, SSIM_WINDOW, psnr, relmse, rmse, ssim
from brdfkit.errors import UserError

# Sharma, Wu & Dalal (2005), "The CIEDE2000 color-difference formula", Table 1: published test
# pairs (L*, a*, b*) and ΔE00. Only the pairs that lie inside the sRGB gamut are used, so the
# image path (radiance → display → Lab) can reproduce them too.
SHARMA_2005 = [
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((50.0, 2.5, 0.0), (61.0, -5.0, 29.0), 22.8977),
    ((50.0, 2.5, 0.0), (56.0, -27.0, -3.0), 31.9030),
    ((50.0, 2.5, 0.0), (58.0, 24.0, 15.0), 19.4535),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((63.0109, -31.0961, -5.8663), (62.8187, -29.7946, -4.0864), 1.2630),
]


def textured(h=48, w=48, seed=0):
    """A reference with structure at several scales, radiance in [0.2, 0.8]."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    base = 0.5 + 0.2 * np.sin(12 * x)[..., None] * np.cos(7 * y)[..., None] * np.array([1.0, 0.7, 0.4])
    return np.clip(base + 0.1 * rng.random((h, w, 3)), 0.2, 0.8)


# --- known answers ------------------------------------------------------------------

def test_identical_images():
    r = textured()
    res = compare(r, r.copy())
    assert list(res) == list(METRICS)
    assert res["ssim"].value == pytest.approx(1.0, abs=1e-12)
    assert res["flip_ldr"].value == 0.0 and res["flip_hdr"].value == 0.0
    assert res["delta_e2000"].value == 0.0
    assert res["rmse"].value == 0.0 and res["relmse"].value == 0.0
    assert res["psnr"].value == math.inf and res["psnr"].map is None
    for name in ("ssim", "flip_ldr", "flip_hdr", "delta_e2000", "rmse", "relmse"):
        assert res[name].map.shape == r.shape[:2] and res[name].map.dtype == np.float32


def test_constant_offset_rmse_and_relmse_by_hand():
    r = textured()
    assert rmse(r, r + 0.05).value == pytest.approx(0.05, rel=1e-12)
    flat = np.full((8, 8, 3), 0.5)
    expected = 0.1 ** 2 / (0.5 ** 2 + RELMSE_EPSILON)
    assert relmse(flat, flat + 0.1).value == pytest.approx(expected, rel=1e-12)
    assert relmse(flat, flat + 0.1, epsilon=0.25).value == pytest.approx(0.01 / 0.5, rel=1e-12)


def test_psnr_by_hand():
    # reference displays as 0, test as 0.5: MSE 0.25 → PSNR = 10·log10(1 / 0.25) = 6.0206 dB.
    r = np.zeros((4, 4, 3))
    t = np.full((4, 4, 3), decode_display(np.array(0.5)))
    assert psnr(r, t).value == pytest.approx(10 * math.log10(4.0), abs=1e-5)
    # exposure −1 stop halves the radiance before display
    assert psnr(r, 2 * t, exposure=-1.0).value == pytest.approx(10 * math.log10(4.0), abs=1e-5)


def test_ssim_matches_scikit_image_settings_of_wang_2004():
    from skimage.metrics import structural_similarity

    r = textured()
    t = np.clip(r + np.random.default_rng(3).normal(0, 0.05, r.shape), 0, None)
    expected = structural_similarity(display(r).astype(np.float64), display(t).astype(np.float64),
                                     data_range=1.0, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                     use_sample_covariance=False)
    assert ssim(r, t).value == pytest.approx(expected, abs=1e-6)


def test_flip_mean_is_flip_evaluators_mean():
    import flip_evaluator

    r = textured()
    t = np.clip(r * 1.3, 0, None)
    _, mean, _ = flip_evaluator.evaluate(display(r), display(t), "LDR", applyMagma=False,
                                         parameters={"ppd": DEFAULT_PPD})
    assert flip_ldr(r, t).value == pytest.approx(mean, rel=1e-5)


def test_delta_e2000_lab_matches_sharma_2005():
    a = np.array([p[0] for p in SHARMA_2005])
    b = np.array([p[1] for p in SHARMA_2005])
    np.testing.assert_allclose(delta_e2000_lab(a, b), [p[2] for p in SHARMA_2005], atol=5e-5)


def test_delta_e2000_image_path_reproduces_sharma_2005():
    import colour

    srgb = colour.RGB_COLOURSPACES["sRGB"]
    # IEC 61966-2-1 publishes RGB→XYZ and XYZ→RGB matrices rounded to 4 digits, which are not
    # exact inverses (ΔL* ≈ 1e-3); invert the RGB→XYZ matrix the metric uses instead.
    xyz_to_rgb = np.linalg.inv(srgb.matrix_RGB_to_XYZ)

    def radiance(lab):
        return xyz_to_rgb @ colour.Lab_to_XYZ(np.array(lab), srgb.whitepoint)

    ref = np.array([[radiance(p[0]) for p in SHARMA_2005]])
    test = np.array([[radiance(p[1]) for p in SHARMA_2005]])
    assert 0.0 <= ref.min() and ref.max() <= 1.0 and 0.0 <= test.min() and test.max() <= 1.0
    res = delta_e2000(ref, test)
    # The display image is float32: ~1e-7 per channel, well under 1e-3 ΔE00.
    np.testing.assert_allclose(res.map[0], [p[2] for p in SHARMA_2005], atol=1e-3)
    assert res.value == pytest.approx(np.mean([p[2] for p in SHARMA_2005]), abs=1e-3)


def test_hdr_flip_is_blind_to_display_exposure_but_ldr_is_not():
    r = textured() * 4.0  # mostly clipped at exposure 0
    t = r * 1.2
    res0 = compare(r, t, metrics=["flip_ldr", "flip_hdr"])
    res_dark = compare(r, t, metrics=["flip_ldr", "flip_hdr"], exposure=-3.0)
    assert res0["flip_hdr"].value == res_dark["flip_hdr"].value
    assert res0["flip_ldr"].value < res_dark["flip_ldr"].value  # clipping hid the difference


# --- monotonicity ---------------------------------------------------------------------

def test_every_metric_worsens_with_more_noise():
    r = textured()
    n = np.random.default_rng(7).normal(size=r.shape)
    sigmas = (0.01, 0.03, 0.1)
    runs = [compare(r, np.clip(r + s * n, 0, None)) for s in sigmas]
    for name, spec in METRICS.items():
        values = [run[name].value for run in runs]
        ordered = np.diff(values) < 0 if spec.higher_is_better else np.diff(values) > 0
        assert ordered.all(), f"{name}: {values}"


# --- masks ------------------------------------------------------------------------

def test_mask_restricts_pooling_to_covered_pixels():
    r = textured()
    t = r.copy()
    t[:, 24:] += 0.3  # error only in the right half
    mask = np.zeros(r.shape[:2], dtype=bool)
    mask[:, :24] = True
    res = compare(r, t, mask=mask)
    for name in ("flip_ldr", "delta_e2000", "rmse", "relmse"):
        assert res[name].value == pytest.approx(float(res[name].map[mask].mean()) if name != "rmse"
                                                else math.sqrt(float(res[name].map[mask].mean())), rel=1e-6)
    assert res["rmse"].value == 0.0 and res["delta_e2000"].value == 0.0
    assert compare(r, t, mask=~mask)["rmse"].value == pytest.approx(0.3, rel=1e-9)
    full = np.ones(r.shape[:2], dtype=bool)
    assert ssim(r, t, mask=full).value == pytest.approx(ssim(r, t).value, abs=1e-12)


def test_mask_checks():
    r = textured()
    with pytest.raises(UserError, match="mask: shape"):
        rmse(r, r, mask=np.ones((3, 3), bool))
    with pytest.raises(UserError, match="mask: selects no pixel"):
        rmse(r, r, mask=np.zeros(r.shape[:2], bool))
    with pytest.raises(UserError, match="mask: expected a boolean"):
        rmse(r, r, mask=np.full(r.shape[:2], 0.5))
    border_only = np.zeros(r.shape[:2], bool)
    border_only[0, :] = True
    with pytest.raises(UserError, match="border"):
        ssim(r, r, mask=border_only)


# --- input checks: every metric, every way to be wrong ----------------------------

GOOD = np.full((16, 16, 3), 0.5)


def _with(value, where=(3, 4, 1)):
    a = GOOD.copy()
    a[where] = value
    return a


BAD_INPUTS = [
    ("shape", GOOD, np.full((16, 17, 3), 0.5), r"test: shape \(16, 17, 3\) does not match reference"),
    ("ndim", GOOD[..., 0], GOOD, r"reference: expected shape \(H, W, 3\)"),
    ("channels", GOOD, np.full((16, 16, 4), 0.5), r"test: .*drop the alpha"),
    ("nan", GOOD, _with(np.nan), r"test: contains NaN or Inf .*index \(3, 4, 1\)"),
    ("inf", _with(np.inf), GOOD, r"reference: contains NaN or Inf"),
    ("negative", GOOD, _with(-0.25), r"test: contains negative radiance .*= -0.25.*>= 0"),
    ("dtype", GOOD > 0, GOOD, r"reference: expected a real-valued float array"),
    ("empty", np.zeros((0, 16, 3)), np.zeros((0, 16, 3)), r"reference: the image is empty"),
]


@pytest.mark.parametrize("metric", list(METRICS))
@pytest.mark.parametrize("case,ref,test,message", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_inputs_raise_user_error(metric, case, ref, test, message):
    with pytest.raises(UserError, match=message):
        METRICS[metric].function(ref, test)


def test_a_metrics_bad_input_is_also_a_value_error_for_python_callers():
    # Library callers catch ValueError (numpy's and scikit-image's convention); the CLI turns the same
    # UserError into one line and exit status 2.
    with pytest.raises(ValueError, match="does not match reference") as caught:
        METRICS["psnr"].function(GOOD, np.full((16, 17, 3), 0.5))
    assert isinstance(caught.value, UserError)


def test_option_checks():
    r = textured()
    with pytest.raises(UserError, match="metrics: unknown metric 'lpips'"):
        compare(r, r, metrics=["ssim", "lpips"])
    with pytest.raises(UserError, match="metrics: the list is empty"):
        compare(r, r, metrics=[])
    with pytest.raises(UserError, match="ppd"):
        flip_ldr(r, r, ppd=0)
    with pytest.raises(UserError, match="ppd"):
        flip_hdr(r, r, ppd=float("nan"))
    with pytest.raises(UserError, match="epsilon"):
        relmse(r, r, epsilon=0.0)
    with pytest.raises(UserError, match="exposure"):
        compare(r, r, exposure=float("inf"))
    small = np.full((SSIM_WINDOW - 1, 32, 3), 0.5)
    with pytest.raises(UserError, match=f"at least {SSIM_WINDOW}"):
        ssim(small, small)


def test_hdr_flip_on_black_reference_raises_instead_of_exiting():
    # flip_evaluator itself would call exit() here and take the whole process with it.
    black = np.zeros((16, 16, 3))
    with pytest.raises(UserError, match="peak luminance"):
        flip_hdr(black, GOOD)
    assert flip_ldr(black, GOOD).value > 0  # the LDR form is defined
