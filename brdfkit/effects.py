"""The switches both renderers read (DESIGN.md principle 4: every effect is a switch).

One :class:`Effects` value describes what a render simulates.  The local
renderer honours every field; the Mitsuba scene builder
(:mod:`brdfkit.render.mitsuba_scene`) honours those that have a meaning in a
path tracer (``ambient``, ``area_lights``, ``specular``) and refuses the one
it cannot simulate (``shadows=False``) with a clear error, so a comparison
never pairs two renders that silently simulate different things.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from brdfkit.brdf import BRDF, from_spec
from brdfkit.errors import UserError, did_you_mean, quote
from brdfkit.npr import DEFAULT_CREASE_ANGLE_DEG, Gooch
from brdfkit.params import Key, check_bool, check_choice, check_int, check_scalar, show

SHADING_MODES = ("flat", "gouraud", "phong")
LIGHTING_FORMS = ("physical", "classic", "gooch")
#: How a mesh's vertex values (Gouraud colours, Phong normals) are interpolated across a triangle.
INTERPOLATIONS = ("perspective", "affine")
#: The lighting forms a global-illumination reference can be compared with (the others are NPR).
GI_FORMS = ("physical", "classic")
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
    - ``form``: ``"physical"`` (inverse-square falloff, ambient = radiance × directional albedo),
      ``"classic"`` (the lecture's attenuation ``1/(a + b·d + c·d²)``, ambient ``ka·Ia``) or
      ``"gooch"`` (the cool-to-warm tone of :mod:`brdfkit.npr`, colours from ``gooch``; no shadows,
      no ambient, no area lights; no GI counterpart).  Local renderer only.
    - ``interpolation``: ``"perspective"`` (a ray tracer's: barycentrics of the hit point on the
      triangle, perspective-correct by construction) or ``"affine"`` (barycentrics in screen space,
      what a rasterizer without perspective correction computes: "colours swim").  It applies to
      what is interpolated — Gouraud's vertex colours, Phong shading's vertex normals.  Local only.
    - ``lines``: draw silhouette, crease and border edges of meshes over the image (:mod:`brdfkit.npr`),
      creases where faces meet at ``crease_angle_deg`` or more.  Local only; no GI counterpart.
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
    interpolation: str = "perspective"
    lines: bool = False
    crease_angle_deg: float = DEFAULT_CREASE_ANGLE_DEG
    gooch: Gooch = field(default_factory=Gooch)

    def __post_init__(self):
        try:
            check_choice("effects.shading", self.shading, SHADING_MODES)
            check_choice("effects.form", self.form, LIGHTING_FORMS)
            check_choice("effects.interpolation", self.interpolation, INTERPOLATIONS)
            for name in ("shadows", "ambient", "specular", "area_lights", "spectral", "lines"):
                check_bool(f"effects.{name}", getattr(self, name))
            check_int("effects.area_samples", self.area_samples, 1, MAX_AREA_SAMPLES)
            _crease_angle("effects.crease_angle_deg", self.crease_angle_deg)
            if not isinstance(self.gooch, Gooch):
                raise ValueError(f"effects.gooch: expected a brdfkit.npr.Gooch, got {show(self.gooch)}")
        except ValueError as err:
            raise UserError(str(err)) from None

    @property
    def gi_counterpart(self) -> bool:
        """Whether a global-illumination reference is what this render approximates.  Gooch's tone
        and the line overlay are non-photorealistic: nothing in light transport corresponds to
        them, so reports show such renders without metrics against GI and say so."""
        return self.form in GI_FORMS and not self.lines

    def with_(self, **changes) -> "Effects":
        """A copy with some switches changed (validated again)."""
        return replace(self, **changes)

    def material(self, model: BRDF) -> BRDF:
        """The model as a render with these switches simulates it: its diffuse part where ``specular``
        is off.  Both renderers take a shape's material through here, once."""
        return model if self.specular else diffuse_part(model)


def _crease_angle(name, value):
    return check_scalar(name, value, 0.0, 180.0, lo_open=True, hi_open=True)


def _gooch_table(name, value) -> dict:
    """The ``gooch`` table of a ``[local]`` section: any of Gooch's keys, each checked."""
    if not isinstance(value, dict):
        raise ValueError(f"{name}: expected a table {{ cool = [..], warm = [..], cool_mix = .., warm_mix = .. }}, "
                         f"got {show(value)}")
    keys = {k.name: k for k in Gooch.KEYS}
    out = {}
    for k, v in value.items():
        if k not in keys:
            raise ValueError(f"{name}.{k}: unknown key; allowed: {', '.join(keys)}{did_you_mean(k, keys)}")
        out[k] = keys[k].check(f"{name}.{k}", v)
    return out


#: The keys of a scene file's ``[local]`` table: how the local renderer draws the scene by default
#: (command-line options override them; the reference ignores them).  File key → Effects field.
LOCAL_KEYS = (
    Key("form", lambda n, v: check_choice(n, v, LIGHTING_FORMS), "physical",
        doc="lighting form: physical, classic (ka·Ia, attenuation) or gooch (NPR)"),
    Key("shading", lambda n, v: check_choice(n, v, SHADING_MODES), "phong", doc="flat, gouraud or phong"),
    Key("interpolation", lambda n, v: check_choice(n, v, INTERPOLATIONS), "perspective",
        doc="perspective (correct) or affine (screen space)"),
    Key("lines", check_bool, False, doc="silhouette, crease and border lines over meshes"),
    Key("crease_angle", _crease_angle, DEFAULT_CREASE_ANGLE_DEG, attr="crease_angle_deg",
        doc="degrees; with lines = true"),
    Key("gooch", _gooch_table, {}, doc="cool, warm, cool_mix, warm_mix; with form = 'gooch'"),
)


def check_local(name: str, table) -> dict[str, Any]:
    """A scene's ``[local]`` table, checked and canonical (only the keys it gives); ``ValueError``
    naming ``name.key`` otherwise."""
    if not isinstance(table, dict):
        raise ValueError(f"{name}: expected a table of {', '.join(k.name for k in LOCAL_KEYS)}, got {show(table)}")
    keys = {k.name: k for k in LOCAL_KEYS}
    out = {}
    for k, v in table.items():
        if k not in keys:
            raise ValueError(f"{name}.{k}: unknown key; allowed: {', '.join(keys)}{did_you_mean(k, keys)}")
        out[k] = keys[k].check(f"{name}.{k}", v)
    if "gooch" in out and out.get("form") != "gooch":
        raise ValueError(f"{name}.gooch: only with form = 'gooch' (form is {quote(out.get('form', 'physical'))})")
    if "crease_angle" in out and not out.get("lines", False):
        raise ValueError(f"{name}.crease_angle: only with lines = true")
    return out


def local_effects(table: dict[str, Any]) -> dict[str, Any]:
    """The :class:`Effects` keyword arguments of a checked ``[local]`` table (:func:`check_local`)."""
    out: dict[str, Any] = {}
    for key in LOCAL_KEYS:
        if key.name in table:
            out[key.attribute] = Gooch(**table["gooch"]) if key.name == "gooch" else table[key.name]
    return out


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
            raise TypeError(f"{type(model).__name__}.diffuse_part() returned {quote(part)}, not a BRDF")
        return part
    spec = model.to_spec()
    if "ks" in spec:
        return from_spec({**spec, "ks": 0.0}, where="effects.specular=false")
    raise UserError(f"effects.specular=false: model {quote(model.model)} has no diffuse-only form "
                    "(it has no ks parameter and defines no diffuse_part())")
