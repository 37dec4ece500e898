"""The lecture's classic illumination equation: a worked example (ambient + two coloured lights + one
behind the surface) computed by hand, reproduced through the classic forms' eval, in any frame."""

import math

import numpy as np
import pytest

from brdfkit.brdf import BlinnPhong, Lambert, Phong
from brdfkit.brdf.classic import classic_illumination

# The lecture's whiteboard colours: Ia = (.1, .1, .2), ka = (.2, .2, .2), kd = (.9, .2, .9), ks = (1, 1, 0).
IA, KA = (0.1, 0.1, 0.2), (0.2, 0.2, 0.2)
KD, KS, N_EXP = (0.9, 0.2, 0.9), (1.0, 1.0, 0.0), 3.0
NORMAL, VIEW = (0.0, 0.0, 1.0), (0.0, 0.6, 0.8)
L1, IL1 = (0.0, -0.6, 0.8), (1.0, 0.9, 0.9)   # the mirror direction of v: r·v = 1, n·l = 0.8
L2, IL2 = (0.8, 0.0, 0.6), (0.2, 0.4, 1.0)    # n·l = 0.6, r = (−0.8, 0, 0.6), r·v = 0.48
L3, IL3 = (0.0, 0.0, -1.0), (5.0, 5.0, 5.0)   # behind the surface: contributes nothing
LIGHTS = [(L1, IL1), (L2, IL2), (L3, IL3)]

# Hand computation, channel by channel: I = ka·Ia + Il1·(kd·0.8 + ks·1³) + Il2·(kd·0.6 + ks·0.48³).
# 0.48³ = 0.110592.
#   red:   0.2·0.1 + 1.0·(0.9·0.8 + 1·1) + 0.2·(0.9·0.6 + 1·0.110592) = 0.02 + 1.72 + 0.1301184 = 1.8701184
#   green: 0.2·0.1 + 0.9·(0.2·0.8 + 1·1) + 0.4·(0.2·0.6 + 1·0.110592) = 0.02 + 1.044 + 0.0922368 = 1.1562368
#   blue:  0.2·0.2 + 0.9·(0.9·0.8 + 0)   + 1.0·(0.9·0.6 + 0)          = 0.04 + 0.648 + 0.54 = 1.228
PHONG_BY_HAND = np.array([1.8701184, 1.1562368, 1.228])

# Blinn-Phong: h1 = normalize(l1 + v) = n, so n·h1 = 1; h2 = (0.8, 0.6, 1.4)/sqrt(2.96), n·h2 = 1.4/sqrt(2.96).
_NH2_CUBED = (1.4 / math.sqrt(2.96)) ** 3
BLINN_BY_HAND = np.array([
    0.2 * 0.1 + 1.0 * (0.9 * 0.8 + 1.0) + 0.2 * (0.9 * 0.6 + 1.0 * _NH2_CUBED),
    0.2 * 0.1 + 0.9 * (0.2 * 0.8 + 1.0) + 0.4 * (0.2 * 0.6 + 1.0 * _NH2_CUBED),
    0.2 * 0.2 + 0.9 * (0.9 * 0.8 + 0.0) + 1.0 * (0.9 * 0.6 + 0.0),
])


