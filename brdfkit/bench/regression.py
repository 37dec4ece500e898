"""Benchmark: is a regression check calibrated at every sample count?  False failures of unbiased
few-sample Monte Carlo renders, and how often a 1 % bias is caught.

A user's Monte Carlo renderer hands :mod:`brdfkit.testing` an image and its own variance of the pixel
mean, estimated from N samples per pixel.  For each test renderer below, ``--seeds`` seeds at each
``--spp``, every render is checked against its reference exactly as a user's test checks it
(:func:`brdfkit.testing.check.check_images`: the spp read from the render's metadata, or given as
``test_spp=`` for an array), and the same render times 1.01 is checked too:

- **false failures**: the share of unbiased renders the check fails — the goal is at most α = 0.01
  (the check's family-wise level);
- **detection**: the share of 1 %-bright renders it fails;
- for comparison, the false failures of the same unbiased renders with their spp left unknown (the
  variance taken as exact, the normal threshold: what a check did before it read the spp).

The test renderers:

- ``local`` — brdfkit's local renderer on the built-in ``cornell-box`` (an area light sampled with 16
  stratified samples per camera sample, soft shadows, every edge of the box), through
  :func:`brdfkit.testing.render_scene` (its result carries its spp), against the shipped direct-light
  reference (from 1024 spp, rendered to its convergence criterion) that ``render_regression.check_render(..., renderer="local")`` uses;
- ``numpy`` — a small Monte Carlo renderer in numpy (:func:`numpy_render`): a Lambertian plane lit by
  a square area light outside the view, one uniformly random point of the pixel and one uniformly
  random point of the light per sample, its variance from per-sample moments; the array and its
  variance are handed over with ``test_spp=N``, as docs/regression-testing.md says.  Its reference
  is Mitsuba's path tracer of the same scene (:data:`NUMPY_SCENE`) at :data:`NUMPY_REFERENCE_SPP`.

Usage::

    brdfkit bench regression [--spp 2,4,8,16,64] [--seeds 100] [--renderers local,numpy] [--json]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np

from brdfkit.compare.noise import VERDICT_ALPHA

NAME = "regression"
HELP = "a regression check's false-failure rate on unbiased few-sample renders, and its detection of a 1 % bias"
DEFAULT_SPP = (2, 4, 8, 16, 64)
DEFAULT_SEEDS = 100
RENDERERS = ("local", "numpy")
#: The bias whose detection is measured (the test image times 1 + BIAS).
BIAS = 0.01
#: The check's family-wise level, which the false-failure rate must not exceed.
GOAL_FALSE_FAILURE = VERDICT_ALPHA
#: Trial seeds start here (apart from every reference seed, as brdfkit.testing's test seeds are).
SEED_BASE = 1 << 28
#: The numpy renderer's scene: the walk-through's plane, lit by a 1 × 1 area light facing down, beside
#: the view (so every camera ray meets the plane and nothing blocks the light).
NUMPY_SCENE = """
name = "plane-area-light"
[camera]
origin = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
width = 32
height = 24

[[shapes]]
type = "rectangle"
to_world = { scale = 4 }
material = { model = "lambert", albedo = 0.5 }

