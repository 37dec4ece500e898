"""Microfacet reflection: Cook–Torrance / Walter et al. 2007, with GGX and Beckmann distributions.

Symbols (local frame, normal n = +z; all directions unit, pointing away from
the surface):

=========  ===================================================================
``l, v``   toward the light, toward the viewer
``h``      half vector normalize(l + v), the microfacet normal that reflects v into l
``m``      a microfacet normal (any direction of the upper hemisphere)
``w``      an arbitrary direction (``wi``, ``wo``: the two of a pair)
``alpha``  the microfacet width (the slope scale); ``roughness`` is the perceptual
           parameter and ``alpha = roughness**2`` (DESIGN.md; :meth:`from_roughness`)
``D(m)``   normal distribution, 1/sr, ∫ D(m) cosθm dm = 1
``Λ(w)``   Smith's auxiliary function; ``G1(w, m) = χ⁺(w·m) / (1 + Λ(w))``
``G``      masking-shadowing: ``"separable"`` G1(wi)·G1(wo) (Mitsuba's convention) or
           ``"height-correlated"`` χ⁺ / (1 + Λ(wi) + Λ(wo)) (Heitz 2014, eq. 99)
=========  ===================================================================

The BRDF is

    f(l, v) = F(v·h) D(h) G(l, v, h) / (4 cosθl cosθv)  [+ kd/π]

and, with ``multiple_scattering`` other than ``"none"``, the energy that single scattering
loses put back from a precomputed albedo table (:mod:`brdfkit.brdf.multiscatter`):
``"kulla-conty"`` adds the reciprocal lobe F_ms (1 − E(μl))(1 − E(μv)) / (π (1 − E_avg)),
``"turquin"`` scales the lobe above by 1 + F0 (1 − E(μv)) / E(μv) (not reciprocal).

Each distribution is an object with one method (an ``ops`` kernel, numpy and
Dr.Jit alike) per term, in the manner of pbrt-v4's
``TrowbridgeReitzDistribution``: :meth:`D`, :meth:`Lambda`, :meth:`G1`,
:meth:`G`, :meth:`sample_visible` and :meth:`pdf_visible`.

About Beckmann's Λ: the exact Λ involves erf; Mitsuba's ``smith_g1`` uses
Walter et al.'s rational approximation (< 0.35 % error) instead.  brdfkit uses
the exact Λ by default (so the weak white furnace test holds to 1e-3) and
offers ``smith="walter-rational"`` to reproduce Mitsuba's ``roughconductor``
exactly; ``tests/brdf/test_microfacet.py`` measures how far the two are apart.

Kernels called directly on numpy arrays may pass through inf on the way to a right
answer at extreme inputs (a² overflowing in Beckmann's Λ when tanθ ~ 1e-156, say);
the numpy wrappers (:meth:`BRDF.eval`, :meth:`MicrofacetDistribution.eval_terms`)
silence those floating-point warnings.
"""

from __future__ import annotations

import math
import sys
from typing import Any, ClassVar

import numpy as np

from ..colour import as_rgb, plain
from ..params import check_choice, check_scalar
from ..spectra import check_colour
from .base import BRDF, lobe_probability, pick_lobe
from .fresnel import Dielectric, Fresnel, fresnel_from_spec
from .hemisphere import reflect, square_to_cosine_hemisphere
from .multiscatter import ALPHA_TABLE_MAX, MULTIPLE_SCATTERING, Compensation
from .ops import NP
from brdfkit.errors import quote

#: Mitsuba clamps alpha to at least this (microfacet.h ``configure``); below it D's peak
#: (1/(π alpha²) ≈ 3e7 /sr) overflows nothing but float32 loses all digits of h near n.
ALPHA_MIN = 1e-4

#: Uniform numbers that drive erfinv (Beckmann slopes) are kept this far inside (0, 1):
#: erfinv(±1) = ±inf, and 1 − 2⁻²³ is the float32 number nearest below 1 after 2u − 1.
#: It truncates < 1.2e-7 of the slope distribution's mass per tail.
ERFINV_MARGIN = 2.0**-23

#: Stand-in for cotθ at exactly normal incidence (sinθ = 0) in the Beckmann sampler:
#: erf(1e10) = 1 and exp(−1e20) = 0 in both float32 and float64, the exact limits.
COT_AT_NORMAL = 1e10

