"""Kernels per render configuration: through the render service, a render of one scene and method at
another spp (≥ 2) and seed compiles nothing new — spp and seed are kernel inputs, and the moments' scale is
an opaque one — once a power-of-two spp and another have been rendered (Mitsuba's sampler compiles one
kernel for each kind): a report's ladder of one configuration, whose passes keep to powers of two
(brdfkit.render.moments.power_of_two_passes), compiles one kernel for its 1-spp rung and one for the rest, not
one per rung."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def shadowed():
    """A sphere over a ground plane under a point light (shadows): 20×12 pixels."""
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    return loads(tiny_scene_toml(ground='{ model = "lambert", albedo = 0.5 }'))


def _fresh_kernels(fn) -> int:
    """How many kernels the render ``fn()`` returns compiled (the service counts each render's kernels and those
    that came from Dr.Jit's caches, in its meta)."""
    meta = fn().meta
    return meta["kernels"] - meta["cached_kernels"]


@pytest.mark.parametrize("renderer", ["local", "mitsuba"])
def test_one_kernel_for_every_spp_and_seed(mi, shadowed, renderer):
    from brdfkit.render.service import Method, clear_cache, render

    method = Method.local() if renderer == "local" else Method.mitsuba(max_depth=2, aovs=False)
    clear_cache()
    for spp in (2, 3):  # a power of two and another
        render(shadowed, method, spp=spp, seed=0)
    clear_cache()  # a fresh renderer of the scene: it compiles nothing either
    for spp, seed in ((16, 123), (5, 9), (12, 4), (64, 1)):
        assert _fresh_kernels(lambda: render(shadowed, method, spp=spp, seed=seed)) == 0, spp
