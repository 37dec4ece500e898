"""Fresnel reflectance as objects, each a kernel ``F(ops, cos_theta)`` → RGB.

Symbols: ``cos_theta`` is the cosine between the incident direction and the
(micro)surface normal, in [0, 1] (light arrives from outside; values outside
[0, 1] from rounding are clamped into it).  ``eta`` is the relative index of
refraction inside/outside, ``k`` the extinction coefficient (the imaginary
part of a complex index n + ik).  Every colour parameter is RGB (one number
is repeated); the result is the unpolarised reflectance, RGB in [0, 1].

The kernels are written once against :mod:`brdfkit.brdf.ops`, so numpy
float64 and Dr.Jit (inside the Mitsuba plugin) share them.

=============  =================================================================
``Conductor``  exact for a complex index n + ik, in real arithmetic
``Dielectric`` exact unpolarised dielectric; total internal reflection gives 1
``Schlick``    Schlick's 1994 approximation F0 + (1 − F0)(1 − cosθ)^5
``One``        F = 1 (a lossless mirror, for white-furnace tests)
=============  =================================================================

Specs are plain dicts, ``{"type": "conductor", "eta": [..], "k": [..]}``;
:func:`fresnel_from_spec` builds an object from one and :meth:`Fresnel.to_spec`
writes it back.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..colour import Spectrum, as_rgb, plain
from ..params import check_choice
from ..spectra import check_colour
from .ops import NP
from .spec import Specced, build
from brdfkit.errors import quote


class Fresnel(Specced):
    """Base class: a kernel ``F(ops, cos_theta)``, a numpy wrapper, a spec round trip."""

    spec_key = "type"

    #: The ``"type"`` under which :func:`fresnel_from_spec` knows this Fresnel.
    type: ClassVar[str] = ""

    def F(self, ops, cos_theta):
        """Reflectance (RGB) for ``cos_theta`` in [0, 1] (clamped into it)."""
        raise NotImplementedError

    def eval(self, cos_theta) -> np.ndarray:
        """numpy float64: reflectance, shape ``cos_theta.shape + (3,)``."""
        c = np.asarray(cos_theta, dtype=np.float64)
        with np.errstate(all="ignore"):
            return np.broadcast_to(self.F(NP, c), c.shape + (3,)).copy()

    def params(self) -> dict[str, Any]:
        return {}


def _unit_cos(ops, cos_theta):
    # The formulas assume light from outside; rounding may push a cosine just past [0, 1].
    return ops.clip(cos_theta, 0.0, 1.0)


class Conductor(Fresnel):
    """Exact unpolarised Fresnel reflectance of a conductor with complex index ``eta + i·k``.

    ``eta`` (real part, > 0) and ``k`` (extinction, ≥ 0) are RGB or ``ior`` spectra; or name a
    ``material`` whose spectra Mitsuba ships (``"Au"``, ``"Cu"``, ``"Cr"``, … :mod:`brdfkit.spectra`).  The formula
    is the real-arithmetic form of the complex Fresnel equations (as in
    Moeller's *Optics*, which Mitsuba's ``fresnel_conductor`` also follows):
    with c = cosθ, s² = 1 − c² and a + ib = √((η + ik)² − s²), i.e.
    a² − b² = η² − k² − s² and a² + b² = A = √((η² − k² − s²)² + 4η²k²),

        Rs = ((a − c)² + b²) / ((a + c)² + b²)
        Rp = Rs · ((ac − s²)² + b²c²) / ((ac + s²)² + b²c²)
        F  = (Rs + Rp) / 2

    (Mitsuba writes the numerators as A + c² − 2ac and A c² + s⁴ − 2ac s², equal
    in exact arithmetic).  As sums of squares both ratios stay in [0, 1] under
    rounding, and a², b² are formed without the cancellation that (A ± t)/2
    suffers past the critical angle of a weakly absorbing medium.

    Limits: F(0) = 1; F(1) = ((η−1)² + k²)/((η+1)² + k²).  With k = 0 it is the
    exact dielectric (including total internal reflection for η < 1).  An
    index-matched channel (η = 1, k = 0) reflects nothing, also at grazing
    incidence, as :class:`Dielectric` with η = 1.
    """

    type = "conductor"

    def __init__(self, eta=None, k=None, material: str | None = None):
        if material is not None:
            if eta is not None or k is not None:
                raise ValueError("material: give a material name or eta and k, not both")
            from ..spectra import conductor_names, conductor_spectra

            self.material = check_choice("material", material, tuple(conductor_names()))
            self.eta, self.k = conductor_spectra(self.material)
        else:
            if eta is None or k is None:
                raise ValueError(f"{'eta' if eta is None else 'k'}: missing; a conductor needs eta and k "
                                 "(or a material name, e.g. material = \"Au\")")
            self.material = None
            self.eta = check_colour("eta", eta, 0.0, kind="ior", lo_open=True)
            self.k = check_colour("k", k, 0.0, kind="ior")
        rgb_eta, rgb_k = as_rgb(self.eta), as_rgb(self.k)
        spectral = isinstance(self.eta, Spectrum) or isinstance(self.k, Spectrum)
        self._matched = tuple(float(not spectral and e == 1.0 and kk == 0.0) for e, kk in zip(rgb_eta, rgb_k))

    def params(self):
        if self.material is not None:
            return {"material": self.material}
        return {"eta": plain(self.eta), "k": plain(self.k)}

    def F(self, ops, cos_theta):
        c = ops.rgb(_unit_cos(ops, cos_theta))
        eta, k = ops.color(self.eta), ops.color(self.k)
        c2 = c * c
        s2 = 1.0 - c2
        # a + ib = √((η + ik)² − sin²θ): a² − b² = t, a² + b² = A, ab = ηk.
        t = eta * eta - k * k - s2
        nk2 = eta * eta * k * k
        big = ops.sqrt(t * t + 4.0 * nk2)
        # Of (A ± t)/2 take the sum without cancellation and get the other from a²b² = η²k².
        hi = 0.5 * (big + ops.abs(t))
        lo = nk2 / ops.where(hi > 0, hi, 1.0)
        a2 = ops.where(t >= 0, hi, lo)
        b2 = ops.where(t >= 0, lo, hi)
        a = ops.sqrt(a2)
        # Rs and Rp as sums of squares: each in [0, 1] by construction.
        num_s, den_s = (a - c) * (a - c) + b2, (a + c) * (a + c) + b2
        ac = a * c
        num_p, den_p = (ac - s2) * (ac - s2) + b2 * c2, (ac + s2) * (ac + s2) + b2 * c2
        # den_s = 0 only at c = 0 with a = b = 0 (η = 1, k² = 0 in floating point): the grazing
        # limit there is 1, as for any interface; an exactly index-matched channel is zeroed below.
        rs = ops.where(den_s > 0, num_s / ops.where(den_s > 0, den_s, 1.0), 1.0)
        rp = rs * ops.where(den_p > 0, num_p / ops.where(den_p > 0, den_p, 1.0), 1.0)
        f = 0.5 * (rs + rp)
        if any(self._matched):
            # An index-matched channel has no interface at all: F = 0 everywhere.
            f = f * (1.0 - ops.color(self._matched))
        return f


class Dielectric(Fresnel):
    """Exact unpolarised Fresnel reflectance at a dielectric interface, relative index ``eta`` (> 0, RGB).

    ``eta`` = n_inside / n_outside for light arriving from outside at cosθ; η < 1
    (leaving a denser medium) shows total internal reflection, where F = 1.
    With c = cosθ and cos θt = √(1 − (1 − c²)/η²):

        rs = (c − η cosθt)/(c + η cosθt),  rp = (η c − cosθt)/(η c + cosθt),  F = (rs² + rp²)/2.

    η = 1 gives F = 0 exactly (no interface), also at c = 0.
    """

    type = "dielectric"

    def __init__(self, eta=1.5):
        self.eta = check_colour("eta", eta, 0.0, kind="ior", lo_open=True)
        self._matched = tuple(float(not isinstance(self.eta, Spectrum) and e == 1.0) for e in as_rgb(self.eta))

    def params(self):
        return {"eta": plain(self.eta)}

    def F(self, ops, cos_theta):
        c = ops.rgb(_unit_cos(ops, cos_theta))
        eta = ops.color(self.eta)
        cos_t2 = 1.0 - (1.0 - c * c) / (eta * eta)
        tir = cos_t2 <= 0.0
        cos_t = ops.safe_sqrt(cos_t2)
        den_s, den_p = c + eta * cos_t, eta * c + cos_t
        # Both denominators vanish only at c = 0 with no transmitted ray: grazing, F = 1.
        rs = (c - eta * cos_t) / ops.where(den_s > 0, den_s, 1.0)
        rp = (eta * c - cos_t) / ops.where(den_p > 0, den_p, 1.0)
        f = ops.where(tir | (den_s <= 0), 1.0, 0.5 * (rs * rs + rp * rp))
        if any(self._matched):
            f = f * (1.0 - ops.color(self._matched))
        return f


class Schlick(Fresnel):
    """Schlick's approximation F = F0 + (1 − F0)(1 − cosθ)^5, ``f0`` RGB in [0, 1].

    An approximation (labelled as such): exact at cosθ = 1 and 0, within 0.036
    (absolute, near grazing) of :class:`Dielectric` with η = 1.5 in between.  Stays in [F0, 1] for
    any input, as cosθ is clamped to [0, 1].
    """

    type = "schlick"

    def __init__(self, f0=0.04):
        self.f0 = check_colour("f0", f0, 0.0, 1.0)

    def params(self):
        return {"f0": plain(self.f0)}

    def F(self, ops, cos_theta):
        c = _unit_cos(ops, cos_theta)
        f0 = ops.color(self.f0)
        return f0 + (1.0 - f0) * ops.rgb(ops.powr(1.0 - c, 5.0))


class One(Fresnel):
    """F = 1 for every angle: a lossless reflector (for white-furnace tests)."""

    type = "one"

    def F(self, ops, cos_theta):
        return ops.color((1.0, 1.0, 1.0)) * ops.rgb(ops.full_like(cos_theta, 1.0))


#: spec ``"type"`` → class.
FRESNELS: dict[str, type[Fresnel]] = {cls.type: cls for cls in (Conductor, Dielectric, Schlick, One)}


def fresnel_from_spec(spec: Any, *, where: str = "fresnel") -> Fresnel:
    """A :class:`Fresnel` from an object (returned as is) or a spec dict ``{"type": ..., **params}``.

    Errors are ``ValueError`` messages that start with ``where`` and name the
    key, the value and what is allowed.
    """
    if isinstance(spec, Fresnel):
        return spec
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: expected a Fresnel object or a table with a 'type' key "
                         f"(one of {', '.join(map(repr, FRESNELS))}), got {quote(spec)}")
    return build(FRESNELS, spec, key="type", what="Fresnel", where=where)


__all__ = ["Fresnel", "Conductor", "Dielectric", "Schlick", "One", "FRESNELS", "fresnel_from_spec"]
