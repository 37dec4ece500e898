"""Agreement with Mitsuba's own C++ BSDFs, and the weak white furnace of the microfacet distributions.

- :func:`builtin_agreement` — our numpy f·cosθ and pdf, and our plugin's ``eval``, against the
  Mitsuba built-in that computes the same model (:func:`mitsuba_builtin`: Lambert ↔ ``diffuse``,
  a conductor microfacet ↔ ``roughconductor``), at ≥ 10⁴ pairs, grazing ones included.
- :func:`weak_furnace_error` — Heitz 2014's identity ∫ G1(v, m) max(0, v·m) D(m) dm / cosθv = 1,
  by deterministic quadrature (:func:`visible_normal_integral`), over alpha × θv.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brdfkit.backend import mitsuba
from brdfkit.brdf import BRDF
from brdfkit.brdf.hemisphere import direction
from brdfkit.brdf.ops import NP

from .mitsuba_calls import bsdf_eval_pdf, load_plugin
from .pairs import agreement_pairs
from .relative import rel
from .tolerances import QUICK, Size
from brdfkit.errors import quote

#: Where f (1/sr) and the pdf exceed this, the relative error counts (as the issue states the bound).
BUILTIN_F_MIN = 1e-6
#: A compared pair with min(cosθl, cosθv) below this counts as grazing (the coverage report).
GRAZING_COS = 1e-2


def mitsuba_builtin(model: BRDF) -> dict | None:
    """The ``mi.load_dict`` entry of Mitsuba's C++ BSDF that computes the same f, or None.

    Lambert ↔ ``diffuse``; a conductor microfacet with separable masking, no ``kd`` and no
    multiple-scattering compensation (Mitsuba has none) ↔ ``roughconductor`` (Beckmann only with
    ``smith="walter-rational"``, the G1 Mitsuba uses).
    """
    from brdfkit.brdf.fresnel import Conductor
    from brdfkit.brdf.lambert import Lambert
    from brdfkit.brdf.microfacet import Microfacet

    if isinstance(model, Lambert):
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(model.albedo)}}
    if isinstance(model, Microfacet):
        p = model.params()
        beckmann_ok = p["distribution"] != "beckmann" or p.get("smith") == "walter-rational"
        single = p.get("multiple_scattering", "none") == "none"
        if (isinstance(model.fresnel, Conductor) and p["masking"] == "separable" and not any(p["kd"])
                and beckmann_ok and single):
            f = model.fresnel.params()
            return {"type": "roughconductor", "distribution": p["distribution"], "alpha": p["alpha"],
                    "eta": {"type": "rgb", "value": list(f["eta"])}, "k": {"type": "rgb", "value": list(f["k"])}}
    return None


@dataclass(frozen=True)
class BuiltinAgreement:
    """Max relative errors against the built-in, where f (or the pdf) exceeds :data:`BUILTIN_F_MIN`."""

    eval_rel: float  # |mitsuba / ours − 1| of f·cosθ, ours the numpy float64 formula
    pdf_rel: float  # |mitsuba / ours − 1| of the pdf
    plugin_rel: float  # |plugin / mitsuba − 1| of f·cosθ: our plugin (float32) against the built-in
    compared: int  # pairs with some channel compared
    grazing: int  # of those, pairs with min(cosθl, cosθv) < GRAZING_COS
    negligible_max: float  # largest f·cosθ on either side where f ≤ BUILTIN_F_MIN (must be negligible)

    @property
    def value(self) -> float:
        return max(self.eval_rel, self.pdf_rel, self.plugin_rel)


def builtin_agreement(model: BRDF, *, size: Size = QUICK, seed: int = 0,
                      builtin: dict | None = None) -> BuiltinAgreement:
    """Our numpy f·cosθ and pdf, and our plugin's eval, against Mitsuba's own C++ BSDF.

    ``builtin`` replaces :func:`mitsuba_builtin`'s entry (a test compares a model with the
    built-in of a slightly different one to show the check sees the difference).
    """
    entry = builtin if builtin is not None else mitsuba_builtin(model)
    if entry is None:
        raise ValueError(f"{quote(model)}: no Mitsuba built-in computes this model")
    l, v = agreement_pairs(model, size.pairs, seed)  # ≥ 10⁴ at every size, as the issue asks
    # RGB: the checks compare three channels (a spectral variant left active by other work has four)
    ref, ref_pdf = bsdf_eval_pdf(mitsuba(spectral=False).load_dict(entry), l, v)
    plug, _ = bsdf_eval_pdf(load_plugin(model), l, v)
    f, pdf = model.eval(l=l, v=v), model.pdf(l=l, v=v)
    ours = f * l[:, 2:3]
    cmp, cmp_pdf = f > BUILTIN_F_MIN, pdf > BUILTIN_F_MIN

    def worst(got, want, where):
        if not (np.all(np.isfinite(got)) and np.all(np.isfinite(want))):
            return math.inf
        return float(np.max(rel(got[where], want[where]), initial=0.0))

    any_cmp = cmp.any(axis=-1)
    return BuiltinAgreement(
        eval_rel=worst(ref, ours, cmp), pdf_rel=worst(ref_pdf, pdf, cmp_pdf), plugin_rel=worst(plug, ref, cmp),
        compared=int(any_cmp.sum()), grazing=int((any_cmp & (np.minimum(l[:, 2], v[:, 2]) < GRAZING_COS)).sum()),
        negligible_max=float(max(np.max(ref[~cmp], initial=0.0), np.max(ours[~cmp], initial=0.0))))


# --- the weak white furnace --------------------------------------------------------------------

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


def weak_furnace_error(distribution_cls, *, smith: str | None = None, alphas=FURNACE_ALPHAS,
                       thetas_deg=FURNACE_THETAS_DEG) -> float:
    """max |∫ G1(v, m) max(0, v·m) D(m) dm / cosθv − 1| over ``alphas`` × ``thetas_deg``
    (Heitz 2014's weak white furnace, by deterministic quadrature)."""
    worst = 0.0
    for a in alphas:
        dist = distribution_cls(a) if smith is None else distribution_cls(a, smith=smith)
        for t in thetas_deg:
            worst = max(worst, abs(visible_normal_integral(dist, math.radians(t)) - 1.0))
    return worst
