"""Sampling of every named case: χ² goodness of fit, weight = f·cosθ/pdf, ∫pdf + P(rejected) = 1.

χ² uses ``mitsuba.chi2.ChiSquareTest`` on the Mitsuba plugin (the sampler a path tracer sees),
with a Šidák-corrected significance so that the whole module's false-alarm rate is 1 %.
Seeds are fixed, so a pass or fail reproduces.
"""

import math

import pytest

from brdfkit.brdf import Lambert, Phong, checks as C
from brdfkit.brdf.cases import available_cases

CASES = available_cases()
VIEW_CASES = [(c, deg) for c in CASES for deg in c.views_deg]
VIEW_IDS = [f"{c.name}-{deg:g}deg" for c, deg in VIEW_CASES]
LEVEL = 1.0 - (1.0 - C.TOLERANCES["chi2_pvalue"]) ** (1.0 / len(VIEW_CASES))
_plugins: dict = {}


def _plugin(case):
    if case.name not in _plugins:
        _plugins[case.name] = (case.build(), None)
        model = _plugins[case.name][0]
        _plugins[case.name] = (model, C.load_plugin(model))
    return _plugins[case.name]


def test_the_cases_cover_the_hard_parameters():
    specs = [c.spec for c in CASES]
    assert any(s.get("exponent") == 1000.0 for s in specs)
    assert all(85.0 in c.views_deg for c in CASES)
    if any(s["model"] == "microfacet" for s in specs):
        micro = [s for s in specs if s["model"] == "microfacet"]
        assert {s["distribution"] for s in micro} == {"ggx", "beckmann"}
        assert {s["masking"] for s in micro} == {"separable", "height-correlated"}
        assert any(s["alpha"] == 0.02 for s in micro) and any(s.get("kd") for s in micro)


@pytest.mark.slow
@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_chi2(case, deg):
    model, plugin = _plugin(case)
    test = C.chi2_test(model, theta_v=math.radians(deg), size=C.FULL, plugin=plugin)
    assert not test.fail, test.messages
    assert test.p_value >= LEVEL, test.messages


def test_chi2_rejects_a_wrong_pdf():
    """The χ² machinery has power: Lambert's sampler against a pdf reshaped by up to 30 % fails."""

    class Tilted(Lambert):
        def _pdf(self, ops, l, v):
            # ∫ cosθ/π (0.7 + 0.6 cos²θ) dω = 0.7 + 0.6/2 = 1: still normalised, wrong in shape by up to 30 %.
            return super()._pdf(ops, l, v) * (0.7 + 0.6 * ops.z(l) ** 2)

    from brdfkit.brdf import MODELS

    MODELS["tilted-lambert-test"] = Tilted
    Tilted.model = "tilted-lambert-test"
    try:
        p = C.chi2_pvalue(Tilted(0.5), theta_v=0.3, size=C.QUICK)
    finally:
        del MODELS["tilted-lambert-test"]
    assert p < 1e-6


@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_weight_is_f_cos_over_pdf(case, deg):
    model, plugin = _plugin(case)
    err = C.weight_error(model, theta_v=math.radians(deg), size=C.QUICK, plugin=plugin)
    assert err <= C.TOLERANCES["weight_error"], f"{case.name} at {deg}°: {err:.3e}"


@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_pdf_integrates_to_one_minus_rejected(case, deg):
    model, _ = _plugin(case)
    r = C.pdf_integral(model, theta_v=math.radians(deg), size=C.QUICK)
    assert 0.0 <= r.rejected < 1.0
    assert r.value <= C.TOLERANCES["pdf_integral"], (
        f"{case.name} at {deg}°: ∫pdf = {r.integral:.6f}, P(rejected) = {r.rejected:.6f}")
    if case.model_name == "lambert":
        # A cosine-weighted sampler never goes below the horizon: ∫pdf alone is 1.
        assert r.rejected == 0.0 and abs(r.integral - 1.0) <= C.TOLERANCES["pdf_integral"]


def test_rejected_fraction_is_measured_not_assumed():
    """Phong's lobe at an 85° view spills below the horizon: the rejected share is real and counted."""
    m = Phong(kd=0.0, ks=1.0, exponent=10.0)
    r = C.pdf_integral(m, theta_v=math.radians(85.0), size=C.FULL)
    assert r.rejected > 0.1
    assert abs(r.integral + r.rejected - 1.0) <= C.TOLERANCES["pdf_integral"]
    assert abs(r.integral - 1.0) > 0.1  # ∫pdf alone is not 1 here
