"""Checks Phong and Blinn-Phong share, each run for every form of both: the horizon, the plugin,
single-lobe and black materials in float32, and the classic forms' exact lack of reciprocity.
Model-specific closed forms, normalisations and samplers are in test_phong.py / test_blinn_phong.py."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdfkit.brdf import BlinnPhong, Phong
from brdfkit.brdf.hemisphere import direction, upper_directions
from brdfkit.validate.mitsuba_calls import bsdf_eval_pdf, bsdf_sample, load_plugin
from brdfkit.validate.pairs import round_to_float32
from brdfkit.validate.plugin import plugin_vs_formula
from brdfkit.validate.tolerances import QUICK, TOLERANCES

KD, KS = np.array([0.2, 0.3, 0.1]), np.array([0.5, 0.4, 0.7])
U_EDGE = 1.0 - 2.0**-24  # the largest float32 below 1
#: The plugin's sampled direction against numpy's from the same three numbers: float32 rounding of
#: a warped direction at exponent 25 (a few ulps of sinθ near the lobe axis, ~1e-6), with margin.
SAMPLE_DIRECTION_ATOL = 2e-4
#: ... and its weight f·cosθ/pdf, where both accept: float32 f and pdf of the same cosine.
SAMPLE_WEIGHT_RTOL = 2e-3
MODEL_FORMS = [(Phong, "normalized"), (Phong, "classic"),
               (BlinnPhong, "normalized"), (BlinnPhong, "approx"), (BlinnPhong, "classic")]
IDS = [f"{cls.model}-{form}" for cls, form in MODEL_FORMS]


@pytest.mark.parametrize("cls,form", MODEL_FORMS, ids=IDS)
@pytest.mark.parametrize("l,v", [([0, 0, -1], [0, 0, 1]), ([0, 0, 1], [0.6, 0, -0.8]), ([1, 0, 0], [0, 0, 1]),
                                 ([0, 0, 1], [0, 1, 0]), ([0.6, 0, 0.8], [-0.6, 0, -0.8]), ([1, 0, 0], [-1, 0, 0])])
def test_below_or_on_the_horizon_is_exactly_zero(cls, form, l, v):
    m = cls(1.0, 1.0, 3.0, form=form)
    assert np.all(m.eval(l=l, v=v) == 0.0)
    assert m.pdf(l=l, v=v) == 0.0


def _float32_pairs(n: int, seed: int):
    """Uniform pairs on the upper hemisphere (no grazing share), rounded to float32 so both paths see the same."""
    rng = np.random.default_rng(seed)
    return round_to_float32(upper_directions(n, rng)), round_to_float32(upper_directions(n, rng))


@pytest.mark.parametrize("cls,form", MODEL_FORMS, ids=IDS)
def test_plugin_eval_pdf_and_sample_equal_the_formula(cls, form):
    m = cls(KD, KS, 25.0, form=form)
    r = plugin_vs_formula(m, size=QUICK)
    assert r.value <= TOLERANCES["plugin_vs_formula"] and r.rounding_ratio <= TOLERANCES["float32_rounding"], r
    # The sampler: the same three numbers (lobe, then direction) give the same sample both ways.
    l, v = _float32_pairs(4000, seed=7)
    u = round_to_float32(np.random.default_rng(7).random((4000, 3)))
    wo, w, bpdf = bsdf_sample(load_plugin(m), v, u)
    s = m.sample(v=v, u=u)
    ok = (bpdf > 0) & (s.pdf > 0)
    assert ok.mean() > 0.5
    np.testing.assert_allclose(wo[ok], s.l[ok], atol=SAMPLE_DIRECTION_ATOL)
    np.testing.assert_allclose(w[ok], s.weight[ok], rtol=SAMPLE_WEIGHT_RTOL)
    # Both lobes were drawn, each exactly where the lobe number chose it.
    assert 0 < (u[:, 0] < m.p_diffuse).mean() < 1


@pytest.mark.parametrize("cls", [Phong, BlinnPhong])
@pytest.mark.parametrize("kd,ks", [(0.0, 0.5), (0.5, 0.0), (0.0, 0.0)], ids=["specular-only", "diffuse-only", "black"])
def test_single_lobe_and_black_materials_sample_finitely_in_float32(cls, kd, ks):
    # One lobe with probability 1: the lobe number must never reach the other lobe, at the edges either.
    m = cls(kd, ks, 50.0)
    l, v = _float32_pairs(2000, seed=9)
    u = round_to_float32(np.random.default_rng(9).random((2000, 3)))
    u[:2] = [[0.0, 0.0, 0.0], [U_EDGE, U_EDGE, U_EDGE]]
    bsdf = load_plugin(m)
    val, pdf = bsdf_eval_pdf(bsdf, l, v)
    wo, w, bpdf = bsdf_sample(bsdf, v, u)
    assert all(np.all(np.isfinite(x)) for x in (val, pdf, wo, w, bpdf))
    assert np.all(val >= 0) and np.all(w >= 0) and (bpdf > 0).mean() > 0.8
    if kd == ks == 0:
        assert np.all(val == 0) and np.all(w == 0)


_angles = st.tuples(st.floats(0.0, 1.5707), st.floats(0.0, 2 * math.pi), st.floats(0.0, 1.5707),
                    st.floats(0.0, 2 * math.pi))


@pytest.mark.parametrize("cls", [Phong, BlinnPhong])
@settings(max_examples=100, deadline=None)
@given(a=_angles, ks=st.floats(0.01, 1.0), n=st.floats(0.0, 300.0))
def test_classic_violates_reciprocity_by_exactly_the_missing_cosine(cls, a, ks, n):
    # The classic specular f is ks·lobe/cosθ_l: swapping l and v changes it by cosθ_l / cosθ_v.
    l, v = direction(a[0], a[1]), direction(a[2], a[3])
    m = cls(0.0, ks, n, form="classic")
    f, g = m.eval(l=l, v=v)[0], m.eval(l=v, v=l)[0]
    if f > 1e-250:
        assert math.isclose(f * l[2], g * v[2], rel_tol=1e-10)
