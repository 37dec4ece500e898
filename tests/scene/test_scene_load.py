"""Scene TOML → Scene: values, transforms, materials, round trips and every validation error path."""

from __future__ import annotations

import math
import re
import textwrap

import numpy as np
import pytest

from brdfkit.brdf import MODELS, model_names, Lambert, Phong
from brdfkit.errors import UserError
from brdfkit.scene import dumps, load, loads, scene_hash, scene_to_dict
from brdfkit.scene.model import AmbientLight, AreaLight, DirectionalLight, PointLight, SpotLight

BASE = """
[camera]
origin = [0, 0, 5]

[[shapes]]
type = "sphere"
material = { model = "lambert", albedo = 0.5 }

[[lights]]
type = "point"
position = [0, 3, 3]
intensity = 10
"""

CUBE_OBJ = """\
v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
f 1 2 3 4
"""


def write(tmp_path, text: str, name: str = "scene.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def error_of(tmp_path, text: str, name: str = "scene.toml") -> str:
    path = write(tmp_path, text, name)
    with pytest.raises(UserError) as info:
        load(path)
    return str(info.value)


# --- values -------------------------------------------------------------------------------------

def test_minimal_scene_defaults_and_values(tmp_path):
    s = load(write(tmp_path, BASE))
    assert s.name == "scene"  # the file's stem when no name is set
    assert s.camera.kind == "perspective" and s.camera.origin == (0.0, 0.0, 5.0)
    assert s.camera.fov_deg == 40.0 and (s.camera.width, s.camera.height) == (256, 256)
    (shape,) = s.shapes
    assert shape.kind == "sphere" and shape.params == {"center": (0.0, 0.0, 0.0), "radius": 1.0}
    assert shape.material == Lambert(0.5)
    (light,) = s.lights
    assert isinstance(light, PointLight) and light.intensity == (10.0, 10.0, 10.0)
    assert light.attenuation == (0.0, 0.0, 1.0)
    assert s.source == str(tmp_path / "scene.toml")


def test_every_light_type(tmp_path):
    s = load(write(tmp_path, BASE + """
[[lights]]
type = "directional"
direction = [0, 0, -2]
irradiance = [1, 2, 3]
[[lights]]
type = "spot"
position = [0, 4, 0]
target = [0, 0, 0]
intensity = [5, 5, 5]
cutoff_angle = 40
[[lights]]
type = "area"
shape = "sphere"
center = [1, 2, 3]
radius = 0.5
radiance = 4
[[lights]]
type = "area"
shape = "rectangle"
to_world = { translate = [0, 2, 0] }
radiance = [1, 0, 0]
[[lights]]
type = "ambient"
radiance = 0.1
"""))
    _, d, sp, asph, arect, amb = s.lights
    assert isinstance(d, DirectionalLight) and d.direction == (0.0, 0.0, -1.0)  # normalised
    assert isinstance(sp, SpotLight) and sp.cutoff_angle_deg == 40.0
    assert sp.beam_width_deg == 30.0  # Mitsuba's default: three quarters of the cutoff
    assert isinstance(asph, AreaLight) and (asph.center, asph.radius) == ((1.0, 2.0, 3.0), 0.5)
    assert isinstance(arect, AreaLight) and arect.to_world[1, 3] == 2.0
    assert isinstance(amb, AmbientLight) and amb.radiance == (0.1, 0.1, 0.1)


def test_named_materials_are_shared_and_equal_inline(tmp_path):
    s = load(write(tmp_path, """
[camera]
[materials]
shiny = { model = "phong", kd = 0.4, ks = 0.3, exponent = 50 }
[[shapes]]
type = "sphere"
material = "shiny"
[[shapes]]
type = "cube"
material = { model = "phong", kd = 0.4, ks = 0.3, exponent = 50 }
[[lights]]
type = "ambient"
radiance = 1
"""))
    assert s.shapes[0].material == s.shapes[1].material == Phong(kd=0.4, ks=0.3, exponent=50)


def test_mesh_filename_resolves_relative_to_the_scene_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "quad.obj").write_text(CUBE_OBJ)
    s = load(write(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfilename = "sub/quad.obj"')))
    assert s.shapes[0].params["filename"] == str((tmp_path / "sub" / "quad.obj").resolve())


# --- transforms ---------------------------------------------------------------------------------

def _shape_world(tmp_path, to_world: str) -> np.ndarray:
    text = BASE.replace('type = "sphere"', f'type = "cube"\nto_world = {to_world}')
    return load(write(tmp_path, text)).shapes[0].to_world


def test_transform_table_applies_scale_then_rotate_then_translate(tmp_path):
    m = _shape_world(tmp_path, '{ translate = [1, 2, 3], rotate = { axis = [0, 0, 1], angle = 90 }, scale = [2, 1, 1] }')
    # The point (1, 0, 0): scale → (2, 0, 0); rotate 90° about +z (right-handed) → (0, 2, 0); translate.
    assert np.allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1], atol=0, rtol=0)


