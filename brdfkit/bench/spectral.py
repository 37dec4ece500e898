"""Benchmark: what spectral transport costs against RGB, timed side by side (issue 9, speed).

The same scene file is path-traced by Mitsuba's RGB variant and by its spectral variant (the one
brdfkit's backend chooses: ``llvm_ad_spectral`` here), full depth, the same resolution and spp.
Each side is rendered once to compile, then ``repeat`` times alternately (RGB, spectral, RGB, …) so
that load on a shared machine hits both alike; the figure is each side's median warm time (the
variant switch between runs is not timed).

Time per sample is only half the cost: a spectral render samples wavelengths, so at equal spp it
is noisier wherever colours are saturated.  Each side's relative variance per pixel is measured
from two renders with different seeds (``mean((a - b)²) / 2`` over the mean squared radiance), and
the cost at **equal noise** is the time ratio × the variance ratio (Monte Carlo variance falls as
1/spp, so matching the noise scales the spp, and the time, by the variance ratio).

Usage::

    brdfkit bench spectral [--scenes colorchecker-a,conductors,cornell-box] [--size 128] [--spp 64]
                           [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

NAME = "spectral"
HELP = "Mitsuba spectral vs RGB transport on the same scenes: time per render and cost at equal noise"
#: A scene with spectra of each kind, and an RGB scene rendered spectrally.
SCENES = ("colorchecker-a", "colorchecker-f2", "conductors", "cornell-box")


def _scene(name: str, size: int):
    from brdfkit.scene import load_scene

    scene = load_scene(name)
    aspect = scene.camera.height / scene.camera.width
    scene.camera.width = int(size)
    scene.camera.height = max(int(round(size * aspect)), 1)
    return scene


def _side(scene, spectral: bool, spp: int):
    """A render callable for one side: (seconds, image) of a render through the render service, timed warm
    (the first call's kernel compilation is added to its seconds: the first-call figure)."""
    from brdfkit.render.service import Method, render

    method = Method.mitsuba(max_depth=-1, spectral=spectral, aovs=False)

    def run(seed: int = 0):
        out = render(scene, method, spp=spp, seed=seed, timed=True)
        return out.seconds + out.compile_seconds, out.image

    return run


def _relative_variance(a: np.ndarray, b: np.ndarray) -> float:
    """Per-pixel variance of one render, relative to the squared mean radiance (two seeds)."""
    a, b = a.astype(np.float64), b.astype(np.float64)
    mean_sq = float(np.mean(((a + b) / 2) ** 2))
    return float(np.mean((a - b) ** 2) / 2 / max(mean_sq, 1e-30))


def measure(name: str, size: int, spp: int, repeat: int) -> dict:
    scene = _scene(name, size)
    sides = {"rgb": _side(scene, False, spp), "spectral": _side(scene, True, spp)}
    first = {k: f(0)[0] for k, f in sides.items()}
    warm = {k: [] for k in sides}
    images = {k: [] for k in sides}
    for r in range(max(repeat, 2)):
        for k, f in sides.items():
            dt, img = f(r + 1)
            if r < repeat:
                warm[k].append(dt)
            if r < 2:
                images[k].append(img)
    med = {k: statistics.median(v) for k, v in warm.items()}
    var = {k: _relative_variance(*images[k]) for k in sides}
    time_ratio = med["spectral"] / med["rgb"]
    variance_ratio = var["spectral"] / var["rgb"] if var["rgb"] > 0 else float("nan")
    return {"scene": name, "width": scene.camera.width, "height": scene.camera.height, "spp": spp,
            "has_spectra": scene.has_spectra(), "first_call_s": first, "warm_median_s": med, "warm_all_s": warm,
            "relative_variance": var, "time_ratio": time_ratio, "variance_ratio": variance_ratio,
            "equal_noise_cost_ratio": time_ratio * variance_ratio}


def configure(parser: argparse.ArgumentParser) -> None:
    from . import add_size_options

    add_size_options(parser, size=128, spp=64, repeat=3)
    parser.add_argument("--scenes", default=",".join(SCENES),
                        help=f"comma-separated built-in scenes (default: {','.join(SCENES)})")


def run(args) -> int:
    from brdfkit.backend import info, mitsuba
    from brdfkit.cli import print_json
    from brdfkit.errors import UserError, did_you_mean, quote
    from brdfkit.scene import builtin_names

    from . import positive_ints

    o = positive_ints(args, "size", "spp", "repeat")
    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    if not names:
        raise UserError("--scenes: expected comma-separated built-in scene names")
    for n in names:
        if n not in builtin_names():
            raise UserError(f"--scenes: {quote(n)} is not a built-in scene; built-ins: {', '.join(builtin_names())}"
                            f"{did_you_mean(n, builtin_names())}")
    rows = [measure(n, o["size"], o["spp"], o["repeat"]) for n in names]
    mitsuba(spectral=False)
    rgb = sum(r["warm_median_s"]["rgb"] for r in rows)
    spec = sum(r["warm_median_s"]["spectral"] for r in rows)
    result = {"rows": rows, "summed_time_ratio": spec / rgb if rgb else float("nan"),
              "backend": {k: v for k, v in info().items() if k != "why"}}
    if args.json:
        print_json(result)
        return 0
    print(f"Mitsuba path tracing, depth ∞, {o['spp']} spp, image width {o['size']}; median of {o['repeat']} "
          "alternating warm runs")
    print(f"{'scene':17} {'spectra':7} {'RGB s':>7} {'spectral s':>10} {'time ×':>7} {'noise ×':>8} {'equal-noise cost ×':>19}")
    for r in rows:
        print(f"{r['scene']:17} {'yes' if r['has_spectra'] else 'no':7} {r['warm_median_s']['rgb']:7.3f} "
              f"{r['warm_median_s']['spectral']:10.3f} {r['time_ratio']:7.2f} {r['variance_ratio']:8.2f} "
              f"{r['equal_noise_cost_ratio']:19.2f}")
    print(f"spectral / RGB time, summed over the scenes: {result['summed_time_ratio']:.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m brdfkit.bench.spectral", description=HELP)
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
