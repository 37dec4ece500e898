"""The lecture's classic illumination equation, evaluated through a model's own ``eval``.

    I = ka·Ia + Σ_lights Il·(kd·(n·l) + ks·(r·v)^n)

With a ``form="classic"`` :class:`~brdfkit.brdf.phong.Phong` (or ``BlinnPhong``,
whose specular term is ks·(n·h)^n) this is the lecture's equation exactly,
because the classic forms define f so that f·(n·l) = kd·(n·l) + ks·(r·v)^n.
The sum is written once, here, as I = ka·Ia + Σ Il·f(l, v)·max(n·l, 0), so
the formula of each lobe lives only in its model.  With any other model the
same call is the physical reading of the equation: Il is the irradiance
(W/m²) a light delivers at normal incidence, the result a radiance in
W/(m²·sr), and ka·Ia the ambient term (see ``docs/classic-vs-physical.md``).

Lights behind the surface (n·l ≤ 0) or a view from behind (n·v ≤ 0)
contribute 0, as every implementation of the lecture's model clamps them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..params import check_rgb
from .base import BRDF
from .hemisphere import to_local
from .ops import NP
from brdfkit.errors import quote

#: Shortest vector accepted as a direction: anything shorter has no meaningful orientation.
MIN_DIRECTION_NORM = 1e-12


def _unit(name: str, x) -> np.ndarray:
    """``x`` normalised along its last axis (the lecture: "always normalize vectors used in lighting")."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a direction array of shape (..., 3), got {quote(x)}") from None
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected a direction array of shape (..., 3), got shape {a.shape}")
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    bad = ~np.isfinite(norm) | (norm < MIN_DIRECTION_NORM)
    if np.any(bad):
        raise ValueError(f"{name}: expected finite non-zero directions, got {a[np.broadcast_to(bad, a.shape)][:3]!r}")
    return a / norm


def illumination(ops, model: BRDF, v, lights, ambient=None):
    """The one sum of the lecture's equation: ambient + Σ f(l, v)·max(n·l, 0)·E over ``lights``.

    Generic over ``ops``: ``v`` and each light's ``l`` are in the local shading frame (normal +z),
    ``E`` is what multiplies f·cosθ (Il, or the light's irradiance at normal incidence), ``ambient``
    the already evaluated ambient term (ka·Ia, or La·ρ(v)) or None.  The local renderer, the
    lit-sphere plot and :func:`classic_illumination` all shade through it.
    """
    total = ambient
    for l, E in lights:
        term = model.f_cos(ops, l, v) * E
        total = term if total is None else total + term
    return total


def classic_illumination(normal, view, lights: Sequence[tuple], *, ka, ia, model: BRDF) -> np.ndarray:
    """I = ka·Ia + Σ Il·f(l, v)·max(n·l, 0): the lecture's equation for a ``form="classic"`` model.

    Parameters
    ----------
    normal, view
        World-space surface normal ``n`` and direction toward the viewer ``v``, shape ``(..., 3)``
        (broadcast against each other; normalised here).
    lights
        ``[(l, Il), ...]``: direction toward each light, shape ``(..., 3)`` or ``(3,)``, and its RGB
        intensity Il (one number or three, ≥ 0; irradiance in W/m² at normal incidence in the
        physical reading).
    ka
        Ambient reflectance, RGB in [0, 1].
    ia
        Ambient intensity Ia, RGB ≥ 0 (a uniform environment's radiance in the physical reading).
    model
        The BRDF; a classic Phong/Blinn-Phong reproduces the lecture's numbers exactly.

    Returns
    -------
    ndarray
        I (RGB, shape ``(..., 3)``): the lecture's "intensity" (radiance, W/(m²·sr), physically).
    """
    if not isinstance(model, BRDF):
        raise ValueError(f"model: expected a brdfkit BRDF (e.g. Phong(..., form='classic')), got {quote(model)}")
    ka_c = np.asarray(check_rgb("ka", ka, 0.0, 1.0))
    ia_c = np.asarray(check_rgb("ia", ia, 0.0))
    n = _unit("normal", normal)
    v = _unit("view", view)
    n, v = np.broadcast_arrays(n, v)
    # Any orthonormal frame about n will do: the models are isotropic.
    v_loc = to_local(NP, n, v)
    local_lights = []
    for i, item in enumerate(lights):
        try:
            direction, intensity = item
        except (TypeError, ValueError):
            raise ValueError(f"lights[{i}]: expected a pair (direction, intensity), got {quote(item)}") from None
        il = np.asarray(check_rgb(f"lights[{i}].intensity", intensity, 0.0))
        d = np.broadcast_to(_unit(f"lights[{i}].direction", direction), n.shape)
        local_lights.append((to_local(NP, n, d), il))
    ambient = np.broadcast_to(ka_c * ia_c, v.shape).copy()
    with np.errstate(all="ignore"):
        return illumination(NP, model, v_loc, local_lights, ambient)
