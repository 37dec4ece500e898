"""Lambert: closed forms on a θ sweep (as Mitsuba's test_diffuse.py), horizon, parameter checks."""

import math

import numpy as np
import pytest

from brdfkit.brdf import Lambert, from_spec
from brdfkit.validate.builtin import builtin_agreement, mitsuba_builtin
from brdfkit.validate.tolerances import FULL, builtin_tolerance


def _dir(theta, phi=0.0):
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


@pytest.mark.parametrize("theta_deg", [0, 10, 30, 45, 60, 80, 89, 89.99])
def test_eval_is_albedo_over_pi_on_a_theta_sweep(theta_deg):
    m = Lambert([0.2, 0.5, 0.8])
    l = _dir(math.radians(theta_deg), 0.3)
    v = _dir(math.radians(35.0), 2.0)
    np.testing.assert_allclose(m.eval(l=l, v=v), np.array([0.2, 0.5, 0.8]) / math.pi, rtol=1e-15)
    np.testing.assert_allclose(m.pdf(l=l, v=v), math.cos(math.radians(theta_deg)) / math.pi, rtol=1e-12)


@pytest.mark.parametrize("l,v", [([0, 0, -1], [0, 0, 1]), ([0, 0, 1], [0, 0.6, -0.8]), ([1, 0, 0], [0, 0, 1])])
def test_below_or_on_the_horizon_is_exactly_zero(l, v):
    m = Lambert(1.0)
    assert np.all(m.eval(l=l, v=v) == 0.0)
    assert m.pdf(l=l, v=v) == 0.0


def test_sample_weight_is_albedo_and_directions_are_unit_and_upper():
    m = Lambert([0.1, 0.4, 0.9])
    u = np.random.default_rng(3).random((4096, 2))
    u[:2] = [[0.0, 0.0], [1 - 2**-24, 1 - 2**-24]]
    s = m.sample(v=[0.0, 0.0, 1.0], u=u)
    np.testing.assert_allclose(np.linalg.norm(s.l, axis=-1), 1.0, rtol=1e-12)
    assert np.all(s.l[:, 2] >= 0)
    ok = s.pdf > 0
    assert ok.mean() > 0.999
    np.testing.assert_allclose(s.weight[ok], np.broadcast_to([0.1, 0.4, 0.9], s.weight[ok].shape), rtol=1e-9)
    np.testing.assert_allclose(s.pdf[ok], s.l[ok, 2] / math.pi, rtol=1e-12)
    assert np.all(np.isfinite(s.weight)) and np.all(np.isfinite(s.pdf))


def test_view_below_the_horizon_gives_rejected_samples():
    s = Lambert(0.5).sample(v=[0.0, 0.0, -1.0], u=np.full((8, 2), 0.3))
    assert np.all(s.pdf == 0) and np.all(s.weight == 0)


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), [0.1, 0.2], "red"])
def test_bad_albedo_names_parameter_value_and_range(bad):
    with pytest.raises(ValueError, match=r"albedo: expected 3 numbers in \[0, 1\] \(or one, for grey\)"):
        Lambert(bad)


def test_spec_round_trip_and_spec_errors_name_the_key():
    m = Lambert([0.25, 0.5, 0.75])
    assert from_spec(m.to_spec()) == m
    with pytest.raises(ValueError, match=r"scene.toml: shapes\[0\].material.albedo: expected"):
        from_spec({"model": "lambert", "albedo": -1}, where="scene.toml: shapes[0].material")
    with pytest.raises(ValueError, match=r"material.colour: unknown parameter for model 'lambert'; allowed: albedo"):
        from_spec({"model": "lambert", "colour": 1})
    with pytest.raises(ValueError, match=r"material.model: expected one of"):
        from_spec({"model": "lamburt"})


def test_shapes_broadcast_and_keywords():
    m = Lambert(0.5)
    l = np.tile([0.0, 0.0, 1.0], (4, 5, 1))
    assert m.eval(l=l, v=[0, 0, 1]).shape == (4, 5, 3)
    assert m.pdf(l=l, v=[0, 0, 1]).shape == (4, 5)
    with pytest.raises(ValueError, match=r"l: expected shape \(\.\.\., 3\)"):
        m.eval(l=[0, 1], v=[0, 0, 1])


def test_lambert_equals_mitsubas_diffuse_at_many_random_pairs_grazing_included():
    # Issue 2 §3: ≥ 10⁴ random pairs per case, grazing ones included, max rel error ≤ 1e-4 where f > 1e-6,
    # measured by the check `brdfkit validate` runs (eval as f·cosθ with si.wi = our v, wo = our l; and the pdf).
    model = Lambert([0.2, 0.5, 0.8])
    assert mitsuba_builtin(model)["type"] == "diffuse"
    r = builtin_agreement(model, size=FULL)
    assert r.value <= builtin_tolerance(model), r
    # Every pair lies above the horizon, so every pair is compared, a third of them grazing.
    assert r.compared == FULL.pairs and r.grazing >= FULL.pairs // 4, r


def test_bad_directions_are_refused_with_the_argument_named():
    m = Lambert(0.5)
    up = [0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match=r"l: expected unit directions \(\|l\| = 1 within 1e-05\), "
                                         r"got \[0.0, 0.0, 2.0\] of length 2"):
        m.eval(l=[0.0, 0.0, 2.0], v=up)
    with pytest.raises(ValueError, match=r"v: contains NaN or Inf"):
        m.pdf(l=up, v=[0.0, float("nan"), 1.0])
    with pytest.raises(ValueError, match=r"v: contains NaN or Inf"):
        m.sample(v=[0.0, 0.0, float("inf")], u=[0.5, 0.5])
    with pytest.raises(ValueError, match=r"u: expected numbers in \[0, 1\)"):
        m.sample(v=up, u=[0.5, 1.5])
    # float32 rounding of a unit vector (~1e-7) is not a mistake.
    d = np.array([0.6, 0.0, 0.8], dtype=np.float32).astype(np.float64)
    np.testing.assert_allclose(m.eval(l=d, v=up), 0.5 / math.pi, rtol=1e-15)


def test_builtin_agreement_holds_after_a_spectral_render_left_its_variant():
    # The agreement compares three channels; a spectral variant active from earlier work has four.
    from brdfkit.backend import mitsuba
    from brdfkit.brdf.lambert import Lambert
    from brdfkit.validate.builtin import builtin_agreement
    from brdfkit.validate.tolerances import builtin_tolerance

    mitsuba(spectral=True)
    model = Lambert([0.2, 0.5, 0.8])
    r = builtin_agreement(model)
    assert r.value <= builtin_tolerance(model), r
