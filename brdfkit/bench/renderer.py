"""Benchmark: the local renderer against Mitsuba's own ``direct`` integrator, timed side by side.

The candidate is the local renderer (Phong shading, shadows on, RGB only — also timed with its
mask/normal/depth AOVs) on built-in scene 3 (``ground-shadows``: a sphere on a ground plane under a
point and a spot light) at 512×512 and 4 spp; the peer is Mitsuba's ``direct`` integrator on the
same scene at the same spp (its defaults: one emitter and one BSDF sample per pixel sample).  Both
are rendered as every caller renders them, through the render service
(:func:`brdfkit.render.service.render`: the same moment estimator of the pixel mean and its
variance on both sides, the built scenes cached).
The goal is a ratio local/direct ≤ 1.0.  The local renderer traces one shadow ray per light
(noise-free lighting); ``direct`` picks one light at random per sample (one shadow ray, noisier
with several lights), so it is also timed with ``emitter_samples`` = the number of lights
("direct e=L"), the same shadow-ray count, as a second point of reference.

Both are rendered once to trace and compile their kernels (reported separately, as "first
call"), then ``repeat`` times alternately (local, direct, local, …) so that load on a shared
machine hits both alike; the figure is each one's median warm time.  A warm time includes
Python tracing of the integrator (Dr.Jit re-traces on every ``mi.render``) and the kernel run,
not compilation (Dr.Jit's kernel cache is hit).

``--scaling`` adds how the local renderer's warm time grows with resolution, with the number
of point lights and with the triangle count (the sphere replaced by an icosphere of 10³…10⁶
faces), each from the same base configuration.

Usage::

    brdfkit bench renderer [--size 512] [--spp 4] [--repeat 5] [--scaling] [--json]
    python -m brdfkit.bench.renderer ...
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

NAME = "renderer"
HELP = "local renderer vs Mitsuba's direct integrator on built-in scene 3 (and scaling)"
SCENE = "ground-shadows"
#: Icosphere subdivision levels of the triangle-count study: 20·4^s faces = 1 280 … 1 310 720.
ICOSPHERE_LEVELS = (3, 5, 6, 7, 8)
RESOLUTIONS = (128, 256, 512, 1024)
LIGHT_COUNTS = (1, 2, 4, 8)


def _scene(size: int):
    from brdfkit.scene import load_scene

    scene = load_scene(SCENE)
    scene.camera.width = scene.camera.height = int(size)
    return scene


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _first_call(fn) -> dict:
    """Wall time of a first call and the share Dr.Jit spent generating and compiling kernels (the render
    service's own measurement, from Dr.Jit's kernel history: :mod:`brdfkit.render.timing`).

    Kernels found in Dr.Jit's on-disk cache (``~/.drjit``) are loaded, not compiled: their count
    is reported as ``cached_kernels``.
    """
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    # The scene build (the local renderer's construction, the Mitsuba scene's loading) is stated apart.
    build = float(out.meta["scene_build_s"])
    return {"wall_s": max(wall - build, 0.0), "build_s": build, "compile_s": float(out.compile_seconds),
            "kernels": int(out.meta["kernels"]), "cached_kernels": int(out.meta["cached_kernels"])}


def _renders(scene, spp: int, method):
    """(render callable, its first call's timings: :func:`_first_call`) of ``method``."""
    from brdfkit.backend import mitsuba
    from brdfkit.render.service import render

    mitsuba()  # the libLLVM is chosen before Dr.Jit loads (_first_call imports it)

    def run():
        return render(scene, method, spp=spp, seed=0)

    firsts = _first_call(run)
    return run, firsts


def _local(aovs: bool = False):
    """The local renderer with Phong shading and shadows.  Without AOVs by default: the film then holds
    RGB (and its moments) only, the same output as the peer's."""
    from brdfkit.effects import Effects
    from brdfkit.render.service import Method

    return Method.local(Effects(shading="phong", shadows=True), aovs=aovs)


def _direct(emitter_samples: int | None = None):
    """Mitsuba's ``direct`` integrator; ``emitter_samples`` overrides its default of 1."""
    from brdfkit.render.service import Method

    return Method.mitsuba(integrator="direct", emitter_samples=emitter_samples, aovs=False)


def side_by_side(size: int = 512, spp: int = 4, repeat: int = 5) -> dict:
    """Local vs direct on scene 3: first-call and median warm seconds, and their ratio."""
    from brdfkit.render.service import clear_cache

    scene = _scene(size)
    clear_cache()  # every build is timed (local+aovs shares local's: one renderer draws both)
    methods = {"local": _local(), "local+aovs": _local(aovs=True), "direct": _direct(),
               # Not the goal's peer, but the same number of shadow rays as the local renderer: one per light.
               "direct e=L": _direct(emitter_samples=len(scene.lights))}
    runs, firsts = {}, {}
    for k, method in methods.items():
        runs[k], firsts[k] = _renders(scene, spp, method)
    first = {k: v["wall_s"] for k, v in firsts.items()}
    warm: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeat):
        for k, f in runs.items():
            warm[k].append(_time(f))
    med = {k: statistics.median(v) for k, v in warm.items()}
    best = {k: min(v) for k, v in warm.items()}
    return {
        "scene": SCENE, "size": size, "spp": spp, "repeat": repeat,
        "build_s": {k: v["build_s"] for k, v in firsts.items()},
        "first_call_s": first,
        "first_call_compile_s": {k: v["compile_s"] for k, v in firsts.items()},
        "first_call_kernels": {k: [v["kernels"], v["cached_kernels"]] for k, v in firsts.items()},
        "warm_median_s": med,
        "warm_min_s": best,
        "warm_all_s": warm,
        "ratio_local_over_direct": med["local"] / med["direct"],
        "ratio_local_aovs_over_direct": med["local+aovs"] / med["direct"],
        "ratio_local_over_direct_one_sample_per_light": med["local"] / med["direct e=L"],
    }


