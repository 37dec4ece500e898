"""The error budget: which effects a scene calls for at a target error, and the configurations chosen.

An effect may be left out when its predicted contribution, plus two σ, fits the budget: the
target error in the target metric.  Several effects left out share the budget (their upper bounds
add), and among the combinations that fit, the one that saves the most time is chosen.  The
reference's sample count is then the smallest (a power of two) whose predicted noise error — from the
*measured* noise model (:func:`brdfkit.plan.predict.noise_model`: exponent and scale fitted to pilots at
16, 32 and 64 spp), plus two σ of its fit — is at most half the target: noise and the effects left out
are two different ways to miss it.

The *choice* (``ScenePlan.choice``) is the cheapest configuration that meets the target: the local
renderer where its whole gap to full transport (:func:`brdfkit.plan.predict.predict_local_gap`), plus
two σ, is within the target and it is predicted cheaper, else the planned reference.  ``brdfkit render
SCENE --target`` renders it.

The *unplanned* configuration it is measured against is what brdfkit renders without a plan: every
effect, full path depth, spectral transport wherever the scene gives a spectrum, and the committed
references' 4096 samples per pixel (``spp``); ``spp_equal_noise`` is the sample count that
configuration needs for the same noise share of the target, for a comparison at equal noise.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass, field

from brdfkit.compare.metrics import metric_name, spellings
from brdfkit.errors import UserError, quote
from brdfkit.render.references import SUITE_SPP
from brdfkit.scene.model import Scene

from . import predict as P

#: The default target: LDR-FLIP 0.02 over the covered pixels.  A difference a viewer flipping
#: between the two images barely notices (FLIP's authors put noticeable mean errors at a few
#: hundredths), and above the noise floors of the committed references (≤ 0.015 on the suite), so a
#: plan at this target can be checked against them.
DEFAULT_TARGET = ("flip_ldr", 0.02)
#: The share of the target the reference's own noise may take (the rest is for effects left out).
NOISE_SHARE = 0.5
#: The reference's sample count when the planner is asked for none: the committed references'.
REFERENCE_SPP = SUITE_SPP


def parse_target(text: str) -> tuple[str, float]:
    """``flip=0.02`` → ("flip_ldr", 0.02): METRIC one of the metrics the planner predicts
    (:data:`brdfkit.plan.predict.PLAN_METRICS`), by its name or an alias from the metric registry; a
    UserError naming the option otherwise."""
    name, eq, value = str(text).partition("=")
    if not eq:
        raise UserError(f"--target: expected METRIC=VALUE with METRIC one of {spellings(P.PLAN_METRICS)}, "
                        f"got {quote(text)}")
    metric = metric_name(name, option="--target", among=P.PLAN_METRICS)
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise UserError(f"--target: expected a finite number > 0 after '{name.strip()}=', got {quote(value.strip())}")
    return metric, v


@dataclass
class Decision:
    prediction: P.Prediction
    kept: bool
    why: str


@dataclass
class ScenePlan:
    """What the planner decided for one scene and target."""

    scene: str
    target: tuple[str, float]
    decisions: list[Decision]
    reference: dict  # max_depth, spp, spectral, ambient, specular
    local: dict  # Effects keyword arguments for the local renderer
    unplanned: dict  # the reference configuration that keeps everything
    seconds: dict  # planner (pilots, local renders, total), reference estimates (planned, unplanned)
    noise: dict = field(default_factory=dict)
    #: the cheapest configuration that meets the target: renderer, its settings, predicted error and seconds
    choice: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        out = {"scene": self.scene, "target": {"metric": self.target[0], "value": self.target[1]},
               "reference": self.reference, "local": self.local, "unplanned": self.unplanned,
               "seconds": self.seconds, "noise": self.noise, "choice": self.choice, "effects": []}
        for d in self.decisions:
            p = asdict(d.prediction)
            p.update(kept=d.kept, why=d.why)
            out["effects"].append(p)
        return out


def make_plan(scene: Scene, *, target: tuple[str, float] = DEFAULT_TARGET, reference_spp: int | None = None) -> ScenePlan:
    """Predict every effect of ``scene`` and decide (see the module docstring)."""
    if not scene.gi_counterpart:
        from brdfkit.errors import UserError
        from brdfkit.params import show

        raise UserError(f"{scene.source or scene.name}: drawn non-photorealistically ([local] form "
                        f"{quote(scene.local.get('form', 'physical'))}, lines = {show(scene.local.get('lines', False))}): it has no "
                        "global-illumination counterpart, so there is no error against one to plan for")
    metric, budget = target
    t0 = time.perf_counter()
    ctx = P.context(scene)
    spectra = scene.has_spectra()
    shadows = P.predict_shadows(ctx)
    specular = P.predict_specular(ctx)
    ambient = P.predict_ambient(ctx)
    shading = P.predict_shading(ctx)
    area = P.predict_area_samples(ctx, budget, metric)
    noise_rgb = P.noise_model(ctx)
    spp_guess = reference_spp or noise_rgb.spp_for(metric, NOISE_SHARE * budget)
    bounces = P.predict_bounces(ctx, spp_guess)
    spectral = P.predict_spectral(ctx)
    noise_spectral = P.noise_model(ctx, spectral=True) if spectra else None

    # --- the reference: depth × spectral × ambient × specular, the cheapest combination that fits.
    depth_options = [(-1, None)] + [(b.setting["max_depth"], b) for b in bounces]
    spectral_options = [True, False] if spectra else [False]
    best = None
    for (depth, bounce), sp, amb, spec in itertools.product(depth_options, spectral_options, (True, False),
                                                            (True, False)):
        skipped = [p for p, keep in ((bounce, bounce is None), (spectral, sp), (ambient, amb), (specular, spec))
                   if p is not None and not keep]
        if sum(p.upper(metric) for p in skipped) > budget:
            continue
        noise = noise_spectral if sp else noise_rgb
        spp = reference_spp or noise.spp_for(metric, NOISE_SHARE * budget)
        cost = _reference_seconds(ctx, noise, spp, depth, bounces)
        key = (cost, -len(skipped))
        if best is None or key < best[0]:
            best = (key, depth, sp, amb, spec, spp, skipped)
    _, depth, sp, amb, spec, spp, skipped = best
    # An effect with nothing to simulate (a proof) is not "left out": the configuration keeps it.
    amb = amb or ambient.evidence == "proof"
    spec = spec or specular.evidence == "proof"
    full_noise = noise_spectral if spectra else noise_rgb
    unplanned_spp = reference_spp or REFERENCE_SPP
    reference = {"max_depth": depth, "spp": spp, "spectral": sp, "ambient": amb, "specular": spec}
    unplanned = {"max_depth": -1, "spp": unplanned_spp, "spectral": spectra, "ambient": True, "specular": True,
                 "spp_equal_noise": reference_spp or full_noise.spp_for(metric, NOISE_SHARE * budget)}

    # --- the local renderer: its own switches, in its own budget.
    local_skips = []
    used = 0.0
    for p in sorted((shadows, ambient, specular), key=lambda p: p.upper(metric)):
        if p.evidence == "proof" or used + p.upper(metric) <= budget:
            local_skips.append(p)
            used += 0.0 if p.evidence == "proof" else p.upper(metric)
    local = {"shadows": shadows not in local_skips, "ambient": ambient not in local_skips,
             "specular": specular not in local_skips, "area_samples": area.setting["area_samples"], "shading": "phong"}
    gap = P.predict_local_gap(ctx, planned_local_effects(scene, local))

    decisions = []
    for p in (shadows, ambient, specular, shading, area, spectral, *bounces):
        if p.evidence == "proof":
            decisions.append(Decision(p, False, "nothing to simulate"))
            continue
        if p in (ambient, specular):
            kept = p not in skipped
            why = "kept in the reference" if kept else "left out of the reference"
            why += "; " + ("kept locally" if p not in local_skips else "left out locally")
        elif p is shadows:
            kept = p not in local_skips
            why = "shadow rays traced" if kept else "no shadow rays (local renderer)"
        elif p is shading:
            kept, why = True, "the local renderer shades per pixel (Phong shading)"
        elif p is area:
            kept, why = True, f"{p.setting['area_samples']} area-light samples per pixel sample (local)"
        elif p is spectral:
            kept = sp
            why = "rendered spectrally" if sp else "RGB transport"
        else:
            kept = not (p.setting["max_depth"] >= depth != -1)
            if depth == -1:
                why = "the reference's paths are unbounded"
            elif kept:
                why = f"the reference's paths go on to depth {depth}"
            else:
                why = f"the reference's paths stop at depth {depth}, before these bounces"
        decisions.append(Decision(p, kept, why))
    planned_noise = noise_spectral if sp else noise_rgb
    planned_seconds = _reference_seconds(ctx, planned_noise, spp, depth, bounces)
    unplanned_seconds = _reference_seconds(ctx, full_noise, unplanned_spp, -1, bounces)
    reference["noise"] = {"predicted": planned_noise.at(spp)[metric], "upper": planned_noise.upper(spp)[metric]}
    choice = _choose(metric, budget, reference, skipped, planned_noise, planned_seconds, local, gap,
                     ctx.base_seconds)
    total = time.perf_counter() - t0
    return ScenePlan(scene.name, (metric, budget), decisions, reference, local, unplanned,
                     {"planner": round(total, 3), "pilots": round(ctx.pilot_seconds, 3),
                      "local_renders": round(ctx.local_seconds, 3), "reference_estimate": round(planned_seconds, 3),
                      "unplanned_estimate": round(unplanned_seconds, 3)},
                     {"rgb": noise_rgb.to_json(), "spectral": None if noise_spectral is None else noise_spectral.to_json()},
                     choice)


def planned_local_effects(scene: Scene, local: dict):
    """The local renderer's :class:`~brdfkit.effects.Effects` for a plan's ``local`` switches: the plan's,
    then the scene's ``[local]`` table (its shading, form, ...: the planner's shading is its default)."""
    from brdfkit.effects import Effects

    loc = {k: v for k, v in local.items() if k != "shading"}
    return Effects(**{**loc, **scene.local_effects()})


def _choose(metric, budget, reference, skipped, noise, reference_seconds, local, gap, local_seconds) -> dict:
    """The cheapest configuration that meets the target (see the module docstring), with its predicted
    error: the local renderer's gap; for the reference, its noise at its spp plus the effects it leaves
    out (central values; ``bound``: the upper values the decision compared with the budget)."""
    spp = reference["spp"]
    left_out = [p for p in skipped if p.evidence != "proof"]
    ref = {"renderer": "mitsuba", "settings": {k: reference[k] for k in ("max_depth", "spp", "spectral", "ambient",
                                                                           "specular")},
           "predicted": noise.at(spp)[metric] + sum(p.value[metric] for p in skipped),
           "bound": noise.upper(spp)[metric] + sum(p.upper(metric) for p in skipped),
           "predicted_noise": noise.at(spp)[metric], "seconds": reference_seconds,
           "why": "the planned reference: " + (", ".join(p.effect for p in left_out) + " left out"
                                               if left_out else "no effect left out but those a proof rules out")}
    loc = {"renderer": "local", "settings": {**local, "spp": gap.setting["spp"]}, "predicted": gap.value[metric],
           "bound": gap.upper(metric), "predicted_noise": None, "seconds": local_seconds,
           "why": gap.reason}
    options = [c for c in (loc, ref) if c["bound"] <= budget]
    if not options:  # the reference's spp ran into its cap: render it anyway, and say so
        ref["why"] += f" (its bound {ref['bound']:.4g} exceeds the target: the spp cap was reached)"
        options = [ref]
    best = min(options, key=lambda c: c["seconds"])
    other = loc if best is ref else ref
    best = dict(best, metric=metric, target=budget,
                alternative={k: other[k] for k in ("renderer", "predicted", "bound", "seconds")})
    if best["renderer"] == "mitsuba" and loc["bound"] > budget:
        best["why"] += f"; the local renderer's gap to full transport ({loc['predicted']:.4f}, bound " \
                       f"{loc['bound']:.4f}) exceeds the target"
    return best


def _reference_seconds(ctx, noise: P.NoiseModel, spp: int, depth: int, bounces) -> float:
    """Predicted run time of a reference: seconds per spp at full depth (noise pilot), scaled by the
    pilot's measured cost of depth d against full depth."""
    full = noise.seconds_per_spp * spp
    if depth == -1:
        return full
    b = next((b for b in bounces if b.setting["max_depth"] == depth), None)
    if b is None or b.evidence == "proof":
        return full
    share = _depth_share(ctx, depth)
    return full * share


def _depth_share(ctx, depth: int) -> float:
    """Cost of a depth-``depth`` pilot relative to the full-depth one (measured in the bounce pilot)."""
    times = ctx.depth_times
    if not times or -1 not in times or times[-1] <= 0:
        return 1.0
    return min(times.get(depth, times[-1]) / times[-1], 1.0)
