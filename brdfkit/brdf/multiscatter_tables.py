"""The tables :mod:`brdfkit.brdf.multiscatter` ships, built and checked: each entry is the model's own
single-scattering albedo, and a brute-force random walk on the microsurface is the reference the
compensations are measured against.

:mod:`brdfkit.brdf.multiscatter` holds what a :class:`~brdfkit.brdf.microfacet.Microfacet` needs at run
time (reading the shipped file, E(μ) at the model's α, the two compensations) and is imported by it;
this module builds models to integrate, so it sits above both.  Command line:
``python -m brdfkit.brdf.multiscatter_tables build | albedo | walk`` (docs/multiple-scattering.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import atomic_write
from .fresnel import One
from .hemisphere import directional_albedo
from .microfacet import ALPHA_MIN, Microfacet
from .multiscatter import (ALPHA_TABLE_MAX, DATA_FILE, MULTIPLE_SCATTERING, TABLE_DTYPE, TABLE_FORMAT, TABLE_KEYS,
                           TABLE_NODES, table_name)
from .ops import NP

#: The grazing column (μ = 0) stands for the limit μ → 0⁺ and is computed here: at μ = 0 exactly
#: every model returns f = 0.  Moving it to 1e-7 changes an entry by < 1e-4 for α ≥ 0.01 and by
#: < 1e-3 below, where E varies by ~0.1 within the first cell anyway (μ < 6e-5: θ > 89.996°).
MU_GRAZING = 1e-6
#: Quadrature of :func:`single_scattering_albedo`: Gauss–Legendre nodes per panel, uniform panels
#: per axis, and the geometric refinement toward the mirror direction — breakpoints at distances
#: (π/2)·2⁻ʲ down to LOBE_RESOLUTION times the lobe's width in l (≈ 2αμv: the half-vector lobe
#: of width α, mapped to l by 2(v·h) with v·h = μv at the peak), between the two depth limits.
ALBEDO_GAUSS_NODES = 8
ALBEDO_UNIFORM_PANELS = 8
LOBE_RESOLUTION = 1e-3
ALBEDO_DEPTH_MIN, ALBEDO_DEPTH_MAX = 12, 48


# --- the table entries: the model's own single-scattering albedo ---------------------------------

def microfacet_albedo(model, mu: float) -> np.ndarray:
    """ρ(μ) = ∫ f(l, v) cosθl dω_l (RGB) of a :class:`~brdfkit.brdf.microfacet.Microfacet` for μv = ``mu``:
    :func:`brdfkit.brdf.hemisphere.directional_albedo` at the tables' resolution (8 nodes per panel,
    refined to 10⁻³ of the lobe's width, at least 12 levels)."""
    return directional_albedo(model, math.acos(min(max(mu, 0.0), 1.0)), nodes=ALBEDO_GAUSS_NODES,
                              resolution=LOBE_RESOLUTION, depth=(ALBEDO_DEPTH_MIN, ALBEDO_DEPTH_MAX),
                              uniform=ALBEDO_UNIFORM_PANELS)


def single_scattering_albedo(distribution: str, masking: str, alpha: float, mu: float) -> float:
    """E(μ): :func:`microfacet_albedo` of ``Microfacet(distribution, alpha, F = 1, masking)``."""
    model = Microfacet(distribution, alpha=alpha, fresnel=One(), masking=masking)
    return float(microfacet_albedo(model, mu)[0])


def table_grid(nodes: int = TABLE_NODES) -> tuple[np.ndarray, np.ndarray]:
    """(α, μ) of the table's nodes: x = √α and y = √μ uniform on [0, 1]."""
    g = np.linspace(0.0, 1.0, nodes)
    return (g * ALPHA_TABLE_MAX ** 0.5) ** 2, g * g


def table_entry(distribution: str, masking: str, i: int, j: int, nodes: int = TABLE_NODES) -> float:
    """Entry (i, j) of a table: E at α = α_i, μ = μ_j (α = 0 is the mirror, E = 1 exactly)."""
    alphas, mus = table_grid(nodes)
    if alphas[i] == 0.0:
        return 1.0
    return single_scattering_albedo(distribution, masking, float(alphas[i]), max(float(mus[j]), MU_GRAZING))


