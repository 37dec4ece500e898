"""Physical plausibility: reciprocity, directional albedo, and the white-furnace render.

- :func:`reciprocity_error` — max |f(l, v) − f(v, l)| / max(f(l, v), f(v, l)), float64.
- :func:`max_albedo` — max over θv ≤ 89.9° of the directional albedo ∫ f cosθ dω, by the
  hemisphere toolbox's quadrature.
- :func:`furnace_render` — a sphere of the material inside a uniform ``constant`` environment,
  path traced by Mitsuba with the plugin: the mean |pixel − background| / background over the
  pixels the sphere fully covers; :func:`furnace_predicted_bias` is what the model's own albedo
  says the signed mean must be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.backend import mitsuba
from brdfkit.brdf import BRDF
from brdfkit.brdf.hemisphere import directional_albedo as quadrature_albedo

from .pairs import random_pairs
from .tolerances import QUICK, Size

#: Largest view angle of the albedo sweep (the issue's "up to 89.9°").
ALBEDO_THETA_MAX_DEG = 89.9


# --- reciprocity and albedo ------------------------------------------------------------------

def reciprocity_error(model: BRDF, *, size: Size = QUICK, seed: int = 0) -> float:
    """Max over random pairs of |f(l, v) − f(v, l)| / max(f(l, v), f(v, l)) (float64, per channel)."""
    l, v = random_pairs(size.pairs, seed)
    a, b = model.eval(l=l, v=v), model.eval(l=v, v=l)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return math.inf
    big = np.maximum(np.abs(a), np.abs(b))
    nz = big > 0
    return float(np.max(np.abs(a - b)[nz] / big[nz], initial=0.0))


def directional_albedo(model: BRDF, *, theta_v: float, size: Size = QUICK) -> np.ndarray:
    """∫ f(l, v) cosθl dω over the upper hemisphere (RGB): the hemisphere toolbox's quadrature, the same
    at every ``size`` (it is deterministic and resolves every lobe; ``size`` sets how many views)."""
    return quadrature_albedo(model, theta_v)


def albedo_views(size: Size = QUICK) -> np.ndarray:
    """The view angles (radians) of the albedo sweep: 0 to 89.9°, denser toward grazing."""
    t = np.linspace(0.0, 1.0, size.albedo_views)
    return np.radians(ALBEDO_THETA_MAX_DEG * np.sqrt(t))


def max_albedo(model: BRDF, *, size: Size = QUICK) -> tuple[float, float]:
    """(max albedo over views and channels, the view angle in degrees where it occurs)."""
    best, where = -math.inf, 0.0
    for th in albedo_views(size):
        a = float(np.max(directional_albedo(model, theta_v=float(th), size=size)))
        if a > best:
            best, where = a, math.degrees(th)
    return best, where


# --- white furnace render ------------------------------------------------------------------------

#: Camera distance from the unit sphere's centre and horizontal field of view of the furnace render.
FURNACE_DISTANCE, FURNACE_FOV_DEG = 3.5, 40.0
#: Depth of the furnace paths: a convex sphere needs two bounces; more only costs time.
FURNACE_MAX_DEPTH = 6
#: View cosines at which the directional albedo is tabulated for the furnace prediction.
FURNACE_PREDICTION_MUS = 40
#: Smallest view cosine of that table (the rim pixels never see the sphere more obliquely).
FURNACE_MU_MIN = 1e-3


def furnace_scene_dict(model: BRDF, *, res: int) -> dict:
    """A unit sphere of ``model`` inside a ``constant`` environment of radiance 1, seen by a pinhole camera."""
    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    mi = mitsuba(spectral=False)  # the checks compare RGB (three channels)
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": FURNACE_MAX_DEPTH, "rr_depth": FURNACE_MAX_DEPTH + 1},
        "sensor": {
            "type": "perspective", "fov": FURNACE_FOV_DEG,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, FURNACE_DISTANCE], target=[0, 0, 0],
                                                       up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent"},
        },
        "sphere": {"type": "sphere", "radius": 1.0, "bsdf": to_mitsuba(model)},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
    }


def furnace_mask(res: int) -> np.ndarray:
    """Pixels whose whole footprint lies inside the sphere's silhouette (all four corners)."""
    half = math.tan(math.radians(FURNACE_FOV_DEG) / 2)
    limit = math.asin(1.0 / FURNACE_DISTANCE)
    edges = np.linspace(-half, half, res + 1)
    ok = np.ones((res, res), dtype=bool)
    for dy in (0, 1):
        for dx in (0, 1):
            x, y = np.meshgrid(edges[dx:res + dx], edges[dy:res + dy])
            ok &= np.arctan(np.hypot(x, y)) < limit
    return ok


@dataclass(frozen=True)
class FurnaceResult:
    """Furnace render deviations from the background (radiance 1) over the sphere's pixels."""

    mean_abs: float  # mean |pixel − 1| (per channel): the check; includes Monte Carlo noise
    mean_signed: float  # mean (pixel − 1): the bias alone (energy lost < 0, gained > 0)
    pixels: int

    @property
    def value(self) -> float:
        return self.mean_abs


def furnace_predicted_bias(model: BRDF, *, size: Size = QUICK) -> float:
    """The furnace's mean (pixel − 1) predicted from the model's own directional albedo (no rendering).

    Each fully covered pixel sees the sphere at a view cosine μ (from its centre ray), and its
    expected value is the albedo E(μ) (quadrature, interpolated in μ).  A render that matches
    this shows that the path tracer and the plugin's sampling lose exactly what the formula loses.
    """
    res = size.furnace_res
    half = math.tan(math.radians(FURNACE_FOV_DEG) / 2)
    c = ((np.arange(res) + 0.5) / res * 2 - 1) * half
    x, y = np.meshgrid(c, -c)
    d = np.stack([x, y, -np.ones_like(x)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array([0.0, 0.0, FURNACE_DISTANCE])
    b = d @ o
    t = -b - np.sqrt(np.maximum(b * b - (FURNACE_DISTANCE ** 2 - 1.0), 0.0))
    hit = o + t[..., None] * d
    mu = np.clip(-np.sum(d * hit, axis=-1), 0.0, 1.0)[furnace_mask(res)]
    mus = np.linspace(max(mu.min(), FURNACE_MU_MIN), 1.0, FURNACE_PREDICTION_MUS)
    alb = np.array([directional_albedo(model, theta_v=math.acos(m), size=size) for m in mus])
    return float(np.mean([np.interp(mu, mus, alb[:, ch]).mean() for ch in range(3)]) - 1.0)


def furnace_render(model: BRDF, *, size: Size = QUICK, seed: int = 0) -> FurnaceResult:
    """Path trace the furnace scene with the plugin; compare the sphere's fully covered pixels with 1."""
    from brdfkit.render.mitsuba_scene import render_mitsuba

    mi = mitsuba(spectral=False)  # the checks compare RGB (three channels)
    scene = mi.load_dict(furnace_scene_dict(model, res=size.furnace_res))
    img = render_mitsuba(scene, spp=size.furnace_spp, seed=seed).astype(np.float64)[..., :3]
    px = img[furnace_mask(size.furnace_res)]
    return FurnaceResult(mean_abs=float(np.mean(np.abs(px - 1.0))), mean_signed=float(np.mean(px - 1.0)),
                         pixels=int(len(px)))
