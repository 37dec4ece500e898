"""The measured acceptance of brdfkit.testing's default rule, on real renders (issue 11).

    .venv/bin/python tests/testing/acceptance.py --trials 100        # prints one JSON object

1. Pure noise: a Mitsuba render at the default spp (fresh seed per trial) against the shipped reference
   of the same scene, and two independent renders against each other: the false-failure rate.
2. A 1 % brightness bias on sphere-point: the same renders × 1.01: the detection rate.
3. A missing bounce on cornell-box: renders that stop one bounce early — max_depth k−1 against a
   reference at max_depth k (rendered once at 4096 spp) for k = 3, 4, 5 — and max_depth k against the
   shipped full-transport reference: the detection rates.

tests/testing/test_acceptance.py runs the same functions with fewer trials (marked slow).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

SEED0 = (1 << 28) + 7000  # test seeds (brdfkit.testing.inputs.TEST_SEED_BASE and up), one per trial


def _verdict(test, ref):
    from brdfkit.testing import match_reference

    return match_reference(test.image, ref.image, variance=ref.variance, test_variance=test.variance,
                           reference_spp=ref.meta.get("spp"), test_spp=test.meta.get("spp"))


def _shipped(name):
    from brdfkit.render.references import suite_reference
    from brdfkit.scene import load_scene
    from brdfkit.testing.inputs import Rendered

    ref = suite_reference(load_scene(name), render_if_missing=False)
    return Rendered(ref.image, ref.variance, str(ref.path), ref.meta)


def _trial(name: str, spp: int, seed: int, max_depth: int = -1):
    """One trial's Mitsuba render of the built-in scene ``name``, rendered once per process
    (tests/renders.py): the pure-noise and the brightness-bias measurements draw the same trials (same
    seeds), and so see the same renders. Callers must not change it in place."""
    from renders import render_once

    return render_once(name, spp=spp, seed=seed, max_depth=max_depth)


def pure_noise(name: str, trials: int, spp: int | None = None, all_pairs: bool = False) -> dict:
    """Renders against the shipped reference, and consecutive renders against each other; with
    ``all_pairs`` every pair of renders (trials·(trials−1)/2 comparisons from the same renders: the
    comparisons cost milliseconds, the renders seconds)."""
    from brdfkit.testing import DEFAULT_TEST_SPP

    spp = spp or DEFAULT_TEST_SPP
    ref = _shipped(name)
    against_ref = against_each_other = pairs = 0
    worst = 0.0
    earlier = []
    for k in range(trials):
        r = _trial(name, spp, SEED0 + k)
        v = _verdict(r, ref)
        against_ref += not v.passed
        worst = max(worst, 1.0 - v.criteria[0].value)
        for other in (earlier if all_pairs else earlier[-1:]):
            against_each_other += not _verdict(r, other).passed
            pairs += 1
        earlier.append(r)
    return {"scene": name, "spp": spp, "trials": trials, "false_failures_vs_reference": against_ref,
            "false_failures_render_vs_render": against_each_other, "render_vs_render_pairs": pairs,
            "largest_failing_fraction": worst}


def brightness_bias(name: str, trials: int, bias: float = 0.01, spp: int | None = None) -> dict:
    from brdfkit.testing import DEFAULT_TEST_SPP
    from brdfkit.testing.inputs import Rendered

    spp = spp or DEFAULT_TEST_SPP
    ref = _shipped(name)
    caught = 0
    for k in range(trials):
        r = _trial(name, spp, SEED0 + k)
        r = Rendered(r.image * (1.0 + bias), r.variance * (1.0 + bias) ** 2, r.label, r.meta)
        caught += not _verdict(r, ref).passed
    return {"scene": name, "spp": spp, "trials": trials, "bias": bias, "detected": caught}


def missing_bounce(name: str, trials: int, depths=(3, 4, 5), spp: int | None = None, store: Path | None = None,
                   reference_spp: int = 4096, vs_full_transport: bool = True) -> dict:
    """Detection rates of renders one bounce short; with ``vs_full_transport`` also of renders at each
    depth k against the shipped full-transport reference (twice the renders)."""
    from brdfkit.render.references import get_reference
    from brdfkit.scene import load_scene
    from brdfkit.testing import DEFAULT_TEST_SPP
    from brdfkit.testing.inputs import Rendered

    spp = spp or DEFAULT_TEST_SPP
    scene = load_scene(name)
    store = store or Path(tempfile.mkdtemp(prefix="brdfkit-acceptance-"))
    out = {"scene": name, "spp": spp, "trials": trials, "one_bounce_short": {}, "vs_full_transport": {}}
    full = _shipped(name)
    for k in depths:
        ref = get_reference(scene, spp=reference_spp, max_depth=k, seed=1, store=store, progress=False)
        ref = Rendered(ref.image, ref.variance, str(ref.path), ref.meta)
        short = full_caught = 0
        for t in range(trials):
            r = _trial(name, spp, SEED0 + t, max_depth=k - 1)
            short += not _verdict(r, ref).passed
            if vs_full_transport:
                rk = _trial(name, spp, SEED0 + 10_000 + t, max_depth=k)
                full_caught += not _verdict(rk, full).passed
        out["one_bounce_short"][f"max_depth {k - 1} vs reference at {k}"] = short
        if vs_full_transport:
            out["vs_full_transport"][f"max_depth {k} vs reference at -1"] = full_caught
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--noise-scenes", default="sphere-point,cornell-box,material-row")
    parser.add_argument("--depths", default="3,4,5", help="reference depths k of the missing-bounce test")
    parser.add_argument("--parts", default="bias,noise,bounce", help="which measurements (default: all three)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/, for renders.py (pytest puts it there)
    parts = {p.strip() for p in args.parts.split(",")}
    t0 = time.perf_counter()

    def emit(key, value):  # one JSON line per result, as it comes
        print(json.dumps({key: value, "seconds": round(time.perf_counter() - t0, 1)}), flush=True)

    if "bias" in parts:
        emit("brightness_bias", brightness_bias("sphere-point", args.trials))
    for name in args.noise_scenes.split(",") if "noise" in parts else ():
        emit("pure_noise", pure_noise(name, args.trials))
    if "bounce" in parts:
        emit("missing_bounce", missing_bounce("cornell-box", args.trials,
                                              depths=tuple(int(d) for d in args.depths.split(","))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
