"""Evidence against Mitsuba 3's C++ ``roughconductor``, through the check ``brdfkit validate`` runs.

:func:`brdfkit.validate.builtin.builtin_agreement` compares our numpy f·cosθ and pdf, and our
plugin's eval, with Mitsuba's ``eval(ctx, si, wo)`` (f·cosθ, ``si.wi`` the view = our v, ``wo``
the light = our l) and ``pdf`` at ≥ 10⁴ direction pairs, rounded to float32 first so both sides
see the same inputs: a third uniform, a third grazing, a third drawn from our sampler so the
narrow lobes at alpha = 0.01 are well covered.  Beckmann uses ``smith="walter-rational"``, the G1
approximation Mitsuba's ``smith_g1`` uses; the exact-Λ default is measured against it below.
"""

import pytest

from brdfkit.brdf.fresnel import Conductor
from brdfkit.brdf.microfacet import Microfacet
from brdfkit.validate.builtin import BUILTIN_F_MIN, builtin_agreement, mitsuba_builtin
from brdfkit.validate.tolerances import FULL, QUICK, builtin_tolerance

ETA = [0.143, 0.374, 1.442]  # gold, roughly (Rec.709 primaries)
K = [3.983, 2.385, 1.603]
#: Mitsuba's Beckmann G1 is Walter's rational fit, documented < 0.35 % from the exact one;
#: f carries G1 twice (separable masking), so the exact model may differ by twice that.
WALTER_G1_ERROR = 0.0035


def _model(distribution: str, alpha: float, smith: str | None = None) -> Microfacet:
    if smith is None:
        smith = "walter-rational" if distribution == "beckmann" else "exact"
    return Microfacet(distribution, alpha, Conductor(ETA, K), masking="separable", smith=smith)


CASES = [(d, a) for d in ("ggx", "beckmann") for a in (0.01, 0.1, 0.5, 1.0)]


@pytest.mark.parametrize("distribution,alpha", CASES)
def test_numpy_formula_and_plugin_equal_roughconductor(distribution, alpha):
    model = _model(distribution, alpha)
    assert mitsuba_builtin(model)["type"] == "roughconductor"
    r = builtin_agreement(model, size=FULL)
    print(f"\n{distribution} alpha={alpha}: {r}")
    assert r.value <= builtin_tolerance(model), r
    # The comparison is not vacuous: most pairs, and plenty of grazing ones, are compared ...
    assert r.compared >= 0.25 * FULL.pairs and r.grazing >= 0.08 * FULL.pairs, r
    # ... and where f ≤ BUILTIN_F_MIN neither side holds anything large.
    assert r.negligible_max <= 10 * BUILTIN_F_MIN, r


@pytest.mark.parametrize("alpha", [0.1, 0.5, 1.0])
def test_the_check_sees_the_exact_smith_differ_from_roughconductor_by_walters_approximation(alpha):
    # Measured, not hidden: our default exact Λ against the built-in of the rational-G1 model.  The
    # check has the power to see a 0.35 % term (> its 1e-4 bound), and the difference is bounded as documented.
    exact = _model("beckmann", alpha, smith="exact")
    assert mitsuba_builtin(exact) is None  # no built-in computes the exact Λ
    r = builtin_agreement(exact, size=FULL, seed=3, builtin=mitsuba_builtin(_model("beckmann", alpha)))
    print(f"\nbeckmann exact Λ vs roughconductor, alpha={alpha}: {r}")
    assert builtin_tolerance(exact) < r.eval_rel < 2 * WALTER_G1_ERROR + 1e-4, r


def test_a_model_without_a_builtin_is_refused():
    with pytest.raises(ValueError, match="no Mitsuba built-in computes this model"):
        builtin_agreement(Microfacet("ggx", 0.1, Conductor(ETA, K), kd=0.5), size=QUICK)


def test_a_compensated_conductor_has_no_builtin():
    # Mitsuba's roughconductor is single scattering: a Kulla–Conty lobe on top is not what it computes.
    plain = Microfacet("ggx", 0.3, Conductor(ETA, K))
    assert mitsuba_builtin(plain)["type"] == "roughconductor"
    assert mitsuba_builtin(Microfacet("ggx", 0.3, Conductor(ETA, K), multiple_scattering="kulla-conty")) is None