def test_transform_array_applies_steps_in_listed_order(tmp_path):
    m = _shape_world(tmp_path, '[ { translate = [1, 0, 0] }, { rotate = { axis = [0, 0, 1], angle = 90 } } ]')
    # Translate first: (0, 0, 0) → (1, 0, 0), then rotate → (0, 1, 0).
    assert np.allclose(m @ [0, 0, 0, 1], [0, 1, 0, 1], atol=1e-15)


def test_transform_matrix_and_exact_quarter_turns(tmp_path):
    m = _shape_world(tmp_path, '{ matrix = [[1, 0, 0, 5], [0, 2, 0, 0], [0, 0, 3, 0], [0, 0, 0, 1]] }')
    assert np.array_equal(m, np.diag([1.0, 2.0, 3.0, 1.0]) + np.pad([[5.0]], ((0, 3), (3, 0))))
    r = _shape_world(tmp_path, '{ rotate = { axis = [1, 0, 0], angle = -90 } }')
    assert np.array_equal(r[:3, :3] @ [0, 0, 1], [0.0, 1.0, 0.0])  # exactly, no 6e-17 residue
    r = _shape_world(tmp_path, '{ rotate = { axis = [1, 1, 0], angle = 30 } }')
    assert np.allclose(r[:3, :3] @ r[:3, :3].T, np.eye(3), atol=1e-15)
    assert math.isclose(np.trace(r[:3, :3]), 1 + 2 * math.cos(math.radians(30)), rel_tol=1e-14)


# --- round trips --------------------------------------------------------------------------------

def test_round_trip_through_dumps_keeps_content(tmp_path):
    (tmp_path / "quad.obj").write_text(CUBE_OBJ)
    text = """
name = "trip"
description = "round trip"
[camera]
type = "orthographic"
scale = 2.5
width = 33
height = 17
[[shapes]]
type = "mesh"
filename = "quad.obj"
to_world = [ { scale = [1, 2, 3] }, { rotate = { axis = [0, 1, 1], angle = 17 } } ]
material = { model = "microfacet", alpha = 0.3, fresnel = { type = "conductor", eta = [0.2, 0.9, 1.1], k = [3.9, 2.4, 2.1] } }
[[shapes]]
type = "torus"
major_radius = 2
minor_radius = 0.5
segments = [7, 5]
material = { model = "blinn-phong", kd = [0.1, 0.2, 0.3], ks = 0.2, exponent = 7, form = "approx" }
[[shapes]]
type = "icosphere"
subdivisions = 3
material = { model = "lambert", albedo = [0.9, 0.1, 0.2] }
[[lights]]
type = "spot"
position = [1, 2, 3]
target = [0, 0.5, 0]
intensity = [1, 2, 3]
cutoff_angle = 25
beam_width = 25
attenuation = [1, 0.5, 0.25]
[[lights]]
type = "area"
shape = "rectangle"
to_world = { rotate = { axis = [1, 0, 0], angle = 180 } }
radiance = 3
"""
    s1 = load(write(tmp_path, text))
    out = dumps(s1, base_dir=tmp_path)
    assert 'filename = "quad.obj"' in out
    s2 = loads(out, base_dir=tmp_path)
    assert scene_to_dict(s2) == scene_to_dict(s1)
    assert scene_hash(s2) == scene_hash(s1)
    assert dumps(s2, base_dir=tmp_path) == out  # a fixed point


# --- every validation error path ----------------------------------------------------------------

