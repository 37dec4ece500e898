"""Each effect's contribution to the image error, predicted cheaply, with its uncertainty and evidence.

The contribution of an effect is the error a render makes by leaving it out, in the report's
metrics over the covered pixels (LDR-FLIP, ΔE2000, relMSE), against the render that keeps it.
It is predicted from, in order of preference:

- a **proof** where the scene's structure decides (:mod:`.structure`): exactly 0;
- a **closed form**: RGB against spectral transport (:mod:`.spectral`), on the local renderer's
  geometry (no path tracing);
- a **local render pair**: the local renderer with and without the effect — exact for what it
  simulates (direct light: shadows, the specular lobe, shading modes, ambient without occlusion);
- a **pilot**: Mitsuba at a quarter of the resolution and a few dozen samples per pixel, with
  common random numbers across path depths, so the depth-d and depth-∞ pilots differ by the extra
  bounces alone; and the full-resolution noise at two small sample counts for the spp model.

Every pilot's cost is measured and reported; together they stay under a tenth of the reference
they plan (``brdfkit bench planner`` prints the share).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from brdfkit.effects import Effects
from brdfkit.scene.model import Scene

from .structure import plan as structural_plan

#: The metrics every prediction is stated in (the report's: LDR-FLIP, ΔE2000, relMSE).
PLAN_METRICS = ("flip_ldr", "delta_e2000", "relmse")
#: The pilot renders Mitsuba at 1/PILOT_DOWNSCALE of the resolution (each side), at PILOT_SPP spp.
PILOT_DOWNSCALE = 4
PILOT_SPP = 64
#: Smallest pilot image side: below it FLIP's filters have nothing to work on.
PILOT_MIN_SIDE = 24
#: The path depths whose truncation error is predicted (2 = direct light only); -1 is the full depth.
DEPTHS = (2, 3, 4, 6, 8)
#: Samples per pixel of the local renders that predict (enough to integrate each pixel's footprint).
LOCAL_SPP = 4
#: Sample count of the noise pilot (full resolution, full depth, two seeds) that fixes the spp model.
NOISE_SPP = 16
#: Area-light samples the local renderer is offered, and the count taken as converged.
AREA_SAMPLE_CHOICES = (1, 4, 16, 64)
AREA_SAMPLES_CONVERGED = 256
#: A local render pair's prediction is exact for the light it simulates; what it leaves out (light
#: reflected more than once, occlusion of ambient light) is allowed for as this share of the value.
LOCAL_UNMODELLED_SHARE = {"shadows": 0.1, "specular": 0.25, "ambient": 0.5, "shading": 0.1}


@dataclass
class Prediction:
    """One effect's predicted contribution, in each metric, with its uncertainty (one σ)."""

    effect: str  # "shadows", "bounces beyond 3", "spectral", ...
    renderer: str  # which render it concerns: "reference", "local" or "both"
    value: dict[str, float]
    sigma: dict[str, float]
    evidence: str  # "proof" | "closed form" | "local render pair" | "pilot"
    reason: str
    seconds_saved: float = 0.0  # time saved in the render it concerns by leaving the effect out
    setting: dict = field(default_factory=dict)  # what leaving it out means (e.g. {"max_depth": 3})

    def upper(self, metric: str) -> float:
        """The prediction plus two σ: what the decision compares with the budget."""
        return self.value[metric] + 2.0 * self.sigma[metric]


def _zero(effect, renderer, reason, **kw) -> Prediction:
    return Prediction(effect, renderer, {m: 0.0 for m in PLAN_METRICS}, {m: 0.0 for m in PLAN_METRICS},
                      "proof", reason, **kw)


@dataclass
class Context:
    """What the predictions share: the scene, its covered pixels, the display exposure, timings."""

    scene: Scene
    mask: np.ndarray
    exposure: float
    base: object  # the local render with every effect on (LocalRender)
    base_seconds: float
    pilot_seconds: float = 0.0  # time spent in Mitsuba pilots (the planner's own cost)
    local_seconds: float = 0.0  # time spent in local renders
    #: the bounce pilot's images by (seed, depth), its covered pixels and its run time per depth
    bounce_images: dict | None = None
    bounce_mask: np.ndarray | None = None
    depth_times: dict = field(default_factory=dict)


