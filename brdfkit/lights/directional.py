"""The directional light: parallel light of ``irradiance`` W/m² travelling along ``direction`` (Mitsuba's ``directional``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfkit.params import MIN_VECTOR_LENGTH, check_vec3, show

from brdfkit.colour import as_rgb

from .base import emission_entry, Key, Light, LocalLight, LocalSample, check_emission, register_light

#: A vector whose length is within this of 1 is kept as written, so a dumped scene loads back bit for bit.
UNIT_TOL = 1e-15


def check_direction(name: str, value) -> tuple[float, float, float]:
    """A non-zero vector, normalised."""
    v = np.array(check_vec3(name, value))
    n = float(np.linalg.norm(v))
    if not n >= MIN_VECTOR_LENGTH:
        raise ValueError(f"{name}: expected a non-zero vector, got {show(value)}")
    return tuple(float(a) for a in (v if abs(n - 1.0) <= UNIT_TOL else v / n))


@register_light
@dataclass(frozen=True)
class DirectionalLight(Light):
    """Light from infinitely far away: ``direction`` is the way it travels (into the scene), unit."""

    direction: tuple
    irradiance: tuple

    kind = "directional"
    role = "delta"
    KEYS = (Key("direction", check_direction, doc="the way the light travels; normalised"),
            Key("irradiance", check_emission, doc="W/m² on a surface facing the light"))

    def mitsuba(self, effects):
        return {"type": "directional", "direction": list(self.direction),
                "irradiance": emission_entry(self.irradiance, effects)}

    def local(self, ctx):
        return _DirectionalKernel(self, ctx)


class _DirectionalKernel(LocalLight):
    def __init__(self, light: DirectionalLight, ctx):
        self.light, self.ctx = light, ctx

    def samples(self, it, u2d, active):
        mi = self.ctx.mi
        return [LocalSample(-mi.Vector3f(*self.light.direction), mi.Color3f(*as_rgb(self.light.irradiance)), None)]
