"""Colour, stated once: the RGB space brdfkit computes in, and what derives from it.

Radiance is linear RGB with sRGB/Rec.709 primaries and a D65 white (DESIGN.md).  Everything that
weighs RGB channels (lobe-selection weights, luminance plots, FLIP's inputs, the report's
exposure) uses :data:`REC709_LUMINANCE`; the display encoding lives in :mod:`brdfkit.display`.
"""

from __future__ import annotations

import json

import numpy as np
from brdfkit.errors import quote

#: Rec.709 / sRGB luminance weights of linear RGB: the Y row of IEC 61966-2-1's RGB → XYZ matrix
#: (D65), the matrix colour-science's "sRGB" colourspace uses for ΔE2000 (``tests/test_display.py``
#: checks the two agree), written out so that the kernels need not import colour-science.
REC709_LUMINANCE = (0.2126, 0.7152, 0.0722)


# --- spectra -----------------------------------------------------------------------------------------
#
# A colour parameter or an emitted quantity may be a spectrum instead of an RGB triple.  A Spectrum
# is sampled on its own wavelengths (nm) and knows what it is (``kind``): a reflectance in [0, 1],
# an emission, or an index of refraction.  Its RGB (for the RGB renderers and every RGB number) is
# its CIE 1931 XYZ through the sRGB matrix:
#
#   reflectance  XYZ = ∫ ρ(λ) S_D65(λ) x̄(λ) dλ / ∫ S_D65(λ) ȳ(λ) dλ   (so ρ ≡ 1 is white, (1, 1, 1))
#   emission     XYZ = ∫ E(λ) x̄(λ) dλ / ∫ ȳ(λ) dλ                   (Mitsuba's spectral film)
#   ior          the same as emission, unbounded (Mitsuba's RGB conversion of its .spd files)
#
# Named emission spectra (blackbody, CIE illuminants) are shapes: they are scaled so that their Y is
# ``scale`` — the luminance an RGB light of the same brightness has.

#: The wavelengths every spectrum is evaluated on for colour computations: the CIE observer's 360–830 nm.
WAVELENGTHS = tuple(range(360, 831))
SPECTRUM_KINDS = ("reflectance", "emission", "ior")


class Spectrum:
    """A sampled spectrum of one ``kind`` ("reflectance", "emission" or "ior"); ``spec`` is the plain
    table it was built from (what scene files, dumps and hashes hold)."""

    __slots__ = ("wavelengths", "values", "kind", "spec")

    def __init__(self, wavelengths, values, kind: str, spec: dict):
        w = np.asarray(wavelengths, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        if kind not in SPECTRUM_KINDS:
            raise ValueError(f"spectrum kind: expected one of {SPECTRUM_KINDS}, got {quote(kind)}")
        self.wavelengths, self.values, self.kind, self.spec = w, v, kind, dict(spec)
        self.wavelengths.setflags(write=False)
        self.values.setflags(write=False)

    def __repr__(self) -> str:
        return f"Spectrum({self.spec!r}, kind={self.kind!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Spectrum) and self.kind == other.kind and self.spec == other.spec

    def __hash__(self):
        return hash((self.kind, json.dumps(self.spec, sort_keys=True)))

    def at(self, wavelengths) -> np.ndarray:
        """The values at ``wavelengths`` (nm), linear interpolation, 0 outside the sampled range
        (Mitsuba's ``irregular`` spectrum does the same)."""
        return np.interp(np.asarray(wavelengths, dtype=np.float64), self.wavelengths, self.values, left=0.0, right=0.0)

    def xyz(self) -> np.ndarray:
        """CIE 1931 XYZ (see the section comment for the normalisation by kind)."""
        lam = np.asarray(WAVELENGTHS, dtype=np.float64)
        cmfs = _cmfs()
        values = self.at(lam)
        if self.kind == "reflectance":
            d65 = _d65()
            return (values * d65) @ cmfs / (d65 @ cmfs[:, 1])
        return values @ cmfs / cmfs[:, 1].sum()

    def rgb(self) -> tuple[float, float, float]:
        """Linear sRGB (Rec.709 primaries, D65) of this spectrum, within what RGB can hold: a saturated
        spectrum's negative components (outside the sRGB gamut: the ColorChecker's cyan, say) are
        clipped at 0, and a reflectance's at 1 — the spectral render keeps the colour RGB loses."""
        rgb = xyz_to_rgb(self.xyz())
        hi = 1.0 if self.kind == "reflectance" else np.inf
        return tuple(float(c) for c in np.clip(rgb, 0.0, hi))

    def luminance(self) -> float:
        return float(self.xyz()[1])

    def scaled(self, factor: float) -> "Spectrum":
        spec = dict(self.spec)
        spec["scale"] = float(spec.get("scale", 1.0)) * float(factor)
        return Spectrum(self.wavelengths, self.values * factor, self.kind, spec)


def _cmfs() -> np.ndarray:
    return _tables()[0]


def _d65() -> np.ndarray:
    return _tables()[1]


_TABLES: list = []


def _tables():
    """The CIE 1931 2° colour-matching functions and D65 on :data:`WAVELENGTHS` (colour-science)."""
    if not _TABLES:
        import colour

        shape = colour.SpectralShape(WAVELENGTHS[0], WAVELENGTHS[-1], 1)
        cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
        d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values
        _TABLES.extend([np.asarray(cmfs, dtype=np.float64), np.asarray(d65, dtype=np.float64)])
    return _TABLES


def xyz_to_rgb(xyz) -> np.ndarray:
    """CIE XYZ → linear sRGB (IEC 61966-2-1's matrix, D65, no adaptation), colour-science's."""
    import colour

    return np.asarray(xyz, dtype=np.float64) @ np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB).T


def as_rgb(c) -> tuple[float, float, float]:
    """An RGB triple for a colour parameter that is an RGB triple or a :class:`Spectrum`."""
    return c.rgb() if isinstance(c, Spectrum) else tuple(float(x) for x in c)


def plain(c):
    """A colour parameter as plain data (a list, or a spectrum's table) for specs and dumps."""
    return dict(c.spec) if isinstance(c, Spectrum) else [float(x) for x in c]
