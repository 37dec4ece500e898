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
  bounces alone; and the full-resolution noise at 16, 32 and 64 spp, to which the noise model's
  exponent and scale are fitted (:func:`noise_model`); those pilots pooled are the truth the local
  renderer's whole gap to full transport is measured against (:func:`predict_local_gap`).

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
#: Sampler seed of the local renders that predict (every pair shares its pixel samples); the area-light
#: noise estimate renders with the next one.
LOCAL_SEED = 7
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
    #: the noise pilots' moment renders by transport (True: spectral), for the local renderer's gap
    noise_renders: dict = field(default_factory=dict)


def metrics(reference, test, mask, exposure, *, ppd_scale: float = 1.0) -> dict[str, float]:
    """The planner's metrics between two images over the mask (FLIP at a scaled ppd for pilots)."""
    from brdfkit.compare import compare
    from brdfkit.compare.flip import DEFAULT_PPD, flip_ldr

    out = {k: v.value for k, v in compare(reference, test, metrics=["delta_e2000", "relmse"], exposure=exposure,
                                            mask=mask).items()}
    out["flip_ldr"] = flip_ldr(reference, test, exposure=exposure, mask=mask, ppd=DEFAULT_PPD * ppd_scale).value
    return {m: float(out[m]) for m in PLAN_METRICS}


def render_noise(a, b, mask, exposure, *, ppd_scale: float = 1.0) -> dict[str, float]:
    """One render's noise in each planner metric, from two renders of independent seeds: the metric between
    them / √2 (their difference carries both renders' noise)."""
    return {m: v / math.sqrt(2.0) for m, v in metrics(a, b, mask, exposure, ppd_scale=ppd_scale).items()
            if m in PLAN_METRICS}


