"""Incident light from point, spot and directional lights, evaluated analytically (Dr.Jit).

Each function takes a shading point ``p`` (``mi.Point3f``) and returns the unit
direction ``l`` toward the light, the incident quantity ``E`` that multiplies
f·cosθ (RGB: intensity/d² for point and spot lights, irradiance for a
directional light) and the point the shadow ray must reach (``None`` for a
light at infinity).  Units are Mitsuba's (DESIGN.md principle 3):
intensity in W/sr, irradiance in W/m².

The spot falloff is Mitsuba 3's ``spot`` emitter: 1 inside ``beam_width``,
falling *linearly in angle* to 0 at ``cutoff_angle``
(``tests/render/test_local.py`` checks it against the emitter itself).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.errors import UserError
from brdfkit.scene.model import DirectionalLight, PointLight, SpotLight

#: Distances to a point or spot light are clamped to at least this (world units): a light on the
#: surface would give I/0² = inf; 1e-4 keeps the image finite while leaving any real scene unchanged.
MIN_LIGHT_DISTANCE = 1e-4
#: A spot whose beam_width equals its cutoff_angle has no transition band; dividing by a band at
#: least this wide (radians) keeps the (unselected) falloff branch finite.
MIN_SPOT_TRANSITION = 1e-7


@dataclass(frozen=True)
class DeltaLight:
    """One point, spot or directional light in the form the kernels need (plain Python values)."""

    kind: str  # "point" | "spot" | "directional"
    color: tuple[float, float, float]  # intensity (W/sr) or irradiance (W/m²)
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # spot: unit axis; directional: travel direction
    cos_cutoff: float = -1.0
    cos_beam: float = -1.0
    cutoff: float = math.pi
    beam: float = math.pi
    attenuation: tuple[float, float, float] = (0.0, 0.0, 1.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)  # spot: the point it aims at


def _unit(v) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(a)
    if not n > 0:
        raise ValueError(f"expected a non-zero direction, got {list(v)!r}")
    return tuple(float(x) for x in a / n)


def _attenuation(light) -> tuple[float, float, float]:
    att = tuple(float(x) for x in light.attenuation)
    if len(att) != 3 or min(att) < 0 or not sum(att) > 0 or not all(map(math.isfinite, att)):
        raise UserError(f"attenuation: expected 3 non-negative numbers [a, b, c], not all 0, "
                        f"got {list(light.attenuation)!r}")
    return att


def delta_light(light) -> DeltaLight:
    """The kernel form of a brdfkit point, spot or directional light."""
    if isinstance(light, PointLight):
        return DeltaLight("point", tuple(map(float, light.intensity)), tuple(map(float, light.position)),
                          attenuation=_attenuation(light))
    if isinstance(light, SpotLight):
        cutoff, beam = math.radians(light.cutoff_angle_deg), math.radians(light.beam_width_deg)
        beam = min(beam, cutoff)  # Mitsuba clamps a beam wider than the cutoff the same way
        axis = _unit(np.asarray(light.target, float) - np.asarray(light.position, float))
        return DeltaLight("spot", tuple(map(float, light.intensity)), tuple(map(float, light.position)), axis,
                          cos_cutoff=math.cos(cutoff), cos_beam=math.cos(beam), cutoff=cutoff, beam=beam,
                          attenuation=_attenuation(light), target=tuple(map(float, light.target)))
    if isinstance(light, DirectionalLight):
        return DeltaLight("directional", tuple(map(float, light.irradiance)), axis=_unit(light.direction))
    raise TypeError(f"not a point, spot or directional light: {light!r}")


def _look_at(dl: DeltaLight):
    """The spot's ``to_world`` as :mod:`brdfkit.render.mitsuba_scene` gives it to Mitsuba."""
    from .mitsuba_scene import spot_to_world

    return spot_to_world(dl.position, dl.target)


def spot_falloff(dl: DeltaLight, cos_theta, dr):
    """Mitsuba's spot profile at the angle whose cosine (to the spot axis) is ``cos_theta``."""
    transition = max(dl.cutoff - dl.beam, MIN_SPOT_TRANSITION)
    ramp = (dl.cutoff - dr.acos(dr.clip(cos_theta, -1.0, 1.0))) * (1.0 / transition)
    inner = dr.select(cos_theta >= dl.cos_beam, 1.0, ramp)
    return dr.select(cos_theta > dl.cos_cutoff, inner, 0.0)


def incident(dl: DeltaLight, p, n, *, classic: bool, mi, dr):
    """``(l, E, target)`` at points ``p`` with normals ``n`` (``n`` only picks ``l`` when p sits on the light).

    ``classic`` replaces 1/d² by the lecture's 1/(a + b·d + c·d²) for point and spot lights.
    """
    color = mi.Color3f(*dl.color)
    if dl.kind == "directional":
        l = -mi.Vector3f(*dl.axis)
        return l, color, None
    pos = mi.Point3f(*dl.position)
    d = pos - p
    dist = dr.norm(d)
    # A point exactly on the light has no direction to it; its normal is as good as any.
    l = dr.select(dist > 0, d / dr.select(dist > 0, dist, 1.0), mi.Vector3f(n))
    dist_c = dr.maximum(dist, MIN_LIGHT_DISTANCE)
    if classic:
        a, b, c = dl.attenuation
        E = color / (a + b * dist_c + c * dist_c * dist_c)
    else:
        E = color / (dist_c * dist_c)
    if dl.kind == "spot":
        # The cosine to the axis the way Mitsuba's emitter computes it (-l in the light's frame, z),
        # so both renderers round alike where acos is ill-conditioned (near the axis).
        to_light = mi.Transform4f(_look_at(dl).inverse().matrix)
        E = E * spot_falloff(dl, dr.normalize(to_light @ -l).z, dr)
    return l, E, pos
