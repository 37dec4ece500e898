"""Shape types, one registry entry each: keys and checks, local geometry, convexity, Mitsuba form.

A :class:`~brdfkit.scene.model.Shape` holds ``kind`` and ``params``; its entry in :data:`SHAPES`
says which ``params`` keys the kind takes (the scene loader, the TOML writer and the Python
constructor all read them), how to build its local triangles (:mod:`brdfkit.scene.meshes`),
whether it is convex by construction (the planner's proofs), and whether Mitsuba renders it
analytically (the sphere) or as the shared triangle mesh.

Adding a shape type: one :class:`ShapeType` registered with :func:`register_shape` (here or in
the module that generates its triangles), and its row in ``docs/scene-format.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from brdfkit.errors import did_you_mean, quote
from brdfkit.params import Key, check_int, check_scalar, check_string, check_vec3, show

from . import meshes


@dataclass(frozen=True)
class ShapeType:
    """What brdfkit knows about one kind of shape.

    ``local_mesh(params) -> (vertices, faces, normals | None)`` in the shape's own space;
    ``convex``: True when every instance is convex (affine maps keep convexity), False when it
    must be tested on its triangles; ``analytic``: Mitsuba intersects it exactly (a sphere, shaded
    per pixel in both renderers) instead of through :func:`triangulate`;
    ``transformable``: it accepts ``to_world``.
    """

    kind: str
    keys: tuple[Key, ...]
    local_mesh: Callable[[dict], tuple]
    convex: bool = False
    analytic: bool = False
    transformable: bool = True
    #: checks between keys (``ValueError`` naming the key), after each key's own check
    relate: Callable[[dict], None] | None = None
    doc: str = ""


SHAPES: dict[str, ShapeType] = {}


def register_shape(t: ShapeType) -> ShapeType:
    SHAPES[t.kind] = t
    return t


def check_params(kind: str, params: dict[str, Any], *, where: str = "") -> dict[str, Any]:
    """``params`` checked against the kind's keys, defaults filled in (``ValueError`` naming the key)."""
    t = SHAPES[kind]
    prefix = f"{where}." if where else ""
    allowed = {k.name for k in t.keys}
    for name in params:
        if name not in allowed:
            raise ValueError(f"{prefix}{name}: unknown key for a {kind}; allowed: {', '.join(sorted(allowed)) or 'none'}"
                             f"{did_you_mean(name, allowed)}")
    out = {}
    for key in t.keys:
        if key.name in params:
            out[key.name] = key.check(prefix + key.name, params[key.name])
        elif key.required:
            raise ValueError(f"{prefix}{key.name}: required key is missing")
        else:
            out[key.name] = key.default
    if t.relate is not None:
        try:
            t.relate(out)
        except ValueError as err:
            raise ValueError(f"{prefix}{err}") from None
    return out


def triangulate(shape, *, vertex_normals: bool = True) -> meshes.Mesh:
    """The world-space mesh of ``shape``: a :class:`~brdfkit.scene.model.Shape`, or an
    :class:`~brdfkit.lights.AreaLight` (its rectangle or sphere).

    The local triangles come from the kind's entry in :data:`SHAPES`;
    ``to_world`` places them.  Spheres are analytic for the renderers; asked for a mesh, they
    give an icosphere of :data:`brdfkit.scene.meshes.SPHERE_SUBDIVISIONS` with exact normals.
    """
    if hasattr(shape, "material"):
        kind, params = shape.kind, shape.params
    else:  # an area light's geometry
        kind = shape.shape
        params = check_params(kind, {"center": shape.center, "radius": shape.radius} if kind == "sphere" else {})
    to_world = np.eye(4) if shape.to_world is None else np.asarray(shape.to_world, dtype=np.float64)
    v, f, n = SHAPES[kind].local_mesh(params)
    return meshes.build_mesh(v, f, n, to_world, vertex_normals=vertex_normals)


def _positive(name, value):
    return check_scalar(name, value, 0.0, lo_open=True)


def _subdivisions(name, value):
    return check_int(name, value, 0, meshes.MAX_SUBDIVISIONS)


def _segments(name, value):
    lim = meshes.MAX_TORUS_SEGMENTS
    ok = isinstance(value, (list, tuple)) and len(value) == 2
    try:
        seg = tuple(check_int(name, a, 3, lim) for a in value) if ok else None
    except ValueError:
        seg = None
    if seg is None:
        raise ValueError(f"{name}: expected 2 integers [major, minor] in [3, {lim}], got {show(value)}")
    return seg


def _mesh_file(name, value):
    """An absolute path of an OBJ or PLY file that reads without error (read once, then cached)."""
    from pathlib import Path

    from brdfkit.errors import UserError

    path = Path(check_string(name, value))
    if path.suffix.lower() not in (".obj", ".ply"):
        raise ValueError(f"{name}: expected an .obj or .ply file, got {quote(path.name)}")
    try:
        meshes.read_mesh(path)
    except UserError as err:
        raise ValueError(f"{name}: {err}") from None  # the reader's message names the file and line
    return str(path)


def _sphere_mesh(params):
    v, f, n = meshes.icosphere(meshes.SPHERE_SUBDIVISIONS)
    return np.asarray(params["center"]) + params["radius"] * v, f, n


def _torus_radii(params):
    if params["minor_radius"] > params["major_radius"]:
        raise ValueError(f"minor_radius: expected a number in (0, major_radius = {params['major_radius']:g}], "
                         f"got {params['minor_radius']:g}")


def _torus_mesh(params):
    return meshes.torus(params["major_radius"], params["minor_radius"], *params["segments"])


register_shape(ShapeType("sphere", (Key("center", check_vec3, (0.0, 0.0, 0.0)), Key("radius", _positive, 1.0)),
                         _sphere_mesh, convex=True, analytic=True, transformable=False,
                         doc="an analytic sphere, shaded exactly"))
register_shape(ShapeType("rectangle", (), lambda p: meshes.rectangle(), convex=True,
                         doc="the square [-1, 1]² in z = 0, front side +z (one-sided: it cannot see itself)"))
register_shape(ShapeType("cube", (), lambda p: meshes.cube(), convex=True, doc="the cube [-1, 1]³"))
register_shape(ShapeType("mesh", (Key("filename", _mesh_file, form="path"),),
                         lambda p: meshes.read_mesh(p["filename"]), doc="an OBJ or PLY file"))
register_shape(ShapeType("icosphere", (Key("subdivisions", _subdivisions, 2),),
                         lambda p: meshes.icosphere(p["subdivisions"]), convex=True,
                         doc="the unit sphere as a subdivided icosahedron"))
register_shape(ShapeType("torus", (Key("major_radius", _positive, 1.0), Key("minor_radius", _positive, 0.25),
                                   Key("segments", _segments, (48, 24))),
                         _torus_mesh, relate=_torus_radii, doc="a torus about the z axis"))
