"""The planner's measured noise model (issue 20 §1): the log-space fit recovers a known exponent, the
pooled pilot pairs follow the estimator's own rate, and the sample count is chosen from the model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.plan.predict import (NOISE_EXPONENTS, PLAN_METRICS, NoiseModel, fit_noise, model_from_pairs,
                                  noise_pairs)


def _points(a, beta, scatter, seed):
    """Pilot-like measurements: 4 at 16 spp, 2 at 32, 1 at 64, with lognormal scatter."""
    rng = np.random.default_rng(seed)
    spps = [16] * 4 + [32] * 2 + [64]
    return [(n, a * n ** -beta * math.exp(scatter * rng.standard_normal())) for n in spps]


def test_the_fit_recovers_the_exponent_and_scale_of_exact_data():
    a, beta, sa, sb, _ = fit_noise(_points(0.05, 0.36, 0.0, 0))
    assert beta == pytest.approx(0.36, abs=1e-9) and a == pytest.approx(0.05, rel=1e-9)
    assert sa == pytest.approx(0.0, abs=1e-9) and sb == pytest.approx(0.0, abs=1e-9)


def test_the_fit_recovers_a_known_exponent_within_its_stated_uncertainty():
    # Over many synthetic pilot sets, the true β lies within 2 σ of the fit about 95 % of the time
    # (a t-distribution with 5 degrees of freedom: ≈ 90 %), and the fit is unbiased.
    hits, betas = 0, []
    for seed in range(400):
        _, beta, _, sb, _ = fit_noise(_points(0.05, 0.36, 0.05, seed))
        betas.append(beta)
        hits += abs(beta - 0.36) <= 2 * sb
    assert 0.85 <= hits / 400 <= 0.97, hits / 400
    assert abs(np.mean(betas) - 0.36) < 0.01


def test_the_fit_needs_two_sample_counts():
    with pytest.raises(ValueError, match="two or more sample counts"):
        fit_noise([(16, 0.1), (16, 0.11), (16, 0.09)])


def _moment_render(truth, spp, rng, sigma=0.2):
    """A synthetic moment render: the mean of ``spp`` Gaussian samples per pixel around ``truth``."""
    from brdfkit.render.moments import _from_moments

    m1 = truth + sigma / math.sqrt(spp) * rng.standard_normal(truth.shape)
    m2 = m1 ** 2 + sigma ** 2
    return _from_moments(m1, m2, spp, False, 0.0, 0.0, 1)


@pytest.mark.slow  # the metrics (FLIP, ΔE2000) on seven pairs: ~5 s with their imports
def test_pooled_pilot_pairs_follow_the_estimators_rate():
    """Eight 16-spp renders of Gaussian noise pooled into pairs at 16, 32 and 64 spp: relMSE of pure
    noise falls as spp^−1, so the fitted relMSE exponent is 1 within its uncertainty."""
    rng = np.random.default_rng(3)
    truth = np.full((32, 32, 3), 0.5)
    renders = [_moment_render(truth, 16, rng) for _ in range(8)]
    pairs = noise_pairs(renders, np.ones((32, 32), dtype=bool), 0.0)
    assert {k: len(v) for k, v in pairs.items()} == {16: 4, 32: 2, 64: 1}
    model = model_from_pairs(pairs, 1e-3, {"pilot": "synthetic"})
    assert abs(model.beta["relmse"] - 1.0) <= max(3 * model.sigma_beta["relmse"], 0.05), model.beta
    assert model.evidence["measured"]["relmse"]["64"] and set(model.a) == set(PLAN_METRICS)


def _model(a, beta, sigma_beta=0.0):
    m = {k: a for k in PLAN_METRICS}
    return NoiseModel(m, {k: beta for k in PLAN_METRICS}, 1e-3, {k: 0.0 for k in PLAN_METRICS},
                      {k: sigma_beta for k in PLAN_METRICS}, {k: 0.0 for k in PLAN_METRICS})


def test_the_spp_is_chosen_from_the_measured_exponent():
    # 0.05·spp^−0.36 ≤ 0.01 needs spp ≥ 5^(1/0.36) ≈ 87.5 → 128; the textbook β = 0.5 would say 25 → 32.
    assert _model(0.05, 0.36).spp_for("flip_ldr", 0.01) == 128
    assert _model(0.05, NOISE_EXPONENTS["flip_ldr"]).spp_for("flip_ldr", 0.01) == 32
    # The fit's uncertainty widens the prediction away from the pilots, so the choice can only grow.
    uncertain = _model(0.05, 0.36, sigma_beta=0.05)
    assert uncertain.upper(128)["flip_ldr"] > uncertain.at(128)["flip_ldr"]
    assert uncertain.spp_for("flip_ldr", 0.01) >= 128
    chosen = uncertain.spp_for("flip_ldr", 0.01)
    assert uncertain.upper(chosen)["flip_ldr"] <= 0.01 < uncertain.upper(chosen // 2)["flip_ldr"]


def test_no_measurable_noise_predicts_none():
    pairs = {16: [{m: 0.0 for m in PLAN_METRICS}] * 4, 32: [{m: 0.0 for m in PLAN_METRICS}] * 2,
             64: [{m: 0.0 for m in PLAN_METRICS}]}
    model = model_from_pairs(pairs, 1e-3, {})
    assert model.at(2)["flip_ldr"] == 0.0 and model.spp_for("flip_ldr", 0.01) == 2
