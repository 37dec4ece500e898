"""scene_hash: changes exactly when something that affects pixels changes."""

from __future__ import annotations

import re

import pytest

from brdfkit.scene import load_scene, loads, scene_hash

BASE = """
name = "h"
description = "hash test"
[camera]
origin = [0, 0, 5]
[materials]
grey = { model = "lambert", albedo = 0.5 }
[[shapes]]
type = "cube"
name = "box"
to_world = { scale = 2, translate = [0, 1, 0] }
material = "grey"
[[shapes]]
type = "mesh"
filename = "tri.obj"
material = "grey"
[[lights]]
type = "point"
position = [0, 3, 3]
intensity = 10
"""

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


@pytest.fixture
def scene_dir(tmp_path):
    (tmp_path / "tri.obj").write_text(TRI)
    return tmp_path


def h(text: str, base_dir) -> str:
    return scene_hash(loads(text, base_dir=base_dir))


def test_hash_is_a_sha256_hex_digest_and_stable(scene_dir):
    a = h(BASE, scene_dir)
    assert re.fullmatch(r"[0-9a-f]{64}", a)
    assert h(BASE, scene_dir) == a


@pytest.mark.parametrize("old, new", [
    ('name = "h"', 'name = "other"'),
    ('description = "hash test"', 'description = "said differently"'),
    ('name = "box"', 'name = "crate"'),
    ('material = "grey"\n[[shapes]]', 'material = { model = "lambert", albedo = [0.5, 0.5, 0.5] }\n[[shapes]]'),
    ("to_world = { scale = 2, translate = [0, 1, 0] }", "to_world = [ { scale = 2 }, { translate = [0, 1, 0] } ]"),
    ("intensity = 10", "intensity = [10, 10, 10]"),
    ("intensity = 10", "intensity = 10.0"),
    ("origin = [0, 0, 5]", "origin = [0, 0, 5]\ntarget = [0, 0, 0]"),  # the default, written out
], ids=["scene name", "description", "shape name", "named vs inline material", "table vs steps",
        "grey vs RGB", "int vs float", "explicit default"])
def test_hash_ignores_what_does_not_affect_pixels(scene_dir, old, new):
    assert old in BASE
    assert h(BASE.replace(old, new, 1), scene_dir) == h(BASE, scene_dir)


@pytest.mark.parametrize("old, new", [
    ("origin = [0, 0, 5]", "origin = [0, 0, 6]"),
    ("origin = [0, 0, 5]", "origin = [0, 0, 5]\nwidth = 255"),
    ("albedo = 0.5", "albedo = 0.51"),
    ("scale = 2,", "scale = 2.001,"),
    ("intensity = 10", "intensity = [10, 10, 9]"),
    ("intensity = 10", "intensity = 10\nattenuation = [1, 0, 1]"),
    ('type = "cube"', 'type = "rectangle"'),
], ids=["camera", "resolution", "material", "transform", "light colour", "attenuation", "shape kind"])
def test_hash_changes_with_what_affects_pixels(scene_dir, old, new):
    assert old in BASE
    assert h(BASE.replace(old, new, 1), scene_dir) != h(BASE, scene_dir)


def test_hash_follows_mesh_file_bytes_not_its_path(scene_dir):
    before = h(BASE, scene_dir)
    (scene_dir / "sub").mkdir()
    (scene_dir / "sub" / "copy.obj").write_text(TRI)
    assert h(BASE.replace("tri.obj", "sub/copy.obj"), scene_dir) == before
    (scene_dir / "tri.obj").write_text(TRI.replace("v 0 1 0", "v 0 2 0"))
    assert h(BASE, scene_dir) != before


def test_builtin_hashes_are_distinct():
    from brdfkit.scene import builtin_names

    hashes = {scene_hash(load_scene(n)) for n in builtin_names()}
    assert len(hashes) == len(builtin_names())
