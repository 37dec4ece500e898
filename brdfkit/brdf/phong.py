"""Phong and Blinn-Phong: the lecture's empirical lobes and their energy-conserving forms.

Symbols (DESIGN.md): ``n`` = +z, ``l`` toward the light, ``v`` toward the
viewer, ``r = 2(n·l)n − l`` the mirror direction of ``l``, ``h = normalize(l + v)``.
``kd``, ``ks`` are RGB in [0, 1], ``exponent`` (the lecture's n, "shininess")
is a real number ≥ 0.  Every formula below is written once against ``ops``.

Lobes, per form (f in 1/sr, without the cosine, for l and v above the horizon):

=========================  =========================================================
Phong "normalized"         kd/π + ks·(n+2)/(2π)·cos^n α, cos α = r·v  (Lafortune &
                           Willems 1994; Mitsuba 0.6 ``phong``)
Phong "classic"            kd + ks·(r·v)^n / (n·l)
Blinn-Phong "normalized"   kd/π + ks·(n+2)(n+4)/(8π(2^(−n/2)+n))·(n·h)^n (exact)
Blinn-Phong "approx"       kd/π + ks·(n+8)/(8π)·(n·h)^n
Blinn-Phong "classic"      kd + ks·(n·h)^n / (n·l)
=========================  =========================================================

The specular lobe is ks·[cos > 0]·cos^n: it lives where its cosine is
positive (for n > 0 that is what the clamp gives anyway; at n = 0 it keeps the
lobe on the hemisphere the sampler covers instead of the 0⁰ = 1 of GLSL).

The classic forms are defined so that a light of intensity Il (irradiance
W/m² at normal incidence) reflects radiance f·(n·l)·Il = Il·(kd·(n·l) + ks·(r·v)^n),
the lecture's value exactly; they are neither reciprocal nor energy conserving
(``physically_based`` is False).  How the classic coefficients map to the
physical ones is stated once, in ``docs/classic-vs-physical.md``.

Sampling is a one-sample mixture: with probability ``p_diffuse`` a cosine-weighted
direction, otherwise the specular lobe (Phong: cos^n about the mirrored view
direction; Blinn-Phong: a half vector from cos^n about n, l = reflect(v, h),
pdf_l = pdf_h / (4 v·h)).  ``p_diffuse`` follows the one policy of
:func:`brdfkit.brdf.base.lobe_probability`, from the luminance of each lobe's directional
albedo at normal incidence (:meth:`lobe_albedos`); for the normalized forms that is kd against ks.  Samples below the horizon are
rejected (pdf 0, weight 0), so the pdf integrates to the acceptance rate over
the upper hemisphere, and ``_pdf`` is exactly the density of ``_sample_dir``
there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

from ..colour import as_rgb, plain
from ..params import check_choice, check_scalar
from ..spectra import check_colour
from .base import BRDF, lobe_probability, pick_lobe
from .hemisphere import (cosine_power_pdf, mirror, reflect, square_to_cosine_hemisphere, square_to_cosine_power,
                         to_world)
from .ops import NP
from brdfkit.errors import quote


def blinn_phong_exact_norm(exponent: float) -> float:
    """(n+2)(n+4) / (8π(2^(−n/2) + n)): ks·this·(n·h)^n has albedo ks at normal incidence.

    Derivation (v = n, so θ_h = θ_l/2, t = θ_h):
    ∫ cos^n(θ_l/2) cosθ_l dω = 8π ∫₀^{π/4} cos^{n+1}t sin t (2cos²t − 1) dt
    = 8π (2^(−n/2) + n) / ((n+2)(n+4)).  ``tests/brdf/test_blinn_phong.py``
    checks it by quadrature, and that the albedo never exceeds ks at other views.
    """
    n = float(exponent)
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (2.0 ** (-n / 2.0) + n))


def blinn_phong_approx_norm(exponent: float) -> float:
    """The popular (n+8)/(8π) (Real-Time Rendering; Akenine-Möller et al.), an approximation of the exact one."""
    return (float(exponent) + 8.0) / (8.0 * math.pi)


class _LobeModel(BRDF):
    """Diffuse lobe + one cos^n specular lobe; subclasses supply the lobe's cosine, density and warp."""

    lobes = ("diffuse", "glossy")
    #: The forms a subclass accepts; the first is the default.
    forms: ClassVar[tuple[str, ...]] = ()

    def __init__(self, kd: float | Sequence[float] = 0.5, ks: float | Sequence[float] = 0.3,
                 exponent: float = 30.0, form: str = "normalized", ka: float | Sequence[float] | None = None):
        self.kd = check_colour("kd", kd, 0.0, 1.0)
        self.ks = check_colour("ks", ks, 0.0, 1.0)
        self.exponent = check_scalar("exponent", exponent, 0.0)
        self.form = check_choice("form", form, self.forms)
        if ka is not None and self.form != "classic":
            raise ValueError(f"ka: only for form = 'classic' (the lecture's ambient reflectance); the {quote(self.form)} "
                             "form's ambient is the ambient radiance × its directional albedo")
        #: The lecture's ambient reflectance ka (classic form only; None elsewhere).  Not part of f:
        #: only the classic lighting form's ambient term ka·Ia reads it.  Default kd, the classroom
        #: convention — stated here and in docs/classic-vs-physical.md.
        self._ka_given = ka is not None
        self.ka = check_colour("ka", ka, 0.0, 1.0) if ka is not None else (self.kd if form == "classic" else None)
        #: Reciprocal and energy conserving only in the "normalized" form (see the module docstring).
        self.physically_based = self.form == "normalized"
        self._classic = self.form == "classic"
        self._spec_norm = self._spec_normalization()
        a_d, a_s = self.lobe_albedos()
        self.p_diffuse = lobe_probability(NP.luminance(a_d), NP.luminance(a_s))

    def params(self) -> dict[str, Any]:
        out = {"kd": plain(self.kd), "ks": plain(self.ks), "exponent": self.exponent, "form": self.form}
        if self._ka_given:  # a defaulted ka (= kd) is not written, so old specs and hashes are unchanged
            out["ka"] = plain(self.ka)
        return out

    # --- what a subclass supplies ---------------------------------------------------------
    def _spec_normalization(self) -> float:
        raise NotImplementedError

    def _lobe_cos(self, ops, l, v):
        """The cosine raised to the exponent (Phong: r·v, Blinn-Phong: n·h)."""
        raise NotImplementedError

    def _spec_pdf(self, ops, l, v):
        raise NotImplementedError

    def _spec_sample(self, ops, v, u1, u2):
        raise NotImplementedError

    def _spec_albedo_at_normal(self) -> float:
        """∫ (specular f for ks = 1)·cosθ_l dω at v = n."""
        raise NotImplementedError

    # --- shared -----------------------------------------------------------------------------
    def lobe_albedos(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Directional albedo of the diffuse and specular lobes at normal incidence (v = n), RGB.

        Normalized forms: (kd, ks).  Classic forms: (π·kd, ks·∫(r·v)^n dω), i.e. a classic
        kd of 1 reflects π times the incident power.  The "approx" Blinn-Phong: ks times the
        overshoot of (n+8)/(8π) over the exact factor.
        """
        d = math.pi if self._classic else 1.0
        s = self._spec_albedo_at_normal()
        return tuple(d * c for c in as_rgb(self.kd)), tuple(s * c for c in as_rgb(self.ks))

    def _spec_lobe(self, ops, l, v):
        """ks-free specular lobe: norm·[c > 0]·c^n, c the lobe cosine."""
        c = self._lobe_cos(ops, l, v)
        return ops.where(c > 0, ops.powr(c, self.exponent), 0.0) * self._spec_norm

    def _eval(self, ops, l, v):
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        spec = self._spec_lobe(ops, l, v)
        if self._classic:
            # f·(n·l) must be the lecture's kd·(n·l) + ks·c^n: the specular term carries no cosine.
            spec = spec / ops.where(up, ops.z(l), 1.0)
            diffuse = ops.color(self.kd)
        else:
            diffuse = ops.color(self.kd) * (1.0 / math.pi)
        f = diffuse + ops.color(self.ks) * ops.rgb(spec)
        return ops.where_rgb(up, f, 0.0)

    def f_cos(self, ops, l, v):
        """f·cosθl; for the classic forms exactly the lecture's kd·(n·l) + ks·c^n, with no 1/(n·l)
        formed and cancelled (it overflows float32 for l within ~1e-38 of the horizon)."""
        if not self._classic:
            return super().f_cos(ops, l, v)
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        spec = self._spec_lobe(ops, l, v)
        f_cos = ops.color(self.kd) * ops.rgb(ops.z(l)) + ops.color(self.ks) * ops.rgb(spec)
        return ops.where_rgb(up, f_cos, 0.0)

    def _pdf(self, ops, l, v):
        up = (ops.z(l) > 0) & (ops.z(v) > 0)
        p_d = self.p_diffuse
        pdf = p_d * (ops.z(l) * (1.0 / math.pi)) + (1.0 - p_d) * self._spec_pdf(ops, l, v)
        return ops.where(up, pdf, 0.0)

    def _sample_dir(self, ops, v, u_lobe, u1, u2):
        diffuse = pick_lobe(ops, u_lobe, self.p_diffuse)
        l_d = square_to_cosine_hemisphere(ops, u1, u2)
        l_s = self._spec_sample(ops, v, u1, u2)
        # where_rgb selects along the trailing axis: directions, like colours, are (..., 3).
        return ops.where_rgb(diffuse, l_d, l_s)


class Phong(_LobeModel):
    """Phong's lobe about the mirror direction; see the module docstring for the forms.

    ``Phong(kd, ks, exponent, form="normalized" | "classic")``: ``kd``, ``ks`` RGB in
    [0, 1]; ``exponent`` ≥ 0.  "normalized" (default) is the modified Phong of
    Lafortune & Willems 1994, kd/π + ks·(n+2)/(2π)·cos^n α: reciprocal, its directional
    albedo is kd + ks at normal incidence and less elsewhere, so kd + ks ≤ 1 conserves
    energy.  "classic" is the lecture's kd·(n·l) + ks·(r·v)^n per unit incident light
    (f = kd + ks·(r·v)^n/(n·l)); mapping: ``docs/classic-vs-physical.md``.  ``ka`` (classic form
    only, RGB in [0, 1], default ``kd``) is the lecture's ambient reflectance: the classic lighting
    form adds ka·Ia; it is not part of f.
    """

    model = "phong"
    forms = ("normalized", "classic")

    def _spec_normalization(self) -> float:
        return 1.0 if self._classic else (self.exponent + 2.0) / (2.0 * math.pi)

    def _spec_albedo_at_normal(self) -> float:
        # At v = n, r·v = cosθ_l: ∫ cos^n θ dω = 2π/(n+1), ∫ cos^(n+1) θ dω = 2π/(n+2).
        n = self.exponent
        return 2.0 * math.pi / (n + 1.0) if self._classic else 1.0

    def _lobe_cos(self, ops, l, v):
        return ops.dot(mirror(ops, l), v)

    def lobe_width(self, mu: float) -> float:
        # cos^n of the angle to the mirror direction ≈ exp(−nθ²/2): width 1/√n, whatever the view.
        return 1.0 / math.sqrt(max(self.exponent, 1.0))

    def _spec_pdf(self, ops, l, v):
        # r·v = l·(mirror of v): the lobe is cos^n about the mirrored view direction.  The cosine is
        # computed exactly as eval computes it, so that c^n cancels bit for bit in the sample weight
        # (at n = 1e6 one float32 ulp of c changes c^n by 6 %).
        return cosine_power_pdf(ops, self._lobe_cos(ops, l, v), self.exponent)

    def _spec_sample(self, ops, v, u1, u2):
        return to_world(ops, mirror(ops, v), square_to_cosine_power(ops, u1, u2, self.exponent))


class BlinnPhong(_LobeModel):
    """Blinn's half-vector lobe (n·h)^n; see the module docstring for the forms.

    ``BlinnPhong(kd, ks, exponent, form="normalized" | "approx" | "classic")``: ``kd``,
    ``ks`` RGB in [0, 1]; ``exponent`` ≥ 0.

    - "normalized" (default): ks·(n+2)(n+4)/(8π(2^(−n/2)+n))·(n·h)^n, the exact factor
      that makes the specular albedo at normal incidence equal ks; at every other view
      it is lower (checked from θ_v = 0 to 89.9°), so kd + ks ≤ 1 conserves energy.
    - "approx": the popular (n+8)/(8π).  Measured against the exact factor
      (ratio (n+8)(2^(−n/2)+n)/((n+2)(n+4)), which is also the albedo overshoot at
      normal incidence for ks = 1): exact at n = 0, +2.43 % at n = 1, +4.17 % at n = 2,
      +6.25 % at n = 4, **+7.52 % at most, at n ≈ 8.76**, +7.48 % at n = 10,
      +6.07 % at n = 20, +4.78 % at n = 30, +3.28 % at n = 50, +1.81 % at n = 100,
      +0.20 % at n = 1000 (→ 2/n).  So ks = 1 reflects up to 1.0752 of the incident
      power (albedo at normal incidence, the largest over θ_v): not energy conserving,
      ``physically_based`` is False.  ``tests/brdf/test_blinn_phong.py`` measures these
      figures by quadrature of ``eval``.
    - "classic": kd·(n·l) + ks·(n·h)^n per unit incident light, f = kd + ks·(n·h)^n/(n·l);
      ``ka`` (default ``kd``) is its ambient reflectance, as for :class:`Phong`.
    """

    model = "blinn-phong"
    forms = ("normalized", "approx", "classic")

    def _spec_normalization(self) -> float:
        if self._classic:
            return 1.0
        if self.form == "approx":
            return blinn_phong_approx_norm(self.exponent)
        return blinn_phong_exact_norm(self.exponent)

    def _spec_albedo_at_normal(self) -> float:
        n = self.exponent
        if self._classic:
            # ∫ cos^n(θ/2) dω = 8π ∫₀^{π/4} cos^{n+1}t sin t dt = 8π(1 − 2^(−(n+2)/2))/(n+2).
            return 8.0 * math.pi * (1.0 - 2.0 ** (-(n + 2.0) / 2.0)) / (n + 2.0)
        return self._spec_norm / blinn_phong_exact_norm(n)

    def _lobe_cos(self, ops, l, v):
        return ops.z(ops.normalize(l + v))

    def lobe_width(self, mu: float) -> float:
        # (n·h)^n is 1/√n wide in h; l = 2(v·h)h − v maps it to ≈ 2μv/√n about the mirror direction.
        return 2.0 * max(mu, 0.0) / math.sqrt(max(self.exponent, 1.0))

    def _spec_pdf(self, ops, l, v):
        h = ops.normalize(l + v)
        v_h = ops.dot(v, h)
        ok = v_h > 0
        return ops.where(ok, cosine_power_pdf(ops, ops.z(h), self.exponent) / (4.0 * ops.where(ok, v_h, 1.0)), 0.0)

    def _spec_sample(self, ops, v, u1, u2):
        h = square_to_cosine_power(ops, u1, u2, self.exponent)
        # A half vector facing away from v gives l below the horizon: rejected.
        return reflect(ops, v, h)
