"""The local renderer on its own: light formulas, shading modes, switches, AOVs and the hard cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfkit.brdf import Lambert, from_spec
from brdfkit.effects import Effects
from brdfkit.lights.point import MIN_LIGHT_DISTANCE
from brdfkit.render.local import LightContext, LocalRenderer
from brdfkit.render.mitsuba_scene import build_mitsuba_scene
from brdfkit.scene import load_scene
from brdfkit.scene.model import (AmbientLight, AreaLight, Camera, DirectionalLight, PointLight, Scene, Shape,
                                 SpotLight)


def _top_camera(scale=1.0, width=24, height=24) -> Camera:
    return Camera(kind="orthographic", origin=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), scale=scale,
                  width=width, height=height)


def _plane(material=None, half=1.0) -> Shape:
    """The rectangle [-half, half]² in z = 0, facing +z (two triangles)."""
    return Shape("rectangle", material or Lambert(0.5), to_world=np.diag([half, half, 1.0, 1.0]))


def _sane(img: np.ndarray) -> None:
    assert img.dtype == np.float32
    assert np.all(np.isfinite(img)), "NaN or inf in the image"
    assert np.all(img >= 0), f"negative radiance {img.min()}"


# --- the spot falloff is Mitsuba's ---------------------------------------------------------------

@pytest.mark.parametrize("cutoff, beam", [(30.0, 20.0), (20.0, 20.0), (30.0, 0.0)])
def test_spot_falloff_matches_mitsubas_spot_emitter(mi, cutoff, beam):
    import drjit as dr

    light = SpotLight((0.3, 2.0, 0.1), (0.0, 0.0, 0.0), (5.0, 4.0, 3.0), cutoff, beam)
    emitter = mi.load_dict(light.mitsuba(Effects()))
    axis = -np.array([0.3, 2.0, 0.1]) / np.linalg.norm([0.3, 2.0, 0.1])
    perp = np.cross(axis, [1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    ang = np.linspace(0.0, math.radians(35.0), 701)  # through the beam, the ramp and past the cutoff
    pts = np.asarray(light.position) + 2.0 * (np.cos(ang)[:, None] * axis + np.sin(ang)[:, None] * perp)
    it = dr.zeros(mi.Interaction3f, len(pts))
    it.p = mi.Point3f(pts.T.astype(np.float32))
    it.n = mi.Normal3f(0.0, 1.0, 0.0)
    _, want = emitter.sample_direction(it, mi.Point2f(0.5, 0.5))
    kernel = light.local(LightContext(mi, dr, Effects(), 0, None))
    got = kernel.samples(it, [], True)[0].E
    want, got = np.array(want).T, np.array(got).T
    assert want[0, 0] > 1.0 and want[-1, 0] == 0.0  # the sweep covers lit and dark
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)


def test_point_light_falls_off_with_the_square_or_the_classic_attenuation():
    # A light 2 above the centre of a Lambert plane, seen from straight above.
    for form, att, want in (("physical", (0.0, 0.0, 1.0), 1.0 / 4.0),
                            ("classic", (1.0, 0.0, 0.0), 1.0),
                            ("classic", (0.5, 0.25, 0.25), 1.0 / (0.5 + 0.5 + 1.0))):
        scene = Scene("p", _top_camera(scale=0.01, width=3, height=3), [_plane()],
                      [PointLight((0, 0, 2), (8.0, 8.0, 8.0), attenuation=att)])
        img = LocalRenderer(scene, effects=Effects(form=form)).render(spp=1).image
        np.testing.assert_allclose(img[1, 1], 0.5 / math.pi * 8.0 * want, rtol=1e-4, err_msg=f"{form} {att}")


# --- shading modes --------------------------------------------------------------------------------

def _lambert_point(p, n, light: PointLight, albedo=0.5) -> np.ndarray:
    """Closed form for a Lambert surface: albedo/π · I · max(n·l, 0) / d²."""
    d = np.asarray(light.position) - p
    dist = np.linalg.norm(d)
    return albedo / math.pi * np.asarray(light.intensity) * max(np.dot(n, d / dist), 0.0) / dist ** 2


def test_flat_gives_each_face_its_centroid_lighting():
    light = PointLight((0.7, -0.4, 1.5), (6.0, 5.0, 4.0))
    scene = Scene("flat", _top_camera(scale=1.2, width=40, height=40), [_plane()], [light])
    r = LocalRenderer(scene, effects=Effects(shading="flat")).render(spp=1)
    from brdfkit.scene.shapes import triangulate

    m = triangulate(scene.shapes[0])
    want = [_lambert_point(m.vertices[f].mean(0), m.face_normals[i], light) for i, f in enumerate(m.faces)]
    covered = r.image[r.mask == 1.0]
    dist = np.min([np.abs(covered - w).max(axis=1) for w in want], axis=0)
    assert np.all(dist < 1e-5 * np.max(want)), "a pixel is not the lighting of its face's centroid"
    assert all(np.any(np.abs(covered - w).max(axis=1) < 1e-6) for w in want)  # both faces are seen


def test_gouraud_interpolates_vertex_lighting():
    # Pixel at the image centre = the middle of the diagonal both triangles share: the mean of the
    # lighting at the diagonal's two vertices (whichever diagonal the triangulation chose).
    light = PointLight((0.3, 0.2, 1.0), (6.0, 5.0, 4.0))
    scene = Scene("g", _top_camera(scale=1e-3, width=3, height=3), [_plane(half=1.0)], [light])
    r = LocalRenderer(scene, effects=Effects(shading="gouraud")).render(spp=1)
    corners = {(x, y): _lambert_point(np.array([x, y, 0.0]), np.array([0, 0, 1.0]), light)
               for x in (-1, 1) for y in (-1, 1)}
    diagonals = [(corners[(-1, -1)] + corners[(1, 1)]) / 2, (corners[(1, -1)] + corners[(-1, 1)]) / 2]
    assert min(np.abs(r.image[1, 1] - d).max() for d in diagonals) < 1e-3 * r.image[1, 1].max()
    # Per-pixel lighting is brighter here: the light is close to the centre.
    phong = LocalRenderer(scene).render(spp=1).image[1, 1]
    np.testing.assert_allclose(phong, _lambert_point(np.zeros(3), np.array([0, 0, 1.0]), light), rtol=1e-3)
    assert np.all(phong > r.image[1, 1])


def test_gouraud_and_flat_equal_phong_under_uniform_light():
    scene = Scene("u", _top_camera(), [_plane(half=3.0)], [DirectionalLight((0.2, -0.3, -0.9), (1.0, 2.0, 3.0))])
    imgs = {s: LocalRenderer(scene, effects=Effects(shading=s)).render(spp=2).image for s in ("phong", "gouraud", "flat")}
    np.testing.assert_allclose(imgs["gouraud"], imgs["phong"], rtol=1e-5)
    np.testing.assert_allclose(imgs["flat"], imgs["phong"], rtol=1e-5)


def test_spheres_are_shaded_analytically_in_every_mode():
    scene = Scene("s", Camera(width=32, height=32), [Shape("sphere", Lambert(0.6), {"center": (0, 0, 0), "radius": 1})],
                  [PointLight((2, 2, 3), (20.0, 20.0, 20.0))])
    imgs = [LocalRenderer(scene, effects=Effects(shading=s)).render(spp=2).image for s in ("phong", "gouraud", "flat")]
    np.testing.assert_array_equal(imgs[0], imgs[1])
    np.testing.assert_array_equal(imgs[0], imgs[2])


# --- switches ---------------------------------------------------------------------------------------

def _small(name: str, width=40, height=30) -> Scene:
    scene = load_scene(name)
    scene.camera.width, scene.camera.height = width, height
    return scene


def test_shadows_switch():
    scene = _small("ground-shadows")
    on = LocalRenderer(scene).render(spp=2).image
    off = LocalRenderer(scene, effects=Effects(shadows=False)).render(spp=2).image
    assert np.all(off >= on - 1e-6)
    assert (off.sum(-1) > on.sum(-1) * 1.5 + 1e-3).mean() > 0.02  # a real shadow disappears


def test_specular_switch_equals_the_model_without_ks():
    phong = from_spec({"model": "phong", "kd": 0.4, "ks": 0.6, "exponent": 30})
    light = [PointLight((1, 1, 3), (10.0, 10.0, 10.0))]
    sphere = lambda m: [Shape("sphere", m, {"center": (0, 0, 0), "radius": 1})]  # noqa: E731
    off = LocalRenderer(Scene("s", Camera(width=32, height=32), sphere(phong), light),
                        effects=Effects(specular=False)).render(spp=1).image
    want = LocalRenderer(Scene("s", Camera(width=32, height=32),
                               sphere(from_spec({"model": "phong", "kd": 0.4, "ks": 0.0, "exponent": 30})), light)
                         ).render(spp=1).image
    on = LocalRenderer(Scene("s", Camera(width=32, height=32), sphere(phong), light)).render(spp=1).image
    np.testing.assert_array_equal(off, want)
    assert on.max() > 1.5 * off.max()


def test_ambient_is_radiance_times_directional_albedo():
    furnace = _small("white-furnace", 16, 16)  # Lambert albedo 1 under La = 1
    r = LocalRenderer(furnace).render(spp=1)
    np.testing.assert_allclose(r.image, 1.0, rtol=1e-5)  # background: the environment, La = 1
    off = LocalRenderer(furnace, effects=Effects(ambient=False)).render(spp=1).image
    assert np.all(off == 0.0)
    # A glossy model at normal view: the normalised Phong's albedo at v = n is kd + ks in closed form
    # (Lafortune & Willems 1994); the table's node at cosθv = 1 must give it to quadrature accuracy.
    phong = from_spec({"model": "phong", "kd": 0.3, "ks": 0.5, "exponent": 10})
    scene = Scene("a", _top_camera(scale=0.01, width=1, height=1), [_plane(phong)], [AmbientLight((2.0, 2.0, 2.0))])
    got = LocalRenderer(scene).render(spp=1).image[0, 0]
    np.testing.assert_allclose(got, 2.0 * (0.3 + 0.5), rtol=1e-5)


def test_classic_equation_by_hand():
    # Built-in scene 8: I = ka·Ia + Σ Il·(kd·(n·l) + ks·(r·v)^n), worked out in its TOML file.
    scene = _small("classic-equation", 8, 8)
    img = LocalRenderer(scene, effects=Effects(form="classic")).render(spp=1).image
    np.testing.assert_allclose(img.reshape(-1, 3), np.tile([0.552, 0.460, 0.328], (64, 1)), rtol=1e-5)
    direct = LocalRenderer(scene, effects=Effects(form="classic", ambient=False)).render(spp=1).image
    np.testing.assert_allclose(direct.reshape(-1, 3), np.tile([0.432, 0.380, 0.288], (64, 1)), rtol=1e-5)


def _under_area_light() -> Scene:
    """A tiny patch of a Lambert plane beside a square emitter facing down (normal −z) at height 1.

    Each pixel spans 1e-3 world units, so its variance is the light sampling's alone.
    """
    light = np.array([[0.5, 0, 0, 0.8], [0, -0.5, 0, 0], [0, 0, -1, 1.0], [0, 0, 0, 1]])  # beside the view
    return Scene("area", _top_camera(scale=0.004, width=8, height=8), [_plane(half=2.0)],
                 [AreaLight("rectangle", (3.0, 3.0, 3.0), to_world=light)])


def test_more_area_samples_lower_the_noise():
    scene = _under_area_light()

    def spread(n):
        lr = LocalRenderer(scene, effects=Effects(area_samples=n))
        imgs = np.stack([lr.render(spp=1, seed=s).image for s in range(8)])
        return imgs.std(axis=0).mean(), imgs.mean()

    (s1, m1), (s16, m16) = spread(1), spread(16)
    # Independent samples would give 1/√16 = 1/4 of the spread; stratified ones of a smooth
    # integrand about 1/16 (measured 1/14).  1/8 separates the two.
    assert s16 < s1 / 8
    assert abs(m16 - m1) < 4 * s1 / math.sqrt(8 * 64)  # both estimate the same irradiance


def test_supersampling_gives_fractional_coverage_at_edges():
    scene = Scene("s", Camera(width=16, height=16), [Shape("sphere", Lambert(0.5), {"center": (0, 0, 0), "radius": 1})],
                  [PointLight((0, 0, 4), (1.0, 1.0, 1.0))])
    one = LocalRenderer(scene).render(spp=1).mask
    many = LocalRenderer(scene).render(spp=32).mask
    assert set(np.unique(one)) <= {0.0, 1.0}
    assert np.any((many > 0.05) & (many < 0.95))


# --- AOVs -------------------------------------------------------------------------------------------

def test_aovs_mask_normal_depth():
    scene = Scene("aov", _top_camera(scale=2.0, width=16, height=16), [_plane(half=1.0)],
                  [PointLight((0, 0, 2), (1.0, 1.0, 1.0))])
    r = LocalRenderer(scene).render(spp=1)
    inside = np.zeros((16, 16), bool)
    inside[4:12, 4:12] = True  # the plane covers the middle half of the view
    np.testing.assert_array_equal(r.mask, inside.astype(np.float32))
    np.testing.assert_allclose(r.depth[inside], 5.0 - 1e-2, atol=1e-2)  # orthographic rays start at near_clip
    assert np.all(r.depth[~inside] == 0)
    np.testing.assert_allclose(r.normal[inside], np.tile([0, 0, 1.0], (64, 1)), atol=1e-6)
    assert r.image.shape == (16, 16, 3) and r.normal.shape == (16, 16, 3)


# --- hard cases: finite, non-negative, never NaN ------------------------------------------------------

def _obj(tmp_path, text: str) -> str:
    p = tmp_path / "m.obj"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_point_light_on_the_surface(shading):
    # Closer than MIN_LIGHT_DISTANCE the distance is clamped, so no pixel can exceed the Lambert
    # plane's albedo/π · I / MIN_LIGHT_DISTANCE²; a light lying in the plane (z = 0) reaches every
    # other point at grazing incidence (cosθ = 0) and lights nothing.
    bound = 0.5 / math.pi * 1.0 / MIN_LIGHT_DISTANCE ** 2
    for z in (MIN_LIGHT_DISTANCE / 100, 0.0):
        scene = Scene("d0", _top_camera(width=9, height=9), [_plane()], [PointLight((0, 0, z), (1.0, 1.0, 1.0))])
        img = LocalRenderer(scene, effects=Effects(shading=shading)).render(spp=2).image
        _sane(img)
        assert img.max() <= bound * (1 + 1e-6)
        if z == 0.0:
            assert img.max() == 0.0
        elif shading == "phong":
            assert img[4, 4, 0] == img.max() > 0  # the pixel under the light is the brightest


def test_spot_with_beam_equal_to_cutoff_is_a_hard_disc():
    scene = Scene("spot", _top_camera(width=32, height=32), [_plane(half=2.0)],
                  [SpotLight((0, 0, 2), (0, 0, 0), (4.0, 4.0, 4.0), 20.0, 20.0)])
    img = LocalRenderer(scene).render(spp=1).image
    _sane(img)
    lit = img[..., 0] > 0
    assert 0 < lit.mean() < 0.5
    # Inside the disc the falloff is exactly 1: radiance is the point-light value ρ/π·I·h/(h² + r²)^{3/2}
    # at height h = 2, r the sample's offset from the axis.  Over the centre pixel r ≤ the half
    # diagonal r_max, which moves the value by at most 1.5·r_max²/h² (first order) from r = 0.
    c = img[16, 16, 0]
    r_max = math.sqrt(2) * 0.5 * (2.0 / 32)  # orthographic scale 1: the view is 2 wide, 32 px
    np.testing.assert_allclose(c, 0.5 / math.pi * 4.0 / 4.0, rtol=1.5 * r_max ** 2 / 4.0)


OBJ_DEGENERATE = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
v 0 0 0
v 2 2 0
f 1 2 3
f 1 3 4
f 1 1 2
f 1 5 3
f 5 5 5
f 1 3 6
"""
# Vertex normals that face away from the geometric normal (+z) of a counter-clockwise triangle.
OBJ_AWAY = """v -1 -1 0
v 1 -1 0
v 0 1 0
vn 0 0 -1
f 1//1 2//1 3//1
"""


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("obj", ["degenerate", "away"])
def test_degenerate_triangles_and_normals_facing_away(tmp_path, shading, obj):
    text = {"degenerate": OBJ_DEGENERATE, "away": OBJ_AWAY}[obj]
    scene = Scene("hard", _top_camera(scale=1.2, width=20, height=20),
                  [Shape("mesh", Lambert(0.5), {"filename": _obj(tmp_path, text)})],
                  [PointLight((0.2, 0.1, 1.0), (2.0, 2.0, 2.0)), DirectionalLight((0, 0, -1), (1.0, 1.0, 1.0)),
                   AmbientLight((0.1, 0.1, 0.1))])
    r = LocalRenderer(scene, effects=Effects(shading=shading)).render(spp=2)
    _sane(r.image)
    assert np.all(np.isfinite(r.normal)) and np.all(np.isfinite(r.depth))
    if obj == "degenerate":
        assert r.image[r.mask == 1].min() > 0  # the good triangles are lit


