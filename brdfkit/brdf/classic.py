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

from .base import BRDF, check_rgb, to_world
from .ops import NP

#: Shortest vector accepted as a direction: anything shorter has no meaningful orientation.
MIN_DIRECTION_NORM = 1e-12


def _unit(name: str, x) -> np.ndarray:
    """``x`` normalised along its last axis (the lecture: "always normalize vectors used in lighting")."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a direction array of shape (..., 3), got {x!r}") from None
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected a direction array of shape (..., 3), got shape {a.shape}")
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    bad = ~np.isfinite(norm) | (norm < MIN_DIRECTION_NORM)
    if np.any(bad):
        raise ValueError(f"{name}: expected finite non-zero directions, got {a[np.broadcast_to(bad, a.shape)][:3]!r}")
    return a / norm


def _to_local(d: np.ndarray, s: np.ndarray, t: np.ndarray, n: np.ndarray) -> np.ndarray:
    """World direction → the shading frame (s, t, n) with n at +z."""
    return np.stack([np.sum(d * s, -1), np.sum(d * t, -1), np.sum(d * n, -1)], axis=-1)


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
        raise ValueError(f"model: expected a brdfkit BRDF (e.g. Phong(..., form='classic')), got {model!r}")
    ka_c = np.asarray(check_rgb("ka", ka, 0.0, 1.0))
    ia_c = np.asarray(check_rgb("ia", ia, 0.0))
    n = _unit("normal", normal)
    v = _unit("view", view)
    n, v = np.broadcast_arrays(n, v)
    # Any orthonormal frame about n will do: the models are isotropic.
    s = to_world(NP, n, NP.vec(1.0, 0.0, 0.0))
    t = to_world(NP, n, NP.vec(0.0, 1.0, 0.0))
    v_loc = _to_local(v, s, t, n)
    total = np.broadcast_to(ka_c * ia_c, v.shape).copy()
    for i, item in enumerate(lights):
        try:
            direction, intensity = item
        except (TypeError, ValueError):
            raise ValueError(f"lights[{i}]: expected a pair (direction, intensity), got {item!r}") from None
        il = np.asarray(check_rgb(f"lights[{i}].intensity", intensity, 0.0))
        l_loc = _to_local(_unit(f"lights[{i}].direction", direction), s, t, n)
        # eval is 0 below the horizon, so max(n·l, 0) only keeps the cosine's sign honest.
        total = total + il * model.eval(l=l_loc, v=v_loc) * np.maximum(l_loc[..., 2:], 0.0)
    return total
