"""The closed form for RGB against spectral transport, per light × material colour (no path tracing).

In RGB a light of colour E reflected by a surface of colour ρ gives the channel-wise product
E ⊙ ρ.  Spectrally it gives the colour of the product of their spectra,

    C = sRGB( ∫ E(λ) ρ(λ) x̄(λ) dλ / ∫ ȳ(λ) dλ ),

which differs wherever the spectra are not flat: a ColorChecker patch under illuminant A, a red
light on a green surface (upsampled RGB spectra overlap a little), a conductor's coloured Fresnel
curve.  The spectra are the very ones Mitsuba's spectral variant uses: a spectrum the scene gives,
or an RGB colour upsampled by Mitsuba's own textures (``srgb`` for reflectances and indices, ``d65``
for emission), evaluated here at 1 nm — so the prediction is the spectral render's expectation for
light that reaches the eye after one bounce.  Two bounces multiply two reflectances:
:func:`bounce_ratios` gives both.
"""

from __future__ import annotations

import numpy as np

from brdfkit.colour import WAVELENGTHS, Spectrum, _cmfs, as_rgb, xyz_to_rgb

#: Mitsuba's textures are evaluated at these wavelengths (nm), four per lane of a Spectrum.
_GRID = np.arange(WAVELENGTHS[0], WAVELENGTHS[-1] + 1, 1.0)


_UPSAMPLED: dict[tuple, np.ndarray] = {}


def _texture_values(kind: str, rgb: tuple[float, float, float]) -> np.ndarray:
    """Mitsuba's spectral upsampling of an RGB colour at :data:`_GRID` (see :func:`prefetch`)."""
    key = (kind, tuple(float(x) for x in rgb))
    if key not in _UPSAMPLED:
        prefetch([key])
    return _UPSAMPLED[key]


def prefetch(items) -> None:
    """Evaluate Mitsuba's textures for many (kind, rgb) colours at once: one switch to the spectral
    variant and back (each switch reloads Mitsuba's modules, about a tenth of a second)."""
    todo = [(k, tuple(float(x) for x in c)) for k, c in items]
    todo = [t for t in dict.fromkeys(todo) if t not in _UPSAMPLED]
    if not todo:
        return
    from brdfkit.backend import mitsuba

    current = mitsuba().variant()  # brdfkit's backend first: it picks the libLLVM Dr.Jit loads
    mi = mitsuba(spectral=True)
    import drjit as dr

    try:
        n = -(-len(_GRID) // 4)
        grid = np.concatenate([_GRID, np.full(4 * n - len(_GRID), _GRID[-1])])
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.wavelengths = mi.Spectrum(*[mi.Float(grid[k::4]) for k in range(4)])
        for kind, rgb in todo:
            if kind == "emission":
                tex = mi.load_dict({"type": "d65", "color": list(rgb)})
            else:
                tex = mi.load_dict({"type": "srgb", "color": list(rgb), "unbounded": any(c > 1.0 for c in rgb)})
            values = np.array(tex.eval(si), dtype=np.float64).T.reshape(-1)[: len(_GRID)]
            values.setflags(write=False)
            _UPSAMPLED[kind, rgb] = values
    finally:
        mitsuba(spectral=current.endswith("_spectral"))


def spectrum_values(colour, kind: str) -> np.ndarray:
    """A colour (RGB or :class:`Spectrum`) as the spectral variant sees it, on the CIE grid."""
    if isinstance(colour, Spectrum):
        return colour.at(np.asarray(WAVELENGTHS, dtype=np.float64))
    return np.interp(np.asarray(WAVELENGTHS, dtype=np.float64), _GRID, _texture_values(kind, as_rgb(colour)))


def colour_of(values: np.ndarray) -> np.ndarray:
    """The linear sRGB a spectral film records for light of spectrum ``values`` (CIE grid)."""
    cmfs = _cmfs()
    return xyz_to_rgb(values @ cmfs / cmfs[:, 1].sum())


def bounce_colours(light, reflectances, *, reflectance_kinds=None) -> tuple[np.ndarray, np.ndarray]:
    """(spectral colour, RGB product) of ``light`` after reflecting off every colour in ``reflectances``
    in turn (one for one bounce, two for two); ``reflectance_kinds`` default to "reflectance"."""
    kinds = reflectance_kinds or ["reflectance"] * len(reflectances)
    values = spectrum_values(light, "emission")
    product = np.asarray(as_rgb(light), dtype=np.float64)
    for rho, kind in zip(reflectances, kinds):
        values = values * spectrum_values(rho, kind)
        product = product * np.asarray(as_rgb(rho), dtype=np.float64)
    return colour_of(values), product


def bounce_ratios(light, reflectances) -> np.ndarray:
    """Spectral colour / RGB product per channel (1 where the product is 0 and so is the colour)."""
    spectral, product = bounce_colours(light, reflectances)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(product) > 0, spectral / np.where(product != 0, product, 1.0), 1.0)
