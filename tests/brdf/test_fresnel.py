"""Fresnel objects: exact limits, agreement with complex-arithmetic Fresnel equations, specs, float32."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdfkit.brdf.fresnel import FRESNELS, Conductor, Dielectric, One, Schlick, fresnel_from_spec

COS_SWEEP = np.concatenate([[0.0, 1e-7, 1e-4], np.linspace(0.01, 0.99, 50), [1 - 1e-7, 1.0]])


def _complex_fresnel(n: complex, cos_i: np.ndarray) -> np.ndarray:
    """Unpolarised reflectance from the textbook complex Fresnel equations (independent of the code under test)."""
    cos_i = np.asarray(cos_i, dtype=np.complex128)
    cos_t = np.sqrt(1.0 - (1.0 - cos_i**2) / n**2)
    # The transmitted wave must decay into the medium: pick the root with Im(n cos_t) ≥ 0.
    cos_t = np.where((n * cos_t).imag < 0, -cos_t, cos_t)
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    return 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)


@pytest.mark.parametrize("eta,k", [([0.2, 0.9, 1.1], [3.9, 2.4, 2.2]), (1.5, 0.0), (0.05, 8.0), (3.0, 0.5)])
def test_conductor_limits_at_grazing_and_normal_incidence(eta, k):
    f = Conductor(eta, k)
    n, kk = np.broadcast_to(eta, 3), np.broadcast_to(k, 3)
    np.testing.assert_allclose(f.eval(0.0), 1.0, rtol=1e-15)
    np.testing.assert_allclose(f.eval(1.0), ((n - 1) ** 2 + kk**2) / ((n + 1) ** 2 + kk**2), rtol=1e-13)


@pytest.mark.parametrize("eta", [1.5, 1.33, 2.4, 0.7, 1 / 1.5, 1.0001])
def test_conductor_with_k_zero_equals_the_dielectric(eta):
    np.testing.assert_allclose(Conductor(eta, 0.0).eval(COS_SWEEP), Dielectric(eta).eval(COS_SWEEP),
                               rtol=1e-12, atol=1e-15)


def test_dielectric_index_matched_reflects_nothing_even_at_grazing():
    assert np.all(Dielectric(1.0).eval(COS_SWEEP) == 0.0)
    assert np.all(Conductor(1.0, 0.0).eval(COS_SWEEP) == 0.0)
    # Only the matched channel is zero.
    f = Dielectric([1.0, 1.5, 1.0]).eval(0.5)
    assert f[0] == 0.0 and f[2] == 0.0 and f[1] > 0.0


def test_dielectric_normal_incidence_and_total_internal_reflection():
    np.testing.assert_allclose(Dielectric(1.5).eval(1.0), 0.04, rtol=1e-14)
    # η = 1/1.5: critical angle sinθc = η, beyond it F = 1.
    eta = 1 / 1.5
    cos_c = np.sqrt(1 - eta**2)
    f = Dielectric(eta).eval(np.array([cos_c * 0.999, cos_c * 0.5, 0.0]))
    assert np.all(f == 1.0)
    assert np.all(Dielectric(eta).eval(cos_c * 1.001) < 1.0)


@settings(max_examples=60, deadline=None)
@given(n=st.floats(0.05, 5.0), k=st.floats(0.0, 10.0))
def test_conductor_equals_complex_fresnel_equations(n, k):
    f = Conductor(n, k).eval(COS_SWEEP)[:, 0]
    with np.errstate(invalid="ignore"):
        ref = _complex_fresnel(complex(n, k), COS_SWEEP)
    if n == 1.0 and k == 0.0:
        ref[:] = 0.0  # index matched: no interface (the textbook form is 0/0 at grazing)
    np.testing.assert_allclose(f, ref, rtol=1e-9, atol=1e-12)
    assert np.all((f >= 0) & (f <= 1))


@settings(max_examples=40, deadline=None)
@given(eta=st.floats(0.2, 5.0))
def test_dielectric_equals_complex_fresnel_equations(eta):
    f = Dielectric(eta).eval(COS_SWEEP)[:, 0]
    with np.errstate(invalid="ignore"):
        ref = _complex_fresnel(complex(eta, 0.0), COS_SWEEP)
    if eta == 1.0:
        ref[:] = 0.0
    np.testing.assert_allclose(f, ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("f0", [0.0, 0.04, 0.5, 1.0])
def test_schlick_stays_in_f0_one_for_cosines_just_outside_the_unit_interval(f0):
    s = Schlick(f0)
    for c in (1 + 1e-7, 1.0, -1e-7, 0.0, 0.5):
        f = s.eval(c)
        assert np.all(f >= f0) and np.all(f <= 1.0), (c, f)
    assert np.all(s.eval(1 + 1e-7) == f0)
    np.testing.assert_allclose(s.eval(0.0), 1.0, rtol=1e-15)


def test_schlick_is_an_approximation_of_the_dielectric_measured():
    # Labelled approximation: against exact η = 1.5 it is off by 0.0357 absolute at most (measured,
    # near grazing); the bound pins that measurement, the lower one that it is not the exact form.
    err = np.abs(Schlick(0.04).eval(COS_SWEEP) - Dielectric(1.5).eval(COS_SWEEP)).max()
    assert 1e-3 < err < 0.04


def test_one_is_one_with_rgb_shape():
    f = One().eval(np.zeros((4, 5)))
    assert f.shape == (4, 5, 3) and np.all(f == 1.0)


@pytest.mark.parametrize("obj", [Conductor([0.2, 0.9, 1.1], [3.9, 2.4, 2.2]), Dielectric(1.5), Dielectric([1.4, 1.5, 1.6]),
                                 Schlick([0.9, 0.6, 0.5]), One()])
def test_spec_round_trip(obj):
    spec = obj.to_spec()
    assert spec["type"] in FRESNELS
    assert fresnel_from_spec(spec) == obj
    assert fresnel_from_spec(obj) is obj
    import json

    assert fresnel_from_spec(json.loads(json.dumps(spec))) == obj


@pytest.mark.parametrize("make,match", [
    (lambda: Conductor(-0.1, 1.0), r"eta: expected 3 numbers > 0 \(or one, for grey\), got -0.1"),
    (lambda: Conductor(0.0, 1.0), r"eta: expected 3 numbers > 0 \(or one, for grey\), got 0.0"),
    (lambda: Conductor(1.0, float("nan")), r"k: expected .* got nan"),
    (lambda: Conductor(1.0, [1, 2]), r"k: expected 3 numbers ≥ 0 \(or one, for grey\), got \[1, 2\]"),
    (lambda: Dielectric(-1.5), r"eta: expected"),
    (lambda: Schlick(1.2), r"f0: expected 3 numbers in \[0, 1\] \(or one, for grey\), got 1.2"),
    (lambda: fresnel_from_spec({"type": "metal"}), r"fresnel.type: expected one of 'conductor', 'dielectric', 'one', 'schlick', got 'metal'"),
    (lambda: fresnel_from_spec({"type": "conductor", "eta": 1, "k": 1, "n": 2}), r"fresnel.n: unknown parameter for Fresnel 'conductor'; allowed: eta, k"),
    (lambda: fresnel_from_spec({"type": "conductor", "eta": 1}), r"fresnel.k: missing; a conductor needs eta and k"),
    (lambda: fresnel_from_spec({"type": "dielectric", "eta": "glass"}), r"fresnel.eta: expected .* got 'glass'"),
    (lambda: fresnel_from_spec(1.5), r"fresnel: expected a Fresnel object or a table with a 'type' key"),
])
def test_bad_parameters_name_parameter_value_and_range(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_float32_drjit_kernels_agree_with_float64():
    from brdfkit.brdf.ops import drjit_ops

    ops = drjit_ops()
    cos = np.concatenate([COS_SWEEP, np.random.default_rng(5).random(2000)]).astype(np.float32)
    for obj in (Conductor([0.2, 0.9, 1.1], [3.9, 2.4, 2.2]), Dielectric([1.5, 0.7, 1.0]), Schlick([0.04, 0.5, 0.9]), One()):
        got = np.array(obj.F(ops, ops.mi.Float(cos))).T.reshape(-1, 3)
        ref = obj.eval(cos.astype(np.float64))
        # float32 rounds 1 − c² and friends; where F is steep (next to the critical angle of TIR)
        # that alone moves F by its sensitivity to a few float32 ulps of c, which the tolerance includes.
        c64 = cos.astype(np.float64)
        sens = np.maximum(np.abs(obj.eval(c64 * (1 + 2**-22)) - ref), np.abs(obj.eval(c64 * (1 - 2**-22)) - ref))
        err = np.abs(got - ref)
        assert np.all(err <= 1e-5 * ref + 1e-7 + sens), (repr(obj), (err - 1e-5 * ref - sens).max())
        # ... and that allowance matters only in a thin band: elsewhere the plain bound holds.
        assert np.mean(err <= 1e-5 * ref + 1e-7) > 0.995, repr(obj)
