"""The numbers behind each view of the explorer, as JSON-ready dicts.

Every number comes from :mod:`brdfkit.plot.data` — the models' own numpy ``eval``, the hemisphere
quadrature, the lit sphere's illumination sum — and every rule from ``brdfkit plot``: the radius
scale (:func:`brdfkit.plot.data.choose_radius`, :func:`brdfkit.plot.figures.lobe_radius`), f_floor
(:func:`brdfkit.plot.data.log_floor`), the sphere's exposure (:func:`brdfkit.plot.figures.sphere_exposure`)
through the one display transform.  The page lays the numbers out and nothing more.
"""

from __future__ import annotations

import base64
import functools
import io

import numpy as np

from ..plot import data as D
from ..plot import figures as F
from ..plot import spec as S
from .state import VIEWS, State

#: Side of each lit sphere's image, pixels (that of ``brdfkit plot --kind sphere``).
SPHERE_SIZE: int = 160

#: The albedo view's quadrature (:func:`brdfkit.brdf.hemisphere.directional_albedo` settings): 4
#: Gauss–Legendre nodes a panel, 2 uniform panels an axis, refined toward the mirror direction down to
#: 0.5 × the lobe width with at least 2 levels, against the full rule's 6, 8, 0.01 and 6.  Measured at
#: the plot's 19 view angles for GGX α 0.01–1, Beckmann α 0.02 and 0.1, Blinn-Phong and Phong exponents
#: 5–1000, a Schlick-Fresnel GGX and Lambert (``tests/explore/test_state.py`` checks six of them): within
#: 1e-5 of the full rule's albedo (worst 8.4e-6, Beckmann α 0.02, the same as the previous 4 × 4 × 0.3
#: rule; a pixel of the page's plot is ~3e-3 of albedo).  GGX α 0.1, the 19 angles: 24 000 nodes
#: against 318 000 for the full rule and 42 000 for the previous rule (~23 ms of CPU against ~41 ms).
ALBEDO_QUADRATURE: tuple[tuple[str, object], ...] = (("depth", (2, 48)), ("nodes", 4), ("resolution", 0.5),
                                                     ("uniform", 2))


#: Results of :mod:`brdfkit.plot.data` kept per worker (one per model and settings): when one model
#: of several changes, only its numbers are computed again.
DATA_CACHE: int = 256


@functools.lru_cache(maxsize=DATA_CACHE)
def _data(function: str, spec: str, options: tuple) -> object:
    return getattr(D, function)(S.parse_spec(spec, where="model"), **dict(options))


def data(function: str, model, **options):
    """``brdfkit.plot.data.<function>(model, **options)``, kept for the next change (read-only)."""
    return _data(function, S.spec_text(model, only_changed=False), tuple(sorted(options.items())))


def hex_colour(colour) -> str:
    """A matplotlib colour as ``#rrggbb``."""
    from matplotlib.colors import to_hex

    return to_hex(colour)


def colours(n: int) -> list[str]:
    """The models' colours, those of ``brdfkit plot`` (matplotlib's C0, C1, ...)."""
    return [hex_colour(c) for c in F._colors(n)]


#: How an array travels to the page (:func:`_array`): its key there, by numpy dtype.
ARRAY_KEYS = {"<f8": "f64", "<f4": "f32", "|u1": "u8"}


def _array(a, dtype: str = "<f8") -> dict:
    """An array for the page: its bytes (little-endian, base64) under the key of its type
    (:data:`ARRAY_KEYS`) and its shape; NaN stays NaN.  float64 (the default) is exact: the page's
    numbers are brdfkit's, bit for bit (the curves the tests read back); float32 (7 digits) is for
    what only becomes pixels (the lobe's surface, the slice's colours), half the bytes to send and
    to decode; uint8 for codes."""
    a = np.ascontiguousarray(a, dtype=dtype)
    return {ARRAY_KEYS[dtype]: base64.b64encode(a.tobytes()).decode("ascii"), "shape": list(a.shape)}


def legend(state: State) -> dict:
    shared, labels = F.split_labels(list(state.models))
    labels = [lab or F.model_label(m) for lab, m in zip(labels, state.models)]
    return {"shared": shared, "labels": labels, "colours": colours(len(state.models))}


def polar(state: State) -> dict:
    """The in-plane slice of each model: signed θ of l (degrees), f (1/sr), the drawn radius."""
    slices = [data("polar_slice_data", m, theta_view_deg=state.view, cos=state.cos, channel=state.channel)
              for m in state.models]
    peaks = [float(np.max(s.values)) for s in slices]
    scale = D.choose_radius(peaks, state.radius)
    peak = max(peaks)
    curves = []
    for s, p in zip(slices, peaks):
        r = s.values / p if scale == "normalised" and p > 0 else s.values
        if scale == "log":  # log(0) is −∞: zeros (below the horizon) are left out of the curve
            r = np.where(r > 0, r, np.nan)
        curves.append({"theta_deg": _array(np.degrees(s.theta)), "f": _array(s.values), "r": _array(r),
                       "peak": p})
    if scale == "log":
        bottom, top = D.log_floor(peak), (F.LOG_HEADROOM * peak if peak > 0 else 1.0)
    else:
        bottom, top = 0.0, (F.HEADROOM * (1.0 if scale == "normalised" else peak) if peak > 0 else 1.0)
    quantity = "f·cos θ_l" if state.cos else "f"
    axis = {"normalised": f"{quantity} / peak", "log": f"{quantity} (1/sr, log)"}.get(scale, f"{quantity} (1/sr)")
    return {"curves": curves, "scale": scale, "requested": state.radius, "range": [bottom, top], "axis": axis,
            "view_deg": state.view, "ratio": D.peak_ratio(peaks)}


