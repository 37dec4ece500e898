"""Evidence against Mitsuba 3's C++ ``roughconductor``: our numpy formula and our plugin (to_mitsuba).

Mitsuba's ``eval(ctx, si, wo)`` returns f·cosθ with ``si.wi`` the view (our v) and ``wo`` the light
(our l); ``pdf`` is the solid-angle density of its visible-normal sampler.  Each case uses ≥ 10⁴
direction pairs, rounded to float32 first so both sides see the same inputs: a third uniform, a
third grazing (cosθ of l, v or both log-uniform in [1e-4, 0.1]), a third drawn from our sampler so
the narrow lobes at alpha = 0.01 are well covered.  Beckmann uses ``smith="walter-rational"``, the
G1 approximation Mitsuba's ``smith_g1`` uses; the exact-Λ default is measured against it below.
"""

import numpy as np
import pytest

from brdfkit.backend import mitsuba
from brdfkit.brdf.checks import agreement_pairs, mitsuba_builtin
from brdfkit.brdf.checks import mitsuba_eval_pdf as _mitsuba_eval_pdf
from brdfkit.brdf.fresnel import Conductor
from brdfkit.brdf.microfacet import Microfacet
from brdfkit.brdf.mitsuba_plugin import to_mitsuba

ETA = [0.143, 0.374, 1.442]  # gold, roughly (Rec.709 primaries)
K = [3.983, 2.385, 1.603]
N_PAIRS = 12_000
F_MIN = 1e-6  # compare where f exceeds this (1/sr), as the issue asks


def _tolerance(alpha: float) -> float:
    # Mitsuba evaluates in float32; at alpha = 0.01 D is so steep that h's rounding alone costs ~1e-4.
    return 1e-3 if alpha <= 0.01 else 1e-4


def _roughconductor(distribution: str, alpha: float):
    model = Microfacet(distribution, alpha, Conductor(ETA, K), masking="separable", smith="walter-rational"
                       if distribution == "beckmann" else "exact")
    return mitsuba().load_dict(mitsuba_builtin(model))


def _max_rel(a, b, where):
    return float(np.max(np.abs(a[where] / b[where] - 1.0))) if np.any(where) else 0.0


CASES = [(d, a) for d in ("ggx", "beckmann") for a in (0.01, 0.1, 0.5, 1.0)]


@pytest.mark.parametrize("distribution,alpha", CASES)
def test_numpy_formula_and_plugin_equal_roughconductor(distribution, alpha):
    model = Microfacet(distribution, alpha, Conductor(ETA, K), masking="separable",
                       smith="walter-rational" if distribution == "beckmann" else "exact")
    l, v = agreement_pairs(model, N_PAIRS)
    assert len(l) >= 10_000
    ref, ref_pdf = _mitsuba_eval_pdf(_roughconductor(distribution, alpha), l, v)
    plug, plug_pdf = _mitsuba_eval_pdf(mitsuba().load_dict(to_mitsuba(model)), l, v)
    f = model.eval(l=l, v=v)
    ours = f * l[:, 2:3]  # Mitsuba's eval carries the cosine
    cmp = f > F_MIN
    # The comparison is not vacuous: most pairs, and plenty of grazing ones, are compared.
    grazing = np.minimum(l[:, 2], v[:, 2]) < 1e-2
    assert cmp.any(axis=-1).sum() >= 3000 and (cmp.any(axis=-1) & grazing).sum() >= 1000
    tol = _tolerance(alpha)
    err_formula = _max_rel(ref, ours, cmp)
    err_plugin = _max_rel(plug, ref, cmp)
    err_plugin_formula = _max_rel(plug, ours, cmp)
    pdf = model.pdf(l=l, v=v)
    cmp_pdf = pdf > F_MIN
    err_pdf = _max_rel(ref_pdf, pdf, cmp_pdf)
    print(f"\n{distribution} alpha={alpha}: compared {cmp.any(-1).sum()} of {len(l)} pairs; max rel "
          f"|mitsuba/numpy - 1| = {err_formula:.2e}, |plugin/mitsuba - 1| = {err_plugin:.2e}, "
          f"|plugin/numpy - 1| = {err_plugin_formula:.2e}, pdf {err_pdf:.2e} (tol {tol:g})")
    assert err_formula <= tol
    assert err_plugin <= tol
    assert err_plugin_formula <= tol
    assert err_pdf <= tol
    # Where f ≤ F_MIN, neither side holds anything large.
    assert np.all(ref[~cmp] <= 1e-5) and np.all(ours[~cmp] <= 1e-5)


@pytest.mark.parametrize("alpha", [0.1, 0.5, 1.0])
def test_exact_beckmann_smith_differs_from_roughconductor_by_walters_approximation(alpha):
    # Measured, not hidden: our default exact Λ vs Mitsuba's rational G1 (documented as < 0.35 %,
    # twice that for G1·G1).  The difference is real (> 1e-4), and bounded as documented.
    model = Microfacet("beckmann", alpha, Conductor(ETA, K))
    l, v = agreement_pairs(model, 10_000, seed=3)
    ref, _ = _mitsuba_eval_pdf(_roughconductor("beckmann", alpha), l, v)
    f = model.eval(l=l, v=v)
    cmp = f > F_MIN
    err = _max_rel(ref, f * l[:, 2:3], cmp)
    print(f"\nbeckmann exact Λ vs roughconductor, alpha={alpha}: max rel {err:.2e}")
    assert 1e-4 < err < 2 * 0.0035 + 1e-4
