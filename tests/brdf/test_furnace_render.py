"""White-furnace render: a lossless sphere inside a uniform environment vanishes (within 1 %).

Path traced by Mitsuba with the brdfkit plugin.  The measured value is the mean |pixel − 1| over
the pixels the sphere fully covers, so Monte Carlo noise counts against it (4096 spp keeps the
noise near 0.3 %); the signed mean is the bias alone.
"""

import functools
import math

import pytest

from brdfkit.validate import physics as P
from brdfkit.validate.cases import select_cases
from brdfkit.validate.tolerances import FURNACE_PREDICTION, QUICK, TOLERANCES

LOSSLESS = [c for c in select_cases() if c.lossless]


@functools.lru_cache(maxsize=None)
def _render(name: str) -> P.FurnaceResult:
    """One render per case, shared by the two tests that read it (same seed: the same image)."""
    return P.furnace_render(next(c for c in LOSSLESS if c.name == name).build(), size=QUICK)


@pytest.mark.parametrize("case", LOSSLESS, ids=[c.name for c in LOSSLESS])
def test_furnace(case):
    r = _render(case.name)
    assert r.pixels > 300
    if case.furnace_claimed:
        assert r.mean_abs <= TOLERANCES["furnace_render"], r
    else:
        # A single-scattering lobe may lose energy (never gain it): the sphere is darker, visibly.
        assert r.mean_signed < -TOLERANCES["furnace_render"], r


@pytest.mark.parametrize("case", LOSSLESS, ids=[c.name for c in LOSSLESS])
def test_furnace_loses_exactly_what_the_formula_loses(case):
    """The render's bias equals the model's own albedo deficit (quadrature), so any loss is the model's."""
    r = _render(case.name)
    predicted = P.furnace_predicted_bias(case.build(), size=QUICK)
    assert abs(r.mean_signed - predicted) < FURNACE_PREDICTION, (r, predicted)


def test_furnace_mask_is_inside_the_silhouette():
    m = P.furnace_mask(64)
    assert m[32, 32] and not m[0, 0] and not m[32, 0]
    # The silhouette's share of the frame is π·tan²(asin(1/d)) / (2·tan(fov/2))² (0.527 here);
    # fully covered pixels are that less a rim about one pixel wide.
    disk = (math.pi * math.tan(math.asin(1 / P.FURNACE_DISTANCE)) ** 2
            / (2 * math.tan(math.radians(P.FURNACE_FOV_DEG / 2))) ** 2)
    rim = 2 * math.pi * math.sqrt(disk / math.pi) * 64 * 1.5 / 64 ** 2
    assert disk - rim < m.mean() < disk
