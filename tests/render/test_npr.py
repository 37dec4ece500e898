"""Non-photorealistic shading (issue 12 §3): Gooch's cool-to-warm tone, silhouette and crease lines.

The tone is checked against the lecture's formula worked by hand, k = t·k_w + (1 − t)·k_c with
t = (1 + n·l)/2; the edges against a cube, whose 12 edges split into silhouette and crease edges in a
way that can be counted; the overlay against where those edges project and whether the eye sees them.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.brdf import Lambert, Phong
from brdfkit.effects import Effects
from brdfkit.errors import UserError
from brdfkit.npr import Gooch, feature_edges
from brdfkit.render.local import LocalRenderer
from brdfkit.render.mitsuba_scene import project
from brdfkit.scene import load_scene, triangulate
from brdfkit.scene.model import AmbientLight, Camera, DirectionalLight, PointLight, Scene, Shape

KD = (0.5, 0.2, 0.1)
COOL, WARM, ALPHA, BETA = (0.0, 0.1, 0.5), (0.6, 0.5, 0.0), 0.3, 0.4


def _plane_scene(light_dir) -> Scene:
    cam = Camera(kind="orthographic", origin=(0, 0, 5), target=(0, 0, 0), scale=1.0, width=8, height=8)
    plane = Shape("rectangle", Phong(KD, 0.3, 20), to_world=np.diag([3.0, 3.0, 1.0, 1.0]))
    return Scene("p", cam, [plane], [DirectionalLight(tuple(light_dir), (2.0, 2.0, 2.0)), AmbientLight((0.7,) * 3)])


@pytest.mark.parametrize("light_dir", [(0.0, -0.6, -0.8), (0.6, 0.0, 0.8), (0.0, 0.0, -1.0)])
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_gooch_tone_is_the_lecture_formula(light_dir, shading):
    n_dot_l = -light_dir[2]  # n = +z, l = −direction: 0.8, −0.8 (the light is behind the plane), 1
    t = (1.0 + n_dot_l) / 2.0
    k_c = [c + ALPHA * d for c, d in zip(COOL, KD)]
    k_w = [w + BETA * d for w, d in zip(WARM, KD)]
    expect = [t * w + (1 - t) * c for c, w in zip(k_c, k_w)]
    fx = Effects(form="gooch", shading=shading, gooch=Gooch(COOL, WARM, ALPHA, BETA))
    img = LocalRenderer(_plane_scene(light_dir), effects=fx).render(spp=1).image
    # No shadows, no ambient term, no specular: only the tone — even where the light is behind (t < 1/2).
    np.testing.assert_allclose(img.reshape(-1, 3), np.broadcast_to(expect, (64, 3)), rtol=1e-5, atol=1e-6)


def test_gooch_averages_n_dot_l_over_the_delta_lights_and_needs_one():
    cam = Camera(kind="orthographic", origin=(0, 0, 5), target=(0, 0, 0), scale=0.01, width=1, height=1)
    plane = Shape("rectangle", Lambert(0.0), to_world=np.diag([3.0, 3.0, 1.0, 1.0]))
    lights = [DirectionalLight((0.0, 0.0, -1.0), (1.0, 1.0, 1.0)), PointLight((0.0, 0.0, -2.0), (5.0, 5.0, 5.0))]
    fx = Effects(form="gooch", gooch=Gooch((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.0, 0.0))
    img = LocalRenderer(Scene("two", cam, [plane], lights), effects=fx).render(spp=1).image
    # n·l = 1 and −1 (the point light is below the plane): mean 0, t = 1/2.
    np.testing.assert_allclose(img[0, 0], 0.5, atol=1e-5)  # the pixel spans 0.02: n·l to the point light ≈ −1
    with pytest.raises(UserError, match="form = 'gooch' needs a point, spot or directional light"):
        LocalRenderer(Scene("none", cam, [plane], [AmbientLight((1.0,) * 3)]), effects=fx)


CUBE_EYE = np.array([3.0, 2.2, 4.1])


def _cube_scene(crease_deg=60.0):
    cam = Camera(origin=tuple(CUBE_EYE), target=(0, 0, 0), fov_deg=35.0, width=96, height=96)
    return Scene("cube", cam, [Shape("cube", Lambert(0.5))], [DirectionalLight((-0.2, -1.0, -0.4), (2.0,) * 3),
                                                                 AmbientLight((1.0,) * 3)])


def test_a_cubes_edges_are_silhouette_or_crease():
    mesh = triangulate(_cube_scene().shapes[0])  # 24 vertices: no two faces share a vertex index
    edges = feature_edges(mesh.vertices, mesh.faces, mesh.face_normals, eye=CUBE_EYE)
    # Seen from a generic point outside, 3 faces face the eye: the outline is 6 edges (a hexagon);
    # the other 6 edges join two faces turned the same way: creases at 90°.  Face diagonals: neither.
    assert (len(edges.silhouette), len(edges.crease), len(edges.border)) == (6, 6, 0)
    for a, b in edges.all():
        assert np.sum(np.isclose(np.abs(a - b), 2.0)) == 1  # every line is a cube edge, no diagonal
    flat = feature_edges(mesh.vertices, mesh.faces, mesh.face_normals, eye=CUBE_EYE, crease_angle_deg=100.0)
    assert (len(flat.silhouette), len(flat.crease)) == (6, 0)
    ortho = feature_edges(mesh.vertices, mesh.faces, mesh.face_normals, view_dir=-CUBE_EYE / np.linalg.norm(CUBE_EYE))
    assert len(ortho.silhouette) == 6


def test_lines_are_drawn_where_visible_edges_project_and_hidden_ones_are_not():
    scene = _cube_scene()
    lr = LocalRenderer(scene, effects=Effects(form="gooch", lines=True))
    cover = lr.lines
    mesh = triangulate(scene.shapes[0])
    edges = feature_edges(mesh.vertices, mesh.faces, mesh.face_normals, eye=CUBE_EYE)
    mids = {"silhouette": edges.silhouette.mean(axis=1), "crease": edges.crease.mean(axis=1)}
    at = {k: cover[tuple(np.floor(project(scene.camera, m)[:, ::-1]).astype(int).T)] for k, m in mids.items()}
    # A line of width 1.5 through a pixel covers at least 1.25 − √2/2 ≈ 0.54 of it (npr.line_coverage).
    assert np.all(at["silhouette"] > 0.5), at
    # Creases: the 3 round the corner nearest the eye are seen, the 3 round the far corner are hidden.
    near = np.linalg.norm(mids["crease"] - CUBE_EYE, axis=1) < np.linalg.norm(CUBE_EYE)
    assert near.sum() == 3 and np.all(at["crease"][near] > 0.5) and np.all(at["crease"][~near] < 0.1), at
    img = lr.render(spp=4).image
    plain = LocalRenderer(scene, effects=Effects(form="gooch")).render(spp=4).image
    lum = lambda x: x @ [0.2126, 0.7152, 0.0722]  # noqa: E731
    assert (cover == 1).sum() > 50 and np.all(lum(img)[cover == 1] == 0)
    assert np.array_equal(img[cover == 0], plain[cover == 0])


def test_the_npr_scene_has_no_gi_counterpart():
    scene = load_scene("npr-gooch")
    assert not scene.gi_counterpart
    assert "no GI counterpart" in scene.description
    from brdfkit.scene.library import SUITE, reference_names

    assert "npr-gooch" not in SUITE and "npr-gooch" not in reference_names()
