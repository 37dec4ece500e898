"""What every light type is: its keys, its checks, its Mitsuba form and its local kernel.

A light type is one class (one file in :mod:`brdfkit.lights`) registered with
:func:`register_light`.  Everything about it lives there:

- ``kind`` — the scene file's ``type``; ``KEYS`` — its file keys, each with its check
  (:mod:`brdfkit.params`), default and the Python attribute it fills.  The scene loader, the
  TOML writer, the content hash and the Python constructor all read ``KEYS``, so a light built
  in Python is checked exactly as one read from a file;
- ``role`` — how the local renderer lights with it: ``"delta"`` (analytic incident light and a
  shadow ray: point, spot, directional), ``"area"`` (samples of Mitsuba's own emitter) or
  ``"ambient"`` (a constant environment);
- :meth:`Light.mitsuba` — its ``mi.load_dict`` entry (an emitter, or an emitting shape);
- :meth:`Light.local` — a :class:`LocalLight`, the Dr.Jit kernel the local renderer calls.

Adding a light type: a new file here with one class, its import in ``lights/__init__.py``, and
its row in ``docs/scene-format.md`` (``tests/test_extension.py`` registers one from a test).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

from brdfkit.colour import Spectrum, as_rgb, plain
from brdfkit.params import REQUIRED, Key
from brdfkit.spectra import check_colour

#: Largest intensity, irradiance or radiance accepted (W/sr, W/m², W/(m²·sr)).  A render stores its
#: radiance and the variance of its pixel means in float32 (largest 3.4e38); the variance scales as
#: (emission/d²)², so 1e15 keeps both finite for every surface at least 1e-2 world units from a
#: light.  Closer than that a bright light's variance can still overflow: the renders then refuse
#: the result by name instead of storing inf.  Moments are accumulated scaled by the brightest light
#: (:func:`brdfkit.render.moments.emission_scale`), so x² never overflows the film itself.
MAX_EMISSION = 1e15


def check_emission(name: str, value):
    """An emitted quantity: 3 non-negative numbers (one for grey), at most :data:`MAX_EMISSION`, or an
    emission spectrum (:mod:`brdfkit.spectra`: blackbody, illuminant, spectrum table or file)."""
    if not isinstance(value, (dict, Spectrum)):
        return check_colour(name, value, 0.0, MAX_EMISSION, kind="emission")
    value = check_colour(name, value, 0.0, kind="emission")  # a shape, scaled to its luminance
    if max(as_rgb(value)) > MAX_EMISSION:
        raise ValueError(f"{name}.scale: the spectrum's RGB reaches {max(as_rgb(value)):.3g}; expected at most "
                         f"{MAX_EMISSION:g}")
    return value


def emission_entry(value, effects) -> dict:
    """An emitted quantity as Mitsuba takes it: RGB (Mitsuba upsamples it with its D65 illuminant in a
    spectral variant), or a spectrum through Mitsuba's ``irregular`` spectrum when rendering spectrally."""
    if isinstance(value, Spectrum) and getattr(effects, "spectral", False):
        return {"type": "irregular", "wavelengths": ", ".join(f"{w:.6g}" for w in value.wavelengths),
                "values": ", ".join(f"{v:.9g}" for v in value.values)}
    return {"type": "rgb", "value": list(as_rgb(value))}


@dataclass(frozen=True)
class LocalSample:
    """One light sample at a shading point: unit world direction ``l`` toward the light, what
    multiplies f·cosθ (``E``, RGB), and the point a shadow ray must reach (None: a ray to infinity)."""

    l: Any
    E: Any
    target: Any = None


class LocalLight:
    """A light as the local renderer's kernels see it (Dr.Jit; one per light and render).

    ``samples_2d`` is how many 2-D uniform numbers the light wants per pixel sample (stratified
    area-light samples); :meth:`samples` returns its ``count`` :class:`LocalSample` s at
    interactions ``it`` (``it.p``, ``it.n`` set), given those numbers.  ``ambient`` is the
    constant radiance of an ambient light (RGB tuple, with ``count = 0``), else None.
    """

    samples_2d: int = 0
    count: int = 1
    ambient: tuple[float, float, float] | None = None

    def samples(self, it, u2d: list, active) -> list[LocalSample]:
        return []


class Light:
    """Base of every light type (each one a frozen dataclass whose fields are its ``KEYS``)."""

    kind: ClassVar[str] = ""
    role: ClassVar[str] = "delta"
    KEYS: ClassVar[tuple[Key, ...]] = ()

    def __post_init__(self):
        # One validation path: the file loader and the Python constructor both come through here.
        for key in self.KEYS:
            value = getattr(self, key.attribute)
            if value is None and key.default is None:
                continue  # derived below
            object.__setattr__(self, key.attribute, key.check(key.name, value))
        self.derive()

    def derive(self) -> None:
        """Fill derived defaults and check keys against each other (``ValueError`` naming the key)."""

    # --- the forms a light takes -------------------------------------------------------------
    def table(self) -> dict[str, Any]:
        """The light as its scene-file table (file key → plain value); None values are left out."""
        out = {"type": self.kind}
        for key in self.KEYS:
            value = getattr(self, key.attribute)
            if value is not None:
                out[key.name] = plain(value) if isinstance(value, Spectrum) else value
        return out

    def emission(self) -> float:
        """The light's largest emitted quantity (W/sr, W/m² or W/(m²·sr)): the largest value of its
        keys checked as emission (:func:`check_emission`); the moment render scales by it."""
        values = [max(as_rgb(getattr(self, k.attribute))) for k in self.KEYS if k.check is check_emission]
        return float(max(values, default=0.0))

    def mitsuba(self, effects) -> dict | None:
        """The ``mi.load_dict`` entry of this light, or None where ``effects`` leave it out."""
        raise NotImplementedError

    def local(self, ctx) -> LocalLight | None:
        """The local renderer's kernel for this light (``ctx``: :class:`brdfkit.render.local.LightContext`),
        or None where ``ctx.effects`` leave it out."""
        raise NotImplementedError

    def with_(self, **changes) -> "Light":
        return dataclasses.replace(self, **changes)


#: ``type`` name → light class: the one registry every stage reads.
LIGHTS: dict[str, type[Light]] = {}


def register_light(cls: type[Light]) -> type[Light]:
    """Class decorator: make ``cls`` known under ``cls.kind`` (scene files, dumps, both renderers)."""
    if not cls.kind:
        raise ValueError(f"{cls.__name__}: a light type needs a kind")
    LIGHTS[cls.kind] = cls
    return cls


def unregister_light(kind: str) -> None:
    """Forget a light type (tests that register a temporary one)."""
    LIGHTS.pop(kind, None)
