"""Sweep files (TOML) → a validated :class:`Spec` and its points.

The format is documented key by key in ``docs/sweeps.md``.  The file's sections (``[model]``,
``[scene]``, ``[local]``, …) give one configuration; ``[grid]`` tables (every combination of their
axes) and ``[[points]]`` (one configuration each) override it at key paths
(:mod:`brdfkit.sweep.paths`), and every point is checked as if it had been written out in full:
every mistake is a :class:`~brdfkit.errors.UserError` naming the file, the key path (and the
point), the value and what is allowed, before anything is rendered.  Unknown keys are errors.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfkit.compare.metrics import metric_name
from brdfkit.effects import Effects
from brdfkit.errors import UserError, did_you_mean, quote
from brdfkit.io import parse_toml, read_toml_text
from brdfkit.params import check_rgb, finite_or_inf, show
from brdfkit.render.moments import MAX_SPP

from . import paths

TOP_KEYS = ("name", "description", "scenes", "model_shapes", "model", "reference_model", "scene", "light_ring",
            "local", "reference", "compare", "grid", "points", "plots")
#: Sections a grid axis or a point may override (``scenes`` picks the scene itself).
OVERRIDABLE = ("scenes", "model", "reference_model", "model_shapes", "scene", "light_ring", "local", "reference",
               "compare")
LOCAL_KEYS = ("spp", "seed")  # + every Effects switch
REFERENCE_KEYS = ("spp", "max_depth", "seeds", "ambient", "specular", "area_lights", "spectral")
#: Effects switches that only Mitsuba honours: they belong to [reference], not [local].
MITSUBA_ONLY = ("spectral",)
COMPARE_KEYS = ("metrics", "exposure", "mask")
LIGHT_RING_KEYS = ("count", "radius", "height", "center", "intensity", "phase")
PLOT_KEYS = ("x", "metrics", "series", "logx", "logy")
MASKS = ("coverage", "all")

#: Local-render defaults (the report's local variants use 64; a sweep point is one render of many).
DEFAULT_LOCAL = {"spp": 16, "seed": 7}
#: Reference defaults: full light transport like the report; two seeds, so every metric has a noise floor.
DEFAULT_REFERENCE = {"spp": 256, "max_depth": -1, "seeds": [0, 1], "ambient": True, "specular": True,
                     "area_lights": True, "spectral": False}
DEFAULT_METRICS = ["flip_ldr", "ssim", "delta_e2000", "psnr", "relmse"]
DEFAULT_COMPARE = {"metrics": DEFAULT_METRICS, "exposure": "auto", "mask": "coverage"}
DEFAULT_LIGHT_RING = {"radius": 4.0, "height": 4.0, "center": [0.0, 0.0, 0.0], "phase": 0.0}

#: Largest sweep file read (bytes); a sweep is a page of TOML.
MAX_SPEC_BYTES = 1 << 20
#: Most points one sweep may expand to: keeps a typo (an axis of 10 000 values squared) from
#: planning millions of renders.
MAX_POINTS = 100_000
#: Most lights a light ring may place.
MAX_RING_LIGHTS = 256


@dataclass
class Point:
    """One configuration of the sweep, fully resolved (base sections with its overrides applied)."""

    index: int
    #: where it comes from, for error messages: ``grid[0]: model.exponent[2], scenes[0]`` or ``points[3]``
    origin: str
    #: the overrides that made it: path → value (the point's own parameters)
    overrides: dict[str, Any]
    scene: str
    model_shapes: Any
    model: dict | None
    reference_model: dict | None
    scene_overrides: list[tuple[str, Any]]
    light_ring: dict | None
    local: dict
    reference: dict
    compare: dict

    def value(self, path: str) -> Any:
        """The resolved value at ``path`` (``model.exponent``, ``local.spp``, ``scene.camera.width``)."""
        steps = paths.parse(path, where="path")
        root, rest = steps[0], steps[1:]
        if root == "scenes":
            return self.scene
        if root == "scene":
            for p, v in reversed(self.scene_overrides):
                if p == paths.text(rest):
                    return v
            return None
        section = getattr(self, str(root), None)
        return paths.get(section, rest) if rest else section


@dataclass
class Spec:
    label: str
    base_dir: Path
    name: str
    description: str
    points: list[Point]
    #: the paths the grids and points vary, in order of appearance (the table's parameter columns)
    axes: list[str]
    plots: list[dict]
    text: str = ""
    #: points dropped because another point of the file is the very same configuration
    duplicates: int = 0
    base: dict = field(default_factory=dict)


# --- reading ------------------------------------------------------------------------------------------


def example_names() -> list[str]:
    """The built-in example sweeps (``brdfkit/sweep/examples/*.toml``, shipped as package data), by name."""
    from importlib import resources

    folder = resources.files("brdfkit.sweep.examples")
    return sorted(p.name[:-len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def example_path(name: str) -> Path:
    """The file of the built-in example sweep ``name``."""
    from importlib import resources

    if name not in example_names():
        raise UserError(f"sweep {name!r}: no such file, and not a built-in example sweep "
                        f"({', '.join(example_names())}; brdfkit sweep --list)")
    return Path(str(resources.files("brdfkit.sweep.examples") / f"{name}.toml"))


def example_description(name: str) -> str:
    """The ``description`` of a built-in example sweep (one line)."""
    return str(parse_toml(example_path(name).read_text(), label=name, what="sweep file").get("description", ""))


def load_spec(path: str | Path) -> Spec:
    """Read and validate the sweep file at ``path``, or the built-in example sweep of that name."""
    text = str(path)
    if not text.endswith(".toml") and "/" not in text:  # a bare word: a file here, else an example's name
        try:
            here = Path(text).exists()
        except OSError:  # a name the file system cannot hold (too long): not a file here
            here = False
        if not here:
            path = example_path(text)
    path = Path(path)
    label = str(path)
    text = read_toml_text(path, what="sweep file", max_bytes=MAX_SPEC_BYTES, label=label)
    return loads_spec(text, label=label, base_dir=path.parent, default_name=path.stem)


def loads_spec(text: str, *, label: str = "<sweep>", base_dir: str | Path = ".", default_name: str = "sweep") -> Spec:
    """Parse and validate sweep TOML ``text``; scene paths resolve relative to ``base_dir``."""
    data = parse_toml(text, label=label, what="sweep file")
    spec = from_dict(data, label=label, base_dir=Path(base_dir), default_name=default_name)
    spec.text = text
    return spec


def _err(label: str, where: str, msg: str) -> UserError:
    return UserError(f"{label}: {where}: {msg}" if where else f"{label}: {msg}")


def _table(label: str, where: str, x, allowed: tuple[str, ...]) -> dict:
    if not isinstance(x, dict):
        raise _err(label, where, f"expected a table, got {show(x)}")
    for k in x:
        if k not in allowed:
            raise _err(label, f"{where}.{k}" if where else k, f"unknown key; allowed: {', '.join(allowed)}"
                                                              f"{did_you_mean(k, allowed)}")
    return x


def from_dict(data: dict, *, label: str, base_dir: Path, default_name: str = "sweep") -> Spec:
    _table(label, "", data, TOP_KEYS)
    name = data.get("name", default_name)
    description = data.get("description", "")
    for key, v in (("name", name), ("description", description)):
        if not isinstance(v, str):
            raise _err(label, key, f"expected a string, got {show(v)}")
    if not name or any(c in name for c in "/\\") or name in (".", ".."):
        raise _err(label, "name", f"expected a non-empty name without slashes (it names the results folder), "
                                  f"got {show(name)}")
    if "scenes" not in data:
        raise _err(label, "scenes", "required key is missing; e.g. scenes = [\"sphere-point\"] "
                                    f"(built-ins: {', '.join(_builtin_names())})")
    base = {
        "scenes": data["scenes"],
        "model_shapes": data.get("model_shapes", "all"),
        "model": data.get("model"),
        "reference_model": data.get("reference_model"),
        "scene": [],
        "light_ring": data.get("light_ring"),
        "local": {**DEFAULT_LOCAL, **_table(label, "local", data.get("local", {}), _local_keys())},
        "reference": {**DEFAULT_REFERENCE, **_table(label, "reference", data.get("reference", {}), REFERENCE_KEYS)},
        "compare": {**copy.deepcopy(DEFAULT_COMPARE), **_table(label, "compare", data.get("compare", {}), COMPARE_KEYS)},
    }
    for key in ("model", "reference_model", "light_ring"):
        if base[key] is not None and not isinstance(base[key], dict):
            raise _err(label, key, f"expected a table, got {show(base[key])}")
    if base["light_ring"] is not None:
        _table(label, "light_ring", base["light_ring"], LIGHT_RING_KEYS)
    scene_over = data.get("scene", {})
    if not isinstance(scene_over, dict):
        raise _err(label, "scene", f"expected a table of scene key paths, e.g. \"camera.width\" = 64, got {show(scene_over)}")
    for path, value, origin in paths.flatten(scene_over, where="scene"):
        paths.parse(path, where=f"{label}: {origin}")
        base["scene"].append((path, value))
    scenes = base["scenes"]
    if not (isinstance(scenes, list) and scenes and all(isinstance(s, str) and s for s in scenes)):
        raise _err(label, "scenes", f"expected an array of one or more scene names or .toml paths, got {show(scenes)}")

    # The grids and points: lists of (origin, [(path, value, origin-of-value)]).
    configs: list[tuple[str, list[tuple[str, Any, str]]]] = []
    axes: list[str] = []
    grids = data.get("grid", [])
    if isinstance(grids, dict):
        grids = [grids]
        grid_names = ["grid"]
    elif isinstance(grids, list) and all(isinstance(g, dict) for g in grids):
        grid_names = [f"grid[{i}]" for i in range(len(grids))]
    else:
        raise _err(label, "grid", f"expected a [grid] table or [[grid]] tables, got {show(grids)}")
    total = 0
    for gname, grid in zip(grid_names, grids):
        leaves = paths.flatten(grid, where=gname, leaves_are_arrays=True, label=label)
        if not leaves:
            raise _err(label, gname, "expected at least one axis, e.g. \"model.exponent\" = [10, 50, 200]")
        for path, values, origin in leaves:
            _check_override_path(label, origin, path)
            if path not in axes:
                axes.append(path)
        n = math.prod(len(v) for _, v, _ in leaves)
        total += n
        if total > MAX_POINTS:
            raise _err(label, gname, f"the sweep expands to more than {MAX_POINTS} points")
        for combo in itertools.product(*[list(enumerate(v)) for _, v, _ in leaves]):
            where = ", ".join(f"{p}[{i}]" for (p, _, _), (i, _) in zip(leaves, combo))
            configs.append((f"{gname}: {where}", [(p, val, f"{org}[{i}]")
                                                  for (p, _, org), (i, val) in zip(leaves, combo)]))
    raw_points = data.get("points", [])
    if not (isinstance(raw_points, list) and all(isinstance(p, dict) for p in raw_points)):
        raise _err(label, "points", f"expected [[points]] tables, got {show(raw_points)}")
    for i, pt in enumerate(raw_points):
        leaves = paths.flatten(pt, where=f"points[{i}]")
        for path, _, origin in leaves:
            _check_override_path(label, origin, path)
            if path not in axes:
                axes.append(path)
        configs.append((f"points[{i}]", leaves))
    if not configs:
        configs.append(("", []))

    points: list[Point] = []
    for origin, overrides in configs:
        points.extend(_resolve(label, base, origin, overrides, len(points)))
        if len(points) > MAX_POINTS:
            raise _err(label, "", f"the sweep expands to more than {MAX_POINTS} points")
    if len({p.scene for p in points}) > 1 and "scenes" not in axes:
        axes.insert(0, "scenes")
    plots = _plots(label, data.get("plots", []), axes, points)
    return Spec(label=label, base_dir=base_dir, name=name, description=description, points=points, axes=axes,
                plots=plots, base=base)


def _local_keys() -> tuple[str, ...]:
    return LOCAL_KEYS + tuple(k for k in Effects.__dataclass_fields__ if k not in MITSUBA_ONLY)


def _check_override_path(label: str, origin: str, path: str) -> None:
    steps = paths.parse(path, where=f"{label}: {origin}")
    root = steps[0]
    if root not in OVERRIDABLE:
        raise _err(label, origin, f"{path}: cannot be varied; a path starts with one of {', '.join(OVERRIDABLE)}")
    if root == "scene" and len(steps) == 1:
        raise _err(label, origin, "scene: give a key path inside the scene, e.g. scene.camera.width")
    if root in ("scenes", "model_shapes") and len(steps) > 1:
        raise _err(label, origin, f"{path}: {root} takes a whole value, not a key path below it")
    allowed = {"local": _local_keys(), "reference": REFERENCE_KEYS, "compare": COMPARE_KEYS,
               "light_ring": LIGHT_RING_KEYS}.get(str(root))
    if allowed is not None and len(steps) > 1 and steps[1] not in allowed:
        raise _err(label, origin, f"{path}: unknown key {quote(steps[1])} of [{root}]; allowed: {', '.join(allowed)}"
                                  f"{did_you_mean(steps[1], allowed)}")
    if root == "compare" and len(steps) > 1 and steps[1] == "metrics":
        raise _err(label, origin, "compare.metrics: the metrics are the table's columns, the same for every "
                                  "point; set them in [compare]")


def _resolve(label: str, base: dict, origin: str, overrides: list[tuple[str, Any, str]], start: int) -> list[Point]:
    """The point(s) of one grid combination or [[points]] entry: one per scene it runs on."""
    sections = copy.deepcopy({k: v for k, v in base.items()})
    scene_over = list(sections.pop("scene"))
    scenes = sections.pop("scenes")
    where = f"{label}: {origin}" if origin else label
    ordered = sorted(overrides, key=lambda o: paths.apply_order(paths.parse(o[0], where=where)))
    for path, value, org in ordered:
        steps = paths.parse(path, where=where)
        root = steps[0]
        if root == "scenes":
            scenes = value if isinstance(value, list) else [value]
            if not (scenes and all(isinstance(s, str) and s for s in scenes)):
                raise _err(label, org, f"expected a scene name or .toml path, got {show(value)}")
            continue
        if root == "scene":
            scene_over.append((paths.text(steps[1:]), value))
            continue
        if len(steps) == 1:
            sections[root] = copy.deepcopy(value)
            continue
        if sections.get(root) is None:
            if root in ("model", "reference_model"):
                raise _err(label, org, f"{path}: the file has no [{root}] table to set {paths.text(steps[1:])} "
                                       f"in; add one (with its model = ...), or vary the scene's own material "
                                       f"with scene.shapes[0].material.{paths.text(steps[1:])}")
            sections[root] = {}
        if not isinstance(sections[root], dict):
            raise _err(label, org, f"{path}: [{root}] is {show(sections[root])}, not a table")
        paths.assign(sections[root], steps[1:], value, where=f"{label}: {org}", what=f"[{root}]")
    pwhere = f"{where}" if origin else label
    local = _check_local(pwhere, sections["local"])
    reference = _check_reference(pwhere, sections["reference"])
    compare = _check_compare(pwhere, sections["compare"])
    ring = _check_ring(pwhere, sections["light_ring"])
    for key in ("model", "reference_model"):
        if sections[key] is not None:
            if not isinstance(sections[key], dict):
                raise UserError(f"{pwhere}: {key}: expected a table like {{ model = \"ggx\", roughness = 0.3 }}, "
                                f"got {show(sections[key])}")
            build_model(sections[key], where=f"{pwhere}: {key}")
    shapes = sections["model_shapes"]
    if not (shapes == "all" or (isinstance(shapes, list) and shapes
                                and all(isinstance(s, str) or (isinstance(s, int) and not isinstance(s, bool)
                                                               and s >= 0) for s in shapes))):
        raise UserError(f"{pwhere}: model_shapes: expected \"all\" or an array of shape indices (from 0) or "
                        f"names, got {show(shapes)}")
    own = {p: v for p, v, _ in overrides}
    return [Point(index=start + i, origin=origin, overrides=own, scene=s, model_shapes=shapes,
                  model=sections["model"], reference_model=sections["reference_model"], scene_overrides=scene_over,
                  light_ring=ring, local=local, reference=reference, compare=compare)
            for i, s in enumerate(scenes)]


def _int(where: str, key: str, v, lo: int, hi: int | None = None, extra: tuple[int, ...] = ()) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or (v not in extra and (v < lo or (hi is not None and v > hi))):
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        allowed += "".join(f" or {e}" for e in extra)
        raise UserError(f"{where}: {key}: expected an integer {allowed}, got {show(v)}")
    return v


def _check_local(where: str, local: dict) -> dict:
    if not isinstance(local, dict):
        raise UserError(f"{where}: local: expected a table, got {show(local)}")
    _table(where, "local", local, _local_keys())
    out = {"spp": _int(where, "local.spp", local["spp"], 1, MAX_SPP),
           "seed": _int(where, "local.seed", local["seed"], 0, (1 << 32) - 1)}
    switches = {k: v for k, v in local.items() if k not in LOCAL_KEYS}
    try:
        Effects(**switches)
    except UserError as err:
        raise UserError(f"{where}: local.{str(err).removeprefix('effects.')}") from None
    out.update(switches)
    return out


def _check_reference(where: str, ref: dict) -> dict:
    if not isinstance(ref, dict):
        raise UserError(f"{where}: reference: expected a table, got {show(ref)}")
    _table(where, "reference", ref, REFERENCE_KEYS)
    out = {"spp": _int(where, "reference.spp", ref["spp"], 2, MAX_SPP),
           "max_depth": _int(where, "reference.max_depth", ref["max_depth"], 1, None, (-1,))}
    seeds = ref["seeds"]
    if not (isinstance(seeds, list) and 1 <= len(seeds) <= 2 and len(set(map(str, seeds))) == len(seeds)):
        raise UserError(f"{where}: reference.seeds: expected 1 or 2 different seeds (the second gives every "
                        f"metric's noise floor), got {show(seeds)}")
    out["seeds"] = [_int(where, f"reference.seeds[{i}]", s, 0, (1 << 24) - 1) for i, s in enumerate(seeds)]
    for k in ("ambient", "specular", "area_lights", "spectral"):
        if not isinstance(ref[k], bool):
            raise UserError(f"{where}: reference.{k}: expected true or false, got {show(ref[k])}")
        out[k] = ref[k]
    return out


def _check_compare(where: str, cmp: dict) -> dict:
    if not isinstance(cmp, dict):
        raise UserError(f"{where}: compare: expected a table, got {show(cmp)}")
    _table(where, "compare", cmp, COMPARE_KEYS)
    metrics = cmp["metrics"]
    if not (isinstance(metrics, list) and metrics and all(isinstance(m, str) for m in metrics)):
        raise UserError(f"{where}: compare.metrics: expected an array of metric names, got {show(metrics)}")
    metrics = [metric_name(m, option=f"{where}: compare.metrics[{i}]") for i, m in enumerate(metrics)]
    if len(set(metrics)) != len(metrics):
        raise UserError(f"{where}: compare.metrics: a metric is listed twice: {show(metrics)}")
    exposure = cmp["exposure"]
    if exposure != "auto" and (isinstance(exposure, bool) or not isinstance(exposure, (int, float))
                               or not math.isfinite(finite_or_inf(exposure))):
        raise UserError(f"{where}: compare.exposure: expected \"auto\" or a number of stops, got {show(exposure)}")
    if cmp["mask"] not in MASKS:
        raise UserError(f"{where}: compare.mask: expected one of {', '.join(map(repr, MASKS))}, got {show(cmp['mask'])}")
    return {"metrics": list(metrics), "exposure": exposure if exposure == "auto" else float(exposure),
            "mask": cmp["mask"]}


def _number(where: str, key: str, v, lo: float = -math.inf, lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(finite_or_inf(v)) or v < lo \
            or (lo_open and v == lo):
        rel = ("> " if lo_open else ">= ") + f"{lo:g}" if lo != -math.inf else "finite"
        raise UserError(f"{where}: {key}: expected a number {rel}, got {show(v)}")
    return float(v)


def _check_ring(where: str, ring) -> dict | None:
    if ring is None:
        return None
    if not isinstance(ring, dict):
        raise UserError(f"{where}: light_ring: expected a table, got {show(ring)}")
    _table(where, "light_ring", ring, LIGHT_RING_KEYS)
    r = {**DEFAULT_LIGHT_RING, **ring}
    for key in ("count", "intensity"):
        if key not in r:
            raise UserError(f"{where}: light_ring.{key}: required key is missing")
    out = {"count": _int(where, "light_ring.count", r["count"], 1, MAX_RING_LIGHTS),
           "radius": _number(where, "light_ring.radius", r["radius"], 0.0, lo_open=True),
           "height": _number(where, "light_ring.height", r["height"]),
           "phase": _number(where, "light_ring.phase", r["phase"])}
    c = r["center"]
    if not (isinstance(c, list) and len(c) == 3):
        raise UserError(f"{where}: light_ring.center: expected 3 numbers, got {show(c)}")
    out["center"] = [_number(where, f"light_ring.center[{i}]", x) for i, x in enumerate(c)]
    try:  # a colour, parsed where every colour is (brdfkit.params.check_rgb)
        out["intensity"] = list(check_rgb("light_ring.intensity", r["intensity"]))
    except ValueError as err:
        raise UserError(f"{where}: {err} (total W/sr, split between the lights)") from None
    return out


def _plots(label: str, raw, axes: list[str], points: list[Point]) -> list[dict]:
    if not (isinstance(raw, list) and all(isinstance(p, dict) for p in raw)):
        raise _err(label, "plots", f"expected [[plots]] tables, got {show(raw)}")
    out = []
    metrics = points[0].compare["metrics"] if points else DEFAULT_METRICS
    for i, p in enumerate(raw):
        where = f"plots[{i}]"
        _table(label, where, p, PLOT_KEYS)
        if "x" not in p:
            raise _err(label, f"{where}.x", f"required key is missing; the sweep varies: {', '.join(axes) or 'nothing'}")
        if p["x"] not in axes:
            raise _err(label, f"{where}.x", f"expected one of the paths the sweep varies ({', '.join(axes) or 'none'}), "
                                            f"got {show(p['x'])}")
        ms = p.get("metrics", metrics)
        if not (isinstance(ms, list) and ms and all(isinstance(m, str) for m in ms)):
            raise _err(label, f"{where}.metrics", f"expected an array of the compared metrics "
                                                  f"({', '.join(metrics)}), got {show(ms)}")
        ms = [metric_name(m, option=f"{label}: {where}.metrics[{j}]", among=metrics) for j, m in enumerate(ms)]
        series = p.get("series")
        if series is not None:
            series = [series] if isinstance(series, str) else series
            if not (isinstance(series, list) and all(s in axes and s != p["x"] for s in series)):
                raise _err(label, f"{where}.series", f"expected paths the sweep varies other than x "
                                                     f"({', '.join(a for a in axes if a != p['x'])}), got {show(p['series'])}")
        for k in ("logx", "logy"):
            if k in p and not isinstance(p[k], bool):
                raise _err(label, f"{where}.{k}", f"expected true or false, got {show(p[k])}")
        out.append({"x": p["x"], "metrics": list(ms), "series": series, "logx": p.get("logx"),
                    "logy": p.get("logy", False)})
    return out


def _builtin_names() -> list[str]:
    from brdfkit.scene import builtin_names

    return builtin_names()


def build_model(spec: dict, *, where: str):
    """A BRDF from its spec; a :class:`UserError` naming ``where`` for a bad one."""
    from brdfkit.brdf import from_spec

    try:
        return from_spec(spec, where=where)
    except UserError:
        raise
    except ValueError as err:
        raise UserError(str(err)) from None
