"""Measurements that apply to every BRDF: each function *measures* and returns numbers.

Nothing here asserts.  ``brdfkit validate`` runs these at :data:`QUICK` size and
compares them with the tolerances in :data:`TOLERANCES`; the tests run them at
:data:`FULL` size and assert the same tolerances.  Every function takes the model
first, then keyword options (a :class:`Size`, a view angle, a seed).

What is measured, and how:

- :func:`plugin_vs_formula` — the model evaluated through its Mitsuba plugin
  (:func:`brdfkit.brdf.mitsuba_plugin.to_mitsuba`, so Mitsuba's ``si.wi``/``wo``
  naming and its f·cosθ are exercised) against the numpy float64 formula.
  Mitsuba runs in float32: the float64 formula is evaluated on the *float32-rounded*
  inputs, so input rounding is no part of the error, and points where the formula
  itself is ill conditioned in float32 (the same numpy formula evaluated in float32
  differs from float64 by more than :data:`FLOAT32_WELL_CONDITIONED`) are set apart
  and counted, not compared.
- :func:`chi2_pvalue` — Pearson's χ² goodness of fit of the plugin's sampler against
  its pdf with :class:`mitsuba.chi2.ChiSquareTest`.
- :func:`weight_error` — max relative |weight − f·cosθ/pdf| over sampled directions,
  through the plugin (float32) and numpy (float64).
- :func:`pdf_integral` — ∫pdf over the upper hemisphere by deterministic quadrature
  (:func:`hemisphere_quadrature`) and the fraction of samples the sampler rejects
  (drawn on a jittered grid of the unit square); ∫pdf + P(rejected) must be 1.
- :func:`reciprocity_error` — max |f(l, v) − f(v, l)| / max(f(l, v), f(v, l)), float64.
- :func:`max_albedo` — max over θv ≤ 89.9° of the directional albedo ∫ f cosθ dω, by quadrature.
- :func:`furnace_render` — a sphere of the material inside a uniform ``constant``
  environment, path traced by Mitsuba with the plugin: the mean |pixel − background| /
  background over the pixels the sphere fully covers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from .base import BRDF
from .ops import NP, NumpyOps

# --- tolerances (issue 2, section 3) -------------------------------------------------------

#: check name → the bound the measured value must not exceed (χ²: the p-value must exceed it).
TOLERANCES: dict[str, float] = {
    "plugin_vs_formula": 1e-5,
    "chi2_pvalue": 0.01,
    "weight_error": 1e-3,
    "pdf_integral": 1e-3,  # |∫pdf + P(rejected) − 1|
    "reciprocity": 1e-6,
    "albedo": 1.0 + 1e-3,
    "furnace_render": 0.01,
    "weak_furnace": 1e-3,  # Heitz 2014: ∫ G1·D·(v·m)/cosθv = 1
}

# --- constants ------------------------------------------------------------------------------

#: f·cosθ below this (1/sr) is too small for a relative comparison to mean anything in float32.
F_COS_FLOOR = 1e-6
#: A value is compared at 1e-5 only where float32 rounding alone is estimated below this (a tenth of the bound).
FLOAT32_WELL_CONDITIONED = 1e-6
#: Relative input nudge that moves any float32 by one or two ulps (2⁻²³; 2⁻²⁴ often rounds back).
FLOAT32_NUDGE = 2.0 ** -23
#: Random perturbation draws per point for that estimate.
CONDITION_DRAWS = 4
#: Share of the random pairs drawn within ~0.6° of the horizon, where cosines are tiny.
GRAZING_SHARE = 0.25
#: cosθ of the grazing pairs is drawn from [0, GRAZING_COS_MAX] (θ from 89.4° to 90°).
GRAZING_COS_MAX = 1e-2
#: Largest view angle of the albedo sweep (the issue's "up to 89.9°").
ALBEDO_THETA_MAX_DEG = 89.9
#: A sample weight is compared where its pdf exceeds this, so that f·cosθ/pdf is finite and meaningful.
PDF_FLOOR = 1e-6
#: Below this sin θ the lobe axis is taken as the normal (the frame about it is then arbitrary).
POLE_EPS = 1e-12


@dataclass(frozen=True)
class Size:
    """How much work each measurement does: :data:`QUICK` for ``brdfkit validate``, :data:`FULL` for tests."""

    pairs: int  # random direction pairs (plugin vs formula, reciprocity)
    chi2_samples: int  # samples drawn by the χ² test
    chi2_res: int  # χ² histogram rows (columns: twice as many)
    chi2_ires: int  # trapezoid sub-intervals per χ² cell and side (more resolves a lobe cut by the horizon)
    weight_samples: int  # sampled directions for the weight check
    quad_theta: int  # Gauss–Legendre nodes per θ panel of the hemisphere quadrature
    quad_phi: int  # Gauss–Legendre nodes per ring of the hemisphere quadrature
    reject_grid: int  # side of the jittered grid on [0,1)² used to measure P(rejected)
    albedo_views: int  # view angles of the albedo sweep
    furnace_res: int  # furnace image side in pixels
    furnace_spp: int  # furnace samples per pixel


QUICK = Size(pairs=10_000, chi2_samples=200_000, chi2_res=101, chi2_ires=6, weight_samples=20_000, quad_theta=16,
             quad_phi=128, reject_grid=256, albedo_views=6, furnace_res=32, furnace_spp=4096)
FULL = Size(pairs=40_000, chi2_samples=1_000_000, chi2_res=201, chi2_ires=10, weight_samples=50_000, quad_theta=16,
            quad_phi=160, reject_grid=512, albedo_views=9, furnace_res=64, furnace_spp=4096)


# --- direction helpers ------------------------------------------------------------------------

def direction(theta: float, phi: float = 0.0) -> np.ndarray:
    """The unit vector at polar angle ``theta`` and azimuth ``phi`` (radians) about +z."""
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def random_upper_directions(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` directions on the upper hemisphere: uniform in solid angle, a share of them grazing."""
    n_graze = int(n * GRAZING_SHARE)
    cos_t = np.concatenate([rng.random(n - n_graze), rng.random(n_graze) * GRAZING_COS_MAX])
    phi = rng.random(n) * 2.0 * math.pi
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)


