"""Multiple scattering in the microfacet model (issue 12, §4): tables, furnace, reciprocity, sampling,
plugin, and a brute-force random walk on the microsurface.

The albedo table is validated on its own first (generator converged, closed form, Monte Carlo,
the file equal to what the generator computes, interpolation error), then the two compensations
that use it.  Directional albedo is integrated by :func:`multiscatter_tables.microfacet_albedo`: the
hemisphere toolbox's rule (refined toward the mirror direction) at the tables' finer resolution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import from_spec
from brdfkit.brdf import hemisphere as H
from brdfkit.brdf import multiscatter as M
from brdfkit.brdf import multiscatter_tables as T
from brdfkit.brdf.fresnel import Conductor, One
from brdfkit.brdf.microfacet import Microfacet
from brdfkit.brdf.ops import NP, Table
from brdfkit.validate import physics, sampling
from brdfkit.validate.plugin import plugin_vs_formula
from brdfkit.validate.tolerances import FULL, QUICK, TOLERANCES, chi2_level

GOLD = Conductor([0.143, 0.374, 1.442], [3.983, 2.385, 1.603])
KEYS = M.TABLE_KEYS
KEY_IDS = [f"{d}-{m}" for d, m in KEYS]
#: The issue's range of widths for the white furnace.
FURNACE_ALPHAS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0)
#: View angles where the issue asks for albedo ≥ 0.99 (θ ≤ 80°), and past it to the albedo sweep's 89.9°.
FURNACE_THETAS_DEG = (0.0, 30.0, 50.0, 65.0, 75.0, 80.0)
GRAZING_THETAS_DEG = (85.0, 88.0, 89.9)


def white(distribution="ggx", masking="height-correlated", alpha=0.5, ms="kulla-conty", **kw):
    return Microfacet(distribution, alpha=alpha, fresnel=One(), masking=masking, multiple_scattering=ms, **kw)


def albedo(model, theta_deg: float) -> np.ndarray:
    return T.microfacet_albedo(model, math.cos(math.radians(theta_deg)))


# --- the option -------------------------------------------------------------------------------

def test_option_round_trips_and_leaves_existing_specs_alone():
    plain = Microfacet("ggx", alpha=0.3)
    assert "multiple_scattering" not in plain.to_spec()  # unchanged specs, unchanged scene hashes
    for ms in ("kulla-conty", "turquin"):
        m = Microfacet("ggx", alpha=0.3, multiple_scattering=ms)
        spec = m.to_spec()
        assert spec["multiple_scattering"] == ms
        assert from_spec(spec) == m and from_spec(spec).multiple_scattering == ms
    assert from_spec({"model": "ggx", "alpha": 0.3, "multiple_scattering": "none"}) == plain


@pytest.mark.parametrize("kwargs, words", [
    ({"multiple_scattering": "heitz"}, ["multiple_scattering", "kulla-conty", "turquin"]),
    ({"multiple_scattering": "kulla-conty", "distribution": "beckmann", "smith": "walter-rational"},
     ["multiple_scattering", "smith='exact'"]),
    ({"multiple_scattering": "turquin", "alpha": 1.5}, ["multiple_scattering", "alpha ≤ 1", "1.5"]),
])
def test_bad_options_name_the_parameter_and_the_fix(kwargs, words):
    kw = {"alpha": 0.3, **kwargs}
    with pytest.raises(ValueError) as err:
        Microfacet(**kw)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_none_is_the_single_scattering_model_bit_for_bit():
    rng = np.random.default_rng(3)
    l, v = H.upper_directions(2000, rng), H.upper_directions(2000, rng)
    for kw in ({"alpha": 0.3, "masking": "height-correlated"}, {"alpha": 0.2, "kd": 0.5, "fresnel": GOLD}):
        a, b = Microfacet(**kw), Microfacet(multiple_scattering="none", **kw)
        assert np.array_equal(a.eval(l=l, v=v), b.eval(l=l, v=v)) and a.p_diffuse == b.p_diffuse


# --- ops.lookup ---------------------------------------------------------------------------------

def test_lookup_reproduces_linear_and_bilinear_functions_in_numpy_and_drjit():
    from brdfkit.brdf.ops import drjit_ops

    D = drjit_ops()
    g0, g1 = np.linspace(0, 1, 5), np.linspace(0, 1, 7)
    t1 = Table(2.0 + 3.0 * g0)
    t2 = Table(1.0 + 2.0 * g0[:, None] - g1[None, :] + 4.0 * g0[:, None] * g1[None, :])
    rng = np.random.default_rng(0)
    x, y = rng.random(1000), rng.random(1000)
    x[:3], y[:3] = [0.0, 1.0, 0.5], [1.0, 0.0, 0.5]
    np.testing.assert_allclose(NP.lookup(t1, x), 2.0 + 3.0 * x, rtol=1e-14)
    np.testing.assert_allclose(NP.lookup(t2, x, y), 1.0 + 2.0 * x - y + 4.0 * x * y, rtol=1e-14)
    # Coordinates outside [0, 1] are clamped.
    np.testing.assert_allclose(NP.lookup(t1, np.array([-1.0, 2.0])), [2.0, 5.0])
    xf, yf = D.mi.Float(x.astype(np.float32)), D.mi.Float(y.astype(np.float32))
    xs, ys = x.astype(np.float32).astype(np.float64), y.astype(np.float32).astype(np.float64)
    np.testing.assert_allclose(np.array(D.lookup(t1, xf)), NP.lookup(t1, xs), rtol=3e-7)
    np.testing.assert_allclose(np.array(D.lookup(t2, xf, yf)), NP.lookup(t2, xs, ys), rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="1-D or 2-D"):
        Table(np.zeros((2, 2, 2)))


# --- the table, validated on its own ------------------------------------------------------------

@pytest.mark.parametrize("masking", ["separable", "height-correlated"])
def test_generator_has_the_closed_form_of_ggx_alpha_1_at_normal_incidence(masking):
    # α = 1, v = n: m is cosine distributed, θl = 2θm and 1/(1 + Λ(l)) = 2cosθl/(1 + cosθl), so
    # E = ∫₀¹ x/(1 + x) dx = 1 − ln 2 for either masking (G1(v) = 1).
    assert abs(T.single_scattering_albedo("ggx", masking, 1.0, 1.0) - (1.0 - math.log(2.0))) < 1e-12


@pytest.mark.parametrize("d, m, alpha, mu", [
    ("ggx", "height-correlated", 2.5e-4, 1e-6), ("beckmann", "height-correlated", 2.5e-4, 2.4e-4),
    ("ggx", "separable", 0.01, 1e-3), ("beckmann", "separable", 0.3, 0.05), ("ggx", "height-correlated", 1.0, 0.4),
])
def test_generator_is_converged_at_hard_entries(d, m, alpha, mu, monkeypatch):
    base = T.single_scattering_albedo(d, m, alpha, mu)
    monkeypatch.setattr(T, "LOBE_RESOLUTION", T.LOBE_RESOLUTION / 100)
    monkeypatch.setattr(T, "ALBEDO_GAUSS_NODES", 12)
    monkeypatch.setattr(T, "ALBEDO_UNIFORM_PANELS", 16)
    assert abs(T.single_scattering_albedo(d, m, alpha, mu) - base) < 1e-9


@pytest.mark.slow
def test_grazing_column_stands_for_the_limit():
    # MU_GRAZING's claim: evaluating the μ = 0 node 10× closer to the horizon moves it < 1e-4
    # for α ≥ 0.01, < 1e-3 below.
    for d, m in KEYS:
        for a in (2.5e-4, 0.01, 0.3, 1.0):
            e6 = T.single_scattering_albedo(d, m, a, T.MU_GRAZING)
            e7 = T.single_scattering_albedo(d, m, a, T.MU_GRAZING / 10)
            assert abs(e6 - e7) < (1e-4 if a >= 0.01 else 1e-3), (d, m, a, e6, e7)


@pytest.mark.parametrize("key", KEYS, ids=KEY_IDS)
def test_shipped_table_is_what_the_generator_computes(key):
    d, m = key
    tab = M.load_tables()[M.table_name(d, m)]
    n = M.TABLE_NODES
    assert tab.shape == (n, n)
    rng = np.random.default_rng(hash(key) % 2**32)
    picks = [(0, 0), (1, 0), (n - 1, n - 1), (n - 1, 0)] + [tuple(rng.integers(0, n, 2)) for _ in range(4)]
    for i, j in picks:
        # Stored in float32 (TABLE_DTYPE): equal to the generator up to that rounding.
        e = T.table_entry(d, m, int(i), int(j))
        assert abs(e - tab[i, j]) <= 2.0**-24 * abs(e) + 1e-12, (i, j, e, tab[i, j])


@pytest.mark.parametrize("key", KEYS, ids=KEY_IDS)
def test_table_is_an_albedo_and_bounded_for_turquin(key):
    tab = M.load_tables()[M.table_name(*key)]
    assert np.all(tab[0] == 1.0)  # α = 0: a mirror with F = 1
    assert np.all(tab <= 1.0 + 1e-9) and tab.min() >= 0.3  # Turquin divides by E (turquin_factor)
    # At normal incidence single scattering loses monotonically more as α grows.
    # (Beckmann's first rows are 1 to within the quadrature's 4e-10.)
    assert np.all(np.diff(tab[:, -1]) < 1e-9) and tab[-1, -1] < tab[len(tab) // 2, -1] < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS, ids=KEY_IDS)
def test_table_agrees_with_monte_carlo_through_the_sampler(key):
    """An independent estimator: the mean sampling weight f·cosθ/pdf of the model's own sampler."""
    d, m = key
    rng = np.random.default_rng(7)
    n = 250_000
    for alpha, theta in ((0.05, 70.0), (0.3, 0.0), (0.6, 85.0), (1.0, 40.0)):
        mu = math.cos(math.radians(theta))
        model = Microfacet(d, alpha=alpha, fresnel=One(), masking=m)
        v = np.broadcast_to(H.direction(math.radians(theta)), (n, 3))
        w = model.sample(v=v, u=rng.random((n, 2))).weight[:, 0]
        curve, _ = M.energy_curve(d, m, alpha)
        e_tab = float(NP.lookup(curve, math.sqrt(mu)))
        err = w.std() / math.sqrt(n)
        # 5 σ of the estimate plus the table's interpolation budget (test below).
        assert abs(w.mean() - e_tab) < 5 * err + 2e-4, (alpha, theta, w.mean(), e_tab, err)


