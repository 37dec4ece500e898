"""Scene files (TOML) → validated :class:`~brdfkit.scene.model.Scene` objects.

The format is documented key by key in ``docs/scene-format.md``.  Every
mistake raises :class:`~brdfkit.errors.UserError` with the file, the key path
(array indices count from 0: ``lights[1]`` is the second ``[[lights]]`` block),
the value and what is allowed, e.g.
``scene.toml: lights[1].intensity: expected 3 non-negative numbers, got [-1, 0, 0]``.
Unknown keys are errors, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from brdfkit.brdf import BRDF, from_spec
from brdfkit.errors import UserError

from . import meshes
from .model import AmbientLight, AreaLight, Camera, DirectionalLight, PointLight, Scene, Shape, SpotLight

#: A direction or axis shorter than this cannot be normalised meaningfully (user input is O(1)).
MIN_LENGTH = 1e-9
#: A vector whose length is within this of 1 is already unit (to rounding) and kept as written,
#: so normalising is idempotent and a dumped scene loads back bit for bit.
UNIT_TOL = 1e-15
#: A to_world whose linear part has |det| below this fraction of (its largest entry)³ is singular:
#: it flattens the shape, and normals (which need the inverse) are undefined.
SINGULAR_REL = 1e-12
#: Camera ``up`` within this sine of the view direction gives no usable image orientation.
MIN_UP_SINE = 1e-6
#: Largest image side: keeps a typo (e.g. 25600) from allocating gigabytes.
MAX_RESOLUTION = 16384

SHAPE_TYPES = ("sphere", "rectangle", "cube", "mesh", "icosphere", "torus")
LIGHT_TYPES = ("point", "directional", "spot", "area", "ambient")
CAMERA_TYPES = ("perspective", "orthographic")
AREA_SHAPES = ("rectangle", "sphere")
TRANSFORM_OPS = ("scale", "rotate", "translate", "matrix")

_SHAPE_KEYS = {
    "sphere": ("center", "radius"),
    "rectangle": ("to_world",),
    "cube": ("to_world",),
    "mesh": ("filename", "to_world"),
    "icosphere": ("subdivisions", "to_world"),
    "torus": ("major_radius", "minor_radius", "segments", "to_world"),
}
_LIGHT_KEYS = {
    "point": ("position", "intensity", "attenuation"),
    "directional": ("direction", "irradiance"),
    "spot": ("position", "target", "intensity", "cutoff_angle", "beam_width", "attenuation"),
    "area": ("shape", "radiance", "to_world", "center", "radius"),
    "ambient": ("radiance",),
}


def load(path: str | os.PathLike, *, label: str | None = None) -> Scene:
    """Read and validate the scene file at ``path``; mesh filenames resolve relative to it.

    ``label`` names the file in error messages (default: ``path`` as given).
    """
    path = Path(path)
    label = label or str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{label}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{label}: cannot read the scene file ({err})") from None
    return loads(text, label=label, base_dir=path.parent, default_name=path.stem, source=str(path))


def loads(text: str, *, label: str = "<string>", base_dir: str | os.PathLike = ".",
          default_name: str = "scene", source: str | None = None) -> Scene:
    """Parse and validate scene TOML ``text``.  ``label`` names it in errors; mesh filenames
    resolve relative to ``base_dir``; ``default_name`` is used when the file sets no ``name``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{label}: invalid TOML: {err}") from None
    return from_dict(data, label=label, base_dir=base_dir, default_name=default_name,
                     source=label if source is None else source)


def from_dict(data: dict[str, Any], *, label: str = "<dict>", base_dir: str | os.PathLike = ".",
              default_name: str = "scene", source: str = "") -> Scene:
    """Validate an already-parsed scene table (the structure of the TOML file)."""
    return _Loader(label, Path(base_dir)).scene(data, default_name, source)


