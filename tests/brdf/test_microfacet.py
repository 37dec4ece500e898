"""Microfacet distributions and the Microfacet BRDF: identities, hard cases, sampler ⇔ pdf, float32, specs.

Agreement with Mitsuba's roughconductor lives in test_microfacet_vs_mitsuba.py.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scipy import special

from brdfkit.brdf import from_spec
from brdfkit.colour import REC709_LUMINANCE
from brdfkit.brdf.fresnel import Conductor, Dielectric, One, Schlick
from brdfkit.brdf.hemisphere import mirror, square_to_cosine_hemisphere
from brdfkit.brdf.microfacet import ALPHA_MIN, GGX, Beckmann, Microfacet
from brdfkit.brdf.ops import NP
from brdfkit.validate.builtin import visible_normal_integral, weak_furnace_error
from brdfkit.validate.plugin import plugin_vs_formula
from brdfkit.validate.tolerances import QUICK, TOLERANCES

ALUMINIUM = Conductor([1.657, 0.880, 0.521], [9.224, 6.270, 4.837])
DISTS = {"ggx": lambda a: GGX(a), "beckmann": lambda a: Beckmann(a),
         "beckmann-rational": lambda a: Beckmann(a, smith="walter-rational")}


#: Kernels called directly on numpy values may pass through inf on the way to a right answer
#: (e.g. a² overflowing in Beckmann's Λ at tanθ ~ 1e-156); the public wrappers silence that, and so do we.
def kernel_errstate():
    return np.errstate(over="ignore", divide="ignore", invalid="ignore")


def _dir(theta, phi=0.0):
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def _dir_cos(cos_t, phi=0.0):
    s = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    return np.array([s * math.cos(phi), s * math.sin(phi), cos_t])


# --- each term in closed form, as a function of angles, written here independently of the module --------

def D_by_hand(name: str, a: float, cos_m):
    """D(θm): GGX 1/(π a² cos⁴θ (1 + tan²θ/a²)²), Beckmann exp(−tan²θ/a²)/(π a² cos⁴θ)."""
    c2 = np.asarray(cos_m, dtype=np.float64) ** 2
    t2 = (1.0 - c2) / c2
    if name == "ggx":
        return 1.0 / (math.pi * a * a * c2 * c2 * (1.0 + t2 / (a * a)) ** 2)
    return np.exp(-t2 / (a * a)) / (math.pi * a * a * c2 * c2)


def Lambda_by_hand(name: str, a: float, cos_w):
    """Λ(θ): GGX (√(1 + a² tan²θ) − 1)/2; Beckmann with x = 1/(a tanθ) exactly
    (erf(x) − 1)/2 + e^(−x²)/(2x√π), or as Walter's rational G1 fit (Λ = 1/G1 − 1)."""
    c = np.asarray(cos_w, dtype=np.float64)
    tan = np.sqrt(1.0 - c * c) / c
    if name == "ggx":
        return (np.sqrt(1.0 + a * a * tan * tan) - 1.0) / 2.0
    x = 1.0 / (a * tan)
    if name == "beckmann":
        return (special.erf(x) - 1.0) / 2.0 + np.exp(-x * x) / (2.0 * x * math.sqrt(math.pi))
    g1 = np.where(x < 1.6, (3.535 * x + 2.181 * x * x) / (1.0 + 2.276 * x + 2.577 * x * x), 1.0)
    return 1.0 / g1 - 1.0


ALPHAS_FURNACE = [0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0]
THETAS_FURNACE = [0, 15, 30, 45, 60, 70, 80, 85, 88, 89]


#: With the exact Λ the weak white furnace identity is exact: what is left is quadrature round-off.
QUADRATURE_ROUND_OFF = 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("cls", [GGX, Beckmann], ids=["ggx", "beckmann"])
def test_weak_white_furnace_holds_for_exact_smith(cls):
    # Heitz 2014: ∫ G1(v, m) max(0, v·m) D(m) dm / cosθv = 1 for every v — the check `brdfkit validate`
    # runs, here on a finer grid of alphas and views.
    worst = weak_furnace_error(cls, alphas=ALPHAS_FURNACE, thetas_deg=THETAS_FURNACE)
    assert worst <= TOLERANCES["weak_furnace"]
    assert worst <= QUADRATURE_ROUND_OFF, worst


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [ALPHA_MIN * 10, 1.0, 1.5])
def test_distribution_is_normalised_including_hard_alphas(name, alpha):
    dist = DISTS[name](alpha)
    total = visible_normal_integral(dist, 0.0, integrand=lambda v, m: dist.D(NP, m) * m[..., 2])
    assert abs(total - 1.0) < 1e-8
    # α = 1.5 is past the usual range: the visible-normal identity still holds.
    assert abs(visible_normal_integral(dist, math.radians(75)) - 1.0) < 1e-8


