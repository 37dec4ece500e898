"""The BRDF-space objective: f·cosθl over the hemisphere, for views weighted as a lit sphere's pixels.

    E = ∫₀¹ w(μv) dμv · (1/2π) ∫_{H²} |f_s(l, v)cosθl − f_t(l, v)cosθl|² dω_l   (summed over RGB)

- f·cosθl is the radiance a surface reflects toward v per unit irradiance of a directional light
  at l (at normal incidence): the quantity an image of a lit object shows, pixel by pixel.
- l is uniform over the lights on the camera's side of the surface, l·v > 0 (``lights="front"``,
  the default: a key light near the camera, as in every built-in scene), or over the whole
  hemisphere (``lights="all"``: backlit rims too, where a microfacet model's Fresnel and 1/cosθv
  make f·cos large at grazing view and dominate the error of any Fresnel-free lobe).
- w(μv) = 2μv (default): the share of a sphere's pixels whose normal makes angle θv with the view
  (an orthographic camera sees a patch of normal n with projected area ∝ cosθv).  So E is the
  mean squared image error of a sphere, averaged over light directions.  ``views`` replaces it by
  given view angles, weighted equally.

Deterministic quadrature (no random samples): Gauss–Legendre in μv for the views; for each view
the light directions are :func:`brdfkit.brdf.hemisphere.gauss_panels` over θl × φl (φl ∈ [0, π],
twice the weight: isotropic models are even in φl), refined geometrically toward the mirror
direction down to :data:`RESOLUTION` × the truth's lobe width (:meth:`BRDF.lobe_width`).  With
``lights="front"`` each ring of constant θl is integrated over exactly its part with l·v > 0
(cos φmax = −cotθl·cotθv), so the cut never falls inside a quadrature cell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..brdf import BRDF
from ..brdf.hemisphere import breaks_toward, gauss_panels
from ..brdf.ops import NP
from ..errors import UserError

#: Gauss–Legendre nodes in μv of the default (sphere-weighted) views.
VIEW_NODES = 6
#: Gauss–Legendre nodes per panel, and equal panels per axis, of each view's light directions.
LIGHT_NODES = 4
LIGHT_UNIFORM_PANELS = 4
#: Panels near the mirror direction are refined down to this fraction of the truth's lobe width.
RESOLUTION = 0.25
#: Refinement levels (halvings toward the mirror direction), at least and at most.
LEVELS = (2, 12)
#: Which light directions count: on the camera's side of the surface (l·v > 0), or all.
LIGHTS = ("front", "all")


def view_angles(views: Sequence[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """View angles θv (radians) and their weights (summing to 1): the sphere's weighting, or ``views``
    (degrees, in [0, 89.9]) weighted equally."""
    if views is None:
        x, w = np.polynomial.legendre.leggauss(VIEW_NODES)
        mu = 0.5 * (x + 1.0)
        w = 0.5 * w * 2.0 * mu  # ∫₀¹ 2μ dμ = 1
        return np.arccos(mu), w / w.sum()
    try:
        deg = np.asarray([float(v) for v in views], dtype=np.float64)
    except (TypeError, ValueError):
        raise UserError(f"views: expected view angles in degrees, got {views!r}") from None
    if deg.size == 0 or not np.all(np.isfinite(deg)) or np.any(deg < 0) or np.any(deg > 89.9):
        raise UserError(f"views: expected view angles in degrees in [0, 89.9], got {list(views)!r}")
    return np.radians(deg), np.full(deg.size, 1.0 / deg.size)


def nodes(truth: BRDF, views: Sequence[float] | None = None,
          lights: str = "front") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Light directions l (N, 3), view directions v (N, 3) and weights (N,) of the objective."""
    if lights not in LIGHTS:
        raise UserError(f"lights: expected one of {', '.join(LIGHTS)}, got {lights!r}")
    ls, vs, ws = [], [], []
    for theta_v, wv in zip(*view_angles(views)):
        mu = math.cos(theta_v)
        width = truth.lobe_width(mu)
        levels = LEVELS[0] if not width else math.ceil(math.log2((math.pi / 2) / (RESOLUTION * max(width, 1e-9))))
        levels = int(min(max(levels, LEVELS[0]), LEVELS[1]))
        # θl = π/2 − θv is where the rings start being cut by l·v = 0: a panel edge there too
        th_breaks = breaks_toward(theta_v, 0.0, math.pi / 2, levels, LIGHT_UNIFORM_PANELS) | {math.pi / 2 - theta_v}
        th, wth = gauss_panels(th_breaks, LIGHT_NODES)
        ph, wph = gauss_panels(breaks_toward(math.pi, 0.0, math.pi, levels, LIGHT_UNIFORM_PANELS), LIGHT_NODES)
        scale = np.ones_like(th)  # each ring's share of φ ∈ [0, π] that counts
        if lights == "front" and math.sin(theta_v) > 1e-12:
            with np.errstate(divide="ignore", invalid="ignore"):
                cos_max = -np.cos(th) * mu / (np.sin(th) * math.sin(theta_v))
            scale = np.arccos(np.clip(np.nan_to_num(cos_max, nan=-1.0), -1.0, 1.0)) / math.pi
        T, P = np.meshgrid(th, ph, indexing="ij")
        P = P * scale[:, None]
        st = np.sin(T)
        l = np.stack([st * np.cos(P), st * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
        # weights: the mean over the hemisphere (2π sr) of the directions that count
        w = (2.0 * st * np.outer(wth * scale, wph)).reshape(-1) / (2.0 * math.pi)
        keep = w > 0
        l, w = l[keep], w[keep]
        ls.append(l)
        vs.append(np.broadcast_to([math.sin(theta_v), 0.0, mu], l.shape))
        ws.append(wv * w)
    return np.concatenate(ls), np.concatenate(vs), np.concatenate(ws)


def problem(truth: BRDF, views: Sequence[float] | None = None, lights: str = "front"):
    """The :class:`~brdfkit.fit.solve.Problem` of fitting a stand-in to ``truth`` in BRDF space."""
    from .solve import Problem

    l, v, w = nodes(truth, views, lights)

    def f_cos(model: BRDF) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.broadcast_to(model.f_cos(NP, l, v), l.shape)

    return Problem(evaluate=f_cos, weights=w, target=np.array(f_cos(truth), dtype=np.float64))
