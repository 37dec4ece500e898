"""The display transform: exposure, clip, sRGB encoding — checked against hand-computed values."""

import numpy as np
import pytest

from brdfkit.display import (DISPLAY_TRANSFORM_TEXT, check_exposure, colormap_u8, decode_display,
                                     display, display_u8, to_uint8)
from brdfkit.errors import UserError


def srgb_oetf_by_hand(x):
    """IEC 61966-2-1 written out, to check the colour-science call is the one we mean."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def test_oetf_values_and_clip():
    lin = np.array([[[0.0, 0.002, 0.5], [0.18, 1.0, 7.0]]])
    out = display(lin)
    assert out.dtype == np.float32 and out.shape == lin.shape
    np.testing.assert_allclose(out, srgb_oetf_by_hand(np.clip(lin, 0, 1)), atol=1e-6)
    assert out[0, 1, 2] == 1.0  # 7.0 saturates


def test_exposure_is_a_power_of_two_in_stops():
    lin = np.full((1, 1, 3), 0.1)
    np.testing.assert_allclose(display(lin, exposure=1.0), display(lin * 2.0), atol=1e-7)
    np.testing.assert_allclose(display(lin, exposure=-2.0), display(lin / 4.0), atol=1e-7)


def test_decode_inverts_encode_on_unit_interval():
    x = np.linspace(0.0, 1.0, 101).reshape(1, -1, 1).repeat(3, axis=2)
    np.testing.assert_allclose(decode_display(display(x)), x, atol=1e-6)


def test_uint8_rounding():
    d = np.array([[[0.0, 0.5, 1.0]]])
    assert to_uint8(d).tolist() == [[[0, 128, 255]]]
    assert display_u8(np.ones((2, 2, 3)) * 10).min() == 255


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 100.0, "two"])
def test_bad_exposure_named(bad):
    with pytest.raises(UserError, match="exposure"):
        check_exposure(bad)


def test_colormap_range_nan_and_errors():
    v = np.array([[0.0, 1.0, np.nan]])
    rgb = colormap_u8(v, vmin=0.0, vmax=1.0, cmap="gray")
    assert rgb.dtype == np.uint8 and rgb.shape == (1, 3, 3)
    assert rgb[0, 0].tolist() == [0, 0, 0] and rgb[0, 1].tolist() == [255, 255, 255]
    assert rgb[0, 2].tolist() == [0, 0, 0]  # NaN drawn black
    with pytest.raises(UserError, match="vmin"):
        colormap_u8(v, vmin=1.0, vmax=1.0)
    with pytest.raises(UserError, match=r"\(H, W\)"):
        colormap_u8(np.zeros((2, 2, 3)), vmin=0.0, vmax=1.0)


def test_text_states_the_transform():
    for word in ("2^exposure", "[0, 1]", "sRGB transfer function", "colour-science"):
        assert word in DISPLAY_TRANSFORM_TEXT


def test_display_refuses_non_finite_and_non_rgb():
    with pytest.raises(UserError, match="radiance: contains NaN or Inf"):
        display(np.array([[[0.1, np.nan, 0.2]]]))
    with pytest.raises(UserError, match=r"radiance: expected shape \(\.\.\., 3\)"):
        display(np.zeros((2, 2, 4)))
    assert display(np.array([[[-1.0, 0.0, 1.0]]])).tolist() == [[[0.0, 0.0, 1.0]]]


def test_the_luminance_weights_are_the_y_row_of_the_srgb_matrix_delta_e_uses():
    import colour

    from brdfkit.colour import REC709_LUMINANCE

    y_row = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ[1]
    np.testing.assert_allclose(REC709_LUMINANCE, y_row, rtol=0, atol=1e-12)
    assert sum(REC709_LUMINANCE) == pytest.approx(1.0, abs=1e-12)  # white has luminance 1


def test_reuse_displays_computes_each_array_once_and_shares_it_read_only():
    from brdfkit.display import reuse_displays

    a, b = np.full((2, 2, 3), 0.2), np.full((2, 2, 3), 0.2)
    assert display(a) is not display(a)  # no block: computed each time
    with reuse_displays():
        first = display(a)
        assert display(a) is first and not first.flags.writeable
        assert display(b) is not first and np.array_equal(display(b), first)  # another object: its own
        assert display(a, exposure=1.0) is not first  # another exposure
        with reuse_displays():  # nested: the same cache
            assert display(a) is first
    assert display(a) is not first and display(a).flags.writeable
