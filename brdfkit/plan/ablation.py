"""Proof by ablation: each effect rendered with and without, at reference quality, against what the
planner predicted; and the planned configuration's time against the one that keeps everything.

For every scene and effect the *measured* contribution is the target metric between the render with
the effect and the render without it, both at full resolution:

- path depth: Mitsuba at :data:`ABLATION_SPP`, depth d against full depth, the same seed (common
  random numbers: the difference is the extra bounces, not noise);
- ambient light, glossy lobes: Mitsuba with and without, the same seed;
- spectral transport: Mitsuba spectral against RGB (independent noise: the pair's noise floor is
  reported beside it);
- shadows, shading, area-light samples: the local renderer, which alone can leave them out.

A prediction *agrees* when it is within a factor 2 of the measurement, or both are below the noise
floor (the same metric between two independent renders with the effect).  A *miss* is an effect the
plan left out whose measured contribution exceeds the target.

The time comparison renders, per scene, the planned reference configuration and the unplanned one
(every effect, full depth, spectral wherever the scene gives spectra) twice: at the committed
references' 4096 spp (what brdfkit renders without a plan) and at the sample count it needs for
the planned reference's noise (equal noise: the saving is then depth and transport alone); each is
measured against the scene's committed reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfkit.effects import Effects

from . import predict as P
from .decide import ScenePlan, make_plan

#: Samples per pixel of the ablation renders.
ABLATION_SPP = 256
#: A prediction agrees with a measurement within this factor.
AGREEMENT_FACTOR = 2.0
#: Timed runs of the planned and equal-noise configurations (alternating; the median is kept).
TIMING_REPEAT = 3
#: Seed of the timed renders (any fixed one: the planned and unplanned renders share it).
TIMING_SEED = 5


@dataclass
class Row:
    scene: str
    effect: str
    left_out: bool
    predicted: float
    sigma: float
    measured: float
    noise_floor: float
    evidence: str

    @property
    def agrees(self) -> bool:
        if self.predicted <= self.noise_floor and self.measured <= self.noise_floor:
            return True
        lo, hi = sorted((max(self.predicted, 1e-12), max(self.measured, 1e-12)))
        return hi / lo <= AGREEMENT_FACTOR

    def miss(self, target: float) -> bool:
        return self.left_out and self.measured > target


def _mitsuba(scene, *, depth=-1, spp=ABLATION_SPP, seed=0, spectral=False, **fx):
    from brdfkit.render.service import Method, render

    return render(scene, Method.mitsuba(max_depth=depth, effects=Effects(**fx), spectral=spectral, aovs=False),
                  spp=spp, seed=seed).image


def _local(scene, effects, spp=16):
    from brdfkit.render.service import Method, render

    return render(scene, Method.local(effects, aovs=False), spp=spp, seed=P.LOCAL_SEED).image


def ablate(scene, plan: ScenePlan) -> list[Row]:
    """Measure every effect the plan predicted (see the module docstring)."""
    metric, _ = plan.target
    ctx = P.context(scene)
    spectral = scene.has_spectra()
    m = lambda a, b: P.metrics(a, b, ctx.mask, ctx.exposure)[metric]  # noqa: E731
    full = _mitsuba(scene, spectral=spectral)
    other = _mitsuba(scene, seed=1, spectral=spectral)
    floor = m(full, other)
    decisions = {d.prediction.effect: d for d in plan.decisions}
    rows = []

    def add(name, measured, noise=floor):
        d = decisions[name]
        p = d.prediction
        rows.append(Row(scene.name, name, not d.kept and p.evidence != "proof", p.value[metric], p.sigma[metric],
                        measured, noise, p.evidence))

    for name, d in decisions.items():
        p = d.prediction
        if name.startswith("bounces beyond depth"):
            depth = p.setting["max_depth"]
            add(name, 0.0 if p.evidence == "proof" else m(full, _mitsuba(scene, depth=depth, spectral=spectral)))
        elif name in ("ambient", "specular"):
            add(name, 0.0 if p.evidence == "proof" else m(full, _mitsuba(scene, spectral=spectral, **{name: False})))
        elif name == "spectral":
            if p.evidence == "proof":
                add(name, 0.0)
            else:
                add(name, m(full, _mitsuba(scene, seed=2, spectral=False)))
        elif name in ("shadows", "shading"):
            if p.evidence == "proof":
                add(name, 0.0, noise=0.0)
            else:
                fx = P.structural_plan(scene).local_effects()  # deterministic: no noise floor
                add(name, m(_local(scene, fx), _local(scene, fx.with_(**p.setting))), noise=0.0)
        elif name == "area-light samples":
            if p.evidence == "proof":
                add(name, 0.0, noise=0.0)
            else:
                fx = P.structural_plan(scene).local_effects()
                conv = _local(scene, fx.with_(area_samples=P.AREA_SAMPLES_CONVERGED))
                add(name, m(conv, _local(scene, fx.with_(**p.setting))),
                    noise=m(conv, _local(scene, fx.with_(area_samples=P.AREA_SAMPLES_CONVERGED), spp=17)))
    return rows


@dataclass
class Timing:
    scene: str
    planned_seconds: float
    unplanned_seconds: float
    planned_error: float
    unplanned_error: float
    planned: dict
    unplanned: dict
    equal_noise_seconds: float = 0.0  # the unplanned configuration at the planned one's noise
    equal_noise_error: float = 0.0


def timing(scene, plan: ScenePlan, truth: np.ndarray) -> Timing:
    """Render the planned and the unplanned reference configurations and time them (see the module
    docstring); each one's error against ``truth`` (the committed full reference)."""
    from brdfkit.render.service import Method, render

    metric, _ = plan.target
    ctx = P.context(scene)
    equal = dict(plan.unplanned, spp=plan.unplanned["spp_equal_noise"])
    configs = {"planned": plan.reference, "unplanned": plan.unplanned, "equal": equal}
    same = _render_settings(plan.reference) == _render_settings(equal)
    methods = {which: Method.mitsuba(max_depth=cfg["max_depth"], spectral=cfg["spectral"], aovs=False,
                                     effects=Effects(ambient=cfg["ambient"], specular=cfg["specular"]))
               for which, cfg in configs.items() if not (which == "equal" and same)}
    times = {k: [] for k in methods}
    images = {}
    # The short renders alternate, TIMING_REPEAT times, so that load on a shared machine hits them
    # alike (median); the long 4096-spp one runs once.  Each is timed warm (the service's warm-up).
    for r in range(TIMING_REPEAT):
        for which in methods:
            if which == "unplanned" and r > 0:
                continue
            out = render(scene, methods[which], spp=configs[which]["spp"], seed=TIMING_SEED, timed=True)
            times[which].append(out.seconds)
            images[which] = np.maximum(out.image, 0.0)
    if same:  # the planned reference is the unplanned one at equal noise: one render, one time
        times["equal"], images["equal"] = times["planned"], images["planned"]
    out = {k: (float(np.median(times[k])), P.metrics(truth, images[k], ctx.mask, ctx.exposure)[metric])
           for k in configs}
    return Timing(scene.name, out["planned"][0], out["unplanned"][0], out["planned"][1], out["unplanned"][1],
                  dict(plan.reference), dict(plan.unplanned), out["equal"][0], out["equal"][1])


def _render_settings(cfg: dict) -> tuple:
    return tuple(cfg[k] for k in ("max_depth", "spp", "spectral", "ambient", "specular"))


def run_suite(names, *, target, progress=None):
    """(plans, rows, timings) for the named built-in scenes."""
    from brdfkit.progress import progress as bar
    from brdfkit.render.references import suite_reference
    from brdfkit.scene import load_scene

    plans, rows, timings = {}, [], []
    with bar(total=len(names), desc="planner ablation", unit="scene", enabled=progress) as b:
        for name in names:
            scene = load_scene(name)
            b.set_postfix_str(name)
            make_plan(scene, target=target)  # cold: compiles the kernels
            plan = make_plan(scene, target=target)  # warm: the planner's time as a user sees it twice
            plans[name] = plan
            rows += ablate(scene, plan)
            truth = suite_reference(scene, progress=False).image
            timings.append(timing(scene, plan, truth))
            b.update(1)
    return plans, rows, timings


__all__ = ["ABLATION_SPP", "Row", "Timing", "ablate", "timing", "run_suite"]
