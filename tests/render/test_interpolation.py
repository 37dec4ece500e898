"""Perspective-correct and screen-space (affine) interpolation across a triangle (issue 12 §2).

A ray tracer's barycentrics are those of the hit point on the triangle: perspective-correct by
construction.  ``interpolation = "affine"`` interpolates with the barycentrics of the pixel's position
in the *projected* triangle instead, as a rasterizer without perspective correction does.  Both are
worked out here by hand for one steeply foreshortened triangle: the affine weights b are the 2-D
barycentrics of the pixel centre among the projected vertices, the perspective-correct ones
b_i/w_i / Σ b_j/w_j with w the vertices' depths along the view axis (the textbook formula).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.brdf import Lambert
from brdfkit.effects import Effects
from brdfkit.render.local import LocalRenderer
from brdfkit.render.mitsuba_scene import project, sensor_dict
from brdfkit.scene.model import Camera, DirectionalLight, Scene, Shape

ALBEDO = np.array([0.8, 0.5, 0.2])
#: A triangle whose far edge is 4× deeper than its near vertex, and a different normal per vertex.
VERTS = np.array([[-2.0, -1.5, -3.0], [2.0, -1.5, -3.0], [0.0, 0.3, 1.5]])
NORMALS = np.array([[0.0, -1.0, 1.0], [0.5, -1.0, 1.0], [-0.3, -0.5, 1.0]])
NORMALS = NORMALS / np.linalg.norm(NORMALS, axis=1, keepdims=True)
L_DIR = np.array([0.0, -0.3, 1.0]) / np.linalg.norm([0.0, -0.3, 1.0])  # toward the light
#: Pixel integration: a linear function's pixel mean is its value at the centre, up to the noise of
#: 256 random sample positions and, per pixel lighting, the curvature of the normalised normal
#: (measured: at most 1.6e-3); the two interpolations differ by up to 0.032 (Gouraud), 0.046 (Phong).
TOL = 3e-3


def _scene(tmp_path, camera: Camera) -> Scene:
    obj = tmp_path / "tri.obj"
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in VERTS)
                   + "".join(f"vn {x} {y} {z}\n" for x, y, z in NORMALS) + "f 1//1 2//2 3//3\n")
    # Irradiance π: a Lambert vertex of albedo ρ then reflects ρ·(n·l).
    return Scene("tri", camera, [Shape("mesh", Lambert(tuple(ALBEDO)), params={"filename": str(obj)})],
                 [DirectionalLight(tuple(-L_DIR), (np.pi,) * 3)])


def _perspective_camera() -> Camera:
    return Camera(origin=(0.0, 0.0, 3.0), target=(0.0, -0.3, 0.0), fov_deg=40.0, width=32, height=32)


def _weights(camera: Camera):
    """Per pixel: (affine weights, perspective-correct weights, whether the whole pixel is inside)."""
    s = project(camera, VERTS)  # checked against Mitsuba's own sensor below
    j, i = np.mgrid[0:camera.height, 0:camera.width]

    def bary(px, py):
        e1, e2 = s[1] - s[0], s[2] - s[0]
        den = e1[0] * e2[1] - e1[1] * e2[0]
        ex, ey = px - s[0, 0], py - s[0, 1]
        b1 = (ex * e2[1] - ey * e2[0]) / den
        b2 = (e1[0] * ey - e1[1] * ex) / den
        return np.stack([1 - b1 - b2, b1, b2], axis=-1)

    b = bary(i + 0.5, j + 0.5)
    inside = np.all([np.all(bary(i + dx, j + dy) > 0, axis=-1) for dx in (0, 1) for dy in (0, 1)], axis=0)
    fwd = np.subtract(camera.target, camera.origin)
    w = (VERTS - np.asarray(camera.origin)) @ (fwd / np.linalg.norm(fwd))
    bp = b / w
    return b, bp / bp.sum(axis=-1, keepdims=True), inside


def test_project_is_how_mitsubas_sensor_maps_film_positions(mi):
    for cam in (_perspective_camera(), Camera(origin=(1, 2, 5), target=(0.2, 0, 0), up=(0, 1, 0.3), fov_deg=50,
                                               width=64, height=40),
                Camera(kind="orthographic", origin=(1, 2, 5), target=(0.2, 0, 0), scale=1.5, width=30, height=50)):
        sensor = mi.load_dict(sensor_dict(cam, spp=1))
        uv = np.random.default_rng(1).random((16, 2))
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(uv.T.astype(np.float32)), mi.Point2f(0.5, 0.5))
        points = np.array(ray.o).T + 3.0 * np.array(ray.d).T
        np.testing.assert_allclose(project(cam, points), uv * [cam.width, cam.height], atol=1e-3)


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_affine_and_perspective_interpolation_match_their_hand_formulas(tmp_path, shading):
    cam = _perspective_camera()
    scene = _scene(tmp_path, cam)
    b_aff, b_persp, inside = _weights(cam)
    assert inside.sum() > 150  # most of the image lies wholly inside the triangle

    def expect(b):
        if shading == "gouraud":  # the vertices' colours, interpolated
            return (b @ (NORMALS @ L_DIR))[..., None] * ALBEDO
        n = b @ NORMALS  # the vertices' normals, interpolated, then lit per pixel
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        return np.maximum(n @ L_DIR, 0.0)[..., None] * ALBEDO

    got = {mode: LocalRenderer(scene, effects=Effects(shading=shading, interpolation=mode)).render(spp=256).image
           for mode in ("perspective", "affine")}
    err_p = np.abs(got["perspective"] - expect(b_persp))[inside].max()
    err_a = np.abs(got["affine"] - expect(b_aff))[inside].max()
    gap = np.abs(expect(b_aff) - expect(b_persp))[inside].max()
    assert err_p < TOL and err_a < TOL, (err_p, err_a)
    assert gap > 8 * TOL, gap  # the two really differ, so the checks above tell them apart


def test_affine_equals_perspective_under_an_orthographic_camera(tmp_path):
    cam = Camera(kind="orthographic", origin=(0.3, 0.5, 4.0), target=(0.0, -0.4, 0.0), scale=2.5, width=24, height=24)
    scene = _scene(tmp_path, cam)
    for shading in ("gouraud", "phong"):
        a = LocalRenderer(scene, effects=Effects(shading=shading, interpolation="affine")).render(spp=4, seed=2).image
        p = LocalRenderer(scene, effects=Effects(shading=shading)).render(spp=4, seed=2).image
        assert a.max() > 0.1
        np.testing.assert_allclose(a, p, atol=2e-5)
