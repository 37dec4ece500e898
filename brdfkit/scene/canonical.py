"""A scene as plain data, and its content hash.

:func:`scene_to_dict` is the one canonical, JSON-ready picture of a
:class:`~brdfkit.scene.model.Scene` (floats as Python floats, transforms as
4×4 nested lists, materials as their ``to_spec()``).  :func:`scene_hash` is a
sha256 over the parts of it that affect pixels — camera, shapes, materials,
transforms, lights and the *bytes* of every mesh file — so the reference
store re-renders exactly when a render could differ.  Names, descriptions, the ``[local]``
table (how the local renderer draws the scene: no reference depends on it),
where the file lives and how it was written (a table or an array of
transform steps, named or inline materials) do not change the hash.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np

from brdfkit.io import file_sha256

from .model import Scene

#: Bumped when the meaning of a hashed field changes, so old references are not reused by mistake.
#: 2: lights as their file tables (the light registry), shapes with every key filled in.
HASH_VERSION = 2


def _plain(x: Any) -> Any:
    """numpy arrays/scalars and tuples → lists and Python numbers, recursively."""
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, (list, tuple)):
        return [_plain(a) for a in x]
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, float):
        return x + 0.0  # -0.0 → 0.0: the same pixels, the same hash
    return x


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """Everything in ``scene`` as plain JSON-ready data (names and description included)."""
    cam = {k.name: getattr(scene.camera, k.attribute) for k in scene.camera.KEYS}
    shapes = [{"kind": s.kind, "name": s.name, "material": s.material.to_spec(), "params": s.params,
               "to_world": s.to_world, **({"truth": s.truth.to_spec()} if s.truth is not None else {})}
              for s in scene.shapes]
    lights = [light.table() for light in scene.lights]
    return _plain({"name": scene.name, "description": scene.description, "camera": cam,
                   "shapes": shapes, "lights": lights, "local": scene.local})


def scene_hash(scene: Scene) -> str:
    """sha256 hex digest of what affects ``scene``'s pixels (see the module docstring)."""
    d = scene_to_dict(scene)
    # How the local renderer draws the scene changes no reference's pixels.
    del d["name"], d["description"], d["local"]
    for s in d["shapes"]:
        del s["name"]
        if "filename" in s["params"]:
            s["params"]["filename"] = {"sha256": file_sha256(s["params"].pop("filename"))}
    blob = json.dumps({"brdfkit_scene_hash": HASH_VERSION, "scene": d}, sort_keys=True,
                      separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()