#: Bracketed Newton steps that invert the Beckmann visible-slope CDF.  From the grazing-limit
#: initial guess the CDF residual is 2e-8 after 4 steps and float64 round-off (< 1e-15) after 6
#: (measured over alpha ∈ [0.01, 1.5], θ ∈ [0°, 89.99°]); 8 leave a margin.  See the tests.
BECKMANN_NEWTON_STEPS = 8

MASKINGS = ("separable", "height-correlated")
#: The width a Microfacet gets when neither alpha nor roughness is given.
DEFAULT_ALPHA = 0.1
SMITH_FORMS = ("exact", "walter-rational")

_INV_SQRT_PI = 1.0 / math.sqrt(math.pi)

#: Above this α²tan²θ, GGX's Λ = t/(2(1 + √(1+t))) is √t/2 to float32 precision (relative 1/√t < 1e-15)
#: and the exact form would divide inf by inf once t overflows.
GGX_LAMBDA_ASYMPTOTIC = 1e30


def _alpha(name: str, value) -> float:
    return check_scalar(name, value, 0.0, lo_open=True)


#: The largest roughness whose alpha = roughness² is still a finite float (above it squaring overflows).
ROUGHNESS_MAX = math.sqrt(sys.float_info.max)


def alpha_from_roughness(roughness) -> float:
    """alpha = roughness², the one statement of the perceptual mapping (DESIGN.md); roughness > 0."""
    r = _alpha("roughness", roughness)
    if r > ROUGHNESS_MAX:
        raise ValueError(f"roughness: expected a number > 0 whose square is a finite float (at most "
                         f"{ROUGHNESS_MAX:.4g}), got {r:g}")
    return r * r


