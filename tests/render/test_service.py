"""The render service (brdfkit/render/service.py): one set of limits, cached builds, the variance of every
render of >= 2 spp, the spectral choice, picklable in- and outputs, one-line errors for bad settings."""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pytest

import brdfkit
from brdfkit.effects import Effects
from brdfkit.errors import UserError
from brdfkit.render import moments
from brdfkit.render.service import Method, Render, clear_cache, render
from brdfkit.scene import load_scene, loads
from scenes import tiny_scene_toml

PACKAGE = Path(brdfkit.__file__).parent


def _tiny(**kw):
    return loads(tiny_scene_toml(**kw))


def _small(name: str, width: int, height: int):
    scene = load_scene(name)
    scene.camera.width, scene.camera.height = width, height
    return scene


# --- one set of limits ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["MAX_SPP", "MIN_SPP", "SEED_LIMIT", "MAX_SAMPLES_PER_PASS"])
def test_each_limit_is_defined_once_in_the_package(name):
    pattern = re.compile(rf"^\s*{name}\s*(:[^=]*)?=", re.M)
    homes = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py") if pattern.search(p.read_text())]
    assert homes == ["render/moments.py"], homes


def test_the_service_refuses_what_the_limits_refuse():
    scene = _tiny()
    with pytest.raises(UserError, match=rf"spp: expected an integer in \[1, {moments.MAX_SPP}\]"):
        render(scene, Method.local(), spp=moments.MAX_SPP + 1)
    with pytest.raises(UserError, match="seed"):
        render(scene, Method.mitsuba(), spp=2, seed=moments.SEED_LIMIT)


@pytest.mark.parametrize("call, words", [
    (lambda s: render(s, Method.local(), spp=0), "spp"),
    (lambda s: render(s, Method.local(), spp=2.0), "spp"),
    (lambda s: render(s, Method.local(), spp=4, seed=-1), "seed"),
    (lambda s: render(s, Method.mitsuba(), spp=4, passes=5), "passes"),
    (lambda s: render(s, Method.mitsuba(), spp=1, passes=2), "passes"),
    (lambda s: render(s, Method.mitsuba(pixel_sampling="centre"), spp=1), "centre"),
    (lambda s: render(s, "local", spp=4), "method"),
    (lambda s: Method("gpu"), "method.renderer"),
    (lambda s: Method("local", max_depth=2), "mitsuba renderer only"),
    (lambda s: Method("local", spectral=True), "mitsuba renderer only"),
    (lambda s: Method.mitsuba(max_depth=0), "max_depth"),
    (lambda s: Method.mitsuba(integrator="bdpt"), "integrator"),
    (lambda s: Method.mitsuba(shadows=False), "shadows"),
    (lambda s: Method.local(nonsense=1), "effect_changes"),
])
def test_bad_settings_are_one_line_user_errors(call, words):
    with pytest.raises(UserError) as err:
        call(_tiny())
    assert words in str(err.value) and "\n" not in str(err.value), str(err.value)


# --- caching -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", [Method.local(), Method.mitsuba(max_depth=2)])
def test_a_cached_build_gives_the_pixels_of_a_fresh_one(method):
    scene = _tiny(width=16, height=12)
    clear_cache()
    first = render(scene, method, spp=4, seed=3)
    assert first.meta["scene_build_s"] > 0  # built
    again = render(scene, method, spp=4, seed=3)
    assert again.meta["scene_build_s"] == 0  # found in the cache
    other = render(_tiny(width=16, height=12), method, spp=4, seed=3)  # the same content, loaded again
    assert other.meta["scene_build_s"] == 0
    np.testing.assert_array_equal(first.image, again.image)
    np.testing.assert_array_equal(first.variance, other.variance)
    clear_cache()
    fresh = render(scene, method, spp=4, seed=3)
    np.testing.assert_array_equal(first.image, fresh.image)
    # a scene changed in place is not served the old build
    scene.camera.width = 8
    assert render(scene, method, spp=4, seed=3).image.shape == (12, 8, 3)


# --- the variance of a local render ------------------------------------------------------------------

def test_a_local_render_of_two_or_more_spp_carries_its_measured_variance():
    scene = _tiny(width=16, height=12, light="area")  # area-light samples: a noisy local render
    one = render(scene, Method.local(), spp=1, seed=0)
    assert one.variance is None and one.meta["estimator"] is None
    renders = [render(scene, Method.local(), spp=4, seed=s) for s in range(24)]
    assert all(r.variance is not None and r.variance.shape == r.image.shape for r in renders)
    assert renders[0].meta["estimator"] == moments.ESTIMATOR
    # The variance of the mean it states is the spread of independent renders' means (24 seeds).
    stated = np.mean([r.variance for r in renders], axis=0)
    spread = np.var([r.image for r in renders], axis=0, ddof=1)
    noisy = stated > 1e-6 * stated.max()
    assert noisy.mean() > 0.1
    ratio = spread[noisy].sum() / stated[noisy].sum()
    assert 0.7 < ratio < 1.4, ratio


