"""Sampling: the sampler draws from its pdf (χ²), its weight is f·cosθ/pdf, its pdf integrates right.

- :func:`chi2_test` — Pearson's χ² goodness of fit of the plugin's sampler against its pdf,
  with :class:`mitsuba.chi2.ChiSquareTest` on a :class:`LobeDomain` about the lobe's axis.
  The sampler gets all three numbers a path tracer passes, ``sample1`` (the lobe) included.
- :func:`weight_error` — max relative |weight − f·cosθ/pdf| over sampled directions, through
  the plugin (float32) and numpy (float64).
- :func:`pdf_integral` — ∫pdf over the upper hemisphere by deterministic quadrature and the
  fraction of samples the sampler rejects (below the horizon; a jittered grid of the unit
  square); ∫pdf + P(rejected) must be 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.backend import mitsuba
from brdfkit.brdf import BRDF
from brdfkit.brdf.hemisphere import direction, hemisphere_quadrature

from .mitsuba_calls import bsdf_eval_pdf, bsdf_sample, load_plugin
from .relative import max_rel
from .tolerances import QUICK, TOLERANCES, Size

#: Power k of the χ² domain's polar warp (1 − cosθ′)/2 = t^k: k > 1 gives the cells near the lobe
#: axis a smaller solid angle, so a sharp lobe (exponent 1000, alpha 0.02) spans many cells.
CHI2_WARP_POWER = 4.0
#: Uniform numbers a sampler is fed per sample: the lobe choice, then the 2-D direction sample.
SAMPLE_DIM = 3
#: A sample weight is compared where its pdf exceeds this, so that f·cosθ/pdf is finite and meaningful.
PDF_FLOOR = 1e-6
#: Grid points per chunk of the rejected-fraction count (bounds the memory of one numpy call).
REJECT_CHUNK = 262_144


class LobeDomain:
    """A :mod:`mitsuba.chi2` domain: the sphere in polar coordinates about a lobe axis, warped.

    Parameter point (x, y) ∈ [−π, π] × [−1, 1]: φ′ = x about ``axis`` and t = (y + 1)/2 with
    (1 − cosθ′)/2 = t^k.  Unlike :class:`mitsuba.chi2.SphericalDomain` this map is not area
    preserving — dω = k t^(k−1) dx dy — so the pdf handed to the test must be multiplied by
    :meth:`jacobian` (see :func:`chi2_test`).
    """

    def __init__(self, axis: np.ndarray, power: float = CHI2_WARP_POWER):
        self.mi = mitsuba(spectral=False)  # the checks compare RGB (three channels)
        c = np.asarray(axis, dtype=np.float64)
        c = c / np.linalg.norm(c)
        helper = np.array([0.0, 0.0, 1.0]) if abs(c[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        e1 = helper - np.dot(helper, c) * c
        e1 /= np.linalg.norm(e1)
        self.c, self.e1, self.e2 = c, e1, np.cross(c, e1)
        self.k = float(power)

    def bounds(self):
        return self.mi.ScalarBoundingBox2f([-math.pi, -1.0], [math.pi, 1.0])

    def aspect(self):
        return 2

    def _vec(self, a):
        return self.mi.ScalarVector3f(*[float(x) for x in a])

    def map_forward(self, p):
        import drjit as dr

        t = dr.clip((p.y + 1.0) * 0.5, 0.0, 1.0)
        u = dr.power(t, self.k)
        cos_t = 1.0 - 2.0 * u
        sin_t = 2.0 * dr.safe_sqrt(u * (1.0 - u))  # from u directly: no cancellation near the axis
        sp, cp = dr.sincos(p.x)
        return (self._vec(self.c) * cos_t + self._vec(self.e1) * (sin_t * cp)
                + self._vec(self.e2) * (sin_t * sp))

    def _t(self, d):
        import drjit as dr

        chord2 = dr.squared_norm(d - self._vec(self.c))  # = 4u, exact near the axis
        return dr.power(dr.clip(chord2 * 0.25, 0.0, 1.0), 1.0 / self.k)

    def map_backward(self, d):
        import drjit as dr

        phi = dr.atan2(dr.dot(d, self._vec(self.e2)), dr.dot(d, self._vec(self.e1)))
        return self.mi.Vector2f(phi, 2.0 * self._t(d) - 1.0)

    def jacobian(self, d):
        """dω / (dx dy) at direction ``d``."""
        import drjit as dr

        return self.k * dr.power(self._t(d), self.k - 1.0)


def chi2_test(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0, plugin=None):
    """A :class:`mitsuba.chi2.ChiSquareTest` of the plugin's sampler (view at ``theta_v`` radians), already run.

    The adapter works like :func:`mitsuba.chi2.BSDFAdapter`: each sample gets
    :data:`SAMPLE_DIM` uniform numbers, ``sample1`` choosing the lobe and ``sample2`` the
    direction, and samples whose pdf is 0 (below the horizon, rejected) get weight 0, so the
    histogram and the tabulated pdf both integrate to 1 − P(rejected).  The domain is a
    :class:`LobeDomain` about the mirror direction of v.  ``test.p_value`` is the p-value;
    ``test.messages`` says why.
    """
    mi = mitsuba(spectral=False)  # the checks compare RGB (three channels)
    import drjit as dr
    from mitsuba import chi2

    bsdf = plugin if plugin is not None else load_plugin(model)
    wi = direction(theta_v, 0.0)
    domain = LobeDomain(np.array([-wi[0], -wi[1], wi[2]]))
    ctx = mi.BSDFContext()

    def make_si(n):
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.wi = mi.Vector3f(*[float(x) for x in wi])
        return si

    def sample_func(u):
        bs, _ = bsdf.sample(ctx, make_si(dr.width(u)), u[0], mi.Vector2f(u[1], u[2]))
        return bs.wo, dr.select(bs.pdf > 0, 1.0, 0.0)

    def pdf_func(wo):
        return bsdf.pdf(ctx, make_si(dr.width(wo)), wo) * domain.jacobian(wo)

    test = chi2.ChiSquareTest(domain=domain, sample_func=sample_func, pdf_func=pdf_func,
                              sample_dim=SAMPLE_DIM, sample_count=size.chi2_samples, res=size.chi2_res,
                              ires=size.chi2_ires, seed=seed)
    test.run(significance_level=TOLERANCES["chi2_pvalue"], quiet=True)
    return test


def chi2_pvalue(test) -> float:
    """A run test's p-value, 0 where it refused to run (e.g. samples where the pdf is 0)."""
    p = test.p_value
    return 0.0 if test.fail or p is None or not math.isfinite(p) else float(p)