[[lights]]
type = "area"
shape = "rectangle"
to_world = { scale = 0.5, rotate = { axis = [1, 0, 0], angle = 180 }, translate = [1.3, 0, 1.0] }
radiance = 10
"""
#: spp of the numpy renderer's Mitsuba reference (768 pixels: a few seconds).
NUMPY_REFERENCE_SPP = 16384
LOCAL_SCENE = "cornell-box"


def numpy_render(spp: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The numpy test renderer (see the module docstring): (image, variance of the pixel mean), ``(24, 32, 3)``."""
    w, h, fov, eye, albedo, radiance = 32, 24, 40.0, np.array([0.0, 0.0, 3.0]), 0.5, 10.0
    centre, half = np.array([1.3, 0.0, 1.0]), 0.5  # the light: a square of side 1 at z = 1, facing -z
    rng = np.random.default_rng(seed)
    tan = math.tan(math.radians(fov) / 2)
    x = np.arange(w)[None, :, None] + rng.random((h, w, spp))
    y = np.arange(h)[:, None, None] + rng.random((h, w, spp))
    dx, dy = (2 * x / w - 1) * tan, (1 - 2 * y / h) * tan * h / w
    p = np.stack([eye[0] + eye[2] * dx, eye[1] + eye[2] * dy, np.zeros_like(dx)], axis=-1)
    q = np.stack([centre[0] + half * (2 * rng.random((h, w, spp)) - 1),
                  centre[1] + half * (2 * rng.random((h, w, spp)) - 1), np.full((h, w, spp), centre[2])], axis=-1)
    d = q - p
    r2 = (d**2).sum(axis=-1)
    cos_surface = d[..., 2] / np.sqrt(r2)  # the plane's normal is +z
    cos_light = d[..., 2] / np.sqrt(r2)  # the light's normal is -z, and d points up to it
    area = (2 * half) ** 2
    x_sample = albedo / np.pi * radiance * cos_surface * cos_light / r2 * area
    mean = x_sample.mean(axis=-1)
    var = x_sample.var(axis=-1, ddof=1) / spp
    return (np.repeat(mean[..., None], 3, axis=2).astype(np.float32),
            np.repeat(var[..., None], 3, axis=2).astype(np.float32))


def calibrate(renderers, *, spps, seeds: int, progress: bool | None = None) -> dict:
    """Run the trials; one row per renderer × spp."""
    from brdfkit.progress import progress as progress_bar
    from brdfkit.render.references import direct_reference, render_reference
    from brdfkit.scene import load_scene, loads
    from brdfkit.testing.decision import UnknownSampleCount
    from brdfkit.testing.inputs import Rendered, local_check_effects, render_scene

    t0 = time.perf_counter()
    refs = {}
    if "local" in renderers:
        scene = load_scene(LOCAL_SCENE)
        fx, _ = local_check_effects(scene)  # the reference's effects are direct_reference's
        ref = direct_reference(scene, render_if_missing=False, progress=False)
        refs["local"] = (ref, fx, scene)
    if "numpy" in renderers:
        scene = loads(NUMPY_SCENE, label="brdfkit.bench.regression", source="brdfkit.bench.regression")
        refs["numpy"] = (render_reference(scene, spp=NUMPY_REFERENCE_SPP, max_depth=2, seed=0, progress=False),
                         None, scene)
    reference_seconds = time.perf_counter() - t0
    rows = []
    total = len(renderers) * len(spps) * seeds
    with progress_bar(total=total, desc="regression", unit="render", enabled=progress) as bar:
        for name in renderers:
            ref, fx, scene = refs[name]
            reference = Rendered(ref.image, ref.variance, "reference", ref.meta)
            for spp in spps:
                false_failures = caught = exact_failures = 0
                worst = 0.0
                for j in range(seeds):
                    seed = SEED_BASE + 1000 * spp + j
                    if name == "local":
                        obtained = render_scene(scene, renderer="local", spp=spp, seed=seed, effects=fx)
                    else:
                        image, var = numpy_render(spp, seed)
                        obtained = Rendered(image, var, "numpy")
                    kwargs = {} if obtained.meta.get("spp") else {"test_spp": spp}
                    v = _check_with(obtained, reference, kwargs)
                    biased = _check_with(Rendered(obtained.image * (1 + BIAS), obtained.variance, "biased",
                                                  obtained.meta), reference, kwargs)
                    # The same render with its spp unknown: its variance taken as exact (what a check did
                    # before it read or asked for the spp), for comparison.
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", UnknownSampleCount)
                        exact = _check_with(Rendered(obtained.image, obtained.variance, "exact",
                                                     {k: x for k, x in obtained.meta.items() if k != "spp"}),
                                            reference, {})
                    false_failures += not v.passed
                    exact_failures += not exact.passed
                    caught += not biased.passed
                    nv = v.extra["noise_verdict"]
                    worst = max(worst, nv.failed / max(nv.allowed, 1))
                    bar.update(1)
                rows.append({"renderer": name, "scene": scene.name, "spp": spp, "trials": seeds,
                             "false_failures": false_failures, "false_failure_rate": false_failures / seeds,
                             "caught": caught, "detection_rate": caught / seeds,
                             "false_failures_spp_unknown": exact_failures,
                             "worst_failed_over_allowed": worst,
                             "pixels": int(ref.image.shape[0] * ref.image.shape[1]),
                             "reference_spp": int(ref.meta["spp"])})
    return {"rows": rows, "seeds": seeds, "spp": list(spps), "alpha": GOAL_FALSE_FAILURE, "bias": BIAS,
            "reference_seconds": reference_seconds, "seconds": time.perf_counter() - t0,
            "goal_met": all(r["false_failure_rate"] <= GOAL_FALSE_FAILURE for r in rows)}


