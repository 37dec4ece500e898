"""The built-in library: every scene loads, has the properties its description promises, and the
``brdfkit scenes`` command lists and prints them."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from brdfkit.brdf import Lambert
from brdfkit.cli import main
from brdfkit.errors import UserError
from brdfkit.scene import (builtin_description, builtin_names, builtin_text, load_scene, loads, scene_hash,
                           triangulate)
from brdfkit.scene.library import SUITE
from brdfkit.scene.model import AmbientLight, AreaLight, DirectionalLight, PointLight, SpotLight

LOCAL_LIGHTS = (PointLight, DirectionalLight, SpotLight)


def test_library_is_the_suite_in_order():
    assert builtin_names()[:len(SUITE)] == list(SUITE)
    assert len(SUITE) >= 8


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_loads_with_a_description_and_a_modest_resolution(name):
    s = load_scene(name)
    assert s.name == name and s.source == f"builtin:{name}"
    assert s.description and "\n" not in s.description and s.description == builtin_description(name)
    assert s.camera.width * s.camera.height <= 256 * 256
    assert s.shapes and s.lights


@pytest.mark.parametrize("name", ["sphere-point", "material-row", "ground-shadows", "lowpoly",
                                  "coloured-lights"])
def test_point_directional_spot_only_scenes(name):
    assert all(isinstance(x, LOCAL_LIGHTS) for x in load_scene(name).lights)


def test_scene_categories():
    assert isinstance(load_scene("sphere-point").lights[0], PointLight)
    assert [type(x) for x in load_scene("ground-shadows").lights] == [PointLight, SpotLight]
    assert any(isinstance(x, AreaLight) for x in load_scene("cornell-box").lights)
    kinds = {s.kind for s in load_scene("lowpoly").shapes}
    assert {"icosphere", "torus"} <= kinds
    assert all(triangulate(s).n_faces < 1000 for s in load_scene("lowpoly").shapes)  # low-poly indeed
    row = load_scene("material-row")
    assert {s.material.model for s in row.shapes} == {"phong", "blinn-phong", "microfacet"}


def test_white_furnace_is_lossless_in_constant_light():
    s = load_scene("white-furnace")
    assert all(isinstance(x, AmbientLight) for x in s.lights)
    assert all(sh.material == Lambert(1.0) for sh in s.shapes)


def test_coloured_lights_leave_the_green_sphere_black():
    s = load_scene("coloured-lights")
    green = next(sh for sh in s.shapes if sh.name == "green")
    for light in s.lights:
        assert np.all(np.multiply(green.material.albedo, light.intensity) == 0)
    # The red sphere reflects only the red light, the white one both.
    reflects = {sh.name: [bool(np.any(np.multiply(sh.material.albedo, x.intensity) > 0)) for x in s.lights]
                for sh in s.shapes}
    assert reflects == {"red": [True, False], "green": [False, False], "white": [True, True]}


def test_classic_equation_hand_computation_matches_scene_and_model():
    """The numbers worked by hand in the scene file, checked against the scene's own geometry and
    brdfkit's classic Phong form: f·(n·l)·Il summed over the lights, plus ka·Ia with ka = kd."""
    s = load_scene("classic-equation")
    cam = s.camera
    assert cam.kind == "orthographic"
    v = np.subtract(cam.origin, cam.target)
    v /= np.linalg.norm(v)
    (plane,) = s.shapes
    mesh = triangulate(plane)
    n = mesh.face_normals[0]
    assert np.array_equal(n, [0, 0, 1]) and np.array_equal(v, [0, 0, 1])  # the local frame is the world frame
    # The plane covers the whole view, so every pixel sees the same point.
    assert mesh.vertices[:, :2].min() < -cam.scale and mesh.vertices[:, :2].max() > cam.scale
    mat = plane.material
    assert mat.model == "phong" and mat.form == "classic"
    direct = np.zeros(3)
    for light in s.lights:
        if isinstance(light, DirectionalLight):
            l = -np.asarray(light.direction)
            direct += mat.eval(l=l, v=v) * np.dot(n, l) * np.asarray(light.irradiance)
    ambient = next(x for x in s.lights if isinstance(x, AmbientLight))
    ka_ia = np.multiply(mat.kd, ambient.radiance)
    # The values worked by hand in classic-equation.toml:
    assert np.allclose(direct, [0.432, 0.380, 0.288], rtol=0, atol=1e-12)
    assert np.allclose(ka_ia, [0.12, 0.08, 0.04], rtol=0, atol=1e-15)
    stated = re.search(r"I = \(([^)]*)\)", s.description).group(1)
    assert np.allclose(direct + ka_ia, [float(x) for x in stated.split(",")], rtol=0, atol=1e-12)
    assert np.allclose(direct + ka_ia, [0.552, 0.460, 0.328], rtol=0, atol=1e-12)


