"""Checks shared by the Phong and Blinn-Phong tests: quadrature, Dr.Jit round trips, chi², conditioning.

Not a test module (leading underscore): ``test_phong.py`` and ``test_blinn_phong.py`` call
these with their own model.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

#: float32 unit round-off: the Dr.Jit path computes in single precision.
EPS32 = 2.0**-24
#: A few float32 ulps of a unit cosine: the absolute error of a dot product of unit float32 vectors.
COS_ERR32 = 4.0 * EPS32
#: First-order relative error budget below which f counts as well conditioned in float32
#: (10x under the 1e-4 agreement the issue asks for).
WELL_CONDITIONED = 1e-5


def direction(theta: float, phi: float = 0.0) -> np.ndarray:
    """Unit vector at polar angle ``theta`` and azimuth ``phi`` (radians) about +z."""
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def random_upper(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` uniform directions on the upper hemisphere, rounded to float32 (so both paths see the same inputs)."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d[:, 2] = np.abs(d[:, 2])
    return d.astype(np.float32).astype(np.float64)


def albedo_at_normal_incidence(model, channel: int = 0) -> float:
    """∫ f·cosθ_l dω at v = n by adaptive 1-D quadrature of ``model.eval`` (f is isotropic about n there)."""
    v = np.array([0.0, 0.0, 1.0])

    def integrand(theta: float) -> float:
        return float(model.eval(l=direction(theta), v=v)[channel]) * math.cos(theta) * math.sin(theta)

    # Put breakpoints where a narrow lobe (width ~ 1/sqrt(n)) lives so quad cannot step over it.
    width = 1.0 / math.sqrt(model.exponent + 1.0)
    pts = sorted({min(k * width, math.pi / 2 * 0.999) for k in (0.25, 0.5, 1, 2, 4, 8)})
    val, err = integrate.quad(integrand, 0.0, math.pi / 2, points=pts, limit=400, epsabs=1e-13, epsrel=1e-11)
    return 2.0 * math.pi * val


def albedo_grid(model, theta_v: float, m: int = 600, channel: int = 0) -> float:
    """∫ f·cosθ_l dω for a view at ``theta_v`` by a midpoint rule on (cosθ_l, φ); for smooth lobes (n ≲ 100)."""
    mu = (np.arange(m) + 0.5) / m
    phi = (np.arange(2 * m) + 0.5) / (2 * m) * 2.0 * math.pi
    MU, PHI = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1.0 - MU * MU)
    l = np.stack([s * np.cos(PHI), s * np.sin(PHI), MU], axis=-1)
    f = model.eval(l=l, v=direction(theta_v))[..., channel]
    return float((f * MU).mean() * 2.0 * math.pi)


def pdf_integral_grid(model, v: np.ndarray, m: int = 1500) -> float:
    """∫_{upper hemisphere} pdf dω by a midpoint rule on (cosθ_l, φ), in row blocks to bound memory."""
    mu = (np.arange(m) + 0.5) / m
    phi = (np.arange(2 * m) + 0.5) / (2 * m) * 2.0 * math.pi
    total = 0.0
    for i in range(0, m, 150):
        MU, PHI = np.meshgrid(mu[i:i + 150], phi, indexing="ij")
        s = np.sqrt(1.0 - MU * MU)
        total += float(model.pdf(l=np.stack([s * np.cos(PHI), s * np.sin(PHI), MU], -1), v=v).sum())
    return total / (m * 2 * m) * 2.0 * math.pi


# --- Dr.Jit -----------------------------------------------------------------------------------

def to_dr(ops, a: np.ndarray):
    """(N, 3) numpy → Vector3f of the active variant."""
    mi = ops.mi
    return mi.Vector3f(*[mi.Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)])


def from_dr3(x) -> np.ndarray:
    return np.stack([np.array(x[i], dtype=np.float64) for i in range(3)], axis=-1)


def drjit_eval_pdf(model, l: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f (N, 3) and pdf (N,) from the model's kernels traced with Dr.Jit (float32)."""
    from brdfkit.brdf.ops import drjit_ops

    ops = drjit_ops()
    L, V = to_dr(ops, l), to_dr(ops, v)
    return from_dr3(model._eval(ops, L, V)), np.array(model._pdf(ops, L, V), dtype=np.float64)


def well_conditioned(model, l: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Mask where a float32 evaluation of f can be expected to hold 1e-4 relative.

    First-order propagation of the lobe cosine's float32 error through c^n (relative n·δ/c),
    plus δ/cosθ_l for the classic forms' division, weighted by the specular share of f.
    """
    f = model.eval(l=l, v=v)[..., 0]
    ks_only = type(model)(kd=0.0, ks=model.ks, exponent=model.exponent, form=model.form)
    spec = ks_only.eval(l=l, v=v)[..., 0]
    c = model._lobe_cos(_np_ops(), l, v)
    rel_c = model.exponent * COS_ERR32 / np.maximum(c, 1e-300)
    if model.form == "classic":
        rel_c = rel_c + COS_ERR32 / np.maximum(l[..., 2], 1e-300)
    share = np.where(f > 0, spec / np.where(f > 0, f, 1.0), 0.0)
    bound = EPS32 * 8 + rel_c * share
    return (f > 0) & (bound <= WELL_CONDITIONED)


def _np_ops():
    from brdfkit.brdf.ops import NP

    return NP


def plugin_eval_pdf_sample(model, l: np.ndarray, v: np.ndarray, u: np.ndarray):
    """Mitsuba's eval (f·cosθ), pdf and sample through ``to_mitsuba(model)``, render-free."""
    from brdfkit.backend import mitsuba
    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    mi = mitsuba()
    from brdfkit.brdf.ops import drjit_ops

    ops = drjit_ops()
    bsdf = mi.load_dict(to_mitsuba(model))
    n = l.shape[0]
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = to_dr(ops, v)
    ctx = mi.BSDFContext()
    val = from_dr3(bsdf.eval(ctx, si, to_dr(ops, l)))
    pdf = np.array(bsdf.pdf(ctx, si, to_dr(ops, l)), dtype=np.float64)
    bs, w = bsdf.sample(ctx, si, mi.Float(np.zeros(n, np.float32)),
                        mi.Point2f(mi.Float(u[:, 0].astype(np.float32)), mi.Float(u[:, 1].astype(np.float32))))
    return val, pdf, from_dr3(bs.wo), from_dr3(w), np.array(bs.pdf, dtype=np.float64)


def chi2_passes(model, theta_v_deg: float) -> tuple[bool, str]:
    """Mitsuba's ChiSquareTest of the plugin's sampler against its pdf at a view ``theta_v_deg``.

    res = 401 with ires = 8 resolves a lobe of exponent 1000 seen at 85° (a 0.005 rad sliver in φ
    for Blinn-Phong); at the default res = 101 the test's own pdf quadrature is what fails there.
    """
    from brdfkit.backend import mitsuba
    from brdfkit.brdf.mitsuba_plugin import to_mitsuba

    mi = mitsuba()
    import mitsuba.chi2 as chi2

    t = math.radians(theta_v_deg)
    wi = mi.Vector3f(math.sin(t), 0.0, math.cos(t))
    sample, pdf = chi2.BSDFAdapter("brdfkit", to_mitsuba(model), wi=wi)
    test = chi2.ChiSquareTest(domain=chi2.SphericalDomain(), sample_func=sample, pdf_func=pdf,
                              sample_dim=3, sample_count=4_000_000, res=401, ires=8)
    return test.run(), test.messages
