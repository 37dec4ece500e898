"""Light types, one file each, registered in :data:`LIGHTS` (see :mod:`brdfkit.lights.base`).

Units are Mitsuba's (DESIGN.md principle 3): point/spot ``intensity`` in W/sr, directional
``irradiance`` in W/m², area and ambient ``radiance`` in W/(m²·sr).
"""

from .ambient import AmbientLight
from .area import AREA_SHAPES, AreaLight
from .base import LIGHTS, MAX_EMISSION, Key, Light, LocalLight, LocalSample, register_light, unregister_light
from .directional import DirectionalLight
from .point import PointLight
from .spot import SpotLight

__all__ = ["LIGHTS", "Light", "Key", "LocalLight", "LocalSample", "register_light", "unregister_light",
           "PointLight", "DirectionalLight", "SpotLight", "AreaLight", "AmbientLight", "AREA_SHAPES",
           "MAX_EMISSION"]
