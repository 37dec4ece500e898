"""Checks Phong and Blinn-Phong share, each run for every form of both: the horizon, the plugin,
single-lobe and black materials in float32, and the classic forms' exact lack of reciprocity.
Model-specific closed forms, normalisations and samplers are in test_phong.py / test_blinn_phong.py."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _lobe_checks import direction, plugin_eval_pdf_sample, random_upper, well_conditioned
from brdfkit.brdf import BlinnPhong, Phong

KD, KS = np.array([0.2, 0.3, 0.1]), np.array([0.5, 0.4, 0.7])
U_EDGE = 1.0 - 2.0**-24  # the largest float32 below 1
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


@pytest.mark.parametrize("cls,form", MODEL_FORMS, ids=IDS)
def test_plugin_eval_pdf_and_sample_equal_the_formula(cls, form):
    m = cls(KD, KS, 25.0, form=form)
    rng = np.random.default_rng(7)
    l, v, u = random_upper(rng, 4000), random_upper(rng, 4000), rng.random((4000, 2)).astype(np.float32)
    val, pdf, wo, w, bpdf = plugin_eval_pdf_sample(m, l, v, u)
    good = well_conditioned(m, l, v)
    # Mitsuba's eval is f·cosθ_l with the light direction as wo and si.wi = our v.
    np.testing.assert_allclose(val[good], (m.eval(l=l, v=v) * l[:, 2:])[good], rtol=1e-4)
    np.testing.assert_allclose(pdf[good], m.pdf(l=l, v=v)[good], rtol=1e-4)
    s = m.sample(v=v, u=u.astype(np.float64))
    ok = (bpdf > 0) & (s.pdf > 0)
    assert ok.mean() > 0.5
    np.testing.assert_allclose(wo[ok], s.l[ok], atol=2e-4)
    np.testing.assert_allclose(w[ok], s.weight[ok], rtol=2e-3)


@pytest.mark.parametrize("cls", [Phong, BlinnPhong])
@pytest.mark.parametrize("kd,ks", [(0.0, 0.5), (0.5, 0.0), (0.0, 0.0)], ids=["specular-only", "diffuse-only", "black"])
def test_single_lobe_and_black_materials_sample_finitely_in_float32(cls, kd, ks):
    # One lobe with probability 1 sends pick_lobe's other uniform to ±inf; that lane must be discarded cleanly.
    m = cls(kd, ks, 50.0)
    rng = np.random.default_rng(9)
    l, v = random_upper(rng, 2000), random_upper(rng, 2000)
    u = rng.random((2000, 2)).astype(np.float32)
    u[:2] = [[0.0, 0.0], [U_EDGE, U_EDGE]]
    results = plugin_eval_pdf_sample(m, l, v, u)
    assert all(np.all(np.isfinite(x)) for x in results)
    val, _, _, w, bpdf = results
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
