"""What a regression check accepts: numpy arrays, EXR files, and brdfkit scenes rendered by either renderer.

- :func:`load_image` — an array, an OpenEXR file (its ``variance`` layer, when it has one, is the
  image's variance: ``brdfkit render -o X.exr`` and the reference store write that,
  :func:`brdfkit.io.read_render`), or any object
  with ``image`` and ``variance`` attributes (a :class:`~brdfkit.render.references.Reference`,
  a :class:`Rendered`) → :class:`Rendered`;
- :func:`render_scene` — a brdfkit scene rendered by ``"mitsuba"`` (path tracing) or ``"local"``
  (the local renderer), each with its own measured variance of the pixel mean (per-sample
  moments, :mod:`brdfkit.render.moments`), never a borrowed one.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfkit.errors import UserError

#: Samples per pixel of a test render of a brdfkit scene when none is given.  Measured on the built-in
#: scenes (tests/testing/acceptance.py): at 64 spp a Mitsuba render of material-row fails the default rule
#: against its own reference (0.55–0.65 % of pixel-channels beyond the threshold, its mean z −0.29: glossy
#: highlights of a small light are rare paths, and 64 samples mostly miss them); at 128 it is borderline
#: (0.23–0.26 %), at 256 well inside (0.05–0.07 %, allowed 0.25 %).  Mitsuba's own render tests spend
#: 2·10⁶ samples per image; 256 spp on 128×128 is 4·10⁶.
DEFAULT_TEST_SPP = 256
#: Test renders use seeds from here on: references use small seeds (the suite 0 and 1, a
#: regenerated one below 2²⁰), and Mitsuba pass seeds are ``seed·passes + k`` with at most a few
#: thousand passes, so the two never draw the same random numbers.
TEST_SEED_BASE = 1 << 28


@dataclass
class Rendered:
    """An image with its per-pixel variance of the mean (None: deterministic) and a label."""

    image: np.ndarray
    variance: np.ndarray | None = None
    label: str = "image"
    meta: dict = field(default_factory=dict)


def _rgb(a, label: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim == 3 and a.shape[2] == 4:
        a = a[..., :3]  # alpha is coverage, not radiance
    if a.ndim != 3 or a.shape[2] != 3:
        raise UserError(f"{label}: expected an (H, W, 3) RGB image (or RGBA), got shape {a.shape}")
    return a.astype(np.float32, copy=False)


def load_image(x, *, variance=None, label: str = "image") -> Rendered:
    """``x`` as a :class:`Rendered`: an ``(H, W, 3|4)`` array, an EXR path (``str`` or ``Path``) whose
    ``variance`` layer is read when present, or an object with ``image`` (and ``variance``).

    ``variance`` given explicitly (an array or an EXR path) overrides the one found with ``x``.
    """
    from brdfkit.compare.checks import check_image

    var = None
    meta: dict = {}
    if isinstance(x, Rendered):
        img, var, label, meta = x.image, x.variance, x.label, dict(x.meta)
    elif isinstance(x, (str, Path)):
        from brdfkit.io import read_render

        stored = read_render(x)
        img, var = stored.image, stored.variance
        label = str(x)
        meta = exr_meta(stored.header)
    elif hasattr(x, "image"):
        img, var = x.image, getattr(x, "variance", None)
        meta = dict(getattr(x, "meta", None) or {})
        path = getattr(x, "path", None)
        label = str(path) if path is not None else label
    else:
        img = x
    if variance is not None:
        var = load_image(variance, label=f"{label} variance").image if isinstance(variance, (str, Path)) else variance
    img = _rgb(img, label)
    check_image(label, img)
    if var is not None:
        var = _rgb(var, f"{label} variance")
        check_image(f"{label} variance", var, quantity="variance")
        if var.shape != img.shape:
            raise UserError(f"{label} variance: shape {var.shape} does not match the image's {img.shape}")
    return Rendered(img, var, label, meta)


def exr_meta(header) -> dict:
    """What a check reads from the header of an EXR brdfkit wrote (a :class:`~brdfkit.io.RenderHeader`:
    ``brdfkit render -o X.exr``, a stored reference): the spp its variance layer was estimated from, and
    its pixel sampling."""
    meta: dict = {}
    if header.spp is not None and header.spp >= 1:
        meta["spp"] = header.spp
    if header.pixel_sampling:
        meta["pixel_sampling"] = header.pixel_sampling
    return meta


def seed_for(name: str) -> int:
    """A seed for a test render, fixed per test ``name`` and apart from every reference seed."""
    return TEST_SEED_BASE + zlib.crc32(name.encode()) % (1 << 20)


def render_scene(scene, *, renderer: str = "mitsuba", spp: int = DEFAULT_TEST_SPP, seed: int = 0,
                 max_depth: int = -1, shading: str = "phong", effects=None, progress: bool | None = False,
                 pixel_sampling: str = "box") -> Rendered:
    """Render a brdfkit scene (a :class:`~brdfkit.scene.Scene`, a scene file or a built-in name) with
    ``"mitsuba"`` (``path``, ``max_depth``) or ``"local"`` (the plan's effects, ``shading``), returning
    the image and its own variance of the pixel mean; its ``meta`` carries the spp (a check reads it).
    ``pixel_sampling="centre"`` (Mitsuba only): every camera ray through its pixel's centre."""
    from brdfkit.render.pixels import check_pixel_sampling

    from brdfkit.params import check_choice
    from brdfkit.render.references import render_reference

    scene = as_scene(scene)
    try:
        renderer = check_choice("renderer", renderer, ("mitsuba", "local"))
    except ValueError as err:
        raise UserError(str(err)) from None
    if check_pixel_sampling(pixel_sampling) != "box" and renderer != "mitsuba":
        raise UserError(f"pixel_sampling={pixel_sampling!r}: the local renderer samples pixels as the path tracer's "
                        "box filter does; only renderer='mitsuba' renders pixel centres")
    if renderer == "mitsuba":
        effects = default_effects(scene) if effects is None else effects
        ref = render_reference(scene, spp=spp, max_depth=max_depth, seed=seed, effects=effects, progress=progress,
                               pixel_sampling=pixel_sampling)
        return Rendered(ref.image, ref.variance, f"mitsuba {scene.name} ({spp} spp, seed {seed})", ref.meta)
    from brdfkit.render.moments import MAX_SPP, MIN_SPP
    from brdfkit.render.service import Method, render

    if isinstance(spp, int) and spp < MIN_SPP:  # a check compares with the render's own variance
        raise UserError(f"spp: expected an integer in [{MIN_SPP}, {MAX_SPP}] (a variance needs two samples), got {spp}")
    method = Method.local(effects, aovs=False) if effects is not None else Method.local(shading=shading, aovs=False)
    m = render(scene, method, spp=spp, seed=seed, progress=progress)
    fx = m.method.effects
    return Rendered(m.image, m.variance, f"local {scene.name} ({spp} spp, seed {seed})",
                    {"renderer": "local", "spp": spp, "seed": seed, "effects": dataclasses.asdict(fx),
                     "pixel_sampling": "box"})


def local_check_effects(scene, *, shading: str = "phong"):
    """(local renderer's effects, the direct-light reference's effects) with which the local renderer is
    checked for correctness — the report's correctness pair (:mod:`brdfkit.report.questions`): the
    physical form (a classic or Gooch form has no path-traced counterpart), RGB transport (the local
    renderer's), and no ambient light where something can occlude it (the local ambient term is
    unoccluded by design).  brdfkit ships these direct-light references (max_depth 2) for its scenes."""
    from brdfkit.plan.structure import plan
    from brdfkit.render.references import direct_effects

    scene = as_scene(scene)
    reference = direct_effects(scene)
    fx = plan(scene).local_effects(form="physical", shading=shading, interpolation="perspective", lines=False,
                                   ambient=reference.ambient)
    return fx, reference


def default_effects(scene):
    """The effects a scene's reference is rendered with when none are given: everything on, and
    spectral transport where the scene gives spectra (its truth), as the suite's references are."""
    from brdfkit.effects import Effects

    return Effects(spectral=bool(scene.has_spectra()))


def as_scene(scene):
    """A :class:`~brdfkit.scene.Scene` from a Scene, a scene file path or a built-in scene name."""
    from brdfkit.scene import Scene, load_scene

    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, (str, Path)):
        return load_scene(scene)
    raise UserError(f"scene: expected a Scene, a scene file or a built-in name, got {type(scene).__name__}")