def build_table(distribution: str, masking: str, nodes: int = TABLE_NODES) -> np.ndarray:
    """The ``(nodes, nodes)`` table E[i, j] = E(α_i, μ_j) (:func:`table_entry`)."""
    return np.array([[table_entry(distribution, masking, i, j, nodes) for j in range(nodes)]
                     for i in range(nodes)])


def build_tables(path: Path = DATA_FILE, nodes: int = TABLE_NODES, processes: int = 1) -> None:
    """Compute every table and write them to ``path`` (atomically)."""
    if processes > 1:
        from multiprocessing import Pool

        with Pool(processes) as pool:
            tables = pool.starmap(build_table, [(d, m, nodes) for d, m in TABLE_KEYS])
    else:
        tables = [build_table(d, m, nodes) for d, m in TABLE_KEYS]
    arrays = {table_name(d, m).replace("/", "__"): t for (d, m), t in zip(TABLE_KEYS, tables)}
    with atomic_write(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, format=np.array(TABLE_FORMAT), alpha_max=np.array(ALPHA_TABLE_MAX),
                                **{k: a.astype(TABLE_DTYPE) for k, a in arrays.items()})


# --- reference: the random walk on a Smith microsurface (Heitz et al. 2016), validation only -------

@dataclass(frozen=True)
class WalkResult:
    """Directional albedo of the microsurface by random walk, per scattering order."""

    albedo: np.ndarray  # (3,) all orders
    stderr: np.ndarray  # (3,) standard error of ``albedo``
    by_order: np.ndarray  # (max_order, 3): order k (1-based) at row k − 1
    by_order_stderr: np.ndarray  # (max_order, 3)
    unfinished: float  # share of paths still on the surface after max_order bounces (not counted)
    paths: int

    @property
    def single(self) -> np.ndarray:
        return self.by_order[0]

    @property
    def multiple(self) -> np.ndarray:
        return self.albedo - self.by_order[0]


def _ggx_lambda_any(alpha: float, w: np.ndarray) -> np.ndarray:
    """GGX Smith Λ for any direction: Λ(w) for w up, −1 − Λ(−w) for w down (Heitz 2016, §3)."""
    z2 = w[..., 2] ** 2
    t = alpha * alpha * (w[..., 0] ** 2 + w[..., 1] ** 2) / np.maximum(z2, 1e-300)
    lam = t / (2.0 * (1.0 + np.sqrt(1.0 + t)))
    return np.where(w[..., 2] > 0, lam, -1.0 - lam)


