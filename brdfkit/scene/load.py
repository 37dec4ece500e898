"""Scene files (TOML) → validated :class:`~brdfkit.scene.model.Scene` objects.

The format is documented key by key in ``docs/scene-format.md``.  Every
mistake raises :class:`~brdfkit.errors.UserError` with the file, the key path
(array indices count from 0: ``lights[1]`` is the second ``[[lights]]`` block),
the value and what is allowed, e.g.
``scene.toml: lights[1].intensity: expected one number or 3 numbers ≥ 0, got [-1, 0, 0]``.
Unknown keys are errors, so a typo never silently falls back to a default.

The loader checks the *structure* of the file (which tables, which keys); every value is
checked by the object it becomes (:class:`~brdfkit.scene.model.Camera`,
:class:`~brdfkit.scene.model.Shape`, the light classes of :mod:`brdfkit.lights`, the BRDF
models), so a scene built in Python meets exactly the same rules.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from brdfkit.brdf import BRDF, from_spec
from brdfkit.errors import UserError, did_you_mean, misspelt, quote
from brdfkit.io import parse_toml, read_toml_text, resolve_input
from brdfkit.lights import LIGHTS
from brdfkit.params import show
from brdfkit.transform import parse_transform

from .model import Camera, Scene, Shape
from .shapes import SHAPES

#: Largest scene file read (bytes): a scene is a few kilobytes; meshes live in their own files.
MAX_SCENE_BYTES = 16 << 20

TOP_KEYS = ("name", "description", "camera", "materials", "shapes", "lights", "local")


def read_scene_text(path: str | os.PathLike, *, label: str | None = None) -> str:
    """The text of a scene file: a regular file of at most :data:`MAX_SCENE_BYTES`, UTF-8."""
    return read_toml_text(path, what="scene file", max_bytes=MAX_SCENE_BYTES, label=label,
                          too_big_hint=" (meshes belong in their own .obj/.ply files)")


def load(path: str | os.PathLike, *, label: str | None = None) -> Scene:
    """Read and validate the scene file at ``path``; mesh filenames resolve relative to it.

    ``label`` names the file in error messages (default: ``path`` as given).
    """
    path = Path(path)
    label = label or str(path)
    text = read_scene_text(path, label=label)
    return loads(text, label=label, base_dir=path.parent, default_name=path.stem, source=str(path))


def loads(text: str, *, label: str = "<string>", base_dir: str | os.PathLike = ".",
          default_name: str = "scene", source: str | None = None) -> Scene:
    """Parse and validate scene TOML ``text``.  ``label`` names it in errors; mesh filenames
    resolve relative to ``base_dir``; ``default_name`` is used when the file sets no ``name``."""
    data = parse_toml(text, label=label, what="scene file")
    return from_dict(data, label=label, base_dir=base_dir, default_name=default_name,
                     source=label if source is None else source)


def from_dict(data: dict[str, Any], *, label: str = "<dict>", base_dir: str | os.PathLike = ".",
              default_name: str = "scene", source: str = "") -> Scene:
    """Validate an already-parsed scene table (the structure of the TOML file)."""
    from brdfkit.spectra import resolve_files

    data = resolve_files(data, base_dir)  # spectrum files, like meshes, are named relative to the scene file
    return _Loader(label, Path(base_dir)).scene(data, default_name, source)


class _Loader:
    def __init__(self, label: str, base_dir: Path):
        self.label = label
        self.base_dir = base_dir

    # --- errors and structure -----------------------------------------------------------------
    def err(self, where: str, msg: str) -> UserError:
        return UserError(f"{self.label}: {where}: {msg}" if where else f"{self.label}: {msg}")

    def build(self, where: str, make):
        """``make()``, its ``ValueError("key: ...")`` reported as ``file: where.key: ...``."""
        try:
            return make()
        except UserError:
            raise
        except ValueError as err:
            msg = str(err)
            if msg.startswith(self.label):
                raise UserError(msg) from None
            raise UserError(f"{self.label}: {_join(where, msg)}") from None

    def table(self, where: str, x, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {show(x)}")
        for key in x:
            if key not in allowed:
                raise self.err(_join(where, key), f"unknown key; allowed: {', '.join(allowed)}{did_you_mean(key, allowed)}")
        for key in required:
            if key not in x:
                raise self.err(_join(where, key), "required key is missing")
        return x

    def misspelt(self, where: str, x: dict, required: str) -> None:
        """A table lacking ``required`` but holding a typo of it: the error names the typo."""
        typo = misspelt(required, x) if required not in x else None
        if typo is not None:
            raise self.err(_join(where, typo), f"unknown key{did_you_mean(typo, [required])}")

    def array(self, where: str, x) -> list:
        if isinstance(x, list) and any(isinstance(e, dict) for e in x):
            for i, e in enumerate(x):  # an entry that is not a table among tables: name it, not the array
                if not isinstance(e, dict):
                    raise self.err(f"{where}[{i}]", f"expected a table (a [[{where}]] block), got {show(e)}")
        if not (isinstance(x, list) and x and all(isinstance(e, dict) for e in x)):
            got = "a single table" if isinstance(x, dict) else show(x)
            raise self.err(where, f"expected one or more [[{where}]] blocks (an array of tables), got {got}")
        return x

    def keyed(self, where: str, x: dict, keys) -> dict[str, Any]:
        """The Python keyword arguments for the file keys ``keys`` present in ``x``, file forms converted."""
        out = {}
        for key in keys:
            if key.name not in x:
                continue
            value = x[key.name]
            if key.form == "transform":
                value = self.build(where, lambda v=value, k=key: parse_transform(k.name, v))
            elif key.form == "path":
                value = self.file(_join(where, key.name), value)
            out[key.attribute] = value
        return out

    def file(self, where: str, rel, what: str = "file") -> str:
        """A file named relative to the scene file (:func:`brdfkit.io.resolve_input`): its absolute path."""
        if not isinstance(rel, str) or not rel:
            raise self.err(where, f"expected a file name, got {show(rel)}")
        path = rel if os.path.isabs(rel) else os.path.join(self.base_dir, rel)
        return str(resolve_input(path, what=what, label=f"{self.label}: {where}", given=rel))

    # --- sections -------------------------------------------------------------------------------
    def scene(self, data: dict, default_name: str, source: str) -> Scene:
        self.table("", data, TOP_KEYS, ("camera", "shapes", "lights"))
        name = data.get("name", default_name)
        description = data.get("description", "")
        camera = self.camera(data["camera"])
        materials = self.materials(data.get("materials", {}))
        shapes = [self.shape(f"shapes[{i}]", s, materials) for i, s in enumerate(self.array("shapes", data["shapes"]))]
        lights = [self.light(f"lights[{i}]", x) for i, x in enumerate(self.array("lights", data["lights"]))]
        local = data.get("local", {})
        if not isinstance(local, dict):
            raise self.err("local", f"expected a table ([local]) of how the local renderer draws the scene, "
                                    f"got {show(local)}")
        return self.build("", lambda: Scene(name=name, camera=camera, shapes=shapes, lights=lights,
                                            description=description, source=source, local=local))

    def camera(self, x) -> Camera:
        self.table("camera", x, tuple(k.name for k in Camera.KEYS))
        return self.build("camera", lambda: Camera(**self.keyed("camera", x, Camera.KEYS)))

    def material(self, where: str, spec) -> BRDF:
        if not isinstance(spec, dict):
            raise self.err(where, f"expected a table like {{ model = \"lambert\", albedo = 0.5 }} or the name "
                                  f"of a [materials] entry, got {show(spec)}")
        spec = {k: v for k, v in spec.items() if k != "truth"}  # the truth is read by truth() below
        return self.build("", lambda: from_spec(spec, where=f"{self.label}: {where}"))

    def truth(self, where: str, spec, materials: dict[str, BRDF]) -> BRDF | None:
        """A material's ``truth`` (what the path tracer renders for it; None: the material itself): the
        name of a [materials] entry or a table of its own, itself without a truth."""
        if not isinstance(spec, dict) or "truth" not in spec:
            return None
        t, at = spec["truth"], _join(where, "truth")
        if isinstance(t, str):
            if t not in materials:
                known = ", ".join(map(repr, materials)) or "none defined"
                raise self.err(at, f"no material named {t!r} in [materials]; defined: {known}")
            if isinstance(self._raw_materials.get(t), dict) and "truth" in self._raw_materials[t]:
                raise self.err(at, f"{t!r} has a truth of its own; a truth is what the path tracer renders, "
                                   "so it names no further truth")
            return materials[t]
        if isinstance(t, dict) and "truth" in t:
            raise self.err(_join(at, "truth"), "a truth names no further truth")
        return self.material(at, t)

    def materials(self, x) -> dict[str, BRDF]:
        if not isinstance(x, dict):
            raise self.err("materials", f"expected a table of named materials ([materials.NAME]), got {show(x)}")
        self._raw_materials = x
        return {name: self.material(f"materials.{name}", spec) for name, spec in x.items()}

    def shape(self, where: str, x, materials: dict[str, BRDF]) -> Shape:
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {show(x)}")
        kind = x.get("type")
        self.misspelt(where, x, "type")
        if not isinstance(kind, str) or kind not in SHAPES:
            raise self.err(_join(where, "type"), f"expected one of {', '.join(map(repr, SHAPES))}, got {show(kind)}"
                                                 f"{did_you_mean(kind, SHAPES)}")
        t = SHAPES[kind]
        own = tuple(k.name for k in t.keys)
        allowed = ("type", "name", "material") + own + (("to_world",) if t.transformable else ())
        required = ("material",) + tuple(k.name for k in t.keys if k.required)
        self.table(where, x, allowed, required)
        mat = x["material"]
        if isinstance(mat, str):
            if mat not in materials:
                known = ", ".join(map(repr, materials)) or "none defined"
                raise self.err(_join(where, "material"), f"no material named {quote(mat)} in [materials]; "
                                                         f"defined: {known}{did_you_mean(mat, materials)}")
            material = materials[mat]
            truth = self.truth(f"materials.{mat}", self._raw_materials[mat], materials)
        else:
            material = self.material(_join(where, "material"), mat)
            truth = self.truth(_join(where, "material"), mat, materials)
        params = self.keyed(where, x, t.keys)
        to_world = (self.build(where, lambda: parse_transform("to_world", x["to_world"]))
                    if "to_world" in x else None)
        name = x.get("name", f"{kind}{where[len('shapes'):]}")
        return self.build(where, lambda: Shape(kind=kind, material=material, params=params, to_world=to_world,
                                               name=name, truth=truth))

    def light(self, where: str, x):
        if not isinstance(x, dict):
            raise self.err(where, f"expected a table, got {show(x)}")
        kind = x.get("type")
        self.misspelt(where, x, "type")
        if not isinstance(kind, str) or kind not in LIGHTS:
            raise self.err(_join(where, "type"), f"expected one of {', '.join(map(repr, LIGHTS))}, got {show(kind)}"
                                                 f"{did_you_mean(kind, LIGHTS)}")
        cls = LIGHTS[kind]
        self.table(where, x, ("type",) + tuple(k.name for k in cls.KEYS),
                   tuple(k.name for k in cls.KEYS if k.required))
        return self.build(where, lambda: cls(**self.keyed(where, x, cls.KEYS)))


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key
