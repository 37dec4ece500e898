"""Sampling of every named case: χ² goodness of fit, weight = f·cosθ/pdf, ∫pdf + P(rejected) = 1.

χ² uses ``mitsuba.chi2.ChiSquareTest`` on the Mitsuba plugin (the sampler a path tracer sees,
given its lobe sample too), each test at the Šidák level that keeps this module's family of
tests at a 1 % false-alarm rate — the level ``brdfkit validate`` uses for its own family.
Seeds are fixed, so a pass or fail reproduces.
"""

import math

import pytest

from brdfkit.brdf import MODELS, Lambert, Phong
from brdfkit.validate import sampling
from brdfkit.validate.cases import select_cases
from brdfkit.validate.mitsuba_calls import load_plugin
from brdfkit.validate.tolerances import FULL, QUICK, TOLERANCES, chi2_level

CASES = select_cases()
VIEW_CASES = [(c, deg) for c in CASES for deg in c.views_deg]
VIEW_IDS = [f"{c.name}-{deg:g}deg" for c, deg in VIEW_CASES]
LEVEL = chi2_level(len(VIEW_CASES))
_plugins: dict = {}


def _plugin(case):
    if case.name not in _plugins:
        model = case.build()
        _plugins[case.name] = (model, load_plugin(model))
    return _plugins[case.name]


def test_the_cases_cover_the_hard_parameters():
    specs = [c.spec for c in CASES]
    assert any(s.get("exponent") == 1000.0 for s in specs)
    assert all(85.0 in c.views_deg for c in CASES)
    micro = [s for s in specs if s["model"] == "microfacet"]
    assert {s["distribution"] for s in micro} == {"ggx", "beckmann"}
    assert {s["masking"] for s in micro} == {"separable", "height-correlated"}
    assert any(s["alpha"] == 0.02 for s in micro) and any(s.get("kd") for s in micro)
    # Two-lobe samplers, whose lobe choice comes from the sampler's own 1-D sample.
    assert any(c.build().p_diffuse not in (0.0, 1.0) for c in CASES)


@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_chi2(case, deg):
    model, plugin = _plugin(case)
    test = sampling.chi2_test(model, theta_v=math.radians(deg), size=FULL, plugin=plugin)
    assert not test.fail, test.messages
    assert sampling.chi2_pvalue(test) >= LEVEL, test.messages


class _Tilted(Lambert):
    """Lambert's sampler against a pdf reshaped by up to 30 %."""

    model = "tilted-lambert-test"

    def _pdf(self, ops, l, v):
        # ∫ cosθ/π (0.7 + 0.6 cos²θ) dω = 0.7 + 0.6/2 = 1: still normalised, wrong in shape by up to 30 %.
        return super()._pdf(ops, l, v) * (0.7 + 0.6 * ops.z(l) ** 2)


def test_chi2_rejects_a_wrong_pdf(monkeypatch):
    """The χ² machinery has power: a normalised pdf of the wrong shape fails by far."""
    monkeypatch.setitem(MODELS, _Tilted.model, _Tilted)
    p = sampling.chi2_pvalue(sampling.chi2_test(_Tilted(0.5), theta_v=0.3, size=QUICK))
    assert p < 1e-6


class _LobeBlind(Phong):
    """The defect the 1-D lobe sample guards against: the lobe chosen from the direction sample,
    so the lobe and the direction are correlated (u1 < p_diffuse always means a diffuse direction)."""

    model = "lobe-blind-phong-test"

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        return super()._sample_dir(ops, v, u1, u1, u2)


def test_chi2_rejects_a_lobe_choice_that_reuses_the_direction_sample(monkeypatch):
    monkeypatch.setitem(MODELS, _LobeBlind.model, _LobeBlind)
    model = _LobeBlind(kd=0.5, ks=0.5, exponent=20.0)
    assert 0.1 < model.p_diffuse < 0.9
    p = sampling.chi2_pvalue(sampling.chi2_test(model, theta_v=math.radians(30.0), size=QUICK))
    assert p < 1e-6


@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_weight_is_f_cos_over_pdf(case, deg):
    model, plugin = _plugin(case)
    err = sampling.weight_error(model, theta_v=math.radians(deg), size=QUICK, plugin=plugin)
    assert err <= TOLERANCES["weight_error"], f"{case.name} at {deg}°: {err:.3e}"


@pytest.mark.parametrize("case,deg", VIEW_CASES, ids=VIEW_IDS)
def test_pdf_integrates_to_one_minus_rejected(case, deg):
    model, _ = _plugin(case)
    r = sampling.pdf_integral(model, theta_v=math.radians(deg), size=QUICK)
    assert 0.0 <= r.rejected < 1.0
    assert r.value <= TOLERANCES["pdf_integral"], (
        f"{case.name} at {deg}°: ∫pdf = {r.integral:.6f}, P(rejected) = {r.rejected:.6f}")


@pytest.mark.parametrize("case", [c for c in CASES if c.model_name == "lambert"], ids=lambda c: c.name)
@pytest.mark.parametrize("deg", [0.0, 45.0, 85.0])
def test_a_cosine_weighted_sampler_rejects_nothing(case, deg):
    # It never goes below the horizon: ∫pdf alone is 1.
    r = sampling.pdf_integral(case.build(), theta_v=math.radians(deg), size=QUICK)
    assert r.rejected == 0.0 and abs(r.integral - 1.0) <= TOLERANCES["pdf_integral"]


def test_rejected_fraction_is_measured_not_assumed():
    """Phong's lobe at an 85° view spills below the horizon: the rejected share is real and counted."""
    m = Phong(kd=0.0, ks=1.0, exponent=10.0)
    r = sampling.pdf_integral(m, theta_v=math.radians(85.0), size=FULL)
    assert r.rejected > 0.1
    assert r.value <= TOLERANCES["pdf_integral"]
    assert abs(r.integral - 1.0) > 0.1  # ∫pdf alone is not 1 here