def test_shading_normals_that_cancel_fall_back_to_the_geometric_normal(mi):
    # Zero vertex normals (the limit of normals that cancel) interpolate to 0, which Mitsuba
    # normalises to NaN; the renderer must light with the geometric normal instead.
    import drjit as dr

    scene = Scene("cancel", _top_camera(width=12, height=12), [_plane(half=2.0)],
                  [PointLight((0.3, 0.2, 1.5), (3.0, 3.0, 3.0)), AmbientLight((0.1, 0.1, 0.1))])
    want = LocalRenderer(scene).render(spp=2).image
    mis = build_mitsuba_scene(scene, integrator="brdfkit_local", spp=1)
    mesh = [s for s in mis.shapes() if s.is_mesh()][0]
    params = mi.traverse(mesh)
    params["vertex_normals"] = dr.zeros(type(params["vertex_normals"]), dr.width(params["vertex_normals"]))
    params.update()
    got = LocalRenderer(scene, mi_scene=mis).render(spp=2).image
    _sane(got)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7)


def test_area_light_touching_the_surface_stays_finite():
    # An emitter rectangle lying in the lit plane: samples at distance 0 and grazing cosines.
    scene = Scene("touch", _top_camera(width=12, height=12), [_plane(half=2.0)],
                  [AreaLight("rectangle", (5.0, 5.0, 5.0), to_world=np.diag([0.5, 0.5, 1.0, 1.0]))])
    for shading in ("phong", "gouraud"):
        img = LocalRenderer(scene, effects=Effects(shading=shading, area_samples=4)).render(spp=2).image
        _sane(img)
        # Coplanar with the lit plane, the emitter reaches it only at grazing incidence: each of a
        # pixel's 2 samples sees either the emitter's own radiance or nothing, so pixels are k·5/2.
        assert np.all(np.isin(img, (0.0, 2.5, 5.0))), np.unique(img)


