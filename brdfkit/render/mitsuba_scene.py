"""A brdfkit :class:`~brdfkit.scene.model.Scene` as a Mitsuba 3 scene.

Both renderers render the scene built here — the reference with Mitsuba's
``path`` (or ``direct``) integrator, the local renderer with its own
integrator (:mod:`brdfkit.render.local`) — so camera, film, sampler, pixel
sample positions and the box reconstruction filter are shared by construction
(DESIGN.md principle 2).

Conversions, each done once here:

- camera: ``perspective`` with ``fov`` along x (``fov_axis = "x"``) and
  ``to_world = look_at(origin, target, up)``; ``orthographic`` with
  ``to_world = look_at(…) · scale(s, s, 1)``, since Mitsuba's orthographic
  camera sees x ∈ [-1, 1] in camera space and ``Camera.scale`` is half the
  view's width;
- film: ``hdrfilm``, RGB float32, **box** filter; sampler: ``independent``;
- materials: the shape's own model with the effect switches applied
  (:meth:`brdfkit.effects.Effects.material`), through
  :func:`brdfkit.brdf.mitsuba_plugin.to_mitsuba`;
- shapes: an analytic kind (the sphere) → Mitsuba ``sphere``; every other kind → an
  ``mi.Mesh`` built from :func:`brdfkit.scene.shapes.triangulate` (world-space vertices,
  faces and vertex normals);
- lights: each light's own :meth:`~brdfkit.lights.Light.mitsuba` entry (Mitsuba's names and
  units: :mod:`brdfkit.lights`).

Shapes are named ``shape_<i>``, lights ``light_<i>`` (their index in the
brdfkit scene), so the local renderer can find each one again.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from brdfkit.brdf.mitsuba_plugin import to_mitsuba
from brdfkit.errors import UserError, quote
from brdfkit.scene.model import Camera, Scene, Shape
from brdfkit.scene.shapes import SHAPES
from brdfkit.transform import look_at

from brdfkit.effects import Effects

INTEGRATORS = ("path", "direct", "brdfkit_local")
#: Default samples per pixel of a Mitsuba render built here.
DEFAULT_SPP = 16


def shape_id(i: int) -> str:
    return f"shape_{i}"


def light_id(i: int) -> str:
    return f"light_{i}"


def _mi(spectral: bool | None = None):
    from brdfkit.backend import mitsuba

    return mitsuba(spectral=spectral)


def camera_to_world(camera: Camera):
    """The sensor's ``to_world`` (``mi.ScalarTransform4f``) for a brdfkit camera."""
    look = look_at(camera.origin, camera.target, camera.up)
    if camera.kind == "perspective":
        return look
    s = float(camera.scale)
    return look @ _mi().ScalarTransform4f().scale([s, s, 1.0])


def world_to_camera(camera: Camera) -> np.ndarray:
    """4×4 numpy matrix from world space to the sensor's camera space (+z forward; for an
    orthographic camera scaled so the view spans x ∈ [-1, 1])."""
    return np.linalg.inv(np.array(camera_to_world(camera).matrix, dtype=np.float64))


