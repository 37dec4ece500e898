"""The image-space fit against the optimum of the dense sweep (docs/fit.md's table).

    brdfkit sweep tests/fit/data/blinn-phong-vs-ggx-dense.toml --out DIR
    python tests/fit/sweep_check.py DIR/results.csv
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from brdfkit.fit import fit

SCENE = Path(__file__).parent / "data" / "sphere-point-96.toml"

if __name__ == "__main__":
    rows = list(csv.DictReader(open(sys.argv[1])))
    grid = sorted({float(r["model.exponent"]) for r in rows})
    step = grid[1] / grid[0]
    print(f"| GGX roughness | sweep best n (FLIP) | fit n (FLIP) | in steps of {step:.3f} | fit n (MSE) | renders (FLIP / MSE) |")
    print("|---|---|---|---|---|---|")
    for rough in sorted({float(r["reference_model.roughness"]) for r in rows}):
        pts = [r for r in rows if float(r["reference_model.roughness"]) == rough]
        best = min(pts, key=lambda r: float(r["flip_ldr"]))
        n_grid = float(best["model.exponent"])
        to = f"ggx:roughness={rough},kd=0.2,fresnel.type=one"
        f = fit("blinn-phong:kd=0.2,ks=0.8", to=to, space="image", scene=SCENE, metric="flip_ldr", spp=16)
        m = fit("blinn-phong:kd=0.2,ks=0.8", to=to, space="image", scene=SCENE, spp=16)
        import math

        steps = math.log(f.fitted["exponent"] / n_grid) / math.log(step)
        print(f"| {rough:g} | {n_grid:g} (FLIP {float(best['flip_ldr']):.4f}) | {f.fitted['exponent']:.4g} "
              f"(FLIP {f.extra['score']:.4f}) | {steps:+.2f} | {m.fitted['exponent']:.4g} | {f.renders} / {m.renders} |")
