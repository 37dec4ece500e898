"""The suite runner's own rules (the end-to-end run is in test_report.py)."""

import numpy as np
import pytest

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


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The suite on a small sphere-over-ground scene (shadows, interreflection), once for this module."""
    from brdfkit.report.suite import SuiteOptions, run_scene
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    scene = loads(tiny_scene_toml(width=16, height=12, ground='{ model = "lambert", albedo = 0.5 }'))
    return scene, run_scene(scene, SuiteOptions(ladder=(1, 8), reference_spp=64,
                                                store=tmp_path_factory.mktemp("store"), progress=False))


@pytest.mark.slow
def test_every_render_compared_carries_its_own_variance_and_verdict(tiny_run):
    """Each candidate of ≥ 2 spp has a variance of its own (no 1-spp render has one) and the verdict
    of noise_verdict on it; a Mitsuba render's variance is the per-sample moments of that very render
    (render_moments, same seed), not the reference's scaled by the spp ratio."""
    from brdfkit.compare.noise import AGREES, DIFFERS, noise_verdict
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import emission_scale, render_moments

    scene, r = tiny_run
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
    # HDR-FLIP only on request (all_metrics): then for every render and its floor
    assert all(c.metrics["flip_hdr"] != c.metrics["flip_hdr"] for c in r.candidates)


def test_all_metrics_adds_hdr_flip_to_every_render_and_the_floor(tmp_path):
    from brdfkit.report.suite import SuiteOptions, run_scene
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    scene = loads(tiny_scene_toml(width=16, height=12))
    r = run_scene(scene, SuiteOptions(ladder=(1, 8), reference_spp=64, store=tmp_path, progress=False,
                                      all_metrics=True))
    assert all(0 <= c.metrics["flip_hdr"] <= 1 for c in r.candidates)
    assert 0 < r.floors["flip_hdr"] < 1 and r.floor_image is None


def test_ladder_steps_chain_the_upper_rungs_and_keep_every_pass_seed_apart():
    from brdfkit.render.moments import pass_seeds
    from brdfkit.report.suite import CHAIN_FROM_SPP, FULL_LADDER, QUICK_LADDER, ladder_steps
    from brdfkit.scene import load_scene
    from brdfkit.scene.library import builtin_names

    sizes = {load_scene(n).camera.width * load_scene(n).camera.height for n in builtin_names()} | {512 * 512}
    for pixels in sizes:
        for ladder in (FULL_LADDER, QUICK_LADDER, (2, 100, 300, 1000)):
            steps = ladder_steps(ladder, pixels)
            assert [s[0] for s in steps] == list(ladder)
            below = 0
            for spp, samples, seed, passes in steps:
                # a rung is its own render up to CHAIN_FROM_SPP, above it the rung below plus the rest
                assert samples == (spp - below if below >= CHAIN_FROM_SPP else spp)
                assert 1 <= passes <= samples
                below = spp
            seeds = [k for _, _, seed, passes in steps for k in pass_seeds(seed, passes)]
            assert len(seeds) == len(set(seeds)), (pixels, ladder)
    top = ladder_steps(FULL_LADDER, 128 * 128)
    assert sum(s[1] for s in top) == 1 + 4 + 16 + 64 + 192 + 768  # not 1365
    # every pass of every rung above 1 spp of the suite's ladders takes one power-of-two spp: one compiled
    # kernel for them all (Mitsuba compiles apart for 1 spp, powers of two and other counts)
    from brdfkit.render.moments import split_passes

    for pixels in sizes:
        for ladder in (FULL_LADDER, QUICK_LADDER):
            per_pass = {n for _, samples, _, passes in ladder_steps(ladder, pixels) for n in split_passes(samples, passes)}
            assert all(n & (n - 1) == 0 for n in per_pass), (pixels, sorted(per_pass))


def test_power_of_two_passes_keep_the_memory_bound_and_fall_back_where_no_power_fits():
    from brdfkit.render.moments import MAX_SAMPLES_PER_PASS, passes_for, power_of_two_passes, split_passes

    for samples, pixels in [(192, 256 * 256), (192, 256 * 160), (768, 256 * 160), (512, 64 * 64), (4, 512 * 512)]:
        passes = power_of_two_passes(samples, pixels)
        sizes = set(split_passes(samples, passes))
        assert len(sizes) == 1, (samples, pixels, passes)
        n = sizes.pop()
        assert n & (n - 1) == 0 and n * pixels <= MAX_SAMPLES_PER_PASS and passes >= passes_for(samples, pixels)
    # an odd count has no power-of-two split but 1 spp passes: the memory bound's passes instead
    assert power_of_two_passes(999, 256 * 256) == passes_for(999, 256 * 256)


