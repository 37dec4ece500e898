"""Built-in scene 8 rendered by Mitsuba: the lecture's equation, worked by hand, at every pixel.

Each directional light is rendered alone with Mitsuba's ``direct`` integrator (delta lights: no
noise, so one sample per pixel is exact up to float32); the sum of the two images must be the hand
value of ``classic-equation.toml``, (0.432, 0.380, 0.288) without the ambient term.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from brdfkit.effects import Effects
from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba
from brdfkit.scene import load_scene
from brdfkit.scene.model import DirectionalLight

#: float32 rendering of values near 0.5: a few ulps of relative error.
FLOAT32_REL = 1e-6
#: Hand-computed per-light radiance, from the comments of classic-equation.toml.
HAND = {0: (0.432, 0.156, 0.0), 1: (0.0, 0.224, 0.288)}


def test_mitsuba_direct_render_equals_the_hand_computation():
    scene = load_scene("classic-equation")
    lights = [x for x in scene.lights if isinstance(x, DirectionalLight)]
    assert len(lights) == 2
    total = 0.0
    for i, light in enumerate(lights):
        one = dataclasses.replace(scene, lights=[light])
        img = render_mitsuba(build_mitsuba_scene(one, integrator="direct", spp=1, effects=Effects(ambient=False)),
                             spp=1)
        assert img.shape == (scene.camera.height, scene.camera.width, 3)
        expect = np.array(HAND[i])
        assert np.allclose(img, expect, rtol=FLOAT32_REL, atol=1e-7), (i, img.reshape(-1, 3).min(0),
                                                                        img.reshape(-1, 3).max(0))
        total = total + img
    assert np.allclose(total, [0.432, 0.380, 0.288], rtol=FLOAT32_REL, atol=1e-7)
