"""Lambert's perfectly diffuse reflector: f = albedo / π."""

from __future__ import annotations

import math

from ..colour import plain
from ..spectra import check_colour
from .base import BRDF
from .hemisphere import square_to_cosine_hemisphere


class Lambert(BRDF):
    """f(l, v) = albedo/π for l and v above the horizon; cosine-weighted sampling.

    ``albedo`` is the directional albedo (fraction of incident power reflected), in [0, 1]: RGB, or a
    reflectance spectrum (:mod:`brdfkit.spectra`).
    """

    model = "lambert"
    lobes = ("diffuse",)

    def __init__(self, albedo=0.5):
        self.albedo = check_colour("albedo", albedo, 0.0, 1.0)

    def params(self):
        return {"albedo": plain(self.albedo)}

    def _eval(self, ops, l, v):
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        return ops.where_rgb(up, ops.color(self.albedo) * (1.0 / math.pi), 0.0)

    def _pdf(self, ops, l, v):
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        return ops.where(up, ops.z(l) * (1.0 / math.pi), 0.0)

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        return square_to_cosine_hemisphere(ops, u1, u2)
