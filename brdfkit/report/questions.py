"""The report's two questions, kept apart, per model.

**Correctness** — is the local renderer right?  The local renderer in the physical form with Phong
shading simulates exactly what Mitsuba's ``path`` integrator at ``max_depth = 2`` (direct light only)
estimates, so the two must agree within noise.  Both are rendered at :data:`CORRECTNESS_SPP` with the
same seed and passes (the same pixel sample positions) through the per-sample moment estimator, so
each carries its own measured variance of the mean; brdfkit's one verdict (a per-pixel-channel
z-test, Šidák over the region, :data:`MAX_SIGNIFICANT` of the pixel-channels allowed beyond it) decides.  Sharing pixel positions correlates the two renders positively, so the
sum of their variances over-states the variance of their difference: the test is conservative.  Where
the scene has ambient light that something can occlude, the pair is rendered without it (the local
ambient term is unoccluded by design; that gap is the *ambient occlusion* effect below).

**Approximation** — how far is local shading from full light transport, and which effect is that?
A chain of renders from the local render to the reference, each step adding one effect the local
renderer leaves out, with the metric of each step (the render with the effect against the one
without):

    local (scene's form) ─[classic form: normalisation]─► local, physical form
      ─[model: stand-in → truth]─► local, the truths drawn
      ─[ambient occlusion]─► Mitsuba depth 2, RGB ─[spectral transport]─► Mitsuba depth 2
      ─[interreflection]─► reference (depth ∞)

The model step is there where the scene's materials name truths (docs/scene-format.md): what the
local renderer draws stands in for what the path tracer renders.

A step a scene cannot have (by the planner's proofs) is 0 without a render.  FLIP is not additive, so
the steps are each effect's own size; the largest is the one that accounts for most of the gap.  The
effects the local renderer simulates (shadows, the shading mode, area-light samples) are listed with
what leaving them out would cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brdfkit.compare.noise import VERDICT_PASS_FRACTION
from brdfkit.effects import Effects

from .objects import pool_all

#: Samples per pixel of the correctness pair (both renderers, same seed and passes).
CORRECTNESS_SPP = 256
#: A region agrees within noise when brdfkit.compare.noise.noise_verdict says so — the one verdict of
#: brdfkit (the report, ``brdfkit compare``, brdfkit.testing): at most this fraction of its pixel-channels
#: beyond the Šidák threshold, with both renders' own variances pooled over 3×3 pixels.
MAX_SIGNIFICANT = 1.0 - VERDICT_PASS_FRACTION
#: The step from each stand-in to its truth (scenes whose materials name truths, docs/scene-format.md).
MODEL_STEP = "model (stand-in → truth)"
#: The metrics every step and check is stated in.
STEP_METRICS = ("flip_ldr", "delta_e2000", "relmse")


@dataclass
class Check:
    """The correctness pair: local against Mitsuba's direct-only render on the same samples."""

    spp: int
    ambient: bool  # whether ambient light is in the pair
    significant: dict[str, float]  # region key → fraction of its pixel-channels beyond the verdict's threshold
    metrics: dict[str, dict[str, float]]  # region key → metric → value
    seconds: float
    note: str
    passed: dict[str, bool] = field(default_factory=dict)  # region key → noise_verdict's decision

    def agrees(self, key: str) -> bool | None:
        return self.passed.get(key)


@dataclass
class Step:
    """One effect of the approximation chain (or one the local renderer simulates)."""

    effect: str
    method: str  # how it was measured, in words
    metrics: dict[str, dict[str, float]]  # region key → metric → value ({} for a proof)
    simulated_by_local: bool = False
    proof: str = ""  # why it is 0 without a render

    def value(self, key: str, metric: str = "flip_ldr") -> float:
        if self.proof:
            return 0.0
        return self.metrics.get(key, {}).get(metric, float("nan"))


@dataclass
class Questions:
    check: Check
    steps: list[Step] = field(default_factory=list)  # the chain: effects local leaves out
    simulated: list[Step] = field(default_factory=list)  # effects local simulates

    def largest(self, key: str, metric: str = "flip_ldr") -> Step | None:
        """The chain step with the largest error in region ``key`` (None if every step is 0)."""
        vals = [(s.value(key, metric), s) for s in self.steps]
        vals = [(v, s) for v, s in vals if v == v and v > 0]
        return max(vals, key=lambda x: x[0])[1] if vals else None


def _pair(scene, p, fx: Effects, *, spp: int, seed: int, local=None, local_only: bool = False):
    """(local render, Mitsuba depth-2 RGB render, seconds) on the same pixel samples: the local render's
    passes and seeds, so ``local`` — the suite's own render with effects ``fx`` at ``spp`` and ``seed``
    (with its variance) — stands for the local half instead of a second render of it."""
    import time

    from brdfkit.render.service import Method, render

    t0 = time.perf_counter()
    if local is None:
        local = render(scene, Method.local(fx, aovs=False), spp=spp, seed=seed)
    if local_only:  # the stand-ins' half of the model step: no path-traced half
        return local, None, time.perf_counter() - t0
    path = render(scene, Method.mitsuba(max_depth=2, effects=Effects(ambient=fx.ambient), spectral=False, aovs=False),
                  spp=spp, seed=seed, passes=local.passes)
    return local, path, time.perf_counter() - t0


def _metrics(reference, test, covered, regions, exposure):
    from brdfkit.compare import compare

    results = compare(reference, test, metrics=STEP_METRICS, exposure=exposure, mask=covered)
    out = pool_all(results, regions, reference=reference, test=test, exposure=exposure)
    out["all"] = {k: r.value for k, r in results.items()}
    return out