def test_walter_rational_smith_is_mitsubas_approximation_and_measured_against_exact():
    # The rational G1 (Mitsuba's smith_g1 for Beckmann) is documented as < 0.35 % from the exact one.
    theta = np.radians(np.linspace(0.5, 89.9, 2000))
    w = np.stack([np.sin(theta), 0 * theta, np.cos(theta)], -1)
    m = np.array([0.0, 0.0, 1.0])
    worst_g1 = 0.0
    for a in (0.01, 0.1, 0.5, 1.0):
        g_exact = Beckmann(a).G1(NP, w, m)
        g_rat = Beckmann(a, smith="walter-rational").G1(NP, w, m)
        worst_g1 = max(worst_g1, float(np.max(np.abs(g_rat / g_exact - 1))))
    assert 1e-4 < worst_g1 < 0.0035, worst_g1
    # ... and so it breaks the weak white furnace identity by more than the 1e-3 the issue allows: the
    # check has the power to see it.
    worst_wf = weak_furnace_error(Beckmann, smith="walter-rational", alphas=(0.05, 0.2, 1.0),
                                  thetas_deg=(0, 60, 85, 89))
    assert TOLERANCES["weak_furnace"] < worst_wf < 0.0035 + 1e-4, worst_wf


@pytest.mark.parametrize("name", ["ggx", "beckmann", "beckmann-rational"])
def test_pdf_visible_and_height_correlated_g_equal_their_closed_forms(name):
    # Visible normals: G1(w, m) max(0, w·m) D(m) / cosθw with G1 = χ⁺(w·m)/(1 + Λ(w)); height-correlated
    # masking: 1/(1 + Λ(w) + Λ(wo)) where both see m — each from the angle formulas above.
    rng = np.random.default_rng(1)
    a = 0.3
    dist = DISTS[name](a)
    w, wo, m = (_unit(rng.normal(size=(500, 3))) for _ in range(3))
    w[:, 2], wo[:, 2], m[:, 2] = np.abs(w[:, 2]), np.abs(wo[:, 2]), np.abs(m[:, 2])
    kind = "beckmann-rational" if name == "beckmann-rational" else name
    lam_w, lam_o = Lambda_by_hand(kind, a, w[:, 2]), Lambda_by_hand(kind, a, wo[:, 2])
    wm, om = np.sum(w * m, -1), np.sum(wo * m, -1)
    pdf_visible = np.where(wm > 0, 1.0 / (1.0 + lam_w), 0.0) * np.maximum(wm, 0.0) * D_by_hand(
        name.split("-")[0], a, m[:, 2]) / w[:, 2]
    g_height = np.where((wm > 0) & (om > 0), 1.0 / (1.0 + lam_w + lam_o), 0.0)
    assert (pdf_visible > 0).mean() > 0.3 and (g_height > 0).mean() > 0.1  # both branches are exercised
    terms = dist.eval_terms(w=w, m=m, wo=wo, masking="height-correlated")
    np.testing.assert_allclose(terms["pdf_visible"], pdf_visible, rtol=1e-10)
    np.testing.assert_allclose(dist.pdf_visible(NP, w, m), pdf_visible, rtol=1e-10)
    np.testing.assert_allclose(terms["G"], g_height, rtol=1e-10)