@pytest.mark.parametrize("key", KEYS, ids=KEY_IDS)
def test_interpolation_error_of_the_table(key):
    """E from the table (sliced at α, interpolated in √μ) against the generator at random off-node points."""
    d, m = key
    rng = np.random.default_rng(11)
    worst80, gain = 0.0, 0.0
    for _ in range(40):
        alpha = 10 ** rng.uniform(-2, 0)
        theta = rng.uniform(0.0, 89.9)
        mu = math.cos(math.radians(theta))
        curve, _ = M.energy_curve(d, m, alpha)
        err = float(NP.lookup(curve, math.sqrt(mu))) - T.single_scattering_albedo(d, m, alpha, mu)
        if theta <= 80.0:
            worst80 = max(worst80, abs(err))
        gain = max(gain, -err)
    assert worst80 < 2e-4, worst80  # the white furnace's margin at θ ≤ 80°
    assert gain < 5e-4, gain  # E_table below E adds energy in Kulla–Conty: bounded at every θ ≤ 89.9°


def test_e_avg_is_the_integral_of_the_curve_the_kernels_use():
    for alpha in (0.013, 0.3, 0.77):
        curve, e_avg = M.energy_curve("ggx", "height-correlated", alpha)
        mu = (np.arange(200_000) + 0.5) / 200_000
        assert abs(2.0 * np.mean(NP.lookup(curve, np.sqrt(mu)) * mu) - e_avg) < 1e-9


