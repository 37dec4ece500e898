"""The hemisphere toolbox's directional albedo: exact where the answer is known, converged where it
is not (against the same rule at a far finer resolution), and equal to an independent Monte Carlo
estimate on the hardest lobe — a GGX α 0.01 seen at grazing, which an older quadrature missed by 30 %."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import BlinnPhong, Lambert, Phong, from_spec
from brdfkit.brdf.hemisphere import directional_albedo
from brdfkit.render.ambient import TABLE_NODES

VIEWS_DEG = (0.0, 60.0, 85.0, 89.0, 89.9)
#: The converged rule the default is measured against, and the accuracies ALBEDO_NODES and the
#: ambient table's TABLE_NODES state (measured there: 2.2e-7 and 4.2e-5 at worst).
CONVERGED = {"nodes": 8, "resolution": 1e-3, "depth": (12, 48)}


def _ggx(alpha):
    return from_spec({"model": "microfacet", "distribution": "ggx", "alpha": alpha, "fresnel": {"type": "one"},
                      "masking": "height-correlated"})


@pytest.mark.parametrize("theta_deg", VIEWS_DEG)
def test_lambert_albedo_is_the_albedo(theta_deg):
    a = directional_albedo(Lambert([0.2, 0.5, 1.0]), math.radians(theta_deg))
    np.testing.assert_allclose(a, [0.2, 0.5, 1.0], rtol=1e-12)


def test_normalized_phong_reflects_ks_at_normal_incidence():
    # (n+2)/(2π) ∫ cos^(n+1) θ dω = 1 with the lobe about the normal.
    a = directional_albedo(Phong(kd=0.0, ks=(0.9, 0.6, 0.3), exponent=1000.0), 0.0)
    np.testing.assert_allclose(a, [0.9, 0.6, 0.3], rtol=3e-7)


@pytest.mark.parametrize("model", [_ggx(0.01), _ggx(0.05), _ggx(0.3), Phong(0.0, 1.0, 1000.0),
                                   BlinnPhong(0.0, 1.0, 1000.0)],
                         ids=["ggx-0.01", "ggx-0.05", "ggx-0.3", "phong-1000", "blinn-1000"])
def test_the_default_rule_is_converged_at_every_view(model):
    for deg in VIEWS_DEG:
        th = math.radians(deg)
        default = directional_albedo(model, th)
        fine = directional_albedo(model, th, **CONVERGED)
        np.testing.assert_allclose(default, fine, rtol=3e-7, atol=1e-12, err_msg=f"θv = {deg}°")
        ambient = directional_albedo(model, th, nodes=TABLE_NODES)
        np.testing.assert_allclose(ambient, fine, rtol=5e-5, atol=1e-12, err_msg=f"ambient table, θv = {deg}°")


@pytest.mark.parametrize("theta_deg", [89.0, 89.94])
def test_a_narrow_lobe_at_grazing_agrees_with_importance_sampling(theta_deg):
    # E[f·cosθ/pdf] over the model's own samples: an estimator that shares no code with the quadrature.
    model = _ggx(0.01)
    th = math.radians(theta_deg)
    v = np.array([math.sin(th), 0.0, math.cos(th)])
    rng = np.random.default_rng(1)
    n = 400_000
    s = model.sample(v=np.broadcast_to(v, (n, 3)), u=rng.random((n, 3)))
    w = np.where(s.pdf[:, None] > 0, s.weight, 0.0)[:, 0]
    mean, err = w.mean(), w.std() / math.sqrt(n)
    got = directional_albedo(model, th)[0]
    assert abs(got - mean) <= 5 * err + 1e-6, (got, mean, err)
    assert got > 0.9  # the single-scattering albedo there is high (0.9048 at 89°, 0.979 at 89.94°)