def _unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def test_closed_forms_of_each_term():
    a = 0.3
    for theta in np.radians([0.0, 10, 40, 70, 89]):
        m, w = _dir(theta / 2, 0.7), _dir(theta, 2.0)
        cm, tm2 = math.cos(theta / 2), math.tan(theta / 2) ** 2
        tw = math.tan(theta)
        ggx, beck = GGX(a), Beckmann(a)
        assert ggx.D(NP, m) == pytest.approx(1 / (math.pi * a * a * cm**4 * (1 + tm2 / a**2) ** 2), rel=1e-12)
        assert beck.D(NP, m) == pytest.approx(math.exp(-tm2 / a**2) / (math.pi * a * a * cm**4), rel=1e-12)
        assert ggx.Lambda(NP, w) == pytest.approx((math.sqrt(1 + a * a * tw * tw) - 1) / 2, rel=1e-10, abs=1e-300)
        if theta > 0:
            x = 1 / (a * tw)
            lam = (math.erf(x) - 1) / 2 + math.exp(-x * x) / (2 * x * math.sqrt(math.pi))
            assert beck.Lambda(NP, w) == pytest.approx(lam, rel=1e-9, abs=1e-15)
    # On the horizon Λ is infinite and G1 is 0; at the normal Λ = 0 and G1 = 1.
    for d in (GGX(a), Beckmann(a)):
        assert d.Lambda(NP, np.array([1.0, 0, 0])) == math.inf
        assert d.G1(NP, np.array([1.0, 0, 0]), np.array([0, 0, 1.0])) == 0.0
        assert d.G1(NP, np.array([0, 0, 1.0]), np.array([0, 0, 1.0])) == 1.0


@settings(max_examples=200, deadline=None)
@given(t1=st.floats(0, 89.99), p1=st.floats(0, 360), t2=st.floats(0, 89.99), p2=st.floats(0, 360),
       alpha=st.floats(1e-4, 1.5), name=st.sampled_from(list(DISTS)))
def test_height_correlated_masking_is_at_least_separable_and_both_in_unit_interval(t1, p1, t2, p2, alpha, name):
    dist = DISTS[name](alpha)
    wi, wo = _dir(math.radians(t1), math.radians(p1)), _dir(math.radians(t2), math.radians(p2))
    m = _unit(wi + wo)
    with kernel_errstate():
        sep = dist.G(NP, wi, wo, m, "separable")
        hc = dist.G(NP, wi, wo, m, "height-correlated")
        lam_i, lam_o = dist.Lambda(NP, wi), dist.Lambda(NP, wo)
    assert 0.0 <= sep and 0.0 <= hc
    # 1/(1 + Λi + Λo) ≥ 1/((1 + Λi)(1 + Λo)) needs Λ ≥ 0, which the rational Beckmann fit
    # (as in Mitsuba) breaks slightly for 1.548 < a < 1.6; there G may exceed 1 by its dip.
    if lam_i >= 0 and lam_o >= 0:
        assert sep <= hc * (1 + 1e-12)
    slack = _rational_overshoot() if name == "beckmann-rational" else 0.0
    assert hc <= 1.0 + slack


def _rational_overshoot() -> float:
    """How far above 1 the rational Beckmann fit can push G: 1/(1 + 2 min Λ) − 1, over a fine grid of a."""
    a = np.linspace(1.5, 1.6, 100_001)[:-1]
    lam = (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a)
    return float(1.0 / (1.0 + 2.0 * lam.min()) - 1.0) * (1 + 1e-6)


# --- the BRDF ----------------------------------------------------------------------------------------

MODEL_GRID = [dict(distribution=d, alpha=a, masking=mk, smith=sm)
              for d, sm in (("ggx", "exact"), ("beckmann", "exact"), ("beckmann", "walter-rational"))
              for a in (1e-4, 1e-3, 0.02, 0.5, 1.0, 1.5) for mk in ("separable", "height-correlated")]


def _ids(p):
    return f"{p['distribution']}-{p['smith']}-a{p['alpha']:g}-{p['masking']}"


