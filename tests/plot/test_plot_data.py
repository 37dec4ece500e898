"""The numbers behind the plots: each is checked against ``model.eval`` or a closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import BlinnPhong, Lambert, Microfacet, Phong
from brdfkit.brdf.ops import NP
from brdfkit.errors import UserError
from brdfkit.plot import data as D

ALBEDO = (0.8, 0.5, 0.2)

#: One model of each family, at parameters where their lobes have a clear peak.
MODELS = [
    Lambert(ALBEDO),
    Phong(kd=0.2, ks=0.6, exponent=40.0),
    BlinnPhong(kd=0.1, ks=0.7, exponent=60.0, form="approx"),
    Microfacet(distribution="ggx", alpha=0.3),
    Microfacet(distribution="beckmann", alpha=0.2, kd=0.3),
]
IDS = ["lambert", "phong", "blinn-phong", "ggx", "beckmann"]


def _dir(theta: np.ndarray | float) -> np.ndarray:
    """A unit vector in the x–z plane at the signed angle ``theta`` (radians) from +z."""
    theta = np.asarray(theta, dtype=np.float64)
    return np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=-1)


def _rec709_luminance_by_hand() -> np.ndarray:
    """The Y row of the RGB → XYZ matrix, derived from the BT.709 primaries and the D65 white point."""
    primaries = [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)]  # R, G, B (x, y)
    white = (0.3127, 0.3290)

    def xyz(x, y):
        return np.array([x / y, 1.0, (1.0 - x - y) / y])

    m = np.stack([xyz(*p) for p in primaries], axis=1)
    scale = np.linalg.solve(m, xyz(*white))  # each primary's Y so that R = G = B = 1 is the white
    return m[1] * scale


#: The standard publishes the weights to four decimals (0.2126, 0.7152, 0.0722): half a unit of the last.
PUBLISHED_PRECISION = 5e-5


def test_luminance_weights_are_rec709s_from_its_primaries():
    by_hand = _rec709_luminance_by_hand()
    assert by_hand == pytest.approx([0.2126, 0.7152, 0.0722], abs=PUBLISHED_PRECISION)  # the derivation itself
    basis = np.eye(3)
    assert D.channel_values(basis, "luminance") == pytest.approx(by_hand, abs=PUBLISHED_PRECISION)
    assert [NP.luminance(c) for c in basis] == pytest.approx(by_hand, abs=PUBLISHED_PRECISION)
    assert D.REC709_WEIGHTS.sum() == pytest.approx(1.0, abs=1e-12)  # white has luminance 1
    # ... applied linearly to any colour, and the other channels are the colour's own.
    colours = np.random.default_rng(1).random((20, 3))
    assert D.channel_values(colours, "luminance") == pytest.approx(colours @ D.channel_values(basis, "luminance"),
                                                                   rel=1e-14)
    assert D.channel_values(colours, "g") == pytest.approx(colours[:, 1])


@pytest.mark.parametrize("channel", ["Q", "", "rgb"])
def test_bad_channel_names_the_choices(channel):
    with pytest.raises(UserError, match=r"channel: expected one of luminance, R, G, B, got"):
        D.check_channel(channel)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.parametrize("cos", [False, True])
def test_polar_slice_is_eval_in_the_plane(model, cos):
    s = D.polar_slice_data(model, theta_view_deg=30.0, cos=cos, channel="R", n=73)
    v = _dir(-math.radians(30.0))
    expected = model.eval(l=_dir(s.theta), v=v)[:, 0] * (np.cos(s.theta) if cos else 1.0)
    assert s.values == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert s.v == pytest.approx(v)
    assert np.degrees(s.theta[[0, -1]]) == pytest.approx([-D.MAX_THETA_DEG, D.MAX_THETA_DEG])


def test_lambert_polar_slice_is_a_circle_of_radius_albedo_over_pi():
    for channel, rho in zip("RGB", ALBEDO):
        s = D.polar_slice_data(Lambert(ALBEDO), theta_view_deg=60.0, channel=channel)
        assert s.values == pytest.approx(np.full_like(s.values, rho / math.pi), rel=1e-14)
    s = D.polar_slice_data(Lambert(ALBEDO), theta_view_deg=60.0, channel="luminance", cos=True)
    assert s.values == pytest.approx(NP.luminance(ALBEDO) / math.pi * np.cos(s.theta), rel=1e-12)


@pytest.mark.parametrize("model", MODELS[1:3], ids=IDS[1:3])
def test_specular_peak_is_at_the_mirror_direction(model):
    # v sits at -θ_in, so the mirror direction (the peak of these lobes at moderate θ) is +θ_in.
    # (Microfacet lobes peak off-specular, toward grazing, so they are not used here.)
    s = D.polar_slice_data(model, theta_view_deg=35.0, n=1431)  # 0.125° steps
    assert math.degrees(s.theta[np.argmax(s.values)]) == pytest.approx(35.0, abs=0.7)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_lobe_3d_radius_is_eval_and_points_lie_on_it(model):
    lb = D.lobe_3d_data(model, theta_view_deg=50.0, channel="luminance", n_theta=7, n_phi=13)
    assert np.linalg.norm(lb.omega, axis=-1) == pytest.approx(np.ones(lb.omega.shape[:-1]))
    assert lb.omega[..., 2].min() >= 0.0
    expected = D.channel_values(model.eval(l=lb.omega, v=_dir(-math.radians(50.0))), "luminance")
    assert lb.radius == pytest.approx(expected, rel=1e-12)
    assert np.linalg.norm(lb.points(), axis=-1) == pytest.approx(np.abs(lb.radius), rel=1e-12)


def test_lambert_lobe_is_a_hemisphere_of_radius_albedo_over_pi():
    lb = D.lobe_3d_data(Lambert(ALBEDO), channel="B", n_theta=9, n_phi=17)
    assert np.linalg.norm(lb.points(), axis=-1) == pytest.approx(np.full(lb.radius.shape, 0.2 / math.pi))


def test_half_diff_directions_have_the_requested_angles():
    rng = np.random.default_rng(2)
    th, td = rng.uniform(0.0, 0.5 * math.pi, (2, 200))
    for phi_d in (0.0, 1.0, 0.5 * math.pi):
        l, v = D.half_diff_directions(th, td, phi_d)
        assert np.linalg.norm(l, axis=-1) == pytest.approx(np.ones(200))
        assert np.linalg.norm(v, axis=-1) == pytest.approx(np.ones(200))
        h = NP.normalize(l + v)
        assert np.arccos(np.clip(h[:, 2], -1, 1)) == pytest.approx(th, abs=1e-9)
        assert np.arccos(np.clip(NP.dot(l, h), -1, 1)) == pytest.approx(td, abs=1e-9)
        assert h[:, 1] == pytest.approx(np.zeros(200), abs=1e-12)  # φh = 0
    # At φd = 90° both directions stay above the horizon, as Burley's slices rely on.
    l, v = D.half_diff_directions(th, td, 0.5 * math.pi)
    assert l[:, 2].min() > 0 and v[:, 2].min() > 0


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_half_diff_slice_is_eval_at_its_directions(model):
    s = D.half_diff_slice_data(model, channel="G", n=12)
    assert s.values.shape == (12, 12)
    assert s.values == pytest.approx(model.eval(l=s.l, v=s.v)[..., 1], rel=1e-12)
    # Rows are θd, columns θh: check one pixel's directions against the formula directly.
    i, j = 3, 8
    l, v = D.half_diff_directions(np.radians(s.theta_h_deg[j]), np.radians(s.theta_d_deg[i]), math.pi / 2)
    assert s.l[i, j] == pytest.approx(l) and s.v[i, j] == pytest.approx(v)


def test_lambert_half_diff_slice_is_flat():
    s = D.half_diff_slice_data(Lambert(ALBEDO), channel="R", n=10)
    assert s.values == pytest.approx(np.full((10, 10), 0.8 / math.pi), rel=1e-14)


#: The accuracy the hemisphere toolbox states for its albedo quadrature (brdfkit.brdf.hemisphere,
#: ALBEDO_NODES: 3e-7 relative).
QUADRATURE_ACCURACY = 1e-6


def test_lambert_albedo_curve_is_flat_at_the_albedo():
    c = D.albedo_curve_data(Lambert(ALBEDO), channel="R", theta_deg=[0, 30, 60, 89])
    assert c.albedo == pytest.approx(np.full(4, ALBEDO[0]), rel=QUADRATURE_ACCURACY)
    assert c.theta_deg == pytest.approx([0, 30, 60, 89])


def test_default_albedo_angles_cover_the_hemisphere_short_of_grazing():
    c = D.albedo_curve_data(Lambert(0.5), channel="R")
    assert c.theta_deg[0] == 0.0 and c.theta_deg[-1] == 89.0 and np.all(np.diff(c.theta_deg) > 0)


@pytest.mark.parametrize("channel,ks", [("R", 0.9), ("G", 0.6), ("B", 0.3)])
def test_albedo_of_normalized_phong_at_normal_incidence_is_ks(channel, ks):
    # (n+2)/(2π) ∫ cos^(n+1) θ dω = 1, so with kd = 0 the albedo at θ_v = 0 is ks exactly.
    m = Phong(kd=0.0, ks=(0.9, 0.6, 0.3), exponent=20.0)
    assert D.albedo_curve_data(m, channel=channel, theta_deg=[0.0]).albedo == pytest.approx([ks], rel=1e-10)


#: Samples of the Monte Carlo cross-check, and how many of its standard errors the two may differ by.
MC_SAMPLES, MC_SIGMAS = 200_000, 5.0


@pytest.mark.parametrize("model", [MODELS[1], MODELS[3], MODELS[4]], ids=[IDS[1], IDS[3], IDS[4]])
def test_albedo_curve_agrees_with_an_importance_sampled_estimate(model):
    # An independent estimator of the same integral: the mean sample weight f·cosθ/pdf of the model's
    # own sampler, against the curve's quadrature, within a few of the estimate's standard errors.
    thetas = [10.0, 60.0]
    curve = D.albedo_curve_data(model, channel="R", theta_deg=thetas)
    rng = np.random.default_rng(4)
    for theta, albedo in zip(thetas, curve.albedo):
        v = np.broadcast_to(_dir(math.radians(theta)), (MC_SAMPLES, 3))
        w = model.sample(v=v, u=rng.random((MC_SAMPLES, 3))).weight[:, 0]
        sigma = w.std() / math.sqrt(MC_SAMPLES)
        assert abs(w.mean() - albedo) <= MC_SIGMAS * sigma + 1e-12, (theta, w.mean(), albedo, sigma)


def test_albedo_rejects_bad_angles():
    with pytest.raises(UserError, match=r"theta_deg: expected a number in \[0, 89.5\], got 95"):
        D.albedo_curve_data(Lambert(0.5), theta_deg=[0, 95])
    with pytest.raises(UserError, match=r"theta_deg: expected a non-empty list of angles"):
        D.albedo_curve_data(Lambert(0.5), theta_deg=[])


def test_view_direction_rejects_grazing_and_negative_angles():
    for bad in (-1.0, 90.0, float("nan"), "x"):
        with pytest.raises(UserError, match=r"theta_view_deg: expected a number in \[0, 89.5\]"):
            D.view_direction(bad)


def test_lambert_lit_sphere_is_albedo_times_cosine():
    sphere = D.lit_sphere_data(Lambert(ALBEDO), light_theta_deg=40.0, light_phi_deg=120.0, size=33)
    assert sphere.radiance.shape == (33, 33, 3) and sphere.radiance.dtype == np.float32
    c = (np.arange(33) + 0.5) / 33 * 2 - 1
    x, y = np.meshgrid(c, -c)
    inside = x * x + y * y < 1
    assert np.array_equal(sphere.mask, inside)
    n = np.stack([x, y, np.sqrt(np.clip(1 - x * x - y * y, 0, None))], axis=-1)
    light = sphere.light
    assert light == pytest.approx([math.sin(math.radians(40)) * math.cos(math.radians(120)),
                                   math.sin(math.radians(40)) * math.sin(math.radians(120)),
                                   math.cos(math.radians(40))])
    # L = (ρ/π)·E·cosθ with E = π W/m²: ρ·cosθ.
    expected = np.asarray(ALBEDO) * np.clip(n @ light, 0, None)[..., None] * inside[..., None]
    assert sphere.radiance == pytest.approx(expected, abs=1e-6)


def test_blinn_phong_highlight_on_the_sphere_is_where_the_normal_is_the_half_vector():
    # With only a sharp n·h lobe, the brightest point has n = h = normalize(L + V): this checks
    # the world → shading-frame conversion of both directions.
    size = 81
    sphere = D.lit_sphere_data(BlinnPhong(kd=0.0, ks=1.0, exponent=400.0), light_theta_deg=60.0,
                               light_phi_deg=30.0, size=size)
    lum = D.channel_values(sphere.radiance, "luminance")
    i, j = np.unravel_index(np.argmax(lum), lum.shape)
    c = (np.arange(size) + 0.5) / size * 2 - 1
    h = NP.normalize(sphere.light + np.array([0.0, 0.0, 1.0]))
    assert (c[j], -c[i]) == pytest.approx((h[0], h[1]), abs=1.5 * 2 / size)
