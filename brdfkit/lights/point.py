"""The point light: an isotropic emitter of ``intensity`` W/sr at ``position`` (Mitsuba's ``point``)."""

from __future__ import annotations

from dataclasses import dataclass

from brdfkit.params import check_rgb, check_vec3

from brdfkit.colour import as_rgb

from .base import emission_entry, Key, Light, LocalLight, LocalSample, check_emission, register_light
from brdfkit.errors import quote

#: Distances to a point or spot light are clamped to at least this (world units): a light on the
#: surface would give I/0² = inf; 1e-4 keeps the image finite while leaving any real scene unchanged.
MIN_LIGHT_DISTANCE = 1e-4


def check_attenuation(name: str, value) -> tuple[float, float, float]:
    """The lecture's ``[a, b, c]`` of 1/(a + b·d + c·d²): non-negative, not all 0."""
    att = check_rgb(name, value, 0.0)
    if isinstance(value, (int, float)) or not any(a > 0 for a in att):
        raise ValueError(f"{name}: expected 3 non-negative numbers [constant, linear, quadratic], not all 0, "
                         f"got {quote(value)}")
    return att


ATTENUATION = Key("attenuation", check_attenuation, (0.0, 0.0, 1.0),
                  doc="the lecture's 1/(a + b·d + c·d²), used in the classic lighting form only")


def falloff(dist, attenuation, classic: bool):
    """What multiplies a point or spot light's intensity at distance ``dist`` (Dr.Jit or numpy):
    1/d² physically, the lecture's 1/(a + b·d + c·d²) in the classic form."""
    if classic:
        a, b, c = attenuation
        return 1.0 / (a + b * dist + c * dist * dist)
    return 1.0 / (dist * dist)


def toward(position, it, ctx):
    """(unit direction to ``position``, clamped distance, the position as a Point3f) at ``it.p``."""
    mi, dr = ctx.mi, ctx.dr
    pos = mi.Point3f(*position)
    d = pos - it.p
    dist = dr.norm(d)
    # A point exactly on the light has no direction to it; its normal is as good as any.
    l = dr.select(dist > 0, d / dr.select(dist > 0, dist, 1.0), mi.Vector3f(it.n))
    return l, dr.maximum(dist, MIN_LIGHT_DISTANCE), pos


@register_light
@dataclass(frozen=True)
class PointLight(Light):
    """Intensity ``intensity`` (W/sr, RGB) in every direction from ``position``."""

    position: tuple
    intensity: tuple
    attenuation: tuple = (0.0, 0.0, 1.0)

    kind = "point"
    role = "delta"
    KEYS = (Key("position", check_vec3), Key("intensity", check_emission, doc="W/sr"), ATTENUATION)

    def mitsuba(self, effects):
        return {"type": "point", "position": list(self.position),
                "intensity": emission_entry(self.intensity, effects)}

    def local(self, ctx):
        return _PointKernel(self, ctx)


class _PointKernel(LocalLight):
    def __init__(self, light: PointLight, ctx):
        self.light, self.ctx = light, ctx
        self.classic = ctx.effects.form == "classic"

    def samples(self, it, u2d, active):
        l, dist, pos = toward(self.light.position, it, self.ctx)
        E = self.ctx.mi.Color3f(*as_rgb(self.light.intensity)) * falloff(dist, self.light.attenuation, self.classic)
        return [LocalSample(l, E, pos)]