@pytest.mark.parametrize("params", MODEL_GRID, ids=_ids)
def test_hard_directions_are_finite_nonnegative_and_zero_below_the_horizon(params):
    m = Microfacet(fresnel=ALUMINIUM, kd=[0.1, 0.2, 0.3], **params)
    cosines = [0.0, 1e-7, 1e-4, 0.5, 1.0]
    pairs = [(_dir_cos(cl, 0.3), _dir_cos(cv, 2.5)) for cl in cosines for cv in cosines]
    pairs += [(_dir_cos(cl, math.pi), _dir_cos(cl, 0.0)) for cl in cosines]      # l mirrors v: h = n
    pairs += [(_dir_cos(c, 1.0), _dir_cos(c, 1.0)) for c in cosines]             # l = v (retro-reflection)
    l, v = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    f, pdf = m.eval(l=l, v=v), m.pdf(l=l, v=v)
    assert np.all(np.isfinite(f)) and np.all(f >= 0) and np.all(np.isfinite(pdf)) and np.all(pdf >= 0)
    on_horizon = (l[:, 2] == 0) | (v[:, 2] == 0)
    assert np.all(f[on_horizon] == 0) and np.all(pdf[on_horizon] == 0)
    assert np.all(f[~on_horizon] > 0) and np.all(pdf[~on_horizon] > 0)
    # Below the horizon, and l = −v.
    v0 = _dir(0.4, 0.2)
    below = np.array([_unit(np.array([0.3, 0.1, -0.9])), -v0, [0, 0, -1.0]])
    for a, b in ((below, v0), (v0, below)):
        assert np.all(m.eval(l=a, v=b) == 0) and np.all(m.pdf(l=a, v=b) == 0)


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [1e-4, 1e-3])
@pytest.mark.parametrize("theta_deg", [0, 30, 60])
def test_tiny_alpha_at_the_mirror_direction_has_the_delta_limit(name, alpha, theta_deg):
    # At h = n: D = 1/(πα²) exactly and G → 1, so f = F(cosθ)/(4πα² cos²θ) up to Λ ~ α²tan²θ.
    m = Microfacet(name, alpha, ALUMINIUM)
    v = _dir(math.radians(theta_deg), 0.4)
    l = np.array([-v[0], -v[1], v[2]])
    c = v[2]
    expected = ALUMINIUM.eval(c) / (4 * math.pi * alpha**2 * c * c)
    np.testing.assert_allclose(m.eval(l=l, v=v), expected, rtol=1e-5)
    np.testing.assert_allclose(m.pdf(l=l, v=v), 1 / (4 * math.pi * alpha**2 * c), rtol=1e-5)


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("masking", ["separable", "height-correlated"])
def test_grazing_light_vanishes_linearly_with_the_cosine(name, masking):
    # Smith: G1(l) ∝ cosθl as θl → 90°, so f·cosθl → 0 linearly and f itself stays bounded.
    m = Microfacet(name, 0.3, One(), masking=masking)
    v = _dir(math.radians(40), 0.0)
    fc = {c: float(m.eval(l=_dir_cos(c, 1.0), v=v)[0]) * c for c in (1e-4, 1e-6, 1e-7)}
    # Between 1e-6 and 1e-7, h barely moves, so D(h) is constant to ~1e-4 and the ratio is G1's.
    assert fc[1e-7] / fc[1e-6] == pytest.approx(0.1, rel=1e-3)
    # From 1e-4 on, h moves enough (≈5e-5 rad) to change D(h) by ~1 %.
    assert fc[1e-7] / fc[1e-4] == pytest.approx(1e-3, rel=3e-2)


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("theta_deg", [0.0, 20.0, 50.0, 80.0])
def test_retro_reflection_and_mirror_pairs_equal_the_formula(name, theta_deg):
    a = 0.4
    mdl = Microfacet(name, a, ALUMINIUM, masking="height-correlated")
    v = _dir(math.radians(theta_deg), 0.3)
    c = v[2]
    g = 1.0 / (1.0 + 2.0 * Lambda_by_hand(name, a, c)) if theta_deg > 0 else 1.0  # height-correlated, l and v alike
    # l = v (retro-reflection): h = v, v·h = 1, so F(1) D(θv) G / (4 cos²θv).
    retro = ALUMINIUM.eval(1.0) * D_by_hand(name, a, c) * g / (4 * c * c)
    np.testing.assert_allclose(mdl.eval(l=v, v=v), retro, rtol=1e-12)
    # l = mirror of v about n (the mirror pair): h = n, v·h = cosθv, D(n) = 1/(π a²).
    l = mirror(NP, v)
    mirrored = ALUMINIUM.eval(c) / (math.pi * a * a) * g / (4 * c * c)
    np.testing.assert_allclose(mdl.eval(l=l, v=v), mirrored, rtol=1e-12)


@settings(max_examples=150, deadline=None)
@given(t1=st.floats(0, 90), p1=st.floats(0, 360), t2=st.floats(0, 90), p2=st.floats(0, 360),
       alpha=st.floats(1e-4, 1.5), params=st.sampled_from(MODEL_GRID[::6]), kd=st.floats(0, 1))
