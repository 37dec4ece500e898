"""Plugins = formulas: every case evaluated through its Mitsuba plugin equals the numpy formula.

Mitsuba runs in float32, the formula in float64.  How float32 is separated (checks.plugin_vs_formula):
the float64 formula sees the float32-rounded inputs; the conversion (wi/wo, the cosine, the spec
round trip) is measured everywhere against the same kernel called directly with Dr.Jit arrays;
values are compared with float64 at 1e-5 wherever float32 rounding is estimated below 1e-6.
"""

import math

import numpy as np
import pytest

from brdfkit.backend import mitsuba
from brdfkit.brdf import Lambert, Phong, checks as C
from brdfkit.brdf.cases import available_cases

CASES = available_cases()


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_plugin_equals_formula(case):
    r = C.plugin_vs_formula(case.build(), size=C.FULL)
    assert r.conversion_rel <= C.TOLERANCES["plugin_vs_formula"], r
    assert r.eval_rel <= C.TOLERANCES["plugin_vs_formula"] and r.pdf_rel <= C.TOLERANCES["plugin_vs_formula"], r
    # The float64 comparison must not be vacuous: a real share of the values is compared.
    assert r.compared >= 0.0005 * C.FULL.pairs, r


@pytest.mark.parametrize("theta_deg", [0, 10, 30, 60, 80, 89])
def test_lambert_plugin_eval_is_albedo_cos_over_pi(theta_deg):
    """As Mitsuba's test_diffuse.py: eval returns f·cosθ, with wo the light and si.wi the viewer."""
    mi = mitsuba()
    import drjit as dr

    bsdf = C.load_plugin(Lambert(0.5))
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(0.3, 0.0, math.sqrt(1 - 0.09))
    th = math.radians(theta_deg)
    wo = mi.Vector3f(math.sin(th), 0.0, math.cos(th))
    got = np.array(bsdf.eval(mi.BSDFContext(), si, wo)).ravel()
    np.testing.assert_allclose(got, 0.5 * math.cos(th) / math.pi, rtol=1e-6)
    # Below the horizon: exactly 0 both ways.
    wo_below = mi.Vector3f(math.sin(th), 0.0, -math.cos(th) - 1e-3)
    assert np.all(np.array(bsdf.eval(mi.BSDFContext(), si, wo_below)) == 0)


def test_conversion_error_would_be_seen():
    """A plugin that swapped wi and wo would be caught: for a non-reciprocal form the check reads O(1)."""
    m = Phong(kd=0.2, ks=0.7, exponent=20.0, form="classic")
    l, v = C._pairs_for(m, 4000, 0)
    right, swapped = m.eval(l=l, v=v), m.eval(l=v, v=l)
    big = right > 1e-3
    assert np.max(np.abs(swapped - right)[big] / right[big]) > 1e-2