def chi2_verdict(test) -> str:
    """The test's verdict and, if it refused to run, why (Mitsuba's own words, trimmed)."""
    lines = [ln.split(" Target density")[0].strip() for ln in (test.messages or "").splitlines() if ln.strip()]
    keep = [ln for ln in lines if ln.startswith(("Failure", "Encountered", "Sample weights", "*****", "Accepted"))]
    return "; ".join(keep)[:200]


def weight_error(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0, plugin=None) -> float:
    """Max relative |weight − f·cosθ/pdf| over sampled directions, plugin (float32) and numpy (float64).

    The weight comes from ``sample``; f·cosθ and pdf from separate ``eval`` and ``pdf`` calls at
    the sampled direction — the three entry points a path tracer uses must agree.
    """
    rng = np.random.default_rng(seed)
    n = size.weight_samples
    u = rng.random((n, SAMPLE_DIM))
    v = np.broadcast_to(direction(theta_v), (n, 3))

    s = model.sample(v=v, u=u)
    ok = s.pdf > PDF_FLOOR
    with np.errstate(all="ignore"):
        expect = model.eval(l=s.l[ok], v=v[ok]) * s.l[ok, 2:3] / model.pdf(l=s.l[ok], v=v[ok])[:, None]
    err_np = max_rel(s.weight[ok], expect)

    bsdf = plugin if plugin is not None else load_plugin(model)
    wo, w, _ = bsdf_sample(bsdf, v, u)
    f_cos, pdf = bsdf_eval_pdf(bsdf, wo, v)
    ok32 = pdf > PDF_FLOOR
    with np.errstate(all="ignore"):
        err_mi = max_rel(w[ok32], f_cos[ok32] / pdf[ok32, None])
    return max(err_np, err_mi)


@dataclass(frozen=True)
class PdfIntegral:
    """∫pdf over the upper hemisphere and the sampler's rejected fraction, for one view."""

    integral: float
    rejected: float

    @property
    def value(self) -> float:
        """|∫pdf + P(rejected) − 1|: 0 for a sampler whose pdf is exactly its density."""
        return abs(self.integral + self.rejected - 1.0)


def rejected_fraction(model: BRDF, *, theta_v: float, grid: int, seed: int = 0) -> float:
    """The share of the unit square that the sampler maps to a rejected sample (pdf 0), jittered grid.

    Two numbers per sample: the numpy sampler chooses the lobe with the first and stretches it
    back onto [0, 1) (:func:`brdfkit.brdf.base.split_lobe_sample`), so the grid stays stratified
    within each lobe.
    """
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(grid), np.arange(grid), indexing="ij")
    u = (np.stack([i, j], axis=-1).reshape(-1, 2) + rng.random((grid * grid, 2))) / grid
    v = direction(theta_v)
    rejected = 0
    for chunk in np.array_split(u, max(1, len(u) // REJECT_CHUNK)):
        rejected += int(np.sum(model.sample(v=v, u=chunk).pdf <= 0))
    return rejected / len(u)


def pdf_integral(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0) -> PdfIntegral:
    """∫pdf dω over the upper hemisphere (quadrature) and P(rejected) (jittered grid)."""
    v = direction(theta_v)
    l, w = hemisphere_quadrature(v, n_theta=size.quad_theta, n_phi=size.quad_phi)
    integral = float(np.sum(w * model.pdf(l=l, v=np.broadcast_to(v, l.shape))))
    return PdfIntegral(integral=integral, rejected=rejected_fraction(model, theta_v=theta_v,
                                                                     grid=size.reject_grid, seed=seed))