def _warm_local(scene, spp: int, repeat: int) -> dict:
    local, first = _renders(scene, spp, _local())
    warm = [_time(local) for _ in range(repeat)]
    return {"build_s": first["build_s"], "first_call_s": first["wall_s"], "warm_median_s": statistics.median(warm)}


def scaling(size: int = 512, spp: int = 4, repeat: int = 3) -> dict:
    """The local renderer's warm time against resolution, light count and triangle count."""
    from brdfkit.scene.model import PointLight, Shape

    out: dict[str, list] = {"resolution": [], "lights": [], "triangles": []}
    for res in RESOLUTIONS:
        out["resolution"].append({"size": res, **_warm_local(_scene(res), spp, repeat)})
    base = _scene(size)
    for n in LIGHT_COUNTS:
        # n point lights on a circle above the scene, total intensity fixed.
        lights = [PointLight((4 * np.cos(2 * np.pi * k / n), 6.0, 4 * np.sin(2 * np.pi * k / n)),
                             (60.0 / n,) * 3) for k in range(n)]
        out["lights"].append({"lights": n, **_warm_local(replace(base, lights=lights), spp, repeat)})
    for level in ICOSPHERE_LEVELS:
        ball = base.shapes[0]
        ico = Shape("icosphere", ball.material, params={"subdivisions": level},
                    to_world=np.array([[1.0, 0, 0, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1]]), name="ball")
        sc = replace(base, shapes=[ico, *base.shapes[1:]])
        out["triangles"].append({"triangles": 20 * 4 ** level, **_warm_local(sc, spp, repeat)})
    return out


def _print(result: dict) -> None:
    s = result["side_by_side"]
    print(f"scene {s['scene']} {s['size']}x{s['size']}, {s['spp']} spp, Phong shading, shadows on; "
          f"median of {s['repeat']} alternating warm runs")
    print(f"{'':11} {'build s':>9} {'first call s':>13} {'(compile s)':>12} {'warm median s':>14} {'warm min s':>11}")
    for k in ("local", "local+aovs", "direct", "direct e=L"):
        print(f"{k:11} {s['build_s'][k]:9.3f} {s['first_call_s'][k]:13.3f} {s['first_call_compile_s'][k]:12.3f} "
              f"{s['warm_median_s'][k]:14.3f} {s['warm_min_s'][k]:11.3f}")
    print(f"ratio local / direct (warm medians): {s['ratio_local_over_direct']:.2f}  (goal <= 1.0); "
          f"with AOVs: {s['ratio_local_aovs_over_direct']:.2f}; against direct with one emitter "
          f"sample per light (e=L, as many shadow rays as local): {s['ratio_local_over_direct_one_sample_per_light']:.2f}")
    sc = result.get("scaling")
    if sc:
        print("\nlocal renderer scaling (warm median s):")
        print("  resolution: " + ", ".join(f"{r['size']}²: {r['warm_median_s']:.3f}" for r in sc["resolution"]))
        print("  lights:     " + ", ".join(f"{r['lights']}: {r['warm_median_s']:.3f}" for r in sc["lights"]))
        print("  triangles:  " + ", ".join(f"{r['triangles']:,}: {r['warm_median_s']:.3f} "
                                           f"(build {r['build_s']:.2f})" for r in sc["triangles"]))


def configure(parser: argparse.ArgumentParser) -> None:
    from . import add_size_options

    add_size_options(parser, size=512, spp=4, repeat=5)
    parser.add_argument("--scaling", action="store_true", help="also time resolution, light and triangle scaling")


def run(args) -> int:
    from brdfkit.backend import info
    from brdfkit.cli import print_json

    from . import positive_ints

    o = positive_ints(args, "size", "spp", "repeat")
    result = {"side_by_side": side_by_side(o["size"], o["spp"], o["repeat"])}
    if args.scaling:
        result["scaling"] = scaling(o["size"], o["spp"], o["repeat"])
    result["backend"] = {k: v for k, v in info().items() if k != "why"}
    if args.json:
        print_json(result)
    else:
        _print(result)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m brdfkit.bench.renderer", description=HELP)
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
