"""The one fitting engine both spaces use: weighted least squares of an affine model, searched in 1-D.

A stand-in's prediction at N sample points (hemisphere directions, or pixels) is, per RGB channel,

    y(θ; x) = o(x) + Σ_j θ_j · b_j(x)

with θ the linear parameters (kd, ks, F0, albedo; each in [0, 1]) and x the searched one (exponent or
alpha).  For a fixed x the best θ minimises Σ w (y − t)² per channel: a bounded quadratic in at most
three unknowns, solved exactly by :func:`box_lsq`.  x is found by :func:`search_log`: a coarse log grid
(so a far basin is not missed), then bounded Brent on the bracket around the best grid point.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .models import LINEAR_RANGE, StandIn

#: Points of the coarse log grid before Brent (EXPONENT_RANGE spans 7 decades: a factor 6 per step).
GRID_POINTS = 10
#: Brent's tolerance on log x: 1e-4 is a relative 1e-4 in the parameter, far inside the 1 % checked.
LOG_XTOL = 1e-4


def box_lsq(G: np.ndarray, r: np.ndarray, lo: float = LINEAR_RANGE[0], hi: float = LINEAR_RANGE[1]) -> np.ndarray:
    """argmin θᵀGθ − 2rᵀθ over the box [lo, hi]^k (G symmetric positive semi-definite, k ≤ 3).

    Exact: the minimum of a convex quadratic over a box lies in the relative interior of one face;
    every face (each variable free, at lo or at hi) is solved and the best feasible point kept.
    """
    k = len(r)
    try:  # the common case: the unconstrained minimum lies inside the box
        theta = np.linalg.solve(G, r)
        if np.all(theta >= lo) and np.all(theta <= hi) and np.all(np.isfinite(theta)):
            return theta
    except np.linalg.LinAlgError:
        pass
    best, best_val = None, math.inf
    for pattern in itertools.product((None, lo, hi), repeat=k):
        theta = np.array([lo if p is None else p for p in pattern], dtype=np.float64)
        free = [i for i, p in enumerate(pattern) if p is None]
        if free:
            fixed = [i for i in range(k) if i not in free]
            rhs = r[free] - G[np.ix_(free, fixed)] @ theta[fixed]
            sol, *_ = np.linalg.lstsq(G[np.ix_(free, free)], rhs, rcond=1e-12)
            theta[free] = sol
            if np.any(sol < lo - 1e-12) or np.any(sol > hi + 1e-12):
                continue
        theta = np.clip(theta, lo, hi)
        val = float(theta @ G @ theta - 2.0 * r @ theta)
        if val < best_val - 1e-300:
            best, best_val = theta, val
    return best


@dataclass
class Problem:
    """What a fit minimises: Σ w·|y − t|² over N points (``evaluate`` gives a model's (N, 3) y)."""

    evaluate: Callable  # BRDF -> (N, 3) float64
    weights: np.ndarray  # (N,)
    target: np.ndarray  # (N, 3)
    #: the searched parameter's objective, when it is not the squared error (image metrics)
    score: Callable | None = None  # (y (N, 3)) -> float
    evaluations: int = 0

    def __post_init__(self):
        self.norm = float(np.sum(self.weights[:, None] * self.target**2))

    def values(self, s: StandIn, x: float | None, theta: np.ndarray) -> dict:
        """Parameter values for stand-in ``s``: the searched one and the linear ones (θ is (k, 3))."""
        out = {} if x is None else {s.search: float(x)}
        for j, key in enumerate(s.linear):
            rgb = [float(c) for c in theta[j]]
            out[key] = rgb[0] if max(rgb) - min(rgb) <= 1e-12 else rgb
        return out

    def predict(self, brdf) -> np.ndarray:
        self.evaluations += 1
        return np.asarray(self.evaluate(brdf), dtype=np.float64)

    def residual(self, y: np.ndarray) -> float:
        """The relative RMS error sqrt(Σ w|y − t|² / Σ w|t|²)."""
        return math.sqrt(float(np.sum(self.weights[:, None] * (y - self.target) ** 2)) / max(self.norm, 1e-300))


def fit_linear(problem: Problem, s: StandIn, x: float | None, static: dict) -> tuple[dict, np.ndarray]:
    """The best linear parameters at ``x``; returns (values, y).  ``static`` caches the bases that do not
    depend on x (the diffuse term) between calls."""
    zero = {k: 0.0 for k in s.linear}
    at = {} if x is None else {s.search: x}
    offset = problem.predict(s.build({**at, **zero})) if s.offset else np.zeros_like(problem.target)
    bases = []
    for key in s.linear:
        if key in s.static and key in static:
            bases.append(static[key])
            continue
        b = problem.predict(s.build({**at, **zero, key: 1.0})) - offset
        if key in s.static:
            static[key] = b
        bases.append(b)
    w = problem.weights
    theta = np.zeros((len(s.linear), 3))
    d = problem.target - offset
    for c in range(3):
        B = np.stack([b[:, c] for b in bases], axis=1) if bases else np.zeros((len(w), 0))
        G = B.T @ (w[:, None] * B)
        r = B.T @ (w * d[:, c])
        theta[:, c] = box_lsq(G, r) if bases else []
    y = offset + sum((theta[j][None, :] * bases[j] for j in range(len(bases))), np.zeros_like(offset))
    return problem.values(s, x, theta), y


def search_log(f: Callable[[float], float], lo: float, hi: float) -> float:
    """argmin of f over [lo, hi] in log space: the best of a coarse grid, then bounded Brent around it."""
    from scipy.optimize import minimize_scalar

    u = np.linspace(math.log(lo), math.log(hi), GRID_POINTS)
    vals = [f(math.exp(x)) for x in u]
    i = int(np.argmin(vals))
    a, b = u[max(i - 1, 0)], u[min(i + 1, len(u) - 1)]
    res = minimize_scalar(lambda x: f(math.exp(x)), bounds=(a, b), method="bounded", options={"xatol": LOG_XTOL})
    return math.exp(res.x) if res.fun <= vals[i] else math.exp(u[i])


def solve(problem: Problem, s: StandIn) -> tuple[dict, float]:
    """The fitted parameter values of stand-in ``s`` and their residual (relative RMS)."""
    static: dict = {}

    def objective(x: float | None) -> float:
        values, y = fit_linear(problem, s, x, static)
        return problem.score(y) if problem.score is not None else problem.residual(y)

    x = search_log(objective, *s.bounds) if s.search else None
    values, y = fit_linear(problem, s, x, static)
    return values, problem.residual(y)


def evaluate(problem: Problem, s: StandIn, values: dict) -> float:
    """The residual of given parameter values (a folk rule's)."""
    return problem.residual(problem.predict(s.build(values)))