def test_random_pairs_are_reciprocal_finite_and_nonnegative(t1, p1, t2, p2, alpha, params, kd):
    p = dict(params, alpha=alpha)
    m = Microfacet(fresnel=Schlick([0.9, 0.5, 0.1]), kd=kd, **p)
    l, v = _dir(math.radians(t1), math.radians(p1)), _dir(math.radians(t2), math.radians(p2))
    f_lv, f_vl = m.eval(l=l, v=v), m.eval(l=v, v=l)
    assert np.all(np.isfinite(f_lv)) and np.all(f_lv >= 0)
    np.testing.assert_allclose(f_lv, f_vl, rtol=1e-12, atol=1e-300)
    pdf = m.pdf(l=l, v=v)
    assert np.isfinite(pdf) and pdf >= 0
    # The sampler covers the support: f > 0 implies pdf > 0 (both may underflow to 0 together,
    # e.g. Beckmann with alpha = 1e-4 half a degree off the mirror direction).
    if np.any(f_lv > 0):
        assert pdf > 0
    if l[2] <= 0 or v[2] <= 0:
        assert pdf == 0 and np.all(f_lv == 0)


# --- sampling ------------------------------------------------------------------------------------------

U_HARD = np.array([[0.0, 0.0], [0.0, 1 - 2**-24], [1 - 2**-24, 0.0], [1 - 2**-24, 1 - 2**-24],
                   [0.5, 0.0], [0.0, 0.5], [0.5, 1 - 2**-24], [1 - 2**-24, 0.5]])


@pytest.mark.parametrize("params", MODEL_GRID[::2], ids=_ids)
@pytest.mark.parametrize("kd", [0.0, 0.5])
def test_sampler_extreme_inputs_give_finite_consistent_samples(params, kd):
    m = Microfacet(fresnel=One(), kd=kd, **params)
    views = np.array([_dir_cos(c, 0.7) for c in (1.0, 0.7, 0.0872, 1e-4, 1e-7)])
    v = np.repeat(views, len(U_HARD), axis=0)
    u = np.tile(U_HARD, (len(views), 1))
    s = m.sample(v=v, u=u)
    assert np.all(np.isfinite(s.l)) and np.all(np.isfinite(s.weight)) and np.all(np.isfinite(s.pdf))
    assert np.all(s.weight >= 0) and np.all(s.pdf >= 0)
    np.testing.assert_allclose(np.linalg.norm(s.l, axis=-1), 1.0, rtol=1e-12)
    # The returned pdf is exactly what pdf() says, and a rejected sample carries nothing.
    np.testing.assert_array_equal(s.pdf, m.pdf(l=s.l, v=v))
    assert np.all(s.weight[s.pdf == 0] == 0)
    if kd == 0:
        # F = 1, separable: weight = G1(l) (≤ 1); height-correlated: G2/G1(v) ≤ 1 as well.
        slack = _rational_overshoot() if params["smith"] == "walter-rational" else 1e-12
        assert np.all(s.weight <= 1 + slack)


@pytest.mark.parametrize("params", [dict(distribution="ggx", alpha=1e-4), dict(distribution="ggx", alpha=1.5, kd=0.4),
                                    dict(distribution="beckmann", alpha=1e-4), dict(distribution="beckmann", alpha=1.5),
                                    dict(distribution="beckmann", alpha=0.3, kd=0.4, masking="height-correlated")], ids=str)
def test_float32_sampler_extreme_inputs_are_finite_and_consistent(params):
    from brdfkit.brdf.ops import drjit_ops

    ops = drjit_ops()
    mi = ops.mi
    m = Microfacet(fresnel=One(), **params)
    views = np.array([_dir_cos(c, 0.7) for c in (1.0, 0.7, 0.0872, 1e-4)])
    v = np.repeat(views, len(U_HARD), axis=0).astype(np.float32)
    u = np.tile(U_HARD, (len(views), 1)).astype(np.float32)
    vv = mi.Vector3f(v.T)
    # The hard numbers drive the lobe choice too (0, ½ and the largest float32 below 1).
    l, w, pdf = m.sample_f(ops, vv, mi.Float(u[:, 0]), mi.Float(u[:, 0]), mi.Float(u[:, 1]))
    l_np, w_np, pdf_np = np.array(l).T, np.array(w).T, np.array(pdf)
    assert np.all(np.isfinite(l_np)) and np.all(np.isfinite(w_np)) and np.all(np.isfinite(pdf_np))
    assert np.all(w_np >= 0) and np.all(pdf_np >= 0)
    np.testing.assert_allclose(np.linalg.norm(l_np, axis=-1), 1.0, rtol=1e-5)
    np.testing.assert_array_equal(pdf_np, np.array(m.density(ops, l, vv)))


