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
