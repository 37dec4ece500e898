"""The planner: which effects a scene can show."""

from brdfkit.brdf import Lambert
from brdfkit.plan import mesh_is_convex, plan
from brdfkit.scene.shapes import triangulate
from brdfkit.scene.model import AmbientLight, Camera, PointLight, Scene, Shape

M = Lambert(0.5)


def _scene(shapes, lights):
    return Scene("t", Camera(), shapes, lights)


def test_mesh_convexity_is_computed_not_assumed():
    assert mesh_is_convex(triangulate(Shape("icosphere", M, {"subdivisions": 2})))
    assert mesh_is_convex(triangulate(Shape("cube", M)))
    torus = Shape("torus", M, {"major_radius": 1.0, "minor_radius": 0.3, "segments": (24, 12)})
    assert not mesh_is_convex(triangulate(torus))


def test_single_sphere_under_a_point_light_needs_no_shadows_or_bounces():
    p = plan(_scene([Shape("sphere", M, {"radius": 1.0})], [PointLight((0, 0, 3), (1, 1, 1))]))
    assert not p.shadows and not p.interreflection and not p.meshes and not p.ambient
    assert p.mitsuba_depths() == [2]
    assert "convex" in p.reasons["shadows"]


def test_two_shapes_call_for_shadows_and_interreflection():
    shapes = [Shape("sphere", M, {"radius": 1.0}), Shape("rectangle", M)]
    p = plan(_scene(shapes, [PointLight((0, 0, 3), (1, 1, 1)), AmbientLight((0.1, 0.1, 0.1))]))
    assert p.shadows and p.interreflection and p.meshes and p.ambient
    assert p.mitsuba_depths() == [2, 3, 5, -1]


def test_a_torus_alone_shadows_itself():
    torus = Shape("torus", M, {"major_radius": 1.0, "minor_radius": 0.3, "segments": (24, 12)})
    assert plan(_scene([torus], [PointLight((0, 0, 3), (1, 1, 1))])).shadows


def test_skipping_shadow_rays_the_plan_rules_out_changes_no_pixel():
    # The planner's promise: an effect it switches off could not have changed the image.
    import numpy as np

    from brdfkit.effects import Effects
    from brdfkit.render.local import render_local
    from brdfkit.scene import load_scene

    scene = load_scene("sphere-point")
    scene.camera.width = scene.camera.height = 48
    assert not plan(scene).shadows
    with_rays = render_local(scene, effects=Effects(shadows=True), spp=2).image
    without = render_local(scene, effects=Effects(shadows=False), spp=2).image
    assert with_rays.max() > 0.1
    np.testing.assert_array_equal(with_rays, without)


def test_a_large_mesh_is_decided_and_a_dent_in_it_is_found():
    # 20,480 faces: the old F × V × 3 test needed gigabytes here; a dent of one vertex must still show.
    import numpy as np

    mesh = triangulate(Shape("icosphere", M, {"subdivisions": 5}), vertex_normals=False)
    assert len(mesh.faces) == 20480
    assert mesh_is_convex(mesh)
    dented = mesh.vertices.copy()
    dented[123] *= 0.9
    from dataclasses import replace

    assert not mesh_is_convex(replace(mesh, vertices=dented, face_normals=_normals(dented, mesh.faces)))


def _normals(v, f):
    import numpy as np

    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _chart(tilt_deg=0.0):
    """Two facing-up rectangles side by side; ``tilt_deg`` turns the second about its edge toward the first."""
    from brdfkit.transform import parse_transform

    return [Shape("rectangle", M, {}, to_world=parse_transform("a", {"translate": [-1.1, 0, 0]})),
            Shape("rectangle", M, {}, to_world=parse_transform(
                "b", {"rotate": {"axis": [0, 1, 0], "angle": -tilt_deg}, "translate": [1.1, 0, 0]}))]


def test_objects_in_one_plane_call_for_neither_shadows_nor_interreflection():
    light = [PointLight((0, 0, 3), (1, 1, 1))]
    flat = plan(_scene(_chart(), light))
    assert not flat.shadows and not flat.interreflection and flat.mitsuba_depths() == [2]
    assert "one plane" in flat.reasons["interreflection"]
    tilted = plan(_scene(_chart(tilt_deg=10.0), light))
    assert tilted.shadows and tilted.interreflection
    # a sphere is not flat, whatever it touches
    assert plan(_scene(_chart() + [Shape("sphere", M, {"radius": 0.5})], light)).interreflection


def test_the_coplanar_proof_holds_in_both_renderers():
    # Nothing the proof rules out changes a pixel: local with and without shadow rays, and Mitsuba's
    # path tracer at depth 2 and unbounded on the same samples; tilted, the bounces show.
    import numpy as np

    from brdfkit.effects import Effects
    from brdfkit.render.local import render_local
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba

    def scene(tilt):
        cam = Camera(origin=(0, -4, 4), target=(0, 0, 0), up=(0, 0, 1), width=40, height=24)
        return Scene("t", cam, _chart(tilt), [PointLight((0, -1, 2), (4, 4, 4))])

    flat = scene(0.0)
    on = render_local(flat, effects=Effects(shadows=True), spp=2).image
    off = render_local(flat, effects=Effects(shadows=False), spp=2).image
    assert on.max() > 0.05
    np.testing.assert_array_equal(on, off)

    def bounce_gain(sc):
        d2, dinf = (render_mitsuba(build_mitsuba_scene(sc, max_depth=d, spp=16), spp=16, seed=3)[..., :3]
                    for d in (2, -1))
        return float(np.sum(dinf) / np.sum(d2) - 1.0)

    assert abs(bounce_gain(flat)) < 1e-6
    assert bounce_gain(scene(60.0)) > 1e-3