ERRORS = [
    # (what, replace this, with this, expected message after "scene.toml: ")
    ("negative intensity", "intensity = 10", "intensity = [-1, 0, 0]",
     "lights[0].intensity: expected 3 numbers in [0, 1e+15] (or one, for grey), got [-1, 0, 0]"),
    ("unknown key (typo)", "intensity = 10", "intensty = 10",
     "lights[0].intensty: unknown key; allowed: type, position, intensity, attenuation; did you mean 'intensity'?"),
    ("unknown top-level key", "[camera]", "resolution = 3\n[camera]",
     "resolution: unknown key; allowed: name, description, camera, materials, shapes, lights, local"),
    ("wrong type: string for a vector", "origin = [0, 0, 5]", 'origin = "0 0 5"',
     "camera.origin: expected 3 finite numbers, got '0 0 5'"),
    ("wrong type: float resolution", "origin = [0, 0, 5]", "origin = [0, 0, 5]\nwidth = 12.5",
     "camera.width: expected an integer in [1, 16384], got 12.5"),
    ("boolean is not a number", "position = [0, 3, 3]", "position = [0, true, 3]",
     "lights[0].position: expected 3 finite numbers, got [0, true, 3]"),
    ("unknown shape type", 'type = "sphere"', 'type = "sphre"',
     "shapes[0].type: expected one of 'sphere', 'rectangle', 'cube', 'mesh', 'icosphere', 'torus', got 'sphre'; did you mean 'sphere'?"),
    ("missing required light key", "intensity = 10", "",
     "lights[0].intensity: required key is missing"),
    ("missing material", 'material = { model = "lambert", albedo = 0.5 }', "",
     "shapes[0].material: required key is missing"),
    ("unknown model", 'model = "lambert"', 'model = "lambertian"',
     f"shapes[0].material.model: expected one of {', '.join(map(repr, model_names()))}, got 'lambertian'; did you mean 'lambert'?"),
    ("bad material parameter value", "albedo = 0.5", "albedo = 1.5",
     "shapes[0].material.albedo: expected 3 numbers in [0, 1] (or one, for grey), got 1.5"),
    ("unknown material parameter", "albedo = 0.5", "albedo = 0.5, roughness = 2",
     "shapes[0].material.roughness: unknown parameter for model 'lambert'; allowed: albedo"),
    ("undefined named material", 'material = { model = "lambert", albedo = 0.5 }', 'material = "chalk"',
     "shapes[0].material: no material named 'chalk' in [materials]; defined: none defined"),
    ("negative radius", 'type = "sphere"', 'type = "sphere"\nradius = -1',
     "shapes[0].radius: expected a number > 0, got -1"),
    ("to_world on a sphere", 'type = "sphere"', 'type = "sphere"\nto_world = { scale = 2 }',
     "shapes[0].to_world: unknown key; allowed: type, name, material, center, radius"),
    ("singular transform", 'type = "sphere"', 'type = "cube"\nto_world = { scale = [1, 0, 1] }',
     "shapes[0].to_world.scale: expected non-zero scale factors, got [1, 0, 1]"),
    ("singular matrix", 'type = "sphere"', 'type = "cube"\nto_world = { matrix = [[1,0,0,0],[1,0,0,0],[0,0,1,0],[0,0,0,1]] }',
     "shapes[0].to_world: shrinks the shape to 0 of its size along some axis; expected at least 1e-09 "
     "(a zero or vanishing scale flattens it)"),
    ("projective matrix", 'type = "sphere"', 'type = "cube"\nto_world = { matrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]] }',
     "shapes[0].to_world.matrix: expected an affine matrix (last row [0, 0, 0, 1]), got last row [0, 0, 1, 1]"),
    ("matrix mixed with steps", 'type = "sphere"',
     'type = "cube"\nto_world = { scale = 2, matrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]] }',
     "shapes[0].to_world.matrix: cannot be combined with scale, rotate or translate in one table; use an array of steps"),
    ("two ops in one step", 'type = "sphere"', 'type = "cube"\nto_world = [ { scale = 2, translate = [1, 0, 0] } ]',
     "shapes[0].to_world[0]: expected exactly one of scale, rotate, translate, matrix per step, got scale, translate"),
    ("rotate without angle", 'type = "sphere"', 'type = "cube"\nto_world = { rotate = { axis = [0, 1, 0] } }',
     "shapes[0].to_world.rotate.angle: required key is missing"),
    ("zero rotation axis", 'type = "sphere"', 'type = "cube"\nto_world = { rotate = { axis = [0, 0, 0], angle = 3 } }',
     "shapes[0].to_world.rotate.axis: expected a non-zero vector, got [0, 0, 0]"),
    ("beam_width > cutoff_angle", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "spot"\nposition = [0, 3, 3]\ntarget = [0, 0, 0]\nintensity = 10\ncutoff_angle = 20\nbeam_width = 25',
     "lights[0].beam_width: expected a number in [0, cutoff_angle = 20], got 25"),
    ("cutoff_angle out of range", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "spot"\nposition = [0, 3, 3]\ntarget = [0, 0, 0]\nintensity = 10\ncutoff_angle = 180',
     "lights[0].cutoff_angle: expected a number in (0, 180), got 180"),
    ("spot aimed at itself", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "spot"\nposition = [0, 3, 3]\ntarget = [0, 3, 3]\nintensity = 10',
     "lights[0].target: must differ from position, both are [0.0, 3.0, 3.0]"),
    ("attenuation all zero", "intensity = 10", "intensity = 10\nattenuation = [0, 0, 0]",
     "lights[0].attenuation: expected 3 non-negative numbers [constant, linear, quadratic], not all 0, got [0, 0, 0]"),
    ("zero light direction", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "directional"\ndirection = [0, 0, 0]\nirradiance = 1',
     "lights[0].direction: expected a non-zero vector, got [0, 0, 0]"),
    ("area rectangle with a radius", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "area"\nshape = "rectangle"\nradius = 2\nradiance = 1',
     "lights[0].radius: only for shape = 'sphere'; place a rectangle with to_world"),
    ("area sphere with a to_world", "[[lights]]\ntype = \"point\"\nposition = [0, 3, 3]\nintensity = 10",
     '[[lights]]\ntype = "area"\nshape = "sphere"\nto_world = { scale = 2 }\nradiance = 1',
     "lights[0].to_world: only for shape = 'rectangle'; place a sphere with center and radius"),
    ("unknown light type", 'type = "point"', 'type = "laser"',
     "lights[0].type: expected one of 'point', 'directional', 'spot', 'area', 'ambient', got 'laser'"),
    ("two ambient lights", "intensity = 10",
     'intensity = 10\n[[lights]]\ntype = "ambient"\nradiance = 1\n[[lights]]\ntype = "ambient"\nradiance = 2',
     "lights[2]: a scene has at most one ambient light (Mitsuba allows one environment emitter); the first is lights[1]"),
    ("shapes written as a table", "[[shapes]]", "[shapes]",
     "shapes: expected one or more [[shapes]] blocks (an array of tables), got a single table"),
    ("camera up along the view", "origin = [0, 0, 5]", "origin = [0, 0, 5]\nup = [0, 0, 2]",
     "camera.up: must be non-zero and not parallel to the view direction [0.0, 0.0, -1.0], got [0.0, 0.0, 2.0]"),
    ("fov out of range", "origin = [0, 0, 5]", "origin = [0, 0, 5]\nfov = 180",
     "camera.fov: expected a number in (0, 180), got 180"),
    ("fov on an orthographic camera", "origin = [0, 0, 5]", 'origin = [0, 0, 5]\ntype = "orthographic"\nfov = 30',
     "camera.fov: only for type = 'perspective'; an orthographic camera uses scale"),
    ("missing camera", "[camera]\norigin = [0, 0, 5]", "",
     "camera: required key is missing"),
    ("torus minor radius larger than major", 'type = "sphere"', 'type = "torus"\nmajor_radius = 1\nminor_radius = 2',
     "shapes[0].minor_radius: expected a number in (0, major_radius = 1], got 2"),
    ("torus segments", 'type = "sphere"', 'type = "torus"\nsegments = [2, 8]',
     "shapes[0].segments: expected 2 integers [major, minor] in [3, 4096], got [2, 8]"),
    ("icosphere level", 'type = "sphere"', 'type = "icosphere"\nsubdivisions = 9',
     "shapes[0].subdivisions: expected an integer in [0, 8], got 9"),
]