@pytest.mark.parametrize("alpha", [0.01, 0.3, 1.0, 1.5])
def test_beckmann_slope_cdf_is_inverted_to_round_off(alpha):
    # Recover the unit-width x slope from each sampled normal and evaluate its CDF: it must return u1.
    from scipy import special

    d = Beckmann(alpha)
    u1 = np.linspace(1e-6, 1 - 1e-6, 2001)
    worst = 0.0
    for theta_deg in (0, 1e-3, 10, 45, 80, 89, 89.99):
        w = _dir(math.radians(theta_deg), 0.7)
        with kernel_errstate():
            m = d.sample_visible(NP, w, u1, np.full_like(u1, 0.37))
        wh = _unit(np.array([alpha * w[0], alpha * w[1], w[2]]))
        s2 = wh[0] ** 2 + wh[1] ** 2
        cphi, sphi = (wh[0] / math.sqrt(s2), wh[1] / math.sqrt(s2)) if s2 > 0 else (1.0, 0.0)
        sx = (cphi * -m[:, 0] + sphi * -m[:, 1]) / (m[:, 2] * alpha)
        tan_t = math.sqrt(s2) / wh[2]
        cot_t = wh[2] / math.sqrt(s2) if s2 > 0 else math.inf
        c_max = 1 + math.erf(cot_t) + (tan_t * math.exp(-cot_t**2) / math.sqrt(math.pi) if s2 > 0 else 0.0)
        c = 1 + special.erf(sx) + tan_t * np.exp(-sx * sx) / math.sqrt(math.pi)
        worst = max(worst, float(np.max(np.abs(c / c_max - u1))))
    assert worst < 1e-12, worst


def _sample_l(m, v, u):
    return m.sample(v=np.broadcast_to(v, u.shape[:-1] + (3,)), u=u).l


@pytest.mark.parametrize("name", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [0.02, 0.3, 1.0])
@pytest.mark.parametrize("theta_deg", [0, 45, 85])
def test_sampler_jacobian_times_pdf_is_one(name, alpha, theta_deg):
    # The map u → l has Jacobian determinant 1/pdf(l) when the sampler draws from pdf():
    # a deterministic, local check of the visible-normal samplers and of the 1/(4 v·h) reflection factor.
    m = Microfacet(name, alpha, One())
    v = _dir(math.radians(theta_deg), 0.6)
    g = (np.arange(12) + 0.5) / 12
    u = np.stack(np.meshgrid(0.02 + 0.96 * g, 0.02 + 0.96 * g), -1).reshape(-1, 2)
    step = 1e-6
    l0 = _sample_l(m, v, u)
    d1 = (_sample_l(m, v, u + [step, 0]) - _sample_l(m, v, u - [step, 0])) / (2 * step)
    d2 = (_sample_l(m, v, u + [0, step]) - _sample_l(m, v, u - [0, step])) / (2 * step)
    area = np.abs(np.sum(np.cross(d1, d2) * l0, -1))
    pdf = m.pdf(l=l0, v=v)
    ok = l0[:, 2] > 1e-3  # samples reflected below the horizon are rejected, not densities
    assert ok.mean() > 0.3  # (GGX, alpha = 1, normal view: exactly half reflect below)
    np.testing.assert_allclose((area * pdf)[ok], 1.0, rtol=2e-5)


def test_mixture_pdf_is_the_lobe_weighted_sum():
    glossy = Microfacet("ggx", 0.2, Schlick(0.5))
    mixed = Microfacet("ggx", 0.2, Schlick(0.5), kd=[0.5, 0.4, 0.3])
    assert mixed.lobes == ("diffuse", "glossy") and glossy.lobes == ("glossy",)
    rng = np.random.default_rng(7)
    l, v = _unit(rng.normal(size=(400, 3))), _unit(rng.normal(size=(400, 3)))
    l[:, 2], v[:, 2] = np.abs(l[:, 2]), np.abs(v[:, 2])
    p = mixed.p_diffuse
    np.testing.assert_allclose(mixed.pdf(l=l, v=v), p * l[:, 2] / math.pi + (1 - p) * glossy.pdf(l=l, v=v), rtol=1e-13)
    np.testing.assert_allclose(mixed.eval(l=l, v=v), glossy.eval(l=l, v=v) + np.array([0.5, 0.4, 0.3]) / math.pi,
                               rtol=1e-13)


