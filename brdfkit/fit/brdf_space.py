"""The BRDF-space objective: f·cosθl over the hemisphere, for views weighted as a lit sphere's pixels.

    E = ∫₀¹ w(μv) dμv · (1/2π) ∫_{H²} |f_s(l, v)cosθl − f_t(l, v)cosθl|² dω_l   (summed over RGB)

- f·cosθl is the radiance a surface reflects toward v per unit irradiance of a directional light
  at l (at normal incidence): the quantity an image of a lit object shows, pixel by pixel.
- l is uniform over the hemisphere: every light direction counts the same.
- w(μv) = 2μv (default): the share of a sphere's pixels whose normal makes angle θv with the view
  (an orthographic camera sees a patch of normal n with projected area ∝ cosθv).  So E is the
  mean squared image error of a sphere, averaged over light directions.  ``views`` replaces it by
  given view angles, weighted equally.

Deterministic quadrature (no random samples): Gauss–Legendre in μv for the views; for each view
the light directions are :func:`brdfkit.brdf.hemisphere.gauss_panels` over θl × φl (φl ∈ [0, π],
twice the weight: isotropic models are even in φl), refined geometrically toward the mirror
direction down to :data:`RESOLUTION` × the truth's lobe width (:meth:`BRDF.lobe_width`).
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


def nodes(truth: BRDF, views: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Light directions l (N, 3), view directions v (N, 3) and weights (N,) of the objective."""
    ls, vs, ws = [], [], []
    for theta_v, wv in zip(*view_angles(views)):
        mu = math.cos(theta_v)
        width = truth.lobe_width(mu)
        levels = LEVELS[0] if not width else math.ceil(math.log2((math.pi / 2) / (RESOLUTION * max(width, 1e-9))))
        levels = int(min(max(levels, LEVELS[0]), LEVELS[1]))
        th, wth = gauss_panels(breaks_toward(theta_v, 0.0, math.pi / 2, levels, LIGHT_UNIFORM_PANELS), LIGHT_NODES)
        ph, wph = gauss_panels(breaks_toward(math.pi, 0.0, math.pi, levels, LIGHT_UNIFORM_PANELS), LIGHT_NODES)
        T, P = np.meshgrid(th, ph, indexing="ij")
        st = np.sin(T)
        l = np.stack([st * np.cos(P), st * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
        w = (2.0 * st * np.outer(wth, wph)).reshape(-1) / (2.0 * math.pi)  # mean over the hemisphere
        ls.append(l)
        vs.append(np.broadcast_to([math.sin(theta_v), 0.0, mu], l.shape))
        ws.append(wv * w)
    return np.concatenate(ls), np.concatenate(vs), np.concatenate(ws)


def problem(truth: BRDF, views: Sequence[float] | None = None):
    """The :class:`~brdfkit.fit.solve.Problem` of fitting a stand-in to ``truth`` in BRDF space."""
    from .solve import Problem

    l, v, w = nodes(truth, views)

    def f_cos(model: BRDF) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.broadcast_to(model.f_cos(NP, l, v), l.shape)

    return Problem(evaluate=f_cos, weights=w, target=np.array(f_cos(truth), dtype=np.float64))
