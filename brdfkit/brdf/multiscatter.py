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
``brdfkit/brdf/data/microfacet_albedo.npz`` (0.19 MB, float32;
:func:`brdfkit.brdf.multiscatter_tables.build_tables` regenerates it: about 45 CPU-minutes).  √μ puts nodes near grazing, where E dips at μ ~ α; √α puts them at
small α.  Linear interpolation is within 4e-5 (GGX) and 1.1e-4 (Beckmann) of E for θ ≤ 80° and
α ∈ [0.01, 1], within 4e-4 up to 89.9°, and falls below E by at most 3.2e-4 (measured at random
and at the worst grazing points; ``tests/brdf/test_multiscatter.py`` holds it to 2e-4 and 5e-4).
Each model slices the table once at its α (:func:`energy_curve`) into a 1-D
:class:`~brdfkit.brdf.ops.Table` over √μ that its kernels interpolate with ``ops.lookup``, and
computes E_avg exactly from that piecewise-linear curve, so the Kulla–Conty lobe's albedo is
exactly F_ms (1 − E_table(μv)) and the white furnace's error is the table's interpolation error
alone.

Entries are computed by :func:`brdfkit.brdf.multiscatter_tables.single_scattering_albedo` (the
table-building module, which imports the model; this one is what the model imports), a deterministic tensor Gauss–Legendre
rule over (θl, φl) refined geometrically toward the mirror direction (converged to < 1e-8,
checked against the closed form E = 1 − ln 2 of GGX α = 1 at normal incidence and against Monte
Carlo).  The tables hold the exact Smith Λ only: ``smith="walter-rational"`` (Mitsuba's Beckmann
approximation, kept for agreement with ``roughconductor``) refuses compensation, and α > 1 lies
outside the table.

The brute-force reference, :func:`brdfkit.brdf.multiscatter_tables.random_walk`, follows a ray over a Smith microsurface
bounce by bounce (Heitz, Hanika, d'Eon & Dachsbacher 2016, "Multiple-scattering microfacet
BSDFs with the Smith model"), in numpy, for validation only.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from .hemisphere import gauss_panels
from .ops import NP, Table
from brdfkit.errors import quote

#: What ``Microfacet(multiple_scattering=...)`` accepts: no compensation, or one of the two below.
MULTIPLE_SCATTERING = ("none", "kulla-conty", "turquin")

#: (distribution, masking) pairs that have a table.
TABLE_KEYS = tuple((d, m) for d in ("ggx", "beckmann") for m in ("separable", "height-correlated"))
#: Nodes per axis (x = √α, y = √μ).  Linear interpolation's error falls as the square of the
#: spacing: 33 nodes leave 7e-4 at θ ≤ 80°, 65 leave 1.6e-4 there but let E fall 1.6e-3 below the
#: truth at α = 0.01, θ = 88° (where Kulla–Conty would then add 1.6e-3 of energy); 129 leave
#: 1.1e-4 and 3.2e-4 (tests/brdf/test_multiscatter.py measures it).
TABLE_NODES = 129
#: The largest α the table covers (x = √α = 1); rougher surfaces are refused, not extrapolated.
ALPHA_TABLE_MAX = 1.0
#: Below this 1 − E_avg nothing measurable is lost, and the Kulla–Conty lobe is 0 (its 0/0 limit).
ENERGY_LOSS_MIN = 1e-12
#: Composite Gauss–Legendre rule for F_avg = 2∫F(μ)μ dμ, panels × nodes per panel: exact to
#: round-off for a smooth F (conductors, dielectrics with η ≥ 1, Schlick), within 2e-4 for a
#: dielectric seen from inside (η < 1), whose total-internal-reflection edge is a square-root kink
#: (measured at η = 0.7: 1.6e-4; far below what F_ms's one-F_avg-per-bounce model is off by).
FRESNEL_AVERAGE_PANELS, FRESNEL_AVERAGE_NODES = 64, 8

DATA_FILE = Path(__file__).with_name("data") / "microfacet_albedo.npz"
#: Stored in single precision: its rounding (< 6e-8) is far below the interpolation error (~1e-4),
#: and the Dr.Jit kernels read float32 anyway; the file is half the size (0.19 MB for four tables).
TABLE_DTYPE = np.float32
#: Written into the data file; :func:`load_tables` refuses a file with another.
TABLE_FORMAT = "brdfkit microfacet single-scattering albedo E(sqrt(alpha), sqrt(mu)), F = 1, float32, v1"


def table_name(distribution: str, masking: str) -> str:
    return f"{distribution}/{masking}"


@lru_cache(maxsize=None)
def load_tables() -> dict[str, np.ndarray]:
    """The shipped tables, ``{"ggx/height-correlated": (129, 129) float64 array, ...}`` (read-only)."""
    with np.load(DATA_FILE, allow_pickle=False) as z:
        fmt = str(z["format"])
        if fmt != TABLE_FORMAT or float(z["alpha_max"]) != ALPHA_TABLE_MAX:
            raise RuntimeError(f"{DATA_FILE}: format {quote(fmt)}, expected {quote(TABLE_FORMAT)}; "
                               "regenerate it with `python -m brdfkit.brdf.multiscatter_tables build`")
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


__all__ = ["MULTIPLE_SCATTERING", "TABLE_NODES", "ALPHA_TABLE_MAX", "Compensation", "albedo_table", "energy_curve",
           "fresnel_average", "load_tables"]