def test_object_masks_are_the_pixels_each_shape_covers_alone():
    # Two spheres apart and a floor behind: each pixel belongs to at most one mask, a pixel that
    # all samples see on one sphere is in that sphere's mask, and silhouette pixels are in none.
    red, blue = from_spec({"model": "lambert", "albedo": [0.8, 0.1, 0.1]}), from_spec({"model": "lambert", "albedo": 0.5})
    shapes = [Shape("sphere", red, {"center": (-0.6, 0, 0), "radius": 0.5}),
              Shape("sphere", blue, {"center": (0.6, 0, 0), "radius": 0.5}),
              Shape("rectangle", Lambert(0.3), to_world=np.array([[3.0, 0, 0, 0], [0, 3, 0, 0], [0, 0, 1, -1],
                                                                   [0, 0, 0, 1]]))]
    r = LocalRenderer(Scene("two", _top_camera(scale=1.5, width=48, height=32), shapes,
                            [PointLight((0, 0, 4), (9.0, 9.0, 9.0))])).render(spp=16)
    masks = [r.object_mask(i) for i in range(3)]
    assert all(m.sum() > 50 for m in masks)
    assert not np.any(masks[0] & masks[1]) and not np.any((masks[0] | masks[1]) & masks[2])
    # Orthographic from +z: the pixel centres whose whole footprint lies inside a sphere's disc.
    ys, xs = np.mgrid[0:32, 0:48]
    x, y = (xs + 0.5) / 48 * 3 - 1.5, 1.0 - (ys + 0.5) / 32 * 2
    half = 1.5 / 48 * math.sqrt(2)  # half a pixel's diagonal in world units
    inside = np.hypot(x + 0.6, y) < 0.5 - half
    outside = np.hypot(x + 0.6, y) > 0.5 + half
    assert np.all(masks[0][inside]) and not np.any(masks[0][outside])
    # A pixel in no mask mixes two shapes: it straddles a silhouette, within half a diagonal of a circle.
    none = ~(masks[0] | masks[1] | masks[2])
    assert none.sum() > 10
    near = np.minimum(np.abs(np.hypot(x + 0.6, y) - 0.5), np.abs(np.hypot(x - 0.6, y) - 0.5)) <= half
    assert np.all(near[none])


def test_a_local_renderer_is_freed_without_the_cycle_collector(tiny_scene_file):
    # A cycle through the renderer would keep its mi.Scene (and its plugin BSDFs) alive until a
    # collection — and a collection that frees plugin BSDFs while Dr.Jit traces another render's
    # calls over every registered BSDF crashes the process.
    import gc
    import weakref

    from brdfkit.render.local import LocalRenderer
    from brdfkit.scene import load_scene

    gc.collect()
    was = gc.isenabled()
    gc.disable()
    try:
        renderer = LocalRenderer(load_scene(str(tiny_scene_file)))
        renderer.render(spp=1)
        alive = weakref.ref(renderer)
        del renderer
        assert alive() is None, "the local renderer is held by a reference cycle"
    finally:
        if was:
            gc.enable()