#: The luminance weights the policy weighs lobes by (brdfkit.colour; tests/plot/test_plot_data.py derives them
#: from the Rec.709 primaries): this test checks the policy, not the weights.
LUMINANCE = np.array(REC709_LUMINANCE)


@pytest.mark.parametrize("kd,f0,expected", [
    # The policy: luminance(kd) against luminance(F at normal incidence), kept in [0.1, 0.9].
    ([0.5, 0.4, 0.3], 0.5, float(LUMINANCE @ [0.5, 0.4, 0.3]) / (float(LUMINANCE @ [0.5, 0.4, 0.3]) + 0.5)),
    ([0.02, 0.02, 0.02], 0.9, 0.1),  # 0.022 by the weights alone: the floor
    ([1.0, 1.0, 1.0], 0.01, 0.9),  # 0.99 by the weights alone: the ceiling
    ([0.0, 0.0, 0.0], 0.5, 0.0),  # no diffuse lobe: never sampled
], ids=["weighted", "floor", "ceiling", "no-base"])
def test_the_lobe_is_chosen_with_exactly_the_policys_probability(kd, f0, expected):
    m = Microfacet("ggx", 0.2, Schlick(f0), kd=kd)
    assert m.p_diffuse == pytest.approx(expected, rel=1e-12)
    # Three numbers per sample: the diffuse lobe is drawn exactly where the lobe number is below p_diffuse,
    # and its direction is the cosine warp of the other two.
    rng = np.random.default_rng(7)
    n = 20_000
    u = rng.random((n, 3))
    v = np.broadcast_to(_dir(0.6, 0.2), (n, 3))
    s = m.sample(v=v, u=u)
    diffuse = np.all(s.l == square_to_cosine_hemisphere(NP, u[:, 1], u[:, 2]), axis=-1)
    np.testing.assert_array_equal(diffuse, u[:, 0] < expected)
    # Two numbers per sample (a stratified pattern): the first chooses the lobe and is stretched back
    # onto [0, 1) for the direction, so a regular grid in it splits between the lobes as p_diffuse does.
    if expected > 0:
        u2 = np.stack([(np.arange(n) + 0.5) / n, rng.random(n)], -1)
        chose = u2[:, 0] < expected
        s2 = m.sample(v=v, u=u2)
        diffuse2 = np.all(s2.l == square_to_cosine_hemisphere(NP, u2[:, 0] / expected, u2[:, 1]), axis=-1)
        np.testing.assert_array_equal(diffuse2, chose)
        assert abs(chose.mean() - expected) <= 1.0 / n


# --- float32 (Dr.Jit) vs float64 (numpy) --------------------------------------------------------

@pytest.mark.parametrize("params", [dict(distribution="ggx", alpha=0.5), dict(distribution="ggx", alpha=0.02),
                                    dict(distribution="beckmann", alpha=0.3, masking="height-correlated"),
                                    dict(distribution="beckmann", alpha=1.5, smith="walter-rational"),
                                    dict(distribution="ggx", alpha=1e-3, kd=0.3)], ids=str)
def test_float32_drjit_agrees_with_float64_where_well_conditioned(params):
    # The plugin's check (brdfkit.validate.plugin), on parameters beyond the named cases: float32 vs
    # float64 where the formula is well conditioned, and within the estimated rounding elsewhere; its
    # pairs include grazing ones, mirror pairs (h = n) and retro-reflection.
    r = plugin_vs_formula(Microfacet(fresnel=ALUMINIUM, **params), size=QUICK)
    print(f"float32 vs float64 {params}: {r}")
    assert r.value <= TOLERANCES["plugin_vs_formula"], r
    assert r.rounding_ratio <= TOLERANCES["float32_rounding"], r


# --- parameters ------------------------------------------------------------------------------------

