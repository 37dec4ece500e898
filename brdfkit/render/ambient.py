"""Directional albedo tables for the local renderer's ambient term.

Under constant radiance ``La`` from every direction, with nothing occluding,
a surface reflects ``La · ρ(v)`` with the directional albedo
ρ(v) = ∫ f(l, v) cosθl dω_l.  For the isotropic models ρ depends on cosθv
only, so it is tabulated once per material on :data:`TABLE_SIZE` values of
cosθv ∈ [0, 1] and interpolated linearly in the kernel.  Each entry is a
stratified Monte Carlo estimate with the model's own importance sampling
(``BRDF.sample`` weights f·cosθ/pdf — the same kernels as everywhere else).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from brdfkit.brdf import BRDF, from_spec

#: Entries over cosθv ∈ [0, 1]: linear interpolation between 65 nodes is far below the estimate's noise.
TABLE_SIZE = 65
#: Strata per side of the sample grid per entry (128² = 16384 samples: ~1e-3 relative noise for glossy lobes).
STRATA = 128
#: The grazing node cosθv = 0 is estimated at this cosine instead: at exactly 0 every model returns 0.
MIN_COS_V = 1e-3
#: Sample inputs live in [0, 1): a jittered stratum's last point is kept just below 1.
U_MAX = float(np.nextafter(1.0, 0.0))


def albedo_table(model: BRDF) -> np.ndarray:
    """``(TABLE_SIZE, 3)`` float64 directional albedo at cosθv = linspace(0, 1) (a copy)."""
    import json

    return _table(json.dumps(model.to_spec(), sort_keys=True)).copy()


@lru_cache(maxsize=256)
def _table(spec: str) -> np.ndarray:
    import json

    model = from_spec(json.loads(spec))
    cos_v = np.maximum(np.linspace(0.0, 1.0, TABLE_SIZE), MIN_COS_V)
    rng = np.random.default_rng(0)
    g = np.arange(STRATA) / STRATA
    gx, gy = np.meshgrid(g, g, indexing="ij")
    out = np.empty((TABLE_SIZE, 3))
    for k, c in enumerate(cos_v):
        u = np.stack([gx.ravel(), gy.ravel()], axis=1) + rng.random((STRATA * STRATA, 2)) / STRATA
        v = np.array([np.sqrt(max(0.0, 1.0 - c * c)), 0.0, c])
        w = model.sample(v, np.minimum(u, U_MAX)).weight
        out[k] = w.mean(axis=0)
    return out
