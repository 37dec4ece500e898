"""Plugins = formulas: every case evaluated through its Mitsuba plugin equals the numpy formula.

Mitsuba runs in float32, the formula in float64.  How float32 is separated
(:func:`brdfkit.validate.plugin.plugin_vs_formula`): the float64 formula sees the float32-rounded
inputs; the conversion (wi/wo, the cosine, the spec round trip) is measured everywhere against
the same public kernels traced directly with Dr.Jit; values are compared with float64 wherever
float32 rounding is estimated below a tenth of the bound.
"""

import functools
import json
import math

import numpy as np
import pytest

from brdfkit.backend import mitsuba
from brdfkit.brdf import MODELS, Lambert, Phong
from brdfkit.brdf.mitsuba_plugin import _plugin_class, register
from brdfkit.brdf.ops import drjit_ops
from brdfkit.validate.cases import select_cases
from brdfkit.validate.mitsuba_calls import load_plugin
from brdfkit.validate.plugin import plugin_vs_formula
from brdfkit.validate.tolerances import FULL, QUICK, TOLERANCES

CASES = select_cases()
#: For each kernel family some case compares at least this share of its values with float64 at
#: the bound.  (A sharp lobe compares none: cos^1000 turns one float32 ulp of its cosine into
#: 1.2e-4; there every value is held to float32_rounding instead.)
MIN_COMPARED_SHARE = 0.4


@functools.lru_cache(maxsize=None)
def _agreement(name: str):
    return plugin_vs_formula(next(c for c in CASES if c.name == name).build(), size=FULL)


def _family(case) -> str:
    return case.model_name + ("-" + case.spec["distribution"] if "distribution" in case.spec else "")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_plugin_equals_formula(case):
    r = _agreement(case.name)
    assert r.value <= TOLERANCES["plugin_vs_formula"], r
    assert r.rounding_ratio <= TOLERANCES["float32_rounding"], r
    assert r.compared + r.ill_conditioned == r.significant > 0, r


@pytest.mark.parametrize("family", sorted({_family(c) for c in CASES}))
def test_the_float64_comparison_is_not_vacuous_for_any_kernel_family(family):
    shares = {c.name: _agreement(c.name).compared / _agreement(c.name).significant
              for c in CASES if _family(c) == family}
    assert max(shares.values()) >= MIN_COMPARED_SHARE, shares


@pytest.mark.parametrize("theta_deg", [0, 10, 30, 60, 80, 89])
def test_lambert_plugin_eval_is_albedo_cos_over_pi(theta_deg):
    """As Mitsuba's test_diffuse.py: eval returns f·cosθ, with wo the light and si.wi the viewer."""
    mi = mitsuba()
    import drjit as dr

    bsdf = load_plugin(Lambert(0.5))
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(0.3, 0.0, math.sqrt(1 - 0.09))
    th = math.radians(theta_deg)
    wo = mi.Vector3f(math.sin(th), 0.0, math.cos(th))
    got = np.array(bsdf.eval(mi.BSDFContext(), si, wo)).ravel()
    np.testing.assert_allclose(got, 0.5 * math.cos(th) / math.pi, rtol=1e-6)
    # Below the horizon: exactly 0 both ways.
    wo_below = mi.Vector3f(math.sin(th), 0.0, -math.cos(th) - 1e-3)
    assert np.all(np.array(bsdf.eval(mi.BSDFContext(), si, wo_below)) == 0)


# --- the check has power: plugins with the conversion mistakes it exists to catch ------------------

def _broken_plugin(name: str, model, eval_, pdf):
    """A plugin whose ``eval``/``pdf`` are replaced by ``eval_(model, ops, si, wo)`` / ``pdf(...)``."""
    mi = mitsuba()
    ops = drjit_ops()
    register()
    base = _plugin_class(ops)

    class Broken(base):
        def eval(self, ctx, si, wo, active=True):
            return eval_(self.model, ops, si, wo)

        def pdf(self, ctx, si, wo, active=True):
            return pdf(self.model, ops, si, wo)

    mi.register_bsdf(name, lambda props: Broken(props))
    return mi.load_dict({"type": name, "spec": json.dumps(model.to_spec(), sort_keys=True)})


CONVERSION_MISTAKES = {
    # Mitsuba's si.wi is the viewer: passing it as the light swaps l and v.
    "wi-wo-swapped": (lambda m, ops, si, wo: m.f_cos(ops, si.wi, wo),
                      lambda m, ops, si, wo: m.density(ops, si.wi, wo)),
    # Mitsuba's eval carries the cosine of the light direction.
    "cosine-missing": (lambda m, ops, si, wo: m.f_cos(ops, wo, si.wi) / ops.maximum(wo.z, 1e-6),
                       lambda m, ops, si, wo: m.density(ops, wo, si.wi)),
    "cosine-of-the-view": (lambda m, ops, si, wo: m.f_cos(ops, wo, si.wi) * si.wi.z / ops.maximum(wo.z, 1e-6),
                           lambda m, ops, si, wo: m.density(ops, wo, si.wi)),
}


@pytest.mark.parametrize("mistake", list(CONVERSION_MISTAKES))
def test_a_plugin_with_a_conversion_mistake_fails_the_check(mistake):
    # A non-reciprocal (classic) form, so that swapping l and v changes f, not only the cosine.
    model = Phong(kd=0.2, ks=0.7, exponent=20.0, form="classic")
    eval_, pdf = CONVERSION_MISTAKES[mistake]
    broken = _broken_plugin(f"brdfkit-{mistake}-test", model, eval_, pdf)
    right = plugin_vs_formula(model, size=QUICK)
    wrong = plugin_vs_formula(model, size=QUICK, plugin=broken)
    assert right.value <= TOLERANCES["plugin_vs_formula"], right
    # O(1) wrong, not a rounding-sized miss: the check reads at least 10 % where the bound is 1e-5.
    assert wrong.value > 0.1 and wrong.conversion_rel > 0.1, wrong
    assert wrong.rounding_ratio > TOLERANCES["float32_rounding"], wrong


# --- ... and a Dr.Jit kernel that computes something else is not excused as "rounding" -------------

class _DrJitOffLambert(Lambert):
    """A Dr.Jit path 1e-4 off the numpy one (a wrong constant in a Dr.Jit-only branch, say)."""

    model = "drjit-off-lambert-test"

    def _eval(self, ops, l, v):
        f = super()._eval(ops, l, v)
        return f * (1.0 + 1e-4) if ops.name == "drjit" else f


class _DrJitOffPhong(Phong):
    """The same for a lobe of exponent 1000, whose every value float32 sets apart: 1 % off."""

    model = "drjit-off-phong-test"

    def _eval(self, ops, l, v):
        f = super()._eval(ops, l, v)
        return f * (1.0 + 1e-2) if ops.name == "drjit" else f


@pytest.mark.parametrize("cls,kwargs", [(_DrJitOffLambert, dict(albedo=0.5)),
                                        (_DrJitOffPhong, dict(kd=0.0, ks=1.0, exponent=1000.0))],
                         ids=["lambert-1e-4", "phong-n1000-1e-2"])
def test_a_dr_jit_kernel_that_differs_from_the_formula_fails(cls, kwargs, monkeypatch):
    monkeypatch.setitem(MODELS, cls.model, cls)
    r = plugin_vs_formula(cls(**kwargs), size=QUICK)
    assert r.conversion_rel == 0.0  # the plugin converts right: it is the kernel that is off
    assert r.value > TOLERANCES["plugin_vs_formula"] or r.rounding_ratio > TOLERANCES["float32_rounding"], r
