"""Blinn-Phong (normalized, approx, classic): closed forms, the exact normalisation and the approximation's
overshoot measured by quadrature, hard cases, sampling (weights, pdf, chi²), float32, plugin, parameters."""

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
from brdfkit.brdf import BlinnPhong, from_spec

MODEL = BlinnPhong
KD, KS = np.array([0.2, 0.3, 0.1]), np.array([0.5, 0.4, 0.7])
U_EDGE = 1.0 - 2.0**-24  # the largest float32 below 1
FORMS = ["normalized", "approx", "classic"]


def exact_norm(n):
    """(n+2)(n+4)/(8π(2^(−n/2)+n)), written out here independently of the module."""
    return (n + 2) * (n + 4) / (8 * math.pi * (2 ** (-n / 2) + n))


def norm_by_hand(form, n):
    """The specular factor each non-classic form documents, independently of the module."""
    return exact_norm(n) if form == "normalized" else (n + 8) / (8 * math.pi)


# --- closed forms -----------------------------------------------------------------------------

@pytest.mark.parametrize("theta_deg", [0, 5, 15, 30, 45, 60, 80, 89, 89.99])
@pytest.mark.parametrize("n", [0.0, 1.0, 20.0, 500.0])
@pytest.mark.parametrize("form", FORMS)
def test_closed_form_on_a_theta_sweep(theta_deg, n, form):
    # v = n: h bisects n and l, so n·h = cos(θ_l/2).
    t = math.radians(theta_deg)
    f = BlinnPhong(KD, KS, n, form=form).eval(l=direction(t, 2.1), v=[0.0, 0.0, 1.0])
    lobe = math.cos(t / 2) ** n
    if form == "classic":
        expected = KD + KS * lobe / math.cos(t)
    else:
        expected = KD / math.pi + KS * norm_by_hand(form, n) * lobe
    np.testing.assert_allclose(f, expected, rtol=1e-11)


@pytest.mark.parametrize("n", [0.0, 0.5, 1.0, 8.76, 100.0, 1e4])
def test_exact_normalisation_gives_albedo_ks_at_normal_incidence(n):
    # The derivation's claim, checked by adaptive quadrature of eval: ∫ f cosθ dω = kd + ks at v = n.
    m = BlinnPhong(KD, KS, n)
    measured = [albedo_at_normal_incidence(m, c) for c in range(3)]
    np.testing.assert_allclose(measured, KD + KS, rtol=1e-7)


@pytest.mark.parametrize("n", [0.0, 0.5, 2.0, 10.0, 50.0])
def test_exact_normalisation_albedo_never_exceeds_ks_at_other_views(n):
    m = BlinnPhong(0.0, 1.0, n)
    a = np.array([physics.directional_albedo(m, theta_v=math.radians(t), size=FULL)[0]
                  for t in (0, 20, 45, 70, 85, 89.9)])
    assert np.all(a <= TOLERANCES["albedo"]), a
    if n == 0:
        np.testing.assert_allclose(a, 1.0, rtol=1e-6)  # n = 0 is Lambert: albedo 1 at every view
    else:
        assert np.all(np.diff(a) < 0), a


# The approximation's overshoot over the exact factor, in percent, as the BlinnPhong docstring states it.
STATED_OVERSHOOT_PERCENT = {1.0: 2.43, 2.0: 4.17, 4.0: 6.25, 8.76: 7.52, 10.0: 7.48, 20.0: 6.07, 30.0: 4.78,
                            50.0: 3.28, 100.0: 1.81, 1000.0: 0.20}


@pytest.mark.parametrize("n", sorted(STATED_OVERSHOOT_PERCENT))
def test_approx_overshoot_measured_by_quadrature_matches_the_docstring(n):
    approx = albedo_at_normal_incidence(BlinnPhong(0.0, 1.0, n, form="approx"))
    exact = albedo_at_normal_incidence(BlinnPhong(0.0, 1.0, n))
    assert abs(exact - 1.0) < 1e-8
    overshoot = 100.0 * (approx / exact - 1.0)
    assert abs(overshoot - STATED_OVERSHOOT_PERCENT[n]) < 0.006, overshoot


