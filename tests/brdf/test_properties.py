"""Physical plausibility of every named case: reciprocity and directional albedo (issue 2, §3).

Every case either claims a property and must meet its bound, or declares that it does not,
and then the violation must be *visible* (showing it is the point of those forms), never hidden.
"""

import math

import numpy as np
import pytest

from brdfkit.brdf import Lambert
from brdfkit.brdf.hemisphere import direction, hemisphere_quadrature
from brdfkit.validate import physics
from brdfkit.validate.cases import select_cases
from brdfkit.validate.tolerances import FULL, TOLERANCES

CASES = select_cases()
IDS = [c.name for c in CASES]
#: A violation counts as visible when it is a thousand times the bound the claiming forms meet.
VISIBLE_RECIPROCITY_VIOLATION = 1e3 * TOLERANCES["reciprocity"]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_reciprocity(case):
    err = physics.reciprocity_error(case.build(), size=FULL)
    if case.reciprocal:
        assert err <= TOLERANCES["reciprocity"], f"{case.name}: max |f(l,v) - f(v,l)|/f = {err:.3e}"
    else:
        # The classic lobe is defined per unit incident light, so swapping l and v changes it.
        assert err > VISIBLE_RECIPROCITY_VIOLATION, f"{case.name}: expected a visible violation, measured {err:.3e}"


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_directional_albedo_at_most_one_for_energy_conserving_forms(case):
    alb, where = physics.max_albedo(case.build(), size=FULL)  # 9 views, 0° to 89.9°
    assert np.isfinite(alb) and alb >= 0
    if case.claims_albedo():
        assert alb <= TOLERANCES["albedo"], f"{case.name}: albedo {alb:.6f} at θv = {where:.1f}°"
    else:
        # Classic and approximate forms overshoot: the measured violation must show.
        assert alb > TOLERANCES["albedo"], f"{case.name}: expected albedo > 1, measured {alb:.6f}"


def test_every_case_that_claims_less_says_why():
    for case in CASES:
        if not (case.reciprocal and case.claims_albedo() and case.furnace_claimed):
            assert case.note, case.name


def test_albedo_sweep_reaches_89_9_degrees():
    views = np.degrees(physics.albedo_views(FULL))
    assert views[0] == 0.0 and math.isclose(views[-1], 89.9)


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 85.0, 89.9])
def test_quadrature_integrates_lambert_exactly(theta_deg):
    """The quadrature itself: ∫ cosθ/π dω = 1 and ∫ dω = 2π over the upper hemisphere."""
    v = direction(math.radians(theta_deg))
    l, w = hemisphere_quadrature(v, n_theta=24, n_phi=256)
    assert np.all(l[:, 2] > 0)
    assert abs(np.sum(w * l[:, 2]) / math.pi - 1.0) < 1e-7
    assert abs(np.sum(w) / (2 * math.pi) - 1.0) < 1e-4
    a = physics.directional_albedo(Lambert([0.2, 0.5, 1.0]), theta_v=math.radians(theta_deg), size=FULL)
    np.testing.assert_allclose(a, [0.2, 0.5, 1.0], rtol=1e-6)


@pytest.mark.parametrize("n", [10.0, 1000.0])
def test_quadrature_resolves_a_sharp_lobe_at_normal_incidence(n):
    """(n+1)/(2π) cos^n about +z integrates to 1 (the lobe of exponent 1000 is ~0.03 rad wide)."""
    l, w = hemisphere_quadrature(np.array([0.0, 0.0, 1.0]), n_theta=24, n_phi=256)
    assert abs(np.sum(w * (n + 1) / (2 * math.pi) * l[:, 2] ** n) - 1.0) < 1e-9