def _verdicts(reference, ref_var, test, test_var, spp: int, regions, covered) -> tuple[dict, dict]:
    """Per region (and "all"): (the failed fraction of pixel-channels, noise_verdict's decision)."""
    from brdfkit.compare.noise import noise_verdict

    failed, passed = {}, {}
    for key, mask in {"all": covered, **regions}.items():
        if mask.any():
            nv = noise_verdict(reference, test, reference_variance=ref_var, test_variance=test_var,
                               reference_spp=spp, test_spp=spp, mask=mask)
            failed[key], passed[key] = nv.failed_fraction, nv.passed
    return failed, passed


def ask(scene, p, *, reference: np.ndarray, base, candidates, covered: np.ndarray,
        regions: dict[str, np.ndarray], exposure: float, base_render, base_seed: int) -> Questions:
    """Both questions for one scene: ``base`` is the local render as the scene asks for it (the top of
    its ladder), ``candidates`` every render of the suite (the local variants and Mitsuba's ladders);
    ``base_render`` ``base``'s :class:`~brdfkit.render.service.Render` (seed ``base_seed``, with its
    variance), which the correctness pair shares where the scene asks for the physical form with Phong
    shading at :data:`CORRECTNESS_SPP`."""
    fx = p.local_effects(form="physical", shading="phong", interpolation="perspective")
    occluded_ambient = p.ambient and p.shadows
    shared = base_render if fx == p.local_effects() and base.spp == CORRECTNESS_SPP else None
    # The path tracer renders each material's truth; so does the local half of the correctness pair (it
    # checks the renderer, not the model). Where the scene's materials are stand-ins for truths, the
    # stand-ins drawn the same way are the other side of the model step.
    truths = scene.with_truths() if scene.has_truths else scene
    local1, path1, seconds = _pair(truths, p, fx, spp=CORRECTNESS_SPP, seed=base_seed,
                                   local=None if scene.has_truths else shared)
    stand_in = local1
    if scene.has_truths:
        stand_in, _, extra = _pair(scene, p, fx, spp=CORRECTNESS_SPP, seed=base_seed, local=shared,
                                   local_only=True)
        seconds += extra
    if occluded_ambient:  # the correctness pair without the (by design unoccluded) ambient term
        local_c, path_c, extra = _pair(truths, p, fx.with_(ambient=False), spp=CORRECTNESS_SPP, seed=base_seed)
        seconds += extra
        note = ("ambient light left out of this pair: the local ambient term is unoccluded by design "
                "(measured as the ambient-occlusion effect)")
    else:
        local_c, path_c = local1, path1
        note = "every light of the scene"
    failed, passed = _verdicts(path_c.image, path_c.variance, local_c.image, local_c.variance, CORRECTNESS_SPP,
                               regions, covered)
    check = Check(spp=CORRECTNESS_SPP, ambient=not occluded_ambient, significant=failed, passed=passed,
                  metrics=_metrics(path_c.image, local_c.image, covered, regions, exposure),
                  seconds=seconds, note=note)

    steps = []
    if scene.has_truths:
        steps.append(Step(MODEL_STEP,
                          f"each stand-in against its truth, both drawn by the local renderer (physical form, Phong "
                          f"shading, {CORRECTNESS_SPP} spp, the same seed)",
                          _metrics(local1.image, stand_in.image, covered, regions, exposure)))
    if fx.form != p.local_effects().form:
        steps.append(Step("classic form (normalisation)",
                          "local in the scene's classic form (ka·Ia ambient, the lecture's attenuation) against "
                          "local in the physical form",
                          _metrics(stand_in.image, base.image, covered, regions, exposure)))
    if occluded_ambient:
        steps.append(Step("ambient occlusion",
                          f"local (unoccluded ambient term) against Mitsuba depth 2 in RGB, {CORRECTNESS_SPP} spp",
                          _metrics(path1.image, local1.image, covered, regions, exposure)))
    elif p.ambient:
        steps.append(Step("ambient occlusion", "", {}, proof="nothing in the scene can occlude the ambient light"))
    pt = [c for c in candidates if c.renderer == "mitsuba" and c.max_depth == 2]
    direct = max(pt, key=lambda c: c.spp) if pt else None
    if scene.has_spectra():
        if direct is not None:
            steps.append(Step("spectral transport",
                              f"Mitsuba depth 2 in RGB ({CORRECTNESS_SPP} spp) against spectral ({direct.spp} spp)",
                              _metrics(direct.image, path1.image, covered, regions, exposure)))
    else:
        steps.append(Step("spectral transport", "", {}, proof="no spectra in the scene: RGB transport is exact"))
    if p.interreflection and direct is not None:
        steps.append(Step("interreflection",
                          f"Mitsuba depth 2 ({direct.spp} spp) against the reference (depth ∞)",
                          _metrics(reference, direct.image, covered, regions, exposure)))
    else:
        steps.append(Step("interreflection", "", {},
                          proof=p.reasons.get("interreflection", "light cannot reach a surface twice")))

    simulated = []
    by_method = {c.method: c for c in candidates if c.renderer == "local"}
    for c in candidates:
        if c.renderer != "local" or c.method == base.method or by_method.get(c.method) is not c:
            continue
        # Against the base ladder's rung of the same spp (and seed): the variant's own difference, not
        # its noise against a render of more samples (material-row's "no shadows" read 0.0066 where the
        # two renders are identical).
        same = next((b for b in candidates if b.method == base.method and b.spp == c.spp), base)
        what = c.method.removeprefix("local ").strip("()")
        simulated.append(Step(what, f"{c.label} against the local render as the scene asks for it at {same.spp} spp "
                                    "(the same seed)",
                              _metrics(same.image, c.image, covered, regions, exposure), simulated_by_local=True))
    return Questions(check=check, steps=steps, simulated=simulated)
