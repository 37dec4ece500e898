"""Benchmark: is the verdict calibrated?  False positives on unbiased renders, and the bias it catches.

The verdict (:func:`brdfkit.compare.noise.noise_verdict`, the one the report, ``brdfkit compare`` and
:mod:`brdfkit.testing` use) judges a Mitsuba render against the committed reference of its scene
(``references/``, 4096 spp, full depth) with both renders' own variances.  For every built-in scene
with a global-illumination counterpart (``Scene.gi_counterpart``), and ``--seeds`` seeds at each
``--spp``:

- **false positives**: a full-depth render (unbiased: it estimates the reference's own image) must be
  judged "agrees within noise" — the goal is ≥ 99 % of the trials;
- **detection**: on every scene that interreflects (the planner's structure), a render with one
  bounce too few — depth 2 (direct light only), and the planner's chosen depth minus one where the
  planner stops paths early — must be judged "differs" every time.

Each render is a central window of the scene's own film (Mitsuba's crop window, ``--size`` pixels
on a side at most), so it shares its pixels with the committed reference at full resolution, and
its variance is its own, measured two ways from the same samples (:class:`brdfkit.render.moments.
PassMoments`): per-sample moments (spp − 1 degrees of freedom, what the report uses) and, with
``--estimator both``, the spread of :data:`PASSES` independent passes (PASSES − 1 degrees of freedom).

Measured (``brdfkit bench calibration``, the defaults: 64-px windows, 20 seeds at 16, 64 and 256
spp, per-sample moments, the verdict's 3×3 pooling; 255 s wall in all, 27 s of it the planner, on a shared
2-core machine under a load of ~6):

- false positives: 0 of 660 trials (11 scenes × 3 spp × 20 seeds); the largest share of failing
  pixel-channels in any trial 0.024 % (material-row, lowpoly), against the 0.24 % allowed.  Without
  pooling (``--pool-radius 0``) every 16-spp trial failed on cornell-box, ground-shadows, material-row
  and lowpoly, and material-row's 64-spp ones too (up to 3.8 % of pixel-channels, all below the
  reference);
- detection: depth 2 caught in every trial on material-row, ground-shadows, cornell-box, lowpoly and
  conductors, and the planner's depth minus one (depth 3) on ground-shadows and conductors; material-row
  at depth 3 (the planner keeps 4 bounces) is caught in 0 of 20 trials at 16 spp, 9 of 20 at 64 and 20
  of 20 at 256 — the fourth bounce there is smaller than a 16-spp render's noise.  On coloured-lights,
  colorchecker-a and colorchecker-f2 (which the planner's structure marks as able to interreflect)
  no pixel-channel of the window fails at depth 2 in any trial (0.000 %): not caught.

Usage::

    brdfkit bench calibration [--size 64] [--spp 16,64,256] [--seeds 20] [--scenes a,b]
                              [--estimator moments|passes|both] [--pool-radius R] [--no-planner] [--json]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from brdfkit.compare.noise import VERDICT_ALPHA
from brdfkit.errors import did_you_mean, quote

NAME = "calibration"
HELP = ("the verdict's false-positive rate on unbiased Mitsuba renders and its detection of one bounce "
        "too few, per built-in scene and spp")
#: Sample counts tried (the issue's "any spp ≥ 16": the lowest, and two higher).
DEFAULT_SPP = (16, 64, 256)
#: Trials per scene and spp.
DEFAULT_SEEDS = 20
#: Side of the central window rendered (pixels; the scene's own size where smaller).  Chosen by
#: measurement: at 64 px one seed of every scene at 16 + 64 + 256 spp (full depth and depth 2) renders in
#: 10.6 s on 2 shared cores, so the default run takes about 4.5 minutes (255 s wall, 27 s of it planning),
#: leaving room under 10 minutes on a busier machine; 96 px would take about 2.25× as long.
DEFAULT_SIZE = 64
#: Goal: an unbiased render is judged "agrees within noise" in at least this share of trials: 1 − the
#: verdict's family-wise level.
GOAL_AGREE = 1.0 - VERDICT_ALPHA
#: The estimators of a render's own variance (PassMoments.moments, PassMoments.independent_passes).
ESTIMATORS = ("moments", "passes")
#: Independent passes per render for the "passes" estimator.
PASSES = 8
#: Trial seeds start here: render_passes uses Mitsuba seeds seed·passes + k, far above the committed
#: references' (0 and 1 → pass seeds below 200), so no trial shares a random number with them.
SEED_BASE = 1000


def crop_window(width: int, height: int, size: int) -> tuple[int, int, int, int]:
    """(x0, y0, w, h): the central window of at most ``size`` × ``size`` pixels of a ``width`` × ``height`` film."""
    w, h = min(int(size), int(width)), min(int(size), int(height))
    return (int(width) - w) // 2, (int(height) - h) // 2, w, h


def cropped_scene(scene, *, max_depth: int, window: tuple[int, int, int, int]):
    """The Mitsuba scene of ``scene`` (path tracer, ``max_depth``) rendering only ``window`` of its film."""
    from brdfkit.backend import mitsuba
    from brdfkit.effects import Effects
    from brdfkit.render.mitsuba_scene import mitsuba_scene_dict

    d = mitsuba_scene_dict(scene, max_depth=max_depth, spp=1, effects=Effects(spectral=scene.has_spectra()))
    x0, y0, w, h = window
    d["sensor"]["film"].update(crop_offset_x=x0, crop_offset_y=y0, crop_width=w, crop_height=h)
    return mitsuba(spectral=scene.has_spectra()).load_dict(d)


def _needed_depth(scene) -> int | None:
    """The planner's chosen reference depth for ``scene``, if it stops paths early (else None)."""
    from brdfkit.plan.decide import make_plan

    depth = int(make_plan(scene).reference["max_depth"])
    return None if depth == -1 else depth


