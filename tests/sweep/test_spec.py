"""Sweep files: expansion into points, key paths, validation errors, content keys."""

from __future__ import annotations

import json

import pytest

from _sweep_helpers import spec_text
from brdfkit.errors import UserError
from brdfkit.sweep import loads_spec, make_plan
from brdfkit.sweep import paths


def spec(text: str, tmp_path=None):
    return loads_spec(text, label="s.toml", base_dir=tmp_path or ".")


def test_grid_is_the_product_of_its_axes_and_points_add():
    s = spec(spec_text(exponents=(1, 2, 3), roughness=(0.2, 0.4)) + """
[[points]]
"model.exponent" = 7
"reference_model" = { model = "beckmann", roughness = 0.3 }
""")
    assert len(s.points) == 3 * 2 + 1
    # Tables in a point are key paths too; the new model name starts that table afresh.
    assert s.axes == ["model.exponent", "reference_model.roughness", "reference_model.model"]
    assert [p.value("model.exponent") for p in s.points[:6]] == [1, 1, 2, 2, 3, 3]
    last = s.points[-1]
    # A whole table replaces: nothing of the base ggx table is left but what the point gives.
    assert last.reference_model == {"model": "beckmann", "roughness": 0.3}
    assert last.origin == "points[0]"


def test_setting_a_model_name_starts_the_table_afresh():
    s = spec(spec_text() + """
[[points]]
model = { model = "phong", exponent = 5 }
""")
    p = s.points[-1]
    assert p.model == {"model": "phong", "exponent": 5}  # kd, ks of the blinn-phong base are gone
    assert make_plan(s).points[-1].info["model"] == "phong"


def test_several_grids_and_scene_overrides_reach_the_scene():
    s = spec("""
scenes = ["sphere-point"]
[scene]
camera.width = 20
"camera.height" = 20
[[grid]]
"scene.lights[0].position" = [[2, 3, 4], [0, 5, 0]]
[[grid]]
scene.camera.fov = [30, 50]
""")
    plan = make_plan(s)
    assert len(plan.points) == 4
    assert {j.scene.camera.width for j in plan.points} == {20}
    assert [tuple(j.scene.lights[0].position) for j in plan.points[:2]] == [(2, 3, 4), (0, 5, 0)]
    assert [j.scene.camera.fov_deg for j in plan.points[2:]] == [30, 50]


def test_light_ring_replaces_the_lights_and_shares_the_intensity():
    s = spec("""
scenes = ["sphere-point"]
[light_ring]
intensity = 60
radius = 3
height = 2
[grid]
"light_ring.count" = [1, 4]
""")
    one, four = make_plan(s).points
    assert len(one.scene.lights) == 1 and len(four.scene.lights) == 4
    assert four.scene.lights[0].intensity == pytest.approx((15, 15, 15))
    assert four.scene.lights[1].position == pytest.approx((0, 2, 3))
    assert four.info["lights"] == 4


def test_model_shapes_by_name_and_index(tmp_path):
    scene = tmp_path / "two.toml"
    scene.write_text("""
[camera]
width = 8
height = 8
[[shapes]]
type = "sphere"
name = "ball"
material = { model = "lambert", albedo = 0.5 }
[[shapes]]
type = "rectangle"
to_world = { translate = [0, 0, -2] }
material = { model = "lambert", albedo = 0.5 }
[[lights]]
type = "point"
position = [0, 0, 4]
intensity = 10
""")
    s = spec('scenes = ["two.toml"]\nmodel_shapes = ["ball"]\n[model]\nmodel = "phong"\n', tmp_path)
    job = make_plan(s).points[0]
    assert [sh.material.model for sh in job.scene.shapes] == ["phong", "lambert"]
    with pytest.raises(UserError, match=r"model_shapes\[0\]: the scene has 2 shapes .* got 5"):
        make_plan(spec('scenes = ["two.toml"]\nmodel_shapes = [5]\n[model]\nmodel = "phong"\n', tmp_path))


@pytest.mark.parametrize("text, message", [
    ('scenes = ["sphere-point"]\nscene_s = 1', r"^s.toml: scene_s: unknown key; allowed: name, description, scenes"),
    ('name = "x"', r"^s.toml: scenes: required key is missing"),
    ('scenes = ["sphere-point"]\n[local]\nspp = 0', r"^s.toml: local.spp: expected an integer in \[1, \d+\], got 0"),
    ('scenes = ["sphere-point"]\n[local]\nshading = "smooth"', r"^s.toml: local.shading: expected one of 'flat'"),
    ('scenes = ["sphere-point"]\n[reference]\nseeds = [3, 3]', r"reference.seeds: expected 1 or 2 different seeds"),
    ('scenes = ["sphere-point"]\n[compare]\nmetrics = ["flipp"]',
     r"compare.metrics\[0\]: unknown metric 'flipp'; choose from flip_ldr \(flip\), flip_hdr.*; did you mean 'flip'\?"),
    ('scenes = ["sphere-point"]\n[grid]\n"model.exponent" = [1, 2]',
     r"grid.model.exponent\[0\]: model.exponent: the file has no \[model\] table"),
    ('scenes = ["sphere-point"]\n[grid]\n"local.spps" = [1]', r"grid.local.spps: local.spps: unknown key 'spps' of \[local\]"),
    ('scenes = ["sphere-point"]\n[grid]\n"local.spp" = 4', r"grid.local.spp: expected an array of one or more values for the axis local.spp, got 4"),
    ('scenes = ["sphere-point"]\n[grid]\n"lights[0].x" = [1]', r"lights\[0\].x: cannot be varied; a path starts with one of scenes, model"),
    ('scenes = ["sphere-point"]\n[grid]\n"scene.lights[0" = [1]', r"expected \[INDEX\] after 'lights'"),
    ('scenes = ["nope"]', r"^s.toml: scenes: 'nope': no such scene file or built-in scene; built-ins: sphere-point"),
    ('scenes = ["sphere-point"]\n[plots]\nx = "local.spp"', r"plots: expected \[\[plots\]\] tables"),
    ('scenes = ["sphere-point"]\n[[plots]]\nx = "local.spp"', r"plots\[0\].x: expected one of the paths the sweep varies"),
    ('scenes = ["sphere-point"]\n[[points]]\n"scene.lights[3].position" = [0, 1, 2]',
     r"^s.toml: points\[0\]: scene.lights\[3\].position: lights\[3\]: scene 'sphere-point' has 1 entries"),
])
def test_mistakes_name_the_file_the_key_path_the_value_and_what_is_allowed(text, message):
    with pytest.raises(UserError, match=message):
        make_plan(spec(text))