def test_approx_overshoot_peaks_near_n_8_76_at_albedo_1_0752():
    measured = {n: albedo_at_normal_incidence(BlinnPhong(0.0, 1.0, n, form="approx")) for n in (8.0, 8.76, 9.5)}
    assert measured[8.76] > measured[8.0] and measured[8.76] > measured[9.5]
    assert abs(measured[8.76] - 1.0752) < 1e-4
    assert not BlinnPhong(form="approx").physically_based


@pytest.mark.parametrize("n", [0.0, 1.0, 30.0, 1e4])
def test_classic_albedo_at_normal_incidence(n):
    # ∫ (π-free) kd cosθ dω = π kd; ∫ cos^n(θ/2) dω = 8π(1 − 2^(−(n+2)/2))/(n+2).
    m = BlinnPhong(KD, KS, n, form="classic")
    claimed = math.pi * KD + KS * 8 * math.pi * (1 - 2 ** (-(n + 2) / 2)) / (n + 2)
    np.testing.assert_allclose([albedo_at_normal_incidence(m, c) for c in range(3)], claimed, rtol=1e-7)
    np.testing.assert_allclose(np.add(*m.lobe_albedos()), claimed, rtol=1e-12)


# --- hard cases -------------------------------------------------------------------------------

@pytest.mark.parametrize("theta_deg", [0, 30, 60, 89])
@pytest.mark.parametrize("form", FORMS)
def test_retro_reflection_l_equals_v(theta_deg, form):
    # l = v: h = v, so n·h = cosθ.
    t, n = math.radians(theta_deg), 12.0
    d = direction(t, 1.1)
    m = BlinnPhong(KD, KS, n, form=form)
    f = m.eval(l=d, v=d)
    lobe = math.cos(t) ** n
    if form == "classic":
        expected = KD + KS * lobe / math.cos(t)
    else:
        expected = KD / math.pi + KS * norm_by_hand(form, n) * lobe
    np.testing.assert_allclose(f, expected, rtol=1e-10)


@pytest.mark.parametrize("theta_deg", [0, 30, 75, 89.9])
@pytest.mark.parametrize("n", [0.0, 1e4, 1e6])
def test_mirror_configuration_is_the_lobe_peak(theta_deg, n):
    # l = −v mirrored about n: h = n, so f = kd/π + ks·N(n).
    v = direction(math.radians(theta_deg), 0.4)
    l = np.array([-v[0], -v[1], v[2]])
    np.testing.assert_allclose(BlinnPhong(KD, KS, n).eval(l=l, v=v), KD / math.pi + KS * exact_norm(n), rtol=1e-9)


@pytest.mark.parametrize("n", [0.0, 1e4, 1e6])
@pytest.mark.parametrize("form", FORMS)
def test_huge_and_zero_exponents_are_finite_in_float64_and_drjit(n, form):
    # n·h > 0 for every pair above the horizon, so negative cosines only reach pow from below the
    # horizon and from h of l = −v; both must give exactly 0, never NaN, on both paths.
    l = np.array([[0.8, 0.0, 0.6], [0.0, 0.0, -1.0], [0.6, 0.0, -0.8], [-0.6, 0.0, 0.8], [0.28, 0.96, 0.0]])
    v = np.array([[0.8, 0.0, 0.6], [0.0, 0.0, 1.0], [-0.6, 0.0, 0.8], [0.6, 0.0, -0.8], [-0.28, -0.96, 0.0]])
    m = BlinnPhong(KD, KS, n, form=form)
    f_cos64, p64 = m.eval(l=l, v=v) * np.maximum(l[:, 2:], 0.0), m.pdf(l=l, v=v)
    f_cos32, p32 = kernels_float32(m, l, v)
    for f, p in ((f_cos64, p64), (f_cos32, p32)):
        assert np.all(np.isfinite(f)) and np.all(np.isfinite(p))
        assert np.all(f[1:] == 0) and np.all(p[1:] == 0)
    # l = v at 53°: n·h = 0.6, well conditioned for n ≤ 1.
    np.testing.assert_allclose(f_cos32[0], f_cos64[0], rtol=1e-5)
    assert f_cos64[0, 0] > 0