def metrics(reference, test, mask, exposure, *, ppd_scale: float = 1.0) -> dict[str, float]:
    """The planner's metrics between two images over the mask (FLIP at a scaled ppd for pilots)."""
    from brdfkit.compare import compare
    from brdfkit.compare.flip import DEFAULT_PPD, flip_ldr

    out = {k: v.value for k, v in compare(reference, test, metrics=["delta_e2000", "relmse"], exposure=exposure,
                                            mask=mask).items()}
    out["flip_ldr"] = flip_ldr(reference, test, exposure=exposure, mask=mask, ppd=DEFAULT_PPD * ppd_scale).value
    return {m: float(out[m]) for m in PLAN_METRICS}


def _local(ctx: Context | None, scene: Scene, effects: Effects, *, spp: int = LOCAL_SPP, seed: int = 7):
    from brdfkit.render.local import LocalRenderer

    t0 = time.perf_counter()
    r = LocalRenderer(scene, effects=effects).render(spp=spp, seed=seed)
    if ctx is not None:
        ctx.local_seconds += time.perf_counter() - t0
    return r


def context(scene: Scene) -> Context:
    """The base local render (every effect the structure allows), its covered pixels and exposure."""
    from brdfkit.display import auto_exposure

    p = structural_plan(scene)
    _local(None, scene, p.local_effects())  # compile the kernels before anything is timed
    t0 = time.perf_counter()
    base = _local(None, scene, p.local_effects())
    seconds = time.perf_counter() - t0
    mask = base.mask >= 0.5
    if not mask.any():
        mask = np.ones(mask.shape, dtype=bool)
    ctx = Context(scene, mask, auto_exposure(base.image, mask), base, seconds)
    ctx.local_seconds = seconds
    return ctx


def _local_pair(ctx: Context, effect: str, changes: dict, reason: str) -> Prediction:
    """The local renderer with the effect and without it (``changes``): exact for direct light."""
    p = structural_plan(ctx.scene)
    on = ctx.base
    t0 = time.perf_counter()
    off = _local(ctx, ctx.scene, p.local_effects(**changes))
    off_seconds = time.perf_counter() - t0
    value = metrics(on.image, off.image, ctx.mask, ctx.exposure)
    share = LOCAL_UNMODELLED_SHARE.get(effect, 0.1)
    return Prediction(effect, "local" if effect in ("shadows", "shading") else "both", value,
                      {m: share * v for m, v in value.items()}, "local render pair", reason,
                      seconds_saved=max(ctx.base_seconds - off_seconds, 0.0), setting=dict(changes))


# --- the effects ------------------------------------------------------------------------------------

def predict_shadows(ctx: Context) -> Prediction:
    p = structural_plan(ctx.scene)
    if not p.shadows:
        return _zero("shadows", "local", p.reasons["shadows"], setting={"shadows": False})
    return _local_pair(ctx, "shadows", {"shadows": False}, "the local renderer with and without shadow rays")


def predict_specular(ctx: Context) -> Prediction:
    p = structural_plan(ctx.scene)
    if not p.specular:
        return _zero("specular", "both", p.reasons["specular"], setting={"specular": False})
    return _local_pair(ctx, "specular", {"specular": False}, "the local renderer with and without glossy lobes")


def predict_ambient(ctx: Context) -> Prediction:
    p = structural_plan(ctx.scene)
    if not p.ambient:
        return _zero("ambient", "both", p.reasons["ambient"], setting={"ambient": False})
    return _local_pair(ctx, "ambient", {"ambient": False},
                       "the local renderer with and without its (unoccluded) ambient term")


