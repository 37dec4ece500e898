"""The validated scene objects both renderers read.

A scene file (TOML, :mod:`brdfkit.scene.load`) becomes a :class:`Scene`; so does a scene built in
Python, through the same checks (each object validates itself on construction, with the key
names of the file format).  Names and units follow Mitsuba: point/spot ``intensity`` in W/sr,
directional ``irradiance`` in W/m², area and ambient ``radiance`` in W/(m²·sr); angles at the
user's edge are degrees (``_deg`` inside Python names, Mitsuba's key names in files).  Colours
are linear RGB triples.  Positions are world-space points; ``to_world`` is a 4×4 matrix.

Light types live in :mod:`brdfkit.lights` (one file each), shape types in
:mod:`brdfkit.scene.shapes` (one registry entry each).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brdfkit.brdf import BRDF
from brdfkit.lights import AmbientLight, AreaLight, DirectionalLight, Light, PointLight, SpotLight
from brdfkit.params import MIN_VECTOR_LENGTH, Key, check_choice, check_int, check_scalar, check_string, check_vec3, show
from brdfkit.transform import check_transform, is_identity

from .shapes import SHAPES, check_params

Vec3 = tuple[float, float, float]
RGB = tuple[float, float, float]

CAMERA_TYPES = ("perspective", "orthographic")
#: Largest image side: keeps a typo (e.g. 25600) from allocating gigabytes.
MAX_RESOLUTION = 16384
#: Camera ``up`` within this sine of the view direction gives no usable image orientation.
MIN_UP_SINE = 1e-6
#: The field of view a perspective camera gets when the file gives none (degrees, along x).
DEFAULT_FOV_DEG = 40.0
#: Half the view's width an orthographic camera gets when the file gives none (world units).
DEFAULT_ORTHO_SCALE = 1.0


def _fov(name, value):
    return check_scalar(name, value, 0.0, 180.0, lo_open=True, hi_open=True)


def _positive(name, value):
    return check_scalar(name, value, 0.0, lo_open=True)


def _side(name, value):
    return check_int(name, value, 1, MAX_RESOLUTION)


@dataclass
class Camera:
    """Perspective (``fov_deg`` along the image's x axis, as Mitsuba's default) or orthographic
    (``scale``: half the width of the view in world units) camera at ``origin`` looking at ``target``.

    Checked on construction (fields set later are not re-checked).
    """

    kind: str = "perspective"  # "perspective" | "orthographic"
    origin: Vec3 = (0.0, 0.0, 4.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_deg: float | None = None
    scale: float | None = None
    width: int = 256
    height: int = 256

    KEYS = (Key("type", lambda n, v: check_choice(n, v, CAMERA_TYPES), "perspective", attr="kind"),
            Key("origin", check_vec3, (0.0, 0.0, 4.0)), Key("target", check_vec3, (0.0, 0.0, 0.0)),
            Key("up", check_vec3, (0.0, 1.0, 0.0)),
            Key("fov", _fov, None, attr="fov_deg", doc="degrees along x; perspective only"),
            Key("scale", _positive, None, doc="half the view's width; orthographic only"),
            Key("width", _side, 256), Key("height", _side, 256))

    def __post_init__(self):
        for key in self.KEYS:
            value = getattr(self, key.attribute)
            if value is not None:
                setattr(self, key.attribute, key.check(key.name, value))
        if self.kind == "perspective":
            if self.scale is not None:
                raise ValueError("scale: only for type = 'orthographic'; a perspective camera uses fov")
            self.fov_deg = DEFAULT_FOV_DEG if self.fov_deg is None else self.fov_deg
        else:
            if self.fov_deg is not None:
                raise ValueError("fov: only for type = 'perspective'; an orthographic camera uses scale")
            self.scale = DEFAULT_ORTHO_SCALE if self.scale is None else self.scale
        view = np.subtract(self.target, self.origin)
        if np.linalg.norm(view) < MIN_VECTOR_LENGTH:
            raise ValueError(f"target: must differ from origin, both are {list(self.origin)}")
        view = view / np.linalg.norm(view)
        up = np.asarray(self.up, dtype=np.float64)
        if np.linalg.norm(up) < MIN_VECTOR_LENGTH or np.linalg.norm(np.cross(view, up)) < MIN_UP_SINE * np.linalg.norm(up):
            raise ValueError(f"up: must be non-zero and not parallel to the view direction "
                             f"{[round(float(a), 6) for a in view]}, got {list(self.up)}")


@dataclass
class Shape:
    """One shape with one material.

    ``kind`` names a shape type of :data:`brdfkit.scene.shapes.SHAPES` (``sphere``,
    ``rectangle``, ``cube``, ``mesh``, ``icosphere``, ``torus``) and ``params`` holds its keys
    (checked, defaults filled in); ``to_world`` places every kind but the sphere.

    ``material`` is what the local renderer draws; ``truth`` what the path tracer renders for it (the
    physically based model the material stands in for), None where that is the material itself.
    :attr:`reference_material` is the one every path-traced render reads.
    """

    kind: str
    material: BRDF
    params: dict = field(default_factory=dict)
    to_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = ""
    truth: BRDF | None = None

    @property
    def reference_material(self) -> BRDF:
        """What the path tracer renders for this shape: its truth, or its material where it names none."""
        return self.material if self.truth is None else self.truth

    def __post_init__(self):
        self.kind = check_choice("type", self.kind, tuple(SHAPES))
        if not isinstance(self.material, BRDF):
            raise ValueError(f"material: expected a brdfkit BRDF, got {show(self.material)}")
        if self.truth is not None and not isinstance(self.truth, BRDF):
            raise ValueError(f"truth: expected a brdfkit BRDF (or None: the material itself), got {show(self.truth)}")
        if not isinstance(self.params, dict):
            raise ValueError(f"params: expected a table of the {self.kind}'s keys, got {show(self.params)}")
        self.params = check_params(self.kind, self.params)
        self.to_world = check_transform("to_world", np.eye(4) if self.to_world is None else self.to_world)
        if not SHAPES[self.kind].transformable and not is_identity(self.to_world):
            raise ValueError(f"to_world: not for a {self.kind}; place it with its own keys "
                             f"({', '.join(k.name for k in SHAPES[self.kind].keys)})")
        self.name = check_string("name", self.name)


@dataclass
class Scene:
    """A camera, shapes with their materials, and lights (:mod:`brdfkit.lights`).

    ``local`` is the file's ``[local]`` table (checked, canonical): how the local renderer draws the
    scene unless told otherwise — lighting form, shading, interpolation, NPR lines
    (:data:`brdfkit.effects.LOCAL_KEYS`).  It changes no reference, so the content hash leaves it out.
    """

    name: str
    camera: Camera
    shapes: list[Shape]
    lights: list[Light]
    description: str = ""
    #: where the scene came from (a file path or "builtin:NAME"), for error messages
    source: str = ""
    local: dict = field(default_factory=dict)

    def local_effects(self) -> dict:
        """The :class:`~brdfkit.effects.Effects` keyword arguments the ``[local]`` table asks for."""
        from brdfkit.effects import local_effects

        return local_effects(self.local)

    @property
    def gi_counterpart(self) -> bool:
        """False for a scene drawn non-photorealistically (Gooch's tone, lines): a global-illumination
        reference is not what it approximates, so it gets no reference and no metrics against one."""
        from brdfkit.effects import Effects

        return Effects(**self.local_effects()).gi_counterpart

    def has_spectra(self) -> bool:
        """Whether any light or material is given as a spectrum (then spectral transport is the truth)."""
        from brdfkit.colour import Spectrum

        for light in self.lights:
            if any(isinstance(getattr(light, k.attribute), Spectrum) for k in light.KEYS):
                return True
        for shape in self.shapes:
            m = shape.reference_material
            for obj in (m, getattr(m, "fresnel", None)):
                if obj is not None and any(isinstance(v, Spectrum) for v in vars(obj).values()):
                    return True
        return False

    @property
    def has_truths(self) -> bool:
        """Whether any material names a truth other than itself (the report then measures the model step)."""
        return any(s.truth is not None for s in self.shapes)

    def with_truths(self) -> "Scene":
        """This scene with every shape drawing its truth (what the local renderer renders to measure the
        model step, and the correctness pair against Mitsuba's direct-only render of the same truth)."""
        from dataclasses import replace

        return replace(self, shapes=[replace(s, material=s.reference_material, truth=None) for s in self.shapes])

    def __post_init__(self):
        from brdfkit.effects import check_local

        check_string("name", self.name)
        check_string("description", self.description)
        self.local = check_local("local", self.local)
        if not isinstance(self.camera, Camera):
            raise ValueError(f"camera: expected a Camera, got {show(self.camera)}")
        for i, s in enumerate(self.shapes):
            if not isinstance(s, Shape):
                raise ValueError(f"shapes[{i}]: expected a Shape, got {show(s)}")
        for i, light in enumerate(self.lights):
            if not isinstance(light, Light):
                raise ValueError(f"lights[{i}]: expected a light of brdfkit.lights, got {show(light)}")
        ambient = [i for i, x in enumerate(self.lights) if x.role == "ambient"]
        if len(ambient) > 1:
            raise ValueError(f"lights[{ambient[1]}]: a scene has at most one ambient light (Mitsuba allows one "
                             f"environment emitter); the first is lights[{ambient[0]}]")


__all__ = ["Camera", "Shape", "Scene", "PointLight", "DirectionalLight", "SpotLight", "AreaLight", "AmbientLight",
           "Light", "CAMERA_TYPES", "MAX_RESOLUTION"]