# --- white furnace: directional albedo with F = 1 -------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("ms", ["kulla-conty", "turquin"])
@pytest.mark.parametrize("key", KEYS, ids=KEY_IDS)
def test_white_furnace_albedo_is_one_within_1_percent_at_every_alpha(key, ms):
    d, m = key
    for alpha in FURNACE_ALPHAS:
        model = white(d, m, alpha, ms)
        for t in FURNACE_THETAS_DEG:
            a = float(albedo(model, t)[0])
            assert a >= 0.99 and abs(a - 1.0) <= 0.01, (alpha, t, a)
            # The margin is the table's interpolation error alone.
            assert abs(a - 1.0) < 2e-4, (alpha, t, a)
        for t in GRAZING_THETAS_DEG:
            a = float(albedo(model, t)[0])
            assert a <= 1.0 + 1e-3, (alpha, t, a)  # no energy created, up to the albedo check's 1e-3


@pytest.mark.slow
def test_uncompensated_loss_is_what_the_issue_measured():
    """Regression figures quoted in issue 12 (GGX, F = 1, height-correlated): average albedo 2∫E μ dμ."""
    for alpha, quoted in ((0.3, 0.847), (0.6, 0.631), (1.0, 0.409)):
        e_avg = T.hemispherical_albedo(white(alpha=alpha, ms="none"))
        assert abs(e_avg - quoted) < 1e-3, (alpha, e_avg)
        assert abs(M.energy_curve("ggx", "height-correlated", alpha)[1] - e_avg) < 2e-4