def _local(ctx: Context | None, scene: Scene, effects: Effects, *, spp: int = LOCAL_SPP, seed: int = LOCAL_SEED):
    from brdfkit.render.service import Method, render

    t0 = time.perf_counter()
    r = render(scene, Method.local(effects), spp=spp, seed=seed)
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
    other = metrics(converged.image, _local(ctx, pilot, fx.with_(area_samples=chosen), seed=LOCAL_SEED + 1).image,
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
    """A pilot's image and its run time (compiled first: the pilot's cost is its run time)."""
    from brdfkit.render.service import Method, render

    r = render(scene, Method.mitsuba(max_depth=depth, spectral=spectral, aovs=False), spp=spp, seed=seed, timed=True)
    return r.image, r.seconds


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


def predict_local_gap(ctx: Context, effects: Effects, *, spp: int = LOCAL_SPP) -> Prediction:
    """The local renderer's whole error against full light transport: the local render (``effects``,
    ``spp``) at full resolution against the noise pilots of the scene's own transport (spectral where
    it gives spectra; :func:`noise_model` must have run for it), pooled: :data:`NOISE_RENDERS` ×
    :data:`NOISE_SPP` spp at full depth.  σ: the spread against each half of the pilots.  The pilots'
    own noise is in the measurement: it can only make the gap look larger."""
    from brdfkit.render.moments import combine

    renders = ctx.noise_renders[ctx.scene.has_spectra()]
    half = len(renders) // 2

    def pooled(rs):
        out = rs[0]
        for r in rs[1:]:
            out = combine(out, r)
        return out

    local = _local(ctx, ctx.scene, effects, spp=spp).image
    value = metrics(pooled(renders).image, local, ctx.mask, ctx.exposure)
    halves = [metrics(pooled(rs).image, local, ctx.mask, ctx.exposure) for rs in (renders[:half], renders[half:])]
    sigma = {m: abs(halves[0][m] - halves[1][m]) + 0.1 * value[m] for m in PLAN_METRICS}
    truth = f"{'spectral' if ctx.scene.has_spectra() else 'RGB'} Mitsuba, depth ∞, {len(renders) * NOISE_SPP} spp"
    return Prediction("local renderer against full transport", "local", value, sigma, "pilot",
                      f"the local renderer ({spp} spp) against the noise pilots pooled ({truth}), full resolution",
                      setting={"spp": spp})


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
    from brdfkit.render.service import Method, render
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
            geometry = render(replace(scene, shapes=shapes, lights=[lone]), Method.local(fx, aovs=False),
                              spp=LOCAL_SPP, seed=LOCAL_SEED).image[..., 1] / lum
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


#: The textbook exponents: Monte Carlo error falls as spp^(−1/2), and a metric locally linear in a small
#: error (FLIP, ΔE2000) would follow it, relMSE (its square) as spp^(−1).  The planner does not assume
#: them: it measures β (:func:`noise_model`); they are what it reports the measured ones against, and
#: what a scene with no measurable noise keeps.
NOISE_EXPONENTS = {"flip_ldr": 0.5, "delta_e2000": 0.5, "relmse": 1.0}


@dataclass
class NoiseModel:
    """A render's error from noise against the converged image, per metric: A·spp^(−β), with A and β
    fitted in log space to measured pilots (:func:`noise_model`), their uncertainty (one σ of log A and
    of β, and their covariance), the evidence, and the render's cost per sample per pixel."""

    a: dict[str, float]
    beta: dict[str, float]
    seconds_per_spp: float
    sigma_log_a: dict[str, float] = field(default_factory=dict)
    sigma_beta: dict[str, float] = field(default_factory=dict)
    cov: dict[str, float] = field(default_factory=dict)  # cov(log A, β)
    #: the fit's x̄ (mean log spp) is implied by cov; what was measured: pilot spp, seeds, values
    evidence: dict = field(default_factory=dict)

    def at(self, spp: int) -> dict[str, float]:
        """The predicted noise at ``spp``, per metric (the fit's central value)."""
        return {m: self.a[m] * spp ** (-self.beta[m]) for m in PLAN_METRICS}

    def sigma_log_at(self, metric: str, spp: int) -> float:
        """One σ of the predicted log noise at ``spp`` (the fit's, growing away from the pilots' spp)."""
        x = math.log(spp)
        var = (self.sigma_log_a.get(metric, 0.0) ** 2 + (x * self.sigma_beta.get(metric, 0.0)) ** 2
               - 2.0 * x * self.cov.get(metric, 0.0))
        return math.sqrt(max(var, 0.0))

    def upper(self, spp: int) -> dict[str, float]:
        """The predicted noise at ``spp`` plus two σ of the fit (in log space): what the spp choice meets."""
        central = self.at(spp)
        return {m: central[m] * math.exp(2.0 * self.sigma_log_at(m, spp)) for m in PLAN_METRICS}

    def spp_for(self, metric: str, value: float, *, lo: int = 2, hi: int = 1 << 16) -> int:
        """The smallest power of two of samples whose predicted noise, plus two σ, is at most ``value``."""
        spp = lo
        while spp < hi and self.upper(spp)[metric] > value:
            spp *= 2
        return spp

    def to_json(self) -> dict:
        return {"model": "noise = a · spp^(−beta), fitted in log space", "a": self.a, "beta": self.beta,
                "sigma_log_a": self.sigma_log_a, "sigma_beta": self.sigma_beta, "cov_log_a_beta": self.cov,
                "textbook_beta": dict(NOISE_EXPONENTS), "seconds_per_spp": self.seconds_per_spp,
                "evidence": self.evidence}


#: Noise pilots: NOISE_RENDERS independent full-resolution renders of NOISE_SPP spp each (seeds
#: NOISE_SEED, NOISE_SEED + 1, ...), full depth.  Pooled in disjoint halves they give pairs of
#: independent estimates at NOISE_SPP · 2^k spp (k = 0, 1, 2: 4 pairs at 16, 2 at 32, 1 at 64): the
#: metric between a pair over √2 is each one's error from the converged image.
NOISE_SPP = 16
NOISE_RENDERS = 8
NOISE_SEED = 11
#: A measured noise below this is no noise (a scene every sample of a pixel sees alike).
NOISE_FLOOR = 1e-9


def fit_noise(points: list[tuple[int, float]]) -> tuple[float, float, float, float, float]:
    """(A, β, σ(log A), σ(β), cov(log A, β)) of noise = A·spp^(−β) by least squares on
    (log spp, log noise) over ``points`` [(spp, noise), ...]: the residuals' scatter gives the
    uncertainty (at least two spp values and three points; noise > 0)."""
    x = np.log(np.asarray([p[0] for p in points], dtype=np.float64))
    y = np.log(np.asarray([p[1] for p in points], dtype=np.float64))
    n = len(x)
    if n < 3 or np.ptp(x) == 0:
        raise ValueError("fit_noise: needs three or more points at two or more sample counts")
    xm = x.mean()
    sxx = float(((x - xm) ** 2).sum())
    slope = float(((x - xm) * (y - y.mean())).sum() / sxx)
    intercept = float(y.mean() - slope * xm)
    s2 = float(((y - intercept - slope * x) ** 2).sum() / (n - 2))
    var_b = s2 / sxx
    var_a = s2 * (1.0 / n + xm * xm / sxx)
    cov = -xm * s2 / sxx  # cov(intercept, slope); β = −slope, so cov(log A, β) = −cov(intercept, slope)
    return math.exp(intercept), -slope, math.sqrt(var_a), math.sqrt(var_b), -cov


def noise_pairs(images: list, mask, exposure: float, *, ppd_scale: float = 1.0) -> dict:
    """{spp: [metrics of one pair / √2, ...]} from independent equal-spp renders (their
    :attr:`~brdfkit.render.service.Render.moments`), pooled in disjoint halves: 2^k renders per side."""
    from brdfkit.render.moments import combine

    out = {}
    group = 1
    while 2 * group <= len(images):
        sides = []
        for start in range(0, len(images) - group + 1, group):
            pooled = images[start]
            for other in images[start + 1:start + group]:
                pooled = combine(pooled, other)
            sides.append(pooled)
        values = []
        for k in range(0, len(sides) - 1, 2):
            values.append(render_noise(sides[k].image, sides[k + 1].image, mask, exposure, ppd_scale=ppd_scale))
        out[int(sides[0].spp)] = values
        group *= 2
    return out


def model_from_pairs(pairs: dict, seconds_per_spp: float, evidence: dict) -> NoiseModel:
    """The noise model fitted to :func:`noise_pairs`'s measurements, per metric."""
    a, beta, sa, sb, cov = {}, {}, {}, {}, {}
    measured = {m: {str(spp): [v[m] for v in vals] for spp, vals in pairs.items()} for m in PLAN_METRICS}
    for m in PLAN_METRICS:
        points = [(spp, v[m]) for spp, vals in pairs.items() for v in vals if v[m] > NOISE_FLOOR]
        if len({p[0] for p in points}) < 2 or len(points) < 3:
            # No measurable noise: none predicted at any spp (a scene whose pixels every sample sees alike).
            a[m], beta[m], sa[m], sb[m], cov[m] = 0.0, NOISE_EXPONENTS[m], 0.0, 0.0, 0.0
            continue
        a[m], beta[m], sa[m], sb[m], cov[m] = fit_noise(points)
    return NoiseModel(a, beta, seconds_per_spp, sa, sb, cov, dict(evidence, measured=measured))


def noise_model(ctx: Context, *, spectral: bool = False, max_depth: int = -1) -> NoiseModel:
    """The measured noise model: :data:`NOISE_RENDERS` independent full-resolution renders at
    :data:`NOISE_SPP` spp, paired at 16, 32 and 64 spp (:func:`noise_pairs`), A and β fitted in
    log space with their uncertainty (:func:`fit_noise`)."""
    from brdfkit.render.service import Method, render

    method = Method.mitsuba(max_depth=max_depth, spectral=spectral, aovs=False)
    renders, seconds = [], 0.0
    seeds = [NOISE_SEED + k for k in range(NOISE_RENDERS)]
    for seed in seeds:
        r = render(ctx.scene, method, spp=NOISE_SPP, seed=seed, timed=True)
        renders.append(r.moments)
        seconds += r.seconds
    ctx.pilot_seconds += seconds
    ctx.noise_renders[spectral] = renders
    pairs = noise_pairs(renders, ctx.mask, ctx.exposure)
    evidence = {"pilot": f"{NOISE_RENDERS} Mitsuba renders at {NOISE_SPP} spp, full resolution, depth "
                         f"{'∞' if max_depth == -1 else max_depth}, {'spectral' if spectral else 'RGB'}; pooled "
                         "in disjoint halves; noise = metric between the two halves / √2",
                "pilot_spp": sorted(pairs), "render_spp": NOISE_SPP, "seeds": seeds,
                "seconds": round(seconds, 3)}
    return model_from_pairs(pairs, seconds / (NOISE_RENDERS * NOISE_SPP), evidence)