@pytest.mark.parametrize("cos_t", [0.0, 1e-7, 1e-4])
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("which", ["l", "v"])
def test_grazing_cosines_are_finite_and_take_the_right_limit(cos_t, form, which):
    n = 20.0
    g = np.array([math.sqrt(1 - cos_t**2), 0.0, cos_t])
    other = direction(math.radians(40.0), math.pi)
    l, v = (g, other) if which == "l" else (other, g)
    m = BlinnPhong(KD, KS, n, form=form)
    f, p = m.eval(l=l, v=v), m.pdf(l=l, v=v)
    assert np.all(np.isfinite(f)) and np.all(f >= 0) and np.isfinite(p) and p >= 0
    if cos_t == 0.0:
        assert np.all(f == 0) and p == 0
        return
    h = (l + v) / np.linalg.norm(l + v)
    if form == "classic":
        expected = KD + KS * h[2] ** n / l[2]
    else:
        expected = KD / math.pi + KS * norm_by_hand(form, n) * h[2] ** n
    np.testing.assert_allclose(f, expected, rtol=1e-9)


# --- sampling ---------------------------------------------------------------------------------

@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("n", [0.0, 30.0, 1e4, 1e6])
@pytest.mark.parametrize("theta_v_deg", [0.0, 45.0, 85.0])
def test_sampler_edges_and_weight_is_f_cos_over_pdf(form, n, theta_v_deg):
    m = BlinnPhong(KD, KS, n, form=form)
    v = direction(math.radians(theta_v_deg), 0.3)
    edges = np.array([[a, b] for a in (0.0, U_EDGE, m.p_diffuse, 0.5 * m.p_diffuse, 0.5 + 0.5 * m.p_diffuse)
                      for b in (0.0, U_EDGE, 0.5)])
    u = np.concatenate([edges, np.random.default_rng(1).random((2000, 2))])
    s = m.sample(v=v, u=u)
    assert np.all(np.isfinite(s.l)) and np.all(np.isfinite(s.weight)) and np.all(np.isfinite(s.pdf))
    np.testing.assert_allclose(np.linalg.norm(s.l, axis=-1), 1.0, rtol=1e-9)
    ok = s.pdf > 0
    assert np.all(s.l[ok, 2] > 0) and np.all(s.weight[~ok] == 0)
    np.testing.assert_allclose(s.pdf[ok], m.pdf(l=s.l[ok], v=v), rtol=1e-12)
    expected_w = m.eval(l=s.l[ok], v=v) * (s.l[ok, 2] / s.pdf[ok])[:, None]
    np.testing.assert_allclose(s.weight[ok], expected_w, rtol=1e-12)


def test_half_vector_sample_at_u_zero_is_the_mirror_direction():
    # u_s = 0 gives h = n exactly, so l = reflect(v, n), the mirror direction of v.
    m = BlinnPhong(0.0, 1.0, 50.0)
    v = direction(math.radians(60.0), 0.5)
    s = m.sample(v=v, u=[0.0, 0.3])
    np.testing.assert_allclose(s.l, [-v[0], -v[1], v[2]], atol=1e-15)
    np.testing.assert_allclose(s.pdf, (51 / (2 * math.pi)) / (4 * v[2]), rtol=1e-12)