# --- CLI ----------------------------------------------------------------------------------------

def test_cli_lists_every_builtin_with_one_line(capsys):
    assert main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == builtin_names()
    for ln, name in zip(lines, builtin_names()):
        assert ln.endswith(builtin_description(name))


def test_cli_prints_a_scene_that_loads_to_the_same_content(capsys):
    assert main(["scenes", "cornell-box"]) == 0
    text = capsys.readouterr().out
    assert text == builtin_text("cornell-box")
    assert scene_hash(loads(text)) == scene_hash(load_scene("cornell-box"))


def test_cli_unknown_name_lists_the_names(capsys):
    assert main(["scenes", "cornel-box"]) == 2
    err = capsys.readouterr().err
    assert "'cornel-box': no such built-in scene; built-ins: " + ", ".join(builtin_names()) in err
    assert "Traceback" not in err


def test_load_scene_unknown_name_or_missing_file(tmp_path):
    with pytest.raises(UserError, match="no such scene file or built-in scene; built-ins: sphere-point"):
        load_scene("no-such-scene")
    with pytest.raises(UserError, match="no such scene file"):
        load_scene(tmp_path / "missing.toml")


def test_the_documented_example_loads():
    from pathlib import Path

    doc = (Path(__file__).parents[2] / "docs" / "scene-format.md").read_text()
    example = doc.split("## A complete example", 1)[1].split("```toml", 1)[1].split("```", 1)[0]
    s = loads(example, label="docs example")
    assert s.name == "example" and len(s.shapes) == 2 and len(s.lights) == 2


def test_material_row_columns_share_one_truth_each():
    row = load_scene("material-row")
    columns: dict[float, list] = {}
    for s in row.shapes:
        assert s.truth is not None, s.name
        columns.setdefault(float(s.params["center"][0]), []).append(s)
    assert len(columns) == 5
    for shapes in columns.values():
        assert len({json.dumps(s.truth.to_spec(), sort_keys=True) for s in shapes}) == 1
        assert [s.material.model for s in shapes] == ["phong", "blinn-phong", "microfacet"]
        assert shapes[0].truth.multiple_scattering == "kulla-conty"


@pytest.mark.slow
def test_material_row_stand_ins_are_what_brdfkit_fit_gives():
    """The committed stand-ins are the BRDF-space fits of their truths (rounded to 4 digits in the file):
    a change of the fit (or of a truth) that moves them fails here, with the command that regenerates them
    in the scene file's header."""
    from brdfkit.fit import fit

    model_of = {"phong": "phong", "blinn-phong": "blinn-phong", "microfacet": "ggx"}
    for s in load_scene("material-row").shapes:
        got = fit(model_of[s.material.model], to=s.truth).parameters
        want = s.material.to_spec()
        for key in ("exponent", "alpha"):
            if key in want:
                assert want[key] == pytest.approx(got[key], rel=2e-3), (s.name, key)
        for key in ("kd", "ks"):
            if key in want:
                np.testing.assert_allclose(want[key], got[key], rtol=2e-3, atol=1e-4, err_msg=f"{s.name} {key}")
        if "fresnel" in want:
            np.testing.assert_allclose(want["fresnel"]["f0"], got["fresnel"]["f0"], rtol=2e-3, atol=1e-4)