def lobe(state: State) -> dict:
    """The 3-D lobe r(ω)·ω of each model over the upper hemisphere of l, v fixed."""
    lobes = [data("lobe_3d_data", m, theta_view_deg=state.view, cos=state.cos, channel=state.channel,
                  n_theta=F.LOBE_N_THETA, n_phi=F.LOBE_N_PHI) for m in state.models]
    peaks = [float(np.max(lb.radius)) for lb in lobes]
    scale = D.choose_radius(peaks, state.radius)
    peak = max(peaks)
    surfaces, extent = [], 0.0
    for lb, p in zip(lobes, peaks):
        pts = lb.points(F.lobe_radius(lb.radius, scale=scale, peak=p if scale == "normalised" else peak))
        extent = max(extent, float(np.max(np.abs(pts))))
        surfaces.append({"x": _array(pts[..., 0], "<f4"), "y": _array(pts[..., 1], "<f4"),
                         "z": _array(pts[..., 2], "<f4"), "f": _array(lb.radius, "<f4"), "peak": p})
    return {"surfaces": surfaces, "scale": scale, "extent": extent or 1.0, "v": lobes[0].v.tolist()}


def half_diff(state: State) -> dict:
    """Burley's θh/θd slice of each model: log10 f on one colour scale from f_floor to the peak,
    masked (None) below f_floor and below the horizon."""
    slices = [data("half_diff_slice_data", m, phi_d_deg=state.phi_d, channel=state.channel) for m in state.models]
    peak = max(float(np.max(s.values)) for s in slices)
    floor = D.log_floor(peak, D.SLICE_LOG_DECADES)
    images = []
    for s in slices:
        code = D.half_diff_mask(s, floor)
        with np.errstate(divide="ignore"):
            z = np.where(code == D.SHOWN, np.log10(np.maximum(s.values, floor)), np.nan)
        images.append({"log10_f": _array(z, "<f4"), "code": _array(code, "|u1"),
                       "below_horizon": bool(s.below_horizon.any()),
                       "masked_from_theta_h": D.masked_from_theta_h(s, code)})
    return {"colourscale": magma(), "below_floor_colour": hex_colour(F.BELOW_FLOOR_COLOUR),
            "below_horizon_colour": hex_colour(F.BELOW_HORIZON_COLOUR), "codes": {"shown": D.SHOWN,
            "below_floor": D.BELOW_FLOOR, "below_horizon": D.BELOW_HORIZON},
            "theta_h_deg": s.theta_h_deg.tolist(), "theta_d_deg": s.theta_d_deg.tolist(), "images": images,
            "floor": floor, "peak": peak, "decades": D.SLICE_LOG_DECADES, "phi_d_deg": state.phi_d}


@functools.lru_cache(maxsize=1)
def magma() -> list:
    """matplotlib's magma, the θh/θd slice's colour map in ``brdfkit plot``, as ``[[position, "#rrggbb"], ...]``
    (all of its 256 entries; made once: ~10 ms, as long as the slice's numbers; read-only)."""
    import matplotlib

    cmap = matplotlib.colormaps["magma"]
    return [[i / (cmap.N - 1), hex_colour(cmap(i))] for i in range(cmap.N)]


def _png(rgb_u8: np.ndarray) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb_u8).save(buf, format="PNG", compress_level=1)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def sphere(state: State) -> dict:
    """Each model on the lit sphere of ``brdfkit plot --kind sphere`` (the same illumination sum and
    light), shown at one exposure for all by the same rule, as PNG data URIs."""
    from ..display import display_u8

    spheres = [data("lit_sphere_data", m, light_theta_deg=state.light, light_phi_deg=state.light_phi,
                    size=SPHERE_SIZE) for m in state.models]
    exposure, how = F.sphere_exposure(spheres, state.exposure)
    return {"images": [_png(display_u8(s.radiance, exposure=exposure)) for s in spheres],
            "peak": [float(np.max(s.radiance)) for s in spheres],
            "exposure": exposure, "how": how, "clipped": F.clipped_fraction(spheres, exposure),
            "light": spheres[0].light.tolist(), "irradiance": D.SPHERE_IRRADIANCE, "size": SPHERE_SIZE}


def albedo(state: State) -> dict:
    """Each model's directional albedo against the view angle and the energy lost, 1 − albedo."""
    curves = []
    for m in state.models:
        c = data("albedo_curve_data", m, channel=state.channel, quadrature=ALBEDO_QUADRATURE)
        curves.append({"theta_deg": c.theta_deg.tolist(), "albedo": c.albedo.tolist(),
                       "lost": (1.0 - c.albedo).tolist()})
    return {"curves": curves}


_COMPUTE = {"polar": polar, "lobe": lobe, "slice": half_diff, "sphere": sphere, "albedo": albedo}


def compute(state: State, names=None) -> dict:
    """The views ``names`` (all of :data:`VIEWS` by default) of ``state``."""
    return {name: _COMPUTE[name](state) for name in (names or VIEWS)}