def test_a_local_render_keeps_the_local_renderers_pixels_and_aovs():
    from brdfkit.render.local import LocalRenderer

    scene = _tiny(width=16, height=12, ground='{ model = "lambert", albedo = 0.3 }')
    r = render(scene, Method.local(), spp=4, seed=5)
    direct = LocalRenderer(scene, effects=r.method.effects).render(spp=4, seed=5)
    np.testing.assert_allclose(r.image, direct.image, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(r.mask, direct.mask, atol=1e-6)
    np.testing.assert_allclose(r.depth, direct.depth, rtol=1e-5, atol=1e-6)
    for k in range(len(scene.shapes)):
        np.testing.assert_array_equal(r.object_mask(k), direct.object_mask(k))
    assert r.object_mask(0).any() and r.object_mask(1).any()


def test_timed_renders_warm_up_once_and_state_compilation_apart():
    scene = _tiny(width=16, height=12)
    clear_cache()
    r = render(scene, Method.local(), spp=4, seed=1, timed=True)
    assert r.seconds > 0 and r.compile_seconds >= 0 and r.meta["warmup_s"] > 0
    again = render(scene, Method.local(), spp=16, seed=2, timed=True)
    assert again.seconds > 0 and again.meta["warmup_s"] == 0  # warmed up already
    assert render(scene, Method.local(), spp=4, seed=1).meta["warmup_s"] == 0  # untimed: none


@pytest.mark.parametrize("method", [Method.local(), Method.mitsuba(max_depth=2, aovs=False)])
def test_a_cheap_render_is_timed_again_and_its_time_is_the_median(method):
    from brdfkit.render.timing import MAX_TIMINGS, REPEAT_UNTIL_S, median

    scene = _tiny(width=16, height=12)
    clear_cache()
    calls = []
    once = render(scene, method, spp=4, seed=3, timed=True)
    r = render(scene, method, spp=4, seed=3, repeat_timing=True, on_pass=calls.append)
    assert len(once.timings) == 1 and once.seconds == once.timings[0]
    # a render of milliseconds: timed until the timings add up to REPEAT_UNTIL_S or number MAX_TIMINGS
    assert 2 <= len(r.timings) <= MAX_TIMINGS
    assert len(r.timings) == MAX_TIMINGS or sum(r.timings) >= REPEAT_UNTIL_S
    assert sum(r.timings[:-1]) < REPEAT_UNTIL_S
    assert r.seconds == median(r.timings) and all(t > 0 for t in r.timings)
    assert calls == [0]  # the repeats are the render's timing only: no hooks, and the image is the first's
    np.testing.assert_array_equal(r.image, once.image)
    np.testing.assert_array_equal(r.variance, once.variance)


def test_a_render_timed_slower_than_the_repeat_bound_is_timed_once():
    from brdfkit.render.timing import REPEAT_BELOW_S, repeat

    calls = []
    assert repeat(lambda: calls.append(1), REPEAT_BELOW_S) == (REPEAT_BELOW_S,) and calls == []
    assert len(repeat(lambda: calls.append(1), REPEAT_BELOW_S / 10)) >= 2 and calls


def test_a_timings_spread_is_its_range_at_least_the_relative_floor():
    from brdfkit.render.timing import MIN_RELATIVE_SPREAD, spread

    assert spread((1.0, 1.0, 1.0)) == (1.0 - MIN_RELATIVE_SPREAD, 1.0 + MIN_RELATIVE_SPREAD)
    assert spread((0.5, 1.0, 2.0)) == (0.5, 2.0)


# --- the spectral choice -----------------------------------------------------------------------------

def _spectral_scene():
    return loads(tiny_scene_toml(width=12, height=8, material='{ model = "lambert", albedo = { type = "colorchecker", name = "red" } }'))


@pytest.mark.slow  # ~5 s: the first spectral kernels of the run
def test_a_scene_that_gives_spectra_renders_spectrally_through_every_api(tmp_path):
    from brdfkit.render.references import get_reference, render_reference
    from brdfkit.testing import render_scene

    scene = _spectral_scene()
    assert scene.has_spectra()
    grey = _tiny(width=12, height=8)
    assert render(scene, Method.mitsuba(), spp=2).meta["variant"].endswith("_spectral")
    assert render(grey, Method.mitsuba(), spp=2).meta["variant"].endswith("_rgb")
    assert render(scene, Method.mitsuba(spectral=False), spp=2).meta["variant"].endswith("_rgb")
    assert render(grey, Method.mitsuba(spectral=True), spp=2).meta["variant"].endswith("_spectral")
    assert render_reference(scene, spp=2, max_depth=2).meta["variant"].endswith("_spectral")
    assert render_reference(scene, spp=2, max_depth=2, spectral=False).meta["variant"].endswith("_rgb")
    stored = get_reference(scene, spp=2, max_depth=2, store=tmp_path)
    assert stored.meta["variant"].endswith("_spectral") and stored.meta["effects"]["spectral"] is True
    assert get_reference(scene, spp=2, max_depth=2, store=tmp_path).path == stored.path  # found again
    ref = render_scene(scene, renderer="mitsuba", spp=2, max_depth=2)
    assert ref.meta["variant"].endswith("_spectral")
    # The local renderer is RGB whatever the scene gives.
    assert render(scene, Method.local(), spp=2).meta["variant"].endswith("_rgb")


# --- picklable (a Dask task runs render) -------------------------------------------------------------

def test_method_and_render_pickle():
    scene = _tiny(width=8, height=6)
    for method in (Method.local(shading="flat"), Method.mitsuba(max_depth=2, effects=Effects(ambient=False))):
        assert pickle.loads(pickle.dumps(method)) == method
        r = render(scene, method, spp=2, seed=4)
        back = pickle.loads(pickle.dumps(r))
        assert isinstance(back, Render) and back.method == r.method and back.meta == r.meta
        np.testing.assert_array_equal(back.image, r.image)
        np.testing.assert_array_equal(back.variance, r.variance)
    assert pickle.loads(pickle.dumps(scene)) is not scene  # the scene travels too


def test_describe_names_the_method():
    assert Method.mitsuba(max_depth=2).describe() == "mitsuba path, depth 2"
    assert Method.mitsuba(spectral=True).describe() == "mitsuba path, depth ∞, spectral"
    assert Method.local(Effects(shading="gouraud", shadows=False)).describe() == "local (gouraud shading, no shadows)"
