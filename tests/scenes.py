"""The tiny scene the loader, renderer, store and report tests share (imported by them and by conftest).

One sphere seen from +z, optionally a ground plane, one light: each test file states only what it
varies.
"""

from __future__ import annotations

_POINT = """
[[lights]]
type = "point"
position = [2, 2, 4]
intensity = {intensity}
"""

_AREA = """
[[lights]]
type = "area"
shape = "rectangle"
radiance = [8, 8, 8]
to_world = {{ scale = 0.5, rotate = {{ axis = [1, 0, 0], angle = 90 }}, translate = [0.5, 2, 0.5] }}
"""

_GROUND = """
[[shapes]]
type = "rectangle"
to_world = {{ scale = 3, rotate = {{ axis = [1, 0, 0], angle = -90 }}, translate = [0, -{radius}, 0] }}
material = {ground}
"""


def tiny_scene_toml(*, name: str | None = "tiny", description: str | None = None, width: int = 20,
                    height: int = 12, radius: float = 1, material: str = '{ model = "lambert", albedo = 0.5 }',
                    ground: str | None = None, light: str = "point", intensity="[20, 20, 20]") -> str:
    """A small scene: a sphere of ``radius`` at the origin seen from +z, a ``light`` ("point" or
    "area") above it, and a ground plane of material ``ground`` below it when given (TOML text)."""
    head = (f'name = "{name}"\n' if name is not None else "") + (
        f'description = "{description}"\n' if description is not None else "")
    text = head + f"""
[camera]
origin = [0, 0.5, 4]
target = [0, 0, 0]
fov = 40
width = {width}
height = {height}

[[shapes]]
type = "sphere"
radius = {radius}
material = {material}
"""
    if ground is not None:
        text += _GROUND.format(radius=radius, ground=ground)
    text += _POINT.format(intensity=intensity) if light == "point" else _AREA.format()
    return text