def _check_with(obtained, reference, kwargs):
    """The verdict of a user's check (brdfkit.testing's own path), passed or not."""
    from brdfkit.testing.check import ReferenceMismatch, check_images

    try:
        return check_images(obtained, reference, name="trial", results=None, **kwargs)
    except ReferenceMismatch as err:
        return err.verdict


def configure(parser: argparse.ArgumentParser) -> None:
    from brdfkit.cli import add_json

    parser.add_argument("--spp", default=",".join(map(str, DEFAULT_SPP)),
                        help=f"comma-separated samples per pixel (default {','.join(map(str, DEFAULT_SPP))})")
    parser.add_argument("--seeds", default=str(DEFAULT_SEEDS), help=f"trials per renderer and spp (default {DEFAULT_SEEDS})")
    parser.add_argument("--renderers", default=",".join(RENDERERS),
                        help=f"comma-separated test renderers: {', '.join(RENDERERS)} (default: both)")
    add_json(parser)


def run(args) -> int:
    import json

    from brdfkit.errors import UserError
    from brdfkit.params import parse_int

    try:
        spps = tuple(parse_int("--spp", s.strip(), 2) for s in str(args.spp).split(","))
        seeds = parse_int("--seeds", args.seeds, 1)
    except ValueError as err:
        raise UserError(str(err)) from None
    renderers = tuple(r.strip() for r in str(args.renderers).split(",") if r.strip())
    for r in renderers:
        if r not in RENDERERS:
            raise UserError(f"--renderers: {r!r} is not one of {', '.join(RENDERERS)}")
    result = calibrate(renderers, spps=spps, seeds=seeds, progress=None)
    if getattr(args, "json", False):
        print(json.dumps(result, indent=1))
        return 0
    print(f"regression check calibration: {seeds} seeds per row, α = {GOAL_FALSE_FAILURE}, bias {BIAS:.0%}")
    print(f"{'renderer':<8} {'scene':<17} {'spp':>4} {'false failures':>15} {'rate':>6} {'1 % bias caught':>16} "
          f"{'worst failed/allowed':>21} {'false failures, spp unknown':>28}")
    for r in result["rows"]:
        print(f"{r['renderer']:<8} {r['scene']:<17} {r['spp']:>4} {r['false_failures']:>9} / {r['trials']:<3} "
              f"{r['false_failure_rate']:>6.3f} {r['caught']:>10} / {r['trials']:<3} {r['worst_failed_over_allowed']:>21.2f} "
              f"{r['false_failures_spp_unknown']:>22} / {r['trials']:<3}")
    print(f"goal (false-failure rate ≤ α at every spp): {'met' if result['goal_met'] else 'NOT met'}; "
          f"{result['seconds']:.0f} s ({result['reference_seconds']:.0f} s of it the references)")
    return 0