def test_the_models_albedo_is_the_tables_quadrature_at_grazing():
    """The model's own directional albedo (the hemisphere toolbox's default rule) agrees with the
    tables' finer rule on the hardest lobe: α 0.01 at θv = 89.94°."""
    model = white(alpha=0.01, ms="none")
    fine = float(albedo(model, math.degrees(math.acos(1e-3)))[0])
    default = float(model.directional_albedo(math.acos(1e-3))[0])
    assert abs(fine - 0.979610) < 1e-5  # converged (and the Monte Carlo test above agrees)
    assert abs(default - fine) < 1e-6, (default, fine)


@pytest.mark.slow
@pytest.mark.parametrize("alpha, ms", [(0.01, "kulla-conty"), (0.3, "kulla-conty"), (1.0, "kulla-conty"),
                                       (1.0, "turquin"), (1.0, "none")])
def test_furnace_render(alpha, ms):
    r = physics.furnace_render(white(alpha=alpha, ms=ms), size=QUICK)
    if ms == "none":
        assert r.mean_signed < -0.1, r  # the loss the compensation removes is visible
    else:
        assert r.mean_abs <= TOLERANCES["furnace_render"], r
        assert abs(r.mean_signed) < 2e-3, r  # the signed mean: noise ~3e-4, table error ≤ 2e-4


# --- reciprocity ---------------------------------------------------------------------------------

@pytest.mark.parametrize("kw", [
    {"distribution": "ggx", "masking": "height-correlated", "alpha": 0.6, "fresnel": GOLD},
    {"distribution": "beckmann", "masking": "separable", "alpha": 0.15, "fresnel": One()},
    {"distribution": "ggx", "masking": "separable", "alpha": 1.0, "fresnel": GOLD, "kd": 0.3},
])
def test_kulla_conty_is_reciprocal_turquin_is_not(kw):
    kc = Microfacet(multiple_scattering="kulla-conty", **kw)
    assert physics.reciprocity_error(kc, size=FULL) <= TOLERANCES["reciprocity"]
    tq = Microfacet(multiple_scattering="turquin", **kw)
    # Turquin's factor depends on v alone: not reciprocal (measured, not claimed).
    assert physics.reciprocity_error(tq, size=FULL) > 1e3 * TOLERANCES["reciprocity"]


# --- sampling and the plugin --------------------------------------------------------------------

SAMPLED = [
    ("kc-ggx-a0.3-gold", {"alpha": 0.3, "fresnel": GOLD, "masking": "height-correlated",
                          "multiple_scattering": "kulla-conty"}),
    ("kc-ggx-a1-white", {"alpha": 1.0, "fresnel": One(), "masking": "height-correlated",
                         "multiple_scattering": "kulla-conty"}),
    ("kc-beckmann-a0.6-kd", {"distribution": "beckmann", "alpha": 0.6, "kd": [0.2, 0.3, 0.1],
                             "multiple_scattering": "kulla-conty"}),
    ("turquin-ggx-a0.6-gold", {"alpha": 0.6, "fresnel": GOLD, "multiple_scattering": "turquin"}),
]
SAMPLED_IDS = [s[0] for s in SAMPLED]