def predict_shading(ctx: Context) -> Prediction:
    """What Gouraud shading loses against Phong shading (the local renderer's shading switch)."""
    p = structural_plan(ctx.scene)
    if not p.meshes:
        return _zero("shading", "local", p.reasons["shading"], setting={"shading": "gouraud"})
    return _local_pair(ctx, "shading", {"shading": "gouraud"}, "Phong shading against Gouraud shading")


def predict_area_samples(ctx: Context, budget: float, metric: str) -> Prediction:
    """The fewest area-light samples whose noise (against a converged local render) fits the budget."""
    p = structural_plan(ctx.scene)
    if not p.area_lights:
        return _zero("area-light samples", "local", p.reasons["area_lights"], setting={"area_samples": 1})
    fx = p.local_effects()
    pilot = _pilot_scene(ctx.scene)  # noise per pixel does not depend on the resolution; cost does
    scale = pilot.camera.width / ctx.scene.camera.width
    converged = _local(ctx, pilot, fx.with_(area_samples=AREA_SAMPLES_CONVERGED))
    mask = converged.mask >= 0.5
    chosen, value = None, None
    for n in AREA_SAMPLE_CHOICES:
        v = metrics(converged.image, _local(ctx, pilot, fx.with_(area_samples=n)).image, mask, ctx.exposure,
                    ppd_scale=scale)
        chosen, value = n, v
        if v[metric] <= budget:
            break
    # Noise: another seed gives another estimate; the spread is its uncertainty.
    other = metrics(converged.image, _local(ctx, pilot, fx.with_(area_samples=chosen), seed=8).image,
                    mask, ctx.exposure, ppd_scale=scale)
    return Prediction("area-light samples", "local", value, {m: abs(value[m] - other[m]) for m in PLAN_METRICS},
                      "local render pair", f"{chosen} stratified samples per area light against "
                      f"{AREA_SAMPLES_CONVERGED}", setting={"area_samples": chosen})


