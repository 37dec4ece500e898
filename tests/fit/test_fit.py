"""brdfkit.fit: the BRDF-space fit against known answers and an independent dense search; the API."""

from __future__ import annotations


import numpy as np
import pytest

import brdfkit
from brdfkit.brdf import from_spec
from brdfkit.errors import UserError
from brdfkit.fit import STAND_INS, FitResult, fit, stand_ins
from brdfkit.fit.models import stand_in
from brdfkit.fit.solve import box_lsq


def test_box_lsq_matches_a_grid_over_the_box():
    rng = np.random.default_rng(3)
    g = np.linspace(0.0, 1.0, 201)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    for _ in range(20):
        A = rng.normal(size=(6, 2))
        G, r = A.T @ A, A.T @ rng.normal(size=6) * 2.0
        theta = box_lsq(G, r)
        best = np.min(np.einsum("ni,ij,nj->n", grid, G, grid) - 2 * grid @ r)
        assert np.all((theta >= 0) & (theta <= 1))
        assert theta @ G @ theta - 2 * r @ theta <= best + 1e-12


@pytest.mark.parametrize("truth, model, key", [
    ("ggx:alpha=0.3,kd=0.2,fresnel.type=schlick,fresnel.f0=0.04", "ggx", "alpha"),
    ("beckmann:alpha=0.15,kd=0.1,fresnel.type=schlick,fresnel.f0=0.6", "beckmann", "alpha"),
    ("blinn-phong:exponent=40,kd=0.3,ks=0.2", "blinn-phong", "exponent"),
    ("phong:exponent=12,kd=0.1,ks=0.5,form=classic", "phong:form=classic", "exponent"),
])
def test_a_model_fitted_to_itself_comes_back(truth, model, key):
    r = fit(model, to=truth)
    t = from_spec(r.truth)
    assert r.fitted[key] == pytest.approx(getattr(t, key), rel=1e-3)
    assert r.residual < 1e-4
    assert from_spec(r.parameters) == r.brdf  # a valid spec


def test_a_colour_is_fitted_per_channel():
    r = fit("lambert", to="lambert:albedo=0.8,0.5,0.2")
    assert r.fitted["albedo"] == pytest.approx([0.8, 0.5, 0.2], abs=1e-9)


def test_fixed_parameters_stay_fixed():
    r = fit("blinn-phong:kd=0.2,ks=0.8", to="ggx:roughness=0.3,kd=0.2,fresnel.type=one")
    assert set(r.fitted) == {"exponent"}
    assert r.parameters["kd"] == [0.2] * 3 and r.parameters["ks"] == [0.8] * 3


@pytest.mark.slow
def test_folk_rules():
    r = fit("blinn-phong", to="ggx:alpha=0.3,kd=0.2")
    assert r.folk_values == pytest.approx({"exponent": 2 / 0.3**2 - 2, "kd": 0.2, "ks": 0.04})
    assert fit("phong", to="ggx:alpha=0.3,kd=0.2").folk_values["exponent"] == pytest.approx((2 / 0.3**2 - 2) / 4)
    assert fit("beckmann", to="ggx:alpha=0.3,kd=0.2").folk_values["alpha"] == pytest.approx(0.3)
    lam = fit("lambert", to="ggx:alpha=0.3,kd=0.2")
    assert lam.folk_values["albedo"] == pytest.approx(float(from_spec(lam.truth).directional_albedo(0.0)[0]))
    assert fit("ggx", to="lambert:albedo=0.5").folk is None


@pytest.mark.slow
def test_the_fit_is_never_worse_than_the_folk_rule():
    for res in stand_ins("ggx:alpha=0.3,kd=0.2", models=("phong:form=classic", "blinn-phong", "beckmann")):
        assert res.folk_residual is not None and res.residual <= res.folk_residual + 1e-9


def test_stand_ins_and_json():
    results = stand_ins("ggx:alpha=0.4,kd=0.1", models=("lambert", "blinn-phong"))
    assert [r.model for r in results] == ["lambert", "blinn-phong"]
    data = results[1].to_json()
    for key in ("model", "parameters", "residual", "space", "folk", "folk_residual", "evaluations", "seconds"):
        assert key in data
    assert isinstance(results[1], FitResult) and set(STAND_INS) >= {"lambert", "ggx", "beckmann"}


def test_brdfkit_fit_is_callable_after_import():
    import brdfkit.fit as package

    assert callable(brdfkit.fit) and callable(package)
    assert brdfkit.fit("lambert", to="lambert:albedo=0.3").fitted["albedo"] == pytest.approx(0.3)


@pytest.mark.parametrize("model, to, match", [
    ("nope", "ggx", "unknown model"),
    ("ggx", "ggx:alpha=-1", "alpha"),
    ("ggx:multiple_scattering=kulla-conty", "ggx", "single-scattering"),
    ("blinn-phong", 3, "expected a BRDF"),
])
def test_bad_input_is_a_user_error(model, to, match):
    with pytest.raises(UserError, match=match):
        fit(model, to=to)
    with pytest.raises(UserError, match="space"):
        fit("ggx", to="ggx", space="texture")


def test_a_fit_in_brdf_space_is_fast():
    r = fit("blinn-phong", to="ggx:alpha=0.3,kd=0.2")
    assert r.evaluations < 40  # the 1-D search, not a search over every parameter


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.1, 0.3, 0.6])
@pytest.mark.parametrize("model", ["blinn-phong", "phong", "beckmann"])
def test_the_fit_agrees_with_a_dense_search(alpha, model):
    from brute_force import dense_search  # tests/fit/brute_force.py

    truth = f"ggx:alpha={alpha},kd=0.2"
    r = fit(model, to=truth)
    x, linear, residual = dense_search(model, from_spec(r.truth), points=32, refine=(0.2, 0.02), fine=11)
    s = stand_in(model)
    assert r.fitted[s.search] == pytest.approx(x, rel=0.01)
    for key, value in linear.items():
        assert r.fitted[key] == pytest.approx(value, abs=0.01)
    assert r.residual <= residual * (1 + 1e-6)
