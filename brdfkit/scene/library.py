"""The built-in scene library: the embedded default suite, shipped as TOML files in ``brdfkit/scenes``.

Each file's top-level ``description`` is its one-line summary.  :data:`SUITE`
fixes the order of the default suite (issue 3 §1); any further ``.toml`` files
in the folder follow it alphabetically.  :func:`reference_names` leaves out the scenes
that have no global-illumination counterpart (NPR, issue 12 §3).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from brdfkit.errors import UserError, did_you_mean, quote

#: The default suite, in order (see each file's description).
SUITE: tuple[str, ...] = (
    "sphere-point",        # 1 convex: one sphere, one point light
    "material-row",        # 2 a row of spheres sweeping exponent / roughness per model
    "ground-shadows",      # 3 sphere on a ground plane, point + spot light
    "cornell-box",         # 4 area light, soft shadows, colour bleeding
    "lowpoly",             # 5 icosphere + torus for flat / Gouraud / Phong shading
    "white-furnace",       # 6 Lambert albedo 1 in a constant environment
    "coloured-lights",     # 7 red light on a green surface is black
    "classic-equation",    # 8 the lecture's illumination equation, worked by hand at one pixel
    "colorchecker-a",      # 9 spectral: ColorChecker reflectances under illuminant A
    "colorchecker-f2",     # 10 spectral: ... under fluorescent F2
    "conductors",          # 11 spectral: gold and chromium indices of refraction
)


def _folder() -> Path:
    return Path(str(resources.files("brdfkit") / "scenes"))


def builtin_names() -> list[str]:
    """Names of the built-in scenes: the suite in order, then any others alphabetically."""
    present = {p.stem for p in _folder().glob("*.toml")}
    return [n for n in SUITE if n in present] + sorted(present - set(SUITE))


def reference_names() -> list[str]:
    """The built-in scenes a global-illumination reference can be compared with, in order: every one
    but those drawn non-photorealistically (``Scene.gi_counterpart`` False, e.g. ``npr-gooch``).  The
    reference store, ``brdfkit references`` and the report's metrics cover these."""
    from . import load_scene

    return [n for n in builtin_names() if load_scene(n).gi_counterpart]


def builtin_path(name: str) -> Path:
    """The file of built-in scene ``name``; a :class:`UserError` listing the names if there is none."""
    names = builtin_names()
    if name not in names:
        raise UserError(f"{quote(name)}: no such built-in scene; built-ins: {', '.join(names)}{did_you_mean(name, names)}")
    return _folder() / f"{name}.toml"


def builtin_text(name: str) -> str:
    """The TOML text of built-in scene ``name`` (to copy and edit)."""
    return builtin_path(name).read_text(encoding="utf-8")


def builtin_description(name: str) -> str:
    """The one-line ``description`` of built-in scene ``name``."""
    return str(tomllib.loads(builtin_text(name)).get("description", "")).strip()
