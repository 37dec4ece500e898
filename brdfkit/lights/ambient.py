"""The ambient light: the same ``radiance`` from every direction (Mitsuba's ``constant`` environment).

Locally it is the lecture's ambient term: radiance × the material's directional albedo (the
physical form, no occlusion) or ka·Ia (the classic form); a camera ray that misses everything
sees it as the background, as in the path tracer.
"""

from __future__ import annotations

from dataclasses import dataclass

from brdfkit.colour import as_rgb

from .base import emission_entry, Key, Light, LocalLight, check_emission, register_light


@register_light
@dataclass(frozen=True)
class AmbientLight(Light):
    """Constant ``radiance`` (W/(m²·sr)) from every direction.  At most one per scene."""

    radiance: tuple

    kind = "ambient"
    role = "ambient"
    KEYS = (Key("radiance", check_emission, doc="W/(m²·sr)"),)

    def mitsuba(self, effects):
        if not effects.ambient:
            return None
        return {"type": "constant", "radiance": emission_entry(self.radiance, effects)}

    def local(self, ctx):
        if not ctx.effects.ambient:
            return None
        kernel = LocalLight()
        kernel.count = 0
        kernel.ambient = as_rgb(self.radiance)
        return kernel