@pytest.mark.parametrize("what, old, new, expected", ERRORS, ids=[e[0] for e in ERRORS])
def test_validation_error_names_file_key_value_and_allowed(tmp_path, what, old, new, expected):
    assert old in BASE, what
    assert error_of(tmp_path, BASE.replace(old, new, 1)) == f"{tmp_path / 'scene.toml'}: {expected}"


def test_empty_shapes(tmp_path):
    text = BASE.replace('[[shapes]]\ntype = "sphere"\nmaterial = { model = "lambert", albedo = 0.5 }', "")
    assert error_of(tmp_path, "shapes = []\n" + text) == (
        f"{tmp_path / 'scene.toml'}: shapes: expected one or more [[shapes]] blocks (an array of tables), got []")


def test_missing_mesh_file(tmp_path):
    msg = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfilename = "bunny.obj"'))
    assert msg == (f"{tmp_path / 'scene.toml'}: shapes[0].filename: no such file 'bunny.obj' "
                   f"(looked for {tmp_path / 'bunny.obj'})")


def test_broken_mesh_file_fails_at_load_naming_scene_key_file_and_line(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    msg = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfilename = "bad.obj"'))
    assert msg.startswith(f"{tmp_path / 'scene.toml'}: shapes[0].filename: {tmp_path / 'bad.obj'}:3: ")
    assert "index 3 out of range (1..2 defined so far)" in msg


def test_mesh_with_unsupported_extension(tmp_path):
    (tmp_path / "m.stl").write_text("solid")
    msg = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfilename = "m.stl"'))
    assert msg.endswith("shapes[0].filename: expected an .obj or .ply file, got 'm.stl'")


def test_bad_toml_names_file_and_line(tmp_path):
    msg = error_of(tmp_path, "[camera]\norigin = [0, 0, 5]\nwidth = = 3\n")
    assert msg.startswith(f"{tmp_path / 'scene.toml'}: invalid TOML: ")
    assert re.search(r"\bline 3\b", msg), msg


def test_missing_scene_file(tmp_path):
    with pytest.raises(UserError, match=re.escape(f"{tmp_path / 'nope.toml'}: no such scene file")):
        load(tmp_path / "nope.toml")


def test_named_material_errors_name_the_materials_table(tmp_path):
    msg = error_of(tmp_path, BASE.replace("[camera]", '[materials]\nglow = { model = "phong", exponent = -1 }\n[camera]'))
    assert msg.startswith(f"{tmp_path / 'scene.toml'}: materials.glow.exponent: ")
    assert "-1" in msg


@pytest.mark.parametrize("name", __import__("brdfkit.scene", fromlist=["builtin_names"]).builtin_names())
def test_builtin_round_trips_through_dumps(name):
    from brdfkit.scene import load_scene

    s1 = load_scene(name)
    s2 = loads(dumps(s1))
    assert scene_to_dict(s2) == scene_to_dict(s1)
    assert scene_hash(s2) == scene_hash(s1)


from hypothesis import given, settings, strategies as st  # noqa: E402 - the property tests below

_num = st.floats(-10, 10, allow_nan=False).map(lambda x: round(x, 3))
_nonzero = st.floats(0.1, 5).map(lambda x: round(x, 3))


@settings(max_examples=40, deadline=None)
@given(scale=st.tuples(_nonzero, _nonzero, _nonzero), axis=st.tuples(_num, _num, _num).filter(
    lambda a: sum(x * x for x in a) > 0.01), angle=_num, translate=st.tuples(_num, _num, _num))
def test_transform_table_equals_steps_scale_rotate_translate(scale, axis, angle, translate):
    def world(to_world: str) -> np.ndarray:
        return loads(BASE.replace('type = "sphere"', f'type = "cube"\nto_world = {to_world}')).shapes[0].to_world

    rot = f"{{ axis = {list(axis)}, angle = {angle} }}"
    table = world(f"{{ translate = {list(translate)}, rotate = {rot}, scale = {list(scale)} }}")
    steps = world(f"[ {{ scale = {list(scale)} }}, {{ rotate = {rot} }}, {{ translate = {list(translate)} }} ]")
    assert np.array_equal(table, steps)
    # The rotation part is orthonormal and the scale survives in the column norms.
    lin = table[:3, :3]
    assert np.allclose(np.linalg.norm(lin, axis=0), scale, rtol=1e-12)
    assert np.allclose(table[:3, 3], translate, rtol=0, atol=0)