def _pilot_scene(scene: Scene) -> Scene:
    cam = scene.camera
    w = max(PILOT_MIN_SIDE, cam.width // PILOT_DOWNSCALE)
    h = max(PILOT_MIN_SIDE, round(cam.height * w / cam.width))
    return replace(scene, camera=replace(cam, width=w, height=h))


def _mitsuba(scene: Scene, *, depth: int, spp: int, seed: int, spectral: bool = False) -> tuple[np.ndarray, float]:
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba

    s = build_mitsuba_scene(scene, max_depth=depth, spp=spp, effects=Effects(spectral=spectral))
    render_mitsuba(s, spp=1, seed=seed)  # compile first: the pilot's cost is its run time
    t0 = time.perf_counter()
    img = render_mitsuba(s, spp=spp, seed=seed)[..., :3]
    # Out-of-gamut spectral colours clipped at 0, as render_moments and the display clip them.
    return np.maximum(img, 0.0), time.perf_counter() - t0


def predict_bounces(ctx: Context, reference_spp: int) -> list[Prediction]:
    """For each depth d of :data:`DEPTHS`: the error of stopping paths at d against full transport."""
    p = structural_plan(ctx.scene)
    if not p.interreflection:
        return [_zero(f"bounces beyond depth {d}", "reference", p.reasons["interreflection"],
                      setting={"max_depth": d}) for d in DEPTHS]
    pilot = _pilot_scene(ctx.scene)
    scale = pilot.camera.width / ctx.scene.camera.width
    mask = _local(ctx, pilot, structural_plan(pilot).local_effects()).mask >= 0.5
    if not mask.any():
        mask = np.ones(mask.shape, dtype=bool)
    full_px = ctx.scene.camera.width * ctx.scene.camera.height
    pilot_px = pilot.camera.width * pilot.camera.height
    t_full = {}
    images = {}
    for seed in (0, 1):
        for d in DEPTHS + (-1,):
            img, seconds = _mitsuba(pilot, depth=d, spp=PILOT_SPP, seed=seed)
            images[seed, d] = img
            ctx.pilot_seconds += seconds
            ctx.depth_times[d] = ctx.depth_times.get(d, 0.0) + 0.5 * seconds
    # A path stopped earlier costs no more: timings on a shared machine fluctuate, so keep them
    # non-decreasing in depth (full depth last).
    running = 0.0
    for d in DEPTHS + (-1,):
        running = ctx.depth_times[d] = max(running, ctx.depth_times[d])
        t_full[d] = running * (full_px / pilot_px) * (reference_spp / PILOT_SPP)
    out = []
    for d in DEPTHS:
        vals = [metrics(images[s, -1], images[s, d], mask, ctx.exposure, ppd_scale=scale) for s in (0, 1)]
        value = {m: 0.5 * (vals[0][m] + vals[1][m]) for m in PLAN_METRICS}
        sigma = {m: abs(vals[0][m] - vals[1][m]) + 0.05 * value[m] for m in PLAN_METRICS}
        out.append(Prediction(f"bounces beyond depth {d}", "reference", value, sigma, "pilot",
                              f"Mitsuba at {pilot.camera.width}×{pilot.camera.height}, {PILOT_SPP} spp, depth {d} "
                              "against full depth (common random numbers, two seeds)",
                              seconds_saved=max(t_full[-1] - t_full[d], 0.0), setting={"max_depth": d}))
    ctx.bounce_images, ctx.bounce_mask = images, mask  # the spectral prediction reads the indirect light
    return out


def _white(model):
    """(diffuse-only, specular-only) versions of a model with every colour 1: the geometry each lobe
    contributes, achromatic."""
    from brdfkit.brdf import from_spec

    spec = model.to_spec()
    name = spec["model"]
    if name == "lambert":
        return from_spec({**spec, "albedo": 1.0}), None
    if name in ("phong", "blinn-phong"):
        return from_spec({**spec, "kd": 1.0, "ks": 0.0}), from_spec({**spec, "kd": 0.0, "ks": 1.0})
    if name == "microfacet":
        diffuse = from_spec({**spec, "kd": 1.0, "fresnel": {"type": "dielectric", "eta": 1.0}})
        specular = from_spec({**spec, "kd": 0.0, "fresnel": {"type": "one"}})
        return (diffuse if any(c > 0 for c in _rgb(model.kd)) else None), specular
    return None, None


def _rgb(c):
    from brdfkit.colour import as_rgb

    return as_rgb(c)


def _lobe_colours(model):
    """(diffuse colour, specular colour) of a model as reflectances (spectra where it has them);
    a microfacet's specular colour is its Fresnel reflectance at normal incidence."""
    name = model.model
    if name == "lambert":
        return model.albedo, None
    if name in ("phong", "blinn-phong"):
        return model.kd, model.ks
    if name == "microfacet":
        return model.kd, _fresnel_at_normal(model.fresnel)
    return None, None


def _fresnel_at_normal(fresnel):
    """A Fresnel term's reflectance at normal incidence as spectral transport sees it: a conductor's
    from its complex index at every wavelength (given as spectra, or RGB upsampled as Mitsuba does);
    any other term's RGB value, which the spectral variant upsamples as a reflectance."""
    from brdfkit.brdf.fresnel import Conductor
    from brdfkit.colour import WAVELENGTHS, Spectrum

    from .spectral import spectrum_values

    if isinstance(fresnel, Conductor):
        lam = np.asarray(WAVELENGTHS, dtype=np.float64)
        eta = spectrum_values(fresnel.eta, "ior")
        k = spectrum_values(fresnel.k, "ior")
        f0 = ((eta - 1) ** 2 + k ** 2) / ((eta + 1) ** 2 + k ** 2)
        return Spectrum(lam, np.clip(f0, 0.0, 1.0), "reflectance", {"type": "fresnel-at-normal"})
    return tuple(float(x) for x in fresnel.eval(1.0))


def _rgb_transport_colour(model, lobe: int, colour) -> np.ndarray:
    """The colour RGB transport gives a lobe: the Fresnel term evaluated on RGB indices for a
    microfacet's specular lobe (Fresnel is not linear in η and k, so it is not the RGB of the
    spectral reflectance), the colour's RGB otherwise."""
    if model.model == "microfacet" and lobe == 1:
        return np.asarray(model.fresnel.eval(1.0), dtype=np.float64)
    return np.asarray(_rgb(colour), dtype=np.float64)


def predict_spectral(ctx: Context) -> Prediction:
    """RGB against spectral transport: the closed-form colours of every light × lobe colour, on the
    local renderer's per-light, per-lobe achromatic geometry; light reflected more than once (from
    the bounce pilot, where the scene has any) is corrected with the two-bounce colours."""
    from brdfkit.colour import REC709_LUMINANCE, Spectrum
    from brdfkit.lights.base import check_emission
    from brdfkit.render.local import LocalRenderer
    from brdfkit.scene.model import Shape

    from .spectral import bounce_colours

    from .spectral import prefetch

    scene = ctx.scene
    if not scene.has_spectra():
        return _zero("spectral", "reference", "the scene gives no spectrum: its colours are RGB, and RGB transport "
                     "renders them as given (a spectral render would render upsampled spectra, another scene)",
                     setting={"spectral": False})
    fx = structural_plan(scene).local_effects()
    colours = [(s.reference_material, c) for s in scene.shapes for c in _lobe_colours(s.reference_material) if c is not None]
    prefetch([("reflectance", _rgb(c)) for _, c in colours if not isinstance(c, Spectrum)]
             + [("emission", _rgb(getattr(li, k.attribute))) for li in scene.lights for k in li.KEYS
                if k.check is check_emission and not isinstance(getattr(li, k.attribute), Spectrum)])
    # Per pixel: the shape it shows (pure pixels only), whose lobe colours apply.
    owner = np.full(ctx.mask.shape, -1)
    for k in range(len(scene.shapes)):
        owner[ctx.base.object_mask(k)] = k
    correction = np.zeros(ctx.base.image.shape)
    for light in scene.lights:
        emitted = [k for k in light.KEYS if k.check is check_emission]
        if not emitted:
            continue
        attr = emitted[0].attribute
        emission = getattr(light, attr)
        lum = max(float(np.dot(REC709_LUMINANCE, _rgb(emission))), 1e-30)
        lone = light.with_(**{attr: (lum, lum, lum)})
        for lobe in (0, 1):
            shapes = []
            for s in scene.shapes:
                w = _white(s.reference_material)[lobe]
                shapes.append(Shape(s.kind, w if w is not None else _black(), dict(s.params), s.to_world, s.name))
            t0 = time.perf_counter()
            geometry = LocalRenderer(replace(scene, shapes=shapes, lights=[lone]), effects=fx).render(
                spp=LOCAL_SPP, seed=7).image[..., 1] / lum
            ctx.local_seconds += time.perf_counter() - t0
            for k, s in enumerate(scene.shapes):
                colour = _lobe_colours(s.reference_material)[lobe]
                if colour is None:
                    continue
                spectral, _ = bounce_colours(emission, [colour])
                product = np.asarray(_rgb(emission), dtype=np.float64) * _rgb_transport_colour(s.reference_material, lobe, colour)
                here = owner == k
                correction[here] += geometry[here, None] * (spectral - product)
    base = ctx.base.image.astype(np.float64)
    predicted = np.maximum(base + correction, 0.0)
    value = metrics(base, predicted, ctx.mask, ctx.exposure)
    sigma = {m: 0.1 * v for m, v in value.items()}
    evidence, reason = "closed form", ("spectral colours of each light × lobe colour (colour-science, Mitsuba's "
                                       "upsampling) on the local renderer's geometry")
    images = ctx.bounce_images
    if images is not None:
        # Light that bounced: the pilot's depth-∞ minus depth-2 image, its colour changed as two
        # reflections change it (the mean two-bounce ratio over the scene's diffuse colours).
        indirect = 0.5 * ((images[0, -1] - images[0, 2]) + (images[1, -1] - images[1, 2]))
        factor = _two_bounce_factor(scene)
        up = _upsample(indirect * (factor - 1.0), base.shape)
        alt = metrics(base, np.maximum(predicted + up, 0.0), ctx.mask, ctx.exposure)
        sigma = {m: abs(alt[m] - value[m]) + 0.1 * value[m] for m in PLAN_METRICS}
        value = {m: max(value[m], alt[m]) for m in PLAN_METRICS}
        reason += "; light that bounced from the pilot, recoloured by two-bounce colours"
    return Prediction("spectral", "reference", value, sigma, evidence, reason, setting={"spectral": False})


def _black():
    from brdfkit.brdf import Lambert

    return Lambert(0.0)


def _two_bounce_factor(scene) -> np.ndarray:
    """Mean over pairs of the scene's diffuse colours, under its brightest light, of the two-bounce
    spectral colour over the RGB product (per channel)."""
    from .spectral import bounce_colours

    colours = [c for s in scene.shapes for c in [_lobe_colours(s.reference_material)[0]] if c is not None and max(_rgb(c)) > 0]
    from brdfkit.lights.base import check_emission

    lights = [getattr(li, k.attribute) for li in scene.lights for k in li.KEYS if k.check is check_emission]
    if not colours or not lights:
        return np.ones(3)
    light = max(lights, key=lambda e: max(_rgb(e)))
    ratios = []
    for a in colours[:6]:
        for b in colours[:6]:
            spectral, product = bounce_colours(light, [a, b])
            ratios.append(np.where(np.abs(product) > 1e-12, spectral / np.where(product != 0, product, 1.0), 1.0))
    return np.clip(np.mean(ratios, axis=0), 0.0, 10.0)


def _upsample(img: np.ndarray, shape) -> np.ndarray:
    """Nearest-neighbour upsampling of a pilot image to the full resolution."""
    h, w = shape[:2]
    ys = np.minimum((np.arange(h) + 0.5) * img.shape[0] / h, img.shape[0] - 1).astype(int)
    xs = np.minimum((np.arange(w) + 0.5) * img.shape[1] / w, img.shape[1] - 1).astype(int)
    return img[ys][:, xs]


#: Monte Carlo error falls as spp^(−1/2); FLIP and ΔE2000 are locally linear in a small error, relMSE
#: is its square — the exponents of the noise model, checked by ``brdfkit bench planner``.
NOISE_EXPONENTS = {"flip_ldr": 0.5, "delta_e2000": 0.5, "relmse": 1.0}


@dataclass
class NoiseModel:
    """A render's error from noise against the converged image, A·spp^(−β) per metric (β fixed,
    :data:`NOISE_EXPONENTS`; A measured), and its cost per sample per pixel."""

    a: dict[str, float]
    beta: dict[str, float]
    seconds_per_spp: float

    def at(self, spp: int) -> dict[str, float]:
        return {m: self.a[m] * spp ** (-self.beta[m]) for m in PLAN_METRICS}

    def spp_for(self, metric: str, value: float, *, lo: int = 2, hi: int = 1 << 16) -> int:
        """The smallest power of two of samples whose predicted noise error is at most ``value``."""
        spp = lo
        while spp < hi and self.at(spp)[metric] > value:
            spp *= 2
        return spp


def noise_model(ctx: Context, *, spectral: bool = False, max_depth: int = -1) -> NoiseModel:
    """Two independent full-resolution renders at :data:`NOISE_SPP` spp: their metric difference over
    √2 is each one's own error from the converged image there, which fixes A."""
    a, t = _mitsuba(ctx.scene, depth=max_depth, spp=NOISE_SPP, seed=11, spectral=spectral)
    b, t2 = _mitsuba(ctx.scene, depth=max_depth, spp=NOISE_SPP, seed=12, spectral=spectral)
    ctx.pilot_seconds += t + t2
    vals = {m: v / math.sqrt(2.0) for m, v in metrics(a, b, ctx.mask, ctx.exposure).items()}
    amp = {m: vals[m] * NOISE_SPP ** NOISE_EXPONENTS[m] for m in PLAN_METRICS}
    return NoiseModel(amp, dict(NOISE_EXPONENTS), 0.5 * (t + t2) / NOISE_SPP)
