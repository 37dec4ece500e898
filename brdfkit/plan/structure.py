"""Which effects a scene's *structure* rules out, with proofs (DESIGN.md: Scene → Plan → renderers).

Simulate only what can change a pixel: a single convex object under point lights casts no shadow
on itself and has no interreflection, so shadow rays and path depths beyond 2 cost time and buy
nothing; a scene without meshes looks the same under flat, Gouraud and Phong shading (spheres are
shaded analytically); a scene without ambient light does not need the ambient switch.  The report
uses the plan to choose which variants to render, and states the reason for each one it skips.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brdfkit.effects import Effects
from brdfkit.scene.model import Scene, Shape
from brdfkit.scene.shapes import SHAPES

#: Relative tolerance of the convexity test: vertices may lie this far (× mesh size) outside a face plane.
CONVEXITY_TOL = 1e-9
#: Faces whose plane is tested against all hull vertices at once (bounds the test's memory to
#: BLOCK × vertices float64, 8 MB for 1024 × 1024).
CONVEXITY_BLOCK = 1024
#: Face-plane × vertex tests the slow path does at most (about a second); beyond it a mesh whose
#: faces are not exactly its hull's facets is treated as not proven convex.
CONVEXITY_MAX_WORK = 2e8
#: Relative tolerance of the coplanarity test: vertices may lie this far (× scene size) off the plane.
COPLANAR_TOL = 1e-9


#: The plan's effect fields, in the order reports list them.
EFFECT_NAMES = ("shadows", "interreflection", "ambient", "area_lights", "specular")


@dataclass(frozen=True)
class Plan:
    shadows: bool
    interreflection: bool
    ambient: bool
    area_lights: bool
    meshes: bool
    specular: bool
    reasons: dict[str, str] = field(default_factory=dict)
    #: What the scene's ``[local]`` table asks of the local renderer (Effects keyword arguments).
    local: dict = field(default_factory=dict)

    def mitsuba_depths(self, wanted=(2, 3, 5, -1)) -> list[int]:
        """Path depths worth rendering: only depth 2 (direct light) when nothing interreflects."""
        return [d for d in wanted if d == 2 or self.interreflection]

    def local_effects(self, **changes) -> Effects:
        """The one mapping from this plan to the local renderer's switches: what the scene calls
        for (no shadow rays where nothing can cast a shadow), then the scene's ``[local]`` table
        (lighting form, shading, interpolation, lines), with ``changes`` on top."""
        return Effects(**{"shadows": self.shadows, **self.local, **changes})

    def simulated(self) -> list[str]:
        """The effects this scene calls for, by name (for reports)."""
        return [k for k in EFFECT_NAMES if getattr(self, k)]


def _is_convex(shape: Shape) -> bool:
    if SHAPES[shape.kind].convex:
        return True  # convex by construction (affine transforms keep convexity)
    from brdfkit.scene.shapes import triangulate

    return mesh_is_convex(triangulate(shape, vertex_normals=False))


def mesh_is_convex(mesh) -> bool:
    """Every vertex lies on the inner side of every face plane (the mesh bounds a convex solid).

    A vertex strictly inside the convex hull (scipy's Qhull, O(V log V)) settles it at once: the
    mesh is not convex (a torus, a dent).  Otherwise the face planes are tested against the hull's
    vertices in blocks of :data:`CONVEXITY_BLOCK` faces (matrix products, early exit), so a
    16,000-face sphere is decided in milliseconds and no F × V × 3 array is ever built.
    """
    from scipy.spatial import ConvexHull, QhullError

    v, f, n = mesh.vertices, mesh.faces, mesh.face_normals
    if len(f) == 0:
        return False
    size = float(np.ptp(v, axis=0).max()) or 1.0
    try:
        hull = ConvexHull(v)
        # Fast path, O(F log F): a convex triangle mesh's faces are the hull's facets.
        if len(hull.simplices) == len(f):
            ours = np.sort(f, axis=1)
            theirs = np.sort(hull.simplices, axis=1)
            if np.array_equal(ours[np.lexsort(ours.T[::-1])], theirs[np.lexsort(theirs.T[::-1])]):
                return _faces_face_outward(mesh, hull)
        candidates = v[hull.vertices]
        if len(np.unique(f)) > len(hull.vertices):
            # Some vertex the faces use is not a hull vertex: inside the hull (or on a flat part of it,
            # where the face-plane test below decides).
            used = np.zeros(len(v), dtype=bool)
            used[hull.vertices] = True
            inner = v[~used & np.isin(np.arange(len(v)), f)]
            eq = hull.equations  # (H, 4): n·x + d ≤ 0 inside
            depth = inner @ eq[:, :3].T + eq[:, 3]
            if np.any(np.max(depth, axis=1) < -CONVEXITY_TOL * size):
                return False  # strictly inside: the surface turns inwards somewhere
            candidates = v
    except (QhullError, ValueError):  # flat or degenerate point sets: test every vertex
        candidates = v
    if len(f) * len(candidates) > CONVEXITY_MAX_WORK:
        return False  # too large to prove here: no proof, so every effect stays on (conservative)
    for start in range(0, len(f), CONVEXITY_BLOCK):
        block = slice(start, start + CONVEXITY_BLOCK)
        offsets = np.einsum("fk,fk->f", n[block], v[f[block, 0]])
        if np.any(n[block] @ candidates.T - offsets[:, None] > CONVEXITY_TOL * size):
            return False
    return True


def coplanar(shapes) -> bool:
    """Every shape is flat (no analytic sphere) and all of them lie in one plane.

    Light leaving a point of that plane toward another point of it travels in the plane, where
    cos θ = 0 at both ends: it carries nothing, so no surface can light another (no interreflection);
    and the segment from a surface point to a light off the plane meets the plane at that point only,
    so nothing can block a light (no shadows).  A ColorChecker chart is such a scene."""
    from brdfkit.scene.shapes import triangulate

    if not shapes or any(SHAPES[s.kind].analytic for s in shapes):
        return False
    v = np.concatenate([triangulate(s, vertex_normals=False).vertices for s in shapes])
    centred = v - v.mean(axis=0)
    size = float(np.ptp(v, axis=0).max()) or 1.0
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]  # the direction of least extent
    return bool(np.max(np.abs(centred @ normal)) <= COPLANAR_TOL * size)


def _faces_face_outward(mesh, hull) -> bool:
    """The mesh's faces are the hull's facets; convex as a *surface* only if each faces outward."""
    centre = mesh.vertices[hull.vertices].mean(axis=0)
    centroids = mesh.vertices[mesh.faces].mean(axis=1)
    return bool(np.all(np.einsum("fk,fk->f", mesh.face_normals, centroids - centre) > 0))


def plan(scene: Scene) -> Plan:
    reasons: dict[str, str] = {}
    shapes = scene.shapes
    area = any(li.role == "area" for li in scene.lights)
    ambient = any(li.role == "ambient" for li in scene.lights)
    meshes = any(not SHAPES[s.kind].analytic for s in shapes)
    specular = any("glossy" in m.lobes for s in shapes for m in (s.material, s.reference_material))

    # Emitters are black (they reflect nothing), so only the lit shapes matter.
    single_convex = len(shapes) == 1 and _is_convex(shapes[0])
    flat = not single_convex and coplanar(shapes)
    shadows = interreflection = not (single_convex or flat)
    if single_convex:
        reasons["shadows"] = "a single convex object: nothing can block a light"
        reasons["interreflection"] = "a single convex object: light cannot bounce back onto it"
    elif flat:
        reasons["shadows"] = "every object lies in one plane: nothing off it can block a light"
        reasons["interreflection"] = ("every object lies in one plane: light between two of its points travels "
                                      "along it (cos θ = 0 at both), so it cannot bounce onto another")
    if not ambient:
        reasons["ambient"] = "no ambient light in the scene"
    if not area:
        reasons["area_lights"] = "no area light in the scene"
    if not meshes:
        reasons["shading"] = "spheres only: shaded analytically, flat/Gouraud/Phong are identical"
    if not specular:
        reasons["specular"] = "no material has a glossy lobe"
    return Plan(shadows=shadows, interreflection=interreflection, ambient=ambient, area_lights=area,
                meshes=meshes, specular=specular, reasons=reasons, local=scene.local_effects())
