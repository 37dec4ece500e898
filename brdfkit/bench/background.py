"""``brdfkit bench background``: what the report's background work does to the renders it times.

``brdfkit report`` scores renders and draws figures in niced worker processes while it renders and
times the next scene (:mod:`brdfkit.report.background`).  This benchmark renders what the report
times — a Mitsuba path-traced rung with its moments and a local render of a built-in scene — in
alternating trials: quiet, and with the background busy (one niced worker per core drawing the
report's BRDF plots and computing its metrics without pause).  It prints the median time of each and
the ratio loaded/quiet; the goal is ≤ :data:`GOAL_RATIO`.
"""

from __future__ import annotations

import statistics
import time

#: The goal: render time with the background busy / quiet, on the median.
GOAL_RATIO = 1.05


def configure(parser) -> None:
    from . import add_size_options

    add_size_options(parser, size=128, spp=256, repeat=5)
    parser.add_argument("--scene", default="material-row", help="the built-in scene rendered (default material-row)")


def busy(seconds: float) -> int:
    """Work like the report's background for ``seconds`` (run in a worker): BRDF plots and metrics."""
    import numpy as np

    from brdfkit.brdf import from_spec
    from brdfkit.compare import compare
    from brdfkit.plot import polar_slice
    from brdfkit.report.html import data_uri_figure

    rng = np.random.default_rng(0)
    a, b = rng.random((96, 128, 3)), rng.random((96, 128, 3))
    models = [from_spec({"model": "phong", "kd": 0.4, "ks": 0.4, "exponent": e}) for e in (5, 50)]
    end, rounds = time.perf_counter() + seconds, 0
    while time.perf_counter() < end:
        compare(a, b, metrics=("flip_ldr", "ssim", "delta_e2000"))
        data_uri_figure(polar_slice(models))
        rounds += 1
    return rounds


def _renders(scene, spp: int):
    """(name, function) of the timed renders: what the report times (through the render service, which
    builds each scene once)."""
    from brdfkit.render.service import Method, render

    path, local = Method.mitsuba(aovs=False), Method.local()
    return [("mitsuba path, depth ∞, moments", lambda seed: render(scene, path, spp=spp, seed=seed, progress=False)),
            ("local", lambda seed: render(scene, local, spp=spp, seed=seed))]


def measure(*, scene_name: str = "material-row", size: int = 128, spp: int = 256, reps: int = 5) -> dict:
    from brdfkit.report.background import Background, default_workers
    from brdfkit.render.timing import timed
    from brdfkit.scene import load_scene

    scene = load_scene(scene_name)
    scene.camera.width = scene.camera.height = size
    renders = _renders(scene, spp)
    for _, fn in renders:  # warm-up: tracing and kernel compilation
        timed(lambda: fn(0))
    workers = max(1, default_workers())
    times = {name: {"quiet": [], "loaded": []} for name, _ in renders}
    with Background(workers=workers) as bg:
        bg.submit(busy, 0.1).result()  # the workers started and warm
        for rep in range(reps):
            for state in (("quiet", "loaded") if rep % 2 == 0 else ("loaded", "quiet")):
                jobs = [bg.submit(busy, _load_seconds(times)) for _ in range(workers)] if state == "loaded" else []
                if jobs:
                    time.sleep(0.3)  # the jobs running
                for name, fn in renders:
                    times[name][state].append(timed(lambda: fn(1 + rep)).seconds)
                for j in jobs:
                    j.result()
    out = {"scene": scene_name, "size": size, "spp": spp, "reps": reps, "workers": workers, "times": times,
           "median_s": {n: {s: statistics.median(v) for s, v in t.items()} for n, t in times.items()}}
    out["ratio"] = {n: m["loaded"] / m["quiet"] for n, m in out["median_s"].items()}
    return out


def _load_seconds(times) -> float:
    """How long a background job keeps busy: past the trial's renders (twice the last quiet ones, ≥ 2 s)."""
    last = [t["quiet"][-1] for t in times.values() if t["quiet"]]
    return max(2.0, 2.0 * sum(last) + 0.5)


def run(args) -> int:
    from brdfkit.cli import print_json

    from . import positive_ints

    o = positive_ints(args, "size", "spp", "repeat")
    r = measure(scene_name=args.scene, size=o["size"], spp=o["spp"], reps=o["repeat"])
    if args.json:
        print_json(r)
        return 0
    print(f"{r['scene']} at {r['size']}x{r['size']} px, {r['spp']} spp; {r['reps']} alternating trials; "
          f"background: {r['workers']} niced worker(s) busy with plots and metrics")
    for name, m in r["median_s"].items():
        print(f"  {name}: quiet {m['quiet']:.3f} s, background busy {m['loaded']:.3f} s "
              f"(median) -> ratio {r['ratio'][name]:.3f} (goal <= {GOAL_RATIO})")
    return 0
