"""Directional albedo tables for the local renderer's ambient term.

Under constant radiance ``La`` from every direction, with nothing occluding,
a surface reflects ``La · ρ(v)`` with the directional albedo
ρ(v) = ∫ f(l, v) cosθl dω_l.  For the isotropic models ρ depends on cosθv
only, so it is tabulated once per material on :data:`TABLE_SIZE` values of
cosθv ∈ [0, 1] and interpolated linearly in the kernel.  Each entry is the
hemisphere toolbox's deterministic quadrature
(:func:`brdfkit.brdf.hemisphere.directional_albedo`), the same number the plots and the
validation report for that model.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np

from brdfkit.brdf import BRDF, from_spec
from brdfkit.brdf.hemisphere import directional_albedo

#: Entries over cosθv ∈ [0, 1]: linear interpolation between 65 nodes is far below what a display shows.
TABLE_SIZE = 65
#: The grazing node cosθv = 0 is evaluated at this cosine instead: at exactly 0 every model returns 0.
MIN_COS_V = 1e-3
#: Gauss–Legendre nodes per panel of each entry's quadrature (the hemisphere toolbox's default is 6):
#: measured against the converged rule, within 5e-5 relative for GGX α 0.01–1 and Phong / Blinn-Phong
#: up to exponent 1000, θv 0–89.9° — far below what the ambient term needs — at half the default's cost.
TABLE_NODES = 4


def albedo_table(model: BRDF) -> np.ndarray:
    """``(TABLE_SIZE, 3)`` float64 directional albedo at cosθv = linspace(0, 1) (a copy)."""
    return _table(json.dumps(model.to_spec(), sort_keys=True)).copy()


@lru_cache(maxsize=256)
def _table(spec: str) -> np.ndarray:
    model = from_spec(json.loads(spec))
    cos_v = np.maximum(np.linspace(0.0, 1.0, TABLE_SIZE), MIN_COS_V)
    return np.array([directional_albedo(model, math.acos(c), nodes=TABLE_NODES) for c in cos_v])
