"""Phong (normalized and classic): closed forms on a θ sweep, albedo by quadrature, hard cases,
sampling (weights, pdf, chi²), float32 vs float64, the Mitsuba plugin, parameter checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _independent import albedo_at_normal_incidence
from brdfkit.brdf.hemisphere import direction
from brdfkit.validate import physics, sampling
from brdfkit.validate.mitsuba_calls import kernels_float32
from brdfkit.validate.plugin import plugin_vs_formula
from brdfkit.validate.tolerances import FULL, QUICK, TOLERANCES, chi2_level
from brdfkit.brdf import Phong, from_spec

MODEL = Phong
KD, KS = np.array([0.2, 0.3, 0.1]), np.array([0.5, 0.4, 0.7])
U_EDGE = 1.0 - 2.0**-24  # the largest float32 below 1


# --- closed forms -----------------------------------------------------------------------------

@pytest.mark.parametrize("theta_deg", [0, 5, 15, 30, 45, 60, 80, 89, 89.99])
@pytest.mark.parametrize("n", [0.0, 1.0, 20.0, 500.0])
def test_normalized_closed_form_on_a_theta_sweep(theta_deg, n):
    # v = n: the mirror direction of l makes the angle θ_l with v, so cos α = cos θ_l.
    t = math.radians(theta_deg)
    f = Phong(KD, KS, n).eval(l=direction(t, 0.7), v=[0.0, 0.0, 1.0])
    expected = KD / math.pi + KS * (n + 2) / (2 * math.pi) * math.cos(t) ** n
    np.testing.assert_allclose(f, expected, rtol=1e-12)


@pytest.mark.parametrize("theta_v_deg", [0, 20, 50, 85, 89.9])
@pytest.mark.parametrize("dphi_deg", [0, 40, 180])
def test_classic_times_cosine_is_the_lecture_value(theta_v_deg, dphi_deg):
    # l at 35°, azimuth apart by dphi: r·v = cosθ_l cosθ_v − sinθ_l sinθ_v cos(Δφ) (spherical law of cosines
    # for the mirror direction at azimuth φ_l + π).
    n = 7.0
    tl, tv, dphi = math.radians(35.0), math.radians(theta_v_deg), math.radians(dphi_deg)
    m = Phong(KD, KS, n, form="classic")
    f = m.eval(l=direction(tl, 0.0), v=direction(tv, dphi))
    r_dot_v = math.cos(tl) * math.cos(tv) - math.sin(tl) * math.sin(tv) * math.cos(dphi)
    lecture = KD * math.cos(tl) + KS * max(r_dot_v, 0.0) ** n
    np.testing.assert_allclose(f * math.cos(tl), lecture, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 1000.0, 1e4])
@pytest.mark.parametrize("form", ["normalized", "classic"])
def test_albedo_at_normal_incidence_by_quadrature(n, form):
    # Normalized: ∫(kd/π + ks(n+2)/(2π)cos^nθ)cosθ dω = kd + ks.  Classic: π·kd + 2π·ks/(n+1).
    m = Phong(KD, KS, n, form=form)
    measured = [albedo_at_normal_incidence(m, c) for c in range(3)]
    claimed = KD + KS if form == "normalized" else math.pi * KD + 2 * math.pi * KS / (n + 1)
    np.testing.assert_allclose(measured, claimed, rtol=1e-7)
    np.testing.assert_allclose(np.add(*m.lobe_albedos()), claimed, rtol=1e-12)


def test_normalized_albedo_is_largest_at_normal_incidence():
    m = Phong(0.0, 1.0, 10.0)
    a = [physics.directional_albedo(m, theta_v=math.radians(t), size=FULL)[0] for t in (0, 30, 60, 85, 89.9)]
    assert abs(a[0] - 1.0) < 1e-7  # ks exactly (the closed form above)
    assert all(x < y for x, y in zip(a[1:], a[:-1])), a


# --- hard cases -------------------------------------------------------------------------------

@pytest.mark.parametrize("theta_deg", [10, 30, 44.9, 60, 89])
def test_retro_reflection_l_equals_v(theta_deg):
    # l = v: the mirror direction of l is at angle 2θ from v, so cos α = cos 2θ (0 lobe past 45°).
    t, n = math.radians(theta_deg), 12.0
    d = direction(t, 1.1)
    f = Phong(KD, KS, n).eval(l=d, v=d)
    expected = KD / math.pi + KS * (n + 2) / (2 * math.pi) * max(math.cos(2 * t), 0.0) ** n
    np.testing.assert_allclose(f, expected, rtol=1e-10)


@pytest.mark.parametrize("theta_deg", [0, 30, 75, 89.9])
@pytest.mark.parametrize("n", [0.0, 1e4, 1e6])
def test_mirror_configuration_is_the_lobe_peak(theta_deg, n):
    # l = −v mirrored about n (the mirror direction): α = 0, so f is the peak kd/π + ks(n+2)/(2π).
    v = direction(math.radians(theta_deg), 0.4)
    l = np.array([-v[0], -v[1], v[2]])
    f = Phong(KD, KS, n).eval(l=l, v=v)
    np.testing.assert_allclose(f, KD / math.pi + KS * (n + 2) / (2 * math.pi), rtol=1e-9)


@pytest.mark.parametrize("n", [0.0, 1e4, 1e6])
@pytest.mark.parametrize("form", ["normalized", "classic"])
def test_huge_and_zero_exponents_with_negative_lobe_cosines(n, form):
    # r·v = −0.28 < 0 here (l, v both at 53° on the same side): the lobe must be exactly 0 in
    # float64 and in Dr.Jit, and pow must never see the negative base (no NaN).
    l, v = np.array([[0.8, 0.0, 0.6]]), np.array([[0.8, 0.0, 0.6]])
    assert np.dot([-l[0, 0], -l[0, 1], l[0, 2]], v[0]) < 0
    m = Phong(KD, KS, n, form=form)
    spec_only = Phong(0.0, KS, n, form=form)
    diffuse = KD if form == "classic" else KD / math.pi
    assert np.all(spec_only.eval(l=l, v=v) == 0.0)
    np.testing.assert_allclose(m.eval(l=l, v=v)[0], diffuse, rtol=1e-15)
    f_cos32, p32 = kernels_float32(m, l, v)
    assert np.all(np.isfinite(f_cos32)) and np.all(np.isfinite(p32))
    assert np.all(kernels_float32(spec_only, l, v)[0] == 0.0)
    np.testing.assert_allclose(f_cos32[0], diffuse * l[0, 2], rtol=1e-6)
    np.testing.assert_allclose(p32[0], m.pdf(l=l, v=v)[0], rtol=1e-5)


@pytest.mark.parametrize("cos_t", [0.0, 1e-7, 1e-4])
@pytest.mark.parametrize("form", ["normalized", "classic"])
@pytest.mark.parametrize("which", ["l", "v"])
def test_grazing_cosines_are_finite_and_take_the_right_limit(cos_t, form, which):
    n = 20.0
    g = np.array([math.sqrt(1 - cos_t**2), 0.0, cos_t])
    other = direction(math.radians(40.0), math.pi)
    l, v = (g, other) if which == "l" else (other, g)
    m = Phong(KD, KS, n, form=form)
    f, p = m.eval(l=l, v=v), m.pdf(l=l, v=v)
    assert np.all(np.isfinite(f)) and np.all(f >= 0) and np.isfinite(p) and p >= 0
    if cos_t == 0.0:
        assert np.all(f == 0) and p == 0
        return
    r_dot_v = np.dot([-l[0], -l[1], l[2]], v)
    spec = max(r_dot_v, 0.0) ** n
    if form == "normalized":
        expected = KD / math.pi + KS * (n + 2) / (2 * math.pi) * spec
    else:
        expected = KD + KS * spec / l[2]
    np.testing.assert_allclose(f, expected, rtol=1e-9)


# --- sampling ---------------------------------------------------------------------------------

@pytest.mark.parametrize("form", ["normalized", "classic"])
@pytest.mark.parametrize("n", [0.0, 30.0, 1e4, 1e6])
@pytest.mark.parametrize("theta_v_deg", [0.0, 45.0, 85.0])
def test_sampler_edges_and_weight_is_f_cos_over_pdf(form, n, theta_v_deg):
    m = Phong(KD, KS, n, form=form)
    v = direction(math.radians(theta_v_deg), 0.3)
    edges = np.array([[a, b] for a in (0.0, U_EDGE, m.p_diffuse, 0.5 * m.p_diffuse, 0.5 + 0.5 * m.p_diffuse)
                      for b in (0.0, U_EDGE, 0.5)])
    u = np.concatenate([edges, np.random.default_rng(1).random((2000, 2))])
    s = m.sample(v=v, u=u)
    assert np.all(np.isfinite(s.l)) and np.all(np.isfinite(s.weight)) and np.all(np.isfinite(s.pdf))
    np.testing.assert_allclose(np.linalg.norm(s.l, axis=-1), 1.0, rtol=1e-9)
    ok = s.pdf > 0
    assert np.all(s.l[ok, 2] > 0) and np.all(s.weight[~ok] == 0)
    # Recompute from the public eval and pdf.
    np.testing.assert_allclose(s.pdf[ok], m.pdf(l=s.l[ok], v=v), rtol=1e-12)
    expected_w = m.eval(l=s.l[ok], v=v) * (s.l[ok, 2] / s.pdf[ok])[:, None]
    np.testing.assert_allclose(s.weight[ok], expected_w, rtol=1e-12)


@pytest.mark.parametrize("n,theta_v_deg", [(0.0, 60.0), (30.0, 0.0), (1000.0, 85.0)])
def test_pdf_integrates_to_the_acceptance_rate(n, theta_v_deg):
    # Rejected samples (below the horizon) carry pdf 0: ∫_{H+} pdf = P(accept) — the density really is
    # the sampler's density, not merely normalised.
    r = sampling.pdf_integral(MODEL(KD, KS, n), theta_v=math.radians(theta_v_deg), size=QUICK)
    assert r.value <= TOLERANCES["pdf_integral"], r
    assert r.integral <= 1 + TOLERANCES["pdf_integral"], r


CHI2_CASES = [
    (Phong(KD, KS, 0.0), 30.0),
    (Phong(KD, KS, 30.0, form="classic"), 60.0),
    (Phong([0.1, 0.1, 0.1], [0.9, 0.6, 0.8], 1000.0), 85.0),
    (Phong(0.0, 1.0, 5.0), 89.0),
]
#: This module's χ² family: each test at the Šidák level of the family's 1 %.
CHI2_LEVEL = chi2_level(len(CHI2_CASES))


@pytest.mark.parametrize("model,theta_v_deg", CHI2_CASES, ids=["n0", "classic30", "n1000-85deg", "pure-spec-89deg"])
def test_chi2_sampler_matches_pdf_through_the_plugin(model, theta_v_deg):
    test = sampling.chi2_test(model, theta_v=math.radians(theta_v_deg), size=FULL)
    assert not test.fail, test.messages
    assert sampling.chi2_pvalue(test) >= CHI2_LEVEL, test.messages


# --- float32 (Dr.Jit) and the Mitsuba plugin ------------------------------------------------------

@pytest.mark.parametrize("form", ["normalized", "classic"])
@pytest.mark.parametrize("n", [1.0, 30.0, 1e4])
def test_float32_drjit_agrees_with_float64_where_well_conditioned(form, n):
    # The plugin's check, on exponents beyond the named cases; its pairs include mirror pairs and
    # retro-reflection.  At n = 1e4 nothing is well conditioned (one ulp of r·v moves cos^n by 1e-3),
    # and every value is held to the rounding its estimate allows instead.
    r = plugin_vs_formula(Phong(KD, KS, n, form=form), size=QUICK)
    assert r.value <= TOLERANCES["plugin_vs_formula"], r
    assert r.rounding_ratio <= TOLERANCES["float32_rounding"], r
    if n < 1e4:
        assert r.compared >= 0.3 * r.significant, r


# --- properties (hypothesis) --------------------------------------------------------------------

_angles = st.tuples(st.floats(0.0, 1.5707), st.floats(0.0, 2 * math.pi), st.floats(0.0, 1.5707),
                    st.floats(0.0, 2 * math.pi))
_colour = st.floats(0.0, 1.0)


@settings(max_examples=150, deadline=None)
@given(_angles, _colour, _colour, st.floats(0.0, 1e4))
def test_normalized_is_reciprocal_nonnegative_and_finite(a, kd, ks, n):
    l, v = direction(a[0], a[1]), direction(a[2], a[3])
    m = Phong(kd, ks, n)
    f, g = m.eval(l=l, v=v), m.eval(l=v, v=l)
    assert np.all(np.isfinite(f)) and np.all(f >= 0)
    np.testing.assert_allclose(f, g, rtol=1e-12, atol=1e-300)
    p = m.pdf(l=l, v=v)
    # The sampler covers f's support: wherever f > 0 the pdf is > 0 (both may underflow together).
    assert np.isfinite(p) and p >= 0 and (p > 0 or not np.any(f > 0))


# --- parameters -------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs,match", [
    ({"kd": -0.1}, r"kd: expected 3 numbers in \[0, 1\] \(or one, for grey\), got -0.1"),
    ({"ks": float("nan")}, r"ks: expected 3 numbers in \[0, 1\] \(or one, for grey\), got nan"),
    ({"ks": [0.1, 1.2, 0.3]}, r"ks: expected .* got \[0.1, 1.2, 0.3\]"),
    ({"exponent": -1}, r"exponent: expected a number ≥ 0, got -1"),
    ({"exponent": float("nan")}, r"exponent: expected a number ≥ 0, got nan"),
    ({"exponent": float("inf")}, r"exponent: expected a number ≥ 0, got inf"),
    ({"exponent": "shiny"}, r"exponent: expected a number ≥ 0, got 'shiny'"),
    ({"form": "approx"}, r"form: expected one of 'normalized', 'classic', got 'approx'"),
])
def test_bad_parameters_name_parameter_value_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Phong(**kwargs)


def test_spec_round_trip_flags_and_registry():
    m = Phong([0.1, 0.2, 0.3], 0.4, 17.5, form="classic")
    assert from_spec(m.to_spec()) == m and m.to_spec()["model"] == "phong"
    assert not m.physically_based and Phong().physically_based
    with pytest.raises(ValueError, match=r"scene.toml: m.exponent: expected a number ≥ 0, got -2"):
        from_spec({"model": "phong", "exponent": -2}, where="scene.toml: m")