def test_spec_round_trip_with_fresnel_given_as_object_or_dict():
    m = Microfacet("beckmann", 0.25, ALUMINIUM, masking="height-correlated", kd=[0.1, 0.2, 0.3],
                   smith="walter-rational")
    spec = m.to_spec()
    assert spec["model"] == "microfacet" and spec["fresnel"] == ALUMINIUM.to_spec()
    assert from_spec(spec) == m
    import json

    assert from_spec(json.loads(json.dumps(spec))) == m
    assert Microfacet(fresnel={"type": "schlick", "f0": 0.5}).fresnel == Schlick(0.5)
    assert Microfacet().fresnel == Dielectric(1.5)


def test_from_roughness_squares_it():
    assert Microfacet.from_roughness(0.5, distribution="beckmann").alpha == 0.25
    assert GGX.from_roughness(0.1).alpha == pytest.approx(0.01)


def test_alpha_is_clamped_like_mitsuba_but_reported_as_given():
    m = Microfacet("ggx", 1e-7, One())
    assert m.alpha == 1e-7 and m.dist.alpha_eff == ALPHA_MIN
    v = _dir(0.3)
    l = np.array([-v[0], -v[1], v[2]])
    np.testing.assert_allclose(m.eval(l=l, v=v), Microfacet("ggx", ALPHA_MIN, One()).eval(l=l, v=v), rtol=1e-15)


@pytest.mark.parametrize("kwargs,match", [
    (dict(alpha=0.0), r"alpha: expected a number > 0, got 0.0"),
    (dict(alpha=-0.1), r"alpha: expected a number > 0, got -0.1"),
    (dict(alpha=True), r"alpha: expected a number > 0, got true"),
    (dict(roughness=0.0), r"roughness: expected a number > 0, got 0.0"),
    (dict(alpha=0.1, roughness=0.3), r"roughness: give alpha or roughness \(alpha = roughness²\), not both"),
    (dict(alpha=float("nan")), r"alpha: expected .* got nan"),
    (dict(alpha=float("inf")), r"alpha: expected .* got inf"),
    (dict(alpha="rough"), r"alpha: expected .* got 'rough'"),
    (dict(distribution="phong"), r"distribution: expected one of 'ggx', 'beckmann', got 'phong'"),
    (dict(masking="uncorrelated"), r"masking: expected one of 'separable', 'height-correlated', got 'uncorrelated'"),
    (dict(kd=-0.1), r"kd: expected 3 numbers in \[0, 1\] \(or one, for grey\), got -0.1"),
    (dict(smith="walter-rational"), r"smith: 'walter-rational' applies to distribution='beckmann' only"),
    (dict(distribution="beckmann", smith="fast"), r"smith: expected one of 'exact', 'walter-rational', got 'fast'"),
    (dict(fresnel={"type": "conductor", "eta": -1, "k": 1}), r"fresnel.eta: expected .* got -1"),
    (dict(fresnel="gold"), r"fresnel: expected a Fresnel object or a table"),
])
def test_bad_parameters_name_parameter_value_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Microfacet(**kwargs)


def test_spec_errors_carry_the_key_path():
    with pytest.raises(ValueError, match=r"scene.toml: materials.gold.fresnel.k: expected .* got nan"):
        from_spec({"model": "microfacet", "fresnel": {"type": "conductor", "eta": 0.2, "k": float("nan")}},
                  where="scene.toml: materials.gold")
    with pytest.raises(ValueError, match=r"material.rougness: unknown parameter for model 'microfacet'"):
        from_spec({"model": "microfacet", "rougness": 0.3})
    with pytest.raises(ValueError, match=r"material.distribution: model 'ggx' means distribution = 'ggx'"):
        from_spec({"model": "ggx", "distribution": "beckmann"})


def test_roughness_and_the_aliases_build_the_same_model_as_alpha():
    # alpha = roughness², stated once (DESIGN.md): 0.3² = 0.09.
    assert from_spec({"model": "microfacet", "roughness": 0.3}).alpha == pytest.approx(0.09, rel=1e-15)
    assert from_spec({"model": "ggx", "roughness": 0.3}) == Microfacet("ggx", alpha=0.3 ** 2)
    assert from_spec({"model": "beckmann", "alpha": 0.2}) == Microfacet("beckmann", alpha=0.2)
    assert from_spec({"model": "ggx"}).to_spec()["model"] == "microfacet"
