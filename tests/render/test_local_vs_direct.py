"""The check that makes the comparison trustworthy (issue 3, section 4).

For every built-in scene lit by point, directional and spot lights, the local renderer (shadows,
Phong shading) equals Mitsuba's direct-only render (``path``, ``max_depth = 2``, same spp, same
seed): mean relative error ≤ 1e-3 over covered pixels and 99.9 % of pixels within 1e-2.  With
area lights (and ambient light on a convex object) the two agree within the estimated noise.

Why the reference is a sum of one-light renders: Mitsuba's path tracer picks *one* emitter per
sample (probability 1/#lights) and divides by that probability, so with several lights each pixel
carries light-selection noise at any finite spp.  Light transport is linear in the lights, so the
sum of the renders with one light each is that estimator's expectation; and with a single delta
light every path-traced sample at ``max_depth = 2`` is deterministic given its camera ray (the
emitter sample is the light itself, BSDF-sampled rays can hit no emitter).  That makes the
comparison exact at the same spp and seed: the camera rays are the same, so any difference is in
the lighting.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from brdfkit.effects import Effects
from brdfkit.render.local import LocalRenderer
from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba
from brdfkit.scene import load_scene
from brdfkit.scene.library import builtin_names
from brdfkit.scene.model import AmbientLight, AreaLight

SPP = 4
SEED = 7
#: Relative errors are taken against max(|ref|, this × the image's peak): in shadow both renders
#: are ~0 and a ratio of two roundings would say nothing.
REL_FLOOR = 1e-4
#: Largest image side for the area-light and ambient checks (their renders repeat 8 times).
NOISY_SIDE = 32


def _delta_only(scene) -> bool:
    """Lit (once ambient is switched off) by point, spot and directional lights only, and by some."""
    lights = [l for l in scene.lights if not isinstance(l, AmbientLight)]
    return bool(lights) and not any(isinstance(l, AreaLight) for l in lights)


DELTA_SCENES = [n for n in builtin_names() if _delta_only(load_scene(n))]
AREA_SCENES = [n for n in builtin_names() if any(isinstance(l, AreaLight) for l in load_scene(n).lights)]
AMBIENT_CONVEX = ["white-furnace"]  # one sphere under ambient light only: nothing occludes


def direct_reference(scene, *, spp: int, seed: int) -> np.ndarray:
    """Σ over lights of Mitsuba's ``path`` (max_depth 2) render of the scene with that light alone."""
    total = 0.0
    for light in scene.lights:
        one = replace(scene, lights=[light])
        total = total + render_mitsuba(build_mitsuba_scene(one, max_depth=2, spp=spp, seed=seed), spp=spp, seed=seed)
    return total


def relative_errors(local: np.ndarray, ref: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """Per covered pixel: the largest relative error over its RGB channels."""
    floor = REL_FLOOR * float(np.abs(ref).max())
    rel = np.abs(local - ref) / np.maximum(np.abs(ref), floor)
    return rel.max(axis=-1)[covered]


def test_the_suite_has_scenes_of_each_kind():
    assert len(DELTA_SCENES) >= 5 and AREA_SCENES, (DELTA_SCENES, AREA_SCENES)


@pytest.mark.parametrize("name", DELTA_SCENES)
def test_local_equals_mitsuba_direct(name):
    scene = load_scene(name).with_truths()  # the local renderer draws what the path tracer renders
    scene = replace(scene, lights=[l for l in scene.lights if not isinstance(l, AmbientLight)])
    local = LocalRenderer(scene, effects=Effects(shading="phong", shadows=True, ambient=False)).render(spp=SPP, seed=SEED)
    ref = direct_reference(scene, spp=SPP, seed=SEED)
    covered = local.mask > 0
    assert covered.mean() > 0.05, "the camera sees almost nothing"
    assert ref[covered].max() > 0, "the reference is black"
    rel = relative_errors(local.image, ref, covered)
    print(f"\n{name}: mean relative error {rel.mean():.2e}, 99.9 % quantile {np.quantile(rel, 0.999):.2e}, "
          f"{covered.sum()} covered pixels")
    assert rel.mean() <= 1e-3
    assert np.mean(rel <= 1e-2) >= 0.999


def _noisy_pair(scene, *, local_spp: int, ref_spp: int, runs: int = 8, effects=None):
    """``runs`` independent local and Mitsuba (path, max_depth 2) renders: (local stack, ref stack)."""
    lr = LocalRenderer(scene, effects=effects)
    mis = build_mitsuba_scene(scene, max_depth=2, spp=ref_spp, effects=effects)
    loc = np.stack([lr.render(spp=local_spp, seed=100 + k).image for k in range(runs)])
    ref = np.stack([render_mitsuba(mis, spp=ref_spp, seed=200 + k) for k in range(runs)])
    return loc, ref


def _z_scores(loc: np.ndarray, ref: np.ndarray, block: int = 4) -> tuple[np.ndarray, float]:
    """Per ``block``² tile and channel: (difference of means) / (its standard error from the runs)."""
    r, h, w, c = loc.shape

    def tiles(x):
        return x[:, : h // block * block, : w // block * block].reshape(r, h // block, block, w // block, block, c).mean((2, 4))

    tl, tr = tiles(loc), tiles(ref)
    se2 = tl.var(axis=0, ddof=1) / r + tr.var(axis=0, ddof=1) / r
    keep = se2 > 0  # tiles with no noise in either (background) say nothing
    z = (tl.mean(0) - tr.mean(0))[keep] / np.sqrt(se2[keep])
    whole = (loc.mean() - ref.mean()) / np.sqrt(loc.mean((1, 2, 3)).var(ddof=1) / r + ref.mean((1, 2, 3)).var(ddof=1) / r)
    return z, float(whole)


def _shrunk(name: str):
    scene = load_scene(name).with_truths()
    cam = scene.camera
    k = max(cam.width, cam.height) / NOISY_SIDE
    scene.camera.width, scene.camera.height = max(1, round(cam.width / k)), max(1, round(cam.height / k))
    return scene


@pytest.mark.slow
@pytest.mark.parametrize("name", AREA_SCENES)
def test_area_lights_agree_within_noise(name):
    scene = _shrunk(name)
    loc, ref = _noisy_pair(scene, local_spp=8, ref_spp=64, effects=Effects(area_samples=16))
    z, whole = _z_scores(loc, ref)
    print(f"\n{name}: image-mean z = {whole:+.2f}; tile |z|: mean {np.abs(z).mean():.2f}, "
          f"max {np.abs(z).max():.2f} over {z.size} tiles×channels; local/ref mean {loc.mean() / ref.mean():.4f}")
    # With 8 runs a tile's z follows roughly Student's t with ~14 degrees of freedom (E|z| ≈ 0.82).
    assert abs(whole) < 4.0
    assert np.abs(z).mean() < 1.1
    assert np.mean(np.abs(z) > 4.0) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", AMBIENT_CONVEX)
def test_ambient_on_a_convex_object_agrees_within_noise(name):
    # Nothing occludes a lone sphere, so ambient radiance × directional albedo is exact there.
    scene = _shrunk(name)
    loc, ref = _noisy_pair(scene, local_spp=2, ref_spp=32)
    z, whole = _z_scores(loc, ref)
    print(f"\n{name}: image-mean z = {whole:+.2f}; tile |z| mean {np.abs(z).mean():.2f}; "
          f"local/ref mean {loc.mean() / ref.mean():.4f}")
    assert abs(loc.mean() / ref.mean() - 1.0) < 5e-3
    assert abs(whole) < 4.0