def project(camera: Camera, points) -> np.ndarray:
    """Pixel coordinates ``(N, 2)`` (x to the right, y down, pixel ``(i, j)`` spans [i, i+1] × [j, j+1])
    of world points ``(N, 3)``, as Mitsuba's sensor maps them: the inverse of how it turns a film
    position into a camera ray (perspective: ``fov`` along x; both: the film's aspect ratio).  Points
    behind a perspective camera give NaN.  ``tests/render/test_local.py`` checks it against Mitsuba's
    own ``sensor.sample_direction``."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    q = (world_to_camera(camera) @ np.concatenate([p, np.ones((len(p), 1))], axis=1).T).T[:, :3]
    w, h = float(camera.width), float(camera.height)
    if camera.kind == "perspective":
        t = math.tan(math.radians(camera.fov_deg) / 2.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(q[:, 2] > 0, q[:, 2], np.nan)
            x, y = q[:, 0] / (z * t), q[:, 1] / (z * t)
    else:
        x, y = q[:, 0], q[:, 1]
    # Camera x points left and y up; film x right and y down.  y is scaled by the aspect ratio.
    return np.stack([w * (0.5 - 0.5 * x), h * (0.5 - 0.5 * (w / h) * y)], axis=1)


def sensor_dict(camera: Camera, *, spp: int) -> dict:
    """The Mitsuba sensor (camera, film with a box filter, sampler) for ``camera``."""
    sensor: dict[str, Any] = {
        "type": camera.kind,
        "to_world": camera_to_world(camera),
        "film": {
            "type": "hdrfilm",
            "width": int(camera.width),
            "height": int(camera.height),
            "pixel_format": "rgb",
            "component_format": "float32",
            # Same pixels (DESIGN.md 2): each sample lands in exactly one pixel, with weight 1.
            "rfilter": {"type": "box"},
        },
        # No "seed" here: Mitsuba adds the sampler's seed to the one given to mi.render, and the
        # pixel samples must depend on the render's seed alone for both renderers to share them.
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }
    if camera.kind == "perspective":
        sensor["fov"] = float(camera.fov_deg)
        sensor["fov_axis"] = "x"
    return sensor


def mesh_arrays(shape: Shape) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """World-space ``(vertices (V, 3), faces (F, 3), unit vertex normals (V, 3))`` of a non-sphere shape."""
    from brdfkit.scene.shapes import triangulate

    mesh = triangulate(shape)
    return mesh.vertices, mesh.faces, mesh.normals


def mitsuba_mesh(name: str, verts: np.ndarray, faces: np.ndarray, normals: np.ndarray | None, bsdf=None):
    """An ``mi.Mesh`` with vertex normals: the given ones, else Mitsuba's angle-weighted average."""
    mi = _mi()
    import drjit as dr

    verts = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces).reshape(-1, 3)
    if faces.size and (faces.min() < 0 or faces.max() >= len(verts)):
        raise UserError(f"{name}: face indices must lie in [0, {len(verts) - 1}], "
                        f"got [{faces.min()}, {faces.max()}]")
    mesh = mi.Mesh(name, len(verts), len(faces), has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = dr.ravel(mi.Point3f(np.ascontiguousarray(verts.T, dtype=np.float32)))
    params["faces"] = dr.ravel(mi.Vector3u(np.ascontiguousarray(faces.T, dtype=np.uint32)))
    if normals is not None:
        n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        if n.shape != verts.shape:
            raise UserError(f"{name}: expected one normal per vertex ({len(verts)}), got {len(n)}")
        params["vertex_normals"] = dr.ravel(mi.Vector3f(np.ascontiguousarray(n.T, dtype=np.float32)))
    params.update()
    if normals is None:
        mesh.recompute_vertex_normals()
    if bsdf is not None:
        mesh.set_bsdf(bsdf)
    return mesh


def _shape_entry(i: int, shape: Shape, effects: Effects):
    bsdf = to_mitsuba(effects.material(shape.reference_material))
    if SHAPES[shape.kind].analytic:  # the sphere: Mitsuba intersects it exactly
        p = shape.params
        return {"type": "sphere", "center": [float(x) for x in p["center"]], "radius": float(p["radius"]),
                "bsdf": bsdf}
    verts, faces, normals = mesh_arrays(shape)
    return mitsuba_mesh(shape_id(i), verts, faces, normals, bsdf=_mi().load_dict(bsdf))


def mitsuba_scene_dict(scene: Scene, *, max_depth: int = -1, integrator: str = "path",
                       spp: int = DEFAULT_SPP, seed: int = 0, effects: Effects | None = None,
                       emitter_samples: int | None = None) -> dict:
    """The ``mi.load_dict`` dictionary behind :func:`build_mitsuba_scene` (meshes as ``mi.Mesh`` objects)."""
    effects = effects or Effects()
    if effects.spectral and integrator == "brdfkit_local":
        raise UserError("effects.spectral=true: the local renderer transports light in RGB; spectral "
                        "transport is Mitsuba's (render the reference spectrally)")
    _mi(spectral=effects.spectral)  # the variant every object below is made in
    if not effects.shadows and integrator != "brdfkit_local":
        raise UserError("effects.shadows=false: Mitsuba's path tracer always traces shadows; "
                        "switch shadows off only for the local renderer")
    if integrator not in INTEGRATORS:
        raise UserError(f"integrator: expected one of {', '.join(map(repr, INTEGRATORS))}, got {quote(integrator)}")
    if isinstance(max_depth, bool) or not isinstance(max_depth, int) or (max_depth < 1 and max_depth != -1):
        raise UserError(f"max_depth: expected -1 (unbounded) or an integer >= 1, got {quote(max_depth)}")
    if isinstance(spp, bool) or not isinstance(spp, int) or spp < 1:
        raise UserError(f"spp: expected an integer >= 1, got {quote(spp)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise UserError(f"seed: expected an integer >= 0, got {quote(seed)}")
    d: dict[str, Any] = {"type": "scene", "sensor": sensor_dict(scene.camera, spp=spp)}
    if integrator == "path":
        d["integrator"] = {"type": "path", "max_depth": int(max_depth)}
    elif integrator == "direct":
        d["integrator"] = {"type": "direct"}
        if emitter_samples is not None:  # Mitsuba's default: one emitter sample per pixel sample
            d["integrator"]["emitter_samples"] = int(emitter_samples)
    for i, shape in enumerate(scene.shapes):
        d[shape_id(i)] = _shape_entry(i, shape, effects)
    for i, light in enumerate(scene.lights):
        entry = light.mitsuba(effects)
        if entry is not None:
            d[light_id(i)] = entry
    return d


def build_mitsuba_scene(scene: Scene, *, max_depth: int = -1, integrator: str = "path",
                        spp: int = DEFAULT_SPP, seed: int = 0, effects: Effects | None = None,
                        emitter_samples: int | None = None):
    """Load ``scene`` into Mitsuba (``mi.Scene``), ready for ``mi.render(s, seed=seed, spp=spp)``.

    ``max_depth`` is Mitsuba's path length (2 = direct light only, -1 = unbounded);
    ``integrator`` is ``"path"``, ``"direct"`` (Mitsuba's own direct-lighting integrator,
    ``max_depth`` ignored; ``emitter_samples`` its emitter samples per pixel sample, None = Mitsuba's 1)
    or ``"brdfkit_local"`` (no integrator entry: the local renderer passes its own).

    ``seed`` is checked but **not stored** in the scene: the pixel samples come from the seed
    given to ``mi.render`` (:func:`render_mitsuba`, ``LocalRenderer.render``), so that the same
    seed gives the same pixel samples in both renderers.  (A seed in the sampler would be *added*
    to the render's seed and shift one renderer's samples only.)
    """
    d = mitsuba_scene_dict(scene, max_depth=max_depth, integrator=integrator, spp=spp, seed=seed, effects=effects,
                           emitter_samples=emitter_samples)
    return _mi().load_dict(d)


def render_mitsuba(mi_scene, *, spp: int, seed: int = 0, integrator=None) -> np.ndarray:
    """Render a scene built here; float32 ``(H, W, C)`` (C = 3 for Mitsuba's own integrators)."""
    mi = _mi()
    img = mi.render(mi_scene, integrator=integrator, spp=int(spp), seed=int(seed))
    return np.array(img, dtype=np.float32)


__all__ = ["build_mitsuba_scene", "mitsuba_scene_dict", "sensor_dict", "camera_to_world", "world_to_camera",
           "project", "mitsuba_mesh",
           "mesh_arrays", "render_mitsuba", "shape_id", "light_id", "INTEGRATORS", "DEFAULT_SPP"]
