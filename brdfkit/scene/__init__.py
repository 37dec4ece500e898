"""Scenes: TOML files (or built-in names) → validated :class:`Scene` objects, meshes and hashes.

- :func:`load_scene` — a scene file path or a built-in name → :class:`Scene`;
- :func:`builtin_names` — the built-in library (the embedded default suite);
- :func:`~brdfkit.scene.shapes.triangulate` — a shape → world-space :class:`~brdfkit.scene.meshes.Mesh`;
- :func:`scene_hash` — the content hash the reference store keys on;
- :func:`dumps` — a :class:`Scene` back to TOML.

The file format is documented in ``docs/scene-format.md``.
"""

from __future__ import annotations

import os
from pathlib import Path

from brdfkit.errors import UserError, did_you_mean, quote

from .canonical import scene_hash, scene_to_dict
from .dump import dumps
from .library import builtin_description, builtin_names, builtin_path, builtin_text, reference_names
from .load import load, loads
from .meshes import Mesh
from .model import AmbientLight, AreaLight, Camera, DirectionalLight, PointLight, Scene, Shape, SpotLight
from .shapes import SHAPES, ShapeType, register_shape, triangulate


def load_scene(path_or_builtin_name: str | os.PathLike) -> Scene:
    """Load a scene file, or a built-in scene by name (``brdfkit scenes`` lists them).

    A string that names an existing file, or ends in ``.toml``, is a file; otherwise a built-in name.
    Built-ins report their source as ``builtin:NAME``.
    """
    p = Path(path_or_builtin_name)
    s = str(path_or_builtin_name)
    if os.path.isfile(s) or s.endswith(".toml") or os.sep in s:  # (isfile: False for a name too long)
        return load(p)
    if s in builtin_names():
        path = builtin_path(s)
        scene = load(path, label=f"builtin:{s}")
        scene.source = f"builtin:{s}"
        return scene
    raise UserError(f"{quote(s)}: no such scene file or built-in scene; built-ins: {', '.join(builtin_names())}"
                    f"{did_you_mean(s, builtin_names())}")


__all__ = ["load_scene", "load", "loads", "builtin_names", "reference_names", "builtin_description", "builtin_path",
           "builtin_text", "scene_hash", "scene_to_dict", "dumps", "triangulate", "Mesh", "Scene", "Camera",
           "Shape", "SHAPES", "ShapeType", "register_shape", "PointLight", "DirectionalLight", "SpotLight", "AreaLight", "AmbientLight"]
