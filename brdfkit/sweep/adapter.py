"""The one place the sweep calls the rest of brdfkit: scenes, renderers, the reference store, compare.

The redesign (issue 7) is moving some of these names (the references module splits into moments
and store); a rename is then a change to this file only.  Everything here runs in whichever
process calls it: the sweep's client (scenes, the store) or a Dask worker (renders, comparisons).
Mitsuba is imported only through :func:`brdfkit.backend.mitsuba`, which picks the variant and
the libLLVM before Dr.Jit loads.
"""

from __future__ import annotations

import copy
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from brdfkit.errors import UserError, did_you_mean, quote


# --- backend --------------------------------------------------------------------------------------


def mitsuba():
    """The ``mitsuba`` module with brdfkit's variant set (brdfkit's own backend logic)."""
    from brdfkit.backend import mitsuba as _mitsuba

    return _mitsuba()


def backend_choice():
    """What :mod:`brdfkit.backend` chose (variant, libLLVM, reasons)."""
    from brdfkit.backend import choose

    return choose()


def set_thread_count(threads: int | None) -> int:
    """Set Dr.Jit's thread pool size (``None``: leave Dr.Jit's default); return the size in use."""
    mitsuba()
    import drjit as dr

    if threads is not None:
        dr.set_thread_count(int(threads))
    return int(dr.thread_count())


def versions() -> dict[str, str]:
    import brdfkit

    mi = mitsuba()
    import drjit as dr

    return {"brdfkit": brdfkit.__version__, "mitsuba": mi.__version__, "drjit": dr.__version__,
            "variant": mi.variant()}


# --- scenes -------------------------------------------------------------------------------------------


def builtin_scene_names() -> list[str]:
    from brdfkit.scene import builtin_names

    return builtin_names()


def scene_source(entry: str, spec_dir: Path, *, label: str) -> tuple[dict, Path, str]:
    """The parsed TOML table of a scene (a built-in name, or a file relative to ``spec_dir``),
    the folder its mesh files resolve from, and its source string (``builtin:NAME`` or a path)."""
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


def build_scene(data: dict, *, label: str, base_dir: Path, default_name: str, source: str):
    """A validated :class:`~brdfkit.scene.model.Scene` from a (possibly overridden) scene table."""
    from brdfkit.scene.load import from_dict

    return from_dict(copy.deepcopy(data), label=label, base_dir=base_dir, default_name=default_name,
                     source=source)


def scene_hash(scene) -> str:
    from brdfkit.scene import scene_hash as _hash

    return _hash(scene)


def build_model(spec: dict, *, where: str):
    """A BRDF from its spec; a :class:`UserError` naming ``where`` for a bad one."""
    from brdfkit.brdf import from_spec

    try:
        return from_spec(spec, where=where)
    except UserError:
        raise
    except ValueError as err:
        raise UserError(str(err)) from None


def point_light(position, intensity):
    from brdfkit.lights import PointLight

    return PointLight(tuple(float(x) for x in position), tuple(float(x) for x in intensity))


def with_materials(scene, model, shapes: list[int]):
    """A copy of ``scene`` whose shapes at ``shapes`` have material ``model``."""
    from dataclasses import replace

    new = [replace(s, material=model) if i in shapes else s for i, s in enumerate(scene.shapes)]
    return replace(scene, shapes=new)


def scene_counts(scene) -> dict[str, int]:
    """Work the scene implies: lights, shapes, triangles (spheres count 0: they are analytic)."""
    from brdfkit.scene import triangulate

    triangles = 0
    for s in scene.shapes:
        if s.kind != "sphere":
            try:
                triangles += int(len(triangulate(s).faces))
            except Exception:  # a shape type that cannot be triangulated here counts as 0
                pass
    return {"lights": len(scene.lights), "shapes": len(scene.shapes), "triangles": triangles}


# --- renderer settings --------------------------------------------------------------------------------


def effects(**switches):
    """An :class:`~brdfkit.effects.Effects` (raises :class:`UserError` ``effects.KEY: ...``)."""
    from brdfkit.effects import Effects

    return Effects(**switches)


def effects_fields() -> dict[str, Any]:
    """The Effects switches and their defaults."""
    from dataclasses import fields

    from brdfkit.effects import Effects

    return {f.name: f.default for f in fields(Effects)}


def shading_modes() -> tuple[str, ...]:
    from brdfkit.effects import SHADING_MODES

    return SHADING_MODES


def lighting_forms() -> tuple[str, ...]:
    from brdfkit.effects import LIGHTING_FORMS

    return LIGHTING_FORMS


def metric_names() -> list[str]:
    from brdfkit.compare import METRICS

    return list(METRICS)


def metric_higher_is_better(name: str) -> bool:
    from brdfkit.compare import METRICS

    return bool(METRICS[name].higher_is_better)


