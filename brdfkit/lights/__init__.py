"""Light types, one file each, registered in :data:`LIGHTS` (see :mod:`brdfkit.lights.base`).

Units are Mitsuba's (DESIGN.md principle 3): point/spot ``intensity`` in W/sr, directional
``irradiance`` in W/m², area and ambient ``radiance`` in W/(m²·sr).
"""

from .base import LIGHTS, MAX_EMISSION, Key, Light, LocalLight, LocalSample, register_light, unregister_light
from .point import PointLight  # noqa: I001 - registration order is the order messages list the types
from .directional import DirectionalLight
from .spot import SpotLight
from .area import AREA_SHAPES, AreaLight
from .ambient import AmbientLight

__all__ = ["LIGHTS", "Light", "Key", "LocalLight", "LocalSample", "register_light", "unregister_light",
           "PointLight", "DirectionalLight", "SpotLight", "AreaLight", "AmbientLight", "AREA_SHAPES",
           "MAX_EMISSION"]