def test_a_bad_value_in_one_point_names_the_point_and_the_key():
    text = spec_text(exponents=(10, -1))
    with pytest.raises(UserError) as err:
        make_plan(spec(text))
    msg = str(err.value)
    assert msg.startswith("s.toml: grid: model.exponent[1], reference_model.roughness[0]: model.exponent: ")
    assert "-1" in msg and "\n" not in msg


def test_scene_validation_errors_come_through_with_their_key_path():
    with pytest.raises(UserError, match=r"grid: scene.camera.width\[0\]: scene sphere-point: camera.width: "
                                        r"expected an integer in \[1, 16384\], got 0"):
        make_plan(spec('scenes = ["sphere-point"]\n[grid]\n"scene.camera.width" = [0]'))


def test_keys_follow_content_not_wording():
    a = make_plan(spec(spec_text()))
    # The same sweep written differently: axes in another order, a nested table for the model, the grey
    # kd as three numbers.  Same content → the same keys.
    text_b = spec_text().replace('kd = 0.2\nks = 0.8', 'kd = [0.2, 0.2, 0.2]\nks = 0.8')
    text_b = text_b.replace('"model.exponent" = [10, 100]\n"reference_model.roughness" = [0.2, 0.5]',
                            '[grid.reference_model]\nroughness = [0.2, 0.5]\n[grid.model]\nexponent = [10, 100]')
    b = make_plan(spec(text_b))
    assert sorted(a.point_keys()) == sorted(b.point_keys())
    assert sorted(a.refs) == sorted(b.refs)
    # A changed value changes that point's key only.
    c = make_plan(spec(spec_text(exponents=(10, 101))))
    assert len(set(a.point_keys()) & set(c.point_keys())) == 2
    # References are shared by the points that need the same one: 2 roughness values × 2 seeds.
    assert len(a.refs) == 4 and all(len(j.refs) == 2 for j in a.points)


def test_duplicates_are_one_point_and_reference_scenes_get_distinct_names():
    s = spec(spec_text(exponents=(10, 10)))
    plan = make_plan(s)
    assert len(plan.points) == 2 and plan.duplicates == 2
    names = {r.scene.name for r in plan.refs.values()}
    assert len(names) == 2 and all(n.startswith("sphere-point-") for n in names)


def test_paths_round_trip_and_assign():
    steps = paths.parse("lights[0].position", where="x")
    assert steps == ("lights", 0, "position") and paths.text(steps) == "lights[0].position"
    data = {"lights": [{"type": "point", "position": [0, 0, 0]}]}
    paths.assign(data, steps, [1, 2, 3], where="x", what="scene")
    assert data["lights"][0]["position"] == [1, 2, 3]
    paths.assign(data, ("lights", 0, "type"), "spot", where="x", what="scene")
    assert data["lights"][0] == {"type": "spot"}  # a new kind starts its table afresh
    with pytest.raises(UserError, match=r"x: lights\[2\]: scene has 1 entries"):
        paths.assign(data, ("lights", 2, "type"), "spot", where="x", what="scene")


def test_the_readme_example_is_valid_and_what_the_readme_says():
    from pathlib import Path

    from brdfkit.sweep import load_spec

    example = Path(__file__).resolve().parents[2] / "brdfkit" / "sweep" / "examples" / "blinn-phong-vs-ggx.toml"
    s = load_spec(example)
    plan = make_plan(s)
    assert s.axes == ["model.exponent", "reference_model.roughness"]
    assert len(plan.points) == 40 and len(plan.refs) == 10
    assert json.loads(plan.points[0].info["reference_model_spec"])["distribution"] == "ggx"


def test_a_sweep_file_that_is_not_a_regular_small_toml_file_is_one_clear_error(tmp_path):
    """The sweep file is read by the same TOML-file reader as scene files: a device or a pipe is refused
    before it is read (``/dev/zero`` would be read without end, a FIFO would block), and so is deep
    nesting, which would exhaust Python's recursion in the parser."""
    import os

    from brdfkit.sweep import load_spec

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'name = "caf\xe9"\n')
    for path, needle in (("/dev/zero", "not a regular file"), (fifo, "not a regular file"),
                         (tmp_path, "is a folder, not a sweep file"), (tmp_path / "none.toml", "no such sweep file"),
                         (deep, "nested more than"), (latin, "not UTF-8 text")):
        with pytest.raises(UserError, match=needle) as err:
            load_spec(path)
        assert str(path) in str(err.value)
