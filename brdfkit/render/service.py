"""The render service: the one way brdfkit renders a scene (DESIGN.md principle 8).

Every caller — the command line, the Python API, the report, the planner's pilots, sweeps, the
lecture, the benchmarks and brdfkit.testing — asks :func:`render` for a :class:`Render` of a
:class:`~brdfkit.scene.model.Scene` by a :class:`Method`; no other module builds a renderer.  The
service owns:

- **validation**: spp, seed and passes against the one set of limits (:mod:`brdfkit.render.moments`:
  ``MIN_SPP``, ``MAX_SPP``, ``SEED_LIMIT``, ``MAX_SAMPLES_PER_PASS``), the method's settings against
  what each renderer can do; a bad setting is one :class:`~brdfkit.errors.UserError` line;
- **the estimator**: every render of ≥ 2 spp, local or Mitsuba, is a moment render
  (:func:`brdfkit.render.moments.render_moments`) and carries the variance of its pixel mean; a 1-spp
  render carries none;
- **passes**: a Mitsuba render in :func:`~brdfkit.render.moments.default_passes` (the reference store's,
  so stored keys stay), a local one in as few as ``MAX_SAMPLES_PER_PASS`` allows; pass k with seed
  ``seed·passes + k``; a one-pass render is exactly ``mi.render(scene, spp, seed)``, so a local and a
  Mitsuba render of one pass share their pixel samples;
- **the spectral-or-RGB choice**: a Mitsuba render of a scene that gives spectra is spectral unless
  the method says otherwise (``Method.spectral``); the local renderer is RGB;
- **timing and warm-up**: ``seconds`` is the wall time of the passes less Dr.Jit's kernel compilation
  (:func:`brdfkit.render.timing.timed`); with ``timed=True`` the first timed render of a scene and method
  is preceded by an untimed warm-up (its first pass: the local renderer's albedo tables, the kernels'
  first compilation), whose compilation is added to ``compile_seconds``; a timed local render builds its
  renderer (the Gouraud/flat pre-pass is shading work) on the cached Mitsuba scene inside the timed call;
  with ``repeat_timing=True`` a render whose first timing is under
  :data:`~brdfkit.render.timing.REPEAT_BELOW_S` is timed again (the same render, its image not kept) until
  the timings add up to :data:`~brdfkit.render.timing.REPEAT_UNTIL_S` or number
  :data:`~brdfkit.render.timing.MAX_TIMINGS`: ``seconds`` is their median, ``timings`` all of them;
- **caching**: the Mitsuba scene (and the local renderer on it) of a scene and method is built once and
  reused for every spp and seed, keyed by the scene's content (:func:`brdfkit.scene.scene_hash`: a scene
  changed in place, or loaded again, is found by what it holds); :data:`CACHE_SIZE` kept, the least
  recently used dropped first.

:func:`render` is a plain function of picklable arguments returning a picklable :class:`Render`, so a
Dask task can run it (the cache then lives in each worker).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from brdfkit.effects import Effects
from brdfkit.errors import UserError, quote

from .moments import MIN_SPP, check_settings
from .pixels import PIXEL_SAMPLINGS
from .timing import median

RENDERERS = ("local", "mitsuba")
#: Mitsuba's integrators a :class:`Method` can name (the local renderer is ``renderer="local"``).
MITSUBA_INTEGRATORS = ("path", "direct")
#: The switches of :class:`~brdfkit.effects.Effects` a Mitsuba render honours (the rest are the local
#: renderer's and are reset to their defaults, so two Mitsuba methods differ only where their renders do).
MITSUBA_SWITCHES = ("ambient", "specular", "area_lights", "spectral")
#: Built scenes (and local renderers) kept by :func:`render`: enough for every method of a report scene.
CACHE_SIZE = 24


def _check_choice(name: str, value, allowed: tuple[str, ...]) -> str:
    """:func:`brdfkit.params.check_choice`, its message as a UserError."""
    from brdfkit.params import check_choice

    try:
        return check_choice(name, value, allowed)
    except ValueError as err:
        raise UserError(str(err)) from None


@dataclass(frozen=True)
class Method:
    """How to render: the renderer and its settings (everything but spp and seed).

    - ``renderer``: ``"local"`` (the local-illumination renderer) or ``"mitsuba"`` (the path tracer);
    - ``effects``: local — its :class:`~brdfkit.effects.Effects` (None: the plan's,
      :meth:`brdfkit.plan.Plan.local_effects`); Mitsuba — ambient, specular, area_lights (None: all on);
    - ``effect_changes``: switches applied on top of ``effects`` (or of the plan's), as ``(name, value)`` pairs;
    - ``max_depth``: Mitsuba's path length (-1 unbounded, 2 = direct light only); Mitsuba only;
    - ``integrator``: ``"path"`` or ``"direct"``; Mitsuba only;
    - ``spectral``: None = the scene's own choice (spectral where it gives spectra), True/False forces;
      Mitsuba only (the local renderer is RGB);
    - ``pixel_sampling``: ``"box"`` (the pixel's average) or ``"centre"``; Mitsuba only;
    - ``aovs``: local — also the coverage mask, normal, depth and shape-index moments (:meth:`Render.object_mask`);
    - ``emitter_samples``: Mitsuba's ``direct`` integrator's emitter samples per pixel sample (None: its 1).
    """

    renderer: str
    effects: Effects | None = None
    max_depth: int = -1
    integrator: str = "path"
    spectral: bool | None = None
    pixel_sampling: str = "box"
    aovs: bool = True
    effect_changes: tuple = ()
    emitter_samples: int | None = None

    def __post_init__(self):
        from brdfkit.params import check_int

        _check_choice("method.renderer", self.renderer, RENDERERS)
        if self.effects is not None and not isinstance(self.effects, Effects):
            raise UserError(f"method.effects: expected a brdfkit.effects.Effects or None, got {quote(self.effects)}")
        if not isinstance(self.aovs, bool):
            raise UserError(f"method.aovs: expected true or false, got {quote(self.aovs)}")
        if self.spectral is not None and not isinstance(self.spectral, bool):
            raise UserError(f"method.spectral: expected true, false or None (the scene's choice), got "
                            f"{quote(self.spectral)}")
        _check_choice("method.integrator", self.integrator, MITSUBA_INTEGRATORS)
        _check_choice("method.pixel_sampling", self.pixel_sampling, PIXEL_SAMPLINGS)
        try:
            check_int("method.max_depth", self.max_depth, 1, extra=(-1,))
            if self.emitter_samples is not None:
                check_int("method.emitter_samples", self.emitter_samples, 1)
        except ValueError as err:
            raise UserError(str(err)) from None
        if self.emitter_samples is not None and (self.renderer, self.integrator) != ("mitsuba", "direct"):
            raise UserError("method.emitter_samples: applies to the mitsuba renderer's direct integrator only")
        names = set(Effects.__dataclass_fields__)
        for pair in self.effect_changes:
            if not (isinstance(pair, tuple) and len(pair) == 2 and pair[0] in names):
                raise UserError(f"method.effect_changes: expected (name, value) pairs of Effects fields "
                                f"({', '.join(sorted(names))}), got {quote(pair)}")
        if self.renderer == "local":
            for name, value, default, why in (
                    ("max_depth", self.max_depth, -1, "the local renderer computes direct light"),
                    ("integrator", self.integrator, "path", "the local renderer is its own integrator"),
                    ("pixel_sampling", self.pixel_sampling, "box", "the local renderer samples pixels as the "
                     "path tracer's box filter does"),
                    ("spectral", self.spectral is True, False, "the local renderer transports light in RGB")):
                if value != default:
                    raise UserError(f"method.{name}={quote(True if name == 'spectral' else value)}: applies to the "
                                    f"mitsuba renderer only ({why})")
        else:
            fx = self._changed(self.effects if self.effects is not None else Effects())
            if not fx.shadows:
                raise UserError("effects.shadows=false: Mitsuba's path tracer always traces shadows; "
                                "switch shadows off only for the local renderer")

    # --- constructors -------------------------------------------------------------------------------
    @classmethod
    def local(cls, effects: Effects | None = None, *, aovs: bool = True, **changes) -> "Method":
        """The local renderer with ``effects`` (None: the plan's for the scene rendered) and ``changes``
        on top (e.g. ``Method.local(shading="gouraud")``)."""
        return cls("local", effects=effects, aovs=aovs, effect_changes=tuple(sorted(changes.items())))

    @classmethod
    def mitsuba(cls, *, max_depth: int = -1, integrator: str = "path", effects: Effects | None = None,
                spectral: bool | None = None, pixel_sampling: str = "box", aovs: bool = True,
                emitter_samples: int | None = None, **changes) -> "Method":
        """Mitsuba's path tracer (``integrator="direct"``: its direct-light integrator)."""
        return cls("mitsuba", effects=effects, max_depth=max_depth, integrator=integrator, spectral=spectral,
                   pixel_sampling=pixel_sampling, aovs=aovs, effect_changes=tuple(sorted(changes.items())),
                   emitter_samples=emitter_samples)

    def _changed(self, effects: Effects) -> Effects:
        return effects.with_(**dict(self.effect_changes)) if self.effect_changes else effects

    # --- what it renders for a scene ------------------------------------------------------------------
    def resolved(self, scene) -> "Method":
        """This method with its choices made for ``scene``: the effects in full (the plan's where None),
        and for Mitsuba the transport (``spectral``: the scene's own where None)."""
        if self.renderer == "local":
            if self.effects is None:
                from brdfkit.plan.structure import plan

                fx = plan(scene).local_effects(**dict(self.effect_changes))
            else:
                fx = self._changed(self.effects)
            return replace(self, effects=fx, effect_changes=(), spectral=False)
        fx = self._changed(self.effects if self.effects is not None else Effects())
        spectral = self.spectral if self.spectral is not None else bool(fx.spectral or scene.has_spectra())
        fx = Effects(**{k: getattr(fx, k) for k in MITSUBA_SWITCHES if k != "spectral"}, spectral=spectral)
        return replace(self, effects=fx, effect_changes=(), spectral=spectral)

    def describe(self) -> str:
        """A short name: ``"local (phong shading, shadows)"``, ``"mitsuba path, depth 2, spectral"``."""
        fx = self._changed(self.effects) if self.effects is not None else None
        if self.renderer == "local":
            if fx is None:
                parts = ["the plan's effects"] + [f"{k}={v}" for k, v in self.effect_changes]
            else:
                parts = [f"{fx.shading} shading"] + (["shadows"] if fx.shadows else ["no shadows"])
                parts += [] if fx.form == "physical" else [f"{fx.form} form"]
                parts += [f"no {k.replace('_', ' ')}" for k in ("ambient", "specular", "area_lights")
                          if not getattr(fx, k)]
            return f"local ({', '.join(parts)})"
        depth = "∞" if self.max_depth == -1 else str(self.max_depth)
        text = f"mitsuba {self.integrator}" + (f", depth {depth}" if self.integrator == "path" else "")
        text += "" if self.emitter_samples is None else f", {self.emitter_samples} emitter samples"
        if fx is not None:
            text += "".join(f", no {k.replace('_', ' ')}" for k in ("ambient", "specular", "area_lights")
                            if not getattr(fx, k))
        text += {None: "", True: ", spectral", False: ", RGB"}[self.spectral]
        return text + (", pixel centres" if self.pixel_sampling == "centre" else "")


@dataclass
class Render:
    """One render: the image and what a comparison, a cost column or a file needs about it."""

    image: np.ndarray  # (H, W, 3) float32 linear radiance: the mean over spp samples
    variance: np.ndarray | None  # (H, W, 3) float32 variance of that mean; None only for spp == 1
    spp: int
    seed: int
    method: Method  # resolved for the scene (:meth:`Method.resolved`)
    seconds: float  # wall time of the passes, kernel compilation excluded
    compile_seconds: float  # Dr.Jit's kernel compilation (the warm-up's with timed=True); 0 when warm
    #: every timing of the render (``repeat_timing=True``: the repeats too); ``seconds`` is their median
    timings: tuple = ()
    work: Any = None  # brdfkit.render.work.Work where asked (work=True)
    meta: dict = field(default_factory=dict)  # variant, versions, passes, estimator, scene name and hash, ...
    mask: np.ndarray | None = None  # (H, W) coverage (local with aovs)
    normal: np.ndarray | None = None  # (H, W, 3) world-space shading normal
    depth: np.ndarray | None = None  # (H, W) distance along the camera ray
    shape_moments: np.ndarray | None = None  # (H, W, 2) mean of (shape index + 1) and of its square
    #: the moment render behind image and variance (its float64 moments: what
    #: :func:`brdfkit.render.moments.combine` adds another render's samples to); None for spp == 1
    moments: Any = None

    @property
    def passes(self) -> int:
        return int(self.meta.get("passes", 1))

    def object_mask(self, index: int) -> np.ndarray:
        """(H, W) bool: the pixels whose every sample hit shape ``index`` of the scene (local with aovs)."""
        from .local import object_mask

        return object_mask(self.shape_moments, index)


# --- the cache of built scenes ----------------------------------------------------------------------

_cache: "OrderedDict[tuple, tuple[object, object]]" = OrderedDict()
_cache_lock = threading.Lock()
#: (built object's key, what is rendered) of the timed renders whose warm-up has run in this process
_warmed: set = set()


def clear_cache() -> None:
    """Forget every built scene and local renderer (the next render builds them again, and warms up)."""
    with _cache_lock:
        _cache.clear()
        _warmed.clear()


def _cached(key: tuple, scene, build: Callable[[], object]):
    """The object built for ``key`` (kept with the scene it was built from)."""
    with _cache_lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
            return hit[1], True
    built = build()
    with _cache_lock:
        _cache[key] = (scene, built)
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    return built, False


def _content(scene) -> str:
    from brdfkit.scene import scene_hash

    return scene_hash(scene)


def _mitsuba_scene(scene, method: Method):
    """The built ``mi.Scene`` of a resolved Mitsuba method."""
    from .mitsuba_scene import build_mitsuba_scene

    depth = method.max_depth if method.integrator == "path" else None
    key = ("mitsuba", _content(scene), depth, method.integrator, method.emitter_samples, method.effects)
    return _cached(key, scene, lambda: build_mitsuba_scene(scene, max_depth=method.max_depth,
                                                           integrator=method.integrator, spp=1,
                                                           effects=method.effects,
                                                           emitter_samples=method.emitter_samples))


def _local_renderer(scene, method: Method):
    """The :class:`~brdfkit.render.local.LocalRenderer` of a resolved local method."""
    from .local import LocalRenderer

    return _cached(("local", _content(scene), method.effects), scene,
                   lambda: LocalRenderer(scene, effects=method.effects))


# --- rendering --------------------------------------------------------------------------------------


def check_request(scene, method: Method, *, spp, seed, passes) -> tuple[int, int, int]:
    """(spp, seed, passes) checked against the one set of limits and the method, passes defaulted; a
    :class:`UserError` naming the setting otherwise."""
    if not isinstance(method, Method):
        raise UserError(f"method: expected a brdfkit.render.service.Method, got {quote(method)}")
    pixels = int(scene.camera.width) * int(scene.camera.height)
    if isinstance(spp, (int, np.integer)) and not isinstance(spp, bool) and spp == 1:
        if method.pixel_sampling == "centre":
            raise UserError(f"spp: expected an integer ≥ {MIN_SPP} for pixel_sampling='centre' (its estimate "
                            "is a moment render), got 1")
        if passes not in (None, 1):
            raise UserError(f"passes: a 1-spp render is one pass, got {quote(passes)}")
        return check_settings(1, seed, 1, pixels, min_spp=1)
    if passes is None and method.renderer == "local":
        from .local import local_passes

        spp_ok, _, _ = check_settings(spp, seed, 1, pixels, min_spp=1)
        passes = local_passes(spp_ok, pixels)
    return check_settings(spp, seed, passes, pixels, min_spp=1)


def render(scene, method: Method, *, spp: int, seed: int = 0, passes: int | None = None,
           progress: bool | None = None, on_pass: Callable[[int], None] | None = None, work: bool = False,
           timed: bool = False, repeat_timing: bool = False) -> Render:
    """Render ``scene`` by ``method`` with ``spp`` samples per pixel and sampler ``seed``.

    ``passes``: None chooses them (see the module docstring); ``progress``: True/False forces the bar,
    None shows it on a terminal after a delay; ``on_pass(k)`` is called after pass k; ``work``: count the
    render's machine-independent work (:mod:`brdfkit.render.work`); ``timed``: run an untimed warm-up
    first; ``repeat_timing``: time a cheap render again, for a median and its spread (see the module
    docstring; implies ``timed``).
    """
    timed = timed or repeat_timing
    spp, seed, passes = check_request(scene, method, spp=spp, seed=seed, passes=passes)
    method = method.resolved(scene)
    if method.renderer == "local":
        return _render_local(scene, method, spp=spp, seed=seed, passes=passes, progress=progress,
                             on_pass=on_pass, work=work, timed=timed, repeat=repeat_timing)
    return _render_mitsuba(scene, method, spp=spp, seed=seed, passes=passes, progress=progress,
                           on_pass=on_pass, work=work, timed=timed, repeat=repeat_timing)


def _meta(scene, method: Method, *, spp: int, seed: int, passes: int, estimator: str | None, **extra) -> dict:
    from brdfkit.backend import mitsuba

    import brdfkit

    mi = mitsuba()
    import drjit as dr

    meta = {"renderer": method.renderer, "method": method.describe(), "scene": scene.name,
            "scene_hash": _content(scene), "spp": spp, "seed": seed, "passes": passes,
            "pass_seeds": "seed*passes + k, k = 0..passes-1" if passes > 1 else "seed",
            "spectral": bool(method.spectral), "variant": mi.variant(), "mitsuba": mi.__version__,
            "drjit": dr.__version__, "brdfkit": brdfkit.__version__,
            "estimator": estimator,
            "variance_of": None if estimator is None else "pixel mean",
            "resolution": [int(scene.camera.width), int(scene.camera.height)]}
    if method.renderer == "mitsuba":
        meta.update(integrator=method.integrator, max_depth=method.max_depth, pixel_sampling=method.pixel_sampling,
                    effects={k: bool(getattr(method.effects, k)) for k in MITSUBA_SWITCHES})
    meta.update(extra)
    return meta


def _run(fn: Callable[[], Any], warm_up: Callable[[], Any] | None, key: tuple = (),
         again: Callable[[], Any] | None = None):
    """(value, timings, compile seconds, warm-up seconds, kernel counts) of ``fn()``, after ``warm_up()``
    when given and ``key`` has not been warmed up before; ``again``: the same render without its
    progress and hooks, timed again while the timings are short (:func:`brdfkit.render.timing.repeat`)."""
    import time

    from .timing import repeat, timed

    warm_s = compile_s = 0.0
    kernels = [0, 0]
    if warm_up is not None and key not in _warmed:
        _warmed.add(key)
        t0 = time.perf_counter()
        w = timed(warm_up)
        warm_s = time.perf_counter() - t0
        compile_s = w.compile_seconds
        kernels = [w.kernels, w.cached_kernels]
    t = timed(fn)
    counts = {"kernels": kernels[0] + t.kernels, "cached_kernels": kernels[1] + t.cached_kernels}
    timings = repeat(again, t.seconds) if again is not None else (t.seconds,)
    return t.value, timings, compile_s + t.compile_seconds, warm_s, counts


def _first_pass(spp: int, seed: int, passes: int) -> tuple[int, int]:
    """(spp, seed) of a render's first pass: what a warm-up renders."""
    from .moments import pass_seeds, split_passes

    return split_passes(spp, passes)[0], pass_seeds(seed, passes)[0]


def _render_local(scene, method: Method, *, spp, seed, passes, progress, on_pass, work, timed, repeat) -> Render:
    import time

    from brdfkit.backend import mitsuba

    from .local import LocalRenderer
    from .moments import ESTIMATOR, emission_scale, render_moments

    mitsuba(spectral=False)  # the local renderer's kernels are RGB, whatever ran before
    t0 = time.perf_counter()
    renderer, was_cached = _local_renderer(scene, method)
    build_s = 0.0 if was_cached else time.perf_counter() - t0
    aovs = method.aovs
    scale = emission_scale(scene)

    key = ("local", _content(scene), method.effects, aovs, spp == 1)

    def once(r, n, s, p, bar=progress, hook=on_pass):
        if n == 1:
            out = r.render(spp=1, seed=s, aovs=aovs, progress=False)
            if hook is not None:
                hook(0)
            return out, None
        m = render_moments(r.mi_scene, integrator=r.integrator(aovs=aovs), spp=n, seed=s, passes=p, scale=scale,
                           desc=f"local {scene.name}", progress=bar, on_pass=hook, aovs=aovs)
        return None, m

    if timed:
        first_spp, first_seed = _first_pass(spp, seed, passes)

        def fresh(bar=progress, hook=on_pass):
            # The Gouraud/flat pre-pass is shading work: a timed render builds its renderer (on the cached
            # Mitsuba scene; the albedo tables are cached) inside the timed call.
            return once(LocalRenderer(scene, effects=method.effects, mi_scene=renderer.mi_scene), spp, seed, passes,
                        bar, hook)

        (plain, m), timings, compile_s, warm_s, counts = _run(
            fresh, lambda: once(renderer, first_spp, first_seed, 1, False, None), key,
            (lambda: fresh(False, None)) if repeat else None)
    else:
        (plain, m), timings, compile_s, warm_s, counts = _run(lambda: once(renderer, spp, seed, passes), None)
    if m is None:
        image, variance = plain.image, None
        mask, normal, depth, shape = plain.mask, plain.normal, plain.depth, plain.shape_moments
    else:
        image, variance = m.image, m.variance
        if renderer.lines is not None:  # NPR lines: black, antialiased, over the radiance (and its noise)
            keep = (1.0 - renderer.lines[..., None]).astype(np.float32)
            image, variance = image * keep, variance * keep * keep
        mask = normal = depth = shape = None
        if aovs:
            a = m.aovs
            mask, depth = a["mask"], a["depth"]
            normal = np.ascontiguousarray(np.stack([a["normal.x"], a["normal.y"], a["normal.z"]], axis=-1))
            shape = np.ascontiguousarray(np.stack([a["shape.m1"], a["shape.m2"]], axis=-1))
    counted = None
    if work:
        from .work import local_work

        if mask is None:
            raise UserError("work=True: the local renderer counts its work from the coverage AOV; render with "
                            "Method.local(aovs=True)")
        counted = local_work(spp=spp, pixels=image.shape[0] * image.shape[1], covered_fraction=float(np.mean(mask)),
                             light_samples=renderer.n_samples, shadows=method.effects.shadows)
    meta = _meta(scene, method, spp=spp, seed=seed, passes=passes, estimator=None if m is None else ESTIMATOR,
                 scene_build_s=round(build_s, 3), warmup_s=round(warm_s, 3), **counts,
                 effects={k: getattr(method.effects, k) for k in ("shading", "shadows", "ambient", "specular",
                                                                  "area_lights", "area_samples", "form",
                                                                  "interpolation", "lines")})
    return Render(image=np.ascontiguousarray(image), variance=variance, spp=spp, seed=seed, method=method,
                  seconds=median(timings), timings=timings, compile_seconds=compile_s, work=counted, meta=meta,
                  mask=mask, normal=normal,
                  depth=depth, shape_moments=shape, moments=m)


def _render_mitsuba(scene, method: Method, *, spp, seed, passes, progress, on_pass, work, timed, repeat) -> Render:
    import time

    from brdfkit.backend import mitsuba

    from .mitsuba_scene import render_mitsuba
    from .moments import emission_scale, render_moments
    from .pixels import render_centre_moments

    mitsuba(spectral=method.spectral)  # first: it picks the variant every object below is made in
    t0 = time.perf_counter()
    mi_scene, was_cached = _mitsuba_scene(scene, method)
    build_s = 0.0 if was_cached else time.perf_counter() - t0
    scale = emission_scale(scene)
    centre = method.pixel_sampling == "centre"
    desc = f"mitsuba {scene.name}" + (" (pixel centres)" if centre else "")

    def once(n, s, p, bar=progress, hook=on_pass):
        if n == 1:
            img = render_mitsuba(mi_scene, spp=1, seed=s)[..., :3]
            if hook is not None:
                hook(0)
            # Spectral transport: colours outside the sRGB gamut are clipped at 0, as the moment render's mean.
            return (np.maximum(img, 0.0) if method.spectral else img), None
        draw = render_centre_moments if centre else render_moments
        return None, draw(mi_scene, spp=n, seed=s, passes=p, scale=scale, desc=desc, progress=bar, on_pass=hook)

    warm = None
    if timed:
        first_spp, first_seed = _first_pass(spp, seed, passes)
        warm = (lambda: once(first_spp, first_seed, 1, False, None)) if spp > 1 else (lambda: once(1, seed, 1, False, None))
    key = ("mitsuba", _content(scene), method, spp == 1)
    (plain, m), timings, compile_s, warm_s, counts = _run(
        lambda: once(spp, seed, passes), warm, key, (lambda: once(spp, seed, passes, False, None)) if repeat else None)
    image, variance = (plain, None) if m is None else (m.image, m.variance)
    counted = None
    if work:
        from .work import path_work

        if method.integrator != "path":
            raise UserError("work=True: counted for Mitsuba's path integrator only (method.integrator='path')")
        counted = path_work(mi_scene, max_depth=method.max_depth, spp=spp)
    from .moments import ESTIMATOR

    estimator = None if m is None else (ESTIMATOR if not centre else ESTIMATOR.replace(
        "(box filter)", "(every camera ray through its pixel's centre)"))
    meta = _meta(scene, method, spp=spp, seed=seed, passes=passes, estimator=estimator,
                 scene_build_s=round(build_s, 3), warmup_s=round(warm_s, 3), **counts)
    return Render(image=np.ascontiguousarray(image, dtype=np.float32), variance=variance, spp=spp, seed=seed,
                  method=method, seconds=median(timings), timings=timings, compile_seconds=compile_s, work=counted,
                  meta=meta, moments=m)


__all__ = ["Method", "Render", "render", "clear_cache", "check_request", "RENDERERS", "MITSUBA_INTEGRATORS",
           "PIXEL_SAMPLINGS", "CACHE_SIZE"]
