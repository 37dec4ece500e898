"""Work counts (brdfkit/render/work.py): the local renderer's formula, and the path-length probe against
what Mitsuba's path loop must do on scenes where the count is known."""

import pytest

from brdfkit.render.work import local_work, path_work
from scenes import tiny_scene_toml


def test_local_work_counts_one_ray_per_sample_and_one_evaluation_per_light_sample():
    w = local_work(spp=4, pixels=100, covered_fraction=0.25, light_samples=3, shadows=True)
    assert w.camera_samples == 400 and w.rays == 400 and w.path_vertices == 100
    assert w.brdf_evaluations == 300 and w.shadow_rays == 300 and w.total_rays == 700
    assert local_work(spp=4, pixels=100, covered_fraction=0.25, light_samples=3, shadows=False).shadow_rays == 0
    assert w.scaled(2).rays == 800


def _mi_scene(tmp_path, **kw):
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.scene import load_scene

    path = tmp_path / "s.toml"
    path.write_text(tiny_scene_toml(width=24, height=16, **kw))
    scene = load_scene(path)
    return lambda depth: build_mitsuba_scene(scene, max_depth=depth, spp=1)


def test_probe_on_a_lone_sphere_under_a_point_light(tmp_path):
    """Nothing to bounce onto: every hit gets one shadow ray, one BSDF evaluation and one BSDF sample,
    and its continuation ray escapes; depth ∞ does what depth 2 does."""
    build = _mi_scene(tmp_path)
    w2 = path_work(build(2), max_depth=2, spp=8)
    assert w2.camera_samples == 8 * 24 * 16
    assert 0 < w2.path_vertices < w2.camera_samples
    assert w2.shadow_rays == pytest.approx(w2.path_vertices)
    assert w2.brdf_evaluations == pytest.approx(2 * w2.path_vertices)
    assert w2.rays == pytest.approx(w2.camera_samples + w2.path_vertices)
    winf = path_work(build(-1), max_depth=-1, spp=8)
    assert winf.path_vertices == pytest.approx(w2.path_vertices)
    assert winf.rays == pytest.approx(w2.rays)


def test_probe_counts_more_vertices_with_depth_where_light_can_bounce(tmp_path):
    build = _mi_scene(tmp_path, ground='{ model = "lambert", albedo = 0.8 }')
    w = {d: path_work(build(d), max_depth=d, spp=4) for d in (2, 3, -1)}
    assert w[2].path_vertices < w[3].path_vertices < w[-1].path_vertices
    # depth 3 traces at most two rays after the camera ray's hit
    assert w[3].rays <= w[3].camera_samples * 3
    assert w[-1].shadow_rays <= w[-1].path_vertices