def _random_pairs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    l, v = random_upper_directions(n, rng), random_upper_directions(n, rng)
    return l, v[rng.permutation(n)]  # grazing l meets non-grazing v and the other way round


# --- deterministic quadrature over the upper hemisphere -------------------------------------

def hemisphere_quadrature(v: np.ndarray, *, n_theta: int = 24, n_phi: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``l`` (N, 3) and weights (N,) integrating over the upper hemisphere in solid angle.

    The polar coordinates are taken about the mirror direction of ``v``, where glossy lobes
    peak: θ′ is split into geometric panels (finer toward the axis, down to π·2⁻¹⁶ rad) with
    Gauss–Legendre nodes in each, and each ring of constant θ′ is integrated in φ′ over exactly
    its part above the horizon (computed in closed form), so the cut at the horizon never falls
    inside a quadrature cell.  Smooth integrands converge fast; a lobe of angular width w is
    resolved while n_phi ≫ 2π·(offset from the axis)/w.
    """
    v = np.asarray(v, dtype=np.float64)
    c = np.array([-v[0], -v[1], v[2]]) / np.linalg.norm(v)
    theta_c = math.acos(min(max(c[2], -1.0), 1.0))
    sin_c = math.sin(theta_c)
    if sin_c < POLE_EPS:
        e1 = np.array([1.0, 0.0, 0.0])
    else:
        e1 = np.array([0.0, 0.0, 1.0]) - c[2] * c
        e1 /= np.linalg.norm(e1)
    e2 = np.cross(c, e1)  # horizontal: e2·z = 0, so l·z = cosθ′ c_z + sinθ′ cosφ′ e1_z
    top = math.pi / 2 + theta_c  # rings beyond this lie wholly below the horizon
    breaks = {0.0, top, math.pi / 2 - theta_c} | {math.pi * 2.0 ** -k for k in range(1, 17)}
    breaks = np.array(sorted(b for b in breaks if 0.0 <= b <= top))
    gx, gw = np.polynomial.legendre.leggauss(n_theta)
    th, wth = [], []
    for a, b in zip(breaks[:-1], breaks[1:]):
        th.append(0.5 * (b - a) * gx + 0.5 * (a + b))
        wth.append(0.5 * (b - a) * gw)
    th, wth = np.concatenate(th), np.concatenate(wth)
    # φ′ half-range of each ring above the horizon: cosθ′ cosθc + sinθ′ sinθc cosφ′ > 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_phi_max = np.where(th + theta_c <= math.pi / 2, -1.0,
                               -np.cos(th) * c[2] / (np.sin(th) * max(sin_c, POLE_EPS)))
    phi_max = np.arccos(np.clip(cos_phi_max, -1.0, 1.0))
    px, pw = np.polynomial.legendre.leggauss(n_phi)
    phi = phi_max[:, None] * px[None, :]
    w = (wth * np.sin(th) * phi_max)[:, None] * pw[None, :]
    st, ct = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    l = ct * c + st * (np.cos(phi)[..., None] * e1 + np.sin(phi)[..., None] * e2)
    l = l.reshape(-1, 3)
    w = w.reshape(-1)
    keep = (w > 0) & (l[:, 2] > 0)
    return l[keep], w[keep]


# --- plugin vs formula ----------------------------------------------------------------------

class _Float32Ops(NumpyOps):
    """The numpy namespace computing in float32, to emulate the rounding of the plugin's float32 kernels."""

    name = "numpy-float32"

    @staticmethod
    def rgb(s):
        return np.asarray(s, dtype=np.float32)[..., None]

    @staticmethod
    def color(c):
        return np.asarray(c, dtype=np.float32)

    @staticmethod
    def full_like(x, value):
        return np.full(np.shape(x), value, dtype=np.float32)

    @staticmethod
    def powr(base, exponent: float):
        # Dr.Jit's own float32 power (exp2/log2 based): its error reaches ~1e-4 relative at
        # exponent 1000 even for exact inputs, far above numpy's correctly rounded float32
        # power, and it is float32 arithmetic, not a conversion error, so it counts as rounding.
        from .ops import drjit_ops

        ops = drjit_ops()
        b = np.maximum(np.asarray(base, dtype=np.float32), np.float32(0.0))
        out = np.array(ops.powr(ops.mi.Float(b.reshape(-1)), exponent), dtype=np.float32)
        return out.reshape(b.shape)


F32 = _Float32Ops()


def load_plugin(model: BRDF):
    """The model as an instantiated Mitsuba BSDF object (through :func:`to_mitsuba`)."""
    from .mitsuba_plugin import to_mitsuba

    from brdfkit.backend import mitsuba

    mi = mitsuba()
    return mi.load_dict(to_mitsuba(model))


def _mi_vec(mi, a: np.ndarray):
    a = np.asarray(a, dtype=np.float32)
    return mi.Vector3f(mi.Float(a[:, 0]), mi.Float(a[:, 1]), mi.Float(a[:, 2]))


def _np(x) -> np.ndarray:
    """A Dr.Jit Vector3f / Color3f as (N, 3) float64, a Float as (N,)."""
    a = np.array(x, dtype=np.float64)
    return a.T if a.ndim == 2 else a


def _interaction(mi, dr, v: np.ndarray):
    si = dr.zeros(mi.SurfaceInteraction3f, len(v))
    si.wi = _mi_vec(mi, v)
    return si


@dataclass(frozen=True)
class PluginAgreement:
    """How far the plugin is from the formula, with float32 rounding separated out.

    ``conversion_rel``: plugin (through Mitsuba's interface) against the *same kernel* called
    directly with Dr.Jit float32 arrays on the same inputs — everything but the conversion
    (wi/wo, the cosine, the spec round trip) cancels, at every significant value.
    ``eval_rel`` / ``pdf_rel``: plugin against the float64 formula on the float32-rounded
    inputs, at the values where float32 arithmetic is estimated accurate to
    :data:`FLOAT32_WELL_CONDITIONED` (see :func:`plugin_vs_formula`).
    """

    conversion_rel: float
    eval_rel: float  # f·cosθ (Mitsuba's eval), over the well-conditioned values
    pdf_rel: float  # pdf, over the well-conditioned values
    compared: int  # (pair, channel) values compared with float64
    ill_conditioned: int  # significant values set apart: float32 rounding alone may exceed FLOAT32_WELL_CONDITIONED
    float32_max_rel: float  # over those: the largest deviation of the float32 kernel from float64 (reported)

    @property
    def value(self) -> float:
        return max(self.conversion_rel, self.eval_rel, self.pdf_rel)


def _pairs_for(model: BRDF, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Half random pairs (a share grazing), half with l drawn from the model's own sampler (inside its lobes)."""
    l, v = _random_pairs(n, seed)
    rng = np.random.default_rng(seed + 1)
    half = n // 2
    s = model.sample(v=v[:half], u=rng.random((half, 2)))
    ok = s.pdf > 0
    l[:half][ok] = s.l[ok]
    return l, v


def _float32_error_estimate(kernel, l: np.ndarray, v: np.ndarray, ref: np.ndarray, seed: int) -> np.ndarray:
    """The rounding error float32 arithmetic alone must be allowed at each point (relative).

    ``kernel(ops, l, v)`` is evaluated with :data:`F32` (numpy in float32, so every
    intermediate is rounded as in a float32 kernel) on inputs nudged by one or two float32 ulps
    in random directions; the largest deviation from the float64 value ``ref`` over
    :data:`CONDITION_DRAWS` draws estimates the error float32 cannot avoid there, including
    quantities near 1 (a cosine) that float32 resolves only to 2⁻²⁴ absolute.
    """
    rng = np.random.default_rng(seed + 2)
    worst = np.zeros(ref.shape)
    for _ in range(CONDITION_DRAWS):
        pl = (l * (1.0 + FLOAT32_NUDGE * rng.choice([-1.0, 1.0], size=l.shape))).astype(np.float32)
        pv = (v * (1.0 + FLOAT32_NUDGE * rng.choice([-1.0, 1.0], size=v.shape))).astype(np.float32)
        with np.errstate(all="ignore"):
            got = np.asarray(kernel(F32, pl, pv), dtype=np.float64)
            worst = np.maximum(worst, np.abs(np.broadcast_to(got, ref.shape) - ref)
                               / np.maximum(np.abs(ref), 1e-300))
    return np.where(np.isfinite(worst), worst, np.inf)


def plugin_vs_formula(model: BRDF, *, size: Size = QUICK, seed: int = 0, plugin=None) -> PluginAgreement:
    """Evaluate ``model`` through Mitsuba (eval and pdf) and through numpy at the same float32 inputs.

    Float32 is separated from the conversion in three steps: (1) the float64 formula sees the
    float32-rounded inputs Mitsuba sees; (2) a value is compared with float64 only where the
    float32 error is estimated below :data:`FLOAT32_WELL_CONDITIONED` — the estimate is the
    larger of the same kernel's deviation when called directly with Dr.Jit float32 arrays and
    :func:`_float32_error_estimate`; (3) the conversion itself is measured everywhere against
    that direct Dr.Jit call.  Values below :data:`F_COS_FLOOR` are compared in absolute terms.
    """
    from brdfkit.backend import mitsuba

    from .ops import drjit_ops

    mi = mitsuba()
    import drjit as dr

    D = drjit_ops()
    bsdf = plugin if plugin is not None else load_plugin(model)
    l64, v64 = _pairs_for(model, size.pairs, seed)
    l32, v32 = l64.astype(np.float32), v64.astype(np.float32)
    l, v = l32.astype(np.float64), v32.astype(np.float64)  # the inputs Mitsuba really sees
    si, ctx = _interaction(mi, dr, v32), mi.BSDFContext()
    wo, wi = _mi_vec(mi, l32), _mi_vec(mi, v32)
    got_f = _np(bsdf.eval(ctx, si, wo))
    got_p = _np(bsdf.pdf(ctx, si, wo))
    dir_f = np.broadcast_to(_np(model._eval(D, wo, wi) * dr.maximum(wo.z, 0.0)), got_f.shape)
    dir_p = np.broadcast_to(_np(model._pdf(D, wo, wi)), got_p.shape)

    ref_f = model.eval(l=l, v=v) * np.maximum(l[:, 2:3], 0.0)
    ref_p = model.pdf(l=l, v=v)

    def rel(a, b):
        with np.errstate(all="ignore"):
            return np.abs(a - b) / np.maximum(np.abs(b), 1e-300)

    est_f = np.maximum(rel(dir_f, ref_f), _float32_error_estimate(
        lambda ops, a, b: model._eval(ops, a, b) * ops.maximum(a[:, 2:3], 0.0), l, v, ref_f, seed))
    est_p = np.maximum(rel(dir_p, ref_p), _float32_error_estimate(model._pdf, l, v, ref_p, seed))

    sig_f, sig_p = ref_f > F_COS_FLOOR, ref_p > F_COS_FLOOR
    use_f, use_p = sig_f & (est_f <= FLOAT32_WELL_CONDITIONED), sig_p & (est_p <= FLOAT32_WELL_CONDITIONED)
    ill_f, ill_p = sig_f & ~use_f, sig_p & ~use_p
    finite = np.all(np.isfinite(got_f)) and np.all(np.isfinite(got_p))
    # Where the value is negligible the plugin's must be negligible too (absolute check).
    tiny_ok = np.all(np.abs(got_f[~sig_f]) <= 10 * F_COS_FLOOR)
    if not (finite and tiny_ok):
        return PluginAgreement(math.inf, math.inf, math.inf, 0, 0, math.inf)
    conv = max(float(np.max(rel(got_f, dir_f)[sig_f], initial=0.0)),
               float(np.max(rel(got_p, dir_p)[sig_p], initial=0.0)))
    e_f = float(np.max(rel(got_f, ref_f)[use_f], initial=0.0))
    e_p = float(np.max(rel(got_p, ref_p)[use_p], initial=0.0))
    f32 = max(float(np.max(rel(dir_f, ref_f)[ill_f], initial=0.0)),
              float(np.max(rel(dir_p, ref_p)[ill_p], initial=0.0)))
    return PluginAgreement(conversion_rel=conv, eval_rel=e_f, pdf_rel=e_p, compared=int(use_f.sum() + use_p.sum()),
                           ill_conditioned=int(ill_f.sum() + ill_p.sum()), float32_max_rel=f32)


# --- sampling -------------------------------------------------------------------------------

#: Power k of the χ² domain's polar warp (1 − cosθ′)/2 = t^k: k > 1 gives the cells near the lobe
#: axis a smaller solid angle, so a sharp lobe (exponent 1000, alpha 0.02) spans many cells.
CHI2_WARP_POWER = 4.0


class LobeDomain:
    """A :mod:`mitsuba.chi2` domain: the sphere in polar coordinates about a lobe axis, warped.

    Parameter point (x, y) ∈ [−π, π] × [−1, 1]: φ′ = x about ``axis`` and t = (y + 1)/2 with
    (1 − cosθ′)/2 = t^k.  Unlike :class:`mitsuba.chi2.SphericalDomain` this map is not area
    preserving — dω = k t^(k−1) dx dy — so the pdf handed to the test must be multiplied by
    :meth:`jacobian` (see :func:`chi2_test`).
    """

    def __init__(self, axis: np.ndarray, power: float = CHI2_WARP_POWER):
        from brdfkit.backend import mitsuba

        self.mi = mitsuba()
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

    The adapter works like :func:`mitsuba.chi2.BSDFAdapter`, for our plugin: samples whose pdf
    is 0 (below the horizon, rejected) get weight 0, so the histogram and the tabulated pdf both
    integrate to 1 − P(rejected).  The domain is a :class:`LobeDomain` about the mirror
    direction of v.  ``test.p_value`` is the p-value; ``test.messages`` says why.
    """
    from brdfkit.backend import mitsuba

    mi = mitsuba()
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
        n = dr.width(u)
        bs, _ = bsdf.sample(ctx, make_si(n), dr.zeros(mi.Float, n), mi.Vector2f(u.x, u.y))
        return bs.wo, dr.select(bs.pdf > 0, 1.0, 0.0)

    def pdf_func(wo):
        return bsdf.pdf(ctx, make_si(dr.width(wo)), wo) * domain.jacobian(wo)

    test = chi2.ChiSquareTest(domain=domain, sample_func=sample_func, pdf_func=pdf_func,
                              sample_dim=2, sample_count=size.chi2_samples, res=size.chi2_res,
                              ires=size.chi2_ires, seed=seed)
    test.run(significance_level=TOLERANCES["chi2_pvalue"], quiet=True)
    return test


def chi2_pvalue(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0, plugin=None) -> float:
    """The χ² test's p-value (0 where the test refused to run, e.g. samples where the pdf is 0)."""
    test = chi2_test(model, theta_v=theta_v, size=size, seed=seed, plugin=plugin)
    return 0.0 if test.fail or test.p_value is None or not math.isfinite(test.p_value) else float(test.p_value)


def weight_error(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0, plugin=None) -> float:
    """Max relative |weight − f·cosθ/pdf| over sampled directions, plugin (float32) and numpy (float64).

    The weight comes from ``sample``; f and pdf from separate ``eval`` and ``pdf`` calls at the
    sampled direction — the three entry points a path tracer uses must agree.
    """
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    rng = np.random.default_rng(seed)
    n = size.weight_samples
    u = rng.random((n, 2))
    v = np.broadcast_to(direction(theta_v), (n, 3))

    s = model.sample(v=v, u=u)
    ok = s.pdf > PDF_FLOOR
    with np.errstate(all="ignore"):
        expect = model.eval(l=s.l, v=v) * s.l[:, 2:3] / model.pdf(l=s.l, v=v)[:, None]
    err_np = _max_rel(s.weight[ok], expect[ok])

    bsdf = plugin if plugin is not None else load_plugin(model)
    ctx, si = mi.BSDFContext(), _interaction(mi, dr, v)
    u32 = u.astype(np.float32)
    bs, w = bsdf.sample(ctx, si, dr.zeros(mi.Float, n), mi.Vector2f(mi.Float(u32[:, 0]), mi.Float(u32[:, 1])))
    f_cos = _np(bsdf.eval(ctx, si, bs.wo))
    pdf = _np(bsdf.pdf(ctx, si, bs.wo))
    w = _np(w)
    ok32 = pdf > PDF_FLOOR
    with np.errstate(all="ignore"):
        err_mi = _max_rel(w[ok32], f_cos[ok32] / pdf[ok32, None])
    return max(err_np, err_mi)


def _max_rel(got: np.ndarray, want: np.ndarray) -> float:
    if got.size == 0:
        return 0.0
    if not (np.all(np.isfinite(got)) and np.all(np.isfinite(want))):
        return math.inf
    scale = np.maximum(np.abs(want), np.max(np.abs(want), axis=0, initial=0.0) * 1e-12 + 1e-300)
    return float(np.max(np.abs(got - want) / scale))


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
    """The share of the unit square that the sampler maps to a rejected sample (pdf 0), jittered grid."""
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(grid), np.arange(grid), indexing="ij")
    u = (np.stack([i, j], axis=-1).reshape(-1, 2) + rng.random((grid * grid, 2))) / grid
    v = direction(theta_v)
    rejected = 0
    for chunk in np.array_split(u, max(1, len(u) // 262_144)):
        rejected += int(np.sum(model.sample(v=v, u=chunk).pdf <= 0))
    return rejected / len(u)


def pdf_integral(model: BRDF, *, theta_v: float, size: Size = QUICK, seed: int = 0) -> PdfIntegral:
    """∫pdf dω over the upper hemisphere (quadrature) and P(rejected) (jittered grid)."""
    v = direction(theta_v)
    l, w = hemisphere_quadrature(v, n_theta=size.quad_theta, n_phi=size.quad_phi)
    integral = float(np.sum(w * model.pdf(l=l, v=np.broadcast_to(v, l.shape))))
    return PdfIntegral(integral=integral, rejected=rejected_fraction(model, theta_v=theta_v,
                                                                     grid=size.reject_grid, seed=seed))


# --- physical plausibility ------------------------------------------------------------------

def reciprocity_error(model: BRDF, *, size: Size = QUICK, seed: int = 0) -> float:
    """Max over random pairs of |f(l, v) − f(v, l)| / max(f(l, v), f(v, l)) (float64, per channel)."""
    l, v = _random_pairs(size.pairs, seed)
    a, b = model.eval(l=l, v=v), model.eval(l=v, v=l)
    big = np.maximum(np.abs(a), np.abs(b))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return math.inf
    nz = big > 0
    return float(np.max(np.abs(a - b)[nz] / big[nz], initial=0.0))


def directional_albedo(model: BRDF, *, theta_v: float, size: Size = QUICK) -> np.ndarray:
    """∫ f(l, v) cosθl dω over the upper hemisphere (RGB), by :func:`hemisphere_quadrature`."""
    v = direction(theta_v)
    l, w = hemisphere_quadrature(v, n_theta=size.quad_theta, n_phi=size.quad_phi)
    f = model.eval(l=l, v=np.broadcast_to(v, l.shape))
    return np.sum(f * (w * l[:, 2])[:, None], axis=0)


def albedo_views(size: Size = QUICK) -> np.ndarray:
    """The view angles (radians) of the albedo sweep: 0 to 89.9°, denser toward grazing."""
    t = np.linspace(0.0, 1.0, size.albedo_views)
    return np.radians(ALBEDO_THETA_MAX_DEG * np.sqrt(t))


def max_albedo(model: BRDF, *, size: Size = QUICK) -> tuple[float, float]:
    """(max albedo over views and channels, the view angle in degrees where it occurs)."""
    best, where = -math.inf, 0.0
    for th in albedo_views(size):
        a = float(np.max(directional_albedo(model, theta_v=float(th), size=size)))
        if a > best:
            best, where = a, math.degrees(th)
    return best, where


# --- white furnace render -------------------------------------------------------------------

#: Camera distance from the unit sphere's centre and horizontal field of view of the furnace render.
FURNACE_DISTANCE, FURNACE_FOV_DEG = 3.5, 40.0
#: Depth of the furnace paths: a convex sphere needs two bounces; more only costs time.
FURNACE_MAX_DEPTH = 6


def furnace_scene_dict(model: BRDF, *, res: int) -> dict:
    """A unit sphere of ``model`` inside a ``constant`` environment of radiance 1, seen by a pinhole camera."""
    from .mitsuba_plugin import to_mitsuba

    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": FURNACE_MAX_DEPTH, "rr_depth": FURNACE_MAX_DEPTH + 1},
        "sensor": {
            "type": "perspective", "fov": FURNACE_FOV_DEG,
            "to_world": _look_at(FURNACE_DISTANCE),
            "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent"},
        },
        "sphere": {"type": "sphere", "radius": 1.0, "bsdf": to_mitsuba(model)},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
    }


def _look_at(distance: float):
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    return mi.ScalarTransform4f().look_at(origin=[0, 0, distance], target=[0, 0, 0], up=[0, 1, 0])


def furnace_mask(res: int) -> np.ndarray:
    """Pixels whose whole footprint lies inside the sphere's silhouette (all four corners and the centre)."""
    half = math.tan(math.radians(FURNACE_FOV_DEG) / 2)
    limit = math.asin(1.0 / FURNACE_DISTANCE)
    edges = np.linspace(-half, half, res + 1)
    ok = np.ones((res, res), dtype=bool)
    for dy in (0, 1):
        for dx in (0, 1):
            x, y = np.meshgrid(edges[dx:res + dx], edges[dy:res + dy])
            ok &= np.arctan(np.hypot(x, y)) < limit
    return ok


@dataclass(frozen=True)
class FurnaceResult:
    """Furnace render deviations from the background (radiance 1) over the sphere's pixels."""

    mean_abs: float  # mean |pixel − 1| (per channel): the check; includes Monte Carlo noise
    mean_signed: float  # mean (pixel − 1): the bias alone (energy lost < 0, gained > 0)
    pixels: int

    @property
    def value(self) -> float:
        return self.mean_abs


#: View cosines at which the directional albedo is tabulated for the furnace prediction.
FURNACE_PREDICTION_MUS = 40


def furnace_predicted_bias(model: BRDF, *, size: Size = QUICK) -> float:
    """The furnace's mean (pixel − 1) predicted from the model's own directional albedo (no rendering).

    Each fully covered pixel sees the sphere at a view cosine μ (from its centre ray), and its
    expected value is the albedo E(μ) (quadrature, interpolated in μ).  A render that matches
    this shows that the path tracer and the plugin's sampling lose exactly what the formula loses.
    """
    res = size.furnace_res
    half = math.tan(math.radians(FURNACE_FOV_DEG) / 2)
    c = ((np.arange(res) + 0.5) / res * 2 - 1) * half
    x, y = np.meshgrid(c, -c)
    d = np.stack([x, y, -np.ones_like(x)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array([0.0, 0.0, FURNACE_DISTANCE])
    b = d @ o
    t = -b - np.sqrt(np.maximum(b * b - (FURNACE_DISTANCE ** 2 - 1.0), 0.0))
    hit = o + t[..., None] * d
    mu = np.clip(-np.sum(d * hit, axis=-1), 0.0, 1.0)[furnace_mask(res)]
    mus = np.linspace(max(mu.min(), 1e-3), 1.0, FURNACE_PREDICTION_MUS)
    alb = np.array([directional_albedo(model, theta_v=math.acos(m), size=size) for m in mus])
    return float(np.mean([np.interp(mu, mus, alb[:, ch]).mean() for ch in range(3)]) - 1.0)


def furnace_render(model: BRDF, *, size: Size = QUICK, seed: int = 0) -> FurnaceResult:
    """Path trace the furnace scene with the plugin; compare the sphere's fully covered pixels with 1."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    scene = mi.load_dict(furnace_scene_dict(model, res=size.furnace_res))
    img = np.array(mi.render(scene, spp=size.furnace_spp, seed=seed), dtype=np.float64)[..., :3]
    px = img[furnace_mask(size.furnace_res)]
    return FurnaceResult(mean_abs=float(np.mean(np.abs(px - 1.0))), mean_signed=float(np.mean(px - 1.0)),
                         pixels=int(len(px)))


def spec_label(model: BRDF) -> str:
    """A compact one-line description of a model's parameters."""
    return json.dumps(model.to_spec(), sort_keys=True)


# --- agreement with Mitsuba's built-ins, and the weak white furnace --------------------------------

#: Where f (1/sr) exceeds this, the relative error counts (as the issue states the bound).
BUILTIN_F_MIN = 1e-6
#: At alpha ≤ this, Mitsuba's float32 loses digits in D's steep peak: the bound is 1e-3, not 1e-4.
BUILTIN_STEEP_ALPHA = 0.01


def mitsuba_builtin(model: BRDF) -> dict | None:
    """The ``mi.load_dict`` entry of Mitsuba's C++ BSDF that computes the same f, or None.

    Lambert ↔ ``diffuse``; a conductor microfacet with separable masking and no ``kd`` ↔
    ``roughconductor`` (Beckmann only with ``smith="walter-rational"``, the G1 Mitsuba uses).
    """
    from .fresnel import Conductor
    from .lambert import Lambert
    from .microfacet import Microfacet

    if isinstance(model, Lambert):
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(model.albedo)}}
    if isinstance(model, Microfacet):
        p = model.params()
        beckmann_ok = p["distribution"] != "beckmann" or p.get("smith") == "walter-rational"
        if (isinstance(model.fresnel, Conductor) and p["masking"] == "separable" and not any(p["kd"])
                and beckmann_ok):
            f = model.fresnel.params()
            return {"type": "roughconductor", "distribution": p["distribution"], "alpha": p["alpha"],
                    "eta": {"type": "rgb", "value": list(f["eta"])}, "k": {"type": "rgb", "value": list(f["k"])}}
    return None


def builtin_tolerance(model: BRDF) -> float:
    alpha = getattr(model, "params", lambda: {})().get("alpha")
    return 1e-3 if alpha is not None and alpha <= BUILTIN_STEEP_ALPHA else 1e-4


def agreement_pairs(model: BRDF, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(l, v), float32-rounded so both sides see the same inputs: a third uniform, a third grazing
    (cosθ of l, v or both log-uniform in [1e-4, 0.1]), a third from the model's own sampler (so a
    narrow lobe is well covered)."""
    rng = np.random.default_rng(seed)

    def upper(m):
        d = rng.normal(size=(m, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        d[:, 2] = np.abs(d[:, 2])
        return d

    def with_cos(cos):
        phi, s = rng.random(cos.shape) * 2 * math.pi, np.sqrt(1 - cos * cos)
        return np.stack([s * np.cos(phi), s * np.sin(phi), cos], -1)

    k = n // 3
    graze = lambda m: 10 ** rng.uniform(-4, -1, m)  # noqa: E731
    which = rng.integers(0, 3, k)  # 0: l grazing, 1: v grazing, 2: both
    l_g = np.where((which != 1)[:, None], with_cos(graze(k)), upper(k))
    v_g = np.where((which != 0)[:, None], with_cos(graze(k)), upper(k))
    m = n - 2 * k
    v_s = np.concatenate([upper(m // 2), with_cos(graze(m - m // 2))])
    l_s = model.sample(v=v_s, u=rng.random((m, 2))).l
    l, v = np.concatenate([upper(k), l_g, l_s]), np.concatenate([upper(k), v_g, v_s])
    return l.astype(np.float32).astype(np.float64), v.astype(np.float32).astype(np.float64)


def mitsuba_eval_pdf(bsdf, l: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A loaded Mitsuba BSDF's ``eval`` (f·cosθ_l, RGB) and ``pdf`` at our (l, v) pairs."""
    from brdfkit.backend import mitsuba

    mi = mitsuba()
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(np.ascontiguousarray(v.T))  # Mitsuba's wi is our v (toward the viewer)
    wo = mi.Vector3f(np.ascontiguousarray(l.T))
    ctx = mi.BSDFContext()
    return (np.array(bsdf.eval(ctx, si, wo)).T.astype(np.float64),
            np.array(bsdf.pdf(ctx, si, wo)).astype(np.float64))


@dataclass
class BuiltinAgreement:
    eval_rel: float  # max |mitsuba / numpy − 1| of f·cosθ where f > BUILTIN_F_MIN
    pdf_rel: float
    compared: int  # pairs with some channel compared
    grazing: int  # of those, pairs with min(cosθ_l, cosθ_v) < 1e-2

    @property
    def value(self) -> float:
        return max(self.eval_rel, self.pdf_rel)


def builtin_agreement(model: BRDF, *, size: Size = QUICK, seed: int = 0) -> BuiltinAgreement:
    """Our numpy f (× cosθ) and pdf against Mitsuba's own C++ BSDF (:func:`mitsuba_builtin`)."""
    entry = mitsuba_builtin(model)
    if entry is None:
        raise ValueError(f"{model!r}: no Mitsuba built-in computes this model")
    from brdfkit.backend import mitsuba

    l, v = agreement_pairs(model, size.pairs, seed)  # ≥ 10⁴ at every size, as the issue asks
    ref, ref_pdf = mitsuba_eval_pdf(mitsuba().load_dict(entry), l, v)
    f = model.eval(l=l, v=v)
    cmp = f > BUILTIN_F_MIN
    pdf = model.pdf(l=l, v=v)
    cmp_pdf = pdf > BUILTIN_F_MIN
    rel = _max_rel(ref[cmp], (f * l[:, 2:3])[cmp]) if cmp.any() else 0.0
    rel_pdf = _max_rel(ref_pdf[cmp_pdf], pdf[cmp_pdf]) if cmp_pdf.any() else 0.0
    any_cmp = cmp.any(axis=-1)
    grazing = int((any_cmp & (np.minimum(l[:, 2], v[:, 2]) < 1e-2)).sum())
    return BuiltinAgreement(rel, rel_pdf, int(any_cmp.sum()), grazing)


#: θv (degrees) and alphas of the weak white furnace check (the issue: alpha ∈ [0.01, 1], θv ≤ 89°).
FURNACE_THETAS_DEG = (0.0, 30.0, 60.0, 80.0, 85.0, 89.0)
FURNACE_ALPHAS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


def _gauss(a: float, b: float, n: int):
    """Gauss–Legendre nodes and weights on [a, b]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


def visible_normal_integral(dist, theta_v: float, integrand=None, n_theta: int = 64, n_phi: int = 16) -> float:
    """∫ G1(v, m) max(0, v·m) D(m) dm / cosθv over the hemisphere of m, by Gauss–Legendre quadrature.

    θm = atan(α tan(πt/2)) puts the nodes where D lives (t ∈ [0, 1]); the t range is split where
    v·m = 0 first cuts the φ circle (θm = 90° − θv), and past it t = t* + (1 − t*)s² removes the
    square-root onset of the cut; in φ the integrand is smooth on [0, φ0] (v·m > 0) and even in φ.
    ``integrand(v, m)`` replaces the default.
    """
    a = dist.alpha_eff
    v = direction(theta_v)
    if integrand is None:
        def integrand(v, m):
            return dist.G1(NP, v, m) * np.maximum(m @ v, 0.0) * dist.D(NP, m) / v[2]
    t_star = 1.0 if theta_v == 0 else (2 / math.pi) * math.atan(math.tan(math.pi / 2 - theta_v) / a)
    pieces = []
    if t_star > 0:
        pieces.append(_gauss(0.0, t_star, n_theta))
    if t_star < 1:
        s, ws = _gauss(0.0, 1.0, n_theta)
        pieces.append((t_star + (1 - t_star) * s * s, ws * 2 * (1 - t_star) * s))
    xp, wp = np.polynomial.legendre.leggauss(n_phi)
    total = 0.0
    for t, wt in pieces:
        sn, cs = np.sin(0.5 * np.pi * t), np.cos(0.5 * np.pi * t)
        th = np.arctan2(a * sn, cs)
        dth = 0.5 * np.pi * a / (cs * cs + a * a * sn * sn)
        A, B = math.sin(theta_v) * np.sin(th), math.cos(theta_v) * np.cos(th)
        phi0 = np.where(A > B, np.arccos(np.clip(-B / np.where(A > 0, A, 1.0), -1, 1)), np.pi)
        phi = phi0[:, None] * (xp[None, :] + 1) / 2
        wphi = phi0[:, None] / 2 * wp[None, :]
        st_, ct = np.sin(th)[:, None], np.cos(th)[:, None]
        m = np.stack([st_ * np.cos(phi), st_ * np.sin(phi), ct * np.ones_like(phi)], axis=-1)
        with np.errstate(all="ignore"):
            g = integrand(v, m)
        total += float(np.sum(2.0 * g * st_ * wphi * (dth * wt)[:, None]))
    return total


def weak_furnace_error(distribution_cls, *, smith: str | None = None) -> float:
    """max |∫ G1(v, m) max(0, v·m) D(m) dm / cosθv − 1| over :data:`FURNACE_ALPHAS` × :data:`FURNACE_THETAS_DEG`
    (Heitz 2014's weak white furnace, by deterministic quadrature)."""
    worst = 0.0
    for a in FURNACE_ALPHAS:
        dist = distribution_cls(a) if smith is None else distribution_cls(a, smith=smith)
        for t in FURNACE_THETAS_DEG:
            worst = max(worst, abs(visible_normal_integral(dist, math.radians(t)) - 1.0))
    return worst
