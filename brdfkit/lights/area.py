"""The area light: a one-sided emitter of constant ``radiance`` on a rectangle or a sphere (Mitsuba's ``area``).

The local renderer samples it with Mitsuba's own emitter sampling (``sample_direction`` of the
emitter in the very ``mi.Scene`` both renderers render), ``area_samples`` stratified samples per
pixel sample, each with a shadow ray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfkit.params import check_choice, check_scalar, check_vec3
from brdfkit.transform import check_transform

from brdfkit.colour import as_rgb

from .base import emission_entry, Key, Light, LocalLight, LocalSample, check_emission, register_light

AREA_SHAPES = ("rectangle", "sphere")


def _shape(name, value):
    return check_choice(name, value, AREA_SHAPES)


def _radius(name, value):
    return check_scalar(name, value, 0.0, lo_open=True)


def _strata(n: int):
    """``n`` stratum corners of a near-square grid on [0, 1)², shape (n, 2), and the cell size."""
    nx = max(d for d in range(1, int(np.sqrt(n)) + 1) if n % d == 0)
    ny = n // nx
    i = np.arange(n)
    return np.stack([(i % nx) / nx, (i // nx) / ny], axis=1), (1.0 / nx, 1.0 / ny)


@register_light
@dataclass(frozen=True, eq=False)
class AreaLight(Light):
    """``radiance`` (W/(m²·sr)) from the front (+z) of the rectangle [-1, 1]² placed by ``to_world``,
    or outward from a sphere of ``center`` and ``radius``."""

    shape: str
    radiance: tuple
    to_world: np.ndarray | None = None
    center: tuple | None = None
    radius: float | None = None

    kind = "area"
    role = "area"
    KEYS = (Key("shape", _shape, doc="'rectangle' or 'sphere'"), Key("radiance", check_emission, doc="W/(m²·sr)"),
            Key("to_world", check_transform, None, form="transform", doc="rectangle only"),
            Key("center", check_vec3, None, doc="sphere only, default [0, 0, 0]"),
            Key("radius", _radius, None, doc="sphere only, default 1"))

    def derive(self):
        if self.shape == "rectangle":
            for key in ("center", "radius"):
                if getattr(self, key) is not None:
                    raise ValueError(f"{key}: only for shape = 'sphere'; place a rectangle with to_world")
            if self.to_world is None:
                object.__setattr__(self, "to_world", np.eye(4))
        else:
            if self.to_world is not None:
                raise ValueError("to_world: only for shape = 'rectangle'; place a sphere with center and radius")
            object.__setattr__(self, "center", self.center if self.center is not None else (0.0, 0.0, 0.0))
            object.__setattr__(self, "radius", self.radius if self.radius is not None else 1.0)

    def mitsuba(self, effects):
        if not effects.area_lights:
            return None
        from brdfkit.backend import mitsuba
        from brdfkit.brdf import Lambert
        from brdfkit.brdf.mitsuba_plugin import to_mitsuba

        mi = mitsuba()
        # The emitter's own surface reflects nothing, locally and in Mitsuba.
        entry = {"emitter": {"type": "area", "radiance": emission_entry(self.radiance, effects)},
                 "bsdf": to_mitsuba(Lambert(0.0))}
        if self.shape == "rectangle":
            return {"type": "rectangle", "to_world": mi.ScalarTransform4f(self.to_world.tolist()), **entry}
        return {"type": "sphere", "center": list(self.center), "radius": float(self.radius), **entry}

    def local(self, ctx):
        if not ctx.effects.area_lights:
            return None
        return _AreaKernel(self, ctx)


class _AreaKernel(LocalLight):
    """``area_samples`` stratified samples of the emitter, each jittered inside its cell by one of
    the pixel sample's 2-D numbers (an independent jitter per cell is what makes stratification pay)."""

    def __init__(self, light: AreaLight, ctx):
        self.ctx = ctx
        if ctx.emitter is None:
            raise RuntimeError(f"light {ctx.index}: the Mitsuba scene has no emitter for this area light")
        self.emitter = ctx.emitter
        self.corners, self.cell = _strata(ctx.effects.area_samples)
        self.samples_2d = self.count = len(self.corners)

    def samples(self, it, u2d, active):
        mi, dr = self.ctx.mi, self.ctx.dr
        cw, ch = self.cell
        weight = 1.0 / len(self.corners)
        out = []
        for (cx, cy), off in zip(self.corners.tolist(), u2d):  # Python floats: numpy scalars do not trace
            ds, w = self.emitter.sample_direction(it, mi.Point2f(cx + off.x * cw, cy + off.y * ch), active)
            out.append(LocalSample(ds.d, dr.select(ds.pdf > 0, w * weight, 0.0), ds.p))  # w = radiance / pdf
        return out
