"""The scene → Mitsuba conversion, checked once: camera rays, light units, meshes, switches, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import Lambert
from brdfkit.errors import UserError
from brdfkit.effects import Effects
from brdfkit.render.local import LocalRenderer
from brdfkit.render.mitsuba_scene import build_mitsuba_scene, mitsuba_scene_dict, render_mitsuba
from brdfkit.scene.shapes import triangulate
from brdfkit.scene.model import (AmbientLight, AreaLight, Camera, DirectionalLight, PointLight, Scene, Shape,
                                 SpotLight)


def _basis(cam: Camera):
    """Forward, right and up of a viewer at ``origin`` looking at ``target`` (independent of Mitsuba)."""
    f = np.subtract(cam.target, cam.origin, dtype=float)
    f /= np.linalg.norm(f)
    r = np.cross(f, cam.up)
    r /= np.linalg.norm(r)
    return f, r, np.cross(r, f)


def _mitsuba_rays(mi, scene: Scene, uv: np.ndarray):
    import drjit as dr

    sensor = build_mitsuba_scene(scene, spp=1).sensors()[0]
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(uv.T.astype(np.float32)), mi.Point2f(0.5, 0.5))
    dr.eval(ray)
    # Point3f/Vector3f arrays are (3, N); a direction shared by all rays comes back with N = 1.
    n = len(uv)
    return (np.broadcast_to(np.array(ray.o).T, (n, 3)), np.broadcast_to(np.array(ray.d).T, (n, 3)))


UV = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5], [0.25, 0.8], [0.9, 0.1]])


def _plane_scene(lights, *, material=None, camera=None) -> Scene:
    cam = camera or Camera(kind="orthographic", origin=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0),
                           scale=0.01, width=3, height=3)
    plane = Shape("rectangle", material or Lambert(0.5), to_world=np.diag([4.0, 4.0, 1.0, 1.0]))
    return Scene("plane", cam, [plane], list(lights))


def test_perspective_rays_match_the_pinhole_camera(mi):
    # Non-square film, fov along x, a tilted view: image x runs to the viewer's right, y down.
    cam = Camera(kind="perspective", origin=(1.0, 2.0, 5.0), target=(0.0, 0.5, 0.0), up=(0, 1, 0),
                 fov_deg=50.0, width=64, height=40)
    o, d = _mitsuba_rays(mi, Scene("cam", cam, [], []), UV)
    f, r, u = _basis(cam)
    tx = math.tan(math.radians(cam.fov_deg) / 2)
    ty = tx * cam.height / cam.width
    want = f + np.outer(2 * UV[:, 0] - 1, r) * tx + np.outer(1 - 2 * UV[:, 1], u) * ty
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(d, want, atol=2e-6)
    # Mitsuba starts the rays on the near plane: each must lie on the line through the origin.
    np.testing.assert_allclose(np.cross(o - np.asarray(cam.origin), d), 0.0, atol=2e-6)


def test_orthographic_rays_span_scale_across_half_the_width(mi):
    cam = Camera(kind="orthographic", origin=(0.5, 3.0, 2.0), target=(0.0, 0.0, 0.0), up=(0, 0, 1),
                 scale=1.5, width=48, height=32)
    o, d = _mitsuba_rays(mi, Scene("cam", cam, [], []), UV)
    f, r, u = _basis(cam)
    want_o = (np.asarray(cam.origin) + np.outer(2 * UV[:, 0] - 1, r) * cam.scale
              + np.outer(1 - 2 * UV[:, 1], u) * cam.scale * cam.height / cam.width)
    # Mitsuba starts orthographic rays on the near plane: compare the lines, not the start points.
    np.testing.assert_allclose(d, np.tile(f, (len(UV), 1)), atol=2e-6)
    off = o - want_o
    np.testing.assert_allclose(off - np.outer(off @ f, f), 0.0, atol=2e-5)


def test_film_is_rgb_with_a_box_filter_and_the_given_sampler():
    cam = Camera(width=20, height=10)
    d = mitsuba_scene_dict(Scene("s", cam, [], []), spp=7, seed=3)
    film, sampler = d["sensor"]["film"], d["sensor"]["sampler"]
    assert film["rfilter"] == {"type": "box"}
    assert (film["width"], film["height"], film["pixel_format"]) == (20, 10, "rgb")
    assert sampler == {"type": "independent", "sample_count": 7}  # the seed belongs to mi.render
    assert d["sensor"]["fov_axis"] == "x"


# --- light units: one closed form per light type, in both renderers --------------------------------

def _centre(img: np.ndarray) -> np.ndarray:
    return img[img.shape[0] // 2, img.shape[1] // 2, :3]


LIGHT_CASES = {
    # A Lambert plane (albedo 0.5) seen from above at its centre; radiance = albedo/π · E.
    "point": ([PointLight((0, 0, 2), (4.0, 8.0, 12.0))], 0.5 / math.pi * np.array([4, 8, 12]) / 4),
    "spot": ([SpotLight((0, 0, 2), (0, 0, 0), (4.0, 8.0, 12.0), 30.0, 20.0)],
             0.5 / math.pi * np.array([4, 8, 12]) / 4),
    "directional": ([DirectionalLight((0, -0.6, -0.8), (1.0, 2.0, 3.0))], 0.5 / math.pi * 0.8 * np.array([1, 2, 3])),
}


@pytest.mark.parametrize("case", sorted(LIGHT_CASES))
def test_delta_light_units_in_mitsuba_and_locally(case):
    lights, want = LIGHT_CASES[case]
    scene = _plane_scene(lights)
    ref = render_mitsuba(build_mitsuba_scene(scene, max_depth=2), spp=4)
    local = LocalRenderer(scene).render(spp=4).image
    np.testing.assert_allclose(_centre(ref), want, rtol=2e-4)
    np.testing.assert_allclose(_centre(local), want, rtol=2e-4)


def test_ambient_is_a_constant_emitter_of_that_radiance():
    # Nothing occludes a plane: it reflects albedo · La, in both renderers (Mitsuba's up to noise).
    from brdfkit.render.moments import render_moments

    scene = _plane_scene([AmbientLight((1.0, 2.0, 0.5))])
    local = LocalRenderer(scene).render(spp=1).image
    np.testing.assert_allclose(local[..., :3].reshape(-1, 3), np.tile([0.5, 1.0, 0.25], (9, 1)), rtol=1e-3)
    ref = render_moments(build_mitsuba_scene(scene, max_depth=2), spp=256, seed=3)
    # The 9-pixel mean against its own standard error (independent pixels): within 4σ, a false
    # alarm once in ~16 000 runs per channel.
    mean = ref.image.reshape(-1, 3).mean(0)
    sigma = np.sqrt(ref.variance.reshape(-1, 3).sum(0)) / 9
    assert np.all(np.abs(mean - [0.5, 1.0, 0.25]) < 4 * sigma), (mean, sigma)


def test_area_light_radiance_seen_directly(mi):
    # The camera looks straight at a rectangle emitter facing it: pixels show its radiance.
    cam = Camera(kind="orthographic", origin=(0, 0, 5), target=(0, 0, 0), scale=0.5, width=4, height=4)
    scene = Scene("area", cam, [], [AreaLight("rectangle", (2.0, 3.0, 4.0))])
    ref = render_mitsuba(build_mitsuba_scene(scene, max_depth=2), spp=2)
    local = LocalRenderer(scene).render(spp=2).image
    np.testing.assert_allclose(ref.reshape(-1, 3), np.tile([2, 3, 4], (16, 1)), rtol=1e-6)
    np.testing.assert_allclose(local.reshape(-1, 3), np.tile([2, 3, 4], (16, 1)), rtol=1e-6)


# --- shapes ----------------------------------------------------------------------------------------

def test_meshes_carry_the_triangulated_vertices_and_normals(mi):
    import drjit as dr

    shape = Shape("icosphere", Lambert(0.5), params={"subdivisions": 1},
                  to_world=np.array([[2.0, 0, 0, 1], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]))
    m = triangulate(shape)
    mesh = [s for s in build_mitsuba_scene(Scene("m", Camera(), [shape], []), spp=1).shapes() if s.is_mesh()][0]
    assert (mesh.vertex_count(), mesh.face_count()) == (len(m.vertices), len(m.faces))
    idx = dr.arange(mi.UInt32, mesh.vertex_count())
    np.testing.assert_allclose(np.array(mesh.vertex_position(idx)).T, m.vertices, atol=1e-6)
    np.testing.assert_allclose(np.array(mesh.vertex_normal(idx)).T, m.normals, atol=1e-6)
    faces = np.array(mesh.faces_buffer()).reshape(-1, 3)
    np.testing.assert_array_equal(faces, m.faces)


def test_sphere_is_placed_by_centre_and_radius_not_to_world(mi):
    shape = Shape("sphere", Lambert(0.5), params={"center": (3, 0, 1), "radius": 0.5})
    bbox = build_mitsuba_scene(Scene("s", Camera(), [shape], []), spp=1).shapes()[0].bbox()
    np.testing.assert_allclose(np.array(bbox.min), [2.5, -0.5, 0.5], atol=1e-5)
    np.testing.assert_allclose(np.array(bbox.max), [3.5, 0.5, 1.5], atol=1e-5)
    # A to_world would make it an ellipsoid that the analytic shading cannot follow: refused.
    with pytest.raises(ValueError, match="to_world: not for a sphere"):
        Shape("sphere", Lambert(0.5), to_world=np.diag([2.0, 1.0, 1.0, 1.0]))


# --- switches and errors -------------------------------------------------------------------------

def test_switches_drop_ambient_and_area_lights():
    lights = [PointLight((0, 0, 2), (1, 1, 1)), AmbientLight((1, 1, 1)), AreaLight("rectangle", (1, 1, 1))]
    scene = _plane_scene(lights)
    assert len(build_mitsuba_scene(scene, spp=1).emitters()) == 3
    assert len(build_mitsuba_scene(scene, spp=1, effects=Effects(ambient=False)).emitters()) == 2
    assert len(build_mitsuba_scene(scene, spp=1, effects=Effects(area_lights=False, ambient=False)).emitters()) == 1


def test_specular_switch_keeps_the_diffuse_part():
    from brdfkit.brdf import from_spec

    phong = from_spec({"model": "phong", "kd": 0.4, "ks": 0.5, "exponent": 20})
    scene = _plane_scene([PointLight((0.5, 0, 2), (4, 4, 4))], material=phong)
    s = build_mitsuba_scene(scene, spp=1, effects=Effects(specular=False))
    assert s.shapes()[0].bsdf().model == from_spec({"model": "phong", "kd": 0.4, "ks": 0.0, "exponent": 20})


@pytest.mark.parametrize("kwargs, needle", [
    ({"effects": Effects(shadows=False)}, "effects.shadows=false"),
    ({"integrator": "bdpt"}, "integrator: expected one of"),
    ({"max_depth": 0}, "max_depth: expected -1"),
    ({"spp": 0}, "spp: expected an integer >= 1, got 0"),
])
def test_bad_arguments_name_the_parameter(kwargs, needle):
    with pytest.raises(UserError, match=needle.replace("(", r"\(")):
        mitsuba_scene_dict(_plane_scene([]), **kwargs)


@pytest.mark.parametrize("kwargs, needle", [
    ({"shading": "smooth"}, "effects.shading: expected one of 'flat', 'gouraud', 'phong', got 'smooth'"),
    ({"form": "lecture"}, "effects.form: expected one of 'physical', 'classic'"),
    ({"area_samples": 0}, r"effects.area_samples: expected an integer in \[1, 4096\], got 0"),
    ({"shadows": 1}, "effects.shadows: expected true or false, got 1"),
])
def test_bad_effects_name_the_switch(kwargs, needle):
    with pytest.raises(UserError, match=needle):
        Effects(**kwargs)
