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
an independent one (another seed) at the same spp.  Every render goes through the render service
(:func:`brdfkit.render.service.render`: it builds each scene's Mitsuba scenes once, and every render of
>= 2 spp carries its own variance); run times exclude kernel compilation, which is reported beside them
(:mod:`brdfkit.render.timing`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfkit.display import AUTO_EXPOSURE_MEDIAN, auto_exposure  # noqa: F401 - the one exposure rule
from brdfkit.effects import Effects
from brdfkit.plan import Plan, plan
from brdfkit.progress import progress
from brdfkit.render.references import SUITE_SEEDS, SUITE_SPP
from brdfkit.scene.model import Scene

from .objects import model_groups, pool_all, regions, scene_objects
from .questions import ask
from brdfkit.render.timing import spread, timed

#: Mitsuba spp ladder of the full study (powers of 4 from 1 to 1024).
FULL_LADDER = (1, 4, 16, 64, 256, 1024)
#: The ladder of ``--quick`` (CI and first looks): stops where a 2-core laptop takes seconds.
QUICK_LADDER = (1, 4, 16, 64)
#: Path depths studied (2 = direct light only, -1 = unbounded).
DEPTHS = (2, 3, 5, -1)
#: Reference: the committed references' settings, unbounded path tracing at 4096 spp, two seeds (the second
#: gives the noise floor).
REFERENCE_SPP, REFERENCE_SEEDS = SUITE_SPP, SUITE_SEEDS
#: Local renderer supersampling ladder of the base variant: local renders cost milliseconds, so the
#: ladder goes far enough that pixel integration (antialiasing) stops hiding the shading error.
LOCAL_SPP = (1, 4, 16, 64, 256)
#: Sampler seed of every local render (its pixel sample positions; the correctness pair shares them).
LOCAL_SEED = 7
#: Seed of a Mitsuba rung: this plus its spp (the rungs of one ladder draw disjoint samples).
LADDER_SEED_BASE = 1000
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
#: HDR-FLIP costs about a second per image (it sweeps up to 25 exposures on dark backgrounds) and the
#: page shows none of it, so it is computed only with ``all_metrics`` (``--all-metrics``), for every
#: render and the noise floor; its metrics.csv column is empty otherwise.
SLOW_METRICS = ("flip_hdr",)
#: Pixels that count: those a camera ray hits geometry in, by the local render's coverage.
COVERAGE_MIN = 0.5
#: Mitsuba rungs up to this spp are renders of their own; each rung above adds samples to the one below
#: it (:func:`ladder_steps`).  Below it a rung costs milliseconds, most of it launching the render, which
#: a chained rung would pay twice; above it the samples dominate.
CHAIN_FROM_SPP = 64
#: A Mitsuba rung above this spp is rendered only while the ladder still moves: where the two rungs
#: below it differ by more than the noise floor in LDR-FLIP, over all covered pixels or any scored
#: region.  A converging estimate's error falls like c/√spp, so each 4× step changes it by half the step
#: before; once a step changes it by less than the floor, all further steps together cannot change it
#: by more than that again: the ladder is within noise of converged, and its knee (:mod:`.cost`) is
#: decided.  A ladder stopped so is stated on the page.
ADAPTIVE_ABOVE_SPP = 256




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
    #: the image the verdict tests against the reference where it is not ``image`` itself (None)
    tested: np.ndarray | None = None
    #: the timing noise of ``seconds`` (the median of the render's timings): (low, high), the timings' range
    #: widened to at least ±MIN_RELATIVE_SPREAD (:func:`brdfkit.render.timing.spread`); a chained rung adds its two renders'
    seconds_spread: tuple[float, float] = (float("nan"), float("nan"))
    #: how many timings ``seconds`` is the median of (a chained rung: those of its own render)
    timings: int = 1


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
    #: Mitsuba method → the top spp of its ladder, for each ladder that stopped below the suite's top
    #: because it had converged (:data:`ADAPTIVE_ABOVE_SPP`)
    stopped: dict[str, int] = field(default_factory=dict)
    #: the second reference's image until :func:`score_scene` has computed every metric's floor from it
    floor_image: np.ndarray | None = None
    #: stand-in model → seconds of a local render with every object drawn by it (scenes whose materials
    #: name truths; :mod:`brdfkit.report.standins`)
    stand_in_seconds: dict[str, float] = field(default_factory=dict)
    #: the Dask worker that rendered, timed and scored this scene (``brdfkit report --scheduler``); "" in one process
    timed_on: str = ""
    #: one line per reference (seeds 0 and 1) on its measured convergence (:func:`~brdfkit.render.references.convergence_line`)
    reference_convergence: tuple = ()


@dataclass(frozen=True)
class SuiteOptions:
    ladder: tuple[int, ...] = FULL_LADDER
    #: None: the suite's references, rendered to their convergence criterion (the committed ones); an spp:
    #: references of exactly that many samples
    reference_spp: int | None = None
    store: Path | None = None  # None: the default stores (brdfkit.render.references.default_stores)
    #: display exposure in stops for every scene; None chooses one per scene (:func:`auto_exposure`)
    exposure: float | None = None
    progress: bool | None = None
    all_metrics: bool = False


def ladder_steps(ladder: tuple[int, ...], pixels: int) -> list[tuple[int, int, int, int]]:
    """How each rung of a Mitsuba spp ladder is rendered: ``(spp, samples, seed, passes)``.

    Rungs up to :data:`CHAIN_FROM_SPP` are renders of their own; each rung above adds ``samples`` =
    spp − (the rung below) with its own seed to the rung below (:func:`brdfkit.render.moments.combine`),
    so the top of a powers-of-4 ladder costs 1024 spp of samples, not 1365.  Passes as memory needs them
    (:data:`brdfkit.render.moments.MAX_SAMPLES_PER_PASS`), each of one power-of-two spp where it can
    (:func:`~brdfkit.render.moments.power_of_two_passes`: every rung above 1 spp then runs one compiled
    kernel); pass k uses Mitsuba seed seed·passes + k, and the seeds of one ladder are disjoint (tested)."""
    from brdfkit.render.moments import power_of_two_passes

    out, below = [], 0
    for spp in ladder:
        samples = spp - below if below >= CHAIN_FROM_SPP else spp
        out.append((spp, samples, LADDER_SEED_BASE + spp, min(samples, power_of_two_passes(samples, pixels))))
        below = spp
    return out


def _mitsuba_candidates(scene: Scene, p: Plan, opts: SuiteOptions, bar,
                        still_moving) -> tuple[list[Candidate], dict[str, int]]:
    """The Mitsuba ladders, each render with its own variance of the mean from per-sample moments
    (the render service's moment estimator; timed with the render, the moments included), and each
    rung's work (:func:`brdfkit.render.work.path_work`: one probe per depth, scaled per spp).

    A rung above :data:`ADAPTIVE_ABOVE_SPP` is rendered only where ``still_moving(lower, upper)`` says the
    two rungs below it differ by more than noise (see :data:`ADAPTIVE_ABOVE_SPP`).  Returns the rungs and, for
    each ladder stopped so, its top spp (:attr:`SceneResult.stopped`).

    Per-sample moments rather than independent passes, by measurement on the same samples (``brdfkit
    bench calibration --scenes cornell-box,ground-shadows,material-row,lowpoly --estimator both``, 64-px
    central windows, 20 seeds at 16, 64 and 256 spp): with each pixel's variance alone both fail the
    heavy-tailed scenes at 16 spp (false positives over the 12 scene × spp cells: moments 42.5 %,
    8 passes 41.7 %); with the verdict's 3×3 pooling both give 0 %, and moments catch depth 2 in
    240 of 240 trials where 8 passes (7 degrees of freedom) miss lowpoly at 16 spp in 19 of 20.
    A 1-spp rung has no variance estimate (one sample per pixel) and so no verdict."""
    from brdfkit.render.moments import combine
    from brdfkit.render.service import Method, render

    out, stopped = [], {}
    pixels = int(scene.camera.width) * int(scene.camera.height)
    for depth in p.mitsuba_depths(DEPTHS):
        # The transport the scene calls for: spectral where it gives spectra (the service's default).
        method = Method.mitsuba(max_depth=depth, aovs=False)
        per_spp = None  # the depth's work per sample per pixel
        name = "∞" if depth == -1 else str(depth)
        rungs: list[Candidate] = []
        below = None  # the MomentRender of the rung below, which a chained rung adds samples to
        steps = ladder_steps(opts.ladder, pixels)
        for i, (spp, samples, seed, passes) in enumerate(steps):
            if spp > ADAPTIVE_ABOVE_SPP and len(rungs) >= 2 and not still_moving(rungs[-2], rungs[-1]):
                # the two rungs below are within noise of each other: the ladder has converged
                stopped[f"mitsuba depth {name}"] = rungs[-1].spp
                bar.update(len(steps) - i)
                break
            r = render(scene, method, spp=samples, seed=seed, passes=passes, progress=False, repeat_timing=True,
                       work=per_spp is None)
            if per_spp is None:
                per_spp = r.work.scaled(1.0 / samples)
            seconds, compile_s, (low, high) = r.seconds, r.compile_seconds, spread(r.timings)
            # A 1-spp rung has no variance (and a spectral one's colours outside the sRGB gamut are clipped
            # at 0, as the moment render clips its mean and the display transform every colour).
            if samples < spp:  # chained: the rung below's samples and these
                m = combine(below, r.moments)
                seconds, compile_s = rungs[-1].seconds + seconds, rungs[-1].compile_seconds + compile_s
                low, high = rungs[-1].seconds_spread[0] + low, rungs[-1].seconds_spread[1] + high
                image, variance, below = m.image, m.variance, m
            else:
                image, variance, below = r.image, r.variance, r.moments
            c = Candidate(method=f"mitsuba depth {name}", label=f"Mitsuba path, depth {name}, {spp} spp",
                          renderer="mitsuba", spp=spp, max_depth=depth, settings={"integrator": "path"},
                          image=image, seconds=seconds, compile_seconds=compile_s, variance=variance,
                          work=per_spp.scaled(spp), seconds_spread=(low, high), timings=len(r.timings))
            if samples < spp:
                c.settings["added_to"] = rungs[-1].spp
            rungs.append(c)
            bar.update(1)
        out += rungs
    return out, stopped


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
    """Every local variant's ladder, timed (the service warms each variant up once, untimed: the per-model
    albedo tables and the first compilation, which would otherwise move the first rung's knee for a reason
    that is not its spp), each render of >= 2 spp with its own variance of the mean."""
    from brdfkit.render.service import Method, render

    out = []
    for method, label, changes, ladder in local_variants(p):
        effects = p.local_effects(**changes)  # simulate only what the scene calls for
        for spp in ladder:
            # Work is counted for the Phong-shading ladder (every hit shaded per pixel); the
            # Gouraud/flat variants light vertices or faces in a pre-pass instead.
            rendered = render(scene, Method.local(effects), spp=spp, seed=LOCAL_SEED, repeat_timing=True,
                              work=method == BASE_METHOD)
            out.append(Candidate(method=method, label=f"{label}, {spp} spp", renderer="local", spp=spp,
                                 max_depth=None, settings=dict(changes), image=rendered.image,
                                 seconds=rendered.seconds, compile_seconds=rendered.compile_seconds,
                                 variance=rendered.variance, work=rendered.work,
                                 seconds_spread=spread(rendered.timings), timings=len(rendered.timings)))
            if method == BASE_METHOD and spp == BASE_SPP:
                out[-1].settings["local_render"] = rendered
            bar.update(1)
    return out


@dataclass
class LocalOnlyResult:
    """A scene with no global-illumination counterpart (``Scene.gi_counterpart`` False: NPR): its local
    render only — no reference, no metrics, since nothing in light transport is what it approximates."""

    scene: Scene
    effects: Effects
    image: np.ndarray
    seconds: float
    compile_seconds: float
    #: as :attr:`SceneResult.timed_on`
    timed_on: str = ""
    why: str = ("drawn non-photorealistically (Gooch's tone, lines): no global-illumination counterpart, "
                "so it is shown without metrics against GI")


def run_local_only(scene: Scene, opts: SuiteOptions) -> LocalOnlyResult:
    """The local render of a scene without a GI counterpart, at the base variant's spp."""
    from brdfkit.render.service import Method, render

    effects = plan(scene).local_effects()
    r = render(scene, Method.local(effects, aovs=False), spp=BASE_SPP, seed=LOCAL_SEED, progress=opts.progress,
               timed=True)
    return LocalOnlyResult(scene=scene, effects=effects, image=r.image, seconds=r.seconds,
                           compile_seconds=r.compile_seconds)


def reference_settings(scene: Scene, opts: SuiteOptions, seed: int) -> dict:
    """The :func:`~brdfkit.render.references.get_reference` settings of the scene's reference of ``seed``
    (one of :data:`REFERENCE_SEEDS`): unbounded path tracing in the scene's transport, rendered to the suite's
    convergence criterion (:func:`~brdfkit.render.references.suite_settings`), or at ``opts.reference_spp``."""
    from brdfkit.render.references import suite_settings

    if opts.reference_spp is None:
        return suite_settings(scene, seed)
    return {"spp": opts.reference_spp, "max_depth": -1, "seed": seed, "effects": Effects(spectral=scene.has_spectra())}


def run_scene(scene: Scene, opts: SuiteOptions, *, score: bool = True, references: list | None = None) -> SceneResult:
    """Render every candidate of ``scene`` and, with ``score``, compare each with the reference
    (:func:`score_scene`); without, only what the adaptive ladders need is computed (LDR-FLIP of the
    Mitsuba rungs that decide whether a ladder goes on), and :func:`score_scene` is left to the caller
    (``brdfkit report`` scores each scene in the background while it renders the next).

    ``references``: the scene's references of :data:`REFERENCE_SEEDS`, in that order, where the caller has
    them (``brdfkit report --scheduler`` gets them on the client, so a Dask worker needs no store); None:
    from the store (:func:`~brdfkit.render.references.get_reference`, rendered if missing)."""
    from brdfkit.compare.noise import noise_floor
    from brdfkit.render.references import convergence_line, get_reference

    p = plan(scene)
    n_local = sum(len(v[3]) for v in local_variants(p))
    n_mitsuba = len(p.mitsuba_depths(DEPTHS)) * len(opts.ladder)
    with progress(total=n_local + n_mitsuba + len(REFERENCE_SEEDS), desc=f"report {scene.name}",
                  unit="render", enabled=opts.progress) as bar:
        refs = []
        for i, seed in enumerate(REFERENCE_SEEDS):
            t = timed(lambda: get_reference(scene, store=opts.store, progress=False,
                                            **reference_settings(scene, opts, seed))
                      if references is None else references[i])
            # A stored reference loads in milliseconds: report the time its render took.
            refs.append((t.value, float(t.value.meta.get("render_time_s", t.seconds + t.compile_seconds))))
            bar.update(1)
        ref = refs[0][0]
        local = _local_candidates(scene, p, bar)

        # What every comparison needs, from the local render as the scene asks for it (its coverage and
        # objects) and the two references (the exposure and the noise floors).
        base = next(c for c in local if c.method == BASE_METHOD and c.spp == BASE_SPP)
        base_render = base.settings.pop("local_render")
        mask = np.asarray(base_render.mask) >= COVERAGE_MIN
        if not mask.any():
            mask = np.ones(mask.shape, dtype=bool)
        exposure = auto_exposure(ref.image, mask) if opts.exposure is None else opts.exposure
        objects = scene_objects(scene, base_render, mask)
        groups = model_groups(objects)
        regs = regions(objects, groups)
        # The floor the adaptive ladders need now; every metric's floor is computed with the scores.
        floor_results = noise_floor(ref.image, refs[1][0].image, metrics=(ADAPTIVE_METRIC,), exposure=exposure,
                                    mask=mask)
        floors = {k: r.value for k, r in floor_results.items()}
        region_floors = pool_all(floor_results, regs, reference=ref.image, test=refs[1][0].image,
                                 exposure=exposure)

        def moving(lower: Candidate, upper: Candidate) -> bool:
            for c in (lower, upper):
                if ADAPTIVE_METRIC not in c.metrics:
                    c.metrics, c.by_region = _adaptive_metric(c, ref.image, mask, exposure, regs)
            return _still_moving(lower, upper, floors, region_floors)

        mitsuba, stopped = _mitsuba_candidates(scene, p, opts, bar, moving)
    candidates = local + mitsuba

    questions = ask(scene, p, reference=ref.image, base=base, candidates=candidates, covered=mask, regions=regs,
                    exposure=exposure, base_render=base_render, base_seed=LOCAL_SEED)
    skipped = {k: v for k, v in p.reasons.items()}
    costs = {}
    if scene.has_truths:
        from .standins import stand_in_seconds

        costs = stand_in_seconds(scene, p.local_effects(), seed=LOCAL_SEED)
    result = SceneResult(stand_in_seconds=costs, scene=scene, plan=p, reference=ref, reference_seconds=refs[0][1], floors=floors,
                         mask=mask, exposure=exposure, candidates=candidates, skipped=skipped, objects=objects,
                         groups=groups, region_floors=region_floors, questions=questions, stopped=stopped,
                         floor_image=refs[1][0].image,
                         reference_convergence=tuple(f"seed {seed}: {convergence_line(r.meta)}"
                                                     for seed, (r, _) in zip(REFERENCE_SEEDS, refs)))
    return score_scene(result, opts.all_metrics) if score else result


def _adaptive_metric(c: Candidate, reference, mask, exposure, regs) -> tuple[dict, dict]:
    """(metrics, by_region) of ``c`` in :data:`ADAPTIVE_METRIC` alone: what a ladder's stop needs."""
    from brdfkit.compare import compare

    results = compare(reference, c.image, metrics=(ADAPTIVE_METRIC,), exposure=exposure, mask=mask)
    return ({ADAPTIVE_METRIC: results[ADAPTIVE_METRIC].value},
            pool_all(results, regs, reference=reference, test=c.image, exposure=exposure))


def score_scene(r: SceneResult, all_metrics: bool = False) -> SceneResult:
    """Every candidate of ``r`` against the reference: every metric over all covered pixels and per region,
    and its verdict with both renders' own variances.  Pure numpy (no render), so scenes can be scored in
    other processes (``brdfkit report`` scores each in the background, :mod:`.background`)."""
    from brdfkit.display import reuse_displays

    with reuse_displays():  # the reference's display transform (and L*a*b*) once for every candidate
        _score(r, all_metrics)
    return r


#: What :func:`score_scene` sets on a candidate (and :func:`scores` carries back from another process).
SCORED_FIELDS = ("metrics", "by_region", "maps", "significant_fraction", "verdict", "verdict_failed_fraction")


def scores(r: SceneResult, all_metrics: bool = False) -> dict:
    """:func:`score_scene`'s results alone — floors and each candidate's :data:`SCORED_FIELDS` — without the
    images: what a background worker sends back (a scene's images are tens of MB; its scores, one)."""
    score_scene(r, all_metrics)
    return {"floors": r.floors, "region_floors": r.region_floors,
            "candidates": [{k: getattr(c, k) for k in SCORED_FIELDS} for c in r.candidates]}


def apply_scores(r: SceneResult, s: dict) -> SceneResult:
    """Put :func:`scores` (computed from a copy of ``r``) on ``r``."""
    if len(s["candidates"]) != len(r.candidates):
        raise ValueError(f"scores of {len(s['candidates'])} candidates for a scene of {len(r.candidates)}")
    r.floors, r.region_floors, r.floor_image = s["floors"], s["region_floors"], None
    for c, fields in zip(r.candidates, s["candidates"]):
        for k, v in fields.items():
            setattr(c, k, v)
    return r


def _score(r: SceneResult, all_metrics: bool) -> None:
    from brdfkit.compare import compare
    from brdfkit.compare.noise import noise_floor, noise_verdict, pooled_variance, z_test

    ref, mask, exposure = r.reference, r.mask, r.exposure
    # One float64 array object for every comparison, so reuse_displays recognises it.
    reference = np.asarray(ref.image, dtype=np.float64)
    regs = regions(r.objects, r.groups)
    every = REPORT_METRICS + SLOW_METRICS
    names = every if all_metrics else REPORT_METRICS
    if r.floor_image is not None:  # every metric's noise floor: the same metric between the two references
        floor_results = noise_floor(reference, r.floor_image, metrics=names, exposure=exposure, mask=mask)
        r.floors = {k: floor_results[k].value if k in floor_results else float("nan") for k in every}
        r.region_floors = pool_all(floor_results, regs, reference=reference, test=r.floor_image, exposure=exposure)
        r.floor_image = None
    ref_pooled = pooled_variance(ref.variance)
    for c in r.candidates:
        is_base = c.method == BASE_METHOD and c.spp == BASE_SPP
        # A rung whose stop was decided already has its LDR-FLIP (all pixels and per region): kept.
        known = dict(c.metrics) if ADAPTIVE_METRIC in c.metrics else {}
        known_regions = c.by_region if known else {}
        todo = [m for m in names if m not in known]
        results = compare(reference, c.image, metrics=todo, exposure=exposure, mask=mask)
        c.metrics = {k: results[k].value if k in results else known.get(k, float("nan")) for k in every}
        c.by_region = pool_all(results, regs, reference=reference, test=c.image, exposure=exposure)
        for key, values in known_regions.items():
            c.by_region.setdefault(key, {}).update(values)
        if is_base:
            c.maps = {k: res.map for k, res in results.items() if res.map is not None}
        if c.variance is None:
            continue
        tested = c.tested if c.tested is not None else c.image
        # Every variance is the render's own (per-sample moments), never one borrowed from the reference;
        # the map is drawn with the verdict's pooled variances, so it marks what the verdict counts.
        zt = z_test(ref.image, tested, reference_variance=ref_pooled, test_variance=pooled_variance(c.variance),
                    mask=mask)
        if is_base:
            c.maps["significant"] = zt.significant
        c.significant_fraction = zt.fraction
        nv = noise_verdict(ref.image, tested, reference_variance=ref.variance, test_variance=c.variance,
                           reference_spp=ref.meta.get("spp"), test_spp=c.spp, mask=mask)
        c.verdict, c.verdict_failed_fraction = nv.text, nv.failed_fraction


#: The metric whose change decides whether a Mitsuba ladder goes on (:data:`ADAPTIVE_ABOVE_SPP`): the
#: knees' metric (:mod:`.cost`).
ADAPTIVE_METRIC = "flip_ldr"


def _still_moving(lower: Candidate, upper: Candidate, floors: dict, region_floors: dict) -> bool:
    """Whether two rungs of one ladder differ by more than the noise floor in :data:`ADAPTIVE_METRIC`,
    over all covered pixels or in any scored region (each against its own floor)."""
    m = ADAPTIVE_METRIC
    pairs = [(lower.metrics.get(m), upper.metrics.get(m), floors.get(m))]
    pairs += [(lower.by_region.get(k, {}).get(m), upper.by_region.get(k, {}).get(m), f.get(m))
              for k, f in region_floors.items()]
    for a, b, floor in pairs:
        if a is None or b is None or floor is None or not (a == a and b == b and floor == floor):
            continue  # a region too small to score
        if abs(a - b) > floor:
            return True
    return False
