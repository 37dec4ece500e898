"""White-furnace render: a lossless sphere inside a uniform environment vanishes (within 1 %).

Path traced by Mitsuba with the brdfkit plugin.  The measured value is the mean |pixel − 1| over
the pixels the sphere fully covers, so Monte Carlo noise counts against it (4096 spp keeps the
noise near 0.3 %); the signed mean is the bias alone.
"""

import pytest

from brdfkit.brdf import checks as C
from brdfkit.brdf.cases import available_cases

LOSSLESS = [c for c in available_cases() if c.lossless]


@pytest.mark.slow
@pytest.mark.parametrize("case", LOSSLESS, ids=[c.name for c in LOSSLESS])
def test_furnace(case):
    r = C.furnace_render(case.build(), size=C.QUICK)
    assert r.pixels > 300
    if case.furnace_claimed:
        assert r.mean_abs <= C.TOLERANCES["furnace_render"], r
    else:
        # A single-scattering lobe may lose energy (never gain it): the sphere is darker, visibly.
        assert r.mean_signed < -C.TOLERANCES["furnace_render"], r


@pytest.mark.slow
@pytest.mark.parametrize("case", LOSSLESS, ids=[c.name for c in LOSSLESS])
def test_furnace_loses_exactly_what_the_formula_loses(case):
    """The render's bias equals the model's own albedo deficit (quadrature), so any loss is the model's."""
    model = case.build()
    r = C.furnace_render(model, size=C.QUICK)
    predicted = C.furnace_predicted_bias(model, size=C.QUICK)
    # 4096 spp over ~500 px: the signed mean's noise is ~3e-4; 2e-3 allows the μ interpolation.
    assert abs(r.mean_signed - predicted) < 2e-3, (r, predicted)


def test_furnace_mask_is_inside_the_silhouette():
    m = C.furnace_mask(64)
    assert m[32, 32] and not m[0, 0] and not m[32, 0]
    # The silhouette's share of the frame is π·tan²(asin(1/d)) / (2·tan(fov/2))² (0.527 here);
    # fully covered pixels are that less a rim about one pixel wide.
    import math

    disk = math.pi * math.tan(math.asin(1 / C.FURNACE_DISTANCE)) ** 2 / (2 * math.tan(math.radians(C.FURNACE_FOV_DEG / 2))) ** 2
    rim = 2 * math.pi * math.sqrt(disk / math.pi) * 64 * 1.5 / 64 ** 2
    assert disk - rim < m.mean() < disk
