"""render_passes: the two measures of a render's own variance from the same samples."""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.errors import UserError


def test_passes_give_render_moments_and_the_spread_of_pass_means(mi):
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import render_moments, render_passes
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    s = build_mitsuba_scene(loads(tiny_scene_toml(width=12, height=8)), max_depth=-1, spp=1)
    p = render_passes(s, spp_per_pass=4, passes=4, seed=3)
    assert p.passes == 4 and p.m1.shape == (4, 8, 12, 3)
    m = render_moments(s, spp=16, seed=3, passes=4, progress=False)
    image, var = p.moments()
    np.testing.assert_allclose(image, m.image, rtol=1e-5, atol=1e-7)  # the same samples: the same estimate
    np.testing.assert_allclose(var, m.variance, rtol=1e-4, atol=1e-10)
    mean, spread = p.independent_passes()
    np.testing.assert_allclose(mean, image, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(spread, p.m1.var(axis=0, ddof=1) / 4, rtol=1e-5)
    # Two estimates of one variance: they agree on average over the image (within 25 %).
    lit = var > 0
    assert 0.75 < spread[lit].mean() / var[lit].mean() < 1.25
    first_image, _ = p.moments(1)
    np.testing.assert_allclose(first_image, p.m1[0], rtol=1e-6)
    with pytest.raises(UserError, match="passes: expected an integer in \\[2, 4\\]"):
        p.independent_passes(1)