def _rotation(axis, angle):
    """Rodrigues' rotation matrix."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_worked_example_phong_classic_matches_the_hand_computation():
    I = classic_illumination(NORMAL, VIEW, LIGHTS, ka=KA, ia=IA, model=Phong(KD, KS, N_EXP, form="classic"))
    np.testing.assert_allclose(I, PHONG_BY_HAND, rtol=1e-13)


def test_worked_example_blinn_phong_classic_matches_the_hand_computation():
    I = classic_illumination(NORMAL, VIEW, LIGHTS, ka=KA, ia=IA, model=BlinnPhong(KD, KS, N_EXP, form="classic"))
    np.testing.assert_allclose(I, BLINN_BY_HAND, rtol=1e-13)


@pytest.mark.parametrize("axis,angle", [((1, 0, 0), 0.7), ((0.3, -1, 0.2), 2.5), ((0, 1, 0), math.pi)])
def test_the_same_scene_in_any_frame_gives_the_same_numbers(axis, angle):
    # A normal that is not +z exercises the world → shading-frame step; unnormalised inputs are normalised.
    R = _rotation(axis, angle)
    lights = [(3.0 * (R @ np.array(d)), il) for d, il in LIGHTS]
    I = classic_illumination(R @ np.array(NORMAL), 2.0 * (R @ np.array(VIEW)), lights, ka=KA, ia=IA,
                             model=Phong(KD, KS, N_EXP, form="classic"))
    np.testing.assert_allclose(I, PHONG_BY_HAND, rtol=1e-12)


def test_arrays_of_points_broadcast():
    normals = np.array([NORMAL, NORMAL, (0.0, 0.0, -1.0)])  # the last one faces away from everything
    I = classic_illumination(normals, VIEW, LIGHTS, ka=KA, ia=IA, model=Phong(KD, KS, N_EXP, form="classic"))
    assert I.shape == (3, 3)
    np.testing.assert_allclose(I[:2], [PHONG_BY_HAND, PHONG_BY_HAND], rtol=1e-13)
    np.testing.assert_allclose(I[2], np.multiply(KA, IA), rtol=1e-15)  # ambient only


def test_physical_reading_with_a_lambert_and_the_kd_mapping():
    # Lambert(ρ) under irradiance E: radiance E·ρ/π·cosθ — and a classic kd of ρ/π is the same material.
    rho, E, l = 0.6, 2.0, (0.0, 0.6, 0.8)
    I = classic_illumination(NORMAL, VIEW, [(l, E)], ka=0.0, ia=0.0, model=Lambert(rho))
    np.testing.assert_allclose(I, E * rho / math.pi * 0.8, rtol=1e-14)
    J = classic_illumination(NORMAL, VIEW, [(l, E)], ka=0.0, ia=0.0, model=Phong(rho / math.pi, 0.0, 5.0, form="classic"))
    np.testing.assert_allclose(J, I, rtol=1e-14)


@pytest.mark.parametrize("kwargs,match", [
    ({"ka": 1.5}, r"ka: expected 3 numbers in \[0, 1\] \(or one, for grey\), got 1.5"),
    ({"ia": -1}, r"ia: expected 3 numbers ≥ 0 \(or one, for grey\), got -1"),
    ({"lights": [((0, 0, 1), -0.5)]}, r"lights\[0\].intensity: expected 3 numbers ≥ 0 \(or one, for grey\), got -0.5"),
    ({"lights": [((0, 0, 0), 1.0)]}, r"lights\[0\].direction: expected finite non-zero directions"),
    ({"lights": [(0, 0, 1)]}, r"lights\[0\]: expected a pair \(direction, intensity\), got \(0, 0, 1\)"),
    ({"view": (0, 1)}, r"view: expected a direction array of shape \(\.\.\., 3\), got shape \(2,\)"),
    ({"model": "phong"}, r"model: expected a brdfkit BRDF"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    args = {"normal": NORMAL, "view": VIEW, "lights": LIGHTS, "ka": KA, "ia": IA,
            "model": Phong(KD, KS, N_EXP, form="classic"), **kwargs}
    with pytest.raises(ValueError, match=match):
        classic_illumination(args.pop("normal"), args.pop("view"), args.pop("lights"), **args)


def test_ka_defaults_to_kd_and_is_only_for_the_classic_forms():
    for cls in (Phong, BlinnPhong):
        m = cls(KD, KS, N_EXP, form="classic")
        assert m.ka == m.kd and "ka" not in m.to_spec()  # the stated default; old specs unchanged
        k = cls(KD, KS, N_EXP, form="classic", ka=KA)
        assert k.ka == KA and k.to_spec()["ka"] == list(KA)
        assert type(k)(**{p: v for p, v in k.to_spec().items() if p != "model"}) == k  # the spec rebuilds it
        # ka is not part of f: the BRDF (and so every reference) is the same.
        l, v = np.array([0.3, 0.1, 0.9]), np.array([-0.2, 0.4, 0.8])
        l, v = l / np.linalg.norm(l), v / np.linalg.norm(v)
        assert np.array_equal(k.eval(l=l, v=v), m.eval(l=l, v=v))
        assert cls(KD, KS, N_EXP).ka is None
        with pytest.raises(ValueError, match=r"ka: only for form = 'classic'"):
            cls(KD, KS, N_EXP, ka=0.2)
        with pytest.raises(ValueError, match=r"ka: expected 3 numbers in \[0, 1\]"):
            cls(KD, KS, N_EXP, form="classic", ka=[0.2, 2.0, 0.1])
