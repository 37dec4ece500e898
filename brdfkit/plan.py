"""Which effects a scene calls for (DESIGN.md: Scene → Plan → both renderers).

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

#: Above this many faces the convexity test (O(F·V)) is skipped and the mesh treated as non-convex.
MAX_CONVEXITY_FACES = 20_000
#: Relative tolerance of the convexity test: vertices may lie this far (× mesh size) outside a face plane.
CONVEXITY_TOL = 1e-9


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

    def mitsuba_depths(self, wanted=(2, 3, 5, -1)) -> list[int]:
        """Path depths worth rendering: only depth 2 (direct light) when nothing interreflects."""
        return [d for d in wanted if d == 2 or self.interreflection]

    def local_effects(self, **changes) -> Effects:
        """The one mapping from this plan to the local renderer's switches: what the scene calls
        for (no shadow rays where nothing can cast a shadow), with ``changes`` on top."""
        return Effects(**{"shadows": self.shadows, **changes})

    def simulated(self) -> list[str]:
        """The effects this scene calls for, by name (for reports)."""
        return [k for k in EFFECT_NAMES if getattr(self, k)]


def _is_convex(shape: Shape) -> bool:
    if SHAPES[shape.kind].convex:
        return True  # convex by construction (affine transforms keep convexity)
    from brdfkit.scene.meshes import triangulate

    return mesh_is_convex(triangulate(shape, vertex_normals=False))


def mesh_is_convex(mesh) -> bool:
    """Every vertex lies on the inner side of every face plane (False for meshes too large to test)."""
    if mesh.n_faces > MAX_CONVEXITY_FACES:
        return False
    v, f, n = mesh.vertices, mesh.faces, mesh.face_normals
    size = float(np.ptp(v, axis=0).max()) or 1.0
    d = np.einsum("fk,fvk->fv", n, v[None, :, :] - v[f[:, 0]][:, None, :])
    return bool(np.all(d <= CONVEXITY_TOL * size))


def plan(scene: Scene) -> Plan:
    reasons: dict[str, str] = {}
    shapes = scene.shapes
    area = any(li.role == "area" for li in scene.lights)
    ambient = any(li.role == "ambient" for li in scene.lights)
    meshes = any(not SHAPES[s.kind].analytic for s in shapes)
    specular = any("glossy" in s.material.lobes for s in shapes)

    # Emitters are black (they reflect nothing), so only the lit shapes matter.
    single_convex = len(shapes) == 1 and _is_convex(shapes[0])
    shadows = interreflection = not single_convex
    if not shadows:
        reasons["shadows"] = "a single convex object: nothing can block a light"
    if not interreflection:
        reasons["interreflection"] = "a single convex object: light cannot bounce back onto it"
    if not ambient:
        reasons["ambient"] = "no ambient light in the scene"
    if not area:
        reasons["area_lights"] = "no area light in the scene"
    if not meshes:
        reasons["shading"] = "spheres only: shaded analytically, flat/Gouraud/Phong are identical"
    if not specular:
        reasons["specular"] = "no material has a glossy lobe"
    return Plan(shadows=shadows, interreflection=interreflection, ambient=ambient, area_lights=area,
                meshes=meshes, specular=specular, reasons=reasons)