@pytest.mark.parametrize("name, kw", SAMPLED, ids=SAMPLED_IDS)
def test_plugin_equals_formula(name, kw):
    r = plugin_vs_formula(Microfacet(**kw), size=FULL)
    assert r.value <= TOLERANCES["plugin_vs_formula"], r
    assert r.rounding_ratio <= TOLERANCES["float32_rounding"], r
    assert r.compared + r.ill_conditioned == r.significant > 0, r
    assert r.compared >= 0.4 * r.significant, r  # the float64 comparison is not vacuous


@pytest.mark.parametrize("deg", [0.0, 60.0, 85.0])
@pytest.mark.parametrize("name, kw", SAMPLED, ids=SAMPLED_IDS)
def test_weight_and_pdf_integral(name, kw, deg):
    model = Microfacet(**kw)
    assert sampling.weight_error(model, theta_v=math.radians(deg), size=QUICK) <= TOLERANCES["weight_error"]
    assert sampling.pdf_integral(model, theta_v=math.radians(deg), size=QUICK).value <= TOLERANCES["pdf_integral"]


def test_kulla_conty_lobe_is_sampled_with_the_cosine_lobe():
    m = white(alpha=1.0)
    e1, w_ms = m._ms.albedo_at_normal()
    assert m.lobes == ("diffuse", "glossy") and 0.1 <= m.p_diffuse <= 0.9
    assert abs(m.p_diffuse - w_ms / (w_ms + 1.0)) < 1e-12  # lobe_probability(lobe albedo, F(1) = 1)
    assert white(alpha=1.0, ms="turquin").p_diffuse == 0.0


CHI2_VIEWS_DEG = (0.0, 45.0, 85.0)
#: Šidák level of this module's family of χ² tests (a 1 % false-alarm rate for all of them).
CHI2_LEVEL = chi2_level(len(SAMPLED) * len(CHI2_VIEWS_DEG))


@pytest.mark.parametrize("deg", CHI2_VIEWS_DEG)
@pytest.mark.parametrize("name, kw", SAMPLED, ids=SAMPLED_IDS)
def test_chi2(name, kw, deg):
    test = sampling.chi2_test(Microfacet(**kw), theta_v=math.radians(deg), size=FULL)
    assert not test.fail, test.messages
    assert sampling.chi2_pvalue(test) >= CHI2_LEVEL, test.messages


# --- the random walk on the microsurface (Heitz et al. 2016) ------------------------------------

def test_walk_visible_normals_below_the_horizon_have_the_visible_normal_density():
    """The walk's own sampler, for a direction below the horizon (where the model's sampler never goes)."""
    alpha = 0.5
    rng = np.random.default_rng(5)
    wi = np.array([math.sin(math.radians(120.0)), 0.0, math.cos(math.radians(120.0))])
    m = T._ggx_visible_normal_any(alpha, np.broadcast_to(wi, (400_000, 3)), rng.random(400_000), rng.random(400_000))
    assert np.all(m[:, 2] > 0) and np.all(m @ wi > -1e-12)
    # Moments of max(0, wi·m) D(m) by quadrature over the hemisphere of m (hemisphere_quadrature about +z).
    from brdfkit.brdf.microfacet import GGX

    q, w = H.hemisphere_quadrature(np.array([0.0, 0.0, 1.0]), n_theta=48, n_phi=256)
    dens = np.maximum(q @ wi, 0.0) * GGX(alpha).D(NP, q) * w
    for f in (lambda x: x[:, 0], lambda x: x[:, 2], lambda x: x[:, 0] ** 2):
        want = np.sum(f(q) * dens) / np.sum(dens)
        got, err = f(m).mean(), f(m).std() / math.sqrt(len(m))
        assert abs(got - want) < 5 * err, (got, want, err)


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.1, 0.3, 0.6, 1.0])
def test_walk_first_order_is_the_height_correlated_single_scattering_lobe(alpha):
    """The walk and the model are independent derivations of one microsurface: order 1 = E(μ)."""
    for theta in (0.0, 50.0, 80.0):
        r = T.random_walk(alpha, math.radians(theta), paths=300_000, seed=int(100 * alpha + theta))
        e = T.single_scattering_albedo("ggx", "height-correlated", alpha, math.cos(math.radians(theta)))
        assert abs(r.single[0] - e) < 5 * r.by_order_stderr[0, 0], (theta, r.single[0], e)
        assert r.unfinished < 1e-4
        assert abs(r.albedo[0] + r.unfinished - 1.0) < 1e-12  # F = 1: every path leaves with weight 1


