"""Every bound the evidence is held to, and how much work each measurement does — stated once.

``brdfkit validate`` judges its rows against these numbers and the tests assert the same
numbers; nothing else in brdfkit or tests/ restates a tolerance of a property measured here.
"""

from __future__ import annotations

from dataclasses import dataclass

#: check name → the bound the measured value must not exceed (χ²: the p-value must reach it).
TOLERANCES: dict[str, float] = {
    # Plugin (float32, through Mitsuba's interface) vs the float64 formula, relative, at the
    # values where float32 rounding alone is estimated below FLOAT32_WELL_CONDITIONED.
    "plugin_vs_formula": 1e-5,
    # At the values set apart as ill conditioned: the plugin's deviation from float64 in units of
    # its estimated float32 rounding error (measured ≤ 2.1 over every case, QUICK and FULL size).
    "float32_rounding": 10.0,
    # The family-wide false-alarm rate of the χ² tests (each test runs at sidak_level of it).
    "chi2_pvalue": 0.01,
    "weight_error": 1e-3,  # max relative |weight − f·cosθ/pdf|
    "pdf_integral": 1e-3,  # |∫pdf + P(rejected) − 1|
    "reciprocity": 1e-6,  # max |f(l, v) − f(v, l)| / max(f(l, v), f(v, l)), float64
    "albedo": 1.0 + 1e-3,  # max directional albedo of an energy-conserving case
    "furnace_render": 0.01,  # mean |pixel − 1| of a lossless sphere in the white furnace
    "weak_furnace": 1e-3,  # Heitz 2014: |∫ G1·D·(v·m)/cosθv − 1|
}

#: A value is compared with float64 only where float32 rounding alone is estimated below this:
#: a tenth of the plugin's bound, so rounding can use at most 10 % of it.
FLOAT32_WELL_CONDITIONED = TOLERANCES["plugin_vs_formula"] / 10

#: Agreement with a Mitsuba built-in (max relative |Mitsuba / ours − 1| of f·cosθ and pdf).
BUILTIN_TOLERANCE = 1e-4
#: At alpha ≤ this, Mitsuba's float32 loses digits in D's steep peak (the rounding of h alone
#: costs ~1e-4 at alpha = 0.01), so the bound there is BUILTIN_STEEP_TOLERANCE.
BUILTIN_STEEP_ALPHA = 0.01
BUILTIN_STEEP_TOLERANCE = 1e-3

#: |furnace render's mean signed bias − the bias its own albedo predicts|: the signed mean's
#: Monte Carlo noise is ~3e-4 at 4096 spp over ~500 px, and interpolating the albedo in μ
#: between FURNACE_PREDICTION_MUS nodes adds up to ~1e-3.
FURNACE_PREDICTION = 2e-3


def sidak_level(family_level: float, tests: int) -> float:
    """The per-test significance that keeps the false-alarm rate of ``tests`` independent tests at
    ``family_level`` (Šidák: 1 − (1 − α)^(1/m)), as ``mitsuba.chi2.ChiSquareTest.run`` computes it."""
    return 1.0 - (1.0 - family_level) ** (1.0 / max(int(tests), 1))


def chi2_level(tests: int) -> float:
    """The p-value each of ``tests`` χ² tests must reach: :func:`sidak_level` of the χ² tolerance."""
    return sidak_level(TOLERANCES["chi2_pvalue"], tests)


def builtin_tolerance(model) -> float:
    """The bound of :func:`brdfkit.validate.builtin.builtin_agreement` for ``model``."""
    alpha = model.params().get("alpha")
    return BUILTIN_STEEP_TOLERANCE if alpha is not None and alpha <= BUILTIN_STEEP_ALPHA else BUILTIN_TOLERANCE


@dataclass(frozen=True)
class Size:
    """How much work each measurement does: :data:`QUICK` for ``brdfkit validate``, :data:`FULL` for tests."""

    pairs: int  # random direction pairs (plugin vs formula, reciprocity, built-in agreement: ≥ 10⁴)
    chi2_samples: int  # samples drawn by the χ² test
    chi2_res: int  # χ² histogram rows (columns: twice as many)
    chi2_ires: int  # trapezoid sub-intervals per χ² cell and side (more resolves a lobe cut by the horizon)
    weight_samples: int  # sampled directions for the weight check
    quad_theta: int  # Gauss–Legendre nodes per θ panel of the hemisphere quadrature
    quad_phi: int  # Gauss–Legendre nodes per ring of the hemisphere quadrature
    reject_grid: int  # side of the jittered grid on [0,1)² used to measure P(rejected)
    albedo_views: int  # view angles of the albedo sweep
    furnace_res: int  # furnace image side in pixels
    furnace_spp: int  # furnace samples per pixel


QUICK = Size(pairs=10_000, chi2_samples=200_000, chi2_res=101, chi2_ires=6, weight_samples=20_000, quad_theta=16,
             quad_phi=128, reject_grid=256, albedo_views=6, furnace_res=32, furnace_spp=4096)
FULL = Size(pairs=40_000, chi2_samples=1_000_000, chi2_res=201, chi2_ires=10, weight_samples=50_000, quad_theta=16,
            quad_phi=160, reject_grid=512, albedo_views=9, furnace_res=64, furnace_spp=4096)

SIZES: dict[str, Size] = {"quick": QUICK, "full": FULL}