# --- local renders (worker side) -----------------------------------------------------------------------


def render_local(scene, *, effects, spp: int, seed: int) -> dict:
    """Local render of ``scene``: image, coverage mask, run seconds and compile seconds apart."""
    from brdfkit.render.local import LocalRenderer
    from brdfkit.report.timing import timed

    t = timed(lambda: LocalRenderer(scene, effects=effects).render(spp=spp, seed=seed))
    return {"image": np.asarray(t.value.image, dtype=np.float32), "mask": np.asarray(t.value.mask),
            "seconds": float(t.seconds), "compile_seconds": float(t.compile_seconds)}


# --- references -------------------------------------------------------------------------------------


def render_reference(scene, *, spp: int, max_depth: int, seed: int, effects):
    """A Mitsuba path-traced reference (image, variance, meta), not stored."""
    from brdfkit.render.references import render_reference as _render

    return _render(scene, spp=spp, max_depth=max_depth, seed=seed, effects=effects, progress=False)


def as_stored(ref):
    """``ref`` with its images at the precision the store keeps them (half-float radiance), so a point
    compares with the same numbers whether its reference was just rendered or loaded on a rerun."""
    from brdfkit.render import references as R

    if R.image_storage(ref.image, ref.variance) == "float16":  # the store's own choice, per image
        ref.image = ref.image.astype(np.float16).astype(np.float32)
    return ref


def stored_reference(scene, *, spp: int, max_depth: int, seed: int, effects, store: Path):
    """The reference in ``store`` for exactly these settings and this scene content, or None."""
    from brdfkit.render.references import get_reference

    try:
        return get_reference(scene, spp=spp, max_depth=max_depth, seed=seed, store=Path(store),
                             render_if_missing=False, effects=effects, progress=False)
    except UserError:
        return None


def store_reference(ref, scene, *, spp: int, max_depth: int, seed: int, effects, store: Path):
    """Put a reference rendered elsewhere (a worker) into ``store``, under the store's own lock and
    commit protocol (images first, sidecar last); returns the stored reference."""
    from brdfkit.render import references as R

    key = R.reference_key(R.expected_meta(scene, spp=spp, max_depth=max_depth, seed=seed, effects=effects))
    paths = R.reference_paths(Path(store), scene.name, key=key, spp=spp, seed=seed)
    with R._locked(paths.lock, exclusive=True):  # noqa: SLF001 - the store's lock, taken as get_reference does
        return R.store_reference(ref, paths)


def reference_render_seconds(ref) -> float:
    return float(ref.meta.get("render_time_s", float("nan")))


# --- comparison -------------------------------------------------------------------------------------------


def coverage_min() -> float:
    from brdfkit.report.suite import COVERAGE_MIN

    return float(COVERAGE_MIN)


def auto_exposure(reference: np.ndarray, mask: np.ndarray) -> float:
    from brdfkit.display import auto_exposure as _auto  # the one exposure rule (the report's too)

    return float(_auto(reference, mask))


def compare(reference: np.ndarray, test: np.ndarray, *, metrics: list[str], exposure: float,
            mask: np.ndarray) -> dict[str, float]:
    from brdfkit.compare import compare as _compare

    return {k: float(r.value) for k, r in _compare(reference, test, metrics=metrics, exposure=exposure,
                                                    mask=mask).items()}


def noise_floor(reference_a: np.ndarray, reference_b: np.ndarray, *, metrics: list[str], exposure: float,
                mask: np.ndarray) -> dict[str, float]:
    from brdfkit.compare import noise_floor as _floor

    return {k: float(r.value) for k, r in _floor(reference_a, reference_b, metrics=metrics, exposure=exposure,
                                                  mask=mask).items()}


def is_below_noise(metric: str, value: float, floor: float) -> bool | None:
    from brdfkit.compare import is_below_noise as _below

    if value != value or floor != floor:
        return None
    return bool(_below(metric, value, floor))


# --- files and the page ---------------------------------------------------------------------------------


def atomic_write(path, suffix: str | None = None):
    from brdfkit.io import atomic_write as _aw

    return _aw(path, suffix)


def check_rgb(name: str, value) -> tuple[float, float, float]:
    from brdfkit.params import check_rgb as _rgb

    return _rgb(name, value)


def make_dirs(folder) -> Path:
    from brdfkit.io import make_dirs as _md

    return _md(folder)


def write_text(path, text: str) -> None:
    from brdfkit.io import write_text as _wt

    _wt(path, text)


def html_helpers():
    """The report's HTML helpers (CSS, page, table, figure, data URIs): the summary uses its style."""
    from brdfkit.report import html

    return html


def progress(total: int, desc: str, unit: str, enabled: bool | None = None):
    from brdfkit.progress import progress as _progress

    return _progress(total=total, desc=desc, unit=unit, enabled=enabled)