class MicrofacetDistribution:
    """An isotropic microfacet distribution of width ``alpha`` (> 0; clamped to ≥ :data:`ALPHA_MIN`).

    Subclasses implement :meth:`D`, :meth:`Lambda` and :meth:`sample_visible`;
    :meth:`G1`, :meth:`G` and :meth:`pdf_visible` follow from them.
    """

    name: ClassVar[str] = ""

    def __init__(self, alpha: float):
        self.alpha = _alpha("alpha", alpha)
        #: The width the kernels use (Mitsuba's clamp).
        self.alpha_eff = max(self.alpha, ALPHA_MIN)

    @classmethod
    def from_roughness(cls, roughness: float, **kwargs) -> "MicrofacetDistribution":
        """The distribution for perceptual ``roughness`` (> 0): alpha = roughness²."""
        return cls(alpha_from_roughness(roughness), **kwargs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(alpha={self.alpha!r})"

    # --- shared pieces -----------------------------------------------------------------
    def _tan2_alpha2(self, ops, w):
        """α² tan²θ of ``w`` and the mask where it is finite (cosθ ≠ 0)."""
        x, y, z = ops.x(w), ops.y(w), ops.z(w)
        z2 = z * z
        ok = z2 > 0
        a2 = self.alpha_eff * self.alpha_eff
        return a2 * (x * x + y * y) / ops.where(ok, z2, 1.0), ok

    # --- terms --------------------------------------------------------------------------
    def D(self, ops, m):
        """Normal distribution D(m) in 1/sr for a unit ``m``; 0 for m on or below the horizon."""
        raise NotImplementedError

    def Lambda(self, ops, w):
        """Smith's Λ(w) ≥ 0 (depends on |cosθ| only); +inf on the horizon."""
        raise NotImplementedError

    def G1(self, ops, w, m):
        """Smith masking G1(w, m) = χ⁺(w·m) / (1 + Λ(w)) for ``w`` above the horizon, else 0."""
        ok = (ops.z(w) > 0) & (ops.dot(w, m) > 0)
        lam = self.Lambda(ops, w)
        return ops.where(ok, 1.0 / (1.0 + ops.where(ok, lam, 0.0)), 0.0)

    def G(self, ops, wi, wo, m, masking: str = "separable"):
        """Masking-shadowing G(wi, wo, m): ``"separable"`` G1·G1 or ``"height-correlated"`` (Heitz 2014)."""
        if masking == "separable":
            return self.G1(ops, wi, m) * self.G1(ops, wo, m)
        if masking == "height-correlated":
            ok = (ops.z(wi) > 0) & (ops.z(wo) > 0) & (ops.dot(wi, m) > 0) & (ops.dot(wo, m) > 0)
            li = ops.where(ok, self.Lambda(ops, wi), 0.0)
            lo = ops.where(ok, self.Lambda(ops, wo), 0.0)
            return ops.where(ok, 1.0 / (1.0 + li + lo), 0.0)
        check_choice("masking", masking, MASKINGS)
        raise AssertionError("unreachable")

    def sample_visible(self, ops, w, u1, u2):
        """A microfacet normal m drawn with density :meth:`pdf_visible` (``w`` above the horizon, u in [0, 1])."""
        raise NotImplementedError

    def pdf_visible(self, ops, w, m):
        """Density of visible normals, G1(w, m) max(0, w·m) D(m) / cosθw, in 1/sr (0 for w not above)."""
        wz = ops.z(w)
        up = wz > 0
        val = self.G1(ops, w, m) * ops.maximum(ops.dot(w, m), 0.0) * self.D(ops, m) / ops.where(up, wz, 1.0)
        return ops.where(up, val, 0.0)

    # --- numpy conveniences (float64, for plots and tests) ---------------------------------
    def eval_terms(self, w=None, m=None, wo=None, masking: str = "separable") -> dict[str, np.ndarray]:
        """numpy: D(m), Λ(w), G1(w, m) and, with ``wo``, G(w, wo, m) and pdf_visible(w, m)."""
        w = np.asarray(w, dtype=np.float64)
        m = np.asarray(m, dtype=np.float64)
        with np.errstate(all="ignore"):
            out = {"D": self.D(NP, m), "Lambda": self.Lambda(NP, w), "G1": self.G1(NP, w, m),
                   "pdf_visible": self.pdf_visible(NP, w, m)}
            if wo is not None:
                out["G"] = self.G(NP, w, np.asarray(wo, dtype=np.float64), m, masking)
        return out


class GGX(MicrofacetDistribution):
    """Trowbridge–Reitz (GGX) distribution of width ``alpha``.

    D(m) = 1 / (π α² cos⁴θm (1 + tan²θm/α²)²), written as 1/(π α² ((x² + y²)/α² + z²)²)
    so that it stays finite and accurate for α → 0 at m = n.
    Λ(w) = (√(1 + α² tan²θ) − 1)/2, written as α²tan²θ / (2(1 + √(1 + α²tan²θ))) to avoid
    cancellation at small α.  Visible normals: Heitz 2018, "Sampling the GGX
    distribution of visible normals" (JCGT 7(4)).
    """

    name = "ggx"

    def D(self, ops, m):
        x, y, z = ops.x(m), ops.y(m), ops.z(m)
        a = self.alpha_eff
        q = (x * x + y * y) / (a * a) + z * z
        up = z > 0
        return ops.where(up, 1.0 / (math.pi * a * a * ops.where(up, q * q, 1.0)), 0.0)

    def Lambda(self, ops, w):
        t, ok = self._tan2_alpha2(ops, w)
        t = ops.where(ok, t, 0.0)
        # Where α²tan²θ overflows (cosθ ~ 1e-19 in float32) the quotient is inf/inf; Λ → √t/2 there.
        lam = ops.where(t < GGX_LAMBDA_ASYMPTOTIC, t / (2.0 * (1.0 + ops.sqrt(1.0 + t))), 0.5 * ops.sqrt(t))
        return ops.where(ok, lam, math.inf)

    def sample_visible(self, ops, w, u1, u2):
        a = self.alpha_eff
        # Stretch the view into the configuration of a unit-width distribution.
        wh = ops.normalize(ops.vec(a * ops.x(w), a * ops.y(w), ops.z(w)))
        hx, hy, hz = ops.x(wh), ops.y(wh), ops.z(wh)
        # An orthonormal basis (t1, t2, wh); any t1 will do at normal incidence.
        lensq = hx * hx + hy * hy
        inv_len = 1.0 / ops.sqrt(ops.where(lensq > 0, lensq, 1.0))
        t1 = ops.where_rgb(lensq > 0, ops.vec(-hy * inv_len, hx * inv_len, 0.0 * hx), ops.vec(1.0, 0.0, 0.0))
        t2 = ops.cross(wh, t1)
        # A uniform point on the unit disk, its second half squeezed onto the visible part.
        r = ops.safe_sqrt(u1)
        phi = 2.0 * math.pi * u2
        p1, p2 = r * ops.cos(phi), r * ops.sin(phi)
        s = 0.5 * (1.0 + hz)
        p2 = (1.0 - s) * ops.safe_sqrt(1.0 - p1 * p1) + s * p2
        # Lift onto the hemisphere about wh, then unstretch back to width alpha.
        nh = ops.scale(t1, p1) + ops.scale(t2, p2) + ops.scale(wh, ops.safe_sqrt(1.0 - p1 * p1 - p2 * p2))
        return ops.normalize(ops.vec(a * ops.x(nh), a * ops.y(nh), ops.maximum(ops.z(nh), 0.0)))


class Beckmann(MicrofacetDistribution):
    """Beckmann distribution of width ``alpha`` (Gaussian slopes of standard deviation α/√2).

    D(m) = exp(−tan²θm/α²) / (π α² cos⁴θm).
    Λ(w), with a = 1/(α tanθ):

    - ``smith="exact"`` (default): Λ = (erf(a) − 1)/2 + exp(−a²)/(2a√π);
    - ``smith="walter-rational"``: the rational fit of Walter et al. 2007 (eq. 27),
      G1 ≈ (3.535a + 2.181a²)/(1 + 2.276a + 2.577a²) for a < 1.6, else 1, i.e.
      Λ = (1 − 1.259a + 0.396a²)/(3.535a + 2.181a²).  This is what Mitsuba's
      ``smith_g1`` computes; it is off by < 0.35 %, and for 1.548 < a < 1.6 its Λ
      dips below 0 (to −6.1e-5), so G1 exceeds 1 by up to 6.2e-5 there
      (reproduced, not corrected).

    Visible normals: the slope-space method of Jakob 2014 / Heitz & d'Eon 2014 —
    sample the slopes of the unit-width distribution seen from the stretched
    view (the x slope by inverting its CDF with bracketed Newton steps in the
    erf domain, the y slope as a Gaussian), rotate to the view's azimuth and
    scale by α.
    """

    name = "beckmann"

    def __init__(self, alpha: float, smith: str = "exact"):
        super().__init__(alpha)
        self.smith = check_choice("smith", smith, SMITH_FORMS)

    def __repr__(self) -> str:
        return f"Beckmann(alpha={self.alpha!r}, smith={self.smith!r})"

    def D(self, ops, m):
        x, y, z = ops.x(m), ops.y(m), ops.z(m)
        a2 = self.alpha_eff * self.alpha_eff
        z2 = z * z
        up = z > 0
        z2s = ops.where(up, z2, 1.0)
        # Within ~1e-11 of the horizon cos⁴θ underflows float32 to 0 while exp(−tan²θ/α²) is 0 already:
        # the limit is 0, not 0/0 (Mitsuba's roughconductor gives 0 there too).
        den = math.pi * a2 * z2s * z2s
        e = ops.exp(-(x * x + y * y) / (a2 * z2s))
        return ops.where(up & (den > 0), e / ops.where(den > 0, den, 1.0), 0.0)

    def Lambda(self, ops, w):
        t, ok = self._tan2_alpha2(ops, w)
        finite = ok & (t > 0)
        a = 1.0 / ops.sqrt(ops.where(finite, t, 1.0))
        if self.smith == "exact":
            # Rounding of erf(a) − 1 can make Λ a hair negative; Λ ≥ 0 exactly.
            lam = ops.maximum(0.5 * (ops.erf(a) - 1.0) + ops.exp(-a * a) * (0.5 * _INV_SQRT_PI) / a, 0.0)
        else:
            lam = ops.where(a < 1.6, (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a), 0.0)
        # t = 0 is normal incidence (Λ = 0); not ok is the horizon (Λ = ∞).
        return ops.where(finite, lam, ops.where(ok, 0.0, math.inf))

    def sample_visible(self, ops, w, u1, u2):
        a = self.alpha_eff
        wh = ops.normalize(ops.vec(a * ops.x(w), a * ops.y(w), ops.z(w)))
        hx, hy, cos_t = ops.x(wh), ops.y(wh), ops.z(wh)
        sin2 = hx * hx + hy * hy
        grazing = sin2 > 0
        sin_t = ops.sqrt(ops.where(grazing, sin2, 1.0))
        cos_phi = ops.where(grazing, hx / sin_t, 1.0)
        sin_phi = ops.where(grazing, hy / sin_t, 0.0)
        sin_t = ops.where(grazing, sin_t, 0.0)
        cos_pos = ops.where(cos_t > 0, cos_t, 1.0)
        tan_t = sin_t / cos_pos
        cot_t = ops.where(grazing, cos_t / ops.where(grazing, sin_t, 1.0), COT_AT_NORMAL)
        # The x slope s of the unit-width distribution seen from θ has density ∝ (1 − s·tanθ) e^{−s²}
        # on s < cotθ.  In X = erf(s) its CDF, times 2, is c(X) = 1 + X + tanθ e^{−s²}/√π; it
        # rises from 0 at X = −1 to c_max at X = erf(cotθ), and is concave, so Newton steps
        # kept inside a shrinking bracket converge from any start.
        x_max = ops.erf(cot_t)
        c_max = 1.0 + x_max + tan_t * _INV_SQRT_PI * ops.exp(-cot_t * cot_t)
        uc = ops.clip(u1, ERFINV_MARGIN, 1.0 - ERFINV_MARGIN)
        target = uc * c_max
        lo = ops.full_like(uc, -1.0 + ERFINV_MARGIN)
        hi = ops.minimum(x_max, 1.0 - ERFINV_MARGIN)
        # Initial guess: the exact inverse at grazing view (θ → 90°), scaled to the bracket.
        X = x_max - (1.0 + x_max) * ops.erf(ops.sqrt(-ops.log(uc)))
        for _ in range(BECKMANN_NEWTON_STEPS):
            inside = (X > lo) & (X < hi)
            X = ops.where(inside, X, 0.5 * (lo + hi))
            s = ops.erfinv(X)
            resid = 1.0 + X + tan_t * _INV_SQRT_PI * ops.exp(-s * s) - target
            slope_d = 1.0 - s * tan_t
            lo = ops.where(resid < 0, X, lo)
            hi = ops.where(resid > 0, X, hi)
            X = ops.where(slope_d > 0, X - resid / ops.where(slope_d > 0, slope_d, 1.0), 0.5 * (lo + hi))
        X = ops.clip(X, lo, hi)
        sx = ops.erfinv(X)
        sy = ops.erfinv(ops.clip(2.0 * u2 - 1.0, -1.0 + ERFINV_MARGIN, 1.0 - ERFINV_MARGIN))
        # Rotate to the view's azimuth, unstretch, and turn slopes into a normal.
        px = (cos_phi * sx - sin_phi * sy) * a
        py = (sin_phi * sx + cos_phi * sy) * a
        return ops.normalize(ops.vec(-px, -py, ops.full_like(px, 1.0)))


DISTRIBUTIONS: dict[str, type[MicrofacetDistribution]] = {"ggx": GGX, "beckmann": Beckmann}


class Microfacet(BRDF):
    """Cook–Torrance / Walter et al. 2007 microfacet reflection with an optional Lambertian base.

    f(l, v) = F(v·h) D(h) G(l, v, h) / (4 cosθl cosθv) + kd/π, for l and v above the
    horizon (0 otherwise).

    Parameters
    ----------
    distribution : "ggx" | "beckmann"
    alpha : float > 0
        Microfacet width; clamped to ≥ 1e-4 inside the kernels, as Mitsuba does.  Default 0.1.
    roughness : float > 0
        The perceptual parameter instead of ``alpha`` (alpha = roughness², :func:`alpha_from_roughness`);
        give one of the two.  The model stores and reports ``alpha``.
    fresnel : Fresnel or spec dict
        e.g. ``Conductor(eta, k)`` or ``{"type": "conductor", "eta": [..], "k": [..]}``;
        default ``Dielectric(1.5)`` (F0 = 0.04).
    masking : "separable" (Mitsuba's G1·G1) | "height-correlated" (Heitz 2014)
    kd : RGB in [0, 1]
        Lambertian base, default 0.  The plain sum kd/π + specular is *not* energy-coupled:
        light the specular lobe reflects is not taken from the base, so the albedo can
        exceed 1 when kd and F are both large (plastic-like look, not a layered model).
    smith : "exact" | "walter-rational"
        Beckmann only: exact Λ or Mitsuba's rational approximation (see :class:`Beckmann`).
    multiple_scattering : "none" | "kulla-conty" | "turquin"
        Energy compensation for the light single scattering loses (:mod:`brdfkit.brdf.multiscatter`):
        none (default), Kulla & Conty 2017's added lobe (reciprocal) or Turquin 2019's scaling
        (not reciprocal).  Needs ``smith="exact"`` and alpha ≤ 1 (the table's range).  Written into
        :meth:`params` only when not "none", so existing specs and scene hashes are unchanged.

    Sampling: visible normals of the distribution seen from v (reflected about the
    sampled m); with kd > 0 or the Kulla–Conty lobe, a cosine-weighted lobe chosen with
    probability :attr:`p_diffuse` (:func:`brdfkit.brdf.base.lobe_probability` of the luminance of
    kd plus that of the Kulla–Conty lobe's albedo at normal incidence, against that of F at
    normal incidence).  ``_pdf`` is the exact density of that mixture.
    """

    model = "microfacet"
    #: Parameters given instead of another (a form of it): ``roughness`` for ``alpha``.
    alternatives: ClassVar[dict[str, str]] = {"roughness": "alpha"}

    def __init__(self, distribution: str = "ggx", alpha: float | None = None, fresnel: Any = None,
                 masking: str = "separable", kd=0.0, smith: str = "exact", roughness: float | None = None,
                 multiple_scattering: str = "none"):
        self.distribution = check_choice("distribution", distribution, tuple(DISTRIBUTIONS))
        if alpha is not None and roughness is not None:
            raise ValueError("roughness: give alpha or roughness (alpha = roughness²), not both")
        self.alpha = (alpha_from_roughness(roughness) if roughness is not None
                      else _alpha("alpha", DEFAULT_ALPHA if alpha is None else alpha))
        self.fresnel: Fresnel = fresnel_from_spec(Dielectric(1.5) if fresnel is None else fresnel)
        self.masking = check_choice("masking", masking, MASKINGS)
        self.kd = check_colour("kd", kd, 0.0, 1.0)
        self.smith = check_choice("smith", smith, SMITH_FORMS)
        if self.distribution == "ggx" and self.smith != "exact":
            raise ValueError(f"smith: {quote(smith)} applies to distribution='beckmann' only; "
                             f"GGX's Λ is exact in closed form (use 'exact')")
        self.dist: MicrofacetDistribution = (
            GGX(self.alpha) if self.distribution == "ggx" else Beckmann(self.alpha, smith=self.smith))
        self.multiple_scattering = check_choice("multiple_scattering", multiple_scattering, MULTIPLE_SCATTERING)
        self._ms = None
        w_cos = NP.luminance(as_rgb(self.kd))
        if self.multiple_scattering != "none":
            if self.smith != "exact":
                raise ValueError(f"multiple_scattering: {quote(multiple_scattering)} is tabulated for the exact Smith Λ; "
                                 f"use smith='exact' (walter-rational only reproduces Mitsuba's roughconductor)")
            if self.alpha > ALPHA_TABLE_MAX:
                raise ValueError(f"multiple_scattering: {quote(multiple_scattering)} is tabulated for alpha ≤ "
                                 f"{ALPHA_TABLE_MAX:g}, got alpha = {quote(self.alpha)}; use multiple_scattering='none'")
            self._ms = Compensation(self.multiple_scattering, self.distribution, self.masking,
                                    self.dist.alpha_eff, self.fresnel)
            if self.multiple_scattering == "kulla-conty":
                w_cos += self._ms.albedo_at_normal()[1]
        self._has_base = any(c > 0 for c in as_rgb(self.kd))
        # The cosine-sampled lobe carries the kd base and the Kulla–Conty lobe (both smooth).
        self._kulla_conty = self.multiple_scattering == "kulla-conty"
        self.lobes = ("diffuse", "glossy") if self._has_base or self._kulla_conty else ("glossy",)
        # The glossy lobe is weighted by F where it is strongest (normal incidence); it is always
        # present, so a black F still gets the floor of the policy.
        ws = max(NP.luminance(self.fresnel.eval(1.0)), 1e-300)
        self.p_diffuse = lobe_probability(w_cos, ws)

    def diffuse_part(self):
        """The model without its glossy (microfacet) lobe: its Lambertian base (black without one)."""
        from .lambert import Lambert

        return Lambert(self.kd)

    @classmethod
    def from_roughness(cls, roughness: float, **kwargs) -> "Microfacet":
        """The model for perceptual ``roughness`` (> 0): alpha = roughness²."""
        return cls(roughness=roughness, **kwargs)

    @property
    def reciprocal(self) -> bool:
        return self.multiple_scattering != "turquin"  # Turquin's factor depends on v alone

    def lobe_width(self, mu: float) -> float:
        # The half-vector lobe, α wide, maps to l by 2(v·h) with v·h = μv at the peak.
        return 2.0 * self.dist.alpha_eff * max(mu, 0.0)

    def params(self):
        p = {"distribution": self.distribution, "alpha": self.alpha, "fresnel": self.fresnel.to_spec(),
             "masking": self.masking, "kd": plain(self.kd), "smith": self.smith}
        if self.multiple_scattering != "none":
            p["multiple_scattering"] = self.multiple_scattering
        return p

    # --- kernels ----------------------------------------------------------------------------
    def _glossy(self, ops, l, v, h, cl, cv):
        """F D G / (4 cosθl cosθv), RGB, for l and v above the horizon (garbage elsewhere)."""
        # cosθl·cosθv underflows float32 for two directions within ~1e-19 of the horizon, where
        # G (Λ → ∞) and D are 0 already: the limit is 0, not 0/0.
        den = 4.0 * cl * cv
        spec = ops.where(den > 0, self.dist.D(ops, h) * self.dist.G(ops, v, l, h, self.masking)
                         / ops.where(den > 0, den, 1.0), 0.0)
        return self.fresnel.F(ops, ops.dot(v, h)) * ops.rgb(spec)

    def _eval(self, ops, l, v):
        cl, cv = ops.z(l), ops.z(v)
        up = (cl > 0) & (cv > 0)
        cl_s, cv_s = ops.where(up, cl, 1.0), ops.where(up, cv, 1.0)
        h = ops.normalize(l + v)
        f = self._glossy(ops, l, v, h, cl_s, cv_s)
        if self.multiple_scattering == "turquin":
            f = f * self._ms.turquin_factor(ops, v)
        elif self._kulla_conty:
            f = f + self._ms.kulla_conty(ops, l, v)
        if self._has_base:
            f = f + ops.color(self.kd) * (1.0 / math.pi)
        return ops.where_rgb(up, f, 0.0)

    def _pdf(self, ops, l, v):
        cl, cv = ops.z(l), ops.z(v)
        up = (cl > 0) & (cv > 0)
        h = ops.normalize(l + v)
        vh = ops.dot(v, h)
        ok = up & (vh > 0)
        # dω_h/dω_l = 1/(4 l·h) for reflection, and l·h = v·h.
        glossy = self.dist.pdf_visible(ops, v, h) / (4.0 * ops.where(ok, vh, 1.0))
        pdf = (1.0 - self.p_diffuse) * glossy
        if self.p_diffuse > 0:
            pdf = pdf + self.p_diffuse * cl * (1.0 / math.pi)
        return ops.where(ok, pdf, 0.0)

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        l_glossy = reflect(ops, v, self.dist.sample_visible(ops, v, u1, u2))
        if self.p_diffuse == 0:
            return l_glossy
        diffuse = pick_lobe(ops, u_lobe, self.p_diffuse)
        return ops.where_rgb(diffuse, square_to_cosine_hemisphere(ops, u1, u2), l_glossy)


__all__ = ["ALPHA_MIN", "alpha_from_roughness", "MicrofacetDistribution", "GGX", "Beckmann", "DISTRIBUTIONS", "Microfacet",
           "MASKINGS", "SMITH_FORMS", "MULTIPLE_SCATTERING"]
