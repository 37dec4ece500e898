"""Multiple scattering in the microfacet model: the energy a single-scattering lobe loses, put back.

A single-scattering microfacet BRDF (:class:`brdfkit.brdf.microfacet.Microfacet`) counts light
that leaves after one reflection only; light that the masking term stops is light that would
have bounced again among the microfacets and, with F = 1, left anyway.  Two published remedies
are offered as ``Microfacet(multiple_scattering=...)``, both driven by one tabulated quantity.

Symbols (local frame, normal +z; μ = cosθ):

=============  ==================================================================================
``E(μ)``       single-scattering directional albedo with F = 1, ∫ f_ss(l, v) cosθl dω_l at μv = μ,
               of the model's own formula (distribution, masking, α); tabulated (see below)
``E_avg``      its hemispherical average 2 ∫₀¹ E(μ) μ dμ
``F_avg``      the Fresnel term's hemispherical average 2 ∫₀¹ F(μ) μ dμ (RGB)
``F0``         the Fresnel term at normal incidence, F(1) (RGB)
=============  ==================================================================================

**Kulla & Conty 2017** ("Revisiting physically based shading at Imageworks", SIGGRAPH course;
after Kelemen & Szirmay-Kalos 2001) add a lobe

    f_ms(l, v) = F_ms · (1 − E(μl)) (1 − E(μv)) / (π (1 − E_avg)),
    F_ms = F_avg² E_avg / (1 − F_avg (1 − E_avg)),

symmetric in l and v, so reciprocal.  Its albedo is ∫ f_ms cosθl dω_l = F_ms (1 − E(μv)), so
with F = 1 (F_ms = 1) the total is E(μv) + 1 − E(μv) = 1 for every view.  F_ms is the energy of
the paths that bounce twice or more when each bounce keeps F_avg and escapes with probability
E_avg: Σₖ≥₂ F_avgᵏ E_avg (1 − E_avg)ᵏ⁻¹, divided by the lobe's own (1 − E_avg).  Sampled as a
cosine lobe (:attr:`Microfacet.p_diffuse` covers it together with the ``kd`` base).

**Turquin 2019** ("Practical multiple scattering compensation for microfacet models", Ubisoft
technical report; the scheme of Blender 4 and Filament) scales the single-scattering lobe,

    f(l, v) = f_ss(l, v) · (1 + F0 (1 − E(μv)) / E(μv)),

which with F = 1 gives albedo E(μv) / E(μv) = 1.  It depends on v alone, so it is *not*
reciprocal (measured, not claimed); its sampling and pdf are the single-scattering ones.

**The table.**  E is tabulated once per (distribution, masking) on a 129 × 129 grid uniform in
x = √α ∈ [0, 1] and y = √μ ∈ [0, 1] (:data:`TABLE_NODES`), shipped in
``brdfkit/brdf/data/microfacet_albedo.npz`` (0.19 MB, float32; :func:`build_tables` regenerates
it: about 45 CPU-minutes).  √μ puts nodes near grazing, where E dips at μ ~ α; √α puts them at
small α.  Linear interpolation is within 4e-5 (GGX) and 1.1e-4 (Beckmann) of E for θ ≤ 80° and
α ∈ [0.01, 1], within 4e-4 up to 89.9°, and falls below E by at most 3.2e-4 (measured at random
and at the worst grazing points; ``tests/brdf/test_multiscatter.py`` holds it to 2e-4 and 5e-4).
Each model slices the table once at its α (:func:`energy_curve`) into a 1-D
:class:`~brdfkit.brdf.ops.Table` over √μ that its kernels interpolate with ``ops.lookup``, and
computes E_avg exactly from that piecewise-linear curve, so the Kulla–Conty lobe's albedo is
exactly F_ms (1 − E_table(μv)) and the white furnace's error is the table's interpolation error
alone.

Entries are computed by :func:`single_scattering_albedo`, a deterministic tensor Gauss–Legendre
rule over (θl, φl) refined geometrically toward the mirror direction (converged to < 1e-8,
checked against the closed form E = 1 − ln 2 of GGX α = 1 at normal incidence and against Monte
Carlo).  The tables hold the exact Smith Λ only: ``smith="walter-rational"`` (Mitsuba's Beckmann
approximation, kept for agreement with ``roughconductor``) refuses compensation, and α > 1 lies
outside the table.

The brute-force reference, :func:`random_walk`, follows a ray over a Smith microsurface
bounce by bounce (Heitz, Hanika, d'Eon & Dachsbacher 2016, "Multiple-scattering microfacet
BSDFs with the Smith model"), in numpy, for validation only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..io import atomic_write
from .fresnel import One
from .microfacet import ALPHA_MIN, MULTIPLE_SCATTERING, Microfacet
from .hemisphere import directional_albedo, gauss_panels
from .ops import NP, Table
from brdfkit.errors import quote

#: (distribution, masking) pairs that have a table.
TABLE_KEYS = tuple((d, m) for d in ("ggx", "beckmann") for m in ("separable", "height-correlated"))
#: Nodes per axis (x = √α, y = √μ).  Linear interpolation's error falls as the square of the
#: spacing: 33 nodes leave 7e-4 at θ ≤ 80°, 65 leave 1.6e-4 there but let E fall 1.6e-3 below the
#: truth at α = 0.01, θ = 88° (where Kulla–Conty would then add 1.6e-3 of energy); 129 leave
#: 1.1e-4 and 3.2e-4 (tests/brdf/test_multiscatter.py measures it).
TABLE_NODES = 129
#: The largest α the table covers (x = √α = 1); rougher surfaces are refused, not extrapolated.
ALPHA_TABLE_MAX = 1.0
#: The grazing column (μ = 0) stands for the limit μ → 0⁺ and is computed here: at μ = 0 exactly
#: every model returns f = 0.  Moving it to 1e-7 changes an entry by < 1e-4 for α ≥ 0.01 and by
#: < 1e-3 below, where E varies by ~0.1 within the first cell anyway (μ < 6e-5: θ > 89.996°).
MU_GRAZING = 1e-6
#: Below this 1 − E_avg nothing measurable is lost, and the Kulla–Conty lobe is 0 (its 0/0 limit).
ENERGY_LOSS_MIN = 1e-12
#: Composite Gauss–Legendre rule for F_avg = 2∫F(μ)μ dμ, panels × nodes per panel: exact to
#: round-off for a smooth F (conductors, dielectrics with η ≥ 1, Schlick), within 2e-4 for a
#: dielectric seen from inside (η < 1), whose total-internal-reflection edge is a square-root kink
#: (measured at η = 0.7: 1.6e-4; far below what F_ms's one-F_avg-per-bounce model is off by).
FRESNEL_AVERAGE_PANELS, FRESNEL_AVERAGE_NODES = 64, 8

#: Quadrature of :func:`single_scattering_albedo`: Gauss–Legendre nodes per panel, uniform panels
#: per axis, and the geometric refinement toward the mirror direction — breakpoints at distances
#: (π/2)·2⁻ʲ down to LOBE_RESOLUTION times the lobe's width in l (≈ 2αμv: the half-vector lobe
#: of width α, mapped to l by 2(v·h) with v·h = μv at the peak), between the two depth limits.
ALBEDO_GAUSS_NODES = 8
ALBEDO_UNIFORM_PANELS = 8
LOBE_RESOLUTION = 1e-3
ALBEDO_DEPTH_MIN, ALBEDO_DEPTH_MAX = 12, 48

DATA_FILE = Path(__file__).with_name("data") / "microfacet_albedo.npz"
#: Stored in single precision: its rounding (< 6e-8) is far below the interpolation error (~1e-4),
#: and the Dr.Jit kernels read float32 anyway; the file is half the size (0.19 MB for four tables).
TABLE_DTYPE = np.float32
#: Written into the data file; :func:`load_tables` refuses a file with another.
TABLE_FORMAT = "brdfkit microfacet single-scattering albedo E(sqrt(alpha), sqrt(mu)), F = 1, float32, v1"


def table_name(distribution: str, masking: str) -> str:
    return f"{distribution}/{masking}"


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


@lru_cache(maxsize=None)
def load_tables() -> dict[str, np.ndarray]:
    """The shipped tables, ``{"ggx/height-correlated": (129, 129) float64 array, ...}`` (read-only)."""
    with np.load(DATA_FILE, allow_pickle=False) as z:
        fmt = str(z["format"])
        if fmt != TABLE_FORMAT or float(z["alpha_max"]) != ALPHA_TABLE_MAX:
            raise RuntimeError(f"{DATA_FILE}: format {quote(fmt)}, expected {quote(TABLE_FORMAT)}; "
                               "regenerate it with `python -m brdfkit.brdf.multiscatter build`")
        out = {}
        for d, m in TABLE_KEYS:
            a = np.array(z[table_name(d, m).replace("/", "__")], dtype=np.float64)
            a.setflags(write=False)
            out[table_name(d, m)] = a
    return out


def albedo_table(distribution: str, masking: str) -> Table:
    """The 2-D table of E over (√α, √μ) ∈ [0, 1]² for one distribution and masking."""
    return Table(load_tables()[table_name(distribution, masking)])


# --- per model: E(μ) at the model's α, E_avg, and the two compensations ---------------------------

@lru_cache(maxsize=1024)
def energy_curve(distribution: str, masking: str, alpha: float) -> tuple[Table, float]:
    """E over y = √μ at width ``alpha`` (the table interpolated linearly in √α) and its exact E_avg.

    E_avg = 2∫E(μ)μ dμ = 4∫E(y) y³ dy of the piecewise-linear curve the kernels interpolate,
    integrated exactly (3-point Gauss–Legendre per cell: the integrand has degree 4).
    """
    grid = load_tables()[table_name(distribution, masking)]
    n_a, n_mu = grid.shape
    x = min(max(math.sqrt(alpha / ALPHA_TABLE_MAX), 0.0), 1.0) * (n_a - 1)
    i = min(int(math.floor(x)), n_a - 2)
    t = x - i
    row = grid[i] * (1.0 - t) + grid[i + 1] * t
    y = np.linspace(0.0, 1.0, n_mu)
    g, w = np.polynomial.legendre.leggauss(3)
    ys = (0.5 * (y[:-1] + y[1:]))[:, None] + (0.5 * (y[1:] - y[:-1]))[:, None] * g
    es = np.interp(ys, y, row)
    e_avg = float(np.sum(4.0 * es * ys ** 3 * (0.5 * (y[1:] - y[:-1]))[:, None] * w))
    return Table(row), e_avg


def fresnel_average(fresnel) -> np.ndarray:
    """F_avg = 2∫₀¹ F(μ) μ dμ (RGB), by a composite Gauss–Legendre rule (:data:`FRESNEL_AVERAGE_PANELS`)."""
    mu, wm = gauss_panels(np.linspace(0.0, 1.0, FRESNEL_AVERAGE_PANELS + 1), FRESNEL_AVERAGE_NODES)
    return np.sum(fresnel.eval(mu) * (2.0 * mu * wm)[:, None], axis=0)


class Compensation:
    """The multiple-scattering term of one microfacet model (its method, α, masking and Fresnel fixed).

    ``method`` is ``"kulla-conty"`` or ``"turquin"``.  Kernels: :meth:`energy` E(μ),
    :meth:`kulla_conty` f_ms(l, v) (RGB) and :meth:`turquin_factor` (RGB, multiplies f_ss).
    """

    def __init__(self, method: str, distribution: str, masking: str, alpha_eff: float, fresnel):
        if method not in MULTIPLE_SCATTERING[1:]:
            raise ValueError(f"method: expected one of {MULTIPLE_SCATTERING[1:]}, got {quote(method)}")
        self.method = method
        self.curve, self.e_avg = energy_curve(distribution, masking, float(alpha_eff))
        self.f_avg = tuple(float(c) for c in fresnel_average(fresnel))
        self.f0 = tuple(float(c) for c in fresnel.eval(1.0))
        loss = 1.0 - self.e_avg
        fa = np.array(self.f_avg)
        #: Kulla–Conty's colour of the multiply scattered energy (1 for F = 1).
        self.f_ms = tuple(float(c) for c in fa * fa * self.e_avg / (1.0 - fa * loss))
        #: 1 / (π (1 − E_avg)), or 0 where nothing is lost (:data:`ENERGY_LOSS_MIN`).
        self._ms_norm = 1.0 / (math.pi * loss) if loss > ENERGY_LOSS_MIN else 0.0

    def energy(self, ops, cos_theta):
        """E(μ) for μ = ``cos_theta`` (clamped to [0, 1]), interpolated from the curve over √μ."""
        return ops.lookup(self.curve, ops.sqrt(ops.clip(cos_theta, 0.0, 1.0)))

    def kulla_conty(self, ops, l, v):
        """f_ms(l, v) = F_ms (1 − E(μl))(1 − E(μv)) / (π(1 − E_avg)), RGB (callers mask the horizon)."""
        s = (1.0 - self.energy(ops, ops.z(l))) * (1.0 - self.energy(ops, ops.z(v))) * self._ms_norm
        return ops.color(self.f_ms) * ops.rgb(s)

    def turquin_factor(self, ops, v):
        """1 + F0 (1 − E(μv)) / E(μv), RGB.  E ≥ 0.3 on the whole table (GGX α = 1: 1 − ln 2 at μ = 1)."""
        e = self.energy(ops, ops.z(v))
        return 1.0 + ops.color(self.f0) * ops.rgb((1.0 - e) / e)

    def albedo_at_normal(self) -> tuple[float, float]:
        """(E(1), the Kulla–Conty lobe's luminance albedo at normal incidence, F_ms·(1 − E(1)))."""
        e1 = float(self.curve.values[-1])
        return e1, NP.luminance(self.f_ms) * (1.0 - e1)

    def __repr__(self) -> str:
        return f"Compensation({self.method!r}, E_avg={self.e_avg:.6f}, F_avg={self.f_avg})"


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

    p = argparse.ArgumentParser(prog="python -m brdfkit.brdf.multiscatter",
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


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["MULTIPLE_SCATTERING", "TABLE_NODES", "ALPHA_TABLE_MAX", "Compensation", "albedo_table", "energy_curve",
           "fresnel_average", "microfacet_albedo", "single_scattering_albedo", "build_tables", "load_tables", "random_walk", "WalkResult",
           "hemispherical_albedo", "average_albedo"]
