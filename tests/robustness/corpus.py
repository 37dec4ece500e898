"""A generated corpus of malformed scene files, by kind (issue 8): each case is the file's bytes, the
key path the error must name, and the kind.  Built from one valid scene that uses every key of
every section, so each key gets every kind of wrong value its check must refuse.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass

#: A TOML date, time and a value of each other type, written raw.
DATE, TIME = "1979-05-27", "07:32:00"


class Raw(str):
    """A value written into the TOML as is (a date, nan, a malformed fragment)."""


def toml_value(x) -> str:
    if isinstance(x, Raw):
        return str(x)
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return json.dumps(x)
    if isinstance(x, (int, float)):
        return repr(x) if x == x and abs(x) != float("inf") else ("nan" if x != x else ("inf" if x > 0 else "-inf"))
    if isinstance(x, list):
        return "[" + ", ".join(toml_value(a) for a in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in x.items()) + " }"
    raise TypeError(x)


def dumps(scene: dict) -> str:
    out = []
    for key, value in scene.items():
        if key in ("camera", "materials"):
            continue
        if key not in ("shapes", "lights"):
            out.append(f"{key} = {toml_value(value)}")
    for section in ("camera", "materials"):
        if section in scene:
            value = scene[section]
            if isinstance(value, dict):
                out.append(f"[{section}]")
                out += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()]
            else:
                out.append(f"{section} = {toml_value(value)}")
    for section in ("shapes", "lights"):
        if section in scene:
            value = scene[section]
            if isinstance(value, list) and all(isinstance(e, dict) for e in value) and value:
                for entry in value:
                    out.append(f"[[{section}]]")
                    out += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in entry.items()]
            else:
                out.append(f"{section} = {toml_value(value)}")
    return "\n".join(out) + "\n"


TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"

BASE = {
    "name": "fuzz",
    "description": "every key of every section",
    "camera": {"type": "perspective", "origin": [0, 1, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40,
               "width": 16, "height": 12},
    "local": {"form": "gooch", "shading": "gouraud", "interpolation": "affine", "lines": True, "crease_angle": 45,
              "gooch": {"cool": [0, 0, 0.4], "warm": [0.4, 0.4, 0], "cool_mix": 0.2, "warm_mix": 0.6}},
    "materials": {"m": {"model": "phong", "kd": 0.4, "ks": 0.3, "exponent": 20, "form": "normalized"},
                  "c": {"model": "blinn-phong", "form": "classic", "kd": 0.4, "ks": 0.2, "exponent": 10,
                        "ka": [0.1, 0.2, 0.3]}},
    "shapes": [
        {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m", "name": "ball"},
        {"type": "rectangle", "to_world": {"scale": 3, "translate": [0, -1, 0]},
         "material": {"model": "lambert", "albedo": [0.5, 0.4, 0.3]}},
        {"type": "torus", "major_radius": 1, "minor_radius": 0.25, "segments": [12, 6],
         "material": {"model": "blinn-phong", "kd": 0.2, "ks": 0.5, "exponent": 40}},
        {"type": "icosphere", "subdivisions": 1,
         "material": {"model": "microfacet", "distribution": "ggx", "alpha": 0.2,
                      "fresnel": {"type": "conductor", "eta": [0.2, 0.4, 1.4], "k": [3, 2.4, 1.6]}}},
        {"type": "mesh", "filename": "tri.obj", "material": {"model": "microfacet", "distribution": "beckmann",
                                                             "alpha": 0.3, "fresnel": {"type": "dielectric", "eta": 1.5}}},
        {"type": "cube", "to_world": [{"scale": 0.2}, {"rotate": {"axis": [0, 1, 0], "angle": 30}}],
         "material": {"model": "microfacet", "roughness": 0.5, "fresnel": {"type": "schlick", "f0": 0.04}}},
    ],
    "lights": [
        {"type": "point", "position": [2, 2, 3], "intensity": [5, 5, 5], "attenuation": [0, 0, 1]},
        {"type": "spot", "position": [0, 4, 0], "target": [0, 0, 0], "intensity": 10, "cutoff_angle": 30,
         "beam_width": 20},
        {"type": "directional", "direction": [0, -1, -1], "irradiance": 1},
        {"type": "area", "shape": "rectangle", "radiance": 2, "to_world": {"translate": [0, 3, 0]}},
        {"type": "area", "shape": "sphere", "radiance": [1, 1, 1], "center": [3, 3, 3], "radius": 0.2},
        {"type": "ambient", "radiance": 0.05},
    ],
}

#: What a number-valued key must refuse in every case (types), then per kind of range.
NOT_A_NUMBER = ["0.5", True, [1], {"a": 1}, Raw(DATE), Raw(TIME), [[0.5]]]
NOT_A_VEC3 = ["0 0 1", [0, 0], [0, 0, 0, 1], [0, "1", 0], [0, True, 0], [[0, 0, 1]], Raw("[0, nan, 1]"),
              Raw("[0, inf, 1]"), 3, Raw(DATE)]
NOT_A_COLOUR = ["0.5", True, [True, 0, 0], [[0.5], [0.5], [0.5]], ["0.04", 0.04, 0.04], [0.1, 0.2],
                Raw("nan"), Raw("inf"), -0.1, {"r": 1}]
NOT_A_STRING = [1, True, [1], {"a": 1}, Raw(DATE)]


@dataclass(frozen=True)
class Case:
    kind: str
    ident: str
    text: bytes
    where: str  # the key path the message must contain ("" for file-level errors)


def _mutate(path: list, value, *, remove=False) -> dict:
    scene = copy.deepcopy(BASE)
    node = scene
    for p in path[:-1]:
        node = node[p]
    if remove:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return scene


def _key_path(path: list) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def scene_cases() -> list[Case]:
    cases: list[Case] = []

    def add(kind, path, value, where=None, ident=None, remove=False):
        text = dumps(_mutate(path, value, remove=remove)).encode()
        cases.append(Case(kind, ident or f"{_key_path(path)}={value!r}"[:80], text,
                          where if where is not None else _key_path(path)))

    # --- types: every key gets the wrong kinds of value -------------------------------------------
    numbers = [["camera", "fov"], ["camera", "width"], ["camera", "height"], ["shapes", 0, "radius"],
               ["shapes", 2, "major_radius"], ["shapes", 2, "minor_radius"], ["shapes", 3, "subdivisions"],
               ["lights", 1, "cutoff_angle"], ["lights", 1, "beam_width"], ["lights", 4, "radius"],
               ["materials", "m", "exponent"], ["shapes", 3, "material", "alpha"],
               ["shapes", 5, "material", "roughness"]]
    for p in numbers:
        for v in NOT_A_NUMBER:
            add("types", p, v)
    vectors = [["camera", "origin"], ["camera", "target"], ["camera", "up"], ["shapes", 0, "center"],
               ["lights", 0, "position"], ["lights", 1, "position"], ["lights", 1, "target"],
               ["lights", 2, "direction"], ["lights", 4, "center"]]
    for p in vectors:
        for v in NOT_A_VEC3:
            add("types", p, v)
    colours = [["lights", 0, "intensity"], ["lights", 2, "irradiance"], ["lights", 3, "radiance"],
               ["lights", 5, "radiance"], ["materials", "m", "kd"], ["materials", "m", "ks"],
               ["shapes", 1, "material", "albedo"], ["shapes", 3, "material", "fresnel", "eta"],
               ["shapes", 3, "material", "fresnel", "k"], ["shapes", 5, "material", "fresnel", "f0"],
               ["shapes", 4, "material", "fresnel", "eta"]]
    for p in colours:
        for v in NOT_A_COLOUR:
            add("types", p, v)
    strings = [["name"], ["description"], ["camera", "type"], ["shapes", 0, "type"], ["lights", 0, "type"],
               ["shapes", 0, "name"], ["materials", "m", "model"], ["materials", "m", "form"],
               ["shapes", 3, "material", "distribution"], ["shapes", 4, "filename"], ["lights", 3, "shape"]]
    for p in strings:
        for v in NOT_A_STRING:
            add("types", p, v)

    # The [local] table (issue 12): how the local renderer draws the scene.
    for p in (["local", "crease_angle"], ["local", "gooch", "cool_mix"], ["local", "gooch", "warm_mix"]):
        for v in NOT_A_NUMBER:
            add("types", p, v)
    for p in (["local", "gooch", "cool"], ["local", "gooch", "warm"], ["materials", "c", "ka"]):
        for v in NOT_A_COLOUR:
            add("types", p, v)
    for p in (["local", "form"], ["local", "shading"], ["local", "interpolation"]):
        for v in NOT_A_STRING:
            add("types", p, v)
    for v in (1, "true", [True], {"a": 1}):
        add("types", ["local", "lines"], v)

    # --- ranges ------------------------------------------------------------------------------------
    for p, bad in ([["camera", "fov"], [0, 180, -5, 1e9]], [["camera", "width"], [0, -1, 100000, 2.5]],
                   [["camera", "height"], [0, 16385]], [["shapes", 0, "radius"], [0, -1]],
                   [["shapes", 2, "minor_radius"], [0, 2]], [["shapes", 2, "segments"], [[2, 6], [12], [12, 6, 1], [5000, 5]]],
                   [["shapes", 3, "subdivisions"], [-1, 9]], [["lights", 1, "cutoff_angle"], [0, 180, 200]],
                   [["lights", 1, "beam_width"], [-1, 35]], [["lights", 0, "intensity"], [-1, [1, -1, 1], 1e16]],
                   [["lights", 0, "attenuation"], [[0, 0, 0], [-1, 0, 1], [1, 1]]], [["lights", 4, "radius"], [0, -2]],
                   [["lights", 2, "direction"], [[0, 0, 0]]], [["materials", "m", "kd"], [1.5, [0.1, 0.2, 2]]],
                   [["materials", "m", "exponent"], [-1]], [["shapes", 3, "material", "alpha"], [0, -0.1]],
                   [["shapes", 3, "material", "fresnel", "eta"], [0, -1.5]],
                   [["shapes", 5, "material", "roughness"], [0]], [["lights", 5, "radiance"], [-0.5]]):
        for v in bad:
            add("ranges", p, v)
    for p, bad in ([["local", "crease_angle"], [0, 180, -10, 1e9]], [["local", "gooch", "cool_mix"], [-0.1, 1.5]],
                   [["local", "gooch", "cool"], [-1, [0, 0, -0.4]]], [["materials", "c", "ka"], [1.5, [0.1, 2, 0.1]]],
                   [["local", "form"], ["clasic", "Gooch", "npr"]], [["local", "shading"], ["smooth"]],
                   [["local", "interpolation"], ["linear", "screen"]]):
        for v in bad:
            add("ranges", p, v)
    add("ranges", ["lights", 1, "target"], [0, 4, 0], ident="spot aimed at itself")
    add("ranges", ["camera", "target"], [0, 1, 5], ident="camera target = origin")
    add("ranges", ["camera", "up"], [0, -1, -5], ident="camera up along the view")
    for tw in ({"scale": 0}, {"scale": [1, 0, 1]}, {"scale": 1e200}, {"scale": 1e-150},
               {"matrix": [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
               {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]},
               {"rotate": {"axis": [0, 0, 0], "angle": 3}}, {"rotate": {"axis": [0, 1, 0]}},
               {"translate": [1e13, 0, 0]}, {"scale": 2, "matrix": [[1, 0, 0, 0]] * 4}, {"spin": 3},
               [{"scale": 2, "translate": [1, 0, 0]}], [], "big", [{"scale": 1e100}, {"scale": 1e100}]):
        add("ranges", ["shapes", 1, "to_world"], tw, ident=f"to_world={tw!r}"[:60])

    # --- structure ---------------------------------------------------------------------------------
    for section in ("camera", "shapes", "lights"):
        add("structure", [section], None, where=section, remove=True, ident=f"missing {section}")
    add("structure", ["shapes"], [], where="shapes", ident="empty shapes")
    add("structure", ["lights"], {"type": "point"}, where="lights", ident="lights as a table")
    add("structure", ["camera"], [1, 2], where="camera", ident="camera as an array")
    add("structure", ["materials"], "m", where="materials", ident="materials as a string")
    add("structure", ["materials", "m"], "phong", where="materials.m", ident="a material as a string")
    add("structure", ["shapes", 0, "material"], "nosuch", where="shapes[0].material", ident="undefined material")
    add("structure", ["shapes", 0, "material"], None, where="shapes[0].material", remove=True, ident="no material")
    add("structure", ["shapes", 0, "type"], None, where="shapes[0].type", remove=True, ident="shape without type")
    add("structure", ["lights", 0, "type"], None, where="lights[0].type", remove=True, ident="light without type")
    add("structure", ["lights", 0, "intensity"], None, where="lights[0].intensity", remove=True,
        ident="point without intensity")
    add("structure", ["shapes", 4, "filename"], None, where="shapes[4].filename", remove=True, ident="mesh w/o file")
    for p, key in ((["camera"], "resolution"), (["shapes", 0], "colour"), (["lights", 0], "power"),
                   (["materials", "m"], "roughness"), (["shapes", 3, "material", "fresnel"], "n"),
                   ([], "version")):
        scene = copy.deepcopy(BASE)
        node = scene
        for q in p:
            node = node[q]
        node[key] = 1
        cases.append(Case("structure", f"unknown key {_key_path(p + [key])}", dumps(scene).encode(),
                          _key_path(p + [key])))
    add("structure", ["shapes", 0, "to_world"], {"scale": 2}, where="shapes[0].to_world", ident="sphere to_world")
    add("structure", ["lights", 3, "radius"], 1, where="lights[3].radius", ident="rectangle light radius")
    add("structure", ["lights", 4, "to_world"], {"scale": 2}, where="lights[4].to_world", ident="sphere light to_world")
    add("structure", ["camera", "scale"], 2, where="camera.scale", ident="perspective with scale")
    add("structure", ["local"], "classic", where="local", ident="local as a string")
    add("structure", ["local", "shadows"], False, where="local.shadows", ident="unknown key in local")
    add("structure", ["local", "gooch", "blue"], 0.4, where="local.gooch.blue", ident="unknown key in local.gooch")
    add("structure", ["local", "form"], "classic", where="local.gooch", ident="gooch colours without form gooch")
    add("structure", ["local", "lines"], False, where="local.crease_angle", ident="crease angle without lines")
    add("structure", ["materials", "m", "ka"], 0.2, where="materials.m.ka", ident="ka on a normalized form")
    add("structure", ["shapes", 2, "material", "alpha"], 0.1, where="shapes[2].material.alpha",
        ident="alpha on blinn-phong")
    add("structure", ["shapes", 5, "material", "alpha"], 0.1, where="shapes[5].material.roughness",
        ident="alpha and roughness")
    add("structure", ["shapes", 4, "material", "model"], "ggx", where="shapes[4].material.distribution",
        ident="ggx alias with another distribution")
    scene = copy.deepcopy(BASE)
    scene["lights"].append({"type": "ambient", "radiance": 1})
    cases.append(Case("structure", "two ambient lights", dumps(scene).encode(), "lights[6]"))
    for v in ("laser", "Point", 3):
        add("structure", ["lights", 0, "type"], v)
    for v in ("sphre", "plane", 1):
        add("structure", ["shapes", 0, "type"], v)
    for v in ("lambertian", "GGX", 7):
        add("structure", ["materials", "m", "model"], v)
    for v in ("orthogonal", 1):
        add("structure", ["camera", "type"], v)

    # --- syntax and encoding (file level) ------------------------------------------------------------
    good = dumps(BASE)
    for ident, text in (("unclosed array", good.replace("[0, 1, 5]", "[0, 1, 5")),
                        ("unclosed table", good.replace("[camera]", "[camera")),
                        ("unclosed string", good.replace('"fuzz"', '"fuzz')),
                        ("duplicate key", good.replace('"fov" = 40', '"fov" = 40\n"fov" = 41')),
                        ("bare words", good + "\nthis is not toml\n"), ("equals only", good + "\n= 3\n"),
                        ("bad escape", good.replace('"fuzz"', '"fu\\qzz"')), ("leading comma", good.replace("[0, 1, 5]", "[, 0, 1, 5]")),
                        ("bad number", good.replace('"fov" = 40', '"fov" = 4.0.0')),
                        ("table redefined", good + "\n[camera]\n"),
                        ("empty file", ""), ("only a comment", "# nothing\n"), ("binary junk", "\x00\x01\x02" * 10),
                        ("array of tables clash", good + "\ncamera = 3\n"),
                        ("inline table newline", good.replace('{ "model"', '{\n"model"', 1))):
        cases.append(Case("syntax", ident, text.encode(), ""))
    for ident, raw in (("latin-1", "name = \"caf\xe9\"\n".encode("latin-1") + good.encode()),
                       ("utf-16", good.encode("utf-16")), ("invalid utf-8", b"\xff\xfe\xfa" + good.encode()),
                       ("nul bytes", good.encode().replace(b"fuzz", b"fu\x00zz")),
                       ("lone surrogate", good.encode() + b"\nx = \"\xed\xa0\x80\"\n"),
                       ("cp1252 quotes", good.encode() + b"\nd = \x93q\x94\n")):
        cases.append(Case("encoding", ident, raw, ""))

    # --- nesting and sizes ---------------------------------------------------------------------------
    for ident, text in (("3000 nested arrays", "x = " + "[" * 3000 + "]" * 3000 + "\n" + good),
                        ("3000 nested tables", "x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n" + good),
                        ("nested to_world", good.replace('"to_world" = { "scale" = 3', '"to_world" = ' + "[" * 200
                                                         + "]" * 200 + '\n"x" = { "scale" = 3')),
                        ("deep material", good.replace('"fresnel" = { "type" = "schlick"', '"fresnel" = '
                                                       + "{a = " * 100 + "1" + "}" * 100 + ', "q" = { "type" = "schlick"'))):
        assert text != good, ident
        cases.append(Case("nesting", ident, text.encode(), ""))
    cases.append(Case("sizes", "17 MB file", (good + "# " + "x" * (17 << 20) + "\n").encode(), ""))
    add("sizes", ["camera", "width"], 100000, ident="width 100000")
    add("sizes", ["shapes", 2, "segments"], [4097, 3], ident="torus segments 4097")
    add("sizes", ["shapes", 3, "subdivisions"], 12, ident="icosphere 12")

    # --- names -------------------------------------------------------------------------------------
    for v in (1, ["a"], {"n": 1}, True):
        add("names", ["name"], v)
    return cases


#: Broken mesh files: (file name, bytes, what the message must say).
BAD_MESHES = [
    ("neg.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                b"element face -1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "neg.ply"),
    ("floats.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                   b"element face 1\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                   b"3 0.5 1 2\n", "floats.ply"),
    ("trunc.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\x00\x00", "trunc.ply"),
    ("junk.ply", bytes(range(256)) * 4, "junk.ply"),
    ("noheader.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n", "noheader.ply"),
    ("badidx.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "badidx.obj"),
    ("badnum.obj", b"v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", "badnum.obj"),
    ("noface.obj", b"v 0 0 0\nv 1 0 0\n", "noface.obj"),
    ("nanvert.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "nanvert.obj"),
    ("empty.obj", b"", "empty.obj"),
    ("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "zero.obj"),
    ("binary.obj", b"\x00\xff" * 100, "binary.obj"),
    ("stl.stl", b"solid x\nendsolid\n", "filename"),
    ("mixed.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2 3\n", "mixed.obj"),
]


def mesh_cases() -> list[Case]:
    out = []
    for name, data, needle in BAD_MESHES:
        text = dumps(_mutate(["shapes", 4, "filename"], name)).encode()
        out.append(Case("meshes", name, text, "shapes[4].filename"))
    return out


def path_cases() -> list[Case]:
    """Scenes whose mesh path is missing, a folder or outside; the file writes are done by the test."""
    out = []
    for ident, fname in (("missing mesh", "nope.obj"), ("mesh is a folder", "folder.obj"),
                         ("absolute missing", "/nonexistent/x.obj"), ("escapes upward", "../../nope.obj"),
                         ("empty name", ""), ("nul in path", "a\x00b.obj")):
        out.append(Case("paths", ident, dumps(_mutate(["shapes", 4, "filename"], fname)).encode(), "shapes[4].filename"))
    return out


def all_cases() -> list[Case]:
    return [c for c in scene_cases() + mesh_cases() + path_cases()]
