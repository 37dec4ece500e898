"""Numeric inputs of every model, numpy and Dr.Jit: finite output for every accepted input, a clear
error for every refused one (issue 8, section 7).

The hard places are swept on purpose: directions within 1e-38 of the horizon (float32 squares and
products underflow there), exactly on it, below it; alpha at Mitsuba's floor 1e-4 and above 1;
exponents up to 10⁶.  hypothesis chooses the batches (a seed and how close to grazing they go);
each Dr.Jit example evaluates thousands of directions through the Mitsuba plugin at once, as a
path tracer would.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfkit.brdf import Phong, from_spec

#: Every model family at its hard parameters, besides the named validation cases.
HARD_SPECS = (
    [{"model": "lambert", "albedo": [0.0, 0.5, 1.0]}]
    + [{"model": m, "kd": 0.3, "ks": 0.6, "exponent": e, "form": f}
       for m, forms in (("phong", ("normalized", "classic")), ("blinn-phong", ("normalized", "approx", "classic")))
       for f in forms for e in (0.0, 1.0, 1e4, 1e6)]
    + [{"model": "microfacet", "distribution": d, "alpha": a, "masking": mk, "kd": kd, "fresnel": fr}
       for d in ("ggx", "beckmann") for a in (1e-4, 0.02, 1.0, 3.0) for mk in ("separable", "height-correlated")
       for kd in (0.0, 0.5) for fr in ({"type": "one"}, {"type": "conductor", "eta": [0.2, 0.4, 1.4], "k": 3.0})]
)


def _grazing_batch(seed: int, log10_min: float, n: int, dtype) -> np.ndarray:
    """``n`` unit directions: cosθ log-uniform in [10^log10_min, 1], a tenth exactly on the horizon,
    a tenth below it."""
    rng = np.random.default_rng(seed)
    z = 10.0 ** rng.uniform(log10_min, 0.0, n)
    z[: n // 10] = 0.0
    z[n // 10: n // 5] *= -1.0
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    s = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1).astype(dtype)


def _finite_non_negative(name, a):
    a = np.asarray(a)
    assert np.all(np.isfinite(a)), f"{name}: {int((~np.isfinite(a)).sum())} non-finite values"
    assert np.all(a >= 0), f"{name}: negative values"


@pytest.mark.parametrize("spec", HARD_SPECS, ids=lambda s: "-".join(str(v) for k, v in s.items() if k != "fresnel"))
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), log10_min=st.floats(-300.0, -1.0))
def test_numpy_kernels_are_finite_everywhere(spec, seed, log10_min):
    model = from_spec(spec)
    l, v = _grazing_batch(seed, log10_min, 2000, np.float64), _grazing_batch(seed + 1, log10_min, 2000, np.float64)
    _finite_non_negative("eval", model.eval(l=l, v=v))
    _finite_non_negative("pdf", model.pdf(l=l, v=v))
    s = model.sample(v=v, u=np.random.default_rng(seed).random((len(v), 3)))
    _finite_non_negative("weight", s.weight)
    _finite_non_negative("sample pdf", s.pdf)
    assert np.all(np.isfinite(s.l))


@pytest.mark.parametrize("spec", HARD_SPECS, ids=lambda s: "-".join(str(v) for k, v in s.items() if k != "fresnel"))
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), log10_min=st.floats(-45.0, -1.0))
def test_drjit_float32_kernels_are_finite_everywhere(mi, spec, seed, log10_min):
    import drjit as dr

    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    bsdf = mi.load_dict(to_mitsuba(from_spec(spec)))
    n = 4096
    l, v = _grazing_batch(seed, log10_min, n, np.float32), _grazing_batch(seed + 1, log10_min, n, np.float32)
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(np.ascontiguousarray(v.T))
    ctx = mi.BSDFContext()
    wo = mi.Vector3f(np.ascontiguousarray(l.T))
    _finite_non_negative("eval", np.array(bsdf.eval(ctx, si, wo)))
    _finite_non_negative("pdf", np.array(bsdf.pdf(ctx, si, wo)))
    u = np.random.default_rng(seed).random((n, 3)).astype(np.float32)
    bs, w = bsdf.sample(ctx, si, mi.Float(u[:, 0]), mi.Point2f(u[:, 1], u[:, 2]))
    _finite_non_negative("weight", np.array(w))
    _finite_non_negative("sample pdf", np.array(bs.pdf))


def test_beckmann_at_the_horizon_is_zero_like_roughconductor(mi):
    """The reported defect: both directions within ~1e-11 of the horizon gave NaN in float32."""
    import drjit as dr

    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    ours = mi.load_dict(to_mitsuba(from_spec({"model": "microfacet", "distribution": "beckmann", "alpha": 0.1,
                                             "fresnel": {"type": "one"}})))
    theirs = mi.load_dict({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.1})
    for z in (1e-12, 1e-20, 1e-30, 0.0):
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wi = mi.Vector3f(1.0, 0.0, z)
        wo = mi.Vector3f(1.0, 0.0, z)
        for bsdf in (ours, theirs):
            assert np.array(bsdf.eval(mi.BSDFContext(), si, wo)).tolist() == [[0.0], [0.0], [0.0]]
        assert np.array(ours.pdf(mi.BSDFContext(), si, wo)).tolist() == [0.0]


@pytest.mark.parametrize("bad, match", [
    ([0.0, 0.0, 2.0], r"l: expected unit directions .* of length 2"),
    ([0.0, 0.0, 0.0], r"l: expected unit directions"),
    ([math.nan, 0.0, 1.0], r"l: contains NaN or Inf"),
    ([math.inf, 0.0, 1.0], r"l: contains NaN or Inf"),
    ([0.0, 1.0], r"l: expected shape \(\.\.\., 3\)"),
    ("up", r"l: expected an array of unit directions"),
])
def test_numpy_entry_points_refuse_what_is_not_a_unit_direction(bad, match):
    model = Phong(0.5, 0.3, 40)
    with pytest.raises(ValueError, match=match):
        model.eval(l=bad, v=[0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=match.replace("l:", "v:")):
        model.sample(v=bad, u=[0.5, 0.5])


def test_sample_numbers_must_lie_in_the_unit_square():
    model = Phong(0.5, 0.3, 40)
    for u in ([0.5, 1.5], [math.nan, 0.5], [-0.1, 0.2, 0.3]):
        with pytest.raises(ValueError, match=r"u: expected numbers in \[0, 1\)"):
            model.sample(v=[0.0, 0.0, 1.0], u=u)
