"""Run the suite: per scene, the reference, the local variants, the Mitsuba spp ladders, the metrics.

For each scene the planner (:mod:`brdfkit.plan`) decides which variants can differ:

- the local renderer: Phong shading with every effect the scene has (the *base* variant) at a
  small supersampling ladder; flat and Gouraud shading where the scene has meshes; shadows off
  where something can cast a shadow; ambient off where there is ambient light; fewer and more
  area-light samples where there are area lights;
- Mitsuba's ``path`` integrator at ``max_depth = 2`` (direct light only) over the spp ladder,
  and at depths 3, 5 and ∞ where light can interreflect.

Every candidate is compared with the converged global-illumination reference (``max_depth = -1``),
and every metric is stated next to its noise floor — the same metric between the reference and
an independent one (another seed) at the same spp.  Run times exclude kernel compilation, which
is reported beside them (:mod:`brdfkit.report.timing`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfkit.display import AUTO_EXPOSURE_MEDIAN, auto_exposure  # noqa: F401 - the one exposure rule
from brdfkit.effects import Effects
from brdfkit.plan import Plan, plan
from brdfkit.progress import progress
from brdfkit.scene.model import Scene

from .objects import model_groups, pool_all, regions, scene_objects
from .questions import ask
from .timing import timed

#: Mitsuba spp ladder of the full study (powers of 4 from 1 to 1024).
FULL_LADDER = (1, 4, 16, 64, 256, 1024)
#: The ladder of ``--quick`` (CI and first looks): stops where a 2-core laptop takes seconds.
QUICK_LADDER = (1, 4, 16, 64)
#: Path depths studied (2 = direct light only, -1 = unbounded).
DEPTHS = (2, 3, 5, -1)
#: Reference: unbounded path tracing at this spp, two seeds (the second gives the noise floor).
REFERENCE_SPP = 4096
REFERENCE_SEEDS = (0, 1)
#: Local renderer supersampling ladder of the base variant: local renders cost milliseconds, so the
#: ladder goes far enough that pixel integration (antialiasing) stops hiding the shading error.
LOCAL_SPP = (1, 4, 16, 64, 256)
#: spp of the other local variants.
LOCAL_VARIANT_SPP = 64
#: The base variant's rung shown in the image grid and the summary: the top of the ladder, where the
#: local render's own pixel-integration noise is smallest.
BASE_SPP = LOCAL_SPP[-1]
#: The base variant's method name: the *shading* mode is named as such, never as a bare "phong" that
#: reads as the Phong BRDF (the *model*).
BASE_METHOD = "local (Phong shading)"
#: Area-light samples per pixel sample for the local variants that vary them (16 is the default).
AREA_SAMPLE_LADDER = (4, 64)
#: The metrics computed for every comparison (all of brdfkit.compare's but HDR-FLIP).
REPORT_METRICS = ("flip_ldr", "ssim", "psnr", "delta_e2000", "rmse", "relmse")
#: HDR-FLIP costs about a second per image (it sweeps up to 25 exposures on dark backgrounds), so by
#: default it is computed for the base local render only (the one the summary states); ``all_metrics``
#: computes it everywhere.
SLOW_METRICS = ("flip_hdr",)
#: Pixels that count: those a camera ray hits geometry in, by the local render's coverage.
COVERAGE_MIN = 0.5




@dataclass
class Candidate:
    """One render compared with the reference."""

    method: str  # the series in the plot: "local (Phong shading)", "mitsuba depth 2", ...
    label: str  # what the image grid and tables call it
    renderer: str  # "local" | "mitsuba"
    spp: int
    max_depth: int | None
    settings: dict
    image: np.ndarray
    seconds: float
    compile_seconds: float
    metrics: dict[str, float] = field(default_factory=dict)
    maps: dict[str, np.ndarray] = field(default_factory=dict)
    significant_fraction: float = float("nan")
    #: the render's own variance of its pixel mean, (H, W, 3); None where it is not measured (1 spp)
    variance: np.ndarray | None = None
    #: against the reference, by brdfkit.compare.noise.noise_verdict (both renders' own variances):
    #: "agrees within noise" or "differs"; None without a variance
    verdict: str | None = None
    #: the share of covered pixel-channels beyond the verdict's threshold (it allows 0.25 %)
    verdict_failed_fraction: float = float("nan")
    #: region key (:func:`brdfkit.report.objects.regions`) → metric → value over that region's pixels
    by_region: dict[str, dict[str, float]] = field(default_factory=dict)
    #: machine-independent work (:mod:`brdfkit.render.work`), None where it is not counted
    work: object | None = None


@dataclass
class SceneResult:
    scene: Scene
    plan: Plan
    reference: object  # brdfkit.render.references.Reference
    reference_seconds: float
    floors: dict[str, float]
    mask: np.ndarray
    exposure: float
    candidates: list[Candidate]
    skipped: dict[str, str]
    #: the scene's objects and model groups with their own pixels (:mod:`brdfkit.report.objects`)
    objects: list = field(default_factory=list)
    groups: list = field(default_factory=list)
    #: region key → metric → noise floor over that region (the two references)
    region_floors: dict[str, dict[str, float]] = field(default_factory=dict)
    #: correctness and approximation (:mod:`brdfkit.report.questions`)
    questions: object | None = None


@dataclass(frozen=True)
class SuiteOptions:
    ladder: tuple[int, ...] = FULL_LADDER
    reference_spp: int = REFERENCE_SPP
    store: Path | None = None  # None: the default stores (brdfkit.render.references.default_stores)
    #: display exposure in stops for every scene; None chooses one per scene (:func:`auto_exposure`)
    exposure: float | None = None
    progress: bool | None = None
    all_metrics: bool = False


def _mitsuba_candidates(scene: Scene, p: Plan, opts: SuiteOptions, bar) -> list[Candidate]:
    """The Mitsuba ladders, each render with its own variance of the mean from per-sample moments
    (:func:`brdfkit.render.moments.render_moments`; timed with the render, the moments included).

    Per-sample moments rather than independent passes, by measurement on the same samples (``brdfkit
    bench calibration --scenes cornell-box,ground-shadows,material-row,lowpoly --estimator both``, 64-px
    central windows, 20 seeds at 16, 64 and 256 spp): with each pixel's variance alone both fail the
    heavy-tailed scenes at 16 spp (false positives over the 12 scene × spp cells: moments 42.5 %,
    8 passes 41.7 %); with the verdict's 3×3 pooling both give 0 %, and moments catch depth 2 in
    240 of 240 trials where 8 passes (7 degrees of freedom) miss lowpoly at 16 spp in 19 of 20.
    A 1-spp rung has no variance estimate (one sample per pixel) and so no verdict."""
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene, render_mitsuba
    from brdfkit.render.moments import MAX_SAMPLES_PER_PASS, MIN_SPP, emission_scale, render_moments

    out = []
    scale = emission_scale(scene)
    pixels = int(scene.camera.width) * int(scene.camera.height)
    for depth in p.mitsuba_depths(DEPTHS):
        mi_scene = build_mitsuba_scene(scene, max_depth=depth, spp=1, effects=Effects(spectral=scene.has_spectra()))
        name = "∞" if depth == -1 else str(depth)
        for spp in opts.ladder:
            if spp >= MIN_SPP:
                # Passes only as memory needs them (each pass re-launches the integrator: ~50 ms).
                passes = max(1, -(-spp * pixels // MAX_SAMPLES_PER_PASS))
                t = timed(lambda: render_moments(mi_scene, spp=spp, seed=1000 + spp, passes=passes, progress=False,
                                                 scale=scale))
                image, variance = t.value.image, t.value.variance
            else:
                t = timed(lambda: render_mitsuba(mi_scene, spp=spp, seed=1000 + spp)[..., :3])
                # A spectral render's colours outside the sRGB gamut have negative components: clipped
                # at 0, as render_moments clips its mean (and the display transform every colour).
                image, variance = np.maximum(t.value, 0.0), None
            out.append(Candidate(method=f"mitsuba depth {name}", label=f"Mitsuba path, depth {name}, {spp} spp",
                                 renderer="mitsuba", spp=spp, max_depth=depth, settings={"integrator": "path"},
                                 image=image, seconds=t.seconds, compile_seconds=t.compile_seconds,
                                 variance=variance))
            bar.update(1)
    return out


def local_variants(p: Plan) -> list[tuple[str, str, dict, tuple[int, ...]]]:
    """(method, label, Effects changes, spp ladder) for every local variant the plan calls for."""
    variants = [(BASE_METHOD, "local, Phong shading", {}, LOCAL_SPP)]
    if p.meshes:
        variants += [("local (Gouraud shading)", "local, Gouraud shading", {"shading": "gouraud"}, (LOCAL_VARIANT_SPP,)),
                     ("local (flat shading)", "local, flat shading", {"shading": "flat"}, (LOCAL_VARIANT_SPP,))]
    if p.shadows:
        variants.append(("local (no shadows)", "local, no shadows", {"shadows": False}, (LOCAL_VARIANT_SPP,)))
    if p.ambient:
        variants.append(("local (no ambient)", "local, no ambient", {"ambient": False}, (LOCAL_VARIANT_SPP,)))
    if p.area_lights:
        for n in AREA_SAMPLE_LADDER:
            variants.append((f"local ({n} area-light samples)", f"local, {n} area-light samples",
                             {"area_samples": n}, (LOCAL_VARIANT_SPP,)))
    return variants


def _local_candidates(scene: Scene, p: Plan, bar) -> list[Candidate]:
    from brdfkit.render.local import LocalRenderer
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.work import local_work

    out = []
    for method, label, changes, ladder in local_variants(p):
        effects = p.local_effects(**changes)  # simulate only what the scene calls for
        mi_scene = build_mitsuba_scene(scene, integrator="brdfkit_local", spp=1, effects=effects)
        # Untimed warm-up: the first renderer of a scene builds the per-model albedo tables (cached for
        # every later one) and traces the integrator once; without it the first rung of each ladder
        # alone pays that (up to 0.1 s), and its knee would move for a reason that is not its spp.
        LocalRenderer(scene, effects=effects, mi_scene=mi_scene).render(spp=1, seed=7, aovs=False)
        for spp in ladder:
            # The Gouraud/flat pre-pass is shading work, so construction is timed with the render.
            def render_once(spp=spp):
                renderer = LocalRenderer(scene, effects=effects, mi_scene=mi_scene)
                return renderer, renderer.render(spp=spp, seed=7)

            t = timed(render_once)
            renderer, rendered = t.value
            out.append(Candidate(method=method, label=f"{label}, {spp} spp", renderer="local", spp=spp,
                                 max_depth=None, settings=dict(changes), image=rendered.image,
                                 seconds=t.seconds, compile_seconds=t.compile_seconds))
            if method == BASE_METHOD:
                # Work is counted for the Phong-shading ladder (every hit shaded per pixel); the
                # Gouraud/flat variants light vertices or faces in a pre-pass instead.
                pixels = rendered.image.shape[0] * rendered.image.shape[1]
                out[-1].work = local_work(spp=spp, pixels=pixels, covered_fraction=float(np.mean(rendered.mask)),
                                          light_samples=renderer.n_samples, shadows=effects.shadows)
            if method == BASE_METHOD and spp == BASE_SPP:
                out[-1].settings["coverage"] = rendered.mask
                out[-1].settings["renderer"] = (mi_scene, effects)
                out[-1].settings["local_render"] = rendered
            bar.update(1)
    return out


def _local_variance(scene: Scene, mi_scene, effects, spp: int = BASE_SPP) -> tuple[np.ndarray, np.ndarray]:
    """(image, variance of the mean) of a local render at ``spp`` and seed 7, from per-sample moments
    (untimed).  The passes and their seeds are the local renderer's own (:meth:`LocalRenderer.render`),
    so the image is that render's and the variance is its own."""
    from brdfkit.render.local import MAX_SAMPLES_PER_PASS, LocalRenderer
    from brdfkit.render.moments import render_moments

    renderer = LocalRenderer(scene, effects=effects, mi_scene=mi_scene)
    passes = max(1, -(-spp * int(scene.camera.width) * int(scene.camera.height) // MAX_SAMPLES_PER_PASS))
    m = render_moments(mi_scene, integrator=renderer.integrator(aovs=False), spp=spp, seed=7, passes=passes,
                       progress=False)
    return m.image, m.variance


@dataclass
class LocalOnlyResult:
    """A scene with no global-illumination counterpart (``Scene.gi_counterpart`` False: NPR): its local
    render only — no reference, no metrics, since nothing in light transport is what it approximates."""

    scene: Scene
    effects: Effects
    image: np.ndarray
    seconds: float
    compile_seconds: float
    why: str = ("drawn non-photorealistically (Gooch's tone, lines): no global-illumination counterpart, "
                "so it is shown without metrics against GI")


def run_local_only(scene: Scene, opts: SuiteOptions) -> LocalOnlyResult:
    """The local render of a scene without a GI counterpart, at the base variant's spp."""
    from brdfkit.render.local import LocalRenderer

    effects = plan(scene).local_effects()
    t = timed(lambda: LocalRenderer(scene, effects=effects).render(spp=BASE_SPP, seed=7, progress=opts.progress))
    return LocalOnlyResult(scene=scene, effects=effects, image=t.value.image, seconds=t.seconds,
                           compile_seconds=t.compile_seconds)


def run_scene(scene: Scene, opts: SuiteOptions) -> SceneResult:
    from brdfkit.compare import compare
    from brdfkit.compare.noise import noise_floor, noise_verdict, pooled_variance, z_test
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.moments import MIN_SPP
    from brdfkit.render.references import get_reference

    p = plan(scene)
    n_local = sum(len(v[3]) for v in local_variants(p))
    n_mitsuba = len(p.mitsuba_depths(DEPTHS)) * len(opts.ladder)
    with progress(total=n_local + n_mitsuba + len(REFERENCE_SEEDS), desc=f"report {scene.name}",
                  unit="render", enabled=opts.progress) as bar:
        refs = []
        for seed in REFERENCE_SEEDS:
            t = timed(lambda: get_reference(scene, spp=opts.reference_spp, max_depth=-1, seed=seed,
                                            store=opts.store, progress=False,
                                            effects=Effects(spectral=scene.has_spectra())))
            # A stored reference loads in milliseconds: report the time its render took.
            refs.append((t.value, float(t.value.meta.get("render_time_s", t.seconds + t.compile_seconds))))
            bar.update(1)
        ref = refs[0][0]
        candidates = _local_candidates(scene, p, bar) + _mitsuba_candidates(scene, p, opts, bar)

    base = next(c for c in candidates if c.method == BASE_METHOD and c.spp == BASE_SPP)
    mask = np.asarray(base.settings.pop("coverage")) >= COVERAGE_MIN
    base_render = base.settings.pop("local_render")
    base_variance = _local_variance(scene, *base.settings.pop("renderer"))
    if not mask.any():
        mask = np.ones(mask.shape, dtype=bool)
    exposure = auto_exposure(ref.image, mask) if opts.exposure is None else opts.exposure
    objects = scene_objects(scene, base_render, mask)
    groups = model_groups(objects)
    regs = regions(objects, groups)
    _path_work(scene, p, candidates)
    every = REPORT_METRICS + SLOW_METRICS
    floor_results = noise_floor(ref.image, refs[1][0].image, metrics=every, exposure=exposure, mask=mask)
    floors = {k: r.value for k, r in floor_results.items()}
    region_floors = pool_all(floor_results, regs, reference=ref.image, test=refs[1][0].image, exposure=exposure)
    local_scenes: dict[str, tuple] = {}  # method → (mi.Scene, Effects) of the local variants' variances
    for c in candidates:
        names = every if (opts.all_metrics or c is base) else REPORT_METRICS
        results = compare(ref.image, c.image, metrics=names, exposure=exposure, mask=mask)
        c.metrics = {k: results[k].value if k in results else float("nan") for k in every}
        c.by_region = pool_all(results, regs, reference=ref.image, test=c.image, exposure=exposure)
        if c is base:
            c.maps = {k: r.map for k, r in results.items() if r.map is not None}
        tested = c.image
        if c is base:
            # The local render integrates each pixel with BASE_SPP samples: its own variance counts.
            tested, c.variance = base_variance
        elif c.renderer == "local" and c.spp >= MIN_SPP:
            if c.method not in local_scenes:
                effects = p.local_effects(**c.settings)
                local_scenes[c.method] = (build_mitsuba_scene(scene, integrator="brdfkit_local", spp=1,
                                                              effects=effects), effects)
            tested, c.variance = _local_variance(scene, *local_scenes[c.method], spp=c.spp)
        if c.variance is not None:
            # Every variance is the render's own (per-sample moments), never one borrowed from the reference;
            # the map is drawn with the verdict's pooled variances, so it marks what the verdict counts.
            zt = z_test(ref.image, tested, reference_variance=pooled_variance(ref.variance),
                        test_variance=pooled_variance(c.variance), mask=mask)
            if c is base:
                c.maps["significant"] = zt.significant
            c.significant_fraction = zt.fraction
            nv = noise_verdict(ref.image, tested, reference_variance=ref.variance, test_variance=c.variance,
                               reference_spp=ref.meta.get("spp"), test_spp=c.spp, mask=mask)
            c.verdict, c.verdict_failed_fraction = nv.text, nv.failed_fraction

    questions = ask(scene, p, reference=ref.image, base=base, candidates=candidates, covered=mask, regions=regs,
                    exposure=exposure)
    skipped = {k: v for k, v in p.reasons.items()}
    return SceneResult(scene=scene, plan=p, reference=ref, reference_seconds=refs[0][1], floors=floors,
                       mask=mask, exposure=exposure, candidates=candidates, skipped=skipped, objects=objects,
                       groups=groups, region_floors=region_floors, questions=questions)


def _path_work(scene: Scene, p: Plan, candidates: list[Candidate]) -> None:
    """Each Mitsuba rung's work (:func:`brdfkit.render.work.path_work`): one probe per depth, scaled per spp."""
    from brdfkit.render.mitsuba_scene import build_mitsuba_scene
    from brdfkit.render.work import path_work

    for depth in sorted({c.max_depth for c in candidates if c.renderer == "mitsuba"}):
        mi_scene = build_mitsuba_scene(scene, max_depth=depth, spp=1, effects=Effects(spectral=scene.has_spectra()))
        per_spp = path_work(mi_scene, max_depth=depth, spp=1)
        for c in candidates:
            if c.renderer == "mitsuba" and c.max_depth == depth:
                c.work = per_spp.scaled(c.spp)