class _Loader:
    def __init__(self, label: str, base_dir: Path):
        self.label = label
        self.base_dir = base_dir

    # --- errors and primitive checks -----------------------------------------------------------
    def err(self, where: str, msg: str) -> UserError:
        return UserError(f"{self.label}: {where}: {msg}" if where else f"{self.label}: {msg}")

    def table(self, where: str, x, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {_show(x)}")
        for key in x:
            if key not in allowed:
                raise self.err(_join(where, key), f"unknown key; allowed: {', '.join(allowed)}")
        for key in required:
            if key not in x:
                raise self.err(_join(where, key), "required key is missing")
        return x

    def number(self, where: str, x, lo: float = -math.inf, hi: float = math.inf, *,
               lo_open: bool = False, hi_open: bool = False) -> float:
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        ok = _is_num(x) and math.isfinite(x) and (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)
        if not ok:
            if (lo, hi) == (-math.inf, math.inf):
                rng = "a finite number"
            elif hi == math.inf:
                rng = f"a number {'>' if lo_open else '≥'} {lo:g}"
            else:
                rng = f"a number in {lb}{lo:g}, {hi:g}{rb}"
            raise self.err(where, f"expected {rng}, got {_show(x)}")
        return float(x)

    def integer(self, where: str, x, lo: int, hi: int) -> int:
        if isinstance(x, bool) or not isinstance(x, int) or not lo <= x <= hi:
            raise self.err(where, f"expected an integer in [{lo}, {hi}], got {_show(x)}")
        return int(x)

    def string(self, where: str, x) -> str:
        if not isinstance(x, str):
            raise self.err(where, f"expected a string, got {_show(x)}")
        return x

    def choice(self, where: str, x, allowed: tuple[str, ...]) -> str:
        if x not in allowed:
            raise self.err(where, f"expected one of {', '.join(map(repr, allowed))}, got {_show(x)}")
        return x

    def vec3(self, where: str, x) -> tuple[float, float, float]:
        if not (isinstance(x, list) and len(x) == 3 and all(_is_num(a) and math.isfinite(a) for a in x)):
            raise self.err(where, f"expected 3 finite numbers, got {_show(x)}")
        return tuple(float(a) for a in x)

    def direction(self, where: str, x) -> tuple[float, float, float]:
        v = np.array(self.vec3(where, x))
        n = float(np.linalg.norm(v))
        if n < MIN_LENGTH:
            raise self.err(where, f"expected a non-zero vector, got {_show(x)}")
        if abs(n - 1.0) <= UNIT_TOL:
            return tuple(float(a) for a in v)
        return tuple(float(a) for a in v / n)

    def rgb(self, where: str, x) -> tuple[float, float, float]:
        """A colour or power: 3 non-negative numbers (one number means grey)."""
        vals = [x] if _is_num(x) else x
        if not (isinstance(vals, list) and len(vals) in (1, 3)
                and all(_is_num(a) and math.isfinite(a) and a >= 0 for a in vals)):
            raise self.err(where, f"expected 3 non-negative numbers (or one, for grey), got {_show(x)}")
        return tuple(float(a) for a in vals) * (3 if len(vals) == 1 else 1)

    def attenuation(self, where: str, x) -> tuple[float, float, float]:
        if not (isinstance(x, list) and len(x) == 3 and all(_is_num(a) and math.isfinite(a) and a >= 0 for a in x)
                and any(a > 0 for a in x)):
            raise self.err(where, f"expected 3 non-negative numbers [constant, linear, quadratic], "
                                  f"not all 0, got {_show(x)}")
        return tuple(float(a) for a in x)

    # --- transforms ----------------------------------------------------------------------------
    def transform(self, where: str, x) -> np.ndarray:
        """``to_world``: a table applied as scale, then rotate, then translate (or one ``matrix``),
        or an array of one-key tables applied in the order listed (the first acts first)."""
        if isinstance(x, list):
            m = np.eye(4)
            for i, step in enumerate(x):
                w = f"{where}[{i}]"
                self.table(w, step, TRANSFORM_OPS)
                if len(step) != 1:
                    raise self.err(w, f"expected exactly one of {', '.join(TRANSFORM_OPS)} per step, "
                                      f"got {', '.join(step) or 'none'}")
                (op, val), = step.items()
                m = self.transform_op(_join(w, op), op, val) @ m
        else:
            self.table(where, x, TRANSFORM_OPS)
            if "matrix" in x and len(x) > 1:
                raise self.err(_join(where, "matrix"), "cannot be combined with scale, rotate or translate "
                                                       "in one table; use an array of steps")
            m = np.eye(4)
            for op in TRANSFORM_OPS:  # the documented order: scale, rotate, translate (matrix alone)
                if op in x:
                    m = self.transform_op(_join(where, op), op, x[op]) @ m
        lin = m[:3, :3]
        if abs(np.linalg.det(lin)) <= SINGULAR_REL * max(np.abs(lin).max(), MIN_LENGTH) ** 3:
            raise self.err(where, "the transform is singular (it flattens the shape); "
                                  "scale factors must be non-zero")
        return m

    def transform_op(self, where: str, op: str, val) -> np.ndarray:
        m = np.eye(4)
        if op == "translate":
            m[:3, 3] = self.vec3(where, val)
        elif op == "scale":
            if _is_num(val):
                s = (self.number(where, val),) * 3
            else:
                s = self.vec3(where, val)
            if any(a == 0 for a in s):
                raise self.err(where, f"expected non-zero scale factors, got {_show(val)}")
            m[:3, :3] = np.diag(s)
        elif op == "rotate":
            self.table(where, val, ("axis", "angle"), ("axis", "angle"))
            axis = np.array(self.direction(_join(where, "axis"), val["axis"]))
            m[:3, :3] = _rotation(axis, self.number(_join(where, "angle"), val["angle"]))
        else:  # matrix
            rows = val
            if not (isinstance(rows, list) and len(rows) == 4 and all(isinstance(r, list) and len(r) == 4 for r in rows)
                    and all(_is_num(a) and math.isfinite(a) for r in rows for a in r)):
                raise self.err(where, f"expected 4 rows of 4 finite numbers, got {_show(val)}")
            m = np.array(rows, dtype=np.float64)
            if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
                raise self.err(where, f"expected an affine matrix (last row [0, 0, 0, 1]), got last row {rows[3]}")
        return m

    # --- sections ------------------------------------------------------------------------------
    def scene(self, data: dict, default_name: str, source: str) -> Scene:
        self.table("", data, ("name", "description", "camera", "materials", "shapes", "lights"),
                   ("camera", "shapes", "lights"))
        name = self.string("name", data["name"]) if "name" in data else default_name
        description = self.string("description", data.get("description", ""))
        camera = self.camera(data["camera"])
        materials = self.materials(data.get("materials", {}))
        shapes_raw = self.array("shapes", data["shapes"])
        shapes = [self.shape(f"shapes[{i}]", s, materials) for i, s in enumerate(shapes_raw)]
        lights_raw = self.array("lights", data["lights"])
        lights = [self.light(f"lights[{i}]", x) for i, x in enumerate(lights_raw)]
        ambient = [i for i, x in enumerate(lights) if isinstance(x, AmbientLight)]
        if len(ambient) > 1:
            raise self.err(f"lights[{ambient[1]}]", f"a scene has at most one ambient light (Mitsuba allows one "
                                                    f"environment emitter); the first is lights[{ambient[0]}]")
        return Scene(name=name, camera=camera, shapes=shapes, lights=lights, description=description,
                     source=source)

    def array(self, where: str, x) -> list:
        if not (isinstance(x, list) and x and all(isinstance(e, dict) for e in x)):
            got = "a single table" if isinstance(x, dict) else _show(x)
            raise self.err(where, f"expected one or more [[{where}]] blocks (an array of tables), got {got}")
        return x

    def camera(self, x) -> Camera:
        self.table("camera", x, ("type", "origin", "target", "up", "fov", "scale", "width", "height"))
        d = Camera()
        kind = self.choice("camera.type", x.get("type", d.kind), CAMERA_TYPES)
        if kind == "perspective" and "scale" in x:
            raise self.err("camera.scale", "only for type = 'orthographic'; a perspective camera uses fov")
        if kind == "orthographic" and "fov" in x:
            raise self.err("camera.fov", "only for type = 'perspective'; an orthographic camera uses scale")
        origin = self.vec3("camera.origin", x.get("origin", list(d.origin)))
        target = self.vec3("camera.target", x.get("target", list(d.target)))
        up = self.vec3("camera.up", x.get("up", list(d.up)))
        view = np.subtract(target, origin)
        if np.linalg.norm(view) < MIN_LENGTH:
            raise self.err("camera.target", f"must differ from camera.origin, both are {list(origin)}")
        view /= np.linalg.norm(view)
        if np.linalg.norm(up) < MIN_LENGTH or np.linalg.norm(np.cross(view, up)) < MIN_UP_SINE * np.linalg.norm(up):
            raise self.err("camera.up", f"must be non-zero and not parallel to the view direction "
                                        f"{[round(float(a), 6) for a in view]}, got {list(up)}")
        return Camera(
            kind=kind, origin=origin, target=target, up=up,
            fov_deg=self.number("camera.fov", x.get("fov", d.fov_deg), 0.0, 180.0, lo_open=True, hi_open=True),
            scale=self.number("camera.scale", x.get("scale", d.scale), 0.0, lo_open=True),
            width=self.integer("camera.width", x.get("width", d.width), 1, MAX_RESOLUTION),
            height=self.integer("camera.height", x.get("height", d.height), 1, MAX_RESOLUTION),
        )

    def material(self, where: str, spec) -> BRDF:
        if not isinstance(spec, dict):
            raise self.err(where, f"expected a table like {{ model = \"lambert\", albedo = 0.5 }} or the name "
                                  f"of a [materials] entry, got {_show(spec)}")
        try:
            return from_spec(spec, where=f"{self.label}: {where}")
        except UserError:
            raise
        except (ValueError, TypeError) as err:
            msg = str(err)
            raise UserError(msg if msg.startswith(self.label) else f"{self.label}: {where}: {msg}") from None

    def materials(self, x) -> dict[str, BRDF]:
        if not isinstance(x, dict):
            raise self.err("materials", f"expected a table of named materials ([materials.NAME]), got {_show(x)}")
        return {name: self.material(f"materials.{name}", spec) for name, spec in x.items()}

    def shape(self, where: str, x, materials: dict[str, BRDF]) -> Shape:
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {_show(x)}")
        kind = self.choice(_join(where, "type"), x.get("type"), SHAPE_TYPES)
        allowed = ("type", "name", "material") + _SHAPE_KEYS[kind]
        self.table(where, x, allowed, ("material",) + (("filename",) if kind == "mesh" else ()))
        mat = x["material"]
        if isinstance(mat, str):
            if mat not in materials:
                known = ", ".join(map(repr, materials)) or "none defined"
                raise self.err(_join(where, "material"), f"no material named {mat!r} in [materials]; "
                                                         f"defined: {known}")
            material = materials[mat]
        else:
            material = self.material(_join(where, "material"), mat)
        name = self.string(_join(where, "name"), x.get("name", f"{kind}{where[len('shapes'):]}"))
        to_world = self.transform(_join(where, "to_world"), x["to_world"]) if "to_world" in x else np.eye(4)
        params: dict[str, Any] = {}
        if kind == "sphere":
            params["center"] = self.vec3(_join(where, "center"), x.get("center", [0.0, 0.0, 0.0]))
            params["radius"] = self.number(_join(where, "radius"), x.get("radius", 1.0), 0.0, lo_open=True)
        elif kind == "mesh":
            params["filename"] = self.mesh_file(_join(where, "filename"), x["filename"])
        elif kind == "icosphere":
            params["subdivisions"] = self.integer(_join(where, "subdivisions"), x.get("subdivisions", 2),
                                                  0, meshes.MAX_SUBDIVISIONS)
        elif kind == "torus":
            big = self.number(_join(where, "major_radius"), x.get("major_radius", 1.0), 0.0, lo_open=True)
            small = self.number(_join(where, "minor_radius"), x.get("minor_radius", 0.25), 0.0, big, lo_open=True)
            seg = x.get("segments", [48, 24])
            lim = meshes.MAX_TORUS_SEGMENTS
            if not (isinstance(seg, list) and len(seg) == 2
                    and all(isinstance(a, int) and not isinstance(a, bool) and 3 <= a <= lim for a in seg)):
                raise self.err(_join(where, "segments"), f"expected 2 integers [major, minor] in [3, {lim}], "
                                                         f"got {_show(seg)}")
            params.update(major_radius=big, minor_radius=small, segments=(int(seg[0]), int(seg[1])))
        return Shape(kind=kind, material=material, params=params, to_world=to_world, name=name)

    def mesh_file(self, where: str, x) -> str:
        rel = self.string(where, x)
        path = (self.base_dir / rel).resolve()
        if path.suffix.lower() not in (".obj", ".ply"):
            raise self.err(where, f"expected an .obj or .ply file, got {rel!r}")
        if not path.is_file():
            raise self.err(where, f"no such mesh file {rel!r} (looked for {path})")
        try:
            meshes.read_mesh(path)  # validate now, so a broken file fails at load time (cached for render)
        except UserError as err:
            raise self.err(where, str(err)) from None
        return str(path)

    def light(self, where: str, x):
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {_show(x)}")
        kind = self.choice(_join(where, "type"), x.get("type"), LIGHT_TYPES)
        keys = _LIGHT_KEYS[kind]
        required = {"point": ("position", "intensity"), "directional": ("direction", "irradiance"),
                    "spot": ("position", "target", "intensity"), "area": ("shape", "radiance"),
                    "ambient": ("radiance",)}[kind]
        self.table(where, x, ("type",) + keys, required)
        at = lambda key: _join(where, key)  # noqa: E731 - a key path inside this light
        if kind == "point":
            return PointLight(position=self.vec3(at("position"), x["position"]),
                              intensity=self.rgb(at("intensity"), x["intensity"]),
                              attenuation=self.attenuation(at("attenuation"), x.get("attenuation", [0, 0, 1])))
        if kind == "directional":
            return DirectionalLight(direction=self.direction(at("direction"), x["direction"]),
                                    irradiance=self.rgb(at("irradiance"), x["irradiance"]))
        if kind == "spot":
            position = self.vec3(at("position"), x["position"])
            target = self.vec3(at("target"), x["target"])
            if np.linalg.norm(np.subtract(target, position)) < MIN_LENGTH:
                raise self.err(at("target"), f"must differ from position, both are {list(position)}")
            cutoff = self.number(at("cutoff_angle"), x.get("cutoff_angle", 20.0), 0.0, 180.0,
                                 lo_open=True, hi_open=True)
            # Mitsuba's default beam width is three quarters of the cutoff angle.
            beam = self.number(at("beam_width"), x.get("beam_width", 0.75 * cutoff), 0.0)
            if beam > cutoff:
                raise self.err(at("beam_width"), f"expected a number in [0, cutoff_angle = {cutoff:g}], got {beam:g}")
            return SpotLight(position=position, target=target, intensity=self.rgb(at("intensity"), x["intensity"]),
                             cutoff_angle_deg=cutoff, beam_width_deg=beam,
                             attenuation=self.attenuation(at("attenuation"), x.get("attenuation", [0, 0, 1])))
        if kind == "area":
            shape = self.choice(at("shape"), x["shape"], AREA_SHAPES)
            radiance = self.rgb(at("radiance"), x["radiance"])
            if shape == "rectangle":
                for key in ("center", "radius"):
                    if key in x:
                        raise self.err(at(key), "only for shape = 'sphere'; place a rectangle with to_world")
                to_world = self.transform(at("to_world"), x["to_world"]) if "to_world" in x else np.eye(4)
                return AreaLight(shape=shape, radiance=radiance, params={}, to_world=to_world)
            if "to_world" in x:
                raise self.err(at("to_world"), "only for shape = 'rectangle'; place a sphere with center and radius")
            params = {"center": self.vec3(at("center"), x.get("center", [0.0, 0.0, 0.0])),
                      "radius": self.number(at("radius"), x.get("radius", 1.0), 0.0, lo_open=True)}
            return AreaLight(shape=shape, radiance=radiance, params=params, to_world=np.eye(4))
        return AmbientLight(radiance=self.rgb(at("radiance"), x["radiance"]))


def _rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """Right-handed rotation by ``angle_deg`` degrees about the unit ``axis`` (Rodrigues), as Mitsuba's rotate.

    Multiples of 90° use exact sines and cosines, so axis-aligned walls stay exactly axis-aligned.
    """
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    quarter = angle_deg / 90.0
    if quarter == round(quarter):
        s, c = ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[int(round(quarter)) % 4]
    else:
        s, c = math.sin(math.radians(angle_deg)), math.cos(math.radians(angle_deg))
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _show(x) -> str:
    """A value as the user wrote it (TOML-ish): lists and numbers plainly, strings quoted."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return repr(x)
    if isinstance(x, dict):
        return "a table {" + ", ".join(f"{k} = {_show(v)}" for k, v in x.items()) + "}"
    if isinstance(x, list):
        return "[" + ", ".join(_show(a) for a in x) + "]"
    if x is None:
        return "nothing"
    return repr(x)
