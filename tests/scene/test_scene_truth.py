"""A material's truth: what the local renderer draws (the material) and what the path tracer renders for
it (the truth), in the scene file and the Python API."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from brdfkit.brdf import BlinnPhong, Microfacet
from brdfkit.errors import UserError
from brdfkit.scene import dumps, load, loads, scene_hash
from brdfkit.scene.model import Shape

SCENE = """
[camera]
origin = [0, 0.5, 4]
target = [0, 0, 0]
width = 24
height = 16

[materials]
copper = { model = "ggx", alpha = 0.09, fresnel = { type = "conductor", eta = [0.2, 0.92, 1.1], k = [3.9, 2.45, 2.14] } }
stand_in = { model = "blinn-phong", kd = 0, ks = [0.9, 0.6, 0.5], exponent = 200, truth = "copper" }

[[shapes]]
type = "sphere"
material = "stand_in"

[[shapes]]
type = "sphere"
center = [2.5, 0, 0]
material = { model = "phong", kd = 0.1, ks = 0.5, exponent = 40, truth = { model = "ggx", alpha = 0.2, kd = 0.1 } }

[[shapes]]
type = "sphere"
center = [-2.5, 0, 0]
material = "copper"

[[lights]]
type = "point"
position = [0, 3, 3]
intensity = 20
"""


def write(tmp_path, text: str):
    p = tmp_path / "scene.toml"
    p.write_text(textwrap.dedent(text))
    return p


def test_a_material_names_its_truth_by_name_or_inline(tmp_path):
    scene = load(write(tmp_path, SCENE))
    a, b, c = scene.shapes
    assert isinstance(a.material, BlinnPhong) and isinstance(a.truth, Microfacet)
    assert a.reference_material is a.truth and a.truth.alpha == pytest.approx(0.09)
    assert b.material.model == "phong" and b.truth.alpha == pytest.approx(0.2)
    assert c.truth is None and c.reference_material is c.material  # no truth: the material itself
    assert scene.has_truths and not scene.with_truths().has_truths
    drawn = scene.with_truths()
    assert [s.material.to_spec() for s in drawn.shapes] == [s.reference_material.to_spec() for s in scene.shapes]


def test_truths_round_trip_and_count_in_the_hash(tmp_path):
    scene = load(write(tmp_path, SCENE))
    again = loads(dumps(scene))
    assert scene_hash(again) == scene_hash(scene)
    assert [s.truth.to_spec() if s.truth else None for s in again.shapes] == \
        [s.truth.to_spec() if s.truth else None for s in scene.shapes]
    assert scene_hash(scene.with_truths()) != scene_hash(scene)  # the local pixels differ: another scene


def test_a_reference_renders_the_truth_and_is_shared_by_every_stand_in(tmp_path):
    from dataclasses import replace

    from brdfkit.brdf import Phong
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import render_moments
    from brdfkit.render.references import expected_meta

    scene = load(write(tmp_path, SCENE))
    truth = scene.with_truths()
    other = replace(scene, shapes=[replace(scene.shapes[0], material=Phong(0.0, 0.7, 80))] + scene.shapes[1:])
    key = lambda s: expected_meta(s, spp=16, max_depth=-1, seed=0)["scene_hash"]  # noqa: E731
    assert key(scene) == key(truth) == key(other)  # one reference for every stand-in of these truths
    images = [render_moments(build_mitsuba_scene(s, max_depth=-1, spp=1), spp=8, seed=3, progress=False).image
              for s in (scene, truth)]
    np.testing.assert_array_equal(images[0], images[1])
    bare = replace(scene, shapes=[replace(s, truth=None) for s in scene.shapes])  # the stand-ins path traced
    assert not np.allclose(render_moments(build_mitsuba_scene(bare, max_depth=-1, spp=1), spp=8, seed=3,
                                          progress=False).image, images[0])


@pytest.mark.parametrize("change, key, needle", [
    ('truth = "copper"', "materials.stand_in.truth", "no material named 'nickel'"),
    ('truth = "copper"', "materials.stand_in.truth", "a truth of its own"),
    ('truth = "copper"', "materials.stand_in.truth", "expected a table"),
])
def test_truth_errors_name_file_key_and_what_is_allowed(tmp_path, change, key, needle):
    replacement = {"no material named 'nickel'": 'truth = "nickel"',
                   "a truth of its own": 'truth = "copper2"',
                   "expected a table": "truth = 5"}[needle]
    text = SCENE.replace(change, replacement)
    if needle == "a truth of its own":
        text = text.replace("[materials]\n", '[materials]\ncopper2 = { model = "lambert", truth = "copper" }\n')
    with pytest.raises(UserError) as info:
        load(write(tmp_path, text))
    msg = str(info.value)
    assert msg.startswith(f"{tmp_path / 'scene.toml'}: {key}") and needle in msg and "\n" not in msg


def test_python_api_takes_a_truth_and_checks_it():
    truth = Microfacet("ggx", alpha=0.3)
    s = Shape("sphere", BlinnPhong(0.2, 0.3, 20), truth=truth)
    assert s.reference_material is truth
    with pytest.raises(ValueError, match="truth: expected a brdfkit BRDF"):
        Shape("sphere", BlinnPhong(0.2, 0.3, 20), truth={"model": "ggx"})
