"""The suite runner's own rules (the end-to-end run is in test_report.py)."""

import numpy as np

from brdfkit.plan import Plan
from brdfkit.report.suite import auto_exposure, local_variants


def test_auto_exposure_darkens_only_scenes_whose_typical_pixel_would_clip():
    mask = np.ones((4, 4), dtype=bool)
    assert auto_exposure(np.full((4, 4, 3), 0.1), mask) == 0.0
    assert auto_exposure(np.full((4, 4, 3), 1.0), mask) == -1.0  # the white furnace: median shown at 0.5
    assert auto_exposure(np.zeros((4, 4, 3)), mask) == 0.0


def test_local_variants_follow_the_plan():
    bare = Plan(shadows=False, interreflection=False, ambient=False, area_lights=False, meshes=False, specular=True)
    assert [v[0] for v in local_variants(bare)] == ["local (Phong shading)"]
    full = Plan(shadows=True, interreflection=True, ambient=True, area_lights=True, meshes=True, specular=True)
    names = [v[0] for v in local_variants(full)]
    assert {"local (Gouraud shading)", "local (flat shading)", "local (no shadows)", "local (no ambient)"} <= set(names)
    assert any(n.endswith("area-light samples)") for n in names)
    # "shading" names the shading mode; no method reads as a bare BRDF name ("local phong")
    assert all(n.startswith("local (") and n.endswith(")") for n in names)


def test_every_render_compared_carries_its_own_variance_and_verdict(tmp_path):
    """Each candidate of ≥ 2 spp has a variance of its own (no 1-spp render has one) and the verdict
    of noise_verdict on it; a Mitsuba render's variance is the per-sample moments of that very render
    (render_moments, same seed), not the reference's scaled by the spp ratio."""
    from brdfkit.compare.noise import AGREES, DIFFERS, noise_verdict
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import emission_scale, render_moments
    from brdfkit.report.suite import SuiteOptions, run_scene
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    scene = loads(tiny_scene_toml(width=16, height=12, ground='{ model = "lambert", albedo = 0.5 }'))
    r = run_scene(scene, SuiteOptions(ladder=(1, 8), reference_spp=64, store=tmp_path, progress=False))
    for c in r.candidates:
        if c.spp >= 2:
            assert c.variance is not None and c.variance.shape == c.image.shape, c.label
            assert c.verdict in (AGREES, DIFFERS) and 0 <= c.verdict_failed_fraction <= 1, c.label
        else:
            assert c.variance is None and c.verdict is None, c.label
    deep = next(c for c in r.candidates if c.renderer == "mitsuba" and c.max_depth == -1 and c.spp == 8)
    own = render_moments(build_mitsuba_scene(scene, max_depth=-1, spp=1), spp=8, seed=1008,
                         scale=emission_scale(scene), progress=False)
    np.testing.assert_allclose(deep.image, own.image, rtol=1e-6)
    np.testing.assert_allclose(deep.variance, own.variance, rtol=1e-5)
    nv = noise_verdict(r.reference.image, deep.image, reference_variance=r.reference.variance,
                       test_variance=deep.variance, reference_spp=64, test_spp=8, mask=r.mask)
    assert deep.verdict == nv.text and deep.verdict_failed_fraction == nv.failed_fraction
