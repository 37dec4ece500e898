"""Non-photorealistic shading as the lecture gives it: Gooch's cool-to-warm tone, silhouettes, creases.

Symbols (the lecture's): ``n`` the unit normal, ``l`` the unit direction toward a light, ``k_c`` and
``k_w`` the cool and warm colours.  Three things, each written once:

- **Cool-to-warm tone** (Gooch et al. 1998)::

      t = (1 + n·l) / 2,        k = t·k_w + (1 − t)·k_c

  The cosine is *not* clamped: a surface facing away from the light still gets a colour (the cool
  one), which is what shows its shape.  Gooch's paper mixes the object's own diffuse colour ``kd``
  into both ends, ``k_c = cool + α·kd`` and ``k_w = warm + β·kd``; with ``α = β = 0`` this is the
  lecture's formula exactly.  :func:`gooch_tone` is written against ``ops`` (numpy or Dr.Jit);
  the local renderer's ``form = "gooch"`` (:mod:`brdfkit.render.local`) shades through it, with
  ``n·l`` averaged over the scene's point, spot and directional lights (one light is Gooch's case).
- **Silhouette edges**: an edge whose two faces face opposite ways from the eye,
  ``(e·n₀)(e·n₁) ≤ 0`` with ``e`` the vector from the eye to the edge (:func:`feature_edges`).
- **Creases**: an edge whose two face normals differ by at least the crease angle,
  ``n₀·n₁ ≤ cos(crease_angle)``.  Border edges (one face only) are drawn too: they are outline.

The lines are drawn over the image by :func:`line_coverage`: each feature edge is sampled finely,
every sample whose ray from the eye is unoccluded (a Mitsuba ray query: the same BVH as the
renderer) is splatted as an antialiased disc.  Meshes only: an analytic sphere has no edges.

None of this has a global-illumination counterpart: :attr:`brdfkit.effects.Effects.gi_counterpart`
is False for it, and the report shows such scenes without metrics against GI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.colour import as_rgb
from brdfkit.params import Key, check_rgb, check_scalar

#: Gooch et al. 1998's constants: blue and yellow of strength 0.4, α = 0.2, β = 0.6.
DEFAULT_COOL = (0.0, 0.0, 0.4)
DEFAULT_WARM = (0.4, 0.4, 0.0)
DEFAULT_COOL_MIX = 0.2
DEFAULT_WARM_MIX = 0.6
#: The crease angle when none is given (degrees): a cube's 90° edges are creases, a 2-times
#: subdivided icosphere's ~12° ones are not.
DEFAULT_CREASE_ANGLE_DEG = 60.0
#: Line width in pixels: wide enough to read at the built-in scenes' 256-pixel sizes, thin enough
#: not to swallow a low-poly facet.
LINE_WIDTH_PX = 1.5
#: Samples along each edge per pixel of its projected length (visibility is decided per sample).
LINE_SAMPLES_PER_PX = 3.0
#: A line sample is visible when nothing lies between the eye and it, up to this fraction of its
#: distance: the sample lies *on* its own faces, so the last bit of the ray must not count.
LINE_VISIBILITY_EPS = 1e-3
#: Vertices within this distance (× the mesh's size) are the same point when edges are matched:
#: Mitsuba's cube keeps 4 vertices per side, so its edges join faces that share no vertex index.
WELD_REL = 1e-7


def _mix(name, value):
    return check_scalar(name, value, 0.0, 1.0)


@dataclass(frozen=True)
class Gooch:
    """The cool-to-warm tone's colours: ``k_c = cool + cool_mix·kd``, ``k_w = warm + warm_mix·kd``
    (linear RGB; ``kd`` the material's diffuse colour, :func:`diffuse_colour`)."""

    cool: tuple = DEFAULT_COOL
    warm: tuple = DEFAULT_WARM
    cool_mix: float = DEFAULT_COOL_MIX
    warm_mix: float = DEFAULT_WARM_MIX

    KEYS = (Key("cool", lambda n, v: check_rgb(n, v, 0.0), DEFAULT_COOL, doc="k_c before mixing, RGB ≥ 0"),
            Key("warm", lambda n, v: check_rgb(n, v, 0.0), DEFAULT_WARM, doc="k_w before mixing, RGB ≥ 0"),
            Key("cool_mix", _mix, DEFAULT_COOL_MIX, doc="Gooch's α, in [0, 1]"),
            Key("warm_mix", _mix, DEFAULT_WARM_MIX, doc="Gooch's β, in [0, 1]"))

    def __post_init__(self):
        for key in self.KEYS:
            object.__setattr__(self, key.attribute, key.check(f"gooch.{key.name}", getattr(self, key.attribute)))

    def ends(self, model) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(k_c, k_w)`` for a material."""
        kd = diffuse_colour(model)
        return (tuple(c + self.cool_mix * d for c, d in zip(self.cool, kd)),
                tuple(w + self.warm_mix * d for w, d in zip(self.warm, kd)))


def diffuse_colour(model) -> tuple[float, float, float]:
    """A material's diffuse colour for Gooch's mix: ``albedo`` (Lambert), else ``kd`` (Phong,
    Blinn-Phong, the microfacet model's Lambertian base), else black."""
    spec = model.to_spec()
    for key in ("albedo", "kd"):
        if key in spec and spec[key] is not None:
            return tuple(float(x) for x in as_rgb(getattr(model, key)))
    return (0.0, 0.0, 0.0)


def gooch_tone(ops, cos_nl, k_cool, k_warm):
    """``t·k_w + (1 − t)·k_c`` with ``t = (1 + n·l)/2`` (``cos_nl`` unclamped, in [−1, 1])."""
    t = ops.rgb((1.0 + cos_nl) * 0.5)
    c = ops.color(k_cool)
    return c + (ops.color(k_warm) - c) * t


# --- feature edges ------------------------------------------------------------------------------


@dataclass(frozen=True)
class FeatureEdges:
    """Edges of a mesh as pairs of world-space end points ``(E, 2, 3)``, by kind."""

    silhouette: np.ndarray
    crease: np.ndarray
    border: np.ndarray

    def all(self) -> np.ndarray:
        return np.concatenate([self.silhouette, self.crease, self.border], axis=0)


def mesh_edges(vertices: np.ndarray, faces: np.ndarray):
    """A mesh's edges, its vertices welded by position: ``(ends, owner, start, count)`` — ``ends``
    ``(E, 2)`` vertex indices of each edge, and the faces on edge ``e`` are
    ``owner[start[e]:start[e] + count[e]]``."""
    size = float(np.ptp(vertices, axis=0).max()) or 1.0
    key = np.round(vertices / (WELD_REL * size)).astype(np.int64)
    _, weld = np.unique(key, axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    w = weld[faces]  # (F, 3) welded ids
    pairs = np.concatenate([w[:, [0, 1]], w[:, [1, 2]], w[:, [2, 0]]], axis=0)
    owner = np.tile(np.arange(len(faces)), 3)
    ok = pairs[:, 0] != pairs[:, 1]  # a degenerate face's collapsed edge
    pairs, owner = np.sort(pairs[ok], axis=1), owner[ok]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, owner = pairs[order], owner[order]
    uniq, start, count = np.unique(pairs, axis=0, return_index=True, return_counts=True)
    # One representative original vertex per welded id, for the end points.
    rep = np.zeros(weld.max() + 1, dtype=np.int64)
    rep[weld[::-1]] = np.arange(len(weld))[::-1]
    return rep[uniq], owner, start, count


def feature_edges(vertices, faces, face_normals, *, eye=None, view_dir=None,
                  crease_angle_deg: float = DEFAULT_CREASE_ANGLE_DEG) -> FeatureEdges:
    """Silhouette, crease and border edges of a triangle mesh (world space).

    ``eye``: the eye position (perspective), or ``view_dir``: the direction the camera looks
    (orthographic; then ``e`` is that direction everywhere).  A silhouette edge has two faces with
    ``(e·n₀)(e·n₁) ≤ 0``; a crease has ``n₀·n₁ ≤ cos(crease_angle)``; a border edge one face; an
    edge of more than two faces counts as a crease if any two of them meet at the crease angle.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n = np.asarray(face_normals, dtype=np.float64).reshape(-1, 3)
    if (eye is None) == (view_dir is None):
        raise ValueError("feature_edges: give exactly one of eye (perspective) and view_dir (orthographic)")
    empty = np.zeros((0, 2, 3))
    if len(f) == 0:
        return FeatureEdges(empty, empty, empty)
    ends, owner, start, count = mesh_edges(v, f)
    seg = v[ends]  # (E, 2, 3)
    mid = seg.mean(axis=1)
    e = mid - np.asarray(eye, float) if eye is not None else np.broadcast_to(np.asarray(view_dir, float), mid.shape)
    cos_crease = math.cos(math.radians(crease_angle_deg))
    two = count == 2
    a, b = owner[start[two]], owner[start[two] + 1]
    sil2 = np.einsum("ij,ij->i", e[two], n[a]) * np.einsum("ij,ij->i", e[two], n[b]) <= 0.0
    crease2 = np.einsum("ij,ij->i", n[a], n[b]) <= cos_crease
    silhouette = np.zeros(len(ends), bool)
    crease = np.zeros(len(ends), bool)
    silhouette[np.flatnonzero(two)[sil2]] = True
    crease[np.flatnonzero(two)[crease2 & ~sil2]] = True
    for k in np.flatnonzero(count > 2):  # non-manifold edges: rare, so a loop
        fs = owner[start[k]:start[k] + count[k]]
        dots = n[fs] @ n[fs].T
        crease[k] = bool(np.any(dots <= cos_crease))
    border = count == 1
    return FeatureEdges(seg[silhouette], seg[crease], seg[border])


def line_coverage(segments: np.ndarray, project, visible, shape: tuple[int, int], *,
                  width_px: float = LINE_WIDTH_PX) -> np.ndarray:
    """``(H, W)`` coverage in [0, 1] of antialiased lines along ``segments`` ``(E, 2, 3)``.

    ``project(points (N, 3)) -> (N, 2)`` gives pixel coordinates (x right, y down, pixel centres at
    +0.5); ``visible(points (N, 3)) -> (N,) bool`` says which points the eye sees.  Each segment is
    sampled :data:`LINE_SAMPLES_PER_PX` times per pixel of its projected length; each visible sample
    covers the pixels within ``width_px/2`` of it, with a one-pixel linear falloff (antialiasing).
    """
    h, w = shape
    cover = np.zeros((h, w), dtype=np.float64)
    if len(segments) == 0:
        return cover
    seg = np.asarray(segments, dtype=np.float64)
    p2 = project(seg.reshape(-1, 3)).reshape(-1, 2, 2)
    length = np.linalg.norm(p2[:, 1] - p2[:, 0], axis=1)
    finite = np.isfinite(length)
    seg, length = seg[finite], length[finite]
    counts = np.maximum(2, np.ceil(length * LINE_SAMPLES_PER_PX).astype(np.int64) + 1)
    idx = np.repeat(np.arange(len(seg)), counts)
    t = np.concatenate([np.linspace(0.0, 1.0, c) for c in counts])[:, None]
    pts = seg[idx, 0] * (1.0 - t) + seg[idx, 1] * t
    pts = pts[visible(pts)]
    if len(pts) == 0:
        return cover
    xy = project(pts)
    ok = np.all(np.isfinite(xy), axis=1)
    xy = xy[ok]
    r = width_px / 2.0
    reach = int(math.ceil(r + 1.0))
    base = np.floor(xy).astype(np.int64)
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            px, py = base[:, 0] + dx, base[:, 1] + dy
            inside = (px >= 0) & (px < w) & (py >= 0) & (py < h)
            d = np.hypot(px[inside] + 0.5 - xy[inside, 0], py[inside] + 0.5 - xy[inside, 1])
            c = np.clip(r + 0.5 - d, 0.0, 1.0)
            np.maximum.at(cover, (py[inside], px[inside]), c)
    return cover


__all__ = ["Gooch", "gooch_tone", "diffuse_colour", "mesh_edges", "feature_edges", "FeatureEdges", "line_coverage",
           "LINE_WIDTH_PX", "DEFAULT_CREASE_ANGLE_DEG"]