def _ggx_visible_normal_any(alpha: float, wi: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """A GGX normal seen from ``wi`` above *or below* the horizon, density ∝ max(0, wi·m) D(m).

    Dupuy & Benyoub 2023 ("Sampling visible GGX normals with spherical caps"): in the
    configuration stretched to unit width, m = normalize(wi + s) with s uniform on the sphere has
    density ∝ max(0, wi·m); s on the cap s_z > −wi_z keeps m above the horizon.  Exact.
    """
    ws = wi * np.array([alpha, alpha, 1.0])
    ws /= np.linalg.norm(ws, axis=-1, keepdims=True)
    phi = 2.0 * math.pi * u1
    z = (1.0 - u2) * (1.0 + ws[..., 2]) - ws[..., 2]
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    h = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1) + ws
    m = h * np.array([alpha, alpha, 1.0])
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def random_walk(alpha: float, theta_v: float, *, fresnel=None, paths: int = 1_000_000, seed: int = 0,
                max_order: int = 64, chunk: int = 500_000) -> WalkResult:
    """Brute-force multiple scattering on a GGX Smith microsurface, reflection only.

    The walk of Heitz et al. 2016 (Algorithm 1, conductor), with heights tracked as C1(h) ∈ (0, 1]
    (the result does not depend on the height distribution): a ray arrives from −v; each step
    draws the next intersection height from the Smith shadowing of the current direction w —
    upward, it escapes with probability C1(h)^Λ(w), else meets the surface at C1 = C1(h)/(1−U)^{1/Λ};
    downward it always meets it, at C1 = C1(h)(1−U)^{1/|Λ|} — then a visible normal m of −w,
    reflects w about m and multiplies the path's weight by F(−w·m).  ``fresnel`` None means F = 1.
    Isotropic GGX of width ``alpha``, height-correlated by construction (its first order is the
    height-correlated single-scattering lobe).
    """
    a = max(float(alpha), ALPHA_MIN)
    rng = np.random.default_rng(seed)
    v = np.array([math.sin(theta_v), 0.0, math.cos(theta_v)])
    sums = np.zeros((max_order, 3))
    sq = np.zeros((max_order, 3))
    total_sum, total_sq = np.zeros(3), np.zeros(3)
    unfinished = 0
    done = 0
    while done < paths:
        n = min(chunk, paths - done)
        done += n
        w = np.broadcast_to(-v, (n, 3)).copy()  # current direction of travel
        c = np.ones(n)  # C1 of the current height (1: above the whole surface)
        weight = np.ones((n, 3))
        idx = np.arange(n)
        path_total = np.zeros((n, 3))
        for order in range(max_order + 1):
            if idx.size == 0:
                break
            wi, ci = w[idx], c[idx]
            lam = _ggx_lambda_any(a, wi)
            u = rng.random(idx.size)
            up = wi[:, 2] > 0
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                escape = up & (u > 1.0 - ci ** np.where(up, lam, 1.0))
                c_up = ci / (1.0 - u) ** (1.0 / np.where(up & (lam > 0), lam, 1.0))
                c_dn = ci * (1.0 - u) ** (1.0 / np.abs(np.where(up, -1.0, lam)))
            if order > 0:
                # Leaving after `order` reflections: the path's weight counts toward that order.
                e_idx = idx[escape]
                sums[order - 1] += weight[e_idx].sum(axis=0)
                sq[order - 1] += (weight[e_idx] ** 2).sum(axis=0)
                path_total[e_idx] = weight[e_idx]
            else:
                escape[:] = False  # the incoming ray is above the surface: it always lands
            stay = ~escape
            idx, wi = idx[stay], wi[stay]
            c[idx] = np.clip(np.where(up[stay], c_up[stay], c_dn[stay]), 1e-300, 1.0)
            if order == max_order:
                unfinished += idx.size
                break
            m = _ggx_visible_normal_any(a, -wi, rng.random(idx.size), rng.random(idx.size))
            cos_in = np.sum(-wi * m, axis=-1)
            w[idx] = wi + 2.0 * cos_in[:, None] * m
            if fresnel is not None:
                weight[idx] *= fresnel.eval(np.clip(cos_in, 0.0, 1.0))
        total_sum += path_total.sum(axis=0)
        total_sq += (path_total ** 2).sum(axis=0)
    mean = total_sum / paths
    by_order = sums / paths
    return WalkResult(
        albedo=mean, stderr=np.sqrt(np.maximum(total_sq / paths - mean ** 2, 0.0) / paths),
        by_order=by_order, by_order_stderr=np.sqrt(np.maximum(sq / paths - by_order ** 2, 0.0) / paths),
        unfinished=unfinished / paths, paths=paths)


# --- command line: regenerate the tables, print the figures ---------------------------------------

def average_albedo(alphas, *, distribution: str = "ggx", masking: str = "height-correlated",
                   fresnel=None) -> list[dict]:
    """Rows ``{"alpha": α, "none": E_avg, "kulla-conty": ..., "turquin": ...}`` of :func:`hemispherical_albedo`
    for each α and each ``multiple_scattering`` (``fresnel`` None: F = 1, the white furnace)."""
    rows = []
    for a in alphas:
        row = {"alpha": float(a)}
        for ms in MULTIPLE_SCATTERING:
            m = Microfacet(distribution, alpha=a, fresnel=One() if fresnel is None else fresnel, masking=masking,
                           multiple_scattering=ms)
            row[ms] = hemispherical_albedo(m)
        rows.append(row)
    return rows


#: Gauss–Legendre nodes in y = √μ of :func:`hemispherical_albedo` (E is smooth in √μ; 32 nodes
#: reproduce E_avg of the tables' own curve to < 1e-6).
AVERAGE_VIEWS = 32


