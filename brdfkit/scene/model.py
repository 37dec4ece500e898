"""The validated scene objects both renderers read.

A scene file (TOML, :mod:`brdfkit.scene.load`) becomes a :class:`Scene`.
Names and units follow Mitsuba: point/spot ``intensity`` in W/sr,
directional ``irradiance`` in W/m², area and ambient ``radiance`` in
W/(m²·sr); angles at the user's edge are degrees (``_deg`` inside Python
names, Mitsuba's key names in files).  Colours are linear RGB triples.
Positions are world-space points; ``to_world`` is a 4×4 matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

import numpy as np

from brdfkit.brdf import BRDF

Vec3 = tuple[float, float, float]
RGB = tuple[float, float, float]


@dataclass
class Camera:
    """Perspective (``fov_deg`` along the image's x axis, as Mitsuba's default) or orthographic
    (``scale``: half the width of the view in world units) camera at ``origin`` looking at ``target``."""

    kind: str = "perspective"  # "perspective" | "orthographic"
    origin: Vec3 = (0.0, 0.0, 4.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_deg: float = 40.0
    scale: float = 1.0
    width: int = 256
    height: int = 256


@dataclass
class Shape:
    """One shape with one material.

    ``kind`` and its ``params``:
      - ``sphere``: ``center`` (Vec3), ``radius`` — shaded analytically;
      - ``rectangle``: the square [-1, 1]² in z = 0, normal +z, placed by ``to_world``;
      - ``cube``: the cube [-1, 1]³, placed by ``to_world``;
      - ``mesh``: ``filename`` (OBJ or PLY, resolved relative to the scene file);
      - ``icosphere``: ``subdivisions`` (int ≥ 0), unit radius;
      - ``torus``: ``major_radius``, ``minor_radius``, ``segments`` (major, minor ints).
    """

    kind: str
    material: BRDF
    params: dict = field(default_factory=dict)
    to_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = ""


@dataclass
class PointLight:
    position: Vec3
    intensity: RGB  # W/sr
    #: classic attenuation 1/(a + b·d + c·d²), used only when rendering in "classic" mode
    attenuation: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass
class DirectionalLight:
    direction: Vec3  # the direction light travels (Mitsuba's convention), unit
    irradiance: RGB  # W/m² on a surface facing the light


@dataclass
class SpotLight:
    """Mitsuba's ``spot``: full intensity inside ``beam_width``, smooth falloff to 0 at ``cutoff_angle``."""

    position: Vec3
    target: Vec3
    intensity: RGB  # W/sr on the axis
    cutoff_angle_deg: float = 20.0
    beam_width_deg: float = 15.0
    attenuation: tuple[float, float, float] = (0.0, 0.0, 1.0)


@dataclass
class AreaLight:
    """A one-sided emitter of constant ``radiance`` on a ``rectangle`` or ``sphere`` shape."""

    shape: str  # "rectangle" | "sphere"
    radiance: RGB  # W/(m²·sr)
    params: dict = field(default_factory=dict)  # sphere: center, radius
    to_world: np.ndarray = field(default_factory=lambda: np.eye(4))


@dataclass
class AmbientLight:
    """Constant radiance from every direction: Mitsuba's ``constant`` emitter, the classic ``ka·Ia`` locally."""

    radiance: RGB  # W/(m²·sr)


Light = Union[PointLight, DirectionalLight, SpotLight, AreaLight, AmbientLight]


@dataclass
class Scene:
    name: str
    camera: Camera
    shapes: list[Shape]
    lights: list[Light]
    description: str = ""
    #: where the scene came from (a file path or "builtin:NAME"), for error messages
    source: str = ""
