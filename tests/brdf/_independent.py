"""Estimates the tests hold the library against, computed independently of it (not a copy of it).

Not a test module (leading underscore).  ``brdfkit.validate`` integrates over the hemisphere by
its own Gauss–Legendre quadrature; these use scipy's adaptive quadrature instead, so a mistake
in either shows as a disagreement.
"""

from __future__ import annotations

import math

from scipy import integrate

from brdfkit.brdf.hemisphere import direction

#: Multiples of a lobe's width 1/√(n+1) where the adaptive rule gets a breakpoint, so that it
#: cannot step over a narrow lobe.
LOBE_BREAKPOINTS = (0.25, 0.5, 1, 2, 4, 8)


def albedo_at_normal_incidence(model, channel: int = 0) -> float:
    """∫ f·cosθ_l dω at v = n by adaptive 1-D quadrature of ``model.eval`` (f is isotropic about n there)."""
    v = [0.0, 0.0, 1.0]

    def integrand(theta: float) -> float:
        return float(model.eval(l=direction(theta), v=v)[channel]) * math.cos(theta) * math.sin(theta)

    width = 1.0 / math.sqrt(getattr(model, "exponent", 0.0) + 1.0)
    pts = sorted({min(k * width, math.pi / 2 * 0.999) for k in LOBE_BREAKPOINTS})
    val, _ = integrate.quad(integrand, 0.0, math.pi / 2, points=pts, limit=400, epsabs=1e-13, epsrel=1e-11)
    return 2.0 * math.pi * val