def hemispherical_albedo(model) -> float:
    """2∫ρ(μ)μ dμ = 4∫ρ(y²)y³ dy (luminance) of a microfacet model, ρ by :func:`microfacet_albedo`."""
    x, w = np.polynomial.legendre.leggauss(AVERAGE_VIEWS)
    y, wy = 0.5 * (x + 1.0), 0.5 * w
    rho = np.array([NP.luminance(microfacet_albedo(model, float(t * t))) for t in y])
    return float(np.sum(rho * 4.0 * y ** 3 * wy))


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m brdfkit.brdf.multiscatter_tables",
                                description="Tables and figures of microfacet multiple-scattering compensation.")
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help=f"recompute the shipped tables ({DATA_FILE.name})")
    b.add_argument("--processes", type=int, default=1)
    b.add_argument("--out", type=Path, default=DATA_FILE)
    a = sub.add_parser("albedo", help="average albedo before/after compensation, F = 1")
    a.add_argument("--alpha", type=float, nargs="+", default=[0.01, 0.1, 0.3, 0.6, 1.0])
    a.add_argument("--distribution", default="ggx")
    a.add_argument("--masking", default="height-correlated")
    w = sub.add_parser("walk", help="directional albedo of the compensated GGX (height-correlated) against the random walk")
    w.add_argument("--alpha", type=float, nargs="+", default=[0.3, 0.6, 1.0])
    w.add_argument("--theta", type=float, nargs="+", default=[0.0, 60.0, 80.0], help="view angles, degrees")
    w.add_argument("--fresnel", default="one", help="'one' (F = 1) or a conductor material name, e.g. Au")
    w.add_argument("--paths", type=int, default=1_000_000)
    args = p.parse_args(argv)
    if args.cmd == "build":
        build_tables(args.out, processes=args.processes)
        print(f"wrote {args.out}")
    elif args.cmd == "albedo":
        print(f"average albedo 2∫ρ(μ)μ dμ, {args.distribution}, {args.masking}, F = 1")
        print(f"{'alpha':>6} " + " ".join(f"{ms:>12}" for ms in MULTIPLE_SCATTERING))
        for r in average_albedo(args.alpha, distribution=args.distribution, masking=args.masking):
            print(f"{r['alpha']:6.2f} " + " ".join(f"{r[ms]:12.4f}" for ms in MULTIPLE_SCATTERING))
    elif args.cmd == "walk":
        _print_walk(args)
    return 0


def _rgb(x, digits: int = 4) -> str:
    return "(" + ", ".join(f"{float(c):.{digits}f}" for c in x) + ")"


def _print_walk(args) -> None:
    from .fresnel import Conductor

    fresnel = One() if args.fresnel == "one" else Conductor(material=args.fresnel)
    print(f"GGX height-correlated, F = {args.fresnel}; random walk of {args.paths} paths, RGB; models by "
          "microfacet_albedo; gap share = (model − walk) / (walk − single scattering)")
    for a in args.alpha:
        for t in args.theta:
            r = random_walk(a, math.radians(t), fresnel=fresnel, paths=args.paths, seed=1)
            print(f"alpha {a:.2f}  theta {t:4.1f}  walk {_rgb(r.albedo)} ± {_rgb(r.stderr, 5)}  "
                  f"order 1 {_rgb(r.single)} ± {_rgb(r.by_order_stderr[0], 5)}  unfinished {r.unfinished:.1e}")
            single = None
            for ms in MULTIPLE_SCATTERING:
                m = Microfacet("ggx", alpha=a, fresnel=fresnel, masking="height-correlated", multiple_scattering=ms)
                rho = microfacet_albedo(m, math.cos(math.radians(t)))
                single = rho if ms == "none" else single
                gap = r.albedo - single
                share = np.where(np.abs(gap) > 0, (rho - r.albedo) / np.where(np.abs(gap) > 0, gap, 1.0), 0.0)
                print(f"    {ms:12s} {_rgb(rho)}  model − walk {_rgb(rho - r.albedo, 5)}  gap share {_rgb(share, 3)}")



__all__ = ["MU_GRAZING", "microfacet_albedo", "single_scattering_albedo", "table_grid", "table_entry", "build_table",
           "build_tables", "random_walk", "WalkResult", "hemispherical_albedo", "average_albedo", "main"]


if __name__ == "__main__":
    raise SystemExit(main())
