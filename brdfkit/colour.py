"""Colour, stated once: the RGB space brdfkit computes in, and what derives from it.

Radiance is linear RGB with sRGB/Rec.709 primaries and a D65 white (DESIGN.md).  Everything that
weighs RGB channels (lobe-selection weights, luminance plots, FLIP's inputs, the report's
exposure) uses :data:`REC709_LUMINANCE`; the display encoding lives in :mod:`brdfkit.display`.
"""

from __future__ import annotations

#: Rec.709 / sRGB luminance weights of linear RGB: the Y row of IEC 61966-2-1's RGB → XYZ matrix
#: (D65), the matrix colour-science's "sRGB" colourspace uses for ΔE2000 (``tests/test_display.py``
#: checks the two agree), written out so that the kernels need not import colour-science.
REC709_LUMINANCE = (0.2126, 0.7152, 0.0722)