def _judge(ref, window, passes, spp: int, estimator: str, pool_radius: int):
    from brdfkit.compare.noise import noise_verdict

    x0, y0, w, h = window
    r = ref.image[y0:y0 + h, x0:x0 + w]
    vr = ref.variance[y0:y0 + h, x0:x0 + w]
    if estimator == "moments":
        image, var = passes.moments()
        n = spp
    else:
        image, var = passes.independent_passes()
        n = passes.passes
    return noise_verdict(r, image, reference_variance=vr, test_variance=var,
                         reference_spp=int(ref.meta.get("spp")), test_spp=n, pool_radius=pool_radius)


def _cases(scene, planner: bool) -> list[tuple[str, int]]:
    """(kind, depth) of the renders tried on ``scene``: the full-depth one, and those one bounce short."""
    from brdfkit.plan import plan

    cases = [("unbiased", -1)]
    if plan(scene).interreflection:
        cases.append(("one bounce too few", 2))
        needed = _needed_depth(scene) if planner else None
        if needed is not None and needed - 1 > 2:
            cases.append(("one bounce too few", needed - 1))
    return cases


def calibrate(names: list[str], *, size: int, spps: tuple[int, ...], seeds: int, estimators: tuple[str, ...],
              planner: bool = True, progress: bool | None = None, pool_radius: int | None = None) -> dict:
    """Run the trials (see the module docstring); one row per scene × render kind × depth × spp × estimator."""
    from brdfkit.effects import Effects
    from brdfkit.progress import progress as progress_bar
    from brdfkit.render.moments import emission_scale, render_passes
    from brdfkit.render.references import SUITE_SEEDS, get_reference, suite_settings
    from brdfkit.scene import load_scene

    from brdfkit.compare.noise import VERDICT_POOL_RADIUS
    from brdfkit.errors import UserError

    pool_radius = VERDICT_POOL_RADIUS if pool_radius is None else pool_radius
    k = PASSES if "passes" in estimators else 1
    if any(spp % k for spp in spps):
        raise UserError(f"spp: the passes estimator splits each render into {k} passes; expected multiples of {k}")
    scenes = [load_scene(n) for n in names]
    t0 = time.perf_counter()
    plans = {s.name: _cases(s, planner) for s in scenes}
    planner_seconds = time.perf_counter() - t0
    total = sum(len(c) for c in plans.values()) * len(spps) * seeds
    rows = []
    with progress_bar(total=total, desc="calibration", unit="render", enabled=progress) as bar:
        for scene in scenes:
            ref = get_reference(scene, render_if_missing=False, progress=False, **suite_settings(scene, SUITE_SEEDS[0]))
            window = crop_window(scene.camera.width, scene.camera.height, size)
            scale = emission_scale(scene)
            for ci, (kind, depth) in enumerate(plans[scene.name]):
                mi_scene = cropped_scene(scene, max_depth=depth, window=window)
                for si, spp in enumerate(spps):
                    results = {e: [] for e in estimators}
                    seconds = 0.0
                    for j in range(seeds):
                        seed = SEED_BASE + j + seeds * (si + len(spps) * ci)
                        passes = render_passes(mi_scene, spp_per_pass=spp // k, passes=k, seed=seed, scale=scale)
                        seconds += passes.seconds
                        for e in estimators:
                            results[e].append(_judge(ref, window, passes, spp, e, pool_radius))
                        bar.update(1)
                    for e, verdicts in results.items():
                        agreed = sum(v.passed for v in verdicts)
                        failed = [v.failed_fraction for v in verdicts]
                        rows.append({"scene": scene.name, "kind": kind, "max_depth": depth, "spp": spp,
                                     "estimator": e, "trials": seeds, "agreed": agreed,
                                     "agree_rate": agreed / seeds,
                                     "median_failed_fraction": float(np.median(failed)),
                                     "max_failed_fraction": float(np.max(failed)),
                                     "min_failed_fraction": float(np.min(failed)),
                                     "allowed_fraction": verdicts[0].allowed / verdicts[0].tested,
                                     "width": window[2], "height": window[3], "render_seconds": seconds})
    return {"rows": rows, "size": size, "spp": list(spps), "seeds": seeds, "estimators": list(estimators),
            "passes": k, "pool_radius": pool_radius, "planner_seconds": planner_seconds, "seconds": time.perf_counter() - t0,
            "goal_agree_rate": GOAL_AGREE}


def summarise(result: dict) -> dict:
    """Per estimator: the false-positive rate over every unbiased trial, the worst scene × spp, and
    whether every one-bounce-short render was caught."""
    out = {}
    for e in result["estimators"]:
        rows = [r for r in result["rows"] if r["estimator"] == e]
        fp = [r for r in rows if r["kind"] == "unbiased"]
        det = [r for r in rows if r["kind"] != "unbiased"]
        trials = sum(r["trials"] for r in fp)
        worst = min(fp, key=lambda r: r["agree_rate"]) if fp else None
        out[e] = {"false_positive_rate": (trials - sum(r["agreed"] for r in fp)) / trials if trials else float("nan"),
                  "worst_agree_rate": worst["agree_rate"] if worst else float("nan"),
                  "worst": f"{worst['scene']} at {worst['spp']} spp" if worst else "",
                  "goal_met": all(r["agree_rate"] >= GOAL_AGREE for r in fp),
                  "detection_rate": (sum(r["trials"] - r["agreed"] for r in det) / sum(r["trials"] for r in det)
                                     if det else float("nan")),
                  "all_caught": all(r["agreed"] == 0 for r in det)}
    return out


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.cli import add_json, add_progress

    parser.add_argument("--size", default=str(DEFAULT_SIZE),
                        help=f"side of the central window rendered, in pixels (default {DEFAULT_SIZE}; the scene's "
                             "own size where smaller)")
    parser.add_argument("--spp", default=",".join(map(str, DEFAULT_SPP)),
                        help=f"comma-separated samples per pixel, each ≥ 2 (default {','.join(map(str, DEFAULT_SPP))})")
    parser.add_argument("--seeds", default=str(DEFAULT_SEEDS),
                        help=f"trials (seeds) per scene and spp (default {DEFAULT_SEEDS})")
    parser.add_argument("--scenes", default=None,
                        help="comma-separated built-in scenes (default: every one with a GI counterpart)")
    parser.add_argument("--estimator", default="moments", choices=("moments", "passes", "both"),
                        help="the test render's own variance: per-sample moments (default; the report's), "
                             f"{PASSES} independent passes, or both from the same samples")
    parser.add_argument("--pool-radius", default=None,
                        help="the verdict's variance pooling radius in pixels (default: the verdict's own, "
                             "brdfkit.compare.noise.VERDICT_POOL_RADIUS; 0: each pixel's variance alone)")
    parser.add_argument("--no-planner", dest="planner", action="store_false",
                        help="skip the planner's depth minus one (the planner runs pilots: seconds per scene)")
    add_json(parser)
    add_progress(parser)


def _parse(args) -> dict:
    from brdfkit.errors import UserError
    from brdfkit.params import parse_int
    from brdfkit.render.moments import MAX_SPP, MIN_SPP
    from brdfkit.scene.library import reference_names

    try:
        size = parse_int("--size", args.size, 1)
        seeds = parse_int("--seeds", args.seeds, 1)
        pool = None if args.pool_radius is None else parse_int("--pool-radius", args.pool_radius, 0)
        items = [s.strip() for s in str(args.spp).split(",") if s.strip()]
        if not items:
            raise ValueError(f"--spp: expected comma-separated integers ≥ {MIN_SPP}, got {quote(args.spp)}")
        spps = tuple(parse_int("--spp", s, MIN_SPP, MAX_SPP) for s in items)
    except ValueError as err:
        raise UserError(str(err)) from None
    allowed = reference_names()
    if args.scenes is None:
        names = allowed
    else:
        names = [s.strip() for s in args.scenes.split(",") if s.strip()]
        if not names:
            raise UserError("--scenes: expected comma-separated built-in scene names")
        for n in names:
            if n not in allowed:
                raise UserError(f"--scenes: {quote(n)} is not a built-in scene with a GI counterpart; choose from "
                                f"{', '.join(allowed)}{did_you_mean(n, allowed)}")
    estimators = ESTIMATORS if args.estimator == "both" else (args.estimator,)
    if "passes" in estimators:
        for s in spps:
            if s % PASSES:
                raise UserError(f"--spp: {s} is not a multiple of {PASSES}, the passes the passes estimator splits "
                                "a render into")
    return {"names": names, "size": size, "seeds": seeds, "spps": spps, "estimators": estimators, "pool_radius": pool}


def run(args) -> int:
    from brdfkit.backend import info, mitsuba
    from brdfkit.cli import print_json

    o = _parse(args)
    result = calibrate(o["names"], size=o["size"], spps=o["spps"], seeds=o["seeds"], estimators=o["estimators"],
                       planner=args.planner, progress=args.progress, pool_radius=o["pool_radius"])
    mitsuba(spectral=False)
    result["summary"] = summarise(result)
    result["backend"] = {k: v for k, v in info().items() if k != "why"}
    if args.json:
        print_json(result)
        return 0
    _print(result)
    return 0


def _print(result: dict) -> None:
    spps = result["spp"]
    print(f"Verdict calibration: Mitsuba path tracing judged against the committed references (4096 spp) with "
          f"both renders' own variances; central window ≤ {result['size']}×{result['size']} px, "
          f"{result['seeds']} seeds per scene and spp, variances pooled over a "
          f"{2 * result['pool_radius'] + 1}×{2 * result['pool_radius'] + 1} window, {result['seconds']:.0f} s")
    for e in result["estimators"]:
        rows = [r for r in result["rows"] if r["estimator"] == e]
        how = "per-sample moments" if e == "moments" else f"{result['passes']} independent passes"
        print(f"\ntest variance from {how}")
        print("false-positive rate (full depth, unbiased: share of trials judged 'differs'; goal ≤ "
              f"{100 * (1 - GOAL_AGREE):.0f} %):")
        print(f"  {'scene':17}" + "".join(f" {f'{s} spp':>10}" for s in spps) + "   largest failed share")
        for name in dict.fromkeys(r["scene"] for r in rows):
            fp = {r["spp"]: r for r in rows if r["scene"] == name and r["kind"] == "unbiased"}
            print(f"  {name:17}" + "".join(f" {100 * (1 - fp[s]['agree_rate']):9.0f}%" for s in spps)
                  + f"   {100 * max(r['max_failed_fraction'] for r in fp.values()):.3f} % (allowed "
                  f"{100 * next(iter(fp.values()))['allowed_fraction']:.2f} %)")
        print("detection rate (one bounce too few: share of trials judged 'differs'; goal 100 %):")
        for name in dict.fromkeys(r["scene"] for r in rows):
            for depth in dict.fromkeys(r["max_depth"] for r in rows if r["scene"] == name and r["kind"] != "unbiased"):
                det = {r["spp"]: r for r in rows if r["scene"] == name and r["max_depth"] == depth
                       and r["kind"] != "unbiased"}
                print(f"  {name + f' depth {depth}':17}" + "".join(
                    f" {100 * (1 - det[s]['agree_rate']):9.0f}%" for s in spps)
                      + f"   least failed share {100 * min(r['min_failed_fraction'] for r in det.values()):.3f} %")
        if not any(r["kind"] != "unbiased" for r in rows):
            print("  (no scene chosen interreflects)")
        s = result["summary"][e]
        print(f"  false-positive rate {100 * s['false_positive_rate']:.2f} % (worst: {100 * s['worst_agree_rate']:.0f} % "
              f"agree, {s['worst']}; goal {'met' if s['goal_met'] else 'NOT met'}); detection rate "
              f"{100 * s['detection_rate']:.1f} % ({'every one caught' if s['all_caught'] else 'NOT all caught'})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m brdfkit.bench.calibration", description=HELP)
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