def test_a_chained_rung_is_one_render_of_all_its_samples():
    # combine(two renders with disjoint seeds) = render_moments over both passes' samples
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import combine, render_moments
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    mi_scene = build_mitsuba_scene(loads(tiny_scene_toml(width=16, height=12)), max_depth=-1, spp=1)
    whole = render_moments(mi_scene, spp=16, seed=5, passes=2, progress=False)
    parts = [render_moments(mi_scene, spp=8, seed=10 + k, passes=1, progress=False) for k in (0, 1)]
    both = combine(*parts)
    assert both.spp == 16 and whole.variance.max() > 0
    np.testing.assert_allclose(both.image, whole.image, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(both.variance, whole.variance, rtol=1e-4, atol=1e-9)
    assert not np.allclose(parts[0].image, parts[1].image)  # different samples


def test_still_moving_looks_at_every_region_against_its_own_floor():
    from brdfkit.report.suite import Candidate, _still_moving

    def rung(all_, region):
        c = Candidate("m", "m", "mitsuba", 1, 2, {}, np.zeros((1, 1, 3)), 0.0, 0.0)
        c.metrics, c.by_region = {"flip_ldr": all_}, {"model:ggx": {"flip_ldr": region}}
        return c

    floors, region_floors = {"flip_ldr": 0.01}, {"model:ggx": {"flip_ldr": 0.02}}
    assert not _still_moving(rung(0.100, 0.30), rung(0.095, 0.29), floors, region_floors)
    assert _still_moving(rung(0.100, 0.30), rung(0.085, 0.29), floors, region_floors)  # all pixels moved
    assert _still_moving(rung(0.100, 0.30), rung(0.095, 0.27), floors, region_floors)  # one model moved
    assert not _still_moving(rung(0.1, float("nan")), rung(0.1, 0.0), floors, region_floors)  # unscored region


@pytest.mark.slow
def test_a_ladder_stops_exactly_where_its_last_step_is_within_noise(tmp_path):
    from brdfkit.report.suite import ADAPTIVE_ABOVE_SPP, FULL_LADDER, SuiteOptions, _still_moving, run_scene
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    scene = loads(tiny_scene_toml(width=32, height=24, ground='{ model = "lambert", albedo = 0.8 }'))
    r = run_scene(scene, SuiteOptions(ladder=FULL_LADDER, reference_spp=4096, store=tmp_path, progress=False))
    methods = {c.method for c in r.candidates if c.renderer == "mitsuba"}
    assert len(methods) == 4
    for method in methods:
        rungs = sorted((c for c in r.candidates if c.method == method), key=lambda c: c.spp)
        at = [c.spp for c in rungs].index(ADAPTIVE_ABOVE_SPP)
        moving = _still_moving(rungs[at - 1], rungs[at], r.floors, r.region_floors)
        assert (rungs[-1].spp == FULL_LADDER[-1]) == moving, method
        assert (method in r.stopped) == (not moving) and r.stopped.get(method, ADAPTIVE_ABOVE_SPP) == ADAPTIVE_ABOVE_SPP
    # depth 2 is biased far beyond its noise at 64 spp here: it stops; unbounded path tracing is not
    assert "mitsuba depth 2" in r.stopped and "mitsuba depth ∞" not in r.stopped
    # the LDR-FLIP a stop was decided on is the metric of the final scores (kept, not recomputed)
    from brdfkit.compare import compare

    for c in r.candidates:
        if c.renderer == "mitsuba" and c.spp in (64, 256):
            fresh = compare(r.reference.image, c.image, metrics=("flip_ldr",), exposure=r.exposure, mask=r.mask)
            assert c.metrics["flip_ldr"] == pytest.approx(fresh["flip_ldr"].value, rel=1e-6)
            assert set(c.by_region["all"] if "all" in c.by_region else next(iter(c.by_region.values()))) >= \
                {"flip_ldr", "ssim", "delta_e2000"}
    top = next(c for c in r.candidates if c.method == "mitsuba depth ∞" and c.spp == 1024)
    below = next(c for c in r.candidates if c.method == "mitsuba depth ∞" and c.spp == 256)
    assert top.settings["added_to"] == 256 and top.seconds > below.seconds


def test_scores_computed_elsewhere_are_the_scores(tmp_path):
    # brdfkit report scores a copy of each scene in a worker and puts the scores on its own result
    import pickle

    from brdfkit.report.suite import SCORED_FIELDS, SuiteOptions, apply_scores, run_scene, score_scene, scores
    from brdfkit.scene import loads
    from scenes import tiny_scene_toml

    scene = loads(tiny_scene_toml(width=16, height=12))
    r = run_scene(scene, SuiteOptions(ladder=(1, 8), reference_spp=64, store=tmp_path, progress=False), score=False)
    here = score_scene(pickle.loads(pickle.dumps(r)))
    sent = pickle.loads(pickle.dumps(scores(pickle.loads(pickle.dumps(r)))))
    there = apply_scores(r, sent)
    np.testing.assert_equal(there.floors, here.floors)  # (NaN, HDR-FLIP not asked for, equals NaN here)
    assert there.floor_image is None
    for a, b in zip(there.candidates, here.candidates):
        np.testing.assert_equal([a.metrics, a.by_region, a.maps, a.verdict, a.significant_fraction],
                                [b.metrics, b.by_region, b.maps, b.verdict, b.significant_fraction])
    assert len(pickle.dumps(sent)) < len(pickle.dumps(r)) / 4
    assert set(SCORED_FIELDS) <= set(vars(there.candidates[0]))


@pytest.mark.slow  # its fixture, tiny_run, is the slow part (shared with the test above)
def test_an_effect_local_simulates_is_measured_at_the_same_spp_and_seed(tiny_run):
    """A local variant (no shadows, 64 spp) against the base ladder's 64-spp rung of the same seed, so
    the step is the effect alone (material-row's "no shadows 0.0066" was 64-spp noise against the
    256-spp base, beside the planner's measured 0)."""
    from brdfkit.compare import compare
    from brdfkit.report.suite import BASE_METHOD, LOCAL_VARIANT_SPP

    _, r = tiny_run
    step = next(s for s in r.questions.simulated if s.effect == "no shadows")
    base = next(c for c in r.candidates if c.method == BASE_METHOD and c.spp == LOCAL_VARIANT_SPP)
    variant = next(c for c in r.candidates if c.method == "local (no shadows)")
    assert variant.spp == LOCAL_VARIANT_SPP and f"at {LOCAL_VARIANT_SPP} spp" in step.method
    expected = compare(base.image, variant.image, metrics=["flip_ldr"], exposure=r.exposure, mask=r.mask)
    assert step.value("all") == pytest.approx(expected["flip_ldr"].value, rel=1e-6)
    assert step.value("all") > 0  # the sphere shadows the ground: a real effect, not 0
