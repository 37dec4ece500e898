"""Points of a :class:`~brdfkit.sweep.spec.Spec` → scenes, references and tasks, keyed by content.

A point's key is a SHA-256 over what determines its result: the content hash of the scene the
local renderer draws (:func:`brdfkit.scene.scene_hash`: camera, shapes, materials, lights, mesh
bytes — not names or how the file is written), the local settings, the comparison settings, the
keys of its references, brdfkit's version and :data:`FORMAT`.  A reference's key is the same over
its scene's hash and its settings.  Two points of a file that resolve to the same content are one
task; a finished point whose key is in the results folder is never computed again, whatever else
in the file changed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from brdfkit.effects import Effects
from brdfkit.errors import UserError, did_you_mean, quote

from .spec import Point, Spec, build_model

#: Bumped when a point's result changes meaning (columns, estimator): every point is then recomputed.
FORMAT = 1
#: Characters of a scene hash appended to a reference scene's name, so references of different
#: content (a swept roughness) never share a file in the store.
NAME_HASH_CHARS = 12


@dataclass
class RefJob:
    """One Mitsuba reference to render (or load from the store)."""

    key: str
    scene: Any  # brdfkit Scene, named <scene>-<hash>
    spp: int
    max_depth: int
    seed: int
    switches: dict  # ambient, specular, area_lights, spectral

    def effects(self):
        return Effects(**self.switches)


@dataclass
class PointJob:
    """One point to compute: a local render compared with its reference (and the floor reference)."""

    key: str
    point: Point
    scene: Any  # the local render's Scene
    local: dict  # spp, seed and Effects switches
    compare: dict
    refs: tuple[str, ...]  # (main,) or (main, floor)
    info: dict = field(default_factory=dict)  # columns known before rendering


@dataclass
class Plan:
    spec: Spec
    points: list[PointJob]
    refs: dict[str, RefJob]
    #: points of the file that are the same content as an earlier one
    duplicates: int = 0

    def point_keys(self) -> list[str]:
        return [p.key for p in self.points]


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _model_name(spec: dict | None) -> str:
    if spec is None:
        return "(scene's own)"
    return str(spec.get("model", "?")) + (f"/{spec['distribution']}" if "distribution" in spec else "")


class _Scenes:
    """Builds (and caches) the scenes the points need: source table → overrides → light ring → Scene."""

    def __init__(self, spec: Spec):
        self.spec = spec
        self.sources: dict[str, tuple[dict, Path, str]] = {}
        self.built: dict[str, Any] = {}

    def source(self, entry: str, where: str):
        if entry not in self.sources:
            self.sources[entry] = scene_source(entry, self.spec.base_dir, label=where)
        return self.sources[entry]

    def base(self, point: Point):
        where = f"{self.spec.label}: {point.origin}" if point.origin else self.spec.label
        cache_key = json.dumps([point.scene, point.scene_overrides, point.light_ring], sort_keys=True, default=str)
        if cache_key in self.built:
            return self.built[cache_key]
        from . import paths

        data, base_dir, source = self.source(point.scene, f"{where}: scenes")
        data = copy.deepcopy(data)
        for path, value in point.scene_overrides:
            steps = paths.parse(path, where=f"{where}: scene")
            paths.assign(data, steps, value, where=f"{where}: scene.{path}", what=f"scene {point.scene!r}")
        if point.light_ring is not None:
            data["lights"] = [x for x in data.get("lights", []) if isinstance(x, dict) and x.get("type") == "ambient"]
            data["lights"] += ring_lights(point.light_ring)
        default = Path(point.scene).stem if point.scene.endswith(".toml") else point.scene
        from brdfkit.scene.load import from_dict

        scene = from_dict(copy.deepcopy(data), label=f"{where}: scene {point.scene}", base_dir=base_dir,
                          default_name=default, source=source)
        self.built[cache_key] = scene
        return scene


def ring_lights(ring: dict) -> list[dict]:
    """``count`` point lights evenly on a horizontal circle (``radius`` about ``center``, ``height``
    above it along +y), the first at angle ``phase`` degrees from +x toward +z, sharing ``intensity``."""
    n = ring["count"]
    cx, cy, cz = ring["center"]
    out = []
    for k in range(n):
        phi = math.radians(ring["phase"] + 360.0 * k / n)
        pos = [cx + ring["radius"] * math.cos(phi), cy + ring["height"], cz + ring["radius"] * math.sin(phi)]
        out.append({"type": "point", "position": pos, "intensity": [i / n for i in ring["intensity"]]})
    return out


def _target_shapes(scene, shapes, where: str) -> list[int]:
    if shapes == "all":
        return list(range(len(scene.shapes)))
    names = [s.name for s in scene.shapes]
    out = []
    for i, s in enumerate(shapes):
        if isinstance(s, int):
            if s >= len(scene.shapes):
                raise UserError(f"{where}: model_shapes[{i}]: the scene has {len(scene.shapes)} shapes "
                                f"(indices 0 to {len(scene.shapes) - 1}), got {s}")
            out.append(s)
        else:
            if s not in names:
                raise UserError(f"{where}: model_shapes[{i}]: no shape named {quote(s)}; the scene's shapes: "
                                f"{', '.join(map(repr, names))}")
            out.append(names.index(s))
    return out


def make_plan(spec: Spec) -> Plan:
    """Build every point's scenes and keys (validating each point's scene), deduplicating by content."""
    import brdfkit

    scenes = _Scenes(spec)
    refs: dict[str, RefJob] = {}
    jobs: list[PointJob] = []
    seen: set[str] = set()
    duplicates = 0
    from brdfkit.scene import scene_hash as hash_of

    for point in spec.points:
        where = f"{spec.label}: {point.origin}" if point.origin else spec.label
        base = scenes.base(point)
        targets = _target_shapes(base, point.model_shapes, where)
        local_scene = base
        if point.model is not None:
            local_scene = with_materials(base, build_model(point.model, where=f"{where}: model"), targets)
        ref_spec = point.reference_model if point.reference_model is not None else point.model
        ref_scene = base
        if ref_spec is not None:
            ref_scene = with_materials(base, build_model(ref_spec, where=f"{where}: reference_model"), targets)
        ref_hash = hash_of(ref_scene)
        ref_scene = replace(ref_scene, name=f"{base.name}-{ref_hash[:NAME_HASH_CHARS]}")
        r = point.reference
        switches = {k: r[k] for k in ("ambient", "specular", "area_lights", "spectral")}
        ref_keys = []
        for seed in r["seeds"]:
            key = _digest({"format": FORMAT, "scene": ref_hash, "spp": r["spp"], "max_depth": r["max_depth"],
                           "seed": seed, "effects": switches})[:32]
            ref_keys.append(key)
            if key not in refs:
                refs[key] = RefJob(key=key, scene=ref_scene, spp=r["spp"], max_depth=r["max_depth"], seed=seed,
                                   switches=switches)
        local_hash = hash_of(local_scene)
        key = _digest({"format": FORMAT, "brdfkit": brdfkit.__version__, "scene": local_hash,
                       "local": point.local, "compare": point.compare, "refs": ref_keys})[:32]
        if key in seen:
            duplicates += 1
            continue
        seen.add(key)
        cam = local_scene.camera
        model_spec = point.model if point.model is not None else None
        info = {
            "scene": point.scene,
            "model": _model_name(model_spec),
            "reference_model": _model_name(ref_spec),
            "model_spec": json.dumps(local_scene.shapes[targets[0]].material.to_spec(), sort_keys=True)
            if targets else "",
            "reference_model_spec": json.dumps(ref_scene.shapes[targets[0]].material.to_spec(), sort_keys=True)
            if targets else "",
            "width": int(cam.width), "height": int(cam.height),
            "lights": len(local_scene.lights),
            "local_samples": int(cam.width) * int(cam.height) * int(point.local["spp"]),
            "reference_samples": int(cam.width) * int(cam.height) * int(r["spp"]),
        }
        jobs.append(PointJob(key=key, point=point, scene=local_scene, local=dict(point.local),
                             compare=dict(point.compare), refs=tuple(ref_keys), info=info))
    return Plan(spec=spec, points=jobs, refs=refs, duplicates=duplicates)


def scene_source(entry: str, spec_dir: Path, *, label: str) -> tuple[dict, Path, str]:
    """The parsed TOML table of a scene (a built-in name, or a file relative to ``spec_dir``),
    the folder its mesh files resolve from, and its source string (``builtin:NAME`` or a path)."""
    import os
    import tomllib

    from brdfkit.scene import builtin_names
    from brdfkit.scene.library import builtin_path
    from brdfkit.scene.load import read_scene_text

    if entry in builtin_names() and not entry.endswith(".toml"):
        path = builtin_path(entry)
        source = f"builtin:{entry}"
        text = path.read_text(encoding="utf-8")
    else:
        path = Path(entry)
        path = path if path.is_absolute() else spec_dir / path
        if not os.path.lexists(path) and not entry.endswith(".toml"):
            raise UserError(f"{label}: {quote(entry)}: no such scene file or built-in scene; built-ins: "
                            f"{', '.join(builtin_names())}{did_you_mean(entry, builtin_names())}")
        text = read_scene_text(path, label=f"{label}: {entry}")
        source = str(path.resolve())
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{label}: {entry}: invalid TOML: {err}") from None
    return data, path.parent, source


def with_materials(scene, model, shapes: list[int]):
    """A copy of ``scene`` whose shapes at ``shapes`` have material ``model``."""
    new = [replace(s, material=model) if i in shapes else s for i, s in enumerate(scene.shapes)]
    return replace(scene, shapes=new)
