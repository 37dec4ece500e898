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
from .model import AmbientLight, AreaLight, DirectionalLight, PointLight, Scene, SpotLight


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
    raise TypeError(f"cannot write {type(x).__name__} {x!r} as TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def dumps(scene: Scene, *, base_dir: str | os.PathLike | None = None) -> str:
    """The TOML text of ``scene`` (see the module docstring)."""
    out: list[str] = []

    def put(key: str, value: Any) -> None:
        out.append(f"{key} = {toml_value(_plain(value))}")

    put("name", scene.name)
    if scene.description:
        put("description", scene.description)
    c = scene.camera
    out += ["", "[camera]"]
    put("type", c.kind)
    put("origin", c.origin)
    put("target", c.target)
    put("up", c.up)
    if c.kind == "perspective":
        put("fov", c.fov_deg)
    else:
        put("scale", c.scale)
    put("width", c.width)
    put("height", c.height)
    for s in scene.shapes:
        out += ["", "[[shapes]]"]
        put("type", s.kind)
        put("name", s.name)
        for k, v in s.params.items():
            if k == "filename":
                v = _path(v, base_dir)
            put(k, v)
        _put_transform(put, s.to_world)
        put("material", s.material.to_spec())
    for light in scene.lights:
        out += ["", "[[lights]]"]
        if isinstance(light, PointLight):
            put("type", "point")
            put("position", light.position)
            put("intensity", light.intensity)
            put("attenuation", light.attenuation)
        elif isinstance(light, DirectionalLight):
            put("type", "directional")
            put("direction", light.direction)
            put("irradiance", light.irradiance)
        elif isinstance(light, SpotLight):
            put("type", "spot")
            put("position", light.position)
            put("target", light.target)
            put("intensity", light.intensity)
            put("cutoff_angle", light.cutoff_angle_deg)
            put("beam_width", light.beam_width_deg)
            put("attenuation", light.attenuation)
        elif isinstance(light, AreaLight):
            put("type", "area")
            put("shape", light.shape)
            put("radiance", light.radiance)
            for k, v in light.params.items():
                put(k, v)
            if light.shape == "rectangle":
                _put_transform(put, light.to_world)
        elif isinstance(light, AmbientLight):
            put("type", "ambient")
            put("radiance", light.radiance)
        else:
            raise TypeError(f"unknown light {light!r}")
    return "\n".join(out) + "\n"


def _put_transform(put, m) -> None:
    m = np.asarray(m, dtype=np.float64)
    if not np.array_equal(m, np.eye(4)):
        put("to_world", {"matrix": m})


def _path(p: str, base_dir) -> str:
    if base_dir is None:
        return str(p)
    try:
        return os.path.relpath(Path(p).resolve(), Path(base_dir).resolve())
    except ValueError:  # another drive on Windows
        return str(p)
