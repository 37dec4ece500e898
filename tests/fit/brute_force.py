"""An independent dense search of the BRDF-space objective, to check brdfkit.fit's search against.

The objective (quadrature nodes and weights, the stand-in's f·cos) is brdfkit.fit's own; the search
is not: a log grid over the searched parameter, refined twice around its best point, and at each
grid value the linear parameters by scipy's bounded least squares on the weighted design matrix
(not the Gram-matrix face enumeration of brdfkit.fit.solve.box_lsq).

    python tests/fit/brute_force.py      # prints the table of docs/fit.md
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import lsq_linear

from brdfkit.fit.brdf_space import problem
from brdfkit.fit.models import stand_in


def objective(prob, s, x):
    """min over the linear parameters of Σ w|y − t|², per channel, with the design matrix built anew."""
    at = {s.search: x}
    zero = {k: 0.0 for k in s.linear}
    offset = np.asarray(prob.evaluate(s.build({**at, **zero})), dtype=np.float64)
    cols = [np.asarray(prob.evaluate(s.build({**at, **zero, k: 1.0})), dtype=np.float64) - offset for k in s.linear]
    sw = np.sqrt(prob.weights)
    total, theta = 0.0, []
    for c in range(3):
        A = np.stack([b[:, c] * sw for b in cols], axis=1)
        r = lsq_linear(A, (prob.target[:, c] - offset[:, c]) * sw, bounds=(0.0, 1.0), method="bvls")
        total += float(np.sum((A @ r.x - (prob.target[:, c] - offset[:, c]) * sw) ** 2))
        theta.append(r.x)
    return total, theta


def dense_search(model: str, truth, *, lights: str = "front", points: int = 48, refine: tuple[float, ...] = (0.2, 0.02), fine: int = 21):
    """The best searched parameter and linear parameters of ``model`` for ``truth`` by grid search."""
    s = stand_in(model)
    prob = problem(truth, lights=lights)
    lo, hi = s.bounds
    grid = np.exp(np.linspace(math.log(lo), math.log(hi), points))
    best = min(grid, key=lambda x: objective(prob, s, x)[0])
    for span in refine:  # relative half-width of each refinement
        grid = best * np.exp(np.linspace(-span, span, fine))
        best = min(grid, key=lambda x: objective(prob, s, x)[0])
    value, theta = objective(prob, s, best)
    return float(best), {k: float(theta[0][j]) for j, k in enumerate(s.linear)}, math.sqrt(value / prob.norm)


if __name__ == "__main__":
    import itertools

    from brdfkit.fit import fit
    from brdfkit.fit.api import truth_model

    print("| truth | stand-in | fit | dense search | Δ parameter | fit residual | search residual |")
    print("|---|---|---|---|---|---|---|")
    for lights, alpha in itertools.product(("front", "all"), (0.1, 0.3, 0.6)):
        truth = truth_model(f"ggx:alpha={alpha},kd=0.2")
        for model in ("blinn-phong", "phong", "beckmann"):
            r = fit(model, to=truth, lights=lights)
            s = stand_in(model)
            x, lin, res = dense_search(model, truth, lights=lights)
            fx = r.fitted[s.search]
            lin_txt = ", ".join(f"{k} {r.fitted[k]:.4f}/{v:.4f}" for k, v in lin.items())
            print(f"| ggx α={alpha}, kd=0.2, lights {lights} | {model} | {s.search} {fx:.5g} | {x:.5g} | {100 * (fx / x - 1):+.3f} % "
                  f"({lin_txt}) | {r.residual:.5f} | {res:.5f} |")
