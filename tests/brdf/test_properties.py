"""Physical plausibility of every named case: reciprocity and directional albedo (issue 2, §3).

Physically based forms must meet the bounds; the classic forms' violations are measured and
asserted to be *visible* (they are the point of showing those forms), never hidden.
"""

import math

import numpy as np
import pytest

from brdfkit.brdf import Lambert, checks as C
from brdfkit.brdf.cases import available_cases

CASES = available_cases()
IDS = [c.name for c in CASES]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_reciprocity(case):
    err = C.reciprocity_error(case.build(), size=C.FULL)
    if case.physically_based():
        assert err <= C.TOLERANCES["reciprocity"], f"{case.name}: max |f(l,v) - f(v,l)|/f = {err:.3e}"
    elif "classic" in case.name:
        # The classic lobe is defined per unit incident light, so swapping l and v changes it.
        assert err > 1e-3, f"{case.name}: expected a visible reciprocity violation, measured {err:.3e}"


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_directional_albedo_at_most_one_for_energy_conserving_forms(case):
    alb, where = C.max_albedo(case.build(), size=C.FULL)  # 9 views, 0° to 89.9°
    assert np.isfinite(alb) and alb >= 0
    if case.physically_based() and case.energy_conserving:
        assert alb <= C.TOLERANCES["albedo"], f"{case.name}: albedo {alb:.6f} at θv = {where:.1f}°"
    elif not case.energy_conserving and case.model_name in ("phong", "blinn-phong"):
        # Classic and approximate forms overshoot: the measured violation must show.
        assert alb > C.TOLERANCES["albedo"], f"{case.name}: expected albedo > 1, measured {alb:.6f}"


def test_albedo_sweep_reaches_89_9_degrees():
    views = np.degrees(C.albedo_views(C.FULL))
    assert views[0] == 0.0 and math.isclose(views[-1], 89.9)


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 85.0, 89.9])
def test_quadrature_integrates_lambert_exactly(theta_deg):
    """The quadrature itself: ∫ cosθ/π dω = 1 and ∫ dω = 2π over the upper hemisphere."""
    v = C.direction(math.radians(theta_deg))
    l, w = C.hemisphere_quadrature(v, n_theta=24, n_phi=256)
    assert np.all(l[:, 2] > 0)
    assert abs(np.sum(w * l[:, 2]) / math.pi - 1.0) < 1e-7
    assert abs(np.sum(w) / (2 * math.pi) - 1.0) < 1e-4
    a = C.directional_albedo(Lambert([0.2, 0.5, 1.0]), theta_v=math.radians(theta_deg), size=C.FULL)
    np.testing.assert_allclose(a, [0.2, 0.5, 1.0], rtol=1e-6)


@pytest.mark.parametrize("n", [10.0, 1000.0])
def test_quadrature_resolves_a_sharp_lobe_at_normal_incidence(n):
    """(n+1)/(2π) cos^n about +z integrates to 1 (the lobe of exponent 1000 is ~0.03 rad wide)."""
    l, w = C.hemisphere_quadrature(np.array([0.0, 0.0, 1.0]), n_theta=24, n_phi=256)
    assert abs(np.sum(w * (n + 1) / (2 * math.pi) * l[:, 2] ** n) - 1.0) < 1e-9