@pytest.mark.parametrize("n,theta_v_deg", [(0.0, 60.0), (30.0, 0.0), (1000.0, 85.0)])
def test_pdf_integrates_to_the_acceptance_rate(n, theta_v_deg):
    # Rejected samples (below the horizon) carry pdf 0: ∫_{H+} pdf = P(accept) — the density really is
    # the sampler's density, not merely normalised.
    r = sampling.pdf_integral(MODEL(KD, KS, n), theta_v=math.radians(theta_v_deg), size=QUICK)
    assert r.value <= TOLERANCES["pdf_integral"], r
    assert r.integral <= 1 + TOLERANCES["pdf_integral"], r


CHI2_CASES = [
    (BlinnPhong(KD, KS, 0.0), 30.0),
    (BlinnPhong(KD, KS, 30.0, form="classic"), 60.0),
    (BlinnPhong(KD, KS, 30.0, form="approx"), 20.0),
    (BlinnPhong([0.1, 0.1, 0.1], [0.9, 0.6, 0.8], 1000.0), 85.0),
    (BlinnPhong(0.0, 1.0, 5.0), 89.0),
]
#: This module's χ² family: each test at the Šidák level of the family's 1 %.
CHI2_LEVEL = chi2_level(len(CHI2_CASES))


@pytest.mark.parametrize("model,theta_v_deg", CHI2_CASES,
                         ids=["n0", "classic30", "approx30", "n1000-85deg", "pure-spec-89deg"])
def test_chi2_sampler_matches_pdf_through_the_plugin(model, theta_v_deg):
    test = sampling.chi2_test(model, theta_v=math.radians(theta_v_deg), size=FULL)
    assert not test.fail, test.messages
    assert sampling.chi2_pvalue(test) >= CHI2_LEVEL, test.messages


# --- float32 (Dr.Jit) and the Mitsuba plugin ------------------------------------------------------

@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("n", [1.0, 30.0, 1e4])
def test_float32_drjit_agrees_with_float64_where_well_conditioned(form, n):
    # The plugin's check, on exponents beyond the named cases; its pairs include mirror pairs
    # (h = n, the lobe's peak) and retro-reflection.  At n = 1e4 nothing is well conditioned (one
    # ulp of n·h moves cos^n by 1e-3): every value is held to the rounding its estimate allows.
    r = plugin_vs_formula(BlinnPhong(KD, KS, n, form=form), size=QUICK)
    assert r.value <= TOLERANCES["plugin_vs_formula"], r
    assert r.rounding_ratio <= TOLERANCES["float32_rounding"], r
    if n < 1e4:
        assert r.compared >= 0.3 * r.significant, r


# --- properties (hypothesis) --------------------------------------------------------------------

_angles = st.tuples(st.floats(0.0, 1.5707), st.floats(0.0, 2 * math.pi), st.floats(0.0, 1.5707),
                    st.floats(0.0, 2 * math.pi))
_colour = st.floats(0.0, 1.0)


@settings(max_examples=150, deadline=None)
@given(_angles, _colour, _colour, st.floats(0.0, 1e4), st.sampled_from(["normalized", "approx"]))
def test_normalized_forms_are_reciprocal_nonnegative_and_finite(a, kd, ks, n, form):
    l, v = direction(a[0], a[1]), direction(a[2], a[3])
    m = BlinnPhong(kd, ks, n, form=form)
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
    ({"exponent": -0.5}, r"exponent: expected a number ≥ 0, got -0.5"),
    ({"exponent": None}, r"exponent: expected a number ≥ 0, got nothing"),
    ({"form": "exact"}, r"form: expected one of 'normalized', 'approx', 'classic', got 'exact'"),
])
def test_bad_parameters_name_parameter_value_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BlinnPhong(**kwargs)


def test_spec_round_trip_flags_and_registry():
    for form in FORMS:
        m = BlinnPhong([0.1, 0.2, 0.3], 0.4, 17.5, form=form)
        assert from_spec(m.to_spec()) == m and m.to_spec()["model"] == "blinn-phong"
        assert m.physically_based == (form == "normalized")
