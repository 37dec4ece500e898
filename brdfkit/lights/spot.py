"""The spot light: Mitsuba 3's ``spot`` — full ``intensity`` inside ``beam_width``, falling linearly in
angle to 0 at ``cutoff_angle``, nothing outside (``tests/render/test_local.py`` checks the profile
against the emitter itself)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.params import MIN_VECTOR_LENGTH, check_scalar, check_vec3
from brdfkit.transform import look_at

from brdfkit.colour import as_rgb

from .base import emission_entry, Key, Light, LocalLight, LocalSample, check_emission, register_light
from .point import ATTENUATION, falloff, toward

#: A spot whose beam_width equals its cutoff_angle has no transition band; dividing by a band at
#: least this wide (radians) keeps the (unselected) falloff branch finite.
MIN_SPOT_TRANSITION = 1e-7
#: Mitsuba's default beam width, as a fraction of the cutoff angle.
BEAM_FRACTION = 0.75


def _cutoff(name, value):
    return check_scalar(name, value, 0.0, 180.0, lo_open=True, hi_open=True)


def _beam(name, value):
    return check_scalar(name, value, 0.0, 180.0, hi_open=True)


@register_light
@dataclass(frozen=True)
class SpotLight(Light):
    """``intensity`` W/sr on the axis from ``position`` toward ``target``; angles in degrees."""

    position: tuple
    target: tuple
    intensity: tuple
    cutoff_angle_deg: float = 20.0
    beam_width_deg: float | None = None
    attenuation: tuple = (0.0, 0.0, 1.0)

    kind = "spot"
    role = "delta"
    KEYS = (Key("position", check_vec3), Key("target", check_vec3), Key("intensity", check_emission, doc="W/sr"),
            Key("cutoff_angle", _cutoff, 20.0, attr="cutoff_angle_deg", doc="degrees, in (0, 180)"),
            Key("beam_width", _beam, None, attr="beam_width_deg", doc="degrees, in [0, cutoff_angle]; "
                "default 0.75·cutoff_angle (Mitsuba's)"),
            ATTENUATION)

    def derive(self):
        if np.linalg.norm(np.subtract(self.target, self.position)) < MIN_VECTOR_LENGTH:  # target at position: no axis
            raise ValueError(f"target: must differ from position, both are {list(self.position)}")
        if self.beam_width_deg is None:
            object.__setattr__(self, "beam_width_deg", BEAM_FRACTION * self.cutoff_angle_deg)
        elif self.beam_width_deg > self.cutoff_angle_deg:
            raise ValueError(f"beam_width: expected a number in [0, cutoff_angle = {self.cutoff_angle_deg:g}], "
                             f"got {self.beam_width_deg:g}")

    def to_world(self):
        """The spot's ``to_world``: +z along ``target − position`` (its roll is irrelevant)."""
        return look_at(self.position, self.target)

    def mitsuba(self, effects):
        return {"type": "spot", "to_world": self.to_world(), "intensity": emission_entry(self.intensity, effects),
                "cutoff_angle": float(self.cutoff_angle_deg), "beam_width": float(self.beam_width_deg)}

    def local(self, ctx):
        return _SpotKernel(self, ctx)


class _SpotKernel(LocalLight):
    def __init__(self, light: SpotLight, ctx):
        self.light, self.ctx = light, ctx
        self.classic = ctx.effects.form == "classic"
        self.cutoff = math.radians(light.cutoff_angle_deg)
        self.beam = min(math.radians(light.beam_width_deg), self.cutoff)
        self.cos_cutoff, self.cos_beam = math.cos(self.cutoff), math.cos(self.beam)
        self.to_light = ctx.mi.Transform4f(light.to_world().inverse().matrix)

    def profile(self, cos_theta):
        """Mitsuba's spot profile at the angle whose cosine (to the spot axis) is ``cos_theta``."""
        dr = self.ctx.dr
        transition = max(self.cutoff - self.beam, MIN_SPOT_TRANSITION)
        ramp = (self.cutoff - dr.acos(dr.clip(cos_theta, -1.0, 1.0))) * (1.0 / transition)
        inner = dr.select(cos_theta >= self.cos_beam, 1.0, ramp)
        return dr.select(cos_theta > self.cos_cutoff, inner, 0.0)

    def samples(self, it, u2d, active):
        dr = self.ctx.dr
        l, dist, pos = toward(self.light.position, it, self.ctx)
        E = self.ctx.mi.Color3f(*as_rgb(self.light.intensity)) * falloff(dist, self.light.attenuation, self.classic)
        # The cosine to the axis the way Mitsuba's emitter computes it (-l in the light's frame, z),
        # so both renderers round alike where acos is ill-conditioned (near the axis).
        E = E * self.profile(dr.normalize(self.to_light @ -l).z)
        return [LocalSample(l, E, pos)]
