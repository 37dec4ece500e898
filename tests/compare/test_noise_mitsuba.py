"""The z-test on real Mitsuba references: the store's variance of the mean must make two
independent references at the same spp agree at the chosen α, and a real difference stand out."""

import math

import numpy as np

from brdfkit.compare import z_test


def test_two_independent_mitsuba_references_pass_the_z_test():
    from brdfkit.render.references import render_reference
    from brdfkit.scene import load_scene

    scene = load_scene("sphere-point")
    scene.camera.width = scene.camera.height = 32
    a = render_reference(scene, spp=32, max_depth=2, seed=1, progress=False)
    b = render_reference(scene, spp=32, max_depth=2, seed=2, progress=False)
    lit = (a.variance.max(axis=2) > 0) & (b.variance.max(axis=2) > 0)  # pixels where noise exists
    n = int(lit.sum())
    assert n > 100, "the scene should cover a good part of the frame"
    alpha = 0.05
    same = z_test(a.image, b.image, reference_variance=a.variance, test_variance=b.variance, alpha=alpha,
                  correction="per-pixel", mask=lit)
    assert same.fraction <= alpha + 4 * math.sqrt(alpha * (1 - alpha) / n), same.fraction
    family = z_test(a.image, b.image, reference_variance=a.variance, test_variance=b.variance)
    assert not family.significant.any()
    # a 20 % model error on a noise-free test is found in most lit pixels
    brighter = z_test(a.image, 1.2 * np.asarray(b.image, dtype=np.float64), reference_variance=a.variance,
                      mask=lit)
    assert brighter.fraction > 0.5, brighter.fraction
