"""The switches both renderers read (DESIGN.md principle 4: every effect is a switch).

One :class:`Effects` value describes what a render simulates.  The local
renderer honours every field; the Mitsuba scene builder
(:mod:`brdfkit.render.mitsuba_scene`) honours those that have a meaning in a
path tracer (``ambient``, ``area_lights``, ``specular``) and refuses the one
it cannot simulate (``shadows=False``) with a clear error, so a comparison
never pairs two renders that silently simulate different things.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from brdfkit.brdf import BRDF, from_spec
from brdfkit.errors import UserError
from brdfkit.params import check_bool, check_choice, check_int

SHADING_MODES = ("flat", "gouraud", "phong")
LIGHTING_FORMS = ("physical", "classic")
#: More than this many area-light samples per pixel sample buys nothing a higher spp would not.
MAX_AREA_SAMPLES = 4096


@dataclass(frozen=True)
class Effects:
    """What a render simulates.

    - ``shading``: ``"flat"`` (face normal, lighting once per face), ``"gouraud"`` (lighting at
      the vertices, interpolated) or ``"phong"`` (interpolated normal, lighting per pixel).
      Spheres are always shaded analytically, per pixel.  Local renderer only.
    - ``shadows``: trace shadow rays toward each light.
    - ``ambient``: include ambient lights (a ``constant`` emitter in Mitsuba).
    - ``specular``: keep the glossy lobe of each material (``False``: its diffuse part only).
    - ``area_lights``: include area lights.
    - ``area_samples``: stratified light samples per area light per pixel sample (local only;
      Mitsuba's path tracer samples area lights its own way).
    - ``form``: ``"physical"`` (inverse-square falloff, ambient = radiance × directional albedo)
      or ``"classic"`` (the lecture's attenuation ``1/(a + b·d + c·d²)``, ambient ``ka·Ia``).
      Local renderer only.
    - ``spectral``: transport light per wavelength (Mitsuba's spectral variant; spectra where the
      scene gives them, RGB upsampled as Mitsuba does) instead of in RGB.  Mitsuba only: the local
      renderer is RGB, so "what RGB costs" is part of its measured gap.
    """

    shading: str = "phong"
    shadows: bool = True
    ambient: bool = True
    specular: bool = True
    area_lights: bool = True
    area_samples: int = 16
    form: str = "physical"
    spectral: bool = False

    def __post_init__(self):
        try:
            check_choice("effects.shading", self.shading, SHADING_MODES)
            check_choice("effects.form", self.form, LIGHTING_FORMS)
            for name in ("shadows", "ambient", "specular", "area_lights", "spectral"):
                check_bool(f"effects.{name}", getattr(self, name))
            check_int("effects.area_samples", self.area_samples, 1, MAX_AREA_SAMPLES)
        except ValueError as err:
            raise UserError(str(err)) from None

    def with_(self, **changes) -> "Effects":
        """A copy with some switches changed (validated again)."""
        return replace(self, **changes)

    def material(self, model: BRDF) -> BRDF:
        """The model as a render with these switches simulates it: its diffuse part where ``specular``
        is off.  Both renderers take a shape's material through here, once."""
        return model if self.specular else diffuse_part(model)


def diffuse_part(model: BRDF) -> BRDF:
    """The model without its glossy lobe, for ``specular=False``.

    A model with only a diffuse lobe is returned as is; a model that defines
    ``diffuse_part()`` gives its own answer; a model whose glossy lobe is weighted by a ``ks``
    parameter (Phong, Blinn-Phong) is rebuilt with ``ks = 0``.  Otherwise the switch cannot be
    honoured and a :class:`UserError` names the model.
    """
    if "glossy" not in model.lobes:
        return model
    method = getattr(model, "diffuse_part", None)
    if method is not None:
        part = method()
        if not isinstance(part, BRDF):
            raise TypeError(f"{type(model).__name__}.diffuse_part() returned {part!r}, not a BRDF")
        return part
    spec = model.to_spec()
    if "ks" in spec:
        return from_spec({**spec, "ks": 0.0}, where="effects.specular=false")
    raise UserError(f"effects.specular=false: model {model.model!r} has no diffuse-only form "
                    "(it has no ks parameter and defines no diffuse_part())")
