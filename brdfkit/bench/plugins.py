"""``brdfkit bench plugins``: the cost of brdfkit's Python BSDF plugins in a path tracer.

The same scene — a floor and two spheres under an area light and a dim environment, path
traced by Mitsuba — is rendered twice per repetition: once with brdfkit plugin materials
(``Lambert``, a GGX ``Microfacet`` conductor) and once with Mitsuba's C++ built-ins
(``diffuse``, ``roughconductor`` with the same alpha and eta/k).  Renders are interleaved
(candidate, peer, candidate, …) so that load on the machine hits both alike.  A warm-up render
of each comes first: its time, which includes tracing and compiling the kernels (Dr.Jit's kernel
history gives the compile share), is reported separately and left out of the comparison.
The goal (issue 2, §5) is candidate/peer ≤ 1.10 on the median.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

#: The goal: plugin scene time / built-in scene time on the median of the repetitions.
GOAL_RATIO = 1.10
ALBEDO = (0.6, 0.55, 0.5)
ALPHA = 0.2
#: Gold (RGB samples of its complex index), as the microfacet tests use.
ETA, K = (0.143, 0.374, 1.442), (3.983, 2.385, 1.603)


def configure(parser) -> None:
    from . import add_size_options

    add_size_options(parser, size=256, spp=32, repeat=7)
    parser.add_argument("--max-depth", default="6", help="path depth (default 6)")


def materials(kind: str) -> tuple[dict, dict]:
    """(diffuse, conductor) ``load_dict`` entries: ``kind`` is "plugin" (brdfkit) or "builtin" (Mitsuba)."""
    if kind == "plugin":
        from brdfkit.brdf import Lambert, from_spec
        from brdfkit.brdf.mitsuba_plugin import to_mitsuba

        metal = from_spec({"model": "microfacet", "distribution": "ggx", "alpha": ALPHA, "masking": "separable",
                           "fresnel": {"type": "conductor", "eta": list(ETA), "k": list(K)}})
        return to_mitsuba(Lambert(list(ALBEDO))), to_mitsuba(metal)
    return ({"type": "diffuse", "reflectance": {"type": "rgb", "value": list(ALBEDO)}},
            {"type": "roughconductor", "distribution": "ggx", "alpha": ALPHA, "sample_visible": True,
             "eta": {"type": "rgb", "value": list(ETA)}, "k": {"type": "rgb", "value": list(K)}})


def scene_dict(kind: str, *, width: int, max_depth: int) -> dict:
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    T = mi.ScalarTransform4f
    diffuse, metal = materials(kind)
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": max_depth},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": T().look_at(origin=[0, 1.2, 5], target=[0, 0.4, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": width, "height": width, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent"}},
        "floor": {"type": "rectangle", "to_world": T().translate([0, -0.5, 0]).rotate([1, 0, 0], -90).scale(4),
                  "bsdf": diffuse},
        "ball_diffuse": {"type": "sphere", "center": [-0.7, 0.1, 0], "radius": 0.6, "bsdf": diffuse},
        "ball_metal": {"type": "sphere", "center": [0.7, 0.1, 0], "radius": 0.6, "bsdf": metal},
        "light": {"type": "rectangle", "to_world": T().translate([0, 2.5, 0.5]).rotate([1, 0, 0], 90).scale(0.6),
                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 15.0}}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.1}},
    }


def _render_timed(mi, dr, scene, spp: int, seed: int) -> tuple[float, float, float]:
    """(wall seconds, compile seconds from Dr.Jit's kernel history, mean pixel value) for one render."""
    from brdfkit.render.mitsuba_scene import render_mitsuba

    dr.kernel_history()  # drop earlier entries
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        t0 = time.perf_counter()
        img = render_mitsuba(scene, spp=spp, seed=seed)  # evaluated: its pixels are copied out
        dr.sync_thread()
        wall = time.perf_counter() - t0
        hist = dr.kernel_history()
    compile_ms = sum(h.get("backend_time", 0.0) for h in hist)
    return wall, compile_ms / 1000.0, float(np.mean(img[..., :3]))


def measure(*, width: int = 256, spp: int = 32, reps: int = 7, max_depth: int = 6) -> dict:
    """Warm-up and interleaved timed renders of both scenes; the figures ``run`` prints."""
    from brdfkit.backend import choose, mitsuba

    mi = mitsuba()
    import drjit as dr

    scenes = {k: mi.load_dict(scene_dict(k, width=width, max_depth=max_depth)) for k in ("plugin", "builtin")}
    out: dict = {"variant": mi.variant(), "libllvm": choose().libllvm, "width": width, "spp": spp,
                 "reps": reps, "samples": width * width * spp, "warmup": {}, "times": {k: [] for k in scenes}}
    for k, sc in scenes.items():
        wall, comp, mean = _render_timed(mi, dr, sc, spp, seed=0)
        # The mean pixel shows that both scenes render the same picture (up to noise).
        out["warmup"][k] = {"wall_s": wall, "compile_s": comp, "mean_pixel": mean}
    for r in range(reps):
        for k, sc in scenes.items():
            out["times"][k].append(_render_timed(mi, dr, sc, spp, seed=r + 1)[0])
    med = {k: statistics.median(v) for k, v in out["times"].items()}
    out["median_s"] = med
    out["ratio"] = med["plugin"] / med["builtin"]
    return out


def run(args) -> int:
    from brdfkit.cli import print_json

    from . import positive_ints

    o = positive_ints(args, "size", "spp", "repeat", "max_depth")
    r = measure(width=o["size"], spp=o["spp"], reps=o["repeat"], max_depth=o["max_depth"])
    if args.json:
        print_json(r)
        return 0
    print(f"variant {r['variant']} (libLLVM {r['libllvm'] or '-'}); {r['width']}x{r['width']} px x {r['spp']} spp "
          f"= {r['samples']:,} samples per render, path depth {o['max_depth']}, {r['reps']} interleaved repetitions")
    print(f"{'scene':26s} {'warm-up s':>10s} {'compile s':>10s} {'median s':>9s} {'min s':>7s} {'max s':>7s} "
          f"{'mean pixel':>10s}")
    labels = {"plugin": "brdfkit plugins", "builtin": "Mitsuba built-ins"}
    for k in ("plugin", "builtin"):
        t = r["times"][k]
        print(f"{labels[k]:26s} {r['warmup'][k]['wall_s']:10.3f} {r['warmup'][k]['compile_s']:10.3f} "
              f"{r['median_s'][k]:9.3f} {min(t):7.3f} {max(t):7.3f} {r['warmup'][k]['mean_pixel']:10.4f}")
    print("warm-up: first render, including tracing and kernel compilation; compile: Dr.Jit backend time "
          "(0 when the kernels came from its cache in ~/.drjit)")
    verdict = "meets" if r["ratio"] <= GOAL_RATIO else "misses"
    print(f"ratio plugins / built-ins (median, compile excluded): {r['ratio']:.3f}  ({verdict} the goal ≤ {GOAL_RATIO})")
    return 0
