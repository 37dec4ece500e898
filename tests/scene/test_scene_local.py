"""A scene file's ``[local]`` table: how the local renderer draws the scene (form, shading,
interpolation, NPR lines).  It is checked like every other key, written back by ``dumps``, and left
out of the content hash (no reference depends on it)."""

from __future__ import annotations

import pytest

from brdfkit.effects import Effects
from brdfkit.errors import UserError
from brdfkit.npr import Gooch
from brdfkit.plan import plan
from brdfkit.scene import dumps, loads, scene_hash
from scenes import tiny_scene_toml


def _with_local(table: str) -> str:
    return tiny_scene_toml() + "\n[local]\n" + table + "\n"


def test_local_table_reaches_the_local_renderers_switches():
    s = loads(_with_local('form = "gooch"\nshading = "gouraud"\ninterpolation = "affine"\nlines = true\n'
                          'crease_angle = 40\ngooch = { cool = [0, 0, 0.5], warm_mix = 0.1 }'))
    fx = plan(s).local_effects()
    assert (fx.form, fx.shading, fx.interpolation, fx.lines, fx.crease_angle_deg) == ("gooch", "gouraud", "affine",
                                                                                     True, 40.0)
    assert fx.gooch == Gooch(cool=(0.0, 0.0, 0.5), warm_mix=0.1)
    assert not s.gi_counterpart and not fx.gi_counterpart
    # Changes given by a caller (the command line) win over the file.
    assert plan(s).local_effects(shading="flat").shading == "flat"
    plain = loads(tiny_scene_toml())
    assert plain.local == {} and plain.gi_counterpart and plan(plain).local_effects() == Effects(shadows=False)


def test_local_table_round_trips_and_does_not_change_the_hash():
    s = loads(_with_local('form = "classic"\nshading = "flat"'))
    again = loads(dumps(s))
    assert again.local == s.local == {"form": "classic", "shading": "flat"}
    assert scene_hash(s) == scene_hash(loads(tiny_scene_toml()))
    g = loads(_with_local('form = "gooch"\nlines = true\ngooch = { warm = 0.5 }'))
    assert loads(dumps(g)).local == g.local


@pytest.mark.parametrize("table, message", [
    ('form = "clasic"', "local.form: expected one of 'physical', 'classic', 'gooch', got 'clasic'"),
    ("form = 1", "local.form: expected one of 'physical', 'classic', 'gooch', got 1"),
    ('shading = "smooth"', "local.shading: expected one of 'flat', 'gouraud', 'phong', got 'smooth'"),
    ('interpolation = "linear"', "local.interpolation: expected one of 'perspective', 'affine', got 'linear'"),
    ("lines = 1", "local.lines: expected true or false, got 1"),
    ("lines = true\ncrease_angle = 0", "local.crease_angle: expected a number in (0, 180), got 0"),
    ('lines = true\ncrease_angle = "45"', "local.crease_angle: expected a number in (0, 180), got '45'"),
    ("crease_angle = 30", "local.crease_angle: only with lines = true"),
    ("gooch = { cool = 0.2 }", "local.gooch: only with form = 'gooch' (form is 'physical')"),
    ('form = "gooch"\ngooch = { cold = 0.2 }', "local.gooch.cold: unknown key; allowed: cool, warm, cool_mix, warm_mix"),
    ('form = "gooch"\ngooch = { cool = -1 }', "local.gooch.cool: expected 3 numbers ≥ 0 (or one, for grey), got -1"),
    ('form = "gooch"\ngooch = { warm_mix = 2 }', "local.gooch.warm_mix: expected a number in [0, 1], got 2"),
    ('form = "gooch"\ngooch = 3', "local.gooch: expected a table"),
    ("shadows = false", "local.shadows: unknown key; allowed: form, shading, interpolation, lines, crease_angle, gooch"),
])
def test_bad_local_values_name_file_key_value_and_what_is_allowed(table, message):
    with pytest.raises(UserError) as err:
        loads(_with_local(table), label="s.toml")
    assert str(err.value).startswith("s.toml: " + message), str(err.value)


def test_local_must_be_a_table():
    with pytest.raises(UserError, match=r"s.toml: local: expected a table \(\[local\]\)"):
        loads('local = "classic"\n' + tiny_scene_toml(), label="s.toml")