@pytest.mark.parametrize("alpha", [0.3, 0.6, 1.0])
def test_compensated_albedo_agrees_with_the_walk_at_f_one(alpha):
    for theta in (0.0, 60.0, 80.0):
        r = T.random_walk(alpha, math.radians(theta), paths=100_000, seed=int(10 * alpha + theta))
        for ms in ("kulla-conty", "turquin"):
            a = float(albedo(white(alpha=alpha, ms=ms), theta)[0])
            # The walk is exact here (zero variance: each path leaves with weight 1).
            assert abs(a - r.albedo[0] - r.unfinished) < 2e-4, (ms, theta, a, r.albedo[0])


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.3, 1.0])
def test_coloured_fresnel_against_the_walk(alpha):
    """With gold's Fresnel the compensations are approximations (each bounce weighted by F_avg or F0).

    Claimed: the walk's first order is the single-scattering model, Fresnel included (5σ).
    Regression bound, not a claim of either paper (measured over α ∈ {0.3, 0.6, 1}, θ ∈ {0°, 60°, 80°}
    with 10⁶ paths: Kulla–Conty leaves at most 46 % and Turquin at most 41 % of the gap between
    single scattering and the walk, worst in blue, where F and the gap are small; ≤ 19 % in red
    and green): each closes at least half of it in every channel.  The measured gaps are in
    docs/multiple-scattering.md.
    """
    for theta in (0.0, 60.0, 80.0):
        r = T.random_walk(alpha, math.radians(theta), fresnel=GOLD, paths=200_000, seed=int(10 * alpha + theta))
        single = albedo(Microfacet(alpha=alpha, fresnel=GOLD, masking="height-correlated"), theta)
        assert np.all(np.abs(r.single - single) < 5 * r.by_order_stderr[0]), (theta, r.single, single)
        gap = r.albedo - single
        for ms in ("kulla-conty", "turquin"):
            comp = albedo(Microfacet(alpha=alpha, fresnel=GOLD, masking="height-correlated", multiple_scattering=ms),
                          theta)
            assert np.all(np.abs(comp - r.albedo) < gap / 2), (ms, theta, comp, r.albedo, single)


def test_fresnel_average():
    """F_avg = 2∫F(μ)μ dμ: closed forms, and the dielectric seen from inside (a kink at total reflection)."""
    from brdfkit.brdf.fresnel import Dielectric, Schlick

    assert np.allclose(M.fresnel_average(One()), 1.0, atol=1e-14)
    # Schlick: 2∫(F0 + (1 − F0)(1 − μ)⁵)μ dμ = F0 + (1 − F0)·2/42.
    np.testing.assert_allclose(M.fresnel_average(Schlick(0.3)), 0.3 + 0.7 * 2 / 42, atol=1e-14)
    inside = Dielectric(0.7)
    mu_c = math.sqrt(1 - 0.49)  # below it every ray is totally reflected
    x, w = np.polynomial.legendre.leggauss(200)
    exact = 0.0
    for a, b in ((0.0, mu_c), (mu_c, 1.0)):
        mu, wm = 0.5 * (b - a) * x + 0.5 * (a + b), 0.5 * (b - a) * w
        exact = exact + np.sum(inside.eval(mu) * (2 * mu * wm)[:, None], axis=0)
    assert np.all(np.abs(M.fresnel_average(inside) - exact) < 2e-4)


def test_a_spec_case_claims_what_the_compensation_gives():
    from brdfkit.validate.cases import case_from_spec

    kc = case_from_spec("ggx:alpha=0.5,multiple_scattering=kulla-conty")
    tq = case_from_spec("ggx:alpha=0.5,multiple_scattering=turquin")
    assert kc.reciprocal and not tq.reciprocal
    assert kc.furnace_claimed and tq.furnace_claimed and kc.claims_albedo() and tq.claims_albedo()
    assert physics.reciprocity_error(tq.build(), size=QUICK) > 1e3 * TOLERANCES["reciprocity"]
