"""A :class:`~brdfkit.scene.model.Scene` written back as scene TOML.

``load.loads(dumps(scene))`` gives a scene with the same content
(:func:`~brdfkit.scene.canonical.scene_hash` equal): transforms are written as
their 4×4 ``matrix``, materials inline, mesh filenames absolute unless
``base_dir`` is given (then relative to it where possible).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .canonical import _plain
from .model import Camera, Scene
from .shapes import SHAPES
from brdfkit.errors import quote


def toml_value(x: Any) -> str:
    """One TOML value: strings, booleans, numbers, arrays and inline tables."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return json.dumps(x)  # JSON's escapes (\" \\ \n \uXXXX) are valid in TOML basic strings
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(toml_value(a) for a in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{_key(k)} = {toml_value(v)}" for k, v in x.items()) + " }"
    raise TypeError(f"cannot write {type(x).__name__} {quote(x)} as TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def dumps(scene: Scene, *, base_dir: str | os.PathLike | None = None) -> str:
    """The TOML text of ``scene`` (see the module docstring)."""
    out: list[str] = []

    def put(key: str, value: Any) -> None:
        if isinstance(value, np.ndarray) and value.shape == (4, 4):
            if np.array_equal(value, np.eye(4)):
                return
            value = {"matrix": value}
        out.append(f"{key} = {toml_value(_plain(value))}")

    put("name", scene.name)
    if scene.description:
        put("description", scene.description)
    if scene.local:
        out += ["", "[local]"]
        for key, value in scene.local.items():
            put(key, value)
    out += ["", "[camera]"]
    for key in Camera.KEYS:
        value = getattr(scene.camera, key.attribute)
        if value is not None:
            put(key.name, value)
    for s in scene.shapes:
        out += ["", "[[shapes]]"]
        put("type", s.kind)
        put("name", s.name)
        for key in SHAPES[s.kind].keys:
            value = s.params[key.name]
            put(key.name, _path(value, base_dir) if key.form == "path" else value)
        if SHAPES[s.kind].transformable:
            put("to_world", s.to_world)
        put("material", s.material.to_spec() if s.truth is None else {**s.material.to_spec(), "truth": s.truth.to_spec()})
    for light in scene.lights:
        out += ["", "[[lights]]"]
        for key, value in light.table().items():
            put(key, value)
    return "\n".join(out) + "\n"


def _path(p: str, base_dir) -> str:
    if base_dir is None:
        return str(p)
    try:
        return os.path.relpath(Path(p).resolve(), Path(base_dir).resolve())
    except ValueError:  # another drive on Windows
        return str(p)
